#!/usr/bin/env bash
# Usage (device run, carry [".dev"]): [UHPC_BENCH=0] [UHPC_BENCH_ARGS="..."] bash scripts/dev/device-run.sh
# Runs on the GPU machine (see docs/gpu.md): parity test, then the solver benchmarks; prints a
# short table at the end and copies logs to $OUT.
set -uo pipefail
export LD_LIBRARY_PATH="$PWD/.dev/lib:${LD_LIBRARY_PATH:-}"
out="${OUT:-/tmp/out}"; mkdir -p "$out"
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$out/gpu.txt"
if [ -x .dev/bin/test_gpu_parity ]; then
    (cd /tmp && "$OLDPWD/.dev/bin/test_gpu_parity") 2>&1 | tee "$out/parity.txt"
fi
if [ -x .dev/bin/bench_solver_gpu ] && [ "${UHPC_BENCH:-1}" = 1 ]; then
    .dev/bin/bench_solver_gpu ${UHPC_BENCH_ARGS:-} 2>&1 | tee "$out/bench.txt"
fi
echo "== summary"
grep -hE "^(parity|max relative|F_top|bench|  )" "$out"/*.txt 2>/dev/null | tail -40
