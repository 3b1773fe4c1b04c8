"""Text to values, the same for command-line options and job files (JSON, CSV cells)."""
import numpy as np

from .errors import RenderOptionError, printable, quote


def _shown(value):
    """A value given by a user or a job file, short and escaped, for a message."""
    return quote(value) if isinstance(value, str) else printable(repr(value), 60)


def parse_size(text):
    """'WxH' (or a [W, H] pair, as JSON writes it) -> (W, H) positive ints."""
    try:
        parts = list(text) if isinstance(text, (list, tuple)) else str(text).lower().split("x")
        w, h = (int(v) for v in parts)
    except (TypeError, ValueError, OverflowError):
        raise RenderOptionError(f"size {_shown(text)}: use WxH, e.g. 640x480") from None
    if w < 1 or h < 1:
        raise RenderOptionError(f"size {_shown(text)}: both sides must be at least 1 pixel")
    return w, h


def parse_bool(value):
    if isinstance(value, bool):
        return value
    text = str(value).strip().lower()
    if text in ("1", "true", "yes", "on"):
        return True
    if text in ("0", "false", "no", "off", ""):
        return False
    raise RenderOptionError(f"{_shown(value)} is not a yes/no value (use true or false)")


def convert(key, kind, value):
    """``value`` as ``kind`` (a type, or "bool"), or a RenderOptionError naming ``key``."""
    try:
        if kind == "bool":
            return parse_bool(value)
        if kind is int and isinstance(value, float) and value != int(value):
            raise ValueError("not a whole number")
        return kind(value)
    except (TypeError, ValueError, OverflowError):
        raise RenderOptionError(f"{key} {_shown(value)}: expected "
                                f"{getattr(kind, '__name__', kind)}") from None


def parse_vector(text, name="vector"):
    """'X,Y,Z' (or spaces, or a list of three numbers) -> a tuple of three finite floats."""
    if isinstance(text, str):
        parts = text.replace(",", " ").split()
    else:
        parts = text
    try:
        vec = tuple(float(v) for v in parts)
    except (TypeError, ValueError, OverflowError):
        vec = ()
    if len(vec) != 3 or not all(np.isfinite(vec)):
        raise RenderOptionError(f"{name} {_shown(text)}: give three numbers, e.g. 0,1.5,4")
    return vec
