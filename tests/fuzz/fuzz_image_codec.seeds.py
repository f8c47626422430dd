#!/usr/bin/env python3
"""Seeds for fuzz_image_codec: small PNGs written here (8-bit colour, grey with alpha, palette,
16-bit grey), and where the shared recordings are present one real colour JPEG and one depth PNG.
  fuzz_image_codec.seeds.py OUT_DIR"""
import os
import struct
import sys
import zlib


def png(width, height, colour_type, bit_depth, row, palette=None):
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    raw = b"".join(b"\0" + row(y) for y in range(height))
    out = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, bit_depth, colour_type, 0, 0, 0))
    if palette:
        out += chunk(b"PLTE", palette)
    return out + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    seeds = {
        "rgb8.png": png(5, 3, 2, 8, lambda y: bytes((x * 40 + y) % 256 for x in range(15))),
        "grey_alpha8.png": png(4, 4, 4, 8, lambda y: bytes((x * 30 + y) % 256 for x in range(8))),
        "palette.png": png(3, 2, 3, 8, lambda y: bytes([0, 1, 2]), palette=bytes(range(9))),
        "grey16.png": png(4, 3, 0, 16, lambda y: b"".join(struct.pack(">H", 1000 * x + y) for x in range(4))),
    }
    for name, data in seeds.items():
        with open(os.path.join(out, name), "wb") as f:
            f.write(data)
    shared = os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "data", "7scenes-redkitchen")
    if os.path.isdir(shared):
        names = sorted(os.listdir(shared))
        for suffix in (".color.jpg", ".color.png", ".depth.png"):
            pick = [n for n in names if n.endswith(suffix)]
            if pick:
                with open(os.path.join(shared, pick[0]), "rb") as f, open(os.path.join(out, "real" + suffix), "wb") as g:
                    g.write(f.read())


if __name__ == "__main__":
    main()
