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
"$UHPC" run "$T/s.h5" --out "$T/r.h5" --device gpu 2>"$T/err"; rc=$?
check "--device gpu without CUDA exit 2" '[ $rc -eq 2 ] && grep -q "without the CUDA" "$T/err" && noout'
echo '{"bond": {"binder": {"delta_n": 0}}}' > "$T/p.json"
"$UHPC" run "$T/s.h5" --out "$T/r.h5" --params "$T/p.json" 2>"$T/err"; rc=$?
check "delta 0 exit 2" '[ $rc -eq 2 ] && grep -q "p.json.*delta_n" "$T/err" && noout'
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
check "xdmf written" '[ -f "$T/r_static_peak.xmf" ]'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
