#!/usr/bin/env bash
# The README's test command: install what is missing, build, run the whole default test suite,
# then name the tests that skipped checks for missing data (scripts/skipped-tests.sh).
#   scripts/test.sh             default suite (Release build in build/)
#   scripts/test.sh --sanitize  same unit tests built with -fsanitize=address,undefined (build-asan/)
#   scripts/test.sh --long      also the tests labelled "long" (validation runs)
# Usage: scripts/test.sh [--sanitize | --long]
set -euo pipefail
# OpenMP threads that spin while waiting are several times slower on a shared 2-core machine
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-passive}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
mode=default
for a in "$@"; do
    case "$a" in
        --sanitize) mode=sanitize ;;
        --long) mode=long ;;
        -h|--help) sed -n '2,7p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "scripts/test.sh: unknown option $a" >&2; exit 2 ;;
    esac
done
"$root/scripts/ensure-deps.sh"
case "$mode" in
    sanitize)
        "$root/scripts/build.sh" --build-dir "$root/build-asan" --type Debug -DUHPC_SANITIZE=ON -DUHPC_CUDA=OFF
        export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
        cd "$root/build-asan" && ctest --output-on-failure -L unit -j 2
        "$root/scripts/skipped-tests.sh" "$root/build-asan" ;;
    long)
        "$root/scripts/build.sh"
        cd "$root/build" && ctest --output-on-failure -j 2
        "$root/scripts/skipped-tests.sh" "$root/build" ;;
    *)
        "$root/scripts/build.sh"
        cd "$root/build" && ctest --output-on-failure -LE long -j 2
        "$root/scripts/skipped-tests.sh" "$root/build" ;;
esac
