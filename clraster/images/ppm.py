"""Netpbm files: PPM (P3/P6) colour images, and 16-bit PGM (P5) for depth maps."""
import os
import re
import stat

import numpy as np

from ..errors import ImageFormatError, printable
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


#: longest header token (width, height, maxval) accepted: 65535 has 5 digits, sizes fewer
#: than 10; anything longer is not a size any file really has
_TOKEN_CHARS = 10
#: bytes of P3 text converted to numbers at once (keeps the temporary token lists small)
_P3_CHUNK_BYTES = 1 << 22
_HEADER_TOKEN = re.compile(rb"(?:\s|#[^\n\r]*[\n\r]?)*([^\s#]+)")
_ASCII_SPACE = b" \t\n\r\v\f"
_COMMENT = re.compile(rb"#[^\n\r]*")


def parse_header(data, name, magics, kind):
    """(magic, width, height, maxval, offset of the raster) of the Netpbm file ``data``
    (bytes-like); ``name`` is the file named in messages.  Comments may stand between any
    two header tokens.  The sizes are checked for sense here, and against the bytes present
    by the decoders, before anything is allocated: :class:`ImageFormatError` otherwise."""
    pos, fields = 0, []
    for _ in range(4):
        m = _HEADER_TOKEN.match(data, pos)
        if not m:
            raise ImageFormatError(f"{name}: truncated {kind} header")
        fields.append(bytes(m.group(1)[:_TOKEN_CHARS + 1]))
        pos = m.end()
        if len(fields) == 1 and fields[0] not in magics:
            need = " or ".join(m.decode() for m in magics)
            raise ImageFormatError(f"{name}: not a {kind} file (need magic {need})")
    if not all(f.isdigit() and len(f) <= _TOKEN_CHARS for f in fields[1:]):
        raise ImageFormatError(f"{name}: {kind} header needs a width, a height and a maxval "
                               "as whole numbers")
    w, h, maxval = (int(x) for x in fields[1:])
    if w < 1 or h < 1:
        raise ImageFormatError(f"{name}: {kind} size {w}x{h} has no pixels")
    if not 1 <= maxval <= 65535:
        raise ImageFormatError(f"{name}: {kind} maxval {maxval} is not in 1..65535")
    # One whitespace byte ends the header; a comment there ends at its newline.
    if data[pos:pos + 1] == b"#":
        pos = _COMMENT.match(data, pos).end()
    if pos < len(data) and data[pos] not in _ASCII_SPACE:
        raise ImageFormatError(f"{name}: {kind} maxval must be followed by whitespace")
    return fields[0], w, h, maxval, pos + 1


def _binary_raster(name, data, pos, n, maxval, w, h):
    """n samples of a binary raster (8-bit, or 16-bit big-endian past maxval 255), int64."""
    dtype = np.dtype(">u2") if maxval > 255 else np.dtype(np.uint8)
    need = n * dtype.itemsize
    have = max(len(data) - pos, 0)
    if have < need:
        raise ImageFormatError(f"{name}: raster is {have} bytes, {need} needed for {w}x{h}")
    return np.frombuffer(data, dtype, count=n, offset=pos).astype(np.int64)


def _ascii_raster(name, data, pos, n, w, h):
    """n samples of a P3 raster (decimal numbers, comments allowed between them), int64.
    Every sample takes at least two bytes (a digit and a separator, but the last), so the
    count is checked against the bytes present before anything is allocated; the text is
    converted a chunk at a time, so no list of all its tokens is ever made."""
    if 2 * n - 1 > len(data) - pos:
        raise ImageFormatError(f"{name}: {max(len(data) - pos, 0)} bytes of P3 data cannot "
                               f"hold the {n} values of {w}x{h}")
    body = bytes(data[pos:])
    if b"#" in body:                      # a comment runs to the end of its line
        body = _COMMENT.sub(b" ", body)
    vals = np.empty(n, np.int64)
    got, pos = 0, 0
    while got < n and pos < len(body):
        end = min(len(body), pos + _P3_CHUNK_BYTES)
        if end < len(body):              # cut after a separator, so no number is split
            cut = max(body.rfind(c, pos, end) for c in (b" ", b"\t", b"\n", b"\r"))
            end = cut + 1 if cut >= pos else end
        chunk = body[pos:end]
        pos = end
        if chunk.translate(None, b"0123456789" + _ASCII_SPACE):
            raise ImageFormatError(f"{name}: P3 data holds something other than whole numbers")
        tokens = chunk.split()[:n - got]
        if tokens and max(map(len, tokens)) > _TOKEN_CHARS:
            raise ImageFormatError(f"{name}: a P3 value has more than {_TOKEN_CHARS} digits")
        vals[got:got + len(tokens)] = np.array(tokens, dtype=f"S{_TOKEN_CHARS}").astype(np.int64)
        got += len(tokens)
    if got < n:
        raise ImageFormatError(f"{name}: {got} values, {n} needed for {w}x{h}")
    return vals


def decode_ppm(data, name="PPM data"):
    """A P3 or P6 file's bytes -> (H, W, 3) uint8.  Comments are allowed anywhere in the
    header (and in P3 data); any maxval 1..65535 is accepted and rescaled to 0..255 when
    not 255.  Anything malformed raises :class:`ImageFormatError` naming ``name``."""
    magic, w, h, maxval, pos = parse_header(data, name, (b"P3", b"P6"), "PPM")
    n = w * h * 3
    if magic == b"P6":
        vals = _binary_raster(name, data, pos, n, maxval, w, h)
    else:
        vals = _ascii_raster(name, data, pos, n, w, h)
    if vals.max(initial=0) > maxval:
        raise ImageFormatError(f"{name}: a value exceeds maxval {maxval}")
    if maxval != 255:
        vals = (vals * 255 * 2 + maxval) // (2 * maxval)
    return vals.astype(np.uint8).reshape(h, w, 3)


def _read_file(path):
    """The bytes of the regular file ``path``; FIFOs and devices are refused without
    blocking, and every failure is an :class:`ImageFormatError` naming the file."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) \
        | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(path, flags)
    except (OSError, ValueError) as exc:
        raise ImageFormatError(f"{printable(os.fsdecode(path))}: cannot read "
                               f"({getattr(exc, 'strerror', None) or exc})") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise ImageFormatError(f"{printable(os.fsdecode(path))}: not a regular file")
        with os.fdopen(fd, "rb", closefd=False) as f:
            return f.read()
    except OSError as exc:
        raise ImageFormatError(f"{printable(os.fsdecode(path))}: cannot read "
                               f"({exc.strerror})") from None
    finally:
        os.close(fd)


def read_ppm(path):
    """Read a P3 or P6 file: (H, W, 3) uint8 (see :func:`decode_ppm`).  Only regular files
    are read; every failure, the file's or its content's, is an :class:`ImageFormatError`."""
    return decode_ppm(_read_file(path), printable(os.fsdecode(path)))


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


def decode_pgm(data, name="PGM data"):
    """A binary PGM (P5) file's bytes -> (H, W) uint8 for maxval < 256, else uint16 (values
    as stored, not rescaled; a value past maxval is an :class:`ImageFormatError`)."""
    _, w, h, maxval, pos = parse_header(data, name, (b"P5",), "PGM")
    vals = _binary_raster(name, data, pos, w * h, maxval, w, h)
    if vals.max(initial=0) > maxval:
        raise ImageFormatError(f"{name}: a value exceeds maxval {maxval}")
    return vals.astype(np.uint16 if maxval > 255 else np.uint8).reshape(h, w)


def read_pgm(path):
    """Read a binary PGM (P5) file (see :func:`decode_pgm`); only regular files are read,
    and every failure is an :class:`ImageFormatError`."""
    return decode_pgm(_read_file(path), printable(os.fsdecode(path)))
