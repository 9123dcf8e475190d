"""Grey images for the browser: block-max downscaling and a small PNG encoder (zlib, no OpenCV).

Markers are a few pixels wide; plain subsampling would drop them from a reduced image, the
maximum over each block keeps every bright blob visible.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def downscale_max(image: np.ndarray, factor: int) -> np.ndarray:
    """(H, W) uint8 -> (H // factor, W // factor): the brightest pixel of each block."""
    if factor <= 1:
        return np.ascontiguousarray(image)
    h, w = image.shape[0] // factor * factor, image.shape[1] // factor * factor
    out = image[0:h:factor, 0:w:factor].copy()
    for dy in range(factor):  # elementwise maxima of strided views: far faster than a reduction
        for dx in range(factor):
            if dy or dx:
                np.maximum(out, image[dy:h:factor, dx:w:factor], out=out)
    return out


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def encode_grey_png(image: np.ndarray, level: int = 1) -> bytes:
    """(H, W) uint8 -> PNG bytes (8-bit greyscale, filter 'none', fast zlib level)."""
    if image.ndim != 2 or image.dtype != np.uint8:
        raise ValueError(f"encode_grey_png needs an (H, W) uint8 image, got {image.shape} {image.dtype}")
    h, w = image.shape
    rows = np.empty((h, w + 1), dtype=np.uint8)
    rows[:, 0] = 0  # filter type per row: none
    rows[:, 1:] = image
    header = struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)
    return (_PNG_SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", zlib.compress(rows.tobytes(), level))
            + _chunk(b"IEND", b""))
