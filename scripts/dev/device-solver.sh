#!/usr/bin/env bash
# GPU solver checks on the device machine (docs/gpu.md): parity, the paper-scale benchmark
# (optionally against an older benchmark binary carried as .dev/bin/bench_solver_gpu.old), Nsight
# Compute counters of the step kernels, and a paper-scale static compression run.
# Usage (device run, carry [".dev"]): bash scripts/dev/device-solver.sh [static-seconds]
set -uo pipefail
R=$PWD
. "$R/scripts/dev/device-env.sh"
B=$R/.dev/bin/bench_solver_gpu
ST=${1:-300}
nvidia-smi --query-gpu=name,driver_version,clocks.max.sm,clocks.max.mem --format=csv,noheader; nproc
mkdir -p /tmp/t
echo "== parity"; gpu_parity
echo "== pack paper preset"
/usr/bin/time -f "pack wall %e s, max RSS %M KB" timeout 150 $U pack --preset paper --meshes $R/data/grains --out /tmp/t/paper.h5 --quiet 2>&1 | tail -1
if [ -x $R/.dev/bin/bench_solver_gpu.old ]; then
  echo "== bench, previous layout"; timeout 60 $R/.dev/bin/bench_solver_gpu.old --scene /tmp/t/paper.h5 --steps 600 --cpu-steps 0 2>&1 | tail -7
fi
echo "== bench, this build"; timeout 120 $B --scene /tmp/t/paper.h5 --steps 1000 --cpu-steps 0 2>&1 | tail -9
NCU=$(command -v ncu || ls /usr/local/cuda*/bin/ncu /opt/nvidia/nsight-compute/*/ncu 2>/dev/null | head -1)
if [ -n "$NCU" ]; then
  echo "== ncu (one step's main kernels, paper scene, gather)"
  timeout 80 $NCU --clock-control none --graph-profiling node -k regex:"k_bonds|k_gather|k_contacts|k_kick_drift" \
    --launch-skip 40 --launch-count 4 --csv --metrics \
    gpu__time_duration.sum,dram__bytes_read.sum,dram__bytes_write.sum,lts__t_sector_hit_rate.pct,sm__warps_active.avg.pct_of_peak_sustained_active,launch__registers_per_thread \
    $B --scene /tmp/t/paper.h5 --steps 40 --cpu-steps 0 > $OUT/ncu.csv 2> $OUT/ncu.err
  python3 - "$OUT/ncu.csv" <<'P'
import csv,sys
rows=[r for r in csv.reader(open(sys.argv[1])) if len(r)>10]
h=rows[0]; k=h.index("Kernel Name"); m=h.index("Metric Name"); v=h.index("Metric Value"); u=h.index("Metric Unit")
for r in rows[1:]: print(f"{r[k][:14]:14s} {r[m]:55s} {r[v]:>14s} {r[u]}")
P
  tail -3 $OUT/ncu.err
fi
[ "$ST" -gt 0 ] || exit 0
echo "== static compression at paper scale (GPU, ${ST} s limit)"
cat > /tmp/t/static.json <<'J'
{"damping": 0.3,
 "static": {"platen_speed": 0.5, "max_strain": 0.008, "stop_fraction": 0.8, "max_steps": 150000},
 "output": {"output_every": 500, "peak_snapshots": false, "snapshot_fractions": false}}
J
/usr/bin/time -f "static wall %e s, max RSS %M KB" timeout $ST $U run /tmp/t/paper.h5 --out /tmp/t/static_paper.h5 --params /tmp/t/static.json --device gpu --json --quiet > $OUT/static_paper.json 2> $OUT/static_paper.err
echo "rc=$?"; tail -3 $OUT/static_paper.err; head -c 1500 $OUT/static_paper.json; echo
ls -la /tmp/t/static_paper.h5* 2>/dev/null
f=/tmp/t/static_paper.h5; [ -f $f ] && [ $(stat -c %s $f) -lt 15000000 ] && cp $f $OUT/
ls -la $OUT
