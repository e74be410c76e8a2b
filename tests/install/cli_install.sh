#!/usr/bin/env bash
# cmake --install of this build into a fresh prefix; a C program outside the tree is built
# against it with pkg-config and with find_package(uhpc) (shared libraries when the build has
# them, and static), and every build runs it. Reuses the build tree: nothing is recompiled.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
BUILD="$(cd "$(dirname "$UHPC")/.." && pwd)"; HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
SRC="${UHPC_SOURCE:-$HERE/../..}"
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); return 1; fi; }
V=$(sed -n 's/^project(uhpc VERSION \([0-9.]*\).*/\1/p' "$SRC/CMakeLists.txt")
cmake --install "$BUILD" --prefix "$T/P" >"$T/inst" 2>&1; rc=$?
check "install ok" '[ $rc -eq 0 ]' || tail -5 "$T/inst"
check "installed command runs, version $V" '"$T/P/bin/uhpc" --version | grep -q "^uhpc $V "'
check "libraries and headers" '[ -f "$T/P/lib/libuhpc_core.a" ] && [ -f "$T/P/lib/libuhpc_solver.a" ] && [ -f "$T/P/include/uhpc/solver.h" ]'
check "uhpc.pc version $V" 'PKG_CONFIG_PATH="$T/P/lib/pkgconfig" pkg-config --modversion uhpc | grep -qx "$V"'
echo '{"damping": 0.2, "static": {"platen_speed": 0.5, "max_strain": 0.002}}' > "$T/p.json"
mkdir -p "$T/o1" "$T/o2"
SHARED=0; grep -q '^UHPC_SHARED:BOOL=ON' "$BUILD/CMakeCache.txt" && SHARED=1
needed() { readelf -d "$1" 2>/dev/null | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p'; }
if [ $SHARED -eq 1 ]; then
    L="$T/P/lib"; SOV=$(echo "$V" | awk -F. '$1 == 0 { print $1 "." $2; next } { print $1 }')
    for lib in core solver; do
        check "libuhpc_$lib.so -> .so.$SOV -> .so.$V" '[ "$(readlink "$L/libuhpc_$lib.so")" = "libuhpc_$lib.so.$SOV" ] && [ "$(readlink "$L/libuhpc_$lib.so.$SOV")" = "libuhpc_$lib.so.$V" ] && [ -f "$L/libuhpc_$lib.so.$V" ]'
        check "SONAME of libuhpc_$lib is libuhpc_$lib.so.$SOV" 'readelf -d "$L/libuhpc_$lib.so.$V" | grep -q "(SONAME).*\[libuhpc_$lib.so.$SOV\]"'
    done
    check "libuhpc_solver.so needs libuhpc_core.so.$SOV, found beside it" 'needed "$L/libuhpc_solver.so.$V" | grep -qx "libuhpc_core.so.$SOV" && readelf -d "$L/libuhpc_solver.so.$V" | grep -q "R.*PATH.*\[\$ORIGIN\]"'
else
    echo "cli_install: this build has no shared libraries (-DUHPC_SHARED=OFF); static only"
fi
# pkg-config: links the shared libraries when installed (run with LD_LIBRARY_PATH), else static
flags=$(PKG_CONFIG_PATH="$T/P/lib/pkgconfig" pkg-config --cflags --libs uhpc)
cc -std=c11 -o "$T/c1" "$HERE/consumer/consumer.c" $flags 2>"$T/cc1"; rc=$?
check "pkg-config build" '[ $rc -eq 0 ]' || cat "$T/cc1"
if [ $SHARED -eq 1 ]; then
    check "pkg-config consumer needs libuhpc_solver.so.$SOV" 'needed "$T/c1" | grep -qx "libuhpc_solver.so.$SOV"'
fi
LD_LIBRARY_PATH="$T/P/lib" "$T/c1" "$T/o1" "$T/p.json" >"$T/r1" 2>&1; rc=$?
check "pkg-config consumer runs" '[ $rc -eq 0 ] && grep -q "^version $V particles 16 bonds 28 strength_pa [0-9]" "$T/r1" && [ -f "$T/o1/res.h5" ] && [ -f "$T/o1/lat.xmf" ]' || cat "$T/r1"
# CMake package: uhpc::solver (shared when installed; CMake's RPATH finds it) and
# uhpc::solver_static
cmake -S "$HERE/consumer" -B "$T/cb" -DCMAKE_PREFIX_PATH="$T/P" -DCMAKE_BUILD_TYPE=Release >"$T/cm" 2>&1 &&
    cmake --build "$T/cb" >>"$T/cm" 2>&1; rc=$?
check "find_package(uhpc) build" '[ $rc -eq 0 ] && grep -q "uhpc_VERSION $V uhpc_SHARED_LIBS $SHARED" "$T/cm"' || tail -20 "$T/cm"
if [ $SHARED -eq 1 ]; then
    check "CMake consumer needs libuhpc_solver.so.$SOV" 'needed "$T/cb/consumer" | grep -qx "libuhpc_solver.so.$SOV"'
fi
check "CMake static consumer needs no uhpc library" '[ -x "$T/cb/consumer_static" ] && ! needed "$T/cb/consumer_static" | grep -q uhpc'
"$T/cb/consumer" "$T/o2" "$T/p.json" >"$T/r2" 2>&1; rc=$?
check "CMake consumer runs" '[ $rc -eq 0 ] && grep -q "^version $V particles 16" "$T/r2"' || cat "$T/r2"
mkdir -p "$T/o3"
"$T/cb/consumer_static" "$T/o3" "$T/p.json" >"$T/r3" 2>&1; rc=$?
check "CMake static consumer runs" '[ $rc -eq 0 ] && grep -q "^version $V particles 16" "$T/r3"' || cat "$T/r3"
check "all consumers agree" 'cmp -s "$T/r1" "$T/r2" && cmp -s "$T/r1" "$T/r3"'
# one version everywhere
check "CHANGELOG's newest entry is $V" '[ "$(grep -m1 -o "^## \[[0-9.]*\]" "$SRC/CHANGELOG.md")" = "## [$V]" ]'
check "CITATION.cff version $V" 'grep -qx "version: $V" "$SRC/CITATION.cff"'
check "CMake package version $V" 'grep -q "PACKAGE_VERSION \"$V\"" "$T/P/lib/cmake/uhpc/uhpcConfigVersion.cmake"'
# the libraries' C objects export uhpc_* symbols only (a CUDA build's gpu_backend.cu.o also
# carries the host stubs and registration code that nvcc generates for its kernels)
syms=$(nm -g --defined-only "$T/P/lib/libuhpc_core.a" "$T/P/lib/libuhpc_solver.a" |
    awk '/^$/ { next } /:$/ { cu = ($0 ~ /\.cu\.o:$/); next } !cu && NF == 3 && $3 !~ /^uhpc_/ { print $3 }')
check "only uhpc_ symbols exported" '[ -z "$syms" ]' || echo "$syms" | head
if [ $SHARED -eq 1 ] && "$T/P/bin/uhpc" --version | grep -q 'CUDA not built'; then
    # the shared libraries' dynamic symbols: uhpc_* and the linker's _init/_fini only
    dsyms=$(nm -D --defined-only "$L/libuhpc_core.so.$V" "$L/libuhpc_solver.so.$V" |
        awk '/^$/ || /:$/ { next } NF == 3 && $3 !~ /^uhpc_/ && $3 != "_init" && $3 != "_fini" { print $3 }')
    check "shared libraries export only uhpc_ symbols" '[ -z "$dsyms" ]' || echo "$dsyms" | head
fi
# the revision: cmake/uhpc_gitrev.cmake (run by every build) gives the tree's git describe, and
# the installed command reports what the last build generated. (A tree committed to after the
# last build is only noted: the build, not this test, is behind.)
if desc=$(git -C "$SRC" describe --tags --always --dirty --match 'v[0-9]*' 2>/dev/null) &&
    [ "$(cd "$(git -C "$SRC" rev-parse --show-toplevel)" && pwd -P)" = "$(cd "$SRC" && pwd -P)" ]; then
    cmake -DSRC="$SRC" -DOUT="$T/rev.h" -DREV= -P "$SRC/cmake/uhpc_gitrev.cmake" >/dev/null 2>&1
    check "build-time revision is git describe ($desc)" 'grep -qxF "#define UHPC_GIT_REV \"$desc\"" "$T/rev.h"' || cat "$T/rev.h"
fi
built=$(sed -n 's/^#define UHPC_GIT_REV "\(.*\)"$/\1/p' "$BUILD/generated/uhpc_gitrev.h" 2>/dev/null)
check "uhpc --version names the built revision ($built)" '[ -n "$built" ] && "$T/P/bin/uhpc" --version | grep -qF "(git $built,"'
[ -n "${desc:-}" ] && [ "$built" != "$desc" ] &&
    echo "cli_install: note: built at $built, the tree is now $desc (rebuild to update)"
echo "cli_install: $pass passed, $fail failed"
[ $fail -eq 0 ]
