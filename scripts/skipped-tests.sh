#!/usr/bin/env bash
# Name the tests of the last ctest run that skipped checks because data were missing: a passing
# test that printed a skip notice ("SKIP:", "[  SKIPPED ]", "notice: ... absent" / "skipped").
# Usage: scripts/skipped-tests.sh [--log FILE] [BUILD_DIR]
#   BUILD_DIR   the ctest build folder (default build/ of the repository); reads its
#               Testing/Temporary/LastTest.log
#   --log FILE  read FILE instead
# Prints one line per such test with its first notice, or nothing when none skipped; exit 0.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
log=""; build="$root/build"
while [ $# -gt 0 ]; do
    case "$1" in
        --log) log="${2:?--log needs a file}"; shift 2 ;;
        -h|--help) sed -n '4,7p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) build="$1"; shift ;;
    esac
done
[ -n "$log" ] || log="$build/Testing/Temporary/LastTest.log"
if [ ! -f "$log" ]; then
    echo "scripts/skipped-tests.sh: $log: no such file (run ctest first)" >&2
    exit 2
fi
awk '
    /^[0-9]+\/[0-9]+ Testing: / { name = $3; note = ""; inout = 0; next }
    /^Output:/ { inout = 1; next }
    /^<end of output>/ { inout = 0; if (note != "") { n++; printf "  %-28s %s\n", name, note }; next }
    inout && note == "" && (/SKIP:/ || /\[  SKIPPED \]/ || (tolower($0) ~ /notice/ && (/absent/ || /skipped/ || /not present/))) {
        note = $0; sub(/^[ \t]+/, "", note); if (length(note) > 100) note = substr(note, 1, 97) "..."
    }
    END { if (n) printf "%d test(s) passed with checks skipped for missing data (see above)\n", n }
' "$log" | { out="$(cat)"; if [ -n "$out" ]; then echo "Tests that skipped checks (missing data):"; echo "$out"; fi; }
