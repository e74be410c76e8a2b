#!/usr/bin/env bash
# Fatigue parity: N_f of one small fatigue run that fails, on each DEVICE:OUTPUTS
# variant, a line each. The case is docs/validation.md 1c's: the `small` preset (6,042
# particles) with data/model/uhpc_compression_fatigue.json, S = 0.80 / 0.05 of 187.3 MPa, 5e-5 s
# cycles, dt 1e-8 s (N_f = 6 on the CPU, 30,200 steps; about 70 s on 16 cores, 3 s on an H100).
# Called by device-paper.sh (nf stage) and device-validate.sh; per-cycle results under $OUT.
# Usage (device run, carry [".dev"]): bash scripts/dev/device-nf.sh [VARIANTS]
#   VARIANTS: space-separated DEVICE:OUTPUTS[:FORCES] (FORCES gather or atomic, gpu_forces),
#   default "gpu:double gpu:float cpu:double".
set -uo pipefail
R=${R:-$PWD}
. "$R/scripts/dev/device-env.sh"
mkdir -p /tmp/s && cd /tmp/s || exit 1
[ -f small.h5 ] || $U pack --preset small --meshes "$R/data/grains" --out small.h5 --quiet
python3 - "$R/data/model/uhpc_compression_fatigue.json" <<'PY'
import json, sys
p = json.load(open(sys.argv[1]))
p.update(dt=1e-8, fatigue={"s_upper": 0.8, "s_lower": 0.05, "reference_strength_pa": 187.3e6,
                           "cycle_period_s": 5e-5, "max_cycles": 30},
         output={"snapshot_fractions": False, "checkpoint_every": 0, "checkpoint_minutes": 0})
for o in ("double", "float"):
    for f in ("gather", "atomic"):
        json.dump(dict(p, gpu_outputs=o, gpu_forces=f), open("f_%s_%s.json" % (o, f), "w"))
PY
for v in ${1:-gpu:double gpu:float cpu:double}; do
  IFS=: read -r d o f <<< "$v"; f=${f:-gather}; n=s_${d}_${o}_$f
  timeout 200 $U run small.h5 --out $n.h5 --protocol fatigue --params f_${o}_$f.json --device $d --json --quiet > $OUT/$n.json 2> $OUT/$n.err
  echo "$d $o $f rc=$? $(grep -E '"(cycles_to_failure|failed|steps|wall_seconds)"' $OUT/$n.json | tr -d '\n ')"; tail -2 $OUT/$n.err
  [ -f $n.h5 ] && cp $n.h5 $OUT/
done
