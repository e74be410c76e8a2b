#!/usr/bin/env bash
# Paper-scale UHPC fatigue run on the GPU (issue 6's target): pack the paper preset, then a
# force-controlled cyclic compression at S_u/S_l = 0.80/0.05 with delta_n = delta_s = 3 on the
# binder and ITZ bonds (Table 5's UHPC delta 3 case), data/example/params-paper.json otherwise.
# Usage (device run, carry [".dev"]): bash scripts/device-fatigue.sh REF_STRENGTH_PA MAX_CYCLES LIMIT_S
set -uo pipefail
R=$PWD
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"
CF=$(find /usr/local /usr/lib /opt -name "libcufft.so.12*" 2>/dev/null | head -1)
export LD_LIBRARY_PATH=$R/.dev/lib:$(dirname "${CF:-/x/y}")
U=$R/.dev/bin/uhpc
REF=${1:-198.12e6}; MAXC=${2:-40}; LIM=${3:-520}
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
mkdir -p /tmp/t
/usr/bin/time -f "pack wall %e s" timeout 150 $U pack --preset paper --meshes $R/data/grains --out /tmp/t/paper.h5 --quiet 2>&1 | tail -1
cat > /tmp/t/fat.json <<J
{"damping": 0.3,
 "bond": {"binder": {"delta_n": 3, "delta_s": 3}, "itz": {"delta_n": 3, "delta_s": 3}},
 "fatigue": {"s_upper": 0.80, "s_lower": 0.05, "reference_strength_pa": $REF,
             "cycle_period_s": 5e-5, "max_cycles": $MAXC},
 "output": {"snapshot_fractions": false, "checkpoint_every": 0}}
J
cat /tmp/t/fat.json
/usr/bin/time -f "fatigue wall %e s, max RSS %M KB" timeout $LIM $U run /tmp/t/paper.h5 --out /tmp/t/fat_paper.h5 --protocol fatigue --params /tmp/t/fat.json --device gpu --json > $OUT/fat_paper.json 2> $OUT/fat_paper.err
echo "rc=$?"; grep -v "^\s*$" $OUT/fat_paper.err | tail -25; head -c 2500 $OUT/fat_paper.json; echo
f=/tmp/t/fat_paper.h5; [ -f $f ] && ls -la $f && [ $(stat -c %s $f) -lt 15000000 ] && cp $f $OUT/
ls -la $OUT
