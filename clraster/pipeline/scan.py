"""Scan stage (kernels/scan.cl): exclusive prefix sums for setup and bin offsets."""
import numpy as np

from ..errors import CapacityError
from .. import layout
from .buffers import BufferPool, read_scalar, round_up

LOCAL = 8
MAX_TOTAL = 2**32 - 1


class ScanStage:
    FILE = "scan.cl"
    OPTIONS = ()

    def __init__(self, context, programs):
        self.programs = programs
        self.pool = BufferPool(context)

    def run(self, queue, variant, values, n, what):
        """Exclusive scan of ``n`` uints in ``values`` in place; values[n] gets the total
        (``values`` must hold n + 1).  Returns the total; raises CapacityError past 2**32-1."""
        prog = self.programs.get(self.FILE, variant, self.OPTIONS)
        n_chunks = max(1, (n + layout.SCAN_CHUNK - 1) // layout.SCAN_CHUNK)
        sums = self.pool.get("chunk_sums", (n_chunks + 1) * 8)   # n_chunks + 1 ulong
        g = round_up(n_chunks, LOCAL)
        n_u, c_u = np.uint32(n), np.uint32(n_chunks)
        prog.scan_chunk_sums(queue, (g,), (LOCAL,), values, n_u, sums)
        prog.scan_chunk_offsets(queue, (1,), (1,), sums, c_u)
        total = int(read_scalar(queue, sums, n_chunks, np.uint64))
        if total > MAX_TOTAL:
            raise CapacityError(f"{what}: {total} entries exceed the 32-bit offset range; "
                                "render at a smaller size or split the scene")
        prog.scan_apply(queue, (g,), (LOCAL,), values, n_u, sums, c_u, values)
        return total
