# Usage: . scripts/dev/device-env.sh   (sourced by the other device-*.sh scripts; not run alone)
# Sourced by the scripts/dev/device-*.sh scripts on the GPU machine (repository root as working
# directory, bundle of scripts/dev/device-bundle.sh in .dev/): the bundle's libraries and the
# machine's cuFFT on the library path, the result folder, the uhpc binary.
R=${R:-$PWD}
CF=$(find /usr/local /usr/lib /opt -name "libcufft.so.12*" 2>/dev/null | head -1)
export LD_LIBRARY_PATH=$R/.dev/lib:$(dirname "${CF:-/x/y}")
OUT=${OUT:-/tmp/out}
mkdir -p "$OUT"
U=$R/.dev/bin/uhpc
# The solver parity test (test_gpu_parity, double and float outputs) and its summary lines.
gpu_parity() {
  timeout 150 "$R/.dev/bin/test_gpu_parity" 2>&1 |
    grep -E "parity|max rel|tau,|F_top|PASSED|FAILED|ERROR|LINE" | head -48
}
