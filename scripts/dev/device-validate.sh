#!/usr/bin/env bash
# Usage (device run, carry [".dev"]): bash scripts/dev/device-validate.sh
# Runs on the GPU machine from the repository root with the bundle of scripts/dev/device-bundle.sh
# carried as .dev/ (docs/gpu.md): solver and imaging parity, fatigue CPU vs GPU, an 8000 x 8000
# segment on the GPU, the paper preset pack and the GPU solver benchmarks. Set UHPC_SHARED to a
# copy of ../shared (carried under .dev/shared) for the real BSE images.
set -uo pipefail
R=$PWD
. "$R/scripts/dev/device-env.sh"
export UHPC_SHARED=$R/.dev/shared
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader; nproc
ldd $U | grep -E "cufft|not found"
mkdir -p /tmp/t && cd /tmp/t
echo "== solver parity"; gpu_parity
echo "== imaging parity"; timeout 80 $R/.dev/bin/test_gpu_imaging 2>&1 | grep -E "nlm|bandpass|PASSED|FAILED|ERROR|LINE|SKIP" | head -20
echo "== fatigue N_f cpu vs gpu"; bash $R/scripts/dev/device-nf.sh "cpu:double gpu:double"
echo "== segment 8000x8000"
$U segment --synthetic big.tif --size 8000x8000 --seed 3 --quiet
for d in gpu; do
  /usr/bin/time -f "$d wall %e s, max RSS %M KB" timeout 90 $U segment big.tif --out seg_$d --device $d --quiet 2>&1 | tail -2
  python3 -c "import json;j=json.load(open('seg_$d/segment.json'));print('$d', 'clinker_ratio', j['clinker_ratio'], 'timings', j['timings_s'])"
done
cd $R
echo "== pack paper preset + bench"
/usr/bin/time -f "pack wall %e s, max RSS %M KB" timeout 150 $U pack --preset paper --meshes $R/data/grains --out /tmp/t/paper.h5 --quiet 2>&1 | tail -2
timeout 90 .dev/bin/bench_solver_gpu --scene /tmp/t/paper.h5 --steps 600 --cpu-steps 1 2>&1 | tail -8
timeout 40 .dev/bin/bench_solver_gpu --lattice 69 --steps 1000 --cpu-steps 0 2>&1 | tail -6
