#!/usr/bin/env bash
# uhpc report CLI: the three subcommands, exit codes, no output on bad input.
set -u
UHPC="$1"; FIX="$2"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }

out=$("$UHPC" --help); check "help lists report" '[[ "$out" == *"report"* ]]'
out=$("$UHPC" report --help); check "report help has example" '[[ "$out" == *"example:"* ]]'
"$UHPC" report 2>/dev/null; check "no args exit 2" '[ $? -eq 2 ]'

cat > "$T/spec.csv" <<CSV
specimen,material,clinker_ratio,cycles_to_failure,runout
u1,UHPC,0.08,1200,0
u2,UHPC,0.10,2500,0
u3,UHPC,0.12,3100,0
u4,UHPC,0.15,20000,1
CSV
"$UHPC" report correlation "$T/spec.csv" --out "$T/c" --quiet; rc=$?
check "correlation ok" '[ $rc -eq 0 ] && [ -s "$T/c/correlation.html" ] && [ -s "$T/c/correlation.png" ] && [ -s "$T/c/correlation.svg" ] && [ -s "$T/c/correlation.json" ] && [ -s "$T/c/correlation.csv" ]'
check "html embeds png" 'grep -q "data:image/png;base64,iVBOR" "$T/c/correlation.html"'
"$UHPC" report correlation "$T/spec.csv" --out "$T/c2" 2>"$T/err" >/dev/null
check "small-n warning on stderr" 'grep -q "too small to conclude" "$T/err"'

printf 'specimen,material,cycles_to_failure\nu1,UHPC,100\n' > "$T/bad.csv"
"$UHPC" report correlation "$T/bad.csv" --out "$T/bad" 2>"$T/err"; rc=$?
check "missing column exit 2" '[ $rc -eq 2 ]'
check "missing column named" 'grep -q "uhpc report: error: .*bad.csv: missing column \"clinker_ratio\"" "$T/err"'
check "no output dir" '[ ! -e "$T/bad" ]'
printf 'specimen,material,clinker_ratio,cycles_to_failure\nu1,UHPC,0.1,100\nu2,UHPC,abc,100\n' > "$T/bad2.csv"
"$UHPC" report correlation "$T/bad2.csv" --out "$T/bad" 2>"$T/err"; rc=$?
check "bad cell exit 2 + line + column" '[ $rc -eq 2 ] && grep -q "line 3, column clinker_ratio" "$T/err" && [ ! -e "$T/bad" ]'

"$FIX" "$T/r.h5" || echo "fixture failed"
"$UHPC" report run "$T/r.h5" --out "$T/run" --size 640x480 --json > "$T/j"; rc=$?
check "run ok" '[ $rc -eq 0 ] && [ -s "$T/run/run.html" ] && [ -s "$T/run/run.json" ] && [ -s "$T/run/cycles.csv" ]'
check "run json line" 'grep -q "run.json" "$T/j"'
for f in hysteresis strain_n strain_nnf stiffness_n stiffness_nnf broken_bonds stress_hist stress_map; do
  check "figure $f" '[ -s "$T/run/$f.png" ] && [ -s "$T/run/$f.svg" ]'
done
check "no temp files left" '[ -z "$(ls -A "$T/run" | grep "\.tmp\.")" ]'

"$FIX" "$T/m.h5" --omit /cycles/strain_min
"$UHPC" report run "$T/m.h5" --out "$T/mrun" 2>"$T/err"; rc=$?
check "missing dataset exit 2" '[ $rc -eq 2 ]'
check "missing dataset named" 'grep -q "m.h5: missing dataset /cycles/strain_min" "$T/err"'
check "missing dataset no output" '[ ! -e "$T/mrun" ]'
"$UHPC" report run "$T/nothere.h5" --out "$T/mrun" 2>/dev/null; rc=$?
check "missing file exit 2" '[ $rc -eq 2 ] && [ ! -e "$T/mrun" ]'

mkdir -p "$T/runs"
"$FIX" "$T/runs/a.h5" --cycles 20; "$FIX" "$T/runs/b.h5" --cycles 30; "$FIX" "$T/runs/c.h5" --runout --cycles 300
printf 'results,material,delta\na.h5,UHPC,3\nb.h5,UHPC,3\nc.h5,binder,8\n' > "$T/runs/runs.csv"
band=""
[ -f "$UHPC_SHARED/data/fatigue-rwth-confatmod/c80_constant_amplitude_sn.csv" ] && band="--band $UHPC_SHARED/data/fatigue-rwth-confatmod/c80_constant_amplitude_sn.csv"
"$UHPC" report runs "$T/runs" --out "$T/rr" $band --reference "$UHPC_SOURCE/data/paper/table5_lifetime.csv" --quiet; rc=$?
check "runs ok" '[ $rc -eq 0 ] && [ -s "$T/rr/sn.png" ] && [ -s "$T/rr/sn.svg" ] && [ -s "$T/rr/runs.html" ] && [ -s "$T/rr/lifetime_table.csv" ]'
check "table row UHPC 3: 25 +- 7" 'grep -q "^UHPC,3,2,2,0,25,7.07106781186547" "$T/rr/lifetime_table.csv"'
check "table row binder >300" 'grep -q "^binder,8,1,0,1,.*>300" "$T/rr/lifetime_table.csv"'
check "reference column" 'grep -q "^UHPC,3,.*,19,6," "$T/rr/lifetime_table.csv"'
rm "$T/runs/runs.csv"
"$UHPC" report runs "$T/runs" --out "$T/rr2" 2>"$T/err"; rc=$?
check "no manifest, no attrs: exit 2 naming attribute" '[ $rc -eq 2 ] && grep -q "root attribute material" "$T/err" && [ ! -e "$T/rr2" ]'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
