#!/usr/bin/env bash
# Configure and build uhpc.
# Usage: scripts/build.sh [--build-dir DIR] [--type Release|Debug|RelWithDebInfo] [--jobs N]
#                         [-- CMAKE_OPTION ...]
#   --build-dir DIR  build folder (default build/ in the repository)
#   --type T         CMAKE_BUILD_TYPE (default Release)
#   --jobs N         parallel build jobs (default: the number of cores, nproc)
#   after --, or any argument starting with -D: passed to cmake (e.g. -DUHPC_CUDA=ON)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build"; type=Release; jobs="$(nproc)"; cm=()
usage() { sed -n '3,8p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
    case "$1" in
        --build-dir) build="${2:?--build-dir needs a folder}"; shift 2 ;;
        --type) type="${2:?--type needs a build type}"; shift 2 ;;
        --jobs) jobs="${2:?--jobs needs a number}"; shift 2 ;;
        -h|--help) usage; exit 0 ;;
        --) shift; cm+=("$@"); break ;;
        -D*) cm+=("$1"); shift ;;
        *) echo "scripts/build.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    esac
done
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE="$type" "${cm[@]}" >/dev/null
cmake --build "$build" -j "$jobs"
