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
bad strength_pa_unit '{"n_specimens":3,"targets":{"youngs_modulus_pa":{"mean":3.6e10,"sd":1.6e9},"strength_pa":{"mean":172,"sd":1.63}}}' 'targets.strength_pa.mean" = 172 is implausible for a compressive strength in Pa (expected 100000 to 1e+10 Pa); if it is in MPa, write 1.72e+08'
bad sd_unit '{"n_specimens":3,"targets":{"youngs_modulus_pa":{"mean":3.6e10,"sd":1.6e9},"strength_pa":{"mean":1.72e8,"sd":1.63}}}' 'targets.strength_pa.sd" = 1.63 is'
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
# a starting E_b outside the physical bounds is refused before anything is written
echo '{"bond": {"binder": {"E_b": 5.69e12}, "itz": {"E_b": 5.69e12}}}' > "$T/absurd.json"
"$UHPC" calibrate static --targets "$SRC/data/calibration/table2_binder.json" --pack "$T/pack.json" \
  --free E_b --params "$T/absurd.json" --out "$T/o4" 2>"$T/err"; rc=$?
check "absurd start E_b exit 2" '[ $rc -eq 2 ] && grep -q -F "E_b = 5690 GPa is outside its physical bounds [0.1 GPa, 1000 GPa]" "$T/err" && [ ! -e "$T/o4" ]'
check "no-refinement status" 'grep -q "\"status\": \"not_refined\"" "$T/c/calibration.json" && grep -q "\"converged\": false" "$T/c/calibration.json"'
# one refinement iteration on real runs (1 free parameter, 2 targets: 1 degree of freedom):
# status, dof, a standard error and the fd step in the output
echo '{"n_specimens":3,"targets":{"youngs_modulus_pa":{"mean":3.6e10,"sd":1.6e9},"strength_pa":{"mean":1.72e8,"sd":1.6e7}}}' > "$T/t2.json"
"$UHPC" calibrate static --targets "$T/t2.json" --pack "$T/pack.json" --free E_b --no-linearize \
  --max-iter 1 --out "$T/r1" --json --quiet > "$T/r1.json" 2>"$T/r1.err"; rc=$?
check "one iteration ok" '[ $rc -eq 0 ]'
check "fit block" 'grep -q "\"degrees_of_freedom\": 1" "$T/r1.json" && grep -q "\"fd_relative_step\": 0.04" "$T/r1.json" && grep -q "\"status\": \"" "$T/r1.json"'
check "se is a number" 'grep -E -q "\"se\": [0-9]" "$T/r1.json" && grep -E -q "\"se_from_targets\": [0-9]" "$T/r1.json"'
# zero degrees of freedom: warned on stderr (also with --quiet), no residual se
echo '{"n_specimens":3,"targets":{"youngs_modulus_pa":{"mean":3.6e10,"sd":1.6e9}}}' > "$T/t1.json"
"$UHPC" calibrate static --targets "$T/t1.json" --pack "$T/pack.json" --free E_b --no-linearize \
  --max-iter 1 --out "$T/r0" --json --quiet > "$T/r0.json" 2>"$T/r0.err"; rc=$?
check "exact fit ok" '[ $rc -eq 0 ]'
check "exact fit warned" 'grep -q "warning: 1 targets for 1 free parameters: zero degrees of freedom" "$T/r0.err"'
check "exact fit: se null" 'grep -q "\"se\": null" "$T/r0.json" && grep -q "\"degrees_of_freedom\": 0" "$T/r0.json"'
# --device: a bad value is refused before anything is written
"$UHPC" calibrate static --targets "$SRC/data/calibration/table2_binder.json" --pack "$T/pack.json" \
  --free E_b --device tpu --out "$T/o3" 2>"$T/err"; rc=$?
check "bad --device exit 2" '[ $rc -eq 2 ] && grep -q -F -- "--device: \"tpu\": expected cpu, gpu or auto" "$T/err" && [ ! -e "$T/o3" ]'
"$UHPC" loop "$T/none.csv" --out "$T/lo" --jobs 2 2>"$T/err"; rc=$?
check "loop: --jobs without --model exit 2" '[ $rc -eq 2 ] && grep -q -F -- "--jobs applies to the simulation-model baseline: add --model" "$T/err" && [ ! -e "$T/lo" ]'
"$UHPC" loop "$T/none.csv" --out "$T/lo" --model --jobs 0 2>"$T/err"; rc=$?
check "loop: --jobs 0 exit 2" '[ $rc -eq 2 ] && grep -q -F -- "--jobs must be 1..1024" "$T/err" && [ ! -e "$T/lo" ]'
UHPC_FORCE_THREADS=1 "$UHPC" loop "$T/none.csv" --out "$T/lo" --model --jobs 2 --threads 2 2>"$T/err"; rc=$?
check "loop: --jobs 2 --threads 2 exit 2" '[ $rc -eq 2 ] && grep -q -F -- "--jobs 2 runs one-thread CPU runs side by side: not with --threads > 1" "$T/err" && [ ! -e "$T/lo" ]'
"$UHPC" loop "$T/none.csv" --out "$T/lo" --device tpu 2>"$T/err"; rc=$?
check "loop: bad --device exit 2" '[ $rc -eq 2 ] && grep -q -F -- "expected cpu, gpu or auto" "$T/err" && [ ! -e "$T/lo" ]'
"$UHPC" loop "$T/none.csv" --out "$T/lo" --tol-delta 0.1 2>"$T/err"; rc=$?
check "loop: unknown option exit 2" '[ $rc -eq 2 ] && grep -q -F -- "uhpc loop: error: bad option" "$T/err" && [ ! -e "$T/lo" ]'
"$UHPC" loop "$T/none.csv" --out "$T/lo" --run-cache "$T/cache" 2>"$T/err"; rc=$?
check "loop: --run-cache without --model exit 2" '[ $rc -eq 2 ] && grep -q -F -- "--run-cache applies to the simulation-model baseline: add --model" "$T/err" && [ ! -e "$T/lo" ] && [ ! -e "$T/cache" ]'
"$UHPC" calibrate static --json --help >"$T/h" 2>"$T/err"; rc=$?
check "calibrate: --help exit 0, usage on stdout" '[ $rc -eq 0 ] && grep -q "^usage: uhpc calibrate static" "$T/h" && [ ! -s "$T/err" ]'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
