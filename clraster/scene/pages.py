"""numpy's huge-page advice off while a scene is read.

numpy asks the kernel for transparent huge pages (madvise MADV_HUGEPAGE) on every array of
4 MB or more.  Where the kernel answers such requests by compacting memory when the page is
first touched (its defrag setting "madvise", a common default), a fresh process pays for
it on each new big array: the first load of a 1M-triangle mesh took 0.75-0.84 s with the
advice and 0.63-0.64 s without, while later loads in the same process, whose memory is
already mapped, took about the same either way (0.57-0.61 s).  A load turns the advice off
from the first character read until the Scene is made, and restores numpy's setting
after; arrays made meanwhile (the Scene's among them) use ordinary pages."""
import contextlib

try:                                   # numpy 2
    from numpy._core.multiarray import _get_madvise_hugepage, _set_madvise_hugepage
except ImportError:                    # numpy 1.20 .. 1.26 (older numpy has no advice)
    try:
        from numpy.core.multiarray import _get_madvise_hugepage, _set_madvise_hugepage
    except ImportError:
        _get_madvise_hugepage = _set_madvise_hugepage = None


@contextlib.contextmanager
def ordinary_pages():
    """numpy's huge-page advice off meanwhile (and restored after, when it was on)."""
    advising = _get_madvise_hugepage is not None and _get_madvise_hugepage()
    if advising:
        _set_madvise_hugepage(False)
    try:
        yield
    finally:
        if advising:
            _set_madvise_hugepage(True)
