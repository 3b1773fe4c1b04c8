"""Netpbm files: PPM (P3/P6) colour images, and 16-bit PGM (P5) for depth maps."""
import re

import numpy as np

from .errors import ImageFormatError
from .fileio import atomic_write


def _as_rgb8(image):
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ImageFormatError(f"expected an (H, W, 3) image, got shape {img.shape}")
    if img.dtype != np.uint8:
        raise ImageFormatError(f"expected uint8 pixels, got {img.dtype}")
    return np.ascontiguousarray(img)


def encode_ppm(image, ascii=False):
    """The bytes of a PPM file: P6 (binary) or P3 (ascii, lines of at most 70 characters)."""
    img = _as_rgb8(image)
    h, w, _ = img.shape
    if not ascii:
        return b"P6\n%d %d\n255\n" % (w, h) + img.tobytes()
    lines, line = [], ""
    for v in img.reshape(-1).tolist():
        s = str(v)
        if line and len(line) + 1 + len(s) > 70:
            lines.append(line)
            line = s
        else:
            line = s if not line else line + " " + s
    if line:
        lines.append(line)
    return (b"P3\n%d %d\n255\n" % (w, h)) + "\n".join(lines).encode() + b"\n"


def write_ppm(path, image, ascii=False):
    """Write an (H, W, 3) uint8 image as PPM.  An existing file is only replaced by the
    complete new one (written to a temporary file in the same folder, then renamed)."""
    atomic_write(path, encode_ppm(image, ascii))


_HEADER_TOKEN = re.compile(rb"(?:\s|#[^\n\r]*[\n\r]?)*([^\s#]+)")


def read_ppm(path):
    """Read a P3 or P6 file: (H, W, 3) uint8.  Comments are allowed anywhere in the header
    (and in P3 data); any maxval 1..65535 is accepted and rescaled to 0..255 when not 255."""
    with open(path, "rb") as f:
        data = f.read()
    pos, fields = 0, []
    for _ in range(4):
        m = _HEADER_TOKEN.match(data, pos)
        if not m:
            raise ImageFormatError(f"{path}: truncated PPM header")
        fields.append(m.group(1))
        pos = m.end()
    magic = fields[0]
    if magic not in (b"P3", b"P6"):
        raise ImageFormatError(f"{path}: not a PPM file (magic {magic[:8]!r}; need P3 or P6)")
    try:
        w, h, maxval = (int(x) for x in fields[1:])
    except ValueError:
        raise ImageFormatError(f"{path}: bad PPM header {fields[1:]}") from None
    if w < 1 or h < 1 or not 1 <= maxval <= 65535:
        raise ImageFormatError(f"{path}: bad PPM size {w}x{h} or maxval {maxval}")
    n = w * h * 3
    if magic == b"P6":
        pos += 1                          # exactly one whitespace byte ends the header
        dtype = np.dtype(">u2") if maxval > 255 else np.dtype(np.uint8)
        raw = data[pos:pos + n * dtype.itemsize]
        if len(raw) < n * dtype.itemsize:
            raise ImageFormatError(f"{path}: raster is {len(raw)} bytes, "
                                   f"{n * dtype.itemsize} needed for {w}x{h}")
        vals = np.frombuffer(raw, dtype).astype(np.int64)
    else:
        body = re.sub(rb"#[^\n\r]*", b" ", data[pos:])
        try:
            vals = np.array(body.split()[:n], dtype=np.int64)
        except ValueError:
            raise ImageFormatError(f"{path}: non-numeric value in P3 data") from None
        if vals.size < n:
            raise ImageFormatError(f"{path}: {vals.size} values, {n} needed for {w}x{h}")
    if vals.max(initial=0) > maxval:
        raise ImageFormatError(f"{path}: a value exceeds maxval {maxval}")
    if maxval != 255:
        vals = (vals * 255 * 2 + maxval) // (2 * maxval)
    return vals.astype(np.uint8).reshape(h, w, 3)


def encode_pgm16(values, comment=""):
    """The bytes of a binary 16-bit PGM (P5, maxval 65535, big-endian) for (H, W) values
    0..65535; ``comment`` lines go in the header."""
    vals = np.asarray(values)
    if vals.ndim != 2:
        raise ImageFormatError(f"PGM: expected an (H, W) array, got shape {vals.shape}")
    h, w = vals.shape
    notes = "".join(f"# {line}\n" for line in comment.splitlines())
    return (b"P5\n" + notes.encode() + b"%d %d\n65535\n" % (w, h)
            + np.clip(vals, 0, 65535).astype(">u2").tobytes())


def read_pgm(path):
    """Read a binary PGM (P5) file: (H, W) uint8 for maxval < 256, else uint16."""
    with open(path, "rb") as f:
        data = f.read()
    pos, fields = 0, []
    for _ in range(4):
        m = _HEADER_TOKEN.match(data, pos)
        if not m:
            raise ImageFormatError(f"{path}: truncated PGM header")
        fields.append(m.group(1))
        pos = m.end()
    if fields[0] != b"P5":
        raise ImageFormatError(f"{path}: not a binary PGM file (magic {fields[0][:8]!r})")
    try:
        w, h, maxval = (int(x) for x in fields[1:])
    except ValueError:
        raise ImageFormatError(f"{path}: bad PGM header {fields[1:]}") from None
    dtype = np.dtype(">u2") if maxval > 255 else np.dtype(np.uint8)
    raw = data[pos + 1:pos + 1 + w * h * dtype.itemsize]
    if len(raw) < w * h * dtype.itemsize:
        raise ImageFormatError(f"{path}: raster is {len(raw)} bytes, "
                               f"{w * h * dtype.itemsize} needed for {w}x{h}")
    out = np.frombuffer(raw, dtype).reshape(h, w)
    return out.astype(np.uint16 if maxval > 255 else np.uint8)
