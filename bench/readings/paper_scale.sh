#!/usr/bin/env bash
# One Table 5 cell at paper scale (docs/validation.md, section 3): packs the paper preset (or its
# binder twin), runs the static test of that specimen and cycles it at S 0.80 / 0.05 of its own
# strength, with the reading cap.keep_force.current at a given model.stress_scale.
# usage: bench/readings/paper_scale.sh UHPC_BINARY OUT_DIR uhpc|binder STRESS_SCALE DELTA \
#            [CYCLE_PERIOD_S (2.32e-4)] [MAX_CYCLES (60)]
# Writes OUT_DIR/MATERIAL_dDELTA.h5 (+ .static.h5) and prints the run's JSON summary.
# A GPU with ~20 GB free; one run takes 2-6 min on an H100 (atomic sums).
set -eu
[ $# -ge 5 ] || { sed -n 2,7p "$0" >&2; exit 2; }
U=$1 O=$2 M=$3 SC=$4 D=$5 P=${6:-2.32e-4} MC=${7:-60}
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
case $M in uhpc) AF="" ;; binder) AF="--aggregate-fraction 0" ;; *) echo "material: uhpc|binder" >&2; exit 2 ;; esac
mkdir -p "$O"
[ -f "$O/$M.h5" ] || "$U" pack --preset paper $AF --meshes "$ROOT/data/grains" --out "$O/$M.h5" --quiet
cat > "$O/${M}_d$D.json" <<J
{"damping": 0.3, "dt": 1e-8, "deterministic": false,
 "model": {"softening": "cap", "shrink": "keep_force", "damage_base": "current", "stress_scale": $SC},
 "bond": {"binder": {"delta_n": $D, "delta_s": $D}, "itz": {"delta_n": $D, "delta_s": $D}},
 "static": {"platen_speed": 1.0, "max_strain": 0.012, "stop_fraction": 0.8},
 "fatigue": {"reference_strength": "static", "s_upper": 0.8, "s_lower": 0.05,
             "cycle_period_s": $P, "max_cycles": $MC},
 "output": {"peak_snapshots": false, "snapshot_fractions": false, "checkpoint_every": 0}}
J
"$U" run "$O/$M.h5" --out "$O/${M}_d$D.h5" --protocol fatigue --params "$O/${M}_d$D.json" \
    --device gpu --json
