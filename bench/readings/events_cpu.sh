#!/usr/bin/env bash
# model.events once_per_cycle against every_crossing on the 3 x 6 mm specimen of
# tests/solver/cli_readings.sh, for two cycle periods and two time steps (docs/validation.md).
# usage: bench/readings/events_cpu.sh BUILD_DIR OUT_DIR    (CPU, two runs at a time, 1 thread each)
set -u
[ $# -eq 2 ] || { sed -n 2,4p "$0" >&2; exit 2; }
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
U="$1/tools/uhpc"; T="$2"; G="$ROOT/data/grains"
mkdir -p "$T"
[ -f $T/u.h5 ] || $U pack --specimen cylinder:3,6 --grading sieve:0.8,1.2 --aggregate-fraction 0.2 \
    --packing-density 0.55 --meshes $G --out $T/u.h5 --quiet
one() { # EVENTS PERIOD DT TAG
    cat > $T/$4.json <<J
{"damping": 0.3, "dt": $3, "threads": 1, "model": {"name": "rybczynski2021", "events": "$1"},
 "bond": {"binder": {"delta_n": 3, "delta_s": 3}, "itz": {"delta_n": 3, "delta_s": 3}},
 "static": {"platen_speed": 1.0, "max_strain": 0.012, "stop_fraction": 0.8},
 "fatigue": {"reference_strength": "static", "s_upper": 0.8, "s_lower": 0.05,
             "cycle_period_s": $2, "max_cycles": 150},
 "output": {"peak_snapshots": false, "snapshot_fractions": false, "checkpoint_every": 0}}
J
    t0=$(date +%s)
    $U run $T/u.h5 --out $T/$4.h5 --protocol fatigue --params $T/$4.json --device cpu --quiet --json > $T/$4.out 2> $T/$4.err
    echo "$4 $1 period $2 dt $3: N_f $(grep -o '"cycles_to_failure": -\?[0-9]*' $T/$4.out | awk '{print $2}') cycles_done $(grep -o '"cycles_done": [0-9]*' $T/$4.out | awk '{print $2}') wall $(( $(date +%s) - t0 )) s" >> $T/results.txt
}
one every_crossing 2.5e-5 1e-8 e25 & one once_per_cycle 2.5e-5 1e-8 o25 & wait
one once_per_cycle 5e-5 1e-8 o50 & one once_per_cycle 2.5e-5 5e-9 o25dt & wait
one every_crossing 5e-5 1e-8 e50 & one every_crossing 2.5e-5 5e-9 e25dt & wait
