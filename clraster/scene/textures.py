"""Texture images: PPM natively, PNG/JPEG/... through Pillow (the ``images`` extra), and
VRML's inline SFImage.

A texture file is read through :mod:`clraster.scene.files` (regular files only, at most
``limits.max_texture_file_bytes``, inside ``limits.confine`` when set).  Its declared size
(the PPM header, or what Pillow reads of the header before decoding) is checked against
``limits.max_texture_pixels`` before any pixel is decoded; a texture past
``limits.max_texture_edge_px`` on a side is downscaled by a whole factor with a box filter
(deterministic), with a :class:`~clraster.scene.files.LoadWarning`."""
import io
import math
import warnings
from pathlib import Path

import numpy as np

from ..errors import ImageFormatError, SceneError, printable
from ..limits import DEFAULT_LIMITS
from ..images.ppm import decode_ppm, parse_header
from .files import FileRefused, LoadWarning, read_bytes, routed_warnings, shown

#: texels summed at once when downscaling (bounds the uint32 temporary to ~64 MB)
_REDUCE_STRIP_TEXELS = 1 << 24


class TextureLoadError(SceneError):
    """A texture image cannot be read (the loader turns this into a warning)."""


def _box_reduce(image, factor):
    """(H, W, C) uint8 -> (ceil(H/f), ceil(W/f), C): each texel the rounded mean of its
    f x f block (the blocks at the far edges may be smaller)."""
    h, w, c = image.shape
    h2 = -(-h // factor)
    out = np.empty((h2, -(-w // factor), c), np.uint8)
    cols = np.arange(0, w, factor)
    col_n = np.diff(np.append(cols, w))
    strip = max(1, _REDUCE_STRIP_TEXELS // (w * c * factor))     # output rows per pass
    for r0 in range(0, h2, strip):
        src = image[r0 * factor:min(h, (r0 + strip) * factor)]
        rows = np.arange(0, src.shape[0], factor)
        row_n = np.diff(np.append(rows, src.shape[0]))
        sums = np.add.reduceat(np.add.reduceat(src, rows, axis=0, dtype=np.uint32),
                               cols, axis=1)
        n = (row_n[:, None, None] * col_n[None, :, None]).astype(np.uint32)
        out[r0:r0 + len(rows)] = (sums + n // 2) // n
    return out


def fit_edge(rgba, max_edge_px, what):
    """``rgba`` downscaled by the least whole factor that brings both sides within
    ``max_edge_px``, with a :class:`LoadWarning` naming ``what``; as it is when it fits."""
    h, w = rgba.shape[:2]
    if max(h, w) <= max_edge_px:
        return rgba
    factor = -(-max(h, w) // max_edge_px)
    small = _box_reduce(rgba, factor)
    warnings.warn(LoadWarning(f"{what}: {w}x{h} texels downscaled to {small.shape[1]}x"
                              f"{small.shape[0]}, the device's texture edge "
                              f"(LoadLimits.max_texture_edge_px = {max_edge_px})"))
    return small


def _sfimage_values(values, components, count):
    """The pixel values as int64, each masked to its ``components`` bytes (values may be
    any integers the parser read, past 64 bits or negative)."""
    mask = (1 << (8 * components)) - 1
    try:
        v = np.asarray(values)
        if v.dtype.kind not in "iu":
            raise TypeError
        v = v.astype(np.int64, copy=False)
    except (OverflowError, TypeError, ValueError):   # beyond int64, or not a plain array
        try:
            v = np.fromiter((int(x) & mask for x in values), np.int64, count=count)
        except (TypeError, ValueError, OverflowError):
            raise TextureLoadError("SFImage pixel values must be whole numbers") from None
    return v.reshape(-1) & mask


def sfimage_to_rgba(width, height, components, values, limits=DEFAULT_LIMITS):
    """SFImage pixels (bottom row first) -> (H, W, 4) uint8, row 0 = bottom.  The declared
    size must match the values given (nothing is allocated from the size alone); an image
    past ``limits.max_texture_edge_px`` on a side is downscaled."""
    try:
        w, h, nc = int(width), int(height), int(components)
        count = len(values)
    except (TypeError, ValueError, OverflowError):
        raise TextureLoadError("SFImage needs a width, a height, components and a list of "
                               "pixel values") from None
    if not 1 <= nc <= 4 or w < 1 or h < 1:
        raise TextureLoadError(f"SFImage {w}x{h} with {nc} components: width and height "
                               "must be positive and components 1 to 4")
    if w * h != count:
        raise TextureLoadError(f"SFImage declares {w}x{h} = {w * h} pixels but gives {count}")
    v = _sfimage_values(values, nc, count).reshape(h, w)
    out = np.empty((h, w, 4), np.uint8)
    if nc == 1:
        out[..., 0] = out[..., 1] = out[..., 2] = v
        out[..., 3] = 255
    elif nc == 2:
        out[..., 0] = out[..., 1] = out[..., 2] = v >> 8
        out[..., 3] = v & 0xFF
    elif nc == 3:
        out[..., 0], out[..., 1], out[..., 2] = v >> 16, (v >> 8) & 0xFF, v & 0xFF
        out[..., 3] = 255
    else:
        out[..., 0], out[..., 1] = v >> 24, (v >> 16) & 0xFF
        out[..., 2], out[..., 3] = (v >> 8) & 0xFF, v & 0xFF
    return fit_edge(out, limits.max_texture_edge_px, f"SFImage {w}x{h}")


def _over_budget(what, w, h, limits):
    return TextureLoadError(f"{what}: {w}x{h} pixels, more than the texture budget of "
                            f"{limits.max_texture_pixels} (LoadLimits.max_texture_pixels)")


def _from_ppm(data, what, limits):
    try:
        _, w, h, _, _ = parse_header(data, what, (b"P3", b"P6"), "PPM")
        if w * h > limits.max_texture_pixels:
            raise _over_budget(what, w, h, limits)
        rgb = decode_ppm(data, what)
    except ImageFormatError as exc:
        raise TextureLoadError(str(exc)) from None
    rgba = np.empty(rgb.shape[:2] + (4,), np.uint8)
    rgba[..., :3] = rgb[::-1]
    rgba[..., 3] = 255
    return rgba, 3


#: the image formats Pillow may read a texture as: raster formats that Pillow decodes
#: itself (not EPS or PDF, which it hands to other programs)
PILLOW_FORMATS = ("PNG", "JPEG", "GIF", "BMP", "TIFF", "PPM", "TGA", "SGI", "WEBP")

_PIL_COMPONENTS = {"L": 1, "LA": 2, "La": 2, "RGB": 3, "RGBA": 4, "RGBa": 4, "P": 3,
                   "PA": 4, "I": 1, "I;16": 1, "I;16B": 1, "I;16L": 1, "F": 1, "1": 1}


def _from_pillow(data, what, limits):
    """Decode with Pillow, checking the size its header declares before decoding; the
    warnings Pillow raises come back as :class:`LoadWarning` naming the texture."""
    try:
        from PIL import Image
    except ImportError:
        raise TextureLoadError(f"{what}: reading {Path(what).suffix or 'this kind of'} "
                               "images needs Pillow: pip install 'clraster[images]'") from None
    raised = []
    with routed_warnings(lambda message, category: raised.append((message, category))):
        rgba, comps = _decode_pillow(Image, data, what, limits)
    for message, category in raised:
        # Pillow's decompression-bomb warning: the texture budget was checked above instead
        if category.__name__ != "DecompressionBombWarning":
            warnings.warn(LoadWarning(f"{what}: {category.__name__}: "
                                      f"{printable(str(message), 80)}"))
    return rgba, comps


def _decode_pillow(Image, data, what, limits):
    try:
        # reads the header; pixels are decoded later
        im = Image.open(io.BytesIO(data), formats=PILLOW_FORMATS)
    except Image.DecompressionBombError:
        raise TextureLoadError(f"{what}: more pixels than Pillow's decompression-bomb "
                               "limit (PIL.Image.MAX_IMAGE_PIXELS)") from None
    except Exception:                          # Pillow raises many types for unknown data
        raise TextureLoadError(f"{what}: not an image format clraster can read "
                               f"({', '.join(PILLOW_FORMATS)})") from None
    with im:
        w, h = im.size
        if w * h > limits.max_texture_pixels and im.format == "JPEG":
            # JPEG decodes at 1/2, 1/4 or 1/8 scale for free: ask for the budget's size
            scale = max(w / limits.max_texture_edge_px, h / limits.max_texture_edge_px,
                        math.sqrt(w * h / limits.max_texture_pixels))
            im.draft(None, (max(1, int(w / scale)), max(1, int(h / scale))))
            w, h = im.size
        if w < 1 or h < 1 or w * h > limits.max_texture_pixels:
            raise _over_budget(what, w, h, limits)
        comps = _PIL_COMPONENTS.get(im.mode, 3)
        if im.mode == "P" and "transparency" in im.info:
            comps = 4
        try:
            rgba = np.array(im.convert("RGBA").transpose(Image.Transpose.FLIP_TOP_BOTTOM),
                              np.uint8)
        except MemoryError:
            raise TextureLoadError(f"{what}: {w}x{h} pixels: out of memory decoding it") \
                from None
        except Exception as exc:               # broken or truncated data, odd modes
            raise TextureLoadError(f"{what}: cannot decode ({type(exc).__name__})") from None
    return rgba, comps


def load_image(path, limits=DEFAULT_LIMITS):
    """(image (H, W, 4) uint8 with row 0 = bottom, components) of an image file, within the
    texture budgets of ``limits`` (a :class:`clraster.limits.LoadLimits`).  Every failure
    is a :class:`TextureLoadError` naming the file, never quoting its content."""
    what = f"texture file {shown(path)}"
    try:
        data = read_bytes(path, limits.max_texture_file_bytes, "texture file",
                          "max_texture_file_bytes", limits.confine)
    except FileRefused as exc:
        raise TextureLoadError(str(exc)) from None
    if data[:2] in (b"P3", b"P6"):
        rgba, comps = _from_ppm(data, what, limits)
    else:
        rgba, comps = _from_pillow(data, what, limits)
    del data
    return fit_edge(rgba, limits.max_texture_edge_px, what), comps
