"""The one PNG writer (and a reader) for 8-bit RGB and 8/16-bit grey images (zlib + struct, no bpy, no PIL).

Blender's Python has neither OpenCV nor PIL; masks and depth PNGs must be exact
16-bit values, so they are encoded here. Reading handles what this module writes
(non-interlaced, filter types 0-4).
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

from .atomic import write_bytes_atomic

_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _chunk(tag: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)


def encode_png(image: np.ndarray, level: int = 3) -> bytes:
    """PNG bytes of a (H, W) uint16 / uint8 or (H, W, 3) uint8 array."""
    a = np.asarray(image)
    if a.ndim == 2 and a.dtype == np.uint16:
        bit_depth, colour, raw = 16, 0, a.astype(">u2")
    elif a.ndim == 2 and a.dtype == np.uint8:
        bit_depth, colour, raw = 8, 0, a
    elif a.ndim == 3 and a.shape[2] == 3 and a.dtype == np.uint8:
        bit_depth, colour, raw = 8, 2, a
    else:
        raise ValueError(f"encode_png: unsupported array {a.shape} {a.dtype}; use (H, W) uint16/uint8 or (H, W, 3) uint8")
    h, w = a.shape[:2]
    rows = np.ascontiguousarray(raw).reshape(h, -1).view(np.uint8)
    body = np.zeros((h, rows.shape[1] + 1), dtype=np.uint8)  # filter byte 0 per row
    body[:, 1:] = rows
    header = struct.pack(">IIBBBBB", w, h, bit_depth, colour, 0, 0, 0)
    return _SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", zlib.compress(body.tobytes(), level)) + _chunk(b"IEND", b"")


def _unfilter(data: np.ndarray, h: int, stride: int, bpp: int) -> np.ndarray:
    out = np.zeros((h, stride), dtype=np.uint8)
    rows = data.reshape(h, stride + 1)
    prev = np.zeros(stride, dtype=np.int32)
    for y in range(h):
        ftype, line = rows[y, 0], rows[y, 1:].astype(np.int32)
        if ftype == 0:
            cur = line
        elif ftype == 2:
            cur = (line + prev) & 0xFF
        else:
            cur = np.zeros(stride, dtype=np.int32)
            for x in range(stride):
                left = cur[x - bpp] if x >= bpp else 0
                up = prev[x]
                ul = prev[x - bpp] if x >= bpp else 0
                if ftype == 1:
                    pred = left
                elif ftype == 3:
                    pred = (left + up) // 2
                else:
                    p = left + up - ul
                    pa, pb, pc = abs(p - left), abs(p - up), abs(p - ul)
                    pred = left if pa <= pb and pa <= pc else (up if pb <= pc else ul)
                cur[x] = (line[x] + pred) & 0xFF
        out[y] = cur
        prev = cur
    return out


def _chunks(blob: bytes):
    """(tag, data, raw chunk bytes) of each chunk of a PNG, up to IEND."""
    if blob[:8] != _SIGNATURE:
        raise ValueError("not a PNG file")
    pos = 8
    while pos < len(blob):
        (length,) = struct.unpack(">I", blob[pos : pos + 4])
        tag = blob[pos + 4 : pos + 8]
        yield tag, blob[pos + 8 : pos + 8 + length], blob[pos : pos + 12 + length]
        pos += 12 + length
        if tag == b"IEND":
            break


TEXT_CHUNKS = (b"tEXt", b"zTXt", b"iTXt", b"tIME")


def without_text(blob: bytes) -> bytes:
    """The PNG without its text and time chunks (Blender writes render times and dates there)."""
    return _SIGNATURE + b"".join(raw for tag, _, raw in _chunks(blob) if tag not in TEXT_CHUNKS)


def decode_png(blob: bytes) -> np.ndarray:
    """The array of a non-interlaced grey or RGB PNG (8 or 16 bit)."""
    idat, header = [], None
    for tag, data, _ in _chunks(blob):
        if tag == b"IHDR":
            header = struct.unpack(">IIBBBBB", data)
        elif tag == b"IDAT":
            idat.append(data)
    w, h, bit_depth, colour, _, _, interlace = header
    if interlace or colour not in (0, 2, 6) or bit_depth not in (8, 16):
        raise ValueError(f"unsupported PNG (colour type {colour}, {bit_depth} bit, interlace {interlace})")
    channels = {0: 1, 2: 3, 6: 4}[colour]
    bpp = channels * bit_depth // 8
    raw = _unfilter(np.frombuffer(zlib.decompress(b"".join(idat)), dtype=np.uint8), h, w * bpp, bpp)
    arr = raw.view(">u2").astype(np.uint16) if bit_depth == 16 else raw
    return arr.reshape(h, w) if channels == 1 else arr.reshape(h, w, channels)


def read_png(path) -> np.ndarray:
    with open(path, "rb") as handle:
        return decode_png(handle.read())


def write_png(path, image: np.ndarray, *, channel_order: str = "rgb", level: int = 6) -> Path:
    """Write ``image`` (see :func:`encode_png`) as a PNG file atomically; returns the path.

    ``channel_order="bgr"`` takes a 3-channel image in OpenCV's order (pictures drawn with cv2).
    """
    a = np.asarray(image)
    if channel_order == "bgr" and a.ndim == 3:
        a = a[..., ::-1]
    elif channel_order not in ("rgb", "bgr"):
        raise ValueError(f"write_png: channel_order must be 'rgb' or 'bgr', not {channel_order!r}")
    return write_bytes_atomic(path, encode_png(a, level=level))
