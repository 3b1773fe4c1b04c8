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


def _read_header(path, magics, kind):
    """(file bytes, magic, width, height, maxval, offset after the header's last token)."""
    with open(path, "rb") as f:
        data = f.read()
    pos, fields = 0, []
    for _ in range(4):
        m = _HEADER_TOKEN.match(data, pos)
        if not m:
            raise ImageFormatError(f"{path}: truncated {kind} header")
        fields.append(m.group(1))
        pos = m.end()
    magic = fields[0]
    if magic not in magics:
        need = " or ".join(m.decode() for m in magics)
        raise ImageFormatError(f"{path}: not a {kind} file (magic {magic[:8]!r}; need {need})")
    try:
        w, h, maxval = (int(x) for x in fields[1:])
    except ValueError:
        raise ImageFormatError(f"{path}: bad {kind} header {fields[1:]}") from None
    if w < 1 or h < 1 or not 1 <= maxval <= 65535:
        raise ImageFormatError(f"{path}: bad {kind} size {w}x{h} or maxval {maxval}")
    return data, magic, w, h, maxval, pos


def _binary_raster(path, data, pos, n, maxval, w, h):
    """n samples of a binary raster (one whitespace byte ends the header), as int64."""
    dtype = np.dtype(">u2") if maxval > 255 else np.dtype(np.uint8)
    raw = data[pos + 1:pos + 1 + n * dtype.itemsize]
    if len(raw) < n * dtype.itemsize:
        raise ImageFormatError(f"{path}: raster is {len(raw)} bytes, "
                               f"{n * dtype.itemsize} needed for {w}x{h}")
    return np.frombuffer(raw, dtype).astype(np.int64)


def read_ppm(path):
    """Read a P3 or P6 file: (H, W, 3) uint8.  Comments are allowed anywhere in the header
    (and in P3 data); any maxval 1..65535 is accepted and rescaled to 0..255 when not 255."""
    data, magic, w, h, maxval, pos = _read_header(path, (b"P3", b"P6"), "PPM")
    n = w * h * 3
    if magic == b"P6":
        vals = _binary_raster(path, data, pos, n, maxval, w, h)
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
    """Read a binary PGM (P5) file: (H, W) uint8 for maxval < 256, else uint16 (values as
    stored, not rescaled)."""
    data, _, w, h, maxval, pos = _read_header(path, (b"P5",), "PGM")
    vals = _binary_raster(path, data, pos, w * h, maxval, w, h)
    return vals.astype(np.uint16 if maxval > 255 else np.uint8).reshape(h, w)
