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
        super().__init__(f"{filename}:{line}:{column}: {message}")


class RenderOptionError(ClrasterError, ValueError):
    """A render option has a value that is not allowed."""


class ImageFormatError(ClrasterError):
    """An image file cannot be parsed, or cannot be written in the format its name asks
    for (an unknown extension, or a format whose optional package is not installed)."""
