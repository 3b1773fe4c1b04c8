"""PNG encoding with the standard library (zlib), so PNG output and notebook display need no
optional package.  8-bit RGB or grey, filter type 0 on every row."""
import struct
import zlib

import numpy as np

from ..errors import ImageFormatError

_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: zlib level: 6 is within a few % of 9's size at a third of its time on rendered frames
COMPRESS_LEVEL = 6


def _chunk(tag, data):
    return (struct.pack(">I", len(data)) + tag + data
            + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))


def encode_png(image, level=COMPRESS_LEVEL):
    """The bytes of a PNG file for an (H, W, 3) RGB or (H, W) grey uint8 image."""
    img = np.asarray(image)
    if img.dtype != np.uint8 or not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] == 3)):
        raise ImageFormatError(f"PNG: expected (H, W, 3) or (H, W) uint8, got "
                               f"{img.dtype} {img.shape}")
    h, w = img.shape[:2]
    color_type = 2 if img.ndim == 3 else 0
    rows = np.concatenate([np.zeros((h, 1), np.uint8), img.reshape(h, -1)], axis=1)
    header = struct.pack(">IIBBBBB", w, h, 8, color_type, 0, 0, 0)
    return (_SIGNATURE + _chunk(b"IHDR", header)
            + _chunk(b"IDAT", zlib.compress(rows.tobytes(), level)) + _chunk(b"IEND", b""))
