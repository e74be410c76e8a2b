#!/usr/bin/env bash
# uhpc stitch benchmark (docs/benchmarks.md): a ROWS x COLS grid of TILE^2 tiles with
# 20 % overlap, +-30 px jitter and noise 6, cut from a synthetic BSE image, stitched with THREADS
# threads; per-step time and peak memory (bench_stitch), then the whole `uhpc stitch` command under
# /usr/bin/time. Usage: bench/bench_stitch.sh [BUILD_DIR] [ROWS] [COLS] [TILE] [THREADS]
set -euo pipefail
B="${1:-build}"; R="${2:-5}"; C="${3:-5}"; TS="${4:-2048}"; TH="${5:-2}"
W="$(mktemp -d "${TMPDIR:-/tmp}/bench_stitch.XXXXXX")"; trap 'rm -rf "$W"' EXIT
echo "generating ${R}x${C} tiles of ${TS}^2 in $W"
"$B/tests/stitch_mktiles" "$W/tiles" "$R" "$C" "$TS" 0.2 snake-row 30 6 1
export OMP_WAIT_POLICY=passive
"$B/bench/bench_stitch" "$W/tiles" "$R" "$C" snake-row 0.2 "$TH" "$W/m.tif"
/usr/bin/time -f "uhpc stitch total: %e s wall, %M KiB max RSS" \
    "$B/tools/uhpc" stitch "$W/tiles" --grid "${R}x${C}" --order snake-row --threads "$TH" \
    --out "$W/out" --quiet
ls -l "$W/out/mosaic.tif" | awk '{printf "mosaic.tif: %.1f MiB\n", $5 / 1048576}'
