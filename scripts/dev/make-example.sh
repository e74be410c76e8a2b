#!/usr/bin/env bash
# Regenerate the bundled example images (data/example/images) with uhpc's own synthetic BSE
# generator: known phase areas, noise sigma 20, a smooth brightness gradient. The images are
# made by the project, so they carry no third-party licence. Usage: scripts/dev/make-example.sh [uhpc]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
U="${1:-$root/build/tools/uhpc}"
d="$root/data/example/images"
mkdir -p "$d"
# specimen  pore,aggregate,clinker  seed   (UHPC has sand; the binder section shows none)
while read -r name frac seed; do
    "$U" segment --synthetic "$d/$name.tif" --size 512x512 --fractions "$frac" --seed "$seed" --quiet
done <<'LIST'
U1 0.02,0.30,0.055 11
U2 0.02,0.30,0.085 12
U3 0.02,0.30,0.115 13
B1 0.02,0.02,0.070 21
B2 0.02,0.02,0.100 22
B3 0.02,0.02,0.130 23
LIST
ls -la "$d"
