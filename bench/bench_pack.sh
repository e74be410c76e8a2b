#!/usr/bin/env bash
# Benchmark of `uhpc pack --preset paper` with the 33 VCCTL grain meshes (test-only data, docs/data.md): wall time, peak memory
# and the per-stage times/memory from the report. Run it once; it takes ~30 s on 2 cores.
#   bench/bench_pack.sh [BUILD_DIR] [THREADS]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build}"; threads="${2:-2}"
uhpc="$build/tools/uhpc"
meshes="$root/../shared/data/grains-vcctl"
[ -d "$meshes" ] || { echo "SKIP: $meshes not present"; exit 0; }
out="$(mktemp -d)"; trap 'rm -rf "$out"' EXIT
echo "machine: $(uname -srm), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
echo "date: $(date -u +%Y-%m-%dT%H:%M:%SZ)  load: $(cut -d' ' -f1-3 /proc/loadavg)  threads: $threads"
echo "command: OMP_NUM_THREADS=$threads uhpc pack --preset paper --meshes $meshes --out OUT/paper.h5 --quiet"
OMP_NUM_THREADS=$threads /usr/bin/time -f "wall %e s, user %U s, peak RSS %M kB" \
    "$uhpc" pack --preset paper --meshes "$meshes" --out "$out/paper.h5" --quiet
r="$out/paper.pack.json"
for k in particles bonds coordination timings_s peak_rss_mb_after_stage; do
    printf '%s: ' "$k"; tr -d '\n ' < "$r" | grep -o "\"$k\":{[^}]*}" | cut -d: -f2-
done
echo "scene file: $(du -h "$out/paper.h5" | cut -f1)"
