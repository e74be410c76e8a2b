#!/usr/bin/env bash
# The README's main job: install what is missing, build, run the image-to-model chain on the
# bundled example (data/example/pipeline.json) and print where the report is.
set -euo pipefail
# OpenMP threads that spin while waiting are several times slower on a shared 2-core machine
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-passive}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/ensure-deps.sh"
"$root/scripts/build.sh"
out="${UHPC_OUT:-$root/out/example}"
"$root/build/tools/uhpc" pipeline "$root/data/example/pipeline.json" --out "$out" "$@"
