"""Reading the files a world names: the scene file itself, WWWInline files and textures.

Every read of the input side goes through here, so the rules hold in one place:

- Names are resolved relative to the file that holds them.  VRML names are URLs: a name
  with a scheme (``http:``, ``data:``, ...) and a network name (``//host/...``) is never
  fetched; ``file:`` URLs name local files (``file:///abs``, ``file://localhost/abs``,
  ``file:rel``) and are percent-decoded.  A plain name is used as written; when no file of
  that name exists, the forms a Windows-made world means are tried: backslashes as folder
  separators, then percent-escapes decoded.  A Windows drive (``C:\\``, ``C:/``) is refused.
- Only regular files are opened, never blocking: a FIFO, a device, a directory or a socket
  is refused without reading a byte (the file type is checked on the opened descriptor).
- The bytes read are capped by a budget of :class:`clraster.limits.LoadLimits`; gzip input
  is inflated as a stream, and the cap holds for the inflated text.
- With ``limits.confine`` set, textures and inlines whose real path (symlinks resolved, and
  checked again on the opened file) lies outside that folder are refused.  The scene file
  itself is what the user named, and is read wherever it lies.

A name that cannot be used raises :class:`FileRefused`, whose message names the file and
never quotes its content; the builder turns it into a warning."""
import os
import re
import stat
import threading
import warnings
import zlib
from contextlib import contextmanager
from pathlib import Path
from urllib.parse import unquote

from ..errors import BudgetError, SceneError, printable, quote

#: bytes asked of the OS per read
_CHUNK_BYTES = 1 << 20
#: bytes inflated per step (a deflate stream inflates up to ~1000 times: each step's output
#: is bounded, not each step's input)
_INFLATE_BYTES = 16 << 20
#: longest path shown in a message
_PATH_CHARS = 200

_OPEN_FLAGS = (os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
               | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0))
_SCHEME = re.compile(r"([A-Za-z][A-Za-z0-9+.\-]+):")
_DRIVE = re.compile(r"[A-Za-z]:[\\/]")
_PERCENT = re.compile(r"%[0-9A-Fa-f]{2}")
_GZIP_MAGIC = b"\x1f\x8b"


class FileRefused(SceneError):
    """A named file cannot or may not be read (missing, not a regular file, outside the
    confinement folder, over a byte budget); the message says which and why."""


class FileTooLarge(FileRefused, BudgetError):
    """A file holds more bytes than a budget of :class:`clraster.LoadLimits` allows; the
    message names the budget."""


class LoadWarning(UserWarning):
    """Something the load goes on past (a texture downscaled): :func:`clraster.load` puts
    it in ``scene.warnings``; outside a load it is an ordinary Python warning."""


def shown(path):
    """``path`` as a message shows it: escaped and length-capped."""
    return printable(os.fsdecode(path) if isinstance(path, bytes) else str(path), _PATH_CHARS)


def is_url(name):
    """True for a name with a scheme other than ``file:``, or a network name ``//host``
    (never fetched)."""
    m = _SCHEME.match(name)
    return (bool(m) and m.group(1).lower() != "file") or name.startswith(("//", "\\\\"))


def _local_names(name):
    """The local names ``name`` may mean, the first to use when it exists."""
    if name[:5].lower() == "file:":
        rest = name[5:]
        if rest.startswith("//"):
            host, _, tail = rest[2:].partition("/")
            if host.lower() not in ("", "localhost"):
                raise FileRefused(f"URL {quote(name)} names another host; not fetched")
            rest = "/" + tail
        return [unquote(rest, errors="surrogateescape")]
    if _DRIVE.match(name):
        raise FileRefused(f"{quote(name)} names a Windows drive; not read")
    names = [name]
    if "\\" in name:
        names.append(name.replace("\\", "/"))
    if _PERCENT.search(name):
        names += [unquote(n, errors="surrogateescape") for n in names]
    return list(dict.fromkeys(names))


def _inside(path, folder):
    return path == folder or folder in path.parents


def resolve_reference(including_file, name, limits):
    """The real path (symlinks resolved) a texture or inline ``name`` found in
    ``including_file`` refers to.

    Raises :class:`FileRefused` for URLs, empty names, names that cannot name a local file,
    and, with ``limits.confine`` set, paths outside that folder.  Whether the file exists
    and can be read is checked when it is opened."""
    name = str(name)
    if not name.strip():
        raise FileRefused("with an empty name")
    if "\x00" in name:
        raise FileRefused(f"{quote(name)} holds a NUL character; not a file name")
    if is_url(name):
        raise FileRefused(f"URL {quote(name)} not fetched")
    base = Path(including_file).parent
    names = _local_names(name)
    local = next((n for n in names if _exists(base / n)), names[0])
    try:
        path = (base / local).resolve()
    except RuntimeError:                 # Python 3.11's Path.resolve on a symlink loop
        raise FileRefused(f"{quote(name)} cannot be resolved (a symlink loop)") from None
    except (OSError, ValueError) as exc:
        raise FileRefused(f"{quote(name)} cannot be resolved ({_reason(exc)})") from None
    if limits.confine is not None and not _inside(path, limits.confine):
        raise FileRefused(f"{shown(path)} lies outside the confinement folder "
                          f"{shown(limits.confine)}; not read")
    return path


def _exists(path):
    try:
        return os.path.lexists(path)
    except (OSError, ValueError):
        return False


def _reason(exc):
    """The OS's words for an error (never the file names it carries)."""
    if isinstance(exc, ValueError):      # os functions: an embedded NUL
        return "the name holds a NUL character"
    if isinstance(exc, FileNotFoundError):
        return "not found"
    return (exc.strerror or type(exc).__name__).lower() if isinstance(exc, OSError) else str(exc)


def _kind(mode):
    for test, words in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                        (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                        (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return words
    return "not a regular file"


def _real_path_of(fd, path):
    """The real path of the open file ``fd`` (the kernel's, where /proc tells it; else the
    resolved ``path``)."""
    try:
        return Path(os.readlink(f"/proc/self/fd/{fd}"))
    except OSError:
        return Path(os.path.realpath(path))


def open_regular(path, what="file", confine=None):
    """A read-only descriptor of the regular file ``path``, opened without blocking and
    without becoming a controlling terminal.  The file type is checked on the opened
    descriptor (a name swapped for a FIFO or a device after any earlier check is still
    refused), and with ``confine`` a folder, so is its real path.  The caller closes it.
    Raises :class:`FileRefused` naming ``what`` and the path."""
    where = f"{what} {shown(path)}"
    try:                                  # devices are refused before they are opened
        st = os.stat(path)
    except (OSError, ValueError) as exc:
        raise FileRefused(f"{where}: {_reason(exc)}") from None
    if not stat.S_ISREG(st.st_mode):
        raise FileRefused(f"{where}: {_kind(st.st_mode)}, not a regular file")
    try:
        fd = os.open(path, _OPEN_FLAGS)
    except (OSError, ValueError) as exc:
        raise FileRefused(f"{where}: {_reason(exc)}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise FileRefused(f"{where}: {_kind(st.st_mode)}, not a regular file")
        if confine is not None and not _inside(_real_path_of(fd, path), confine):
            raise FileRefused(f"{where}: lies outside the confinement folder "
                              f"{shown(confine)}; not read")
    except BaseException:
        os.close(fd)
        raise
    return fd


def _read_upto(fd, max_bytes, where):
    """At most ``max_bytes + 1`` bytes of ``fd`` (one past the cap tells it is exceeded).
    The rest of the file as its size says is one read into one buffer (no chunk copies,
    no joined copy, each page touched once); a file that turns out longer (one being
    written, one of no stated size) is read on a chunk at a time."""
    limit = max_bytes + 1
    try:
        left = os.fstat(fd).st_size - os.lseek(fd, 0, os.SEEK_CUR)
        data = os.read(fd, min(limit, max(left, 0) + 1))     # (+1: a longer file shows)
        buf = None
        while data and len(data if buf is None else buf) < limit:
            got = len(data if buf is None else buf)
            chunk = os.read(fd, min(_CHUNK_BYTES, limit - got))
            if not chunk:
                break
            if buf is None:
                buf = bytearray(data)
            buf += chunk
    except OSError as exc:
        raise FileRefused(f"{where}: {_reason(exc)}") from None
    return data if buf is None else buf


def read_bytes(path, max_bytes, what="file", budget="max_file_bytes", confine=None):
    """The bytes (bytes or a bytearray) of the regular file ``path``, at most ``max_bytes`` of them
    (:class:`FileTooLarge` naming the LoadLimits field ``budget`` past it), read as
    :func:`open_regular` opens; ``confine``: the folder it must lie in, or None."""
    fd = open_regular(path, what, confine)
    try:
        data = _read_upto(fd, max_bytes, f"{what} {shown(path)}")
    finally:
        os.close(fd)
    if len(data) > max_bytes:
        raise FileTooLarge(f"{what} {shown(path)}: larger than {max_bytes} bytes "
                           f"(LoadLimits.{budget})")
    return data


def _gunzip(fd, data, max_bytes, where, budget):
    """The inflated bytes of the gzip stream that starts with ``data`` and goes on in
    ``fd``, read and inflated a chunk at a time: at most ``max_bytes`` of compressed input
    and of output are ever held.  Concatenated members are joined (as gzip -d does) and
    zero padding after the last is ignored; anything else after it, a truncated member, a
    broken deflate stream or a CRC or length mismatch is a :class:`FileRefused`."""
    out = bytearray()
    inflater, members, read_total = None, 0, len(data)
    buf = bytes(data)
    while True:
        if inflater is None:              # between members
            buf = buf.lstrip(b"\x00") if members else buf
            if not buf:
                buf = _read_more(fd, where, read_total, max_bytes, budget)
                read_total += len(buf)
                if not buf:
                    break
                continue
            inflater = zlib.decompressobj(16 + zlib.MAX_WBITS)
        try:
            piece = inflater.decompress(buf, min(_INFLATE_BYTES, max_bytes + 1 - len(out)))
        except zlib.error as exc:
            if members and "header" in str(exc):
                raise FileRefused(f"{where}: data after the end of the gzip stream is not "
                                  "gzip") from None
            zlib_words = printable(str(exc).split(": ", 1)[-1], 80)   # zlib's, not the file's
            raise FileRefused(f"{where}: broken gzip data ({zlib_words})") from None
        out += piece
        if len(out) > max_bytes:
            raise FileTooLarge(f"{where}: more than {max_bytes} bytes once decompressed "
                               f"(LoadLimits.{budget})")
        if inflater.eof:
            buf, inflater, members = inflater.unused_data, None, members + 1
            continue
        buf = inflater.unconsumed_tail
        if not buf and not piece:         # the inflater wants more input
            buf = _read_more(fd, where, read_total, max_bytes, budget)
            read_total += len(buf)
            if not buf:
                raise FileRefused(f"{where}: gzip data is truncated")
    return out


def _read_more(fd, where, read_total, max_bytes, budget):
    if read_total > max_bytes:
        raise FileTooLarge(f"{where}: more than {max_bytes} bytes of compressed data "
                           f"(LoadLimits.{budget})")
    try:
        return os.read(fd, _CHUNK_BYTES)
    except OSError as exc:
        raise FileRefused(f"{where}: {_reason(exc)}") from None


def read_vrml_text(path, limits, what="scene file", confined=False, max_bytes=None,
                   budget="max_file_bytes"):
    """The text of a VRML file (plain or gzip, told by its first bytes), newlines
    normalised to \\n, at most ``max_bytes`` of it after decompression (default
    ``limits.max_file_bytes``; ``budget`` names the LoadLimits field a message cites).
    ``confined``: the file must lie inside ``limits.confine`` (inlines; the scene file the
    user named is read wherever it lies).  Raises :class:`FileRefused` /
    :class:`FileTooLarge` (a :class:`clraster.BudgetError`)."""
    where = f"{what} {shown(path)}"
    cap = limits.max_file_bytes if max_bytes is None else max_bytes
    fd = open_regular(path, what, limits.confine if confined else None)
    try:
        data = _read_upto(fd, cap, where)
        if data[:2] == _GZIP_MAGIC:           # inflated from what was read, then the rest
            data = _gunzip(fd, data, cap, where, budget)
        elif len(data) > cap:
            raise FileTooLarge(f"{where}: larger than {cap} bytes (LoadLimits.{budget})")
    finally:
        os.close(fd)
    if b"\r" in data:
        data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    return data.decode("utf-8", errors="replace")


# -- Python warnings raised while loading ------------------------------------------------
# numpy and Pillow report through Python's warnings module, which writes to stderr.  While
# a load runs, a hook sends each warning raised on that thread to the load's sink (its
# WarningLog) instead.  The warnings module's state is process-wide and not thread-safe,
# so the hook is installed once for all concurrent loads (a count under a lock) and
# dispatches by thread: warnings of other threads go to the display they had before.
# While any load runs, the filter is "always" for every thread (another thread's warning
# that would show once may show again then).  Another library entering or leaving
# warnings.catch_warnings on another thread while a load runs can still interleave with
# this, as with any two users of that process-wide state; loads on several threads of
# clraster itself cannot.
_ROUTE_LOCK = threading.Lock()
_ROUTE = {"depth": 0, "saved": None}
_ROUTE_SINKS = threading.local()


def _show(message, category, filename, lineno, file=None, line=None):
    sinks = getattr(_ROUTE_SINKS, "stack", None)
    if sinks:
        sinks[-1](message, category)
        return
    saved = _ROUTE["saved"]              # a thread outside any load: shown as before
    show = saved[1] if saved is not None else warnings.showwarning
    if show is not _show:
        show(message, category, filename, lineno, file, line)


@contextmanager
def routed_warnings(sink):
    """Within the block, every Python warning raised on this thread calls
    ``sink(message, category)`` (nothing reaches stderr); nested blocks route to the
    innermost sink."""
    with _ROUTE_LOCK:
        if _ROUTE["depth"] == 0:
            saved = warnings.catch_warnings()
            saved.__enter__()
            _ROUTE["saved"] = (saved, warnings.showwarning)
            warnings.simplefilter("always")
            warnings.showwarning = _show
        _ROUTE["depth"] += 1
    stack = _ROUTE_SINKS.__dict__.setdefault("stack", [])
    stack.append(sink)
    try:
        yield
    finally:
        stack.pop()
        with _ROUTE_LOCK:
            _ROUTE["depth"] -= 1
            if _ROUTE["depth"] == 0:
                _ROUTE["saved"][0].__exit__(None, None, None)
                _ROUTE["saved"] = None
