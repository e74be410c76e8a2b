#!/usr/bin/env bash
# Build the CUDA path here (nvcc, sm_90) and collect what the GPU machine needs to run it into
# .dev/: the uhpc binary, the GPU test and benchmark binaries, and every shared library they load
# that the GPU machine's image does not have (HDF5, jansson, FFTW, ...). The CUDA runtime is
# linked statically, so only the driver (libcuda.so, present there) is needed.
# Usage: scripts/dev/device-bundle.sh   then   device run with carry [".dev"] and
#        command "bash scripts/dev/device-run.sh"
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BUILD_DIR="${BUILD_DIR:-$root/build-cuda}"
"$root/scripts/build.sh" --build-dir "$BUILD_DIR" -DUHPC_CUDA=ON
dev="$root/.dev"
rm -rf "$dev"; mkdir -p "$dev/bin" "$dev/lib"
bins=("$BUILD_DIR/tools/uhpc")
for t in test_gpu_parity test_gpu_imaging bench_solver_gpu bench_solver bench_atomics; do
    f=$(find "$BUILD_DIR" -name "$t" -type f -perm -u+x | head -1)
    [ -n "$f" ] && bins+=("$f")
done
cp "${bins[@]}" "$dev/bin/"
# libraries outside the base system (libc, libm, libstdc++, libgcc stay: the image has them)
for b in "${bins[@]}"; do
    ldd "$b" | awk '/=> \//{print $3}'
done | sort -u | grep -Ev '/(libc|libm|libdl|libpthread|librt|libresolv|libstdc\+\+|libgcc_s|ld-linux[^/]*)\.so' \
    | grep -v libcufft | while read -r l; do cp -L "$l" "$dev/lib/"; done
du -sh "$dev"
