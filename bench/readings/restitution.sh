#!/usr/bin/env bash
# restitution.sh UHPC_BINARY OUT JOBS [SEEDS] [RESTITUTIONS] [DELTAS]: model.name rybczynski2021
# on the 3 x 6 mm specimen of tests/solver/cli_readings.sh (seeds SEEDS, default "1 2 3 4"),
# UHPC and its binder twin, with the platen contact's dashpot platen_restitution in
# RESTITUTIONS (default "1 0.5 0.2") and delta in DELTAS (default "3"), 2.5e-5 s cycles, dt 1e-8,
# damping 0.3, at most 60 cycles (docs/validation.md, section 1); JOBS runs at a time, one CPU
# thread each. Run from the repository root; OUT/results.txt: material seed e delta N_f
# strength_MPa (N_f -1 = run-out).
[ $# -ge 3 ] || { sed -n 2,8p "$0" >&2; exit 2; }
U=$1; T=$2; J=$3; SEEDS=${4:-1 2 3 4}; ES=${5:-1 0.5 0.2}; DS=${6:-3}
mkdir -p "$T"
for s in $SEEDS; do
  "$U" pack --specimen cylinder:3,6 --grading sieve:0.8,1.2 --aggregate-fraction 0.2 \
      --packing-density 0.55 --meshes data/grains --seed $s --out "$T/uhpc$s.h5" --quiet --threads 1
  "$U" pack --specimen cylinder:3,6 --grading sieve:0.8,1.2 --aggregate-fraction 0 \
      --packing-density 0.55 --meshes data/grains --seed $s --out "$T/binder$s.h5" --quiet --threads 1
done
one() { # MATERIAL SEED E DELTA
  local tag=$1_s$2_e$3_d$4
  cat > "$T/$tag.json" <<J
{"damping": 0.3, "dt": 1e-8, "threads": 1, "platen_restitution": $3, "model": {"name": "rybczynski2021"},
 "bond": {"binder": {"delta_n": $4, "delta_s": $4}, "itz": {"delta_n": $4, "delta_s": $4}},
 "static": {"platen_speed": 1.0, "max_strain": 0.012, "stop_fraction": 0.8},
 "fatigue": {"reference_strength": "static", "s_upper": 0.8, "s_lower": 0.05,
             "cycle_period_s": 2.5e-5, "max_cycles": 60},
 "output": {"peak_snapshots": false, "snapshot_fractions": false, "checkpoint_every": 0}}
J
  "$U" run "$T/$1$2.h5" --out "$T/$tag.h5" --protocol fatigue --params "$T/$tag.json" \
      --device cpu --quiet --json > "$T/$tag.out" 2> "$T/$tag.err"
  echo "$1 $2 $3 $4 $(grep -o '"cycles_to_failure": -\?[0-9]*' "$T/$tag.out" | awk '{print $2}') $(grep -o '"reference_strength_pa": [0-9.e+]*' "$T/$tag.out" | awk '{printf "%.1f", $2 / 1e6}')" >> "$T/results.txt"
  rm -f "$T/$tag.h5" "$T/$tag.h5.static.h5"
}
export -f one; export U T
for s in $SEEDS; do for m in uhpc binder; do for e in $ES; do for d in $DS; do
  echo "$m $s $e $d"; done; done; done; done | xargs -P "$J" -L 1 bash -c 'one $0 $1 $2 $3'
sort "$T/results.txt"
