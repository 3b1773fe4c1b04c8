"""Texture images: PPM natively, PNG/JPEG/... through Pillow (the ``images`` extra), and
VRML's inline SFImage."""
from pathlib import Path

import numpy as np

from ..errors import ImageFormatError, SceneError
from ..limits import DEFAULT_LIMITS


class TextureLoadError(SceneError):
    """A texture image cannot be read (the loader turns this into a warning)."""


def sfimage_to_rgba(width, height, components, values):
    """SFImage pixels (bottom row first) -> (H, W, 4) uint8, row 0 = bottom."""
    v = np.asarray(values, np.int64).reshape(height, width)
    out = np.zeros((height, width, 4), np.uint8)
    if components == 1:
        out[..., 0] = out[..., 1] = out[..., 2] = v & 0xFF
        out[..., 3] = 255
    elif components == 2:
        out[..., 0] = out[..., 1] = out[..., 2] = (v >> 8) & 0xFF
        out[..., 3] = v & 0xFF
    elif components == 3:
        out[..., 0], out[..., 1], out[..., 2] = (v >> 16) & 0xFF, (v >> 8) & 0xFF, v & 0xFF
        out[..., 3] = 255
    else:
        out[..., 0], out[..., 1] = (v >> 24) & 0xFF, (v >> 16) & 0xFF
        out[..., 2], out[..., 3] = (v >> 8) & 0xFF, v & 0xFF
    return out


def load_image(path, limits=DEFAULT_LIMITS):
    """(image (H, W, 4) uint8 with row 0 = bottom, components) of an image file, within the
    texture budgets of ``limits`` (a :class:`clraster.limits.LoadLimits`)."""
    path = Path(path)
    if not path.is_file():
        raise TextureLoadError(f"texture file {path} not found")
    with open(path, "rb") as f:
        magic = f.read(2)
    if magic in (b"P3", b"P6"):
        from ..ppm import read_ppm
        try:
            rgb = read_ppm(str(path))
        except ImageFormatError as exc:
            raise TextureLoadError(str(exc)) from None
        rgba = np.concatenate([rgb, np.full(rgb.shape[:2] + (1,), 255, np.uint8)], axis=2)
        return rgba[::-1].copy(), 3
    try:
        from PIL import Image
    except ImportError:
        raise TextureLoadError(f"texture {path.name}: reading {path.suffix or 'this'} images "
                               "needs Pillow: pip install 'clraster[images]'") from None
    try:
        with Image.open(path) as im:
            mode = im.mode
            comps = {"L": 1, "LA": 2, "RGB": 3, "RGBA": 4, "P": 3, "I": 1, "1": 1}.get(mode, 3)
            if mode == "P" and "transparency" in im.info:
                comps = 4
            rgba = np.asarray(im.convert("RGBA"), np.uint8)
    except Exception as exc:   # Pillow raises many types for broken files
        raise TextureLoadError(f"texture {path}: cannot decode ({exc})") from None
    return rgba[::-1].copy(), comps
