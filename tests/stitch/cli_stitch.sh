#!/usr/bin/env bash
# uhpc stitch CLI: a 3 x 3 serpentine tile set with known positions is stitched (positions within
# 0.5 px RMS of the truth, featureless tile placed from the layout), the same field named row by row
# gives the identical mosaic, the registered TileConfiguration is accepted as input, --crop works,
# and bad input (missing tile, unequal size, unreadable file, wrong layout, a layout at the
# rejection limit, bad options) exits 2
# leaving no output.
set -u
UHPC="$1"; MK="$2"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
no_out() { [ ! -e "$1" ]; }

"$MK" "$T/snake" 3 3 320 0.2 snake-row 25 4 5 4 >/dev/null 2>&1
"$MK" "$T/rows" 3 3 320 0.2 row 25 4 5 4 >/dev/null 2>&1
"$MK" "$T/br" 3 3 320 0.2 snake-column 25 4 5 4 bottom-right >/dev/null 2>&1
check "generator wrote 9 tiles" '[ "$(ls "$T/snake"/tile_*.tif | wc -l)" -eq 9 ]'

out=$("$UHPC" stitch --help); check "help has example" '[[ "$out" == *"example:"* ]]'
"$UHPC" --help | grep -q stitch; check "listed in uhpc --help" '[ $? -eq 0 ]'

"$UHPC" stitch "$T/snake" --grid 3x3 --order snake-row --out "$T/o1" --pixel-size-um 0.7 \
    --quiet --json >"$T/j1"; rc=$?
check "snake stitch exit 0" '[ $rc -eq 0 ]'
check "outputs written" '[ -s "$T/o1/mosaic.tif" ] && [ -s "$T/o1/stitch.json" ] && [ -s "$T/o1/TileConfiguration.registered.txt" ]'
check "no temporary files left" '[ -z "$(ls -A "$T/o1" | grep "^\.")" ]'
check "json on stdout equals stitch.json" 'cmp -s "$T/j1" "$T/o1/stitch.json"'
# positions vs the truth (common translation removed), blank tile excluded
rms=$(python3 - "$T/o1/stitch.json" "$T/snake/truth.txt" <<'EOF'
import json, sys, math
d = json.load(open(sys.argv[1]))
truth = {}
for line in open(sys.argv[2]):
    r, c, x, y = line.split(); truth[(int(r), int(c))] = (float(x), float(y))
pts = [(t["x"], t["y"]) + truth[(t["row"], t["col"])] for t in d["tiles"] if not t["placed_by_layout"]]
ox = sum(p[2] - p[0] for p in pts) / len(pts); oy = sum(p[3] - p[1] for p in pts) / len(pts)
print("%.4f" % math.sqrt(sum((p[2] - p[0] - ox) ** 2 + (p[3] - p[1] - oy) ** 2 for p in pts) / len(pts)))
EOF
)
echo "position rms vs truth: $rms px"
check "positions within 0.5 px rms" 'python3 -c "import sys; sys.exit(0 if float(\"$rms\") < 0.5 else 1)"'
check "blank tile reported" 'python3 -c "
import json; d = json.load(open(\"$T/o1/stitch.json\"))
t = [x for x in d[\"tiles\"] if x[\"row\"] == 1 and x[\"col\"] == 1][0]
assert t[\"placed_by_layout\"] and d[\"placement\"][\"placed_by_layout\"] == 1
assert all(l[\"status\"] == \"rejected\" for l in d[\"links\"] if 4 in (l[\"a\"], l[\"b\"]))
assert d[\"mosaic\"][\"pixel_size_um\"] == 0.7 and set(d[\"timings_s\"]) == {\"probe\", \"register\", \"place\", \"fuse\"}
"'

"$UHPC" stitch "$T/rows" --grid 3x3 --order row --out "$T/o2" --pixel-size-um 0.7 --quiet; rc=$?
check "row-by-row stitch exit 0" '[ $rc -eq 0 ]'
check "serpentine and row-by-row: identical mosaic" 'cmp -s "$T/o1/mosaic.tif" "$T/o2/mosaic.tif"'
"$UHPC" stitch "$T/br" --grid 3x3 --order snake-column --start bottom-right --out "$T/o3" \
    --pixel-size-um 0.7 --quiet; rc=$?
check "snake-column from bottom-right: identical mosaic" '[ $rc -eq 0 ] && cmp -s "$T/o1/mosaic.tif" "$T/o3/mosaic.tif"'

"$UHPC" stitch "$T/o1/TileConfiguration.registered.txt" --out "$T/o4" --quiet --json >"$T/j4"; rc=$?
check "registered TileConfiguration as input" '[ $rc -eq 0 ] && [ -s "$T/o4/mosaic.tif" ]'

"$UHPC" stitch "$T/snake" --grid 3x3 --out "$T/o5" --crop 20,30,500,400 --quiet --json >"$T/j5"; rc=$?
check "crop size" '[ $rc -eq 0 ] && python3 -c "
import json; m = json.load(open(\"$T/j5\"))[\"mosaic\"]; assert (m[\"width\"], m[\"height\"]) == (500, 400)"'

# ---- bad input: exit 2, message, nothing written ----
bad() { # name, expected message part, args...
    local name="$1" msg="$2"; shift 2
    rm -rf "$T/bad"
    "$UHPC" stitch "$@" --out "$T/bad" --quiet 2>"$T/err"; local rc=$?
    check "$name: exit 2" '[ $rc -eq 2 ]'
    check "$name: message" 'grep -q "uhpc stitch: error: .*$msg" "$T/err" || { cat "$T/err"; false; }'
    check "$name: no output" 'no_out "$T/bad"'
}
cp -r "$T/snake" "$T/missing"; rm "$T/missing/tile_005.tif"
bad "missing tile" "holds 8 tile images" "$T/missing" --grid 3x3
bad "missing tile (pattern)" "tile_005.tif: tile 5 of the 3x3 grid is missing" "$T/missing" --grid 3x3 --pattern "tile_{iii}.tif"
cp -r "$T/snake" "$T/unequal"; "$MK" "$T/small" 1 1 300 0.2 row 0 0 1 >/dev/null 2>&1
cp "$T/small/tile_001.tif" "$T/unequal/tile_007.tif"
bad "unequal sizes" "same size" "$T/unequal" --grid 3x3
cp -r "$T/snake" "$T/garbage"; echo "not an image" >"$T/garbage/tile_003.tif"
bad "unreadable tile" "tile_003.tif" "$T/garbage" --grid 3x3
bad "wrong tile count" "needs 16" "$T/snake" --grid 4x4
bad "wrong order" "layout is probably wrong" "$T/snake" --grid 3x3 --order column
# row order on a serpentine set rejects exactly half the pairs: at the limit is an error naming
# the rejected pairs and the order that correlates
"$MK" "$T/serp" 3 3 320 0.2 snake-row 8 4 5 >/dev/null 2>&1
bad "at the rejection limit" "only 6 of 12 .*at or below the accepted fraction 0.5.*rejected: tile_001.tif-tile_004.tif (r = 0.[0-9]*).*correlate with --order snake-row --start top-left (12 of 12)" "$T/serp" --grid 3x3 --order row
bad "bad grid" "expected ROWSxCOLS" "$T/snake" --grid 3by3
bad "bad overlap" "overlap" "$T/snake" --grid 3x3 --overlap 1.2
bad "bad order name" "zigzag" "$T/snake" --grid 3x3 --order zigzag
bad "crop outside" "outside the" "$T/snake" --grid 3x3 --crop 0,0,5000,100
bad "no grid for a directory" "--grid ROWSxCOLS is required" "$T/snake"
bad "absent input" "No such file" "$T/nothing"
printf 'dim = 2\ntile_001.tif; ; (0, 0)\ntile_002.tif; ; (oops)\n' >"$T/snake/bad.txt"
bad "malformed TileConfiguration" "bad.txt:3" "$T/snake/bad.txt"
# an existing output folder with other files is kept on failure, and nothing is added
mkdir -p "$T/keep"; echo x >"$T/keep/other.txt"
"$UHPC" stitch "$T/missing" --grid 3x3 --out "$T/keep" --quiet 2>/dev/null; rc=$?
check "existing folder kept as it was" '[ $rc -eq 2 ] && [ "$(ls -A "$T/keep")" = "other.txt" ]'

# progress: a line per stage with the elapsed time on stderr (--quiet: none); the mosaic is a
# classic TIFF in strips (what plain ImageJ opens), tiled BigTIFF with --bigtiff
"$UHPC" stitch "$T/snake" --grid 3x3 --out "$T/op" 2>"$T/eprog" >/dev/null; rc=$?
for s in "registering the tile pairs" "placing the tiles" "fusing and writing the mosaic" done; do
  check "stage line: $s" 'grep -Eq "^uhpc stitch: .*snake: $s \([0-9]+\.[0-9] s elapsed\)$" "$T/eprog"'
done
tiff_kind() { python3 - "$1" <<'PY'
import struct, sys
b = open(sys.argv[1], 'rb').read(16)
e = '<' if b[:2] == b'II' else '>'
ver = struct.unpack(e + 'H', b[2:4])[0]
if ver == 43:
    print('bigtiff'); sys.exit()
off = struct.unpack(e + 'I', b[4:8])[0]
d = open(sys.argv[1], 'rb').read()
n = struct.unpack(e + 'H', d[off:off + 2])[0]
tags = {struct.unpack(e + 'H', d[off + 2 + 12 * k: off + 4 + 12 * k])[0] for k in range(n)}
print('tiled' if 322 in tags else 'strips' if 273 in tags else 'unknown')
PY
}
check "default mosaic: classic TIFF in strips" '[ "$(tiff_kind "$T/op/mosaic.tif")" = strips ]'
"$UHPC" stitch "$T/snake" --grid 3x3 --out "$T/ob" --bigtiff --quiet 2>"$T/eq"; rc=$?
check "--bigtiff: BigTIFF" '[ $rc -eq 0 ] && [ "$(tiff_kind "$T/ob/mosaic.tif")" = bigtiff ]'
check "--quiet: no stage lines" '[ -s "$T/ob/mosaic.tif" ] && ! grep -q "elapsed" "$T/eq"'

echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
