#!/usr/bin/env python3
"""Write the tiny seed files of corpus/image, corpus/mesh, corpus/scene and corpus/checkpoint
(standard library only). Run from tests/fuzz/: python3 make_seeds.py"""
import struct, zlib, os

def put(path, data):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as f:
        f.write(data)

# ---- TIFF (little-endian, one strip or tiles) ----
def tiff(w, h, bps, pixels, photometric=1, tiled=False, extra=()):
    entries = [(256, 3, 1, w), (257, 3, 1, h), (258, 3, 1, bps), (259, 3, 1, 1),
               (262, 3, 1, photometric), (277, 3, 1, 1), (284, 3, 1, 1)]
    entries += list(extra)
    data_off = 8
    if tiled:
        entries += [(322, 3, 1, 16), (323, 3, 1, 16)]
        tile = bytearray(16 * 16 * bps // 8)
        for y in range(min(h, 16)):
            row = pixels[y * w * bps // 8:(y + 1) * w * bps // 8]
            tile[y * 16 * bps // 8:y * 16 * bps // 8 + len(row)] = row
        pixels = bytes(tile)
        entries += [(324, 4, 1, data_off), (325, 4, 1, len(pixels))]
    else:
        entries += [(273, 4, 1, data_off), (278, 3, 1, h), (279, 4, 1, len(pixels))]
    entries.sort()
    ifd_off = data_off + len(pixels) + (len(pixels) & 1)
    out = b"II*\0" + struct.pack("<I", ifd_off) + pixels + b"\0" * (len(pixels) & 1)
    out += struct.pack("<H", len(entries))
    for tag, typ, cnt, val in entries:
        v = struct.pack("<HH", val, 0) if typ == 3 else struct.pack("<I", val)
        out += struct.pack("<HHI", tag, typ, cnt) + v
    return out + struct.pack("<I", 0)

g8 = bytes((x * 37 + y * 11) & 255 for y in range(6) for x in range(5))
put("corpus/image/grey8.tif", tiff(5, 6, 8, g8))
put("corpus/image/grey16.tif", tiff(4, 3, 16, struct.pack("<12H", *range(0, 12000, 1000))))
put("corpus/image/white0.tif", tiff(5, 6, 8, g8, photometric=0))
put("corpus/image/tiled.tif", tiff(5, 6, 8, g8, tiled=True))

# ---- PNG ----
def png(w, h, ct, bd, raw_rows, plte=None):
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
    body = b"".join(b"\0" + r for r in raw_rows)
    out = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, bd, ct, 0, 0, 0))
    if plte:
        out += chunk(b"PLTE", plte)
    return out + chunk(b"IDAT", zlib.compress(body)) + chunk(b"IEND", b"")

put("corpus/image/grey8.png", png(5, 6, 0, 8, [g8[y * 5:(y + 1) * 5] for y in range(6)]))
put("corpus/image/grey16.png", png(2, 2, 0, 16, [b"\x01\x00\xff\xff", b"\x00\x10\x80\x00"]))
put("corpus/image/rgb.png", png(2, 2, 2, 8, [b"\x10\x10\x10\x20\x20\x20", b"\0\0\0\xff\xff\xff"]))
put("corpus/image/grey2.png", png(4, 2, 0, 2, [b"\x1b", b"\xe4"]))
put("corpus/image/palette.png", png(2, 2, 3, 8, [b"\0\1", b"\1\0"], plte=b"\0\0\0\x80\x80\x80"))
put("corpus/image/grey_alpha.png", png(2, 1, 4, 8, [b"\x10\xff\x20\x80"]))

# ---- BMP ----
def bmp(w, h, bpp, rows, palette=b""):
    rowbytes = (w * bpp + 31) // 32 * 4
    pix = b"".join(r + b"\0" * (rowbytes - len(r)) for r in rows)
    off = 14 + 40 + len(palette)
    hdr = b"BM" + struct.pack("<IHHI", off + len(pix), 0, 0, off)
    info = struct.pack("<IiiHHIIiiII", 40, w, h, 1, bpp, 0, len(pix), 2835, 2835,
                       len(palette) // 4, 0)
    return hdr + info + palette + pix

put("corpus/image/grey24.bmp", bmp(3, 2, 24, [b"\x10\x10\x10\x20\x20\x20\x30\x30\x30"] * 2))
pal = b"".join(bytes((i, i, i, 0)) for i in range(256))
put("corpus/image/pal8.bmp", bmp(3, 2, 8, [b"\x00\x7f\xff", b"\x01\x02\x03"], pal))

# ---- meshes: first byte = extension (0 stl, 1 off, 2 obj, 3 ply) | options ----
V = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
F = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
def stl_ascii():
    s = "solid t\n"
    for f in F:
        s += " facet normal 0 0 0\n  outer loop\n"
        for i in f:
            s += "   vertex %g %g %g\n" % V[i]
        s += "  endloop\n endfacet\n"
    return (s + "endsolid t\n").encode()
def stl_binary(faces):
    out = b"seed".ljust(80, b" ") + struct.pack("<I", len(faces))
    for f in faces:
        out += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *V[i]) for i in f)
        out += b"\0\0"
    return out
off = "OFF\n4 4 0\n" + "".join("%g %g %g\n" % v for v in V) + "".join("3 %d %d %d\n" % f for f in F)
obj = "".join("v %g %g %g\n" % v for v in V) + "".join(
    "f %d %d %d\n" % (f[0] + 1, f[1] + 1, f[2] + 1) for f in F)
ply = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
       "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
       + "".join("%g %g %g\n" % v for v in V) + "".join("3 %d %d %d\n" % f for f in F))
put("corpus/mesh/tet_ascii.stl", b"\0" + stl_ascii())
put("corpus/mesh/tet_binary.stl", b"\0" + stl_binary(F))
put("corpus/mesh/tet_open_repair.stl", b"\x04" + stl_binary(F[:3]))
put("corpus/mesh/tet.off", b"\x01" + off.encode())
put("corpus/mesh/tet.obj", b"\x02" + obj.encode())
put("corpus/mesh/tet.ply", b"\x03" + ply.encode())
two = off.replace("4 4 0", "8 8 0") + "".join("%g %g %g\n" % (v[0] + 5, v[1], v[2]) for v in V) \
    + "".join("3 %d %d %d\n" % (f[0] + 4, f[1] + 4, f[2] + 4) for f in F)
two = two.replace("".join("3 %d %d %d\n" % f for f in F) + "".join(
    "%g %g %g\n" % (v[0] + 5, v[1], v[2]) for v in V), "".join(
    "%g %g %g\n" % (v[0] + 5, v[1], v[2]) for v in V) + "".join("3 %d %d %d\n" % f for f in F))
put("corpus/mesh/two_shells.off", b"\x09" + two.encode())

# ---- HDF5 recipes (fuzz_h5.h): empty = the valid file unchanged ----
ops = {
    "valid": b"",
    "attr_array": bytes([0, 0, 0, 200, 1, 0, 0, 0]),
    "attr_vlen": bytes([3, 1, 0, 10, ord("p"), ord("r"), ord("i"), ord("s")]),
    "attr_nullpad": bytes([2, 2, 1, 5, ord("a"), ord("b"), ord("c"), ord("d")]),
    "rank5": bytes([5, 0, 0, 5, 255, 1, 1, 1]),
    "nan_value": bytes([6, 1, 0, 0, 0, 0, 4, 0]),
    "shrink": bytes([8, 2, 0, 0, 255, 0, 0, 0]),
    "zero_all": bytes([9, 3, 0, 0, 0, 0, 0, 0, 1, 4, 0, 0, 0, 0, 0, 0]),
}
for name, rec in ops.items():
    put("corpus/scene/" + name, rec)
    put("corpus/checkpoint/" + name, rec)
