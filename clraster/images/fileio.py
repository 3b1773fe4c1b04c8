"""Writing files whole: a reader never sees a half-written image, a failed write keeps the
old file, and an interrupted write leaves nothing behind.

On Linux each file is written to an unnamed ``O_TMPFILE`` file in the target folder and
linked into place only once complete, so even SIGKILL mid-write leaves no file.  (A link
cannot replace a name: over an existing file, the complete file is linked to a hidden name
and renamed over it at once, two system calls apart.)  Where the OS or the filesystem has
no ``O_TMPFILE`` (other systems, some network filesystems), the data goes to a hidden
``.clraster-XXXXXXXX`` file beside the target, renamed into place; a SIGTERM that arrives
while such a file exists removes it before the process ends.

Files are created with mode 0o666 and the kernel applies the process's umask (and any
default ACL of the folder), so they get the mode a plain ``open(path, "w")`` would give.
The umask is never changed.

Errors are OSErrors that name the user's path (never a hidden temporary name) and say why:
``[Errno 21] cannot write (Is a directory): 'out/dir.png'``."""
import errno
import os
import secrets
import signal
import threading
from contextlib import contextmanager

from ..errors import ImageFormatError, quote

#: the mode new files are created with, before the umask: what open() uses
FILE_MODE = 0o666
#: errors from an O_TMPFILE open that mean "not supported here": use a named temporary.
#: EISDIR: a kernel older than O_TMPFILE sees only its O_DIRECTORY bit.
_NO_TMPFILE = {errno.EOPNOTSUPP, errno.ENOTSUP, errno.EISDIR, errno.EINVAL}
_PROC_FD = "/proc/self/fd"
_HAS_TMPFILE = hasattr(os, "O_TMPFILE") and os.path.isdir(_PROC_FD)
#: folders (by device and inode) where O_TMPFILE failed as unsupported: not tried again
_NO_TMPFILE_DIRS = set()


def atomic_write(path, data):
    """Write ``data`` (bytes) to ``path`` whole: an existing file is only ever replaced by
    the complete new one."""
    write_all({path: data})


def write_all(files):
    """Write {path: bytes}: every file goes to its temporary first, and only when all of them
    are complete are they moved to their names, so a failed write (a full disk, a name that
    is a folder) replaces none of them."""
    with cleanup_on_sigterm():
        staged = []
        try:
            for path, data in files.items():
                staged.append(_stage(os.fspath(path), data))
            for item in staged:
                item.commit()
        finally:
            for item in staged:
                item.discard()


class _Staged:
    """A complete file that is not yet at its name: an unnamed O_TMPFILE (``fd``) or a
    hidden temporary file (``temp``) in the target's folder."""

    def __init__(self, path, fd=None, temp=None):
        self.path, self.fd, self.temp = path, fd, temp

    def commit(self):
        try:
            if self.fd is not None:
                self._link()
            else:
                os.replace(self.temp, self.path)
                _forget(self.temp)
                self.temp = None
        except OSError as exc:
            raise _user_error(exc, self.path) from None

    def _link(self):
        if not os.path.lexists(self.path):
            try:                       # a new name: one link, nothing named in between
                _link_fd(self.fd, self.path)
                return
            except FileExistsError:    # appeared meanwhile: replace it as below
                pass
        # linkat cannot replace a name: link to a hidden name, then rename over the target
        self.temp = _temp_name(self.path)
        _remember(self.temp)
        _link_fd(self.fd, self.temp)
        os.replace(self.temp, self.path)
        _forget(self.temp)
        self.temp = None

    def discard(self):
        """Close and remove what is left (nothing after a commit)."""
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None
        if self.temp is not None:
            try:
                os.unlink(self.temp)
            except FileNotFoundError:
                pass
            _forget(self.temp)
            self.temp = None


def check_file_name(path):
    """Raise ImageFormatError for a name no file can have (a NUL byte, as a job file can
    give), instead of the ValueError the OS layer would raise."""
    if "\0" in os.fspath(path):
        raise ImageFormatError(f"{quote(os.fspath(path))}: a file name cannot hold a NUL byte")


def _stage(path, data):
    check_file_name(path)
    folder = os.path.dirname(os.path.abspath(path))
    try:
        if os.path.isdir(path):        # found now, so no other file is replaced first
            raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), path)
        staged = _open_unnamed(folder, path) or _open_named(path)
        try:
            _write_fd(staged.fd, data)
            if staged.temp is not None:
                os.close(staged.fd)
                staged.fd = None
        except BaseException:
            staged.discard()
            raise
        return staged
    except OSError as exc:
        raise _user_error(exc, path) from None


def _open_unnamed(folder, path):
    """An O_TMPFILE in ``folder``, or None where it is not supported."""
    if not _HAS_TMPFILE:
        return None
    try:
        st = os.stat(folder)
    except OSError:
        st = None                      # the open below reports it
    key = None if st is None else (st.st_dev, st.st_ino)
    if key in _NO_TMPFILE_DIRS:
        return None
    try:
        fd = os.open(folder, os.O_TMPFILE | os.O_WRONLY | os.O_CLOEXEC, FILE_MODE)
    except OSError as exc:
        if exc.errno in _NO_TMPFILE:
            if key is not None:
                _NO_TMPFILE_DIRS.add(key)
            return None
        raise
    return _Staged(path, fd=fd)


def _open_named(path):
    while True:
        temp = _temp_name(path)
        _remember(temp)
        try:
            fd = os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, FILE_MODE)
        except FileExistsError:
            _forget(temp)
            continue
        except BaseException:
            _forget(temp)
            raise
        return _Staged(path, fd=fd, temp=temp)


def _link_fd(fd, path):
    """linkat(/proc/self/fd/FD, path, AT_SYMLINK_FOLLOW): give the unnamed file a name.
    A directory fd is passed because os.link without one calls link(2), which does not
    follow the /proc link (EXDEV)."""
    proc = os.open(_PROC_FD, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    try:
        os.link(str(fd), os.path.abspath(path), src_dir_fd=proc, follow_symlinks=True)
    finally:
        os.close(proc)


def _temp_name(path):
    folder = os.path.dirname(os.path.abspath(path))
    return os.path.join(folder, f".clraster-{secrets.token_hex(4)}"
                                f"{os.path.splitext(path)[1]}")


def _write_fd(fd, data):
    view = memoryview(data).cast("B")
    while view:
        view = view[os.write(fd, view):]


def _user_error(exc, path):
    """``exc`` again, naming the user's ``path`` and not a temporary name."""
    return OSError(exc.errno, f"cannot write ({exc.strerror or exc})", path)


# --- SIGTERM while a named temporary file exists ---------------------------------------
#: hidden temporary files that exist right now (any thread), removed on SIGTERM
_PENDING = set()
_PENDING_LOCK = threading.Lock()
#: (handler we replaced, nesting depth) while the cleanup handler is installed
_HANDLER = {"previous": None, "depth": 0}


def _remember(temp):
    with _PENDING_LOCK:
        _PENDING.add(temp)


def _forget(temp):
    with _PENDING_LOCK:
        _PENDING.discard(temp)


def _on_sigterm(signum, frame):
    previous = _HANDLER["previous"]
    if callable(previous):
        # the program's own handler decides; if it raises (SystemExit), the writes in
        # progress remove their temporaries as they unwind
        previous(signum, frame)
        return
    with _PENDING_LOCK:
        pending = list(_PENDING)
        _PENDING.clear()
    for temp in pending:
        try:
            os.unlink(temp)
        except OSError:
            pass
    # the default action: end the process by the same signal, as if it had not been caught
    signal.signal(signum, signal.SIG_DFL)
    os.kill(os.getpid(), signum)


@contextmanager
def cleanup_on_sigterm():
    """While inside, a SIGTERM removes the hidden temporary files of writes in progress (in
    any thread) before the process ends the way it would have.  Installed only from the
    main thread (Python runs signal handlers there) and only over a handler Python can
    restore (not over SIG_IGN: then SIGTERM does not end the process anyway); the previous
    handler is restored on exit.  Nests: a command wraps a whole run in it so that its
    writer threads are covered too; in other threads it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if _HANDLER["depth"] == 0:
        previous = signal.getsignal(signal.SIGTERM)
        if previous is None or previous is signal.SIG_IGN:
            yield
            return
        _HANDLER["previous"] = previous
        signal.signal(signal.SIGTERM, _on_sigterm)
    _HANDLER["depth"] += 1
    try:
        yield
    finally:
        _HANDLER["depth"] -= 1
        if _HANDLER["depth"] == 0:
            signal.signal(signal.SIGTERM, _HANDLER["previous"])
            _HANDLER["previous"] = None
