"""Writing files whole: a reader never sees a half-written image, and a failed write keeps
the old file."""
import os
import tempfile

_UMASK = os.umask(0)            # read once (os.umask can only be read by setting it)
os.umask(_UMASK)


def atomic_write(path, data):
    """Write ``data`` (bytes) to ``path`` through a temporary file in the same folder and a
    rename, so an existing file is only ever replaced by the complete new one."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    suffix = os.path.splitext(path)[1]
    fd, tmp = tempfile.mkstemp(prefix=".clraster-", suffix=suffix, dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        # mkstemp makes the file private; give it the mode a plain open() would
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
