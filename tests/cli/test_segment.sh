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

# the paper's exact settings on a small image: kept, with a warning (stderr and JSON)
"$UHPC" segment "$T/a.tif" --out "$T/op" --paper --quiet 2>"$T/perr"; rc=$?
check "--paper runs" '[ $rc -eq 0 ] && grep -q "\"bandpass_large_px\": 5000" "$T/op/segment.json"'
check "--paper warns on stderr" 'grep -q "uhpc segment: warning: .*a.tif: band-pass large limit 5000 px exceeds the image (384 px)" "$T/perr"'
check "--paper warning in JSON" 'grep -A2 "\"warnings\"" "$T/op/segment.json" | grep -q "exceeds the image"'
check "default large limit follows the image" 'grep -q "\"bandpass_large_px\": 240" "$T/o2/segment.json" || "$UHPC" segment "$T/a.tif" --out "$T/od" --quiet && grep -q "\"bandpass_large_px\": 240" "$T/od/segment.json"'
# intermediate images and an analysed region
"$UHPC" segment "$T/a.tif" --out "$T/os" --save denoised,bandpassed,quantized,labels --roi 10,10,300,200 --pixel-size-um 0.5 --quiet; rc=$?
check "--save writes the images" '[ $rc -eq 0 ] && [ -s "$T/os/denoised.tif" ] && [ -s "$T/os/bandpassed.tif" ] && [ -s "$T/os/quantized.tif" ]'
check "--roi: analysed pixels" 'grep -q "\"analysed_px\": 60000" "$T/os/segment.json"'
python3 - "$T/os" <<'PY' >"$T/tags" 2>&1
import struct, sys
# minimal TIFF IFD reader: BitsPerSample, SampleFormat, XResolution of each saved image
def tags(path):
    b = open(path, 'rb').read()
    e = '<' if b[:2] == b'II' else '>'
    off = struct.unpack(e + 'I', b[4:8])[0]
    n = struct.unpack(e + 'H', b[off:off + 2])[0]
    t = {}
    for k in range(n):
        tag, typ, cnt, val = struct.unpack(e + 'HHII', b[off + 2 + 12 * k: off + 14 + 12 * k])
        if typ == 3:
            val = struct.unpack(e + 'H', b[off + 10 + 12 * k: off + 12 + 12 * k])[0]
        if typ == 5:
            num, den = struct.unpack(e + 'II', b[val:val + 8])
            val = num / den
        t[tag] = val
    return t
for f in ('denoised', 'bandpassed', 'quantized'):
    t = tags(sys.argv[1] + '/' + f + '.tif')
    print(f, t.get(258), t.get(339, 1), round(t.get(282, 0)))
PY
check "float TIFFs with the pixel size" 'grep -q "denoised 32 3 20000" "$T/tags" && grep -q "bandpassed 32 3 20000" "$T/tags" && grep -q "quantized 8 1 20000" "$T/tags"'
"$UHPC" segment "$T/a.tif" --out "$T/om" --mask "$T/os/quantized.tif" --exclude-value 0 --quiet; rc=$?
check "--mask and --exclude-value" '[ $rc -eq 0 ] && grep -q "\"mask\": true" "$T/om/segment.json"'
"$UHPC" segment "$T/a.tif" --out "$T/opa" --material paste --clusters 3 --quiet; rc=$?
check "--material paste mapping" '[ $rc -eq 0 ] && grep -A4 "\"cluster_phases\"" "$T/opa/segment.json" | tr -d " \n" | grep -q "\"pore\",\"matrix\",\"clinker\""'

# particle measures; edge and size limits shorten the list, not the fractions
check "particles.csv shape columns" 'head -1 "$T/o/particles.csv" | grep -q "perimeter_px,circularity,feret_px,min_feret_px,aspect_ratio,on_edge"'
"$UHPC" segment "$T/a.tif" --out "$T/oe" --bandpass 3:200 --exclude-edges --max-particle 400 --quiet; rc=$?
check "--exclude-edges --max-particle" '[ $rc -eq 0 ] && [ "$(awk -F, "NR>1 && (\$16==1 || \$2>400)" "$T/oe/particles.csv" | wc -l)" -eq 0 ] && [ "$(awk -F, "NR>1 && (\$16==1 || \$2>400)" "$T/o/particles.csv" | wc -l)" -gt 0 ]'
check "same fractions with the limits" '[ "$(grep -A4 "\"area_fraction\"" "$T/oe/segment.json")" = "$(grep -A4 "\"area_fraction\"" "$T/o/segment.json")" ]'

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
bad "roi outside" "--roi 300,0,200,100: expected x,y,w,h inside the 384 x 320 image" "$T/a.tif" --roi 300,0,200,100
bad "roi malformed" "--roi \"1,2,3\"" "$T/a.tif" --roi 1,2,3
"$UHPC" segment --synthetic "$T/small.tif" --size 200x100 --seed 6 --quiet
bad "mask of another size" "--mask .*small.tif: 200 x 100 pixels, but .*a.tif is 384 x 320" "$T/a.tif" --mask "$T/small.tif"
bad "mask missing" "nomask.tif: cannot open" "$T/a.tif" --mask "$T/nomask.tif"
bad "save unknown" "--save \"noise\"" "$T/a.tif" --save denoised,noise
bad "max-particle um2 without pixel size" "pixel size" "$T/a.tif" --max-particle 50um2
bad "material unknown" "--material \"rock\"" "$T/a.tif" --material rock
bad "exclude everything" "leaves 0 of 122880 pixels" "$T/os/quantized.tif" --roi 0,0,5,5 --exclude-value 0 --nlm off
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
