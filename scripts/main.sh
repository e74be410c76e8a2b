#!/usr/bin/env bash
# The README's main job: install what is missing, build, run the image-to-model chain on the
# bundled example (data/example/pipeline.json) and print where the report is.
# Usage: scripts/main.sh [--out DIR] [other uhpc pipeline options, e.g. --verbose]
#   --out DIR  folder of the pipeline's results (default out/example in the repository)
set -euo pipefail
# OpenMP threads that spin while waiting are several times slower on a shared 2-core machine
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-passive}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="$root/out/example"; pass=()
while [ $# -gt 0 ]; do
    case "$1" in
        --out) out="${2:?--out needs a folder}"; shift 2 ;;
        --out=*) out="${1#--out=}"; shift ;;
        -h|--help) sed -n '4,5p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) pass+=("$1"); shift ;;
    esac
done
"$root/scripts/ensure-deps.sh"
"$root/scripts/build.sh"
"$root/build/tools/uhpc" pipeline "$root/data/example/pipeline.json" --out "$out" "${pass[@]}"
