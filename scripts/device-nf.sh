#!/usr/bin/env bash
# Issue 6's fatigue parity: N_f of one small fatigue run (a 3.84 x 3.84 x 7.68 mm lattice prism,
# delta 1 on binder bonds, S_u = 0.8 of 40 MPa) on each DEVICE:OUTPUTS variant, printed a line
# each. Sourced settings from scripts/device-env.sh; called by device-paper.sh (nf stage) and
# device-validate.sh. Usage (device run, carry [".dev"]): bash scripts/device-nf.sh [VARIANTS]
#   VARIANTS: space-separated DEVICE:OUTPUTS, default "cpu:double gpu:double gpu:float".
set -uo pipefail
R=${R:-$PWD}
. "$R/scripts/device-env.sh"
mkdir -p /tmp/t && cd /tmp/t || exit 1
$U scene lattice --out f.h5 --specimen prism:3.84,3.84,7.68 --quiet
for v in ${1:-cpu:double gpu:double gpu:float}; do
  d=${v%%:*}; o=${v#*:}
  cat > p_$o.json <<J
{"damping": 0.3, "gpu_outputs": "$o",
 "bond": {"binder": {"sigma_yield": 6e6, "sigma_max": 60e6, "ratio_sigma_fat": 0.7, "delta_n": 1.0, "delta_s": 1.0}},
 "fatigue": {"reference_strength_pa": 40e6, "cycle_period_s": 4e-5, "max_cycles": 60},
 "output": {"output_every": 100, "checkpoint_every": 0}}
J
  timeout 60 $U run f.h5 --out fat_${d}_$o.h5 --protocol fatigue --params p_$o.json --device $d --json --quiet > fat_${d}_$o.json 2> fat_${d}_$o.err
  echo "$d $o rc=$? $(grep -E '"(cycles_to_failure|failed|steps|wall_seconds)"' fat_${d}_$o.json | tr -d '\n ')"; tail -2 fat_${d}_$o.err
done
