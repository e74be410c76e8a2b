#!/usr/bin/env bash
# uhpc run: bad inputs -> message naming the problem + exit 2 + no output; a small static run.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
noout() { [ ! -e "$T/r.h5" ] && [ ! -e "$T/r.h5.run" ]; }

"$UHPC" scene lattice --out "$T/s.h5" --specimen prism:0.96,0.96,1.92 --particle-diameter 0.48 --quiet
out=$("$UHPC" run --help); check "help shows synopsis" '[[ "$out" == *"--resume"* ]]'
"$UHPC" run 2>"$T/err"; rc=$?; check "no scene exit 2" '[ $rc -eq 2 ]'
"$UHPC" run "$T/s.h5" 2>"$T/err"; rc=$?; check "no --out exit 2" '[ $rc -eq 2 ] && grep -q -- "--out" "$T/err"'
"$UHPC" run "$T/missing.h5" --out "$T/r.h5" 2>"$T/err"; rc=$?
check "missing scene exit 2" '[ $rc -eq 2 ] && grep -q "missing.h5: no such file" "$T/err" && noout'
"$UHPC" run "$T/s.h5" --out "$T/r.h5" --protocol creep 2>"$T/err"; rc=$?
check "bad protocol exit 2" '[ $rc -eq 2 ] && grep -q "creep" "$T/err" && noout'
"$UHPC" run "$T/s.h5" --out "$T/r.h5" --device tpu 2>"$T/err"; rc=$?
check "bad --device exit 2" '[ $rc -eq 2 ] && grep -q -F -- "--device: \"tpu\": expected cpu, gpu or auto" "$T/err" && noout'
"$UHPC" run "$T/s.h5" --out "$T/r.h5" --device gpu 2>"$T/err"; rc=$?
check "--device gpu without a GPU exit 2" '[ $rc -eq 2 ] && grep -qE "without the CUDA|no CUDA device" "$T/err" && noout'
echo '{"bond": {"binder": {"delta_n": 0}}}' > "$T/p.json"
"$UHPC" run "$T/s.h5" --out "$T/r.h5" --params "$T/p.json" 2>"$T/err"; rc=$?
check "delta 0 exit 2" '[ $rc -eq 2 ] && grep -q "p.json.*delta_n" "$T/err" && noout'
echo '{"gpu_outputs": "half"}' > "$T/p.json"
"$UHPC" run "$T/s.h5" --out "$T/r.h5" --params "$T/p.json" 2>"$T/err"; rc=$?
check "bad gpu_outputs exit 2" '[ $rc -eq 2 ] && grep -q -F "p.json: key \"gpu_outputs\" = \"half\": expected one of \"double\", \"float\"" "$T/err" && noout'
echo '{"gpu_forces": "scatter"}' > "$T/p.json"
"$UHPC" run "$T/s.h5" --out "$T/r.h5" --params "$T/p.json" 2>"$T/err"; rc=$?
check "bad gpu_forces exit 2" '[ $rc -eq 2 ] && grep -q -F "p.json: key \"gpu_forces\" = \"scatter\": expected one of \"gather\", \"atomic\"" "$T/err" && noout'
echo '{"dt": 1e-3' > "$T/p.json"
"$UHPC" run "$T/s.h5" --out "$T/r.h5" --params "$T/p.json" 2>"$T/err"; rc=$?
check "malformed JSON exit 2" '[ $rc -eq 2 ] && grep -q "p.json:" "$T/err" && noout'
echo '{"dt": 1e-3}' > "$T/p.json"
"$UHPC" run "$T/s.h5" --out "$T/r.h5" --params "$T/p.json" 2>"$T/err"; rc=$?
check "dt above critical exit 2" '[ $rc -eq 2 ] && grep -q "critical" "$T/err" && noout'
"$UHPC" run "$T/s.h5" --out "$T/r.h5" --protocol fatigue 2>"$T/err"; rc=$?
check "fatigue without reference exit 2" '[ $rc -eq 2 ] && grep -q "reference_strength_pa" "$T/err" && noout'
"$UHPC" run "$T/s.h5" --out "$T/r.h5" --resume "$T/nock.h5" 2>"$T/err"; rc=$?
check "missing checkpoint exit 2" '[ $rc -eq 2 ] && noout'
echo '{"damping": 0.2, "static": {"platen_speed": 0.5, "max_strain": 0.002}, "output": {"output_every": 50}}' > "$T/p.json"
"$UHPC" run "$T/s.h5" --out "$T/r.h5" --params "$T/p.json" --json --quiet >"$T/j"; rc=$?
check "static run ok" '[ $rc -eq 0 ] && [ -f "$T/r.h5" ] && [ ! -e "$T/r.h5.run" ]'
check "json summary" 'grep -q "youngs_modulus_pa" "$T/j" && grep -q "dt_critical_s" "$T/j"'
check "xdmf written" '[ -f "$T/r.xmf" ] && grep -q "CollectionType=\"Temporal\"" "$T/r.xmf"'
# --params once; --set KEY=VALUE checked through the same field tables, merged over --params
"$UHPC" run "$T/s.h5" --out "$T/q.h5" --params "$T/p.json" --params "$T/p.json" 2>"$T/err"; rc=$?
check "second --params exit 2" '[ $rc -eq 2 ] && grep -q -- "--params given twice" "$T/err" && [ ! -e "$T/q.h5" ]'
"$UHPC" run "$T/s.h5" --out "$T/q.h5" --set bond.binder.sigmax=3 2>"$T/err"; rc=$?
check "--set unknown key exit 2" '[ $rc -eq 2 ] && grep -q -F -- "--set: unknown key \"bond.binder.sigmax\"" "$T/err" && [ ! -e "$T/q.h5" ]'
"$UHPC" run "$T/s.h5" --out "$T/q.h5" --set fatigue.s_upper=high 2>"$T/err"; rc=$?
check "--set mistyped value exit 2" '[ $rc -eq 2 ] && grep -q -F -- "--set: key \"fatigue.s_upper\" must be a number" "$T/err" && [ ! -e "$T/q.h5" ]'
"$UHPC" run "$T/s.h5" --out "$T/q.h5" --set fatigue.s_upper=2 2>"$T/err"; rc=$?
check "--set out of range exit 2" '[ $rc -eq 2 ] && grep -q -F -- "--set: key \"fatigue.s_upper\" = 2 is out of range" "$T/err" && [ ! -e "$T/q.h5" ]'
"$UHPC" run "$T/s.h5" --out "$T/q.h5" --set damping 2>"$T/err"; rc=$?
check "--set without = exit 2" '[ $rc -eq 2 ] && grep -q -F -- "--set \"damping\": expected KEY=VALUE" "$T/err" && [ ! -e "$T/q.h5" ]'
"$UHPC" run "$T/s.h5" --out "$T/set.h5" --params "$T/p.json" --set static.max_strain=0.001 --set bond.binder.delta_n=6 --set bond.binder.delta_s=6 --set material=lat --quiet; rc=$?
check "--set run ok" '[ $rc -eq 0 ] && [ -f "$T/set.h5" ]'
if command -v h5dump >/dev/null; then
    h5dump -a /parameters_given "$T/set.h5" >"$T/pg"; h5dump -a /parameters "$T/set.h5" >"$T/pa"
    h5dump -a /material "$T/set.h5" >"$T/ma"; h5dump -a /delta "$T/set.h5" >"$T/de"
    check "results keep the merged parameters" 'grep -q "\"max_strain\":0.001}" "$T/pg" && grep -q "\"platen_speed\":0.5" "$T/pg"'
    check "results keep the parameters after defaults" 'grep -q "\"dt_safety\":0.25" "$T/pa" && grep -q "\"max_cycles\":300" "$T/pa"'
    check "results name material and delta" 'grep -q "\"lat\"" "$T/ma" && grep -q "(0): 6$" "$T/de"'
fi
# --reference: the static run's strength is the fatigue reference, over the parameter file's
out=$("$UHPC" run --version); rc=$?
check "run --version" '[ $rc -eq 0 ] && [[ "$out" == "uhpc "* ]]'
"$UHPC" run "$T/s.h5" --out "$T/f.h5" --reference "$T/r.h5" 2>"$T/err"; rc=$?
check "--reference without fatigue exit 2" '[ $rc -eq 2 ] && grep -q -- "--reference is for --protocol fatigue" "$T/err" && [ ! -e "$T/f.h5" ]'
"$UHPC" run "$T/s.h5" --out "$T/f.h5" --protocol fatigue --reference "$T/nostatic.h5" 2>"$T/err"; rc=$?
check "--reference missing file exit 2" '[ $rc -eq 2 ] && grep -q "nostatic.h5: no such file" "$T/err" && [ ! -e "$T/f.h5" ] && [ ! -e "$T/f.h5.run" ]'
"$UHPC" run "$T/s.h5" --out "$T/f.h5" --threads 0 2>"$T/err"; rc=$?
check "--threads 0 exit 2" '[ $rc -eq 2 ] && grep -q -- "--threads" "$T/err" && [ ! -e "$T/f.h5" ]'
echo '{"damping": 0.2, "fatigue": {"reference_strength_pa": 1e6, "max_cycles": 1, "cycle_period_s": 2e-5}, "output": {"output_every": 50}}' > "$T/pf.json"
"$UHPC" run "$T/s.h5" --out "$T/f.h5" --protocol fatigue --params "$T/pf.json" --reference "$T/r.h5" --threads 1 --json --quiet >"$T/jf1" 2>"$T/err"; rc=$?
s_static=$(grep -o '"strength_pa": [^,]*' "$T/j" | head -1 | cut -d' ' -f2)
s_ref=$(grep -o '"reference_strength_pa": [^,]*' "$T/jf1" | head -1 | cut -d' ' -f2)
check "fatigue with --reference uses the static strength" '[ $rc -eq 0 ] && [ -n "$s_static" ] && [ "$s_static" = "$s_ref" ]'
check "--reference recorded in the results" 'h5dump -a command_line "$T/f.h5" 2>/dev/null | grep -q -- "--reference"'
# the bundled calibrated strengths (data/model, docs/validation.md 1c) are a valid --params file
SRC="$(cd "$(dirname "$0")/../.." && pwd)"
"$UHPC" run "$T/s.h5" --out "$T/cal.h5" --params "$SRC/data/model/uhpc_calibrated_strengths.json" --json --quiet >"$T/jc" 2>"$T/err"; rc=$?
check "bundled calibrated strengths run" '[ $rc -eq 0 ] && grep -q "strength_pa" "$T/jc"'
# the bundled compression-fatigue set (docs/validation.md 1c) is a valid --params file too
"$UHPC" run "$T/s.h5" --out "$T/cf.h5" --params "$SRC/data/model/uhpc_compression_fatigue.json" --json --quiet >"$T/jf" 2>"$T/err"; rc=$?
check "bundled compression-fatigue set run" '[ $rc -eq 0 ] && grep -q "strength_pa" "$T/jf"'
# SIGINT: checkpoint + exit 130; --resume finishes with the same timeseries as an uninterrupted run
"$UHPC" scene lattice --out "$T/big.h5" --specimen prism:2.88,2.88,5.76 --particle-diameter 0.48 --quiet
echo '{"damping": 0.2, "static": {"platen_speed": 0.02, "max_strain": 0.0006}, "output": {"output_every": 50, "checkpoint_minutes": 0}}' > "$T/pi.json"
"$UHPC" run "$T/big.h5" --out "$T/full.h5" --params "$T/pi.json" --quiet; rc=$?
check "uninterrupted run ok" '[ $rc -eq 0 ]'
"$UHPC" run "$T/big.h5" --out "$T/int.h5" --params "$T/pi.json" --quiet 2>"$T/err" & pid=$!
sleep 1; kill -INT $pid; wait $pid; rc=$?
check "SIGINT exit 130 with checkpoint" '[ $rc -eq 130 ] && [ -f "$T/int.h5.run/checkpoint.h5" ] && [ ! -e "$T/int.h5" ] && grep -q -- "--resume" "$T/err"'
"$UHPC" run "$T/big.h5" --out "$T/int.h5" --resume "$T/int.h5.run/checkpoint.h5" --quiet; rc=$?
check "resume after SIGINT ok" '[ $rc -eq 0 ] && [ -f "$T/int.h5" ] && [ ! -e "$T/int.h5.run" ]'
if command -v h5diff >/dev/null; then
    check "resumed == uninterrupted" 'h5diff -q "$T/full.h5" "$T/int.h5" /timeseries /timeseries'
fi
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
