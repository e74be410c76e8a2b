#!/usr/bin/env bash
# uhpc segment image input: JPEG, multi-page TIFF (--page and the note), pixel size from FEI and
# Zeiss SEM tags, a dpi-only resolution (warning, no pixel size), and bad input (colour and cut
# JPEG, truncated strip, tiny image, page beyond the file): message naming the file, exit 2,
# nothing left in the output folder. The step lines with elapsed time and --quiet.
set -u
UHPC="$1"; FIX="$2"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
empty() { [ ! -e "$1" ] || [ -z "$(ls -A "$1")" ]; }
"$FIX" "$T" || { echo "FAIL: image_fixtures"; exit 1; }
seg() { "$UHPC" segment "$@" --bandpass 3:160; }

# JPEG: grey and grey saved as colour give the same phases as the TIFF of the same pixels
seg "$T/grey.jpg" --out "$T/oj" --quiet; rc=$?
check "grey JPEG segments" '[ $rc -eq 0 ] && [ -s "$T/oj/segment.json" ] && [ -s "$T/oj/labels.tif" ]'
seg "$T/greyrgb.jpg" --out "$T/ojc" --quiet; rc=$?
check "grey-as-colour JPEG segments" '[ $rc -eq 0 ] && [ -s "$T/ojc/segment.json" ]'
xj=$(grep -o '"clinker_ratio": [0-9.]*' "$T/oj/segment.json" | cut -d' ' -f2)
seg "$T/pages.tif" --out "$T/ot" --quiet 2>/dev/null
xt=$(grep -o '"clinker_ratio": [0-9.]*' "$T/ot/segment.json" | cut -d' ' -f2)
check "JPEG x within 0.01 of the lossless TIFF ($xj vs $xt)" \
  'awk -v a="$xj" -v b="$xt" "BEGIN{d=a-b; exit !(a>0 && (d<0?-d:d)<0.01)}"'
# a directory takes .jpg files too
mkdir -p "$T/dir" && cp "$T/grey.jpg" "$T/dir/a.jpg" && cp "$T/zeiss.tif" "$T/dir/b.tif"
seg "$T/dir" --out "$T/od" --quiet; rc=$?
check "batch picks up .jpg" '[ $rc -eq 0 ] && [ -s "$T/od/a/segment.json" ] && grep -q "a.jpg" "$T/od/segment.csv"'

# multi-page TIFF: a note without --page (not with --quiet); --page 2 reads the third page
seg "$T/pages.tif" --out "$T/op0" 2>"$T/e0" >/dev/null; rc=$?
check "multi-page: note names the file and the pages" \
  '[ $rc -eq 0 ] && grep -q "note: .*pages.tif has 3 pages; page 0 is read (--page N" "$T/e0"'
seg "$T/pages.tif" --out "$T/op2" --page 2 2>"$T/e2" >/dev/null; rc=$?
check "--page 2 reads another page, no note" \
  '[ $rc -eq 0 ] && ! grep -q "note:" "$T/e2" && ! cmp -s "$T/op0/labels.tif" "$T/op2/labels.tif" && grep -q "\"page\": 2," "$T/op2/segment.json"'
seg "$T/pages.tif" --out "$T/op5" --page 5 2>"$T/e5"; rc=$?
check "--page beyond the file: exit 2, message, nothing written" \
  '[ $rc -eq 2 ] && grep -q "pages.tif: page 5 asked for, but the file has 3 pages (0..2)" "$T/e5" && empty "$T/op5"'
seg "$T/grey.jpg" --out "$T/opj" --page 1 2>"$T/ej"; rc=$?
check "--page 1 of a JPEG: exit 2" '[ $rc -eq 2 ] && grep -q "grey.jpg: page 1 asked for, but a JPEG file has one page" "$T/ej" && empty "$T/opj"'

# pixel size from the SEM vendors' tags (FEI 2.5e-07 m beside a 96 dpi resolution; Zeiss 125 nm)
seg "$T/fei.tif" --out "$T/ofei" --quiet 2>"$T/efei"; rc=$?
check "FEI tag: 0.25 um, no dpi warning" \
  '[ $rc -eq 0 ] && grep -q "\"pixel_size_um\": 0.25," "$T/ofei/segment.json" && grep -q "\"pixel_size_source\": \"fei\"" "$T/ofei/segment.json" && ! grep -q dpi "$T/efei"'
seg "$T/zeiss.tif" --out "$T/ozs" --quiet; rc=$?
check "Zeiss tag: 0.125 um" '[ $rc -eq 0 ] && grep -q "\"pixel_size_um\": 0.125," "$T/ozs/segment.json" && grep -q "\"pixel_size_source\": \"zeiss\"" "$T/ozs/segment.json"'
# dpi only: no physical size, a warning (also with --quiet) naming the dpi and the remedy
seg "$T/dpi.tif" --out "$T/odpi" --quiet 2>"$T/edpi"; rc=$?
check "219 dpi: warning, no pixel size" \
  '[ $rc -eq 0 ] && grep -q "warning: .*dpi.tif: its resolution of 219 dpi is a print or screen setting, not a pixel size.*--pixel-size-um" "$T/edpi" && grep -q "\"pixel_size_um\": null" "$T/odpi/segment.json" && grep -A1 "\"warnings\"" "$T/odpi/segment.json" | grep -q "219 dpi"'
seg "$T/dpi.jpg" --out "$T/odpj" --quiet 2>"$T/edpj"; rc=$?
check "JPEG 96 dpi: warning" '[ $rc -eq 0 ] && grep -q "dpi.jpg: its resolution of 96 dpi" "$T/edpj"'
seg "$T/dpi.tif" --out "$T/odpi2" --quiet --pixel-size-um 0.5 2>"$T/edpi2"; rc=$?
check "--pixel-size-um silences the dpi warning" \
  '[ $rc -eq 0 ] && ! grep -q dpi "$T/edpi2" && grep -q "\"pixel_size_um\": 0.5," "$T/odpi2/segment.json"'
"$UHPC" segment "$T/dpi.tif" --out "$T/odpi3" --quiet --min-particle 5um2 2>"$T/edpi3"; rc=$?
check "um2 on a dpi-only image: exit 2" '[ $rc -eq 2 ] && grep -q "needs the pixel size" "$T/edpi3" && empty "$T/odpi3"'

# bad input: message naming the file, exit 2, nothing half-written
bad() { # name file needle
  local n="$1" f="$2" needle="$3"
  seg "$T/$f" --out "$T/bad_$n" 2>"$T/ebad_$n"; rc=$?
  check "$n: exit 2" '[ $rc -eq 2 ]'
  check "$n: message names the file and the problem" 'grep -qF "$f: $needle" "$T/ebad_$n" && grep -q "error: " "$T/ebad_$n"'
  check "$n: nothing written" 'empty "$T/bad_$n"'
}
bad colour colour.jpg "colour JPEG (pixel"
bad cutjpeg trunc.jpg "unreadable or truncated JPEG: Premature end of JPEG file"
bad cutstrip trunc.tif "truncated file: the strip of rows 0.. (strip 0 of 1) lies at bytes 110..309, but the file has 230 bytes"
bad tiny tiny.tif "image of 2 x 2 px is too small: the NLM patch needs at least 5 x 5 px"
seg "$T/tiny.tif" --out "$T/bad_tiny2" --nlm off 2>"$T/ebad_tiny2"; rc=$?
check "tiny without NLM: exit 2, nothing written" \
  '[ $rc -eq 2 ] && grep -q "tiny.tif: image of 2 x 2 px is too small: segmentation needs at least 3 x 3 px" "$T/ebad_tiny2" && empty "$T/bad_tiny2"'
# a batch whose second file is cut: the first one's outputs are removed as well
mkdir -p "$T/bdir" && cp "$T/grey.jpg" "$T/bdir/a.jpg" && cp "$T/trunc.jpg" "$T/bdir/b.jpg"
seg "$T/bdir" --out "$T/obatch" 2>"$T/ebatch"; rc=$?
check "batch with a cut JPEG: exit 2, nothing left" '[ $rc -eq 2 ] && grep -q "b.jpg: unreadable or truncated JPEG" "$T/ebatch" && empty "$T/obatch"'

# progress: a line per step with the elapsed time on stderr; --quiet: none
seg "$T/grey.jpg" --out "$T/oprog" 2>"$T/eprog" >/dev/null; rc=$?
for s in reading nlm band-pass quantize k-means particles writing; do
  check "step line $s" 'grep -Eq "^uhpc segment: .*grey.jpg: $s \([0-9]+\.[0-9] s elapsed\)$" "$T/eprog"'
done
check "step lines in order" '[ "$(sed -n "s/.*grey.jpg: \([a-z-]*\) (.*/\1/p" "$T/eprog" | tr "\n" " ")" = "reading nlm band-pass quantize k-means particles writing " ]'
seg "$T/grey.jpg" --out "$T/oq" --quiet 2>"$T/eq" >/dev/null
check "--quiet: no step lines" '! grep -q "elapsed" "$T/eq"'

echo "cli_image_input: $pass passed, $fail failed"
[ $fail -eq 0 ]
