#!/usr/bin/env bash
# Quasi-static indicators of a fatigue run (kinetic / elastic energy and top / bottom force
# imbalance at the upper load): a cycle of ~4 wave transits of a small lattice is dynamic and
# warned about by uhpc run (also with --quiet) and uhpc report run; one of ~200 transits is not.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
"$UHPC" scene lattice --out "$T/s.h5" --specimen prism:0.96,0.96,1.92 --particle-diameter 0.48 --quiet
params() { echo "{\"damping\": 0.2, \"fatigue\": {\"reference_strength_pa\": 1e6, \"max_cycles\": 2, \"cycle_period_s\": $1}, \"output\": {\"output_every\": 50}}" > "$T/p$2.json"; }
params 2e-6 short; params 1e-4 long
for k in short long; do
    "$UHPC" run "$T/s.h5" --out "$T/$k.h5" --protocol fatigue --params "$T/p$k.json" --threads 1 --quiet >"$T/$k.out" 2>"$T/$k.err"
    check "$k run ok" '[ $? -eq 0 ] && [ -f "$T/$k.h5" ]'
    "$UHPC" report run "$T/$k.h5" --out "$T/rep$k" --quiet 2>"$T/rep$k.err"
    check "$k report ok" '[ $? -eq 0 ] && [ -f "$T/rep$k/run.html" ]'
    check "$k cycles.csv has the indicators" 'head -1 "$T/rep$k/cycles.csv" | grep -q "ke_over_elastic_at_peak,force_imbalance_at_peak,ke_over_elastic_cycle_max,force_imbalance_cycle_max"'
    if command -v h5dump >/dev/null; then
        check "$k results /cycles and /summary hold them" 'h5dump -d /cycles/force_imbalance_at_peak "$T/$k.h5" >/dev/null 2>&1 && h5dump -a /summary/force_imbalance_at_peak_worst "$T/$k.h5" >/dev/null 2>&1 && h5dump -a /summary/ke_over_elastic_at_peak_worst "$T/$k.h5" >/dev/null 2>&1'
    fi
done
# column 12 = force_imbalance_at_peak, 11 = ke_over_elastic_at_peak
maxcol() { awk -F, -v c="$2" 'NR > 1 && $c > m { m = $c } END { print m + 0 }' "$1"; }
imb_s=$(maxcol "$T/repshort/cycles.csv" 12); imb_l=$(maxcol "$T/replong/cycles.csv" 12)
ke_l=$(maxcol "$T/replong/cycles.csv" 11)
check "short cycle: imbalance at the peak above 5 % ($imb_s)" 'awk -v v="$imb_s" "BEGIN { exit !(v > 0.05) }"'
check "long cycle: imbalance and KE/EE at the peak below 5 % ($imb_l, $ke_l)" 'awk -v a="$imb_l" -v b="$ke_l" "BEGIN { exit !(a < 0.05 && b < 0.05 && a > 0) }"'
check "short cycle: uhpc run warns on stderr despite --quiet" 'grep -q "warning: not quasi-static" "$T/short.err"'
check "short cycle: run.json and run.html warn" 'grep -q "not quasi-static" "$T/repshort/run.json" && grep -q "not quasi-static" "$T/repshort/run.html"'
check "short cycle: run.json has the worst values" 'grep -q "\"force_imbalance_at_peak_worst\"" "$T/repshort/run.json" && grep -q "\"cycle_period_wave_transits\"" "$T/repshort/run.json"'
check "long cycle: no warning anywhere" '! grep -q "quasi-static" "$T/long.err" && ! grep -q "not quasi-static" "$T/replong/run.json" && ! grep -q "not quasi-static" "$T/replong/run.html"'
check "run.html names a runout in words" 'grep -q "none (runout)" "$T/replong/run.html" && grep -q "data-flag=\"summary/failed\">no<" "$T/replong/run.html"'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
