#!/usr/bin/env bash
# LONG: calibration over real static runs recovers known parameters (E_b = 40 GPa,
# tau_max = 150 MPa) from targets produced with them by uhpc run on the same small specimen,
# starting from E_b = 25 GPa, tau_max = 100 MPa. About 25 runs of ~1.5 s.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
echo '{"dims_mm": [2.4, 2.4, 4.8], "seeds": [1]}' > "$T/pack.json"
echo '{"n_specimens":3,"targets":{"youngs_modulus_pa":{"mean":1e10,"sd":1e9}}}' > "$T/dummy.json"
"$UHPC" calibrate static --targets "$T/dummy.json" --pack "$T/pack.json" --free E_b --no-linearize \
  --max-iter 0 --out "$T/spec" --keep-runs --quiet
# the truth run: the same base parameters as calibrate's runs, the true bond materials
sed 's/^{/{"bond": {"binder": {"E_b": 40e9, "sigma_max": 100e6, "tau_max": 150e6, "sigma_yield": 30e6}},/' \
  "$T/spec/runs/run_000000_params.json" > "$T/truth.json"
"$UHPC" run "$T/spec/specimens/specimen_00.h5" --out "$T/truth.h5" --params "$T/truth.json" --json --quiet > "$T/truth.out"
num() { sed -nE "s/.*\"$1\": *([-0-9.eE+]+).*/\1/p" "$2" | head -1; }
E=$(num youngs_modulus_pa "$T/truth.out"); S=$(num strength_pa "$T/truth.out")
EPS=$(num breakage_strain "$T/truth.out")
cat > "$T/targets.json" <<JSON
{"n_specimens": 3, "targets": {"youngs_modulus_pa": {"mean": $E, "sd": $(awk "BEGIN{print 0.02*$E}")},
 "strength_pa": {"mean": $S, "sd": $(awk "BEGIN{print 0.02*$S}")},
 "breakage_strain": {"mean": $EPS, "sd": $(awk "BEGIN{print 0.02*$EPS}")}}}
JSON
echo '{"bond": {"binder": {"E_b": 25e9, "sigma_max": 100e6, "tau_max": 100e6, "sigma_yield": 30e6}, "itz": {"E_b": 25e9, "sigma_max": 100e6, "tau_max": 100e6, "sigma_yield": 30e6}}}' > "$T/start.json"
"$UHPC" calibrate static --targets "$T/targets.json" --pack "$T/pack.json" --params "$T/start.json" \
  --free E_b,tau_max --max-iter 10 --out "$T/c" --json --quiet > "$T/c.json"; rc=$?
check "calibration ran" '[ $rc -eq 0 ]'
Eb=$(grep -A3 '"name": "E_b"' "$T/c.json" | grep '"after"' > "$T/x"; num after "$T/x")
tau=$(grep -A3 '"name": "tau_max"' "$T/c.json" | grep '"after"' > "$T/x"; num after "$T/x")
echo "recovered E_b = $Eb (true 4e10), tau_max = $tau (true 1.5e8)"
check "E_b within 5 %" 'awk "BEGIN{exit !(($Eb/4e10-1)^2 < 0.05^2)}"'
check "tau_max within 5 %" 'awk "BEGIN{exit !(($tau/1.5e8-1)^2 < 0.05^2)}"'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
