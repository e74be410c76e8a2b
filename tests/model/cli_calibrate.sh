#!/usr/bin/env bash
# calibrate CLI: bad targets exit 2 and leave nothing; a one-evaluation run writes every output
# and the calibrated parameter file is accepted by uhpc run.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
SRC="${UHPC_SOURCE:-$(cd "$(dirname "$0")/../.." && pwd)}"
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
echo '{"dims_mm": [1.92, 1.92, 3.84], "seeds": [1]}' > "$T/pack.json"
bad() { # name, targets json, expected message fragment
  msg="$3"; echo "$2" > "$T/t.json"
  "$UHPC" calibrate static --targets "$T/t.json" --pack "$T/pack.json" --free E_b,tau_max \
    --out "$T/out_$1" 2>"$T/err"; rc=$?
  check "$1: exit 2" '[ $rc -eq 2 ]'
  check "$1: message" 'grep -q -F -- "$msg" "$T/err"'
  check "$1: no output" '[ ! -e "$T/out_$1" ]'
}
bad negative '{"n_specimens":3,"targets":{"youngs_modulus_pa":{"mean":-3e10,"sd":1e9},"strength_pa":{"mean":1.7e8,"sd":2e6}}}' 'targets.youngs_modulus_pa.mean" = -3e+10 must be finite and > 0'
bad nosd '{"n_specimens":3,"targets":{"youngs_modulus_pa":{"mean":3e10},"strength_pa":{"mean":1.7e8,"sd":2e6}}}' 'targets.youngs_modulus_pa.sd" is missing'
bad fewspec '{"n_specimens":1,"targets":{"youngs_modulus_pa":{"mean":3e10,"sd":1e9},"strength_pa":{"mean":1.7e8,"sd":2e6}}}' '1 specimen behind the targets, fewer than the 2 free parameters'
bad fewtargets '{"n_specimens":3,"targets":{"youngs_modulus_pa":{"mean":3e10,"sd":1e9}}}' '1 target quantity for 2 free parameters'
bad unknownkey '{"n_specimens":3,"targets":{"youngs_modulus_gpa":{"mean":30,"sd":1}}}' 'unknown target "targets.youngs_modulus_gpa"'
"$UHPC" calibrate static --targets "$SRC/data/calibration/table2_binder.json" --pack "$T/pack.json" \
  --free E_b,bogus --out "$T/o2" 2>"$T/err"; rc=$?
check "unknown free parameter exit 2" '[ $rc -eq 2 ] && grep -q "unknown parameter \"bogus\"" "$T/err" && [ ! -e "$T/o2" ]'
"$UHPC" calibrate static --targets "$SRC/data/calibration/table2_binder.json" --pack "$T/pack.json" \
  --free E_b --out "$T/o3" --threads 0 2>"$T/err"; rc=$?
check "--threads 0 exit 2" '[ $rc -eq 2 ] && grep -q -F -- "--threads \"0\": expected 1 to 4096" "$T/err" && [ ! -e "$T/o3" ]'
"$UHPC" loop "$T/none.csv" --out "$T/o4" --threads x 2>"$T/err"; rc=$?
check "loop --threads x exit 2" '[ $rc -eq 2 ] && grep -q -F -- "--threads \"x\": expected 1 to 4096" "$T/err" && [ ! -e "$T/o4" ]'
out=$("$UHPC" calibrate --help); check "calibrate help lists --threads" '[[ "$out" == *"--threads N"* ]]'
out=$("$UHPC" loop --help); check "loop help lists --threads" '[[ "$out" == *"--threads N"* ]]'
# one evaluation (materials as given), no refinement: every output, parameter file usable
"$UHPC" calibrate static --targets "$SRC/data/calibration/table2_binder.json" --pack "$T/pack.json" \
  --free E_b --no-linearize --max-iter 0 --out "$T/c" --threads 2 --quiet; rc=$?
check "one-evaluation run ok" '[ $rc -eq 0 ]'
for f in calibration.json calibrated_params.json calibration.csv evaluations.csv specimens/specimen_00.h5; do
  check "output $f" '[ -s "$T/c/$f" ]'
done
check "json has per-target rows" 'grep -q "\"simulated_before\"" "$T/c/calibration.json" && grep -q "\"error_after\"" "$T/c/calibration.json"'
check "three targets" '[ $(grep -c "\"measured_sd\"" "$T/c/calibration.json") -eq 3 ]'
check "runs counted" 'grep -q "\"runs\": 1" "$T/c/calibration.json"'
check "run files removed" '[ -z "$(ls "$T/c/runs" 2>/dev/null)" ]'
"$UHPC" run "$T/c/specimens/specimen_00.h5" --out "$T/r.h5" --params "$T/c/calibrated_params.json" --quiet; rc=$?
check "calibrated params accepted by uhpc run" '[ $rc -eq 0 ] && [ -s "$T/r.h5" ]'
# --device: a bad value is refused before anything is written
"$UHPC" calibrate static --targets "$SRC/data/calibration/table2_binder.json" --pack "$T/pack.json" \
  --free E_b --device tpu --out "$T/o3" 2>"$T/err"; rc=$?
check "bad --device exit 2" '[ $rc -eq 2 ] && grep -q -F -- "--device: \"tpu\": expected cpu, gpu or auto" "$T/err" && [ ! -e "$T/o3" ]'
"$UHPC" loop "$T/none.csv" --out "$T/lo" --device tpu 2>"$T/err"; rc=$?
check "loop: bad --device exit 2" '[ $rc -eq 2 ] && grep -q -F -- "expected cpu, gpu or auto" "$T/err" && [ ! -e "$T/lo" ]'
"$UHPC" loop "$T/none.csv" --out "$T/lo" --tol-delta 0.1 2>"$T/err"; rc=$?
check "loop: unknown option exit 2" '[ $rc -eq 2 ] && grep -q -F -- "uhpc loop: error: bad option" "$T/err" && [ ! -e "$T/lo" ]'
"$UHPC" calibrate static --json --help >"$T/h" 2>"$T/err"; rc=$?
check "calibrate: --help exit 0, usage on stdout" '[ $rc -eq 0 ] && grep -q "^usage: uhpc calibrate static" "$T/h" && [ ! -s "$T/err" ]'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
