#!/usr/bin/env bash
# LONG: damage-map fit over real fatigue runs recovers a known affine mapping. Lifetimes are
# generated independently through the user-facing chain: uhpc damage-map (known mapping, one
# clinker ratio per specimen) -> uhpc run static (reference strength) -> uhpc run fatigue.
# Small random binder specimen (seed 1), small-specimen parameter set (data/model/), 60-cycle
# limit. A few minutes on one core.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
SRC="${UHPC_SOURCE:-$(cd "$(dirname "$0")/../.." && pwd)}"
P="$SRC/data/model/small_specimen_params.json"
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
num() { sed -nE "s/.*\"$1\": *([-0-9.eE+]+).*/\1/p" "$2" | head -1; }
echo '{"dims_mm": [2.4, 2.4, 4.8], "seeds": [1]}' > "$T/pack.json"
echo '{"n_specimens":3,"targets":{"youngs_modulus_pa":{"mean":1e10,"sd":1e9}}}' > "$T/dummy.json"
"$UHPC" calibrate static --targets "$T/dummy.json" --pack "$T/pack.json" --free E_b --no-linearize \
  --max-iter 0 --out "$T/spec" --quiet
S="$T/spec/specimens/specimen_00.h5"
"$UHPC" run "$S" --out "$T/static.h5" --params "$P" --json --quiet > "$T/static.out"
REF=$(num strength_pa "$T/static.out")
sed "s/\"s_upper\": 0.8,/\"reference_strength_pa\": $REF, \"s_upper\": 0.8,/" "$P" > "$T/fat.json"
echo '{"delta0": 1.5, "k": 7.5, "x_ref": 0.1, "delta_min": 0.5, "delta_max": 12}' > "$T/known.json"
echo "specimen,material,clinker_ratio,cycles_to_failure" > "$T/spec.csv"
for x in 0.10 0.20 0.30; do
  "$UHPC" damage-map "$S" --clinker $x --mapping "$T/known.json" --out "$T/s_$x.h5" --quiet
  "$UHPC" run "$T/s_$x.h5" --out "$T/f_$x.h5" --protocol fatigue --params "$T/fat.json" --json --quiet > "$T/f_$x.out"
  N=$(num cycles_to_failure "$T/f_$x.out")
  echo "x = $x: delta = $(awk "BEGIN{print 1.5+7.5*($x-0.1)}"), N = $N"
  echo "b$x,binder,$x,$N" >> "$T/spec.csv"
done
check "lifetimes finite" '! grep -q ",-1$" "$T/spec.csv"'
"$UHPC" damage-map fit "$T/spec.csv" --out "$T/map.json" --pack "$T/pack.json" --params "$P" \
  --delta-range 1,3.5 --tol-delta 0.05 --json --quiet > "$T/fit.out"; rc=$?
check "fit ran" '[ $rc -eq 0 ] && [ -s "$T/map.json" ]'
k=$(num k "$T/map.json"); d0=$(num delta0 "$T/map.json"); xr=$(num x_ref "$T/map.json")
echo "fitted: delta0 = $d0 at x_ref = $xr, k = $k (true: 1.5 + 7.5 (x - 0.1)); $(num fatigue_simulations "$T/fit.out") simulations"
check "slope within 25 %" 'awk "BEGIN{exit !(($k/7.5-1)^2 < 0.25^2)}"'
check "delta at x_ref within 0.2" 'awk "BEGIN{t=1.5+7.5*($xr-0.1); exit !(($d0-t)^2 < 0.2^2)}"'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
