"""VRML 1.0 loader: file -> node tree (vrml_parse) -> flattened Scene (vrml_build).

Supported: the whole VRML 1.0 node set that draws faces (see the README's table); text, lines
and points are skipped with a warning.  Files may be gzip-compressed; WWWInline reads local
files relative to the including file, nested, safe against cycles, and never fetches URLs."""
import gzip
from pathlib import Path

from ..errors import SceneError
from .vrml_build import Builder
from .vrml_parse import parse_text
from .warnings_log import WarningLog


def _read_text(path):
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SceneError(f"{path}: cannot read ({exc.strerror})") from None
    if data[:2] == b"\x1f\x8b":
        try:
            data = gzip.decompress(data)
        except (OSError, EOFError) as exc:
            raise SceneError(f"{path}: broken gzip data ({exc})") from None
    text = data.decode("utf-8", errors="replace")
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    return text


def _build(root, name, log, base_loader):
    b = Builder(log, base_loader)
    b.traverse(root)
    return b.scene(name)


def _inline_loader(log):
    cache = {}

    def load_inline(path):
        if path not in cache:
            cache[path] = parse_text(_read_text(path), str(path), log)
        return cache[path]
    return load_inline


def loads(text, filename="<string>"):
    """A :class:`Scene` from VRML 1.0 text (inlines resolve relative to ``filename``)."""
    log = WarningLog()
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    root = parse_text(text, filename, log)
    return _build(root, Path(filename).name, log, _inline_loader(log))


def load(path):
    """Read a VRML 1.0 file (plain or gzip-compressed) into a :class:`Scene`."""
    log = WarningLog()
    root = parse_text(_read_text(path), str(path), log)
    return _build(root, Path(path).name, log, _inline_loader(log))
