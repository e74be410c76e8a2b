#!/usr/bin/env bash
# Image headers that declare more pixels than the file holds: exit 2 naming the file, quickly,
# with no output. Found by tests/fuzz (fuzz_image): a 78-byte BMP declaring 11.6 M x 2 pixels
# took stb_image over 10 s to zero-fill, as did one of 0 bits per pixel, and a truncated BMP
# segmented with exit 0; a TIFF or PNG header of a few bytes could declare gigabytes of samples
# before anything was read.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
refused() { # name, expected text, file
    local name="$1" want="$2" file="$3"
    timeout 20 "$UHPC" segment "$file" --out "$T/o" --quiet >"$T/out" 2>"$T/err"; local rc=$?
    check "$name: exit 2 (got $rc)" '[ $rc -eq 2 ]'
    check "$name: message names the file" 'grep -qF -- "$file" "$T/err"'
    check "$name: message" 'grep -qF -- "$want" "$T/err" || { cat "$T/err"; false; }'
    check "$name: no output" '[ -z "$(ls -A "$T/o" 2>/dev/null)" ]'
}
python3 - "$T" <<'PY'
import struct, sys, zlib
t = sys.argv[1]
def bmp(w, h, bpp, pix, declared=None):
    off = 54
    info = struct.pack('<IiiHHIIiiII', 40, w, h, 1, bpp, 0, len(pix), 2835, 2835, 0, 0)
    return b'BM' + struct.pack('<IHHI', off + len(pix), 0, 0, off) + info + pix
row = bytes([16, 16, 16, 32, 32, 32, 48, 48, 48]) + b'\0' * 3
open(t + '/ok.bmp', 'wb').write(bmp(3, 2, 24, row * 2))
open(t + '/wide.bmp', 'wb').write(bmp(11599875, 2, 24, row * 2))
zero = bytearray(bmp(8195, 32258, 24, row * 2))
zero[28:30] = b'\0\0'  # 0 bits per pixel: stb_image took it as 3 bytes per pixel, 793 MB zeros
open(t + '/zero_bpp.bmp', 'wb').write(bytes(zero))
open(t + '/trunc.bmp', 'wb').write(bmp(3, 2, 24, row * 2)[:-5])
# uncompressed 8-bit TIFF header declaring 60000 x 60000 pixels in one strip of 16 bytes
e = [(256, 4, 1, 60000), (257, 4, 1, 60000), (258, 3, 1, 8), (259, 3, 1, 1), (262, 3, 1, 1),
     (273, 4, 1, 8), (277, 3, 1, 1), (278, 4, 1, 60000), (279, 4, 1, 16)]
ifd = struct.pack('<H', len(e)) + b''.join(
    struct.pack('<HHI', a, b, c) + (struct.pack('<HH', d, 0) if b == 3 else struct.pack('<I', d))
    for a, b, c, d in e) + b'\0' * 4
open(t + '/huge.tif', 'wb').write(b'II*\0' + struct.pack('<I', 24) + b'\0' * 16 + ifd)
# tiled TIFF of 5 x 6 pixels whose tiles are 16 x 8208 of 64257 samples (found by fuzz_image):
# the header size check passed and the tile buffer asked 8.4 GB
e = [(256, 3, 1, 5), (257, 3, 1, 6), (258, 3, 1, 8), (259, 3, 1, 4097), (262, 3, 1, 1),
     (277, 3, 1, 64257), (283, 3, 1, 1), (322, 3, 1, 16), (323, 3, 1, 8208), (324, 4, 1, 8),
     (325, 4, 1, 0)]
ifd = struct.pack('<H', len(e)) + b''.join(
    struct.pack('<HHI', a, b, c) + (struct.pack('<HH', d, 0) if b == 3 else struct.pack('<I', d))
    for a, b, c, d in e) + b'\0' * 4
open(t + '/huge_tile.tif', 'wb').write(b'II*\0' + struct.pack('<I', 24) + b'\0' * 16 + ifd)
def chunk(n, d):
    return struct.pack('>I', len(d)) + n + d + struct.pack('>I', zlib.crc32(n + d))
png = b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', 900000, 900000, 8, 0, 0, 0, 0))
open(t + '/huge.png', 'wb').write(png + chunk(b'IDAT', zlib.compress(b'\0' * 64)) + chunk(b'IEND', b''))
PY
"$UHPC" segment "$T/ok.bmp" --out "$T/ok" --bandpass 1:2 --quiet >/dev/null 2>"$T/okerr"; rc=$?
check "the untruncated BMP is read (rc $rc)" '[ $rc -eq 0 ] || ! grep -q "ok.bmp: truncated" "$T/okerr"'
refused "BMP declaring 11.6 M x 2" "truncated BMP: the header declares 11599875 x 2 pixels" "$T/wide.bmp"
refused "truncated BMP" "truncated BMP" "$T/trunc.bmp"
refused "BMP of 0 bits per pixel" "BMP of 0 bits per pixel; expected 1, 4, 8, 16, 24 or 32" "$T/zero_bpp.bmp"
refused "TIFF header declaring 60000 x 60000" "TIFF header declares 60000 x 60000 pixels" "$T/huge.tif"
refused "TIFF tiles of 16 x 8208 for 5 x 6 pixels" "tiles of 16 x 8208 pixels for an image of 5 x 6" "$T/huge_tile.tif"
refused "PNG header declaring 900000 x 900000" "PNG header declares 900000 x 900000 pixels" "$T/huge.png"
echo "cli_hostile_images: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
