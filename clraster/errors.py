"""Typed errors.  Every message says what to do about it."""


class ClrasterError(Exception):
    """Base class of every error clraster raises on purpose."""


class DeviceError(ClrasterError):
    """No usable OpenCL platform/device, or a device spec that matches none."""


class KernelBuildError(ClrasterError):
    """An OpenCL program failed to build; the message carries the compiler log."""


class LayoutMismatchError(ClrasterError):
    """A struct shared with the kernels has a different layout on the device."""


class CapacityError(ClrasterError):
    """A frame needs more than a hard limit allows (viewport size, bin entries)."""


class SceneError(ClrasterError):
    """A scene cannot be read or built: wrong version, bad reference, bad arrays."""


class ParseError(SceneError):
    """A syntax error in a scene file; ``filename``, ``line`` and ``column`` say where."""

    def __init__(self, filename, line, column, message):
        self.filename, self.line, self.column = filename, line, column
        # the name may come from a file (an inline's) or a user: escaped and capped like
        # the message itself, so the error prints as one safe line anywhere
        super().__init__(printable(f"{filename}:{line}:{column}: {message}"))


class RenderOptionError(ClrasterError, ValueError):
    """A render option has a value that is not allowed."""


class ImageFormatError(ClrasterError):
    """An image file cannot be parsed, or cannot be written in the format its name asks
    for (an unknown extension, or a format whose optional package is not installed)."""


class BudgetError(SceneError):
    """A scene needs more than a load budget allows (triangles, bytes); the message names
    the budget and how to raise it (see :class:`clraster.limits.LoadLimits`)."""


#: longest piece of file content or name quoted in a message, and longest message line
QUOTE_CHARS = 60
LINE_CHARS = 400


def printable(text, limit=LINE_CHARS):
    """``text`` safe for a terminal: control characters (newlines and escapes included) as
    backslash escapes, cut to ``limit`` characters with an ellipsis."""
    text = str(text)
    if len(text) > 4 * limit:                 # never escape megabytes to keep a few hundred
        text = text[:4 * limit]
        cut = True
    else:
        cut = False
    out = "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii")
                  for c in text)
    if cut or len(out) > limit:
        out = out[:limit - 1] + "\u2026"
    return out


def quote(text, limit=QUOTE_CHARS):
    """A short, escaped, quoted form of a token or name taken from a file, for messages."""
    return "'" + printable(text, limit) + "'"
