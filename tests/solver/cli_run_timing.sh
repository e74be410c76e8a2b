#!/usr/bin/env bash
# uhpc run --json / --verbose: the timing breakdown (every phase present, non-negative, the
# phases summing to no more than the total) and static.max_steps stopping after exactly N steps.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }

"$UHPC" scene lattice --out "$T/s.h5" --specimen prism:0.96,0.96,1.92 --particle-diameter 0.48 --quiet
# 7 steps with a row every 5: rows end at steps 5 and 7, not 5 and 10
"$UHPC" run "$T/s.h5" --out "$T/r.h5" --set static.max_steps=7 --set output.output_every=5 \
    --json --verbose --quiet >"$T/j" 2>"$T/err"; rc=$?
check "run ok" '[ $rc -eq 0 ] && [ -f "$T/r.h5" ]'
check "--verbose prints the breakdown" 'grep -q "uhpc run: timing \[s\]: read .*first advance .*(5 steps), start-up .*total" "$T/err"'
python3 - "$T/j" >"$T/py" 2>&1 <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
t = j["timing"]
phases = ["read_s", "validate_s", "hash_s", "init_s", "neighbours_s", "forces_s",
          "dt_critical_s", "device_init_s", "first_advance_s", "loop_s", "download_s",
          "results_s"]
for k in phases + ["startup_s", "total_s"]:
    assert isinstance(t[k], float) and t[k] >= 0, (k, t.get(k))
s = sum(t[k] for k in phases)
assert s <= t["total_s"] * (1 + 1e-9), (s, t["total_s"])
before = sum(t[k] for k in phases[:9])
assert before <= t["startup_s"] * (1 + 1e-9) and t["startup_s"] <= t["total_s"], (before, t)
assert t["first_advance_steps"] == 5, t["first_advance_steps"]
assert t["read_s"] > 0 and t["total_s"] > 0
assert j["steps"] == 7, j["steps"]
assert abs(j["wall_seconds"] - t["total_s"]) < 1e-9
print("ok")
PY
check "json timing fields" 'grep -qx ok "$T/py" || { cat "$T/py"; false; }'
if command -v h5dump >/dev/null; then
    # rows at t = 5 dt and 7 dt (the summary's dt)
    h5dump -y -w 0 -m %.12e -d /timeseries/time_s "$T/r.h5" |
        awk '/^ *DATA [{]/ {n++; next} n == 1 && /}/ {exit} n == 1 {gsub(",", ""); print $1}' >"$T/ts"
    dt=$(sed -n 's/.*"dt_s": \([^,]*\),/\1/p' "$T/j")
    check "timeseries rows at steps 5 and 7" 'awk -v dt="$dt" '"'"'{r[NR] = $1 / dt} END {exit !(NR == 2 && r[1] > 4.999 && r[1] < 5.001 && r[2] > 6.999 && r[2] < 7.001)}'"'"' "$T/ts" || { cat "$T/ts"; false; }'
fi
# max_steps a multiple of output_every: unchanged, the rows every output_every steps
"$UHPC" run "$T/s.h5" --out "$T/q.h5" --set static.max_steps=10 --set output.output_every=5 \
    --json --quiet >"$T/j2"; rc=$?
check "max_steps 10 run ok" '[ $rc -eq 0 ] && grep -q "\"steps\": 10," "$T/j2"'
echo "cli_run_timing: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
