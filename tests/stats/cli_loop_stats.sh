#!/usr/bin/env bash
# uhpc loop (statistical loop) CLI: the stored factor set (run-outs, a string column with a
# hidden effect) from another working directory: every output, the effect found and named a
# statistical term, errors before / after; bad inputs exit 2 with a message naming the file and
# leave no output; model-only options without --model are refused.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
SRC="${UHPC_SOURCE:-$(cd "$(dirname "$0")/../.." && pwd)}"
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
cd "$T" || exit 1
"$UHPC" loop "$SRC/tests/stats/ref/factor.csv" --out "$T/o" --terms s_max,material > "$T/out"; rc=$?
cat "$T/out"
check "runs from another directory" '[ $rc -eq 0 ]'
for f in loop.json loop.html residuals.csv; do check "writes $f" '[ -s "$T/o/$f" ]'; done
check "36 specimens, 9 run-outs" 'grep -q "\"n_specimens\": 36" "$T/o/loop.json" && grep -q "\"n_runouts\": 9" "$T/o/loop.json"'
check "curing found" 'grep -q "\"column\": \"curing\"" "$T/o/loop.json" && grep -q "+ curing" "$T/out"'
check "named a statistical term" 'grep -q "\"kind\": \"statistical term\"" "$T/o/loop.json"'
check "no model baseline without --model" 'grep -q "\"model_baseline\": null" "$T/o/loop.json"'
check "residual rows" '[ $(wc -l < "$T/o/residuals.csv") -eq 37 ]'
python3 - "$T/o/loop.json" <<'PY' || { echo "FAIL: loop.json content"; fail=$((fail+1)); }
import json, sys
j = json.load(open(sys.argv[1]))
assert j["cv_rmse_after"] < j["cv_rmse_before"], "LOO error did not fall"
assert j["after"]["censored_loglik"] > j["statistical_baseline"]["censored_loglik"]
e = j["effects"][0]
assert e["p_value_holm"] < 0.05 and e["ci95_low"] < e["estimate"] < e["ci95_high"]
assert j["not_found"] and all(c["p_value_holm"] >= 0.05 or c["effect_sd_log10_cycles"] < 0.05
                              for c in j["not_found"])
PY
# the simulation-model baseline beside the statistical one, from stored runs (--no-runs; the
# response was computed by the command in docs/loop.md, "Simulation-model baseline")
cp "$SRC/tests/stats/ref/model_response.json" "$T/resp.json"
"$UHPC" loop "$SRC/tests/stats/ref/blind_covariate_1000.csv" --out "$T/m" --model --no-runs \
  --response "$T/resp.json" --delta-levels 1.5,2.5,3.5 --check 0 > "$T/mout" 2>&1; rc=$?
cat "$T/mout"
check "--model from another directory (default parameters found)" '[ $rc -eq 0 ] && [ -s "$T/m/model/loop.json" ] && [ -s "$T/m/loop.json" ]'
check "model worse: said with both numbers" 'grep -q "simulation-model baseline is worse than the statistical one (LOO 0.414 vs 0.3124" "$T/m/loop.json"'
check "effects searched on the statistical baseline" 'grep -q "\"searched_on\": \"statistical\"" "$T/m/loop.json" && grep -q "+ pore_fraction" "$T/mout"'
check "lives outside the simulated range: a warning" 'grep -q "7 of 36 measured failures lie outside" "$T/mout" && grep -q "\"warning\": \"7 of 36" "$T/m/loop.json"'
# without the transfer (log10 N = a + o [uhpc] + b log10 N_sim): the bare model, far worse
cp "$SRC/tests/stats/ref/model_response.json" "$T/resp0.json"
"$UHPC" loop "$SRC/tests/stats/ref/blind_covariate_1000.csv" --out "$T/m0" --model --no-runs \
  --response "$T/resp0.json" --delta-levels 1.5,2.5,3.5 --check 0 --no-transfer > "$T/mout0" 2>&1
check "--no-transfer: both numbers" 'grep -q "simulation-model baseline is worse than the statistical one (LOO 1.548 vs 0.3124" "$T/m0/loop.json"'
check "--no-transfer: lives outside the simulated range" 'grep -q "\"warning\": \"25 of 36" "$T/m0/loop.json"'
check "transfer: slope and intercept with standard errors, LOO below the bare model's" 'python3 - "$T/m/loop.json" "$T/m0/loop.json" <<PY
import json, math, sys
a, b = (json.load(open(p))["model_baseline"] for p in sys.argv[1:3])
se = a["standard_errors"]
assert "transfer_slope" in a["parameters"] and "transfer_slope" not in b["parameters"]
assert all(se[k] is not None and 0 < se[k] < 1 for k in ("transfer_slope", "log10_life_offset"))
assert a["cv_rmse_log10_cycles"] < 0.5 * b["cv_rmse_log10_cycles"]
PY'
bad() { # name, csv text, expected message fragment, extra options
  msg="$3"; printf "$2" > "$T/$1.csv"
  "$UHPC" loop "$T/$1.csv" --out "$T/out_$1" $4 2>"$T/err"; rc=$?
  check "$1: exit 2" '[ $rc -eq 2 ]'
  check "$1: message" 'grep -q -F -- "$msg" "$T/err"'
  check "$1: no output" '[ ! -e "$T/out_$1" ]'
}
bad nocycles 's_max,life\n0.8,100\n0.7,1000\n' "$T/nocycles.csv: no column cycles_to_failure" ""
bad negative 's_max,cycles_to_failure\n0.8,100\n0.7,-3\n' "$T/negative.csv: line 3: cycles_to_failure = \"-3\" must be a positive number" ""
bad runout 's_max,cycles_to_failure,runout\n0.8,100,0\n0.7,300,yes\n' 'runout = "yes" must be 0 or 1' ""
bad hole 's_max,cycles_to_failure,age\n0.8,100,3\n0.7,300,\n' 'line 3: missing value in column age' ""
bad nosmax 'load,cycles_to_failure\n0.8,100\n0.7,300\n0.75,200\n' 'no numeric column s_max' ""
bad fewfail 's_max,cycles_to_failure\n0.8,100\n0.7,300\n' '2 failures for 2 coefficients' ""
bad badterm 's_max,cycles_to_failure\n0.8,100\n0.7,300\n0.75,200\n0.7,400\n' 'term "x:s_max": no column "x"' "--terms s_max,x:s_max"
bad separated 's_max,material,cycles_to_failure,runout\n0.8,a,100,0\n0.7,a,1000,0\n0.75,a,300,0\n0.85,a,50,0\n0.8,b,1000,1\n0.7,b,1000,1\n' 'no finite maximum (a level or range of a declared term with run-outs only?)' ""
bad modelopt 's_max,cycles_to_failure\n0.8,100\n' '--pack applies to the simulation-model baseline' "--pack p.json"
# one load level: no S-N slope to fit, the baseline is the mean life (an intercept); a covariate
# that carries the lives is still found
printf 's_max,cycles_to_failure,pore_fraction\n' > "$T/one.csv"
for i in 0 1 2 3 4 5 6 7 8 9 10 11; do
    awk -v i=$i 'BEGIN{p = 0.01 * i; printf "0.8,%.1f,%.2f\n", 10^(2.5 - 8 * p + 0.05 * ((i * 7) % 5 - 2)), p}' >> "$T/one.csv"
done
"$UHPC" loop "$T/one.csv" --out "$T/one" --quiet; rc=$?
check "one load level: runs, intercept-only baseline, s_max not tested as constant" '[ $rc -eq 0 ] && python3 -c "import json,sys; j=json.load(open(\"$T/one/loop.json\")); b=j[\"statistical_baseline\"]; sys.exit(not (b[\"terms\"] == [] and [c[\"name\"] for c in b[\"coefficients\"]] == [\"(Intercept)\"] and {\"column\": \"s_max\", \"why\": \"constant over the specimens\"} in j[\"columns_not_tested\"]))"'
check "one load level: pore_fraction added" 'python3 -c "import json,sys; j=json.load(open(\"$T/one/loop.json\")); sys.exit(not any(e[\"column\"] == \"pore_fraction\" for e in j[\"effects\"]))"'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
