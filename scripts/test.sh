#!/usr/bin/env bash
# The README's test command: install what is missing, build, run the whole default test suite.
#   scripts/test.sh             default suite (Release build in build/)
#   scripts/test.sh --sanitize  same unit tests built with -fsanitize=address,undefined (build-asan/)
#   scripts/test.sh --long      also the tests labelled "long" (validation runs)
set -euo pipefail
# OpenMP threads that spin while waiting are several times slower on a shared 2-core machine
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-passive}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/ensure-deps.sh"
mode=default
for a in "$@"; do
    case "$a" in
        --sanitize) mode=sanitize ;;
        --long) mode=long ;;
        *) echo "scripts/test.sh: unknown option $a" >&2; exit 2 ;;
    esac
done
case "$mode" in
    sanitize)
        export BUILD_DIR="$root/build-asan" BUILD_TYPE=Debug
        "$root/scripts/build.sh" -DUHPC_SANITIZE=ON -DUHPC_CUDA=OFF
        export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
        cd "$BUILD_DIR" && ctest --output-on-failure -L unit -j 2 ;;
    long)
        "$root/scripts/build.sh"
        cd "$root/build" && ctest --output-on-failure -j 2 ;;
    *)
        "$root/scripts/build.sh"
        cd "$root/build" && ctest --output-on-failure -LE long -j 2 ;;
esac
