#!/usr/bin/env python3
"""Recompresses PNG files in place with zlib level 9 (hyperx's own writer stores its pixels
uncompressed, which is simple and dependency-free but large; pictures kept in docs/ are
recompressed with this). Pixels are unchanged: the IDAT stream is inflated and deflated again.

    python3 tools/compress_png.py docs/results/*.png
"""
import struct
import sys
import zlib


def chunks(data):
    pos = 8
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        yield kind, data[pos + 8:pos + 8 + length]
        pos += 12 + length


def chunk(kind, body):
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def recompress(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise SystemExit(f"{path}: not a PNG file")
    parts, idat = [], b""
    for kind, body in chunks(data):
        if kind == b"IDAT":
            idat += body
        elif kind == b"IEND":
            parts.append(chunk(b"IDAT", zlib.compress(zlib.decompress(idat), 9)))
            parts.append(chunk(b"IEND", b""))
        else:
            parts.append(chunk(kind, body))
    out = data[:8] + b"".join(parts)
    open(path, "wb").write(out)
    print(f"{path}: {len(data)} -> {len(out)} bytes")


if __name__ == "__main__":
    for p in sys.argv[1:]:
        recompress(p)
