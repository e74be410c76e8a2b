#!/usr/bin/env bash
# cmake --install of this build into a fresh prefix; a C program outside the tree is built
# against it with pkg-config and with find_package(uhpc), and both builds run it.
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
# pkg-config
flags=$(PKG_CONFIG_PATH="$T/P/lib/pkgconfig" pkg-config --cflags --libs uhpc)
cc -std=c11 -o "$T/c1" "$HERE/consumer/consumer.c" $flags 2>"$T/cc1"; rc=$?
check "pkg-config build" '[ $rc -eq 0 ]' || cat "$T/cc1"
"$T/c1" "$T/o1" "$T/p.json" >"$T/r1" 2>&1; rc=$?
check "pkg-config consumer runs" '[ $rc -eq 0 ] && grep -q "^version $V particles 16 bonds 28 strength_pa [0-9]" "$T/r1" && [ -f "$T/o1/res.h5" ] && [ -f "$T/o1/lat.xmf" ]' || cat "$T/r1"
# CMake package
cmake -S "$HERE/consumer" -B "$T/cb" -DCMAKE_PREFIX_PATH="$T/P" -DCMAKE_BUILD_TYPE=Release >"$T/cm" 2>&1 &&
    cmake --build "$T/cb" >>"$T/cm" 2>&1; rc=$?
check "find_package(uhpc) build" '[ $rc -eq 0 ] && grep -q "uhpc_VERSION $V" "$T/cm"' || tail -20 "$T/cm"
"$T/cb/consumer" "$T/o2" "$T/p.json" >"$T/r2" 2>&1; rc=$?
check "CMake consumer runs" '[ $rc -eq 0 ] && grep -q "^version $V particles 16" "$T/r2"' || cat "$T/r2"
check "both consumers agree" 'cmp -s "$T/r1" "$T/r2"'
# one version everywhere
check "CHANGELOG's newest entry is $V" '[ "$(grep -m1 -o "^## \[[0-9.]*\]" "$SRC/CHANGELOG.md")" = "## [$V]" ]'
check "CITATION.cff version $V" 'grep -qx "version: $V" "$SRC/CITATION.cff"'
check "CMake package version $V" 'grep -q "PACKAGE_VERSION \"$V\"" "$T/P/lib/cmake/uhpc/uhpcConfigVersion.cmake"'
# the libraries' C objects export uhpc_* symbols only (a CUDA build's gpu_backend.cu.o also
# carries the host stubs and registration code that nvcc generates for its kernels)
syms=$(nm -g --defined-only "$T/P/lib/libuhpc_core.a" "$T/P/lib/libuhpc_solver.a" |
    awk '/^$/ { next } /:$/ { cu = ($0 ~ /\.cu\.o:$/); next } !cu && NF == 3 && $3 !~ /^uhpc_/ { print $3 }')
check "only uhpc_ symbols exported" '[ -z "$syms" ]' || echo "$syms" | head
echo "cli_install: $pass passed, $fail failed"
[ $fail -eq 0 ]
