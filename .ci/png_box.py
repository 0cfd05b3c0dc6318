#!/usr/bin/env python3
"""The bounding box of the pixels of one colour in a PNG screenshot (stdlib only).

    python3 .ci/png_box.py SHOT.png RRGGBB [TOLERANCE]

Prints `x0 y0 x1 y1 width height` (the box of the matching pixels, then the image
size) or `none width height`. Decodes 8-bit RGB/RGBA non-interlaced PNGs, which is
what Chromium's --screenshot writes.
"""
import struct
import sys
import zlib


def pixels(path):
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, w = 8, b"", 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and ctype in (2, 6) and interlace == 0, "unsupported PNG"
            bpp = 3 if ctype == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride = w * bpp
    prev = bytearray(stride)
    rows = []
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(line)
        prev = line
    return w, h, bpp, rows


def main():
    path, hexcol = sys.argv[1], sys.argv[2]
    tol = int(sys.argv[3]) if len(sys.argv) > 3 else 8
    want = [int(hexcol[i:i + 2], 16) for i in (0, 2, 4)]
    w, h, bpp, rows = pixels(path)
    xs, ys = [], []
    for y, line in enumerate(rows):
        for x in range(w):
            p = line[x * bpp:x * bpp + 3]
            if all(abs(p[k] - want[k]) <= tol for k in range(3)):
                xs.append(x)
                ys.append(y)
    if not xs:
        print(f"none {w} {h}")
    else:
        print(f"{min(xs)} {min(ys)} {max(xs)} {max(ys)} {w} {h}")


if __name__ == "__main__":
    main()
