#!/usr/bin/env bash
# uhpc segment --tiles: the tile set is stitched in memory and segmented; the result equals
# segmenting uhpc stitch's mosaic.tif; bad tile-set input exits 2 and leaves nothing.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
MK="$(dirname "$UHPC")/../tests/stitch_mktiles"
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
"$MK" "$T/tiles" 3 3 320 0.2 snake-row 8 4 5 > /dev/null 2>&1
"$UHPC" segment --tiles "$T/tiles" --grid 3x3 --order snake-row --out "$T/a" --json > "$T/a.json"; rc=$?
check "tiles ok" '[ $rc -eq 0 ] && [ -s "$T/a/segment.json" ] && [ -s "$T/a/stitch.json" ] && [ -s "$T/a/labels.tif" ]'
"$UHPC" stitch "$T/tiles" --grid 3x3 --order snake-row --out "$T/st" --quiet
"$UHPC" segment "$T/st/mosaic.tif" --out "$T/b" --json > "$T/b.json"
xa=$(grep -o '"clinker_ratio": [0-9.e-]*' "$T/a.json" | head -1); xb=$(grep -o '"clinker_ratio": [0-9.e-]*' "$T/b.json" | head -1)
check "same clinker ratio as the written mosaic" '[ -n "$xa" ] && [ "$xa" = "$xb" ]'
"$UHPC" segment --tiles "$T/tiles" --out "$T/c" 2> "$T/err"; rc=$?
check "no grid exit 2" '[ $rc -eq 2 ] && grep -q "needs --grid" "$T/err" && [ ! -e "$T/c" ]'
"$UHPC" segment --tiles "$T/tiles" --grid 2x2 --out "$T/d" 2> "$T/err"; rc=$?
check "wrong grid exit 2, no output" '[ $rc -eq 2 ] && [ ! -e "$T/d" ]'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
