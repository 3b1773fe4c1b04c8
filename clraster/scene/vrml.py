"""VRML 1.0 loader: file -> node tree (vrml_parse) -> flattened Scene (vrml_build).

Supported: the whole VRML 1.0 node set that draws faces (see the README's table); text, lines
and points are skipped with a warning.  Files may be gzip-compressed; WWWInline reads local
files relative to the including file, nested, safe against cycles, and never fetches URLs."""
from pathlib import Path

from ..errors import SceneError
from ..limits import DEFAULT_LIMITS, LoadLimits
from .files import read_vrml_text
from .vrml_build import Builder
from .vrml_parse import parse_text
from .warnings_log import WarningLog


def _limits(limits, max_triangles, confine):
    """The budgets of one load: ``limits`` (default :data:`DEFAULT_LIMITS`) with the
    keyword overrides applied."""
    if limits is None:
        limits = DEFAULT_LIMITS
    elif not isinstance(limits, LoadLimits):
        raise SceneError(f"limits {limits!r}: give a clraster.LoadLimits")
    return limits.with_overrides(max_triangles=max_triangles, confine=confine)


def _build(root, name, log, base_loader, limits):
    b = Builder(log, base_loader, limits)
    b.traverse(root)
    return b.scene(name)


def _inline_loader(log, limits):
    """path -> root Node of an inline file, each file read and parsed once."""
    cache = {}

    def load_inline(path):
        if path not in cache:
            cache[path] = parse_text(read_vrml_text(path, limits), str(path), log)
        return cache[path]
    return load_inline


def loads(text, filename="<string>", *, limits=None, max_triangles=None, confine=None):
    """A :class:`Scene` from VRML 1.0 text (inlines resolve relative to ``filename``).
    The budgets are those of :func:`load`."""
    limits = _limits(limits, max_triangles, confine)
    log = WarningLog()
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    root = parse_text(text, filename, log)
    return _build(root, Path(filename).name, log, _inline_loader(log, limits), limits)


def load(path, *, limits=None, max_triangles=None, confine=None):
    """Read a VRML 1.0 file (plain or gzip-compressed) into a :class:`Scene`.

    limits: a :class:`clraster.LoadLimits` of budgets (default: ``DEFAULT_LIMITS``);
    max_triangles, confine: override one field of it (see ``clraster/limits.py``).
    Only :class:`clraster.ClrasterError` subclasses escape; a bad texture or inline is a
    warning in ``scene.warnings`` and the rest of the world is built."""
    limits = _limits(limits, max_triangles, confine)
    log = WarningLog()
    root = parse_text(read_vrml_text(path, limits), str(path), log)
    return _build(root, Path(path).name, log, _inline_loader(log, limits), limits)
