#!/usr/bin/env bash
# The orderings the readings study reproduces (docs/validation.md, "Readings study"), at a scale
# CI can run: a 3 x 6 mm cylinder (~400 particles, aggregate fraction 0.2), each specimen cycled
# at 0.80 / 0.05 of its own static strength (fatigue.reference_strength = "static").
#  - model.name = rybczynski2021 (forces kept through a diameter reduction): a finite life at
#    delta = 3 and a run-out at delta = 8 (the life rises with delta, Table 5);
#  - model.name = printed (stresses kept): the specimen shakes down at delta = 3 (run-out).
# A change of the bond law, the kinematics or the protocols that breaks either fails here.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
G="${UHPC_SOURCE:-$(dirname "$0")/../..}/data/grains"
"$UHPC" pack --specimen cylinder:3,6 --grading sieve:0.8,1.2 --aggregate-fraction 0.2 \
    --packing-density 0.55 --meshes "$G" --out "$T/u.h5" --quiet || { echo "FAIL: pack"; exit 1; }
run() { # MODEL DELTA MAXC TAG
    cat > "$T/$4.json" <<J
{"damping": 0.3, "dt": 1e-8, "threads": 1, "model": {"name": "$1"},
 "bond": {"binder": {"delta_n": $2, "delta_s": $2}, "itz": {"delta_n": $2, "delta_s": $2}},
 "static": {"platen_speed": 1.0, "max_strain": 0.012, "stop_fraction": 0.8},
 "fatigue": {"reference_strength": "static", "s_upper": 0.8, "s_lower": 0.05,
             "cycle_period_s": 2.5e-5, "max_cycles": $3},
 "output": {"peak_snapshots": false, "snapshot_fractions": false, "checkpoint_every": 0}}
J
    "$UHPC" run "$T/u.h5" --out "$T/$4.h5" --protocol fatigue --params "$T/$4.json" \
        --device cpu --quiet --json > "$T/$4.out" 2> "$T/$4.err"
}
nf() { grep -o '"cycles_to_failure": -\?[0-9]*' "$T/$1.out" | awk '{print $2}'; }
run rybczynski2021 3 20 r3 & run rybczynski2021 8 20 r8 & run printed 3 12 p3 & wait
r3=$(nf r3); r8=$(nf r8); p3=$(nf p3)
echo "N_f: rybczynski2021 delta 3: ${r3:-?}, delta 8: ${r8:-?}; printed delta 3: ${p3:-?} (-1 = run-out)"
check "rybczynski2021, delta 3: fails within 20 cycles" '[ -n "$r3" ] && [ "$r3" -ge 2 ] && [ "$r3" -le 20 ]'
check "rybczynski2021, delta 8: runs out (life rises with delta)" '[ "$r8" = "-1" ]'
check "printed, delta 3: shakes down (run-out)" '[ "$p3" = "-1" ]'
check "the static reference was run first" '[ -f "$T/r3.h5.static.h5" ]'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
