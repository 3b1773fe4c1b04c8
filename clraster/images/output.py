"""A frame's files, chosen by the output name's extension, encoded to bytes and written whole.

Encoding and writing are separate so that a worker process (or a Dask worker on another
machine) can encode and return bytes, and the caller writes them where it wants.

colour:  .ppm (P6, or P3 with ascii=True) and .png need nothing; .jpg/.jpeg, .bmp, .tif/.tiff,
         .webp and .gif go through Pillow (``pip install 'clraster[images]'``).
depth:   .pgm: 16-bit, 0 at the nearest drawn pixel, 65534 at the farthest, 65535 where
         nothing was drawn (the distances are in a header comment); .npy: float32
         distances along the view axis, inf where nothing was drawn.
ids:     .npy: int32 triangle index, -1 where nothing was drawn."""
import errno
import io
import os

import numpy as np

from ..errors import ImageFormatError
from .fileio import atomic_write, check_file_name, write_all
from .png import encode_png
from .ppm import encode_pgm16, encode_ppm

PILLOW_FORMATS = {".jpg": "JPEG", ".jpeg": "JPEG", ".bmp": "BMP", ".tif": "TIFF",
                  ".tiff": "TIFF", ".webp": "WEBP", ".gif": "GIF"}
COLOR_EXTENSIONS = (".ppm", ".png") + tuple(PILLOW_FORMATS)
DEPTH_BACKGROUND = 65535        # .pgm depth value where nothing was drawn
DEPTH_FARTHEST = 65534          # .pgm depth value of the farthest drawn pixel


def _ext(path):
    return os.path.splitext(os.fspath(path))[1].lower()


def encode_image(path, rgb, ascii=False):
    """The bytes of ``rgb`` (H, W, 3) uint8 in the format ``path``'s extension names."""
    ext = _ext(path)
    if ext == ".ppm":
        return encode_ppm(rgb, ascii)
    if ascii:
        raise ImageFormatError(f"{path}: ascii (P3) output is for .ppm files only")
    if ext == ".png":
        return encode_png(rgb)
    if ext in PILLOW_FORMATS:
        try:
            from PIL import Image
        except ImportError:
            raise ImageFormatError(
                f"{path}: {PILLOW_FORMATS[ext]} output needs Pillow: pip install "
                "'clraster[images]' (or write .png or .ppm, which need nothing more)") from None
        buf = io.BytesIO()
        Image.fromarray(np.ascontiguousarray(rgb)).save(buf, format=PILLOW_FORMATS[ext])
        return buf.getvalue()
    raise ImageFormatError(f"{path}: unknown image extension {ext or '(none)'!r}; use one of "
                           + ", ".join(COLOR_EXTENSIONS))


def _npy(array):
    buf = io.BytesIO()
    np.save(buf, array, allow_pickle=False)
    return buf.getvalue()


def encode_depth(path, depth):
    """The bytes of a depth map file (.pgm normalised 16-bit, or .npy float32 distances)."""
    depth = np.asarray(depth, np.float32)
    ext = _ext(path)
    if ext == ".npy":
        return _npy(depth)
    if ext != ".pgm":
        raise ImageFormatError(f"{path}: depth output is .pgm (16-bit) or .npy (float32)")
    drawn = np.isfinite(depth)
    values = np.full(depth.shape, DEPTH_BACKGROUND, np.uint16)
    if drawn.any():
        near, far = float(depth[drawn].min()), float(depth[drawn].max())
        scale = DEPTH_FARTHEST / (far - near) if far > near else 0.0
        values[drawn] = np.rint((depth[drawn].astype(np.float64) - near) * scale)
        comment = (f"clraster depth: distance along the view axis, linear; 0 = {near!r}, "
                   f"{DEPTH_FARTHEST} = {far!r}, {DEPTH_BACKGROUND} = nothing drawn")
    else:
        comment = f"clraster depth: nothing drawn ({DEPTH_BACKGROUND} everywhere)"
    return encode_pgm16(values, comment)


def encode_ids(path, triangle_id):
    if _ext(path) != ".npy":
        raise ImageFormatError(f"{path}: triangle ids are written as .npy (int32)")
    return _npy(np.asarray(triangle_id, np.int32))


def frame_files(frame, output=None, depth_out=None, id_out=None, ascii=False):
    """{path: bytes} of the files asked for a :class:`Frame` (paths left as given)."""
    _distinct(output, depth_out, id_out)
    files = {}
    if output is not None:
        files[os.fspath(output)] = encode_image(output, frame.color, ascii)
    if depth_out is not None:
        files[os.fspath(depth_out)] = encode_depth(depth_out, frame.depth)
    if id_out is not None:
        files[os.fspath(id_out)] = encode_ids(id_out, frame.triangle_id)
    return files


def _distinct(*paths):
    """Refuse one file named for two outputs (one would silently replace the other)."""
    seen = set()
    for path in paths:
        if path is None:
            continue
        key = os.path.abspath(os.fspath(path))
        if key in seen:
            raise ImageFormatError(f"{path}: named for two outputs; give each its own file")
        seen.add(key)


def write_files(files, make_dirs=True):
    """Write {path: bytes}, all or none: each file goes to its temporary first and they are
    moved to their names only when every one is complete, so a failed second file (a
    folder in its place, a full disk) leaves the first untouched.  ``make_dirs`` creates
    missing folders."""
    if make_dirs:
        for path in files:
            check_file_name(path)
            try:
                os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
            except OSError as exc:      # a file where a folder should be, no permission
                code = (errno.ENOTDIR if isinstance(exc, FileExistsError)
                        else exc.errno or errno.EIO)
                raise OSError(code, f"cannot make its folder ({os.strerror(code)})",
                              os.fspath(path)) from None
    write_all(files)


def write_image(path, rgb, ascii=False):
    """Write an (H, W, 3) uint8 image in the format ``path``'s extension names."""
    atomic_write(path, encode_image(path, rgb, ascii))


def check_names(output=None, depth_out=None, id_out=None, ascii=False):
    """Raise ImageFormatError now, before any rendering, if a file could not be written in
    the format its name asks for (by encoding a 1x1 stand-in)."""
    probe = np.zeros((1, 1), np.float32)
    _distinct(output, depth_out, id_out)
    for path in (output, depth_out, id_out):
        if path is not None:
            check_file_name(path)
    if output is not None:
        encode_image(output, np.zeros((1, 1, 3), np.uint8), ascii)
    if depth_out is not None:
        encode_depth(depth_out, probe)
    if id_out is not None:
        encode_ids(id_out, probe)

