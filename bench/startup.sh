#!/usr/bin/env bash
# Start-up of `uhpc run` on a scene: a static run of one step (static.max_steps=1, so the first
# advance is one step) with peak snapshots off, several times; prints per run the wall, user and
# system seconds of the process (/usr/bin/time), the load average before it, and the
# --verbose timing line (docs/run.md "Timing").
#   bench/startup.sh SCENE.h5 [BUILD_DIR] [DEVICE cpu|gpu] [THREADS] [RUNS]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
scene="$1"; build="${2:-$root/build}"; device="${3:-cpu}"; threads="${4:-1}"; runs="${5:-3}"
uhpc="$build/tools/uhpc"
out="$(mktemp -d)"; trap 'rm -rf "$out"' EXIT
echo '{"output": {"peak_snapshots": false}}' >"$out/p.json"
echo "machine: $(uname -srm), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
echo "date: $(date -u +%Y-%m-%dT%H:%M:%SZ)  commit: $(git -C "$root" rev-parse --short HEAD)  device: $device  threads: $threads"
echo "command: uhpc run $scene --out OUT/s.h5 --protocol static --params p.json --set static.max_steps=1 --device $device --threads $threads --verbose --quiet"
for r in $(seq "$runs"); do
    echo "run $r: load $(cut -d' ' -f1-3 /proc/loadavg)"
    /usr/bin/time -f "  process: wall %e s, user %U s, sys %S s, peak RSS %M kB" \
        "$uhpc" run "$scene" --out "$out/s.h5" --protocol static --params "$out/p.json" \
        --set static.max_steps=1 --device "$device" --threads "$threads" --verbose --quiet 2>&1 |
        sed 's/^uhpc run: /  /'
    rm -rf "$out/s.h5" "$out/s.xmf" "$out/s.h5.run"
done
