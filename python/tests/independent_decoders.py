"""Decoders of our own, on zlib and numpy, for the two formats the dataset writes: the tests check
the reader against them, never against the libraries the reader uses."""

import struct
import zlib

import numpy as np


def file_bytes(source):
    """A file's bytes from its path, or the bytes themselves (a tar member's)."""
    return source if isinstance(source, bytes) else open(source, "rb").read()


def _decode_png(source, depth, colour):
    """Minimal PNG decoder for one bit depth (8 or 16) and colour type (0 grey, 2 RGB), non-interlaced:
    IDAT, inflate, undo the row filters. Returns (height, width, the unfiltered sample bytes)."""
    data = file_bytes(source)
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat = 8, b""
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos : pos + 8])
        body = data[pos + 8 : pos + 8 + length]
        if kind == b"IHDR":
            width, height, found_depth, found_colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert (found_depth, found_colour, interlace) == (depth, colour, 0)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    raw, bpp = zlib.decompress(idat), {0: 1, 2: 3}[colour] * depth // 8
    stride = width * bpp
    prev, out = bytearray(stride), bytearray()
    for y in range(height):
        kind, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if kind == 1:
                line[i] = (line[i] + a) & 255
            elif kind == 2:
                line[i] = (line[i] + b) & 255
            elif kind == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        out += line
        prev = line
    return height, width, bytes(out)


def decode_png16_rgb(source):
    """A 16-bit RGB PNG as an (H, W, 3) uint16 array."""
    height, width, samples = _decode_png(source, 16, 2)
    return np.frombuffer(samples, dtype=">u2").reshape(height, width, 3).astype(np.uint16)


def decode_png8_grey(source):
    """An 8-bit greyscale PNG as an (H, W) uint8 array."""
    height, width, samples = _decode_png(source, 8, 0)
    return np.frombuffer(samples, dtype=np.uint8).reshape(height, width).copy()


def unrle(block):
    """OpenEXR's run-length code: a signed count byte; n < 0 copies -n literal bytes, n >= 0
    repeats the next byte n + 1 times."""
    out, i = bytearray(), 0
    while i < len(block):
        n = struct.unpack("b", block[i : i + 1])[0]
        if n < 0:
            out += block[i + 1 : i + 1 - n]
            i += 1 - n
        else:
            out += block[i + 1 : i + 2] * (n + 1)
            i += 2
    return bytes(out)


def decode_exr_single_f32(source):
    """Minimal EXR decoder for one float32 channel in scanlines, uncompressed, RLE, ZIPS or ZIP."""
    data = file_bytes(source)
    assert struct.unpack("<I", data[:4])[0] == 20000630
    pos, attrs = 8, {}
    while data[pos] != 0:
        end = data.index(b"\0", pos)
        name = data[pos:end].decode()
        end2 = data.index(b"\0", end + 1)
        size = struct.unpack("<i", data[end2 + 1 : end2 + 5])[0]
        attrs[name] = data[end2 + 5 : end2 + 5 + size]
        pos = end2 + 5 + size
    pos += 1
    channel = attrs["channels"]
    name = channel[: channel.index(b"\0")].decode()
    assert struct.unpack("<i", channel[len(name) + 1 : len(name) + 5])[0] == 2, "float32"
    assert channel[len(name) + 1 + 16 :] == b"\0", "one channel"
    xmin, ymin, xmax, ymax = struct.unpack("<iiii", attrs["dataWindow"])
    width, height = xmax - xmin + 1, ymax - ymin + 1
    compression = attrs["compression"][0]
    lines = {0: 1, 1: 1, 2: 1, 3: 16}[compression]
    chunks = (height + lines - 1) // lines
    offsets = struct.unpack(f"<{chunks}Q", data[pos : pos + 8 * chunks])
    image = np.zeros((height, width), dtype=np.float32)
    for offset in offsets:
        y, size = struct.unpack("<ii", data[offset : offset + 8])
        block = data[offset + 8 : offset + 8 + size]
        n = min(lines, ymax + 1 - y)
        expected = n * width * 4
        if compression != 0 and size < expected:
            unpacked = unrle(block) if compression == 1 else zlib.decompress(block)
            d = np.frombuffer(unpacked, dtype=np.uint8).astype(np.int64)
            # Undo the predictor (each byte stored as its difference to the previous + 128) ...
            t = ((d[0] + np.concatenate([[0], np.cumsum(d[1:] - 128)])) % 256).astype(np.uint8)
            # ... then the split into even bytes (first half) and odd bytes (second half).
            half = (len(t) + 1) // 2
            raw = np.empty_like(t)
            raw[0::2], raw[1::2] = t[:half], t[half:]
            block = raw.tobytes()
        image[y - ymin : y - ymin + n] = np.frombuffer(block, dtype="<f4").reshape(n, width)
    return name, image
