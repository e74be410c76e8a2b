#!/usr/bin/env bash
# Build and run bench_segment with the OpenCV comparison. Installs libopencv-photo-dev (Debian 12)
# when missing; OpenCV is a benchmark-only dependency and not part of scripts/deps-debian.txt.
# usage: bench/run_bench_segment.sh [bench_segment args, e.g. --size 8000 --threads 2]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build-bench}"
if ! dpkg -s libopencv-photo-dev >/dev/null 2>&1; then
  echo "installing libopencv-photo-dev (benchmark only)" >&2
  if [ "$(id -u)" -eq 0 ]; then apt-get install -y --no-install-recommends libopencv-photo-dev
  else sudo apt-get install -y --no-install-recommends libopencv-photo-dev; fi
fi
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DUHPC_BENCH_OPENCV=ON -DUHPC_CUDA=OFF >/dev/null
cmake --build "$build" -j "${JOBS:-2}" --target bench_segment
echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores visible; date: $(date -u +%F)"
OMP_NUM_THREADS="${OMP_NUM_THREADS:-2}" "$build/bench/bench_segment" "$@"
