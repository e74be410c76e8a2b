#!/usr/bin/env bash
# uhpc pack progress on stderr: a line as each long stage starts and then every 2 s, with grains
# placed / target volume (mm^3), the packing's convergence, elapsed time and an ETA that follows
# the convergence, not --max-iter; --quiet prints none of them.
set -u
UHPC="$1"; SRC="${UHPC_SOURCE:-$(cd "$(dirname "$0")/../.." && pwd)}"
T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }

# a 12 x 24 mm cylinder of the small preset packed to 1e-5 d (seconds); an iteration limit far
# beyond need
"$UHPC" pack --preset small --meshes "$SRC/data/grains" --specimen cylinder:12,24 --max-overlap 1e-5 \
    --max-iter 1000000 --out "$T/p.h5" 2>"$T/err" >/dev/null; rc=$?
check "pack exit 0" '[ $rc -eq 0 ]'
# target aggregate volume: 0.3658 of pi 6^2 24 mm^3 = 992.9 mm^3
check "grains line: placed / target volume, elapsed, ETA" \
  'grep -Eq "^uhpc pack: grains: [0-9]+\.[0-9] of 992\.9 mm\^3 placed \([0-9]+\.[0-9] %\), [0-9]+\.[0-9] s elapsed, ETA (unknown|[0-9]+ s)$" "$T/err"'
check "packing line: convergence, elapsed, ETA" \
  'grep -Eq "^uhpc pack: packing: [0-9]+\.[0-9] % converged \(largest overlap down to --max-overlap, log scale\), [0-9]+\.[0-9] s elapsed, ETA (unknown|[0-9]+ s)$" "$T/err"'
check "no raw m^3 counts (0/0)" '! grep -q " 0/0 " "$T/err"'
# the ETA of every packing line against the packing's measured duration: elapsed + ETA within
# 3 x the duration + 5 s (an ETA against --max-iter 1000000 would be thousands of seconds)
tp=$(sed -n 's/^packing: .* iterations, \([0-9.]*\) s$/\1/p' "$T/err")
check "packing summary has its duration ($tp s)" '[ -n "$tp" ]'
n=$(grep -c "^uhpc pack: packing: .*ETA [0-9]" "$T/err")
if [ "$n" -eq 0 ]; then
  echo "note: the packing took ${tp} s, too short for a line with an ETA; ETA bound not checked"
else
  check "ETA follows the convergence ($n lines)" \
    'grep "^uhpc pack: packing: .*ETA [0-9]" "$T/err" | sed "s/.*, \([0-9.]*\) s elapsed, ETA \([0-9]*\) s$/\1 \2/" | awk -v tp="$tp" "{ if (\$1 + \$2 > 3 * tp + 5) bad = 1 } END { exit bad }"'
fi
"$UHPC" pack --preset small --meshes "$SRC/data/grains" --out "$T/q.h5" --quiet 2>"$T/qerr" >/dev/null; rc=$?
check "--quiet: exit 0, no progress lines" '[ $rc -eq 0 ] && ! grep -q "elapsed" "$T/qerr"'
echo "cli_pack_progress: $pass passed, $fail failed"
[ $fail -eq 0 ]
