"""Text to values, the same for command-line options and job files (JSON, CSV cells)."""
import numpy as np

from .errors import RenderOptionError


def parse_size(text):
    """'WxH' (or a [W, H] pair, as JSON writes it) -> (W, H) positive ints."""
    try:
        parts = list(text) if isinstance(text, (list, tuple)) else str(text).lower().split("x")
        w, h = (int(v) for v in parts)
    except (TypeError, ValueError):
        raise RenderOptionError(f"size {text!r}: use WxH, e.g. 640x480") from None
    if w < 1 or h < 1:
        raise RenderOptionError(f"size {text!r}: both sides must be at least 1 pixel")
    return w, h


def parse_bool(value):
    if isinstance(value, bool):
        return value
    text = str(value).strip().lower()
    if text in ("1", "true", "yes", "on"):
        return True
    if text in ("0", "false", "no", "off", ""):
        return False
    raise RenderOptionError(f"{value!r} is not a yes/no value (use true or false)")


def convert(key, kind, value):
    """``value`` as ``kind`` (a type, or "bool"), or a RenderOptionError naming ``key``."""
    try:
        if kind == "bool":
            return parse_bool(value)
        return kind(value)
    except (TypeError, ValueError):
        raise RenderOptionError(f"{key} {value!r}: expected {getattr(kind, '__name__', kind)}") \
            from None


def parse_vector(text, name="vector"):
    """'X,Y,Z' (or spaces, or a list of three numbers) -> a tuple of three finite floats."""
    if isinstance(text, str):
        parts = text.replace(",", " ").split()
    else:
        parts = list(text)
    try:
        vec = tuple(float(v) for v in parts)
    except (TypeError, ValueError):
        vec = ()
    if len(vec) != 3 or not all(np.isfinite(vec)):
        raise RenderOptionError(f"{name} {text!r}: give three numbers, e.g. 0,1.5,4")
    return vec
