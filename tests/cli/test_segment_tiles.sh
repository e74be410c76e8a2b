#!/usr/bin/env bash
# uhpc segment --tiles: the tile set is stitched in memory and segmented; the result equals
# segmenting uhpc stitch's mosaic.tif; bad tile-set input exits 2 and leaves nothing.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
MK="$(dirname "$UHPC")/../tests/stitch_mktiles"
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
"$MK" "$T/tiles" 3 3 320 0.2 snake-row 8 4 5 > /dev/null 2>&1
"$UHPC" segment --tiles "$T/tiles" --grid 3x3 --order snake-row --out "$T/a" --json > "$T/a.json" 2>"$T/a.err"; rc=$?
check "tiles ok" '[ $rc -eq 0 ] && [ -s "$T/a/segment.json" ] && [ -s "$T/a/stitch.json" ] && [ -s "$T/a/labels.tif" ]'
# progress: the stitch stages, then the segmentation steps, each with the elapsed time, in order
check "step lines: stitch stages then segmentation steps" '[ "$(sed -n "s/^uhpc segment: .*tiles: \(.*\) ([0-9]*\.[0-9] s elapsed)$/\1/p" "$T/a.err" | tr "\n" "|")" = "stitch: registering the tile pairs|stitch: placing the tiles|stitch: fusing the mosaic|nlm|band-pass|quantize|k-means|particles|writing|" ]'
"$UHPC" stitch "$T/tiles" --grid 3x3 --order snake-row --out "$T/st" --quiet
check "stitch writes coverage.tif" '[ -s "$T/st/coverage.tif" ]'
# the tile route leaves the uncovered border of the jittered mosaic out of the analysis;
# mosaic.tif with uhpc stitch's coverage.tif as the mask is the same analysis
"$UHPC" segment "$T/st/mosaic.tif" --mask "$T/st/coverage.tif" --out "$T/b" --json > "$T/b.json"
xa=$(grep -o '"clinker_ratio": [0-9.e-]*' "$T/a.json" | head -1); xb=$(grep -o '"clinker_ratio": [0-9.e-]*' "$T/b.json" | head -1)
check "same clinker ratio as the written mosaic with its coverage mask" '[ -n "$xa" ] && [ "$xa" = "$xb" ]'
ex=$(grep -o '"excluded_px": [0-9]*' "$T/a.json" | grep -o '[0-9]*$')
check "uncovered border excluded" '[ -n "$ex" ] && [ "$ex" -gt 0 ]'
# a 25 px jitter leaves a wider uncovered border: without the mask it counts as a dark phase
"$MK" "$T/tj" 3 3 320 0.2 snake-row 25 4 5 > /dev/null 2>&1
"$UHPC" stitch "$T/tj" --grid 3x3 --out "$T/sj" --quiet
"$UHPC" segment --tiles "$T/tj" --grid 3x3 --out "$T/j1" --json > "$T/j1.json"
"$UHPC" segment "$T/sj/mosaic.tif" --out "$T/j2" --json > "$T/j2.json"
x1=$(grep -o '"clinker_ratio": [0-9.e-]*' "$T/j1.json" | grep -o '[0-9.e-]*$')
x2=$(grep -o '"clinker_ratio": [0-9.e-]*' "$T/j2.json" | grep -o '[0-9.e-]*$')
check "unmasked border changes x (tiles $x1, unmasked mosaic $x2)" 'awk -v a="$x1" -v b="$x2" "BEGIN{d=a-b; exit !(d>0.005||d<-0.005)}"'
"$UHPC" segment --tiles "$T/tiles" --grid 3x3 --pattern 'tile_{iii}.tif' --stitch-crop 20,20,500,500 --out "$T/p" --json > "$T/p.json"; rc=$?
check "--pattern and --stitch-crop" '[ $rc -eq 0 ] && grep -q "\"width\": 500" "$T/p.json"'
"$UHPC" segment --tiles "$T/tiles" --grid 3x3 --mask "$T/st/coverage.tif" --stitch-crop 0,0,300,300 --out "$T/m" 2> "$T/err"; rc=$?
check "mask of another size: exit 2, no output" '[ $rc -eq 2 ] && grep -q "mask.*mosaic" "$T/err" && [ ! -e "$T/m" ]'
"$UHPC" segment --tiles "$T/tiles" --out "$T/c" 2> "$T/err"; rc=$?
check "no grid exit 2" '[ $rc -eq 2 ] && grep -q "needs --grid" "$T/err" && [ ! -e "$T/c" ]'
"$UHPC" segment --tiles "$T/tiles" --grid 2x2 --out "$T/d" 2> "$T/err"; rc=$?
check "wrong grid exit 2, no output" '[ $rc -eq 2 ] && [ ! -e "$T/d" ]'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
