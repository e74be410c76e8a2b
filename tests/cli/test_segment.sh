#!/usr/bin/env bash
# uhpc segment CLI: synthetic image -> outputs and keys; batch csv; bad input -> clear message,
# exit 2, nothing left in the output folder.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
empty() { [ ! -e "$1" ] || [ -z "$(ls -A "$1")" ]; }

"$UHPC" segment --help >"$T/h"; check "help has example" 'grep -q "example" "$T/h"'
"$UHPC" segment --synthetic "$T/a.tif" --size 384x320 --seed 4 --quiet; rc=$?
check "synthetic written" '[ $rc -eq 0 ] && [ -f "$T/a.tif" ] && [ -f "$T/a.truth.json" ]'
"$UHPC" segment "$T/a.tif" --out "$T/o" --bandpass 3:200 --quiet --json >"$T/j"; rc=$?
check "segment ok" '[ $rc -eq 0 ]'
for f in segment.json labels.tif overlay.png histogram.png particles.csv; do
  check "output $f" '[ -s "$T/o/$f" ]'
done
for k in '"image"' '"width"' '"height"' '"pixel_size_um": null' '"area_fraction"' '"clinker_ratio"' \
         '"cluster_centers"' '"particles"' '"mean_equiv_diameter_px"' '"parameters"' '"timings_s"'; do
  check "json key $k" 'grep -q "$k" "$T/o/segment.json"'
done
check "stdout json = file" 'cmp -s <(grep -v "\"total\"\|_s\"\|\"nlm\":\|\"bandpass\":\|\"quantize\"\|\"kmeans\"\|\"particles\":\|\"sigma_estimate\"" "$T/j") <(grep -v "\"total\"\|_s\"\|\"nlm\":\|\"bandpass\":\|\"quantize\"\|\"kmeans\"\|\"particles\":\|\"sigma_estimate\"" "$T/o/segment.json")'
check "no temp files" '[ -z "$(ls -A "$T/o" | grep tmp)" ]'
"$UHPC" segment "$T/a.tif" --out "$T/o2" --bandpass 3:200 --pixel-size-um 0.7 --min-particle 5um2 --sigma auto --quiet; rc=$?
check "um2 and auto sigma" '[ $rc -eq 0 ] && grep -q "\"pixel_size_um\": 0.7" "$T/o2/segment.json" && grep -q immerkaer "$T/o2/segment.json"'

# batch: a directory with two images
mkdir "$T/in"; cp "$T/a.tif" "$T/in/a.tif"
"$UHPC" segment --synthetic "$T/in/b.tif" --size 300x300 --seed 5 --quiet
"$UHPC" segment "$T/in" --out "$T/ob" --bandpass 3:200 --quiet; rc=$?
check "batch ok" '[ $rc -eq 0 ] && [ -f "$T/ob/a/segment.json" ] && [ -f "$T/ob/b/segment.json" ]'
check "batch csv rows" '[ "$(wc -l < "$T/ob/segment.csv")" -eq 3 ]'

# bad input: exit 2, message names the file, output folder left empty
bad() { # name, expected message part, args...
  local name="$1" msg="$2"; shift 2
  rm -rf "$T/bad"
  "$UHPC" segment "$@" --out "$T/bad" --quiet 2>"$T/err"; local rc=$?
  check "$name: exit 2" '[ $rc -eq 2 ]'
  check "$name: message" 'grep -q "uhpc segment: error: .*$msg" "$T/err"'
  check "$name: no output" 'empty "$T/bad"'
}
head -c 3000 "$T/a.tif" > "$T/trunc.tif"
bad "truncated tiff" "trunc.tif" "$T/trunc.tif"
printf 'II*\0garbage' > "$T/junk.tif"
bad "unreadable tiff" "junk.tif" "$T/junk.tif"
bad "missing file" "nope.tif: cannot open" "$T/nope.tif"
python3 - "$T/colour.bmp" <<'PY'
import struct, sys
w, h = 4, 3
row = b''.join(bytes([10 * x, 20, 200]) for x in range(w)) + b'\0' * ((4 - (w * 3) % 4) % 4)
data = row * h
hdr = b'BM' + struct.pack('<IHHI', 54 + len(data), 0, 0, 54)
dib = struct.pack('<IiiHHIIiiII', 40, w, h, 1, 24, 0, len(data), 2835, 2835, 0, 0)
open(sys.argv[1], 'wb').write(hdr + dib + data)
PY
bad "colour bmp" "colour.bmp: colour image" "$T/colour.bmp"
bad "sigma <= 0" "sigma" "$T/a.tif" --sigma 0
bad "sigma negative" "sigma" "$T/a.tif" --sigma -5
bad "memory budget" "a.tif: 384 x 320 pixels needs about .* GiB" "$T/a.tif" --memory-budget 1M
bad "gpu without kernels" "gpu" "$T/a.tif" --device gpu
bad "um2 without pixel size" "pixel size" "$T/a.tif" --min-particle 5um2
bad "good then bad in batch" "trunc.tif" "$T/a.tif" "$T/trunc.tif"
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
