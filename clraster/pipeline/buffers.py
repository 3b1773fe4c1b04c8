"""Device buffers that grow on demand and are reused across frames."""
import numpy as np


def round_up(n, multiple):
    return ((int(n) + multiple - 1) // multiple) * multiple


class BufferPool:
    """Named scratch buffers owned by one stage; grown (x1.5) when a frame needs more."""

    def __init__(self, context):
        self.context = context
        self._bufs = {}

    def get(self, name, nbytes):
        import pyopencl as cl
        nbytes = max(int(nbytes), 16)
        buf = self._bufs.get(name)
        if buf is None or buf.size < nbytes:
            size = nbytes if buf is None else max(nbytes, int(buf.size * 1.5))
            buf = cl.Buffer(self.context, cl.mem_flags.READ_WRITE, round_up(size, 64))
            self._bufs[name] = buf
        return buf

    def take(self, buf):
        """Hand ``buf`` (one of this pool's buffers) over to a caller that keeps it past the
        next frame (a Frame's unread depth): the pool makes a new one when next asked, unless
        it is given back.  Returns its name, or None (not this pool's: nothing changes)."""
        for name, mine in self._bufs.items():
            if mine is buf:
                del self._bufs[name]
                return name
        return None

    def give_back(self, name, buf):
        """Take a buffer handed out by :meth:`take` back for reuse, unless the pool has made
        a buffer of that name as large since."""
        mine = self._bufs.get(name)
        if mine is None or mine.size < buf.size:
            self._bufs[name] = buf


def upload(context, array):
    import pyopencl as cl
    array = np.ascontiguousarray(array)
    if array.nbytes == 0:
        array = np.zeros(16, np.uint8)
    return cl.Buffer(context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR, hostbuf=array)


def read_scalar(queue, buf, index, dtype):
    import pyopencl as cl
    out = np.zeros(1, dtype)
    cl.enqueue_copy(queue, out, buf, src_offset=int(index) * out.itemsize)
    return out[0]
