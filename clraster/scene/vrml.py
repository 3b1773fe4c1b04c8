"""VRML 1.0 loader: file -> node tree (vrml_parse) -> flattened Scene (vrml_build).

Supported: the whole VRML 1.0 node set that draws faces (see the README's table); text, lines
and points are skipped with a warning.  Files may be gzip-compressed; WWWInline reads local
files relative to the including file, nested, safe against cycles, and never fetches URLs.
How names are resolved and what is read: :mod:`clraster.scene.files`."""
import os
from contextlib import contextmanager
from pathlib import Path

from ..errors import BudgetError, ClrasterError, SceneError, printable
from ..limits import DEFAULT_LIMITS, LoadLimits
from .files import FileTooLarge, LoadWarning, read_vrml_text, routed_warnings, shown
from . import collector, pages
from .vrml_build import Builder
from .vrml_parse import parse_text
from .warnings_log import WarningLog


def _limits(limits, max_triangles, confine):
    """The budgets of one load: ``limits`` (default :data:`DEFAULT_LIMITS`) with the
    keyword overrides applied."""
    if limits is None:
        limits = DEFAULT_LIMITS
    elif not isinstance(limits, LoadLimits):
        raise SceneError(f"limits {printable(repr(limits), 80)}: give a clraster.LoadLimits")
    return limits.with_overrides(max_triangles=max_triangles, confine=confine)


def _scene_path(path):
    """``path`` (str, bytes or os.PathLike) as a str, or a SceneError saying what to give."""
    try:
        return os.fsdecode(os.fspath(path))
    except TypeError:
        raise SceneError(f"scene file {printable(repr(path), 80)}: give a path "
                         "(str or os.PathLike)") from None


@contextmanager
def _resource_guard(name):
    """Running out of memory or of stack while loading ``name`` is a project error naming
    the file: the input was too large or too deeply nested for this process."""
    try:
        yield
    except MemoryError:
        raise BudgetError(f"{name}: out of memory while loading; the scene is too large "
                          "for this process (lower the budgets of clraster.LoadLimits to "
                          "refuse it sooner, or give the process more memory)") from None
    except RecursionError:
        raise SceneError(f"{name}: nested too deeply to load") from None


@contextmanager
def _loading(name):
    """What every load of ``name`` runs under, from the first character read until the Scene
    is made: its memory and nesting errors named (:func:`_resource_guard`), the cyclic
    collector paused (scene/collector.py), numpy's huge-page advice off (scene/pages.py)."""
    with _resource_guard(name), collector.paused(), pages.ordinary_pages():
        yield


def _python_warning_sink(log, name):
    """A :func:`routed_warnings` sink that puts each warning in ``log`` as one line: the
    loader's own :class:`LoadWarning` as it is (it names its file), any other (numpy's,
    Pillow's) prefixed by the scene's name and its category."""
    def sink(message, category):
        text = str(message)
        if issubclass(category, LoadWarning):
            log.warn(("load", text), printable(text))
        else:
            log.warn(("python", category.__name__, text),
                     printable(f"{name}: {category.__name__}: {text}"))
    return sink


def _build(root, name, log, base_loader, limits):
    b = Builder(log, base_loader, limits)
    b.traverse(root)
    return b.scene(name)


def _inline_loader(log, limits, bytes_read):
    """path -> root Node of an inline file, each file read and parsed once (a failure too:
    it is raised again, as a project error, each time the file is named).  ``bytes_read``:
    the characters of VRML text the load has read so far (the scene file's), counted
    against ``limits.max_total_bytes`` with every inline's."""
    cache = {}
    total = [bytes_read]

    def read(path):
        left = limits.max_total_bytes - total[0]
        if left < limits.max_file_bytes:
            if left <= 0:
                raise FileTooLarge(f"inline file {shown(path)}: the scene's files already "
                                   f"hold {limits.max_total_bytes} bytes of text "
                                   "(LoadLimits.max_total_bytes)")
            text = read_vrml_text(path, limits, "inline file", True, left, "max_total_bytes")
        else:
            text = read_vrml_text(path, limits, "inline file", confined=True)
        total[0] += len(text)
        return parse_text(text, str(path), log)

    def load_inline(path):
        if path not in cache:
            if len(cache) >= limits.max_inline_files:
                raise FileTooLarge(f"inline file {shown(path)}: more than "
                                   f"{limits.max_inline_files} inline files in one scene "
                                   "(LoadLimits.max_inline_files)")
            try:
                cache[path] = read(path)
            except ClrasterError as exc:
                cache[path] = exc
            except MemoryError:
                cache[path] = BudgetError(f"inline file {shown(path)}: out of memory "
                                          "while reading it")
            except RecursionError:
                cache[path] = SceneError(f"inline file {shown(path)}: nested too deeply "
                                         "to read")
        if isinstance(cache[path], ClrasterError):
            raise cache[path]
        return cache[path]
    return load_inline


def loads(text, filename="<string>", *, limits=None, max_triangles=None, confine=None):
    """A :class:`Scene` from VRML 1.0 text (inlines resolve relative to ``filename``).
    The budgets and the promise are those of :func:`load`."""
    limits = _limits(limits, max_triangles, confine)
    filename = _scene_path(filename)
    if not isinstance(text, str):
        raise SceneError(f"{shown(filename)}: VRML text must be a str, not "
                         f"{type(text).__name__}")
    with _loading(shown(filename)):
        log = WarningLog()
        with routed_warnings(_python_warning_sink(log, shown(Path(filename).name))):
            if len(text) > limits.max_file_bytes:
                raise FileTooLarge(f"{shown(filename)}: more than {limits.max_file_bytes} "
                                   "characters of VRML text (LoadLimits.max_file_bytes)")
            if "\r" in text:
                text = text.replace("\r\n", "\n").replace("\r", "\n")
            root = parse_text(text, filename, log)
            scene = _build(root, Path(filename).name, log,
                           _inline_loader(log, limits, len(text)), limits)
            del root                           # freed before the collector runs again
        scene.warnings = log.messages()       # with those raised as the scene was assembled
        return scene


def load(path, *, limits=None, max_triangles=None, confine=None):
    """Read a VRML 1.0 file (plain or gzip-compressed) into a :class:`Scene`.

    limits: a :class:`clraster.LoadLimits` of budgets (default: ``DEFAULT_LIMITS``);
    max_triangles, confine: override one field of it (see ``clraster/limits.py``).  With
    ``confine`` a folder, textures and inlines outside it are refused (a warning each); the
    scene file ``path`` itself is read wherever it lies.

    Only :class:`clraster.ClrasterError` subclasses escape: a scene file that cannot be
    read (missing, a directory, a FIFO or device, a bad name, over a budget) is a one-line
    :class:`clraster.SceneError`; a bad texture or inline is a warning in
    ``scene.warnings`` and the rest of the world is built.  Python warnings raised while
    loading (numpy's, Pillow's) become lines of ``scene.warnings`` too."""
    limits = _limits(limits, max_triangles, confine)
    path = _scene_path(path)
    with _loading(shown(path)):
        log = WarningLog()
        with routed_warnings(_python_warning_sink(log, shown(Path(path).name))):
            text = read_vrml_text(path, limits)
            text_bytes = len(text)
            root = parse_text(text, path, log)
            del text                           # the node tree is built: free the text
            scene = _build(root, Path(path).name, log,
                           _inline_loader(log, limits, text_bytes), limits)
            del root                           # freed before the collector runs again
        scene.warnings = log.messages()       # with those raised as the scene was assembled
        return scene
