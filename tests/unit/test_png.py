"""The add-on's PNG helpers: Blender's run-dependent text chunks are dropped, pixels kept."""

import struct

import numpy as np

from bingrasp.common.png import _chunk, decode_png, encode_png, without_text


def test_text_chunks_are_dropped_and_the_pixels_kept():
    image = np.arange(12, dtype=np.uint8).reshape(2, 2, 3)
    plain = encode_png(image)
    stamp = _chunk(b"tEXt", b"RenderTime\x0000:03.26") + _chunk(b"tIME", struct.pack(">HBBBBB", 2026, 12, 15, 3, 50, 31))
    stamped = plain[:33] + stamp + plain[33:]  # after IHDR, where Blender writes them
    assert stamped != plain
    assert without_text(stamped) == plain
    np.testing.assert_array_equal(decode_png(without_text(stamped)), image)
