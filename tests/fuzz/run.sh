#!/usr/bin/env bash
# Build the libFuzzer targets with clang (ASan + UBSan, undefined behaviour fatal) from the few
# sources each needs and run each for a bounded time from its seed corpus; any crash, leak,
# undefined behaviour or timeout fails.
#   usage: tests/fuzz/run.sh [SECONDS per target, default 30] [TARGET...]
#   targets: cfg csv image mesh scene checkpoint (default: all)
#   FUZZ_KEEP=DIR keeps the binaries and the grown corpora in DIR (else a temporary folder);
#   FUZZ_ARGS adds libFuzzer options (e.g. FUZZ_ARGS=-runs=1000000 with SECONDS 0).
#   TMPDIR (default /dev/shm where writable) holds the input files; ASAN_OPTIONS is kept if set.
# The readers are built without OpenMP: a fuzz target is one thread, and libFuzzer's coverage
# and the leak checker then see one deterministic path per input.
set -euo pipefail
SECS="${1:-30}"
shift || true
TARGETS="${*:-cfg csv image mesh scene checkpoint}"
SRC="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
command -v clang >/dev/null || { echo "SKIP: clang not installed (Debian package clang)"; exit 0; }
if [ -n "${FUZZ_KEEP:-}" ]; then
    B="$FUZZ_KEEP"; mkdir -p "$B"
else
    B="$(mktemp -d)"; trap 'rm -rf "$B"' EXIT
fi
CC="clang"; CXX="clang++"
if command -v ccache >/dev/null; then CC="ccache clang"; CXX="ccache clang++"; fi
SAN="-g -O1 -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined"
INC="-I$SRC/include -I$SRC/tests/fuzz -I$SRC/solver -I$SRC/geometry $(pkg-config --cflags jansson hdf5 libtiff-4 libpng gsl)"
DEF='-D_GNU_SOURCE -Wno-unknown-pragmas'
CF="$SAN -std=c11 $INC $DEF"
# CGAL's ASCII OFF scanner reads face indices as doubles and casts them to size_t; uhpc checks the
# OFF face lines first (geometry/cgal_mesh.cpp, off_check), so no such cast is reached
CXF="$SAN -std=c++17 -O2 $INC $DEF -DCGAL_NDEBUG -DCGAL_DISABLE_ROUNDING_MATH_CHECK"
LIBS="$(pkg-config --libs jansson hdf5 libtiff-4 libpng gsl) -ljpeg -lz -lcrypto -lm"
CORE="core/error.c core/fileio.c core/progress.c core/config.c core/h5util.c core/scene.c
      core/scene_lattice.c core/xdmf.c core/export.c"
SOLVER="solver/sim.c solver/cpu_loop.c solver/gpu_stub.c solver/bond_registry.c solver/params.c
        solver/io.c solver/run.c solver/protocol_static.c solver/protocol_fatigue.c"
declare -A SRCS=(
    [cfg]="tests/fuzz/fuzz_cfg.c $CORE"
    [csv]="tests/fuzz/fuzz_csv.c $CORE report/csv.c"
    [image]="tests/fuzz/fuzz_image.c $CORE imaging/image_io.c imaging/stb_image_impl.c"
    [mesh]="tests/fuzz/fuzz_mesh.c $CORE geometry/mesh.c geometry/cgal_mesh.cpp"
    [scene]="tests/fuzz/fuzz_scene.c $CORE"
    [checkpoint]="tests/fuzz/fuzz_checkpoint.c $CORE $SOLVER"
)
# each source once, two compilers at a time
mkdir -p "$B/obj"
need=""
for t in $TARGETS; do need="$need ${SRCS[$t]}"; done
printf '%s\n' $need | sort -u | while read -r s; do
    o="$B/obj/$(echo "$s" | tr / _).o"
    case "$s" in
        *.cpp) echo "$CXX $CXF -c $SRC/$s -o $o" ;;
        *) echo "$CC $CF -c $SRC/$s -o $o" ;;
    esac
done | xargs -d '\n' -P 2 -I{} sh -c '{}'
for t in $TARGETS; do
    objs=""
    for s in ${SRCS[$t]}; do objs="$objs $B/obj/$(echo "$s" | tr / _).o"; done
    extra=""
    [ "$t" = mesh ] && extra="-lgmp -lmpfr"
    clang++ -fsanitize=fuzzer,address,undefined -o "$B/fuzz_$t" $objs $LIBS $extra
done
# inputs are written to a tmpfs where there is one (a file per execution); ASan's quarantine of
# 64 MB instead of 256 MB still holds several executions' frees, and spares the HDF5 targets
# (thousands of small allocations per execution) most of their page faults
if [ -z "${TMPDIR:-}" ] && [ -d /dev/shm ] && [ -w /dev/shm ]; then export TMPDIR=/dev/shm; fi
export ASAN_OPTIONS="${ASAN_OPTIONS:-quarantine_size_mb=64}"
fails=0
for t in $TARGETS; do
    mkdir -p "$B/corpus_$t"
    cp "$SRC/tests/fuzz/corpus/$t/"* "$B/corpus_$t/"
    echo "fuzz_$t: $SECS s"
    mkdir -p "$B/work_$t"
    start=$(date +%s)
    if ! (cd "$B/work_$t" && ../fuzz_$t -max_total_time="$SECS" -timeout=10 -rss_limit_mb=2048 \
        -max_len=4096 -print_final_stats=1 ${FUZZ_ARGS:-} "../corpus_$t" 2>"$B/log_$t"); then
        tail -40 "$B/log_$t"; echo "FAIL: fuzz_$t"; fails=$((fails + 1)); continue
    fi
    echo "fuzz_$t: $(grep -E '^stat::number_of_executed_units' "$B/log_$t" | awk '{print $2}') executions in $(($(date +%s) - start)) s, no crash"
done
[ "$fails" = 0 ] || { echo "fuzz: $fails target(s) failed"; exit 1; }
echo "fuzz: all targets clean"
