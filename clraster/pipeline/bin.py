"""Bin stage (kernels/bin.cl): ordered per-tile triangle lists, sized by a count pass."""
from dataclasses import dataclass

import numpy as np

from .. import layout
from .buffers import BufferPool, round_up

LOCAL = 8
TRIS_PER_BATCH_MIN = 64


def batch_layout(n_setup):
    """(n_batches, batch_size) for n_setup triangles."""
    n_batches = max(1, min(layout.BIN_BATCH_MAX, -(-n_setup // TRIS_PER_BATCH_MIN)))
    batch_size = max(1, -(-n_setup // n_batches))
    return n_batches, batch_size


@dataclass(frozen=True)
class Bins:
    """The bin stage's output: per (tile, batch) slot, ``offsets`` (n_tiles * n_batches + 1
    uint, scanned) into ``tris`` (n_entries uint setup-triangle indices, tile-major, in
    submission order); the bin of tile t is tris[offsets[t * n_batches]:offsets[(t + 1) *
    n_batches]]."""
    offsets: object
    tris: object
    n_batches: int
    n_entries: int


class BinStage:
    FILE = "bin.cl"
    OPTIONS = ("SUBPIXEL_BITS",)

    def __init__(self, context, programs, scan):
        self.programs = programs
        self.scan = scan
        self.pool = BufferPool(context)

    def run(self, queue, variant, tris, n_setup, tiles_x, tiles_y):
        """Returns the :class:`Bins` of the ``n_setup`` triangles in ``tris``."""
        import pyopencl as cl
        n_tiles = tiles_x * tiles_y
        n_batches, batch_size = batch_layout(n_setup)
        n_slots = n_tiles * n_batches
        # bin_count -> scan: (tile, batch) counters, then offsets; n_slots + 1 uint
        offsets = self.pool.get("offsets", (n_slots + 1) * 4)
        cursors = self.pool.get("cursors", n_slots * 4)
        cl.enqueue_fill_buffer(queue, offsets, np.uint32(0), 0, (n_slots + 1) * 4)
        if n_setup == 0:
            return Bins(offsets, self.pool.get("bin_tris", 4), n_batches, 0)
        prog = self.programs.get(self.FILE, variant, self.OPTIONS)
        g = (round_up(n_batches, LOCAL),)
        common = (tris, np.uint32(n_setup), np.uint32(batch_size), np.uint32(n_batches),
                  np.int32(tiles_x))
        prog.bin_count(queue, g, (LOCAL,), *common, offsets)
        n_entries = self.scan.run(queue, variant, offsets, n_slots, "bin entries")
        # bin_fill -> n_entries uint: setup-triangle indices, tile-major, submission order
        bin_tris = self.pool.get("bin_tris", n_entries * 4)
        cl.enqueue_fill_buffer(queue, cursors, np.uint32(0), 0, n_slots * 4)
        prog.bin_fill(queue, g, (LOCAL,), *common, offsets, cursors, bin_tris)
        return Bins(offsets, bin_tris, n_batches, n_entries)
