#!/usr/bin/env bash
# One 10-minute device command for the paper-scale checks (docs/gpu.md):
# CPU/GPU parity, the paper preset pack, a short benchmark, a static compression of the paper-
# scale specimen (its strength is the fatigue reference: "80% and 5% of the static strength of
# each simulated cylinder", Section 6), then the UHPC fatigue run at S_u/S_l = 0.80/0.05 with
# delta = 3 on binder and ITZ bonds in the time that is left.
# Usage (device run, carry [".dev"]): bash scripts/dev/device-paper.sh [TOTAL_S] [STAGES] [REF_PA]
#   STAGES: any of parity,nf,bench,ncu,imaging,static,fatigue (default parity,bench,static,
#   fatigue); REF_PA: the fatigue reference strength when no static run precedes it in the same
#   command. nf: N_f of a small fatigue run on the CPU, the GPU and the GPU with float outputs.
#   UHPC_GPU_OUTPUTS=float|both: the static stage with gpu_outputs "float" (both: double, then
#   float) and UHPC_STATIC_PARAMS=FILE: its parameter file (default Table 4 with damping 0.3;
#   cal: data/model/uhpc_calibrated_strengths.json with the same static settings);
#   UHPC_GPU_FORCES=atomic: the static stage with gpu_forces "atomic".
set -uo pipefail
T0=$(date +%s); TOTAL=${1:-575}; STAGES=${2:-parity,bench,static,fatigue}; REFPA=${3:-198.12e6}
has() { [[ ",$STAGES," == *",$1,"* ]]; }
R=$PWD
. "$R/scripts/dev/device-env.sh"
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader; nproc
mkdir -p /tmp/t
has parity && echo "== parity" && gpu_parity
has nf && echo "== fatigue N_f: cpu, gpu, gpu with float outputs" && bash $R/scripts/dev/device-nf.sh
echo "== pack paper preset"
/usr/bin/time -f "pack wall %e s, max RSS %M KB" timeout 100 $U pack --preset paper --meshes $R/data/grains --out /tmp/t/paper.h5 --quiet 2>&1 | tail -1
if has bench; then echo "== bench"; timeout 100 $R/.dev/bin/bench_solver_gpu --scene /tmp/t/paper.h5 --steps 300 --cpu-steps 0 > /tmp/t/bench.txt 2>&1; tail -24 /tmp/t/bench.txt; cp /tmp/t/bench.txt $OUT/
SPS=$(awk '/gpu gather \(CSR\)/{print int($4)}' /tmp/t/bench.txt); fi; SPS=${SPS:-600}
if has ncu; then
  # hardware counters of the hot kernels (Nsight Compute; clocks left alone, device README):
  # 2 steps of one variant (UHPC_NCU_VARIANT, default the gather) after 10 warm-up steps, the
  # real DRAM bytes against the count
  echo "== ncu"; NCU=$(command -v ncu || ls /opt/nvidia/nsight-compute/*/ncu 2>/dev/null | head -1)
  # (UHPC_GPU_COND=0: Nsight Compute does not profile the kernels of a graph with conditional
  # nodes, so the rebuild chain runs as no-ops there)
  UHPC_GPU_COND=0 timeout 200 $NCU --clock-control none -k 'regex:k_bonds|k_gather|k_contacts|k_kick_drift|k_finish' \
    --launch-skip 40 --launch-count 10 --csv --print-units base --metrics \
gpu__time_duration.sum,dram__bytes_read.sum,dram__bytes_write.sum,lts__t_sector_hit_rate.pct,\
dram__throughput.avg.pct_of_peak_sustained_elapsed,sm__throughput.avg.pct_of_peak_sustained_elapsed,\
sm__warps_active.avg.pct_of_peak_sustained_active,lts__throughput.avg.pct_of_peak_sustained_elapsed,\
lts__t_sectors_op_read.sum,lts__t_sectors_op_write.sum,lts__t_sectors_op_atom.sum,lts__t_sectors_op_red.sum,\
lts__t_requests_op_red.sum,l1tex__t_sectors_pipe_lsu_mem_global_op_ld.sum,l1tex__t_requests_pipe_lsu_mem_global_op_ld.sum,\
l1tex__t_sector_hit_rate.pct,launch__registers_per_thread \
    $R/.dev/bin/bench_solver_gpu --scene /tmp/t/paper.h5 --steps 20 --only ${UHPC_NCU_VARIANT:-gather} > $OUT/ncu.csv 2> $OUT/ncu.err
  echo "rc=$?"; tail -3 $OUT/ncu.err; grep -E '"k_|"void' $OUT/ncu.csv | awk -F'","' '{print $5" | "$(NF-2)" | "$NF}' | head -60
fi
if has imaging; then
  echo "== imaging"; UHPC_IMG_QUICK=1 bash $R/scripts/dev/device-imaging.sh 2>&1 | tail -40
fi
if has static; then
SP=${UHPC_STATIC_PARAMS:-}
if [ -z "$SP" ]; then SP=/tmp/t/static_base.json; cat > $SP <<'J'
{"damping": 0.3,
 "static": {"platen_speed": 1.0, "max_strain": 0.008, "stop_fraction": 0.8, "max_steps": 75000},
 "output": {"output_every": 250, "peak_snapshots": false}}
J
elif [ "$SP" = cal ]; then SP=/tmp/t/static_cal.json
  python3 -c "import json,sys;p=json.load(open(sys.argv[1]));p.update(static={'platen_speed':1.0,'max_strain':0.008,'stop_fraction':0.8,'max_steps':75000},output={'output_every':250,'peak_snapshots':False});json.dump(p,open(sys.argv[2],'w'))" $R/data/model/uhpc_calibrated_strengths.json $SP
fi
case ${UHPC_GPU_OUTPUTS:-double} in both) OUTS="double float";; *) OUTS=${UHPC_GPU_OUTPUTS:-double};; esac
for o in $OUTS; do
  sfx=; [ $o = float ] && sfx=_f32
  python3 -c "import json,sys;p=json.load(open(sys.argv[1]));p['gpu_outputs']=sys.argv[2];p['gpu_forces']=sys.argv[4];json.dump(p,open(sys.argv[3],'w'))" $SP $o /tmp/t/static$sfx.json ${UHPC_GPU_FORCES:-gather}
  echo "== static (GPU, $o outputs, ${UHPC_GPU_FORCES:-gather} forces)"
  /usr/bin/time -f "static wall %e s, max RSS %M KB" timeout 170 $U run /tmp/t/paper.h5 --out /tmp/t/static$sfx.h5 --params /tmp/t/static$sfx.json --device gpu --json > $OUT/static_paper$sfx.json 2> /tmp/t/static$sfx.err
  echo "rc=$?"; grep -v "^\s*$" /tmp/t/static$sfx.err | tail -4; cat $OUT/static_paper$sfx.json | tr -d '\n' | head -c 1800; echo
  [ -f /tmp/t/static$sfx.h5 ] && [ $(stat -c %s /tmp/t/static$sfx.h5) -lt 15000000 ] && cp /tmp/t/static$sfx.h5 $OUT/static_paper$sfx.h5
done
fi
has fatigue || { ls -la $OUT; exit 0; }
LEFT=$(( TOTAL - ($(date +%s) - T0) - 15 ))
echo "== fatigue (GPU), ${LEFT} s left"
# the cycles that fit: 12,500 steps per 5e-5 s cycle at 4e-9 s, 85 % of the benchmark's speed
MAXC=$(( LEFT * SPS * 85 / 100 / 12500 - 1 )); [ $MAXC -lt 2 ] && MAXC=2
echo "steps/s $SPS -> max_cycles $MAXC"
REF='"reference_results": "/tmp/t/static.h5"'
[ -f /tmp/t/static.h5 ] || REF="\"reference_strength_pa\": $REFPA"
cat > /tmp/t/fat.json <<J
{"damping": 0.3,
 "bond": {"binder": {"delta_n": 3, "delta_s": 3}, "itz": {"delta_n": 3, "delta_s": 3}},
 "fatigue": {"s_upper": 0.80, "s_lower": 0.05, $REF, "cycle_period_s": 5e-5, "max_cycles": $MAXC},
 "output": {"snapshot_fractions": false, "checkpoint_every": 0, "checkpoint_minutes": 0}}
J
/usr/bin/time -f "fatigue wall %e s, max RSS %M KB" timeout $LEFT $U run /tmp/t/paper.h5 --out /tmp/t/fat.h5 --protocol fatigue --params /tmp/t/fat.json --device gpu --json > $OUT/fat_paper.json 2> $OUT/fat_paper.err
echo "rc=$?"; grep -v "^\s*$" $OUT/fat_paper.err | tail -30; cat $OUT/fat_paper.json | tr -d '\n' | head -c 2500; echo
[ -f /tmp/t/fat.h5 ] && [ $(stat -c %s /tmp/t/fat.h5) -lt 15000000 ] && cp /tmp/t/fat.h5 $OUT/fat_paper.h5
ls -la $OUT
