#!/usr/bin/env bash
# damage-map CLI: applies a mapping; bad mapping keys and sources exit 2 and leave no output.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
"$UHPC" scene lattice --out "$T/s.h5" --specimen prism:1.44,1.44,1.44 --quiet
echo '{"delta0": 4, "k": 10, "x_ref": 0.1}' > "$T/map.json"
"$UHPC" damage-map "$T/s.h5" --clinker 0.2 --mapping "$T/map.json" --out "$T/s2.h5" --json > "$T/j"; rc=$?
check "apply ok" '[ $rc -eq 0 ] && [ -f "$T/s2.h5" ]'
check "delta 5 everywhere" 'grep -q "\"delta_n_mean\": 5.0" "$T/j"'
echo '{"delta0": 4, "k": 10, "slope": 1}' > "$T/bad.json"
"$UHPC" damage-map "$T/s.h5" --clinker 0.2 --mapping "$T/bad.json" --out "$T/s3.h5" 2>"$T/err"; rc=$?
check "unknown key exit 2" '[ $rc -eq 2 ]'
check "unknown key named" 'grep -q "bad.json: unknown key \"slope\"" "$T/err"'
check "no output" '[ ! -e "$T/s3.h5" ] && ! ls -a "$T" | grep -q "tmp"'
"$UHPC" damage-map "$T/s.h5" --clinker 1.7 --out "$T/s4.h5" 2>"$T/err"; rc=$?
check "clinker out of range exit 2" '[ $rc -eq 2 ] && [ ! -e "$T/s4.h5" ]'
"$UHPC" damage-map "$T/s.h5" --out "$T/s5.h5" 2>"$T/err"; rc=$?
check "no clinker for field-less scene" '[ $rc -eq 2 ] && grep -q "no local clinker ratio" "$T/err"'
printf 'specimen,material,clinker_ratio,cycles_to_failure\na,uhpc,0.1,10\nb,uhpc,0.2,20\n' > "$T/sp.csv"
"$UHPC" damage-map fit "$T/sp.csv" --out "$T/fitmap.json" --device tpu 2>"$T/err"; rc=$?
check "fit: bad --device exit 2" '[ $rc -eq 2 ] && grep -q -F -- "expected cpu, gpu or auto" "$T/err" && [ ! -e "$T/fitmap.json" ] && [ ! -e "$T/fitmap.json.runs" ]'
for v in abc 1; do
  "$UHPC" damage-map fit "$T/sp.csv" --out "$T/fitmap.json" --tol-delta $v 2>"$T/err"; rc=$?
  check "fit: bad --tol-delta $v exit 2" '[ $rc -eq 2 ] && grep -q -F -- "uhpc damage-map fit: error: --tol-delta must be in (0, 1)" "$T/err" && [ ! -e "$T/fitmap.json" ] && [ ! -e "$T/fitmap.json.runs" ]'
done
"$UHPC" damage-map fit --keep-runs --help >"$T/h" 2>"$T/err"; rc=$?
check "fit: --help exit 0, usage on stdout" '[ $rc -eq 0 ] && grep -q "^usage: uhpc damage-map fit SPECIMENS.csv" "$T/h" && [ ! -s "$T/err" ]'
"$UHPC" damage-map "$T/s.h5" --out "$T/s6.h5" --work "$T/w" 2>"$T/err"; rc=$?
check "--work not a damage-map option" '[ $rc -eq 2 ] && grep -q -F -- "uhpc damage-map: error: bad option" "$T/err" && [ ! -e "$T/s6.h5" ]'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
