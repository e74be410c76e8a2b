#!/usr/bin/env bash
# Usage: scripts/dev/model_bundle.sh   (then a device run with carry [".dev"] and "bash scripts/dev/model_device.sh")
# Collect the CPU build's uhpc and loop_gen with the shared libraries the device image lacks into
# .dev/ (see scripts/dev/device-bundle.sh, which does the same for the CUDA build).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
B="${BUILD_DIR:-$root/build}"
dev="$root/.dev"; rm -rf "$dev"; mkdir -p "$dev/bin" "$dev/lib" "$dev/tools"
bins=("$B/tools/uhpc" "$B/tests/loop_gen")
cp "${bins[@]}" "$dev/bin/"
cp "$B/tools/uhpc" "$dev/tools/uhpc"
for b in "${bins[@]}"; do ldd "$b" | awk '/=> \//{print $3}'; done | sort -u \
  | grep -Ev '/(libc|libm|libdl|libpthread|librt|libstdc\+\+|libgcc_s|ld-linux[^/]*)\.so' \
  | while read -r l; do cp -L "$l" "$dev/lib/"; done
du -sh "$dev"
