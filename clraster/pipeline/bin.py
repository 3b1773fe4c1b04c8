"""Bin stage (kernels/bin.cl): ordered per-tile triangle lists, sized by a count pass."""
from dataclasses import dataclass

import numpy as np

from .. import layout
from ..errors import RenderOptionError
from .buffers import BufferPool, round_up

LOCAL = 2                       # batches per work-group: with BIN_BATCH_MAX batches, groups enough
                                # for the cores to balance uneven batches
TRIS_PER_BATCH_MIN = 64
#: tile mode: work-items per work-group along the tiles (each takes TILE_PX tiles)
LOCAL_TILES = 4
#: the most (triangle, tile group) box tests the tile mode may spend on a frame (see bin_mode)
TILE_MODE_BOX_TESTS_MAX = 1 << 18


def batch_layout(n_setup):
    """(n_batches, batch_size) for n_setup triangles."""
    n_batches = max(1, min(layout.BIN_BATCH_MAX, -(-n_setup // TRIS_PER_BATCH_MIN)))
    batch_size = max(1, -(-n_setup // n_batches))
    return n_batches, batch_size


def bin_mode(n_setup, n_tiles):
    """"tiles" or "batches": how the bin stage walks ``n_setup`` triangles over ``n_tiles``.

    The cost model.  The batch mode's work is the tiles in each triangle's box, done by one
    work-item per batch of TRIS_PER_BATCH_MIN or more triangles: with few triangles there are
    few batches, one work-group of LOCAL batches runs on one core, and big triangles make it
    slow (the 64 full-screen layers at 1920x1080: 128 triangles x 8,160 tiles on 2
    work-items).  The tile mode gives every group of TILE_PX tiles its own work-item per
    batch, so it fills the device, but each work-item box-tests every triangle of its batch:
    a fixed n_setup x n_tiles / TILE_PX box tests (5-10 ns each on one core) plus a vector
    test per tile group a triangle's box meets.  Without reading the triangles back the host
    does not know their sizes, so the tile mode is taken while its fixed cost stays small,
    at most TILE_MODE_BOX_TESTS_MAX box tests (about 1 ms on two cores): it wins by 4x when
    the triangles are large and loses at most that when they are small.  Measured on the
    shared 2-core machine, tile mode against batch mode: 64 layers 6.5 against 28.5 ms at
    1920x1080 and 26 against 115 ms at 3840x2160; a sphere of 256 setup triangles (in
    budget) 1.7 against 1.0 ms; one of 960 (past it) 3.9 against 1.3 ms, both at 1920x1080."""
    n_groups = -(-n_tiles // layout.TILE_PX)
    return "tiles" if n_setup * n_groups <= TILE_MODE_BOX_TESTS_MAX else "batches"


#: bins average at least this many entries a triangle when their triangles span several
#: tiles (a finely tessellated mesh gives about 1.2): the shape coarse and raster choose by
LARGE_TRIANGLE_TILES = 4.0


def large_triangles(n_setup, n_entries):
    """Whether bins of ``n_entries`` entries of ``n_setup`` triangles hold mostly triangles
    spanning several tiles (LARGE_TRIANGLE_TILES a triangle or more)."""
    return n_setup > 0 and n_entries >= LARGE_TRIANGLE_TILES * n_setup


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
    mode: str = "batches"         # how they were walked (see bin_mode): the same bins either way


class BinStage:
    FILE = "bin.cl"
    OPTIONS = ("SUBPIXEL_BITS",)

    def __init__(self, context, programs, scan):
        self.programs = programs
        self.scan = scan
        self.pool = BufferPool(context)

    def run(self, queue, variant, tris, n_setup, tiles_x, tiles_y, mode=None):
        """Returns the :class:`Bins` of the ``n_setup`` triangles in ``tris``.  mode:
        "batches" or "tiles" (the same bins either way), None: :func:`bin_mode` picks."""
        import pyopencl as cl
        n_tiles = tiles_x * tiles_y
        n_batches, batch_size = batch_layout(n_setup)
        if mode is None:
            mode = bin_mode(n_setup, n_tiles)
        elif mode not in ("tiles", "batches"):
            raise RenderOptionError(f"bin mode {mode!r:.40}: use tiles or batches")
        n_slots = n_tiles * n_batches
        # bin_count -> scan: (tile, batch) counters, then offsets; n_slots + 1 uint
        offsets = self.pool.get("offsets", (n_slots + 1) * 4)
        cl.enqueue_fill_buffer(queue, offsets, np.uint32(0), 0, (n_slots + 1) * 4)
        if n_setup == 0:
            return Bins(offsets, self.pool.get("bin_tris", 4), n_batches, 0)
        prog = self.programs.get(self.FILE, variant, self.OPTIONS)
        common = (tris, np.uint32(n_setup), np.uint32(batch_size), np.uint32(n_batches),
                  np.int32(tiles_x))
        if mode == "tiles":
            return self._run_tiles(queue, variant, prog, common, n_tiles, n_batches, offsets)
        g = (round_up(n_batches, LOCAL),)
        prog.bin_count(queue, g, (LOCAL,), *common, offsets)
        n_entries = self.scan.run(queue, variant, offsets, n_slots, "bin entries")
        # bin_fill -> n_entries uint: setup-triangle indices, tile-major, submission order
        bin_tris = self.pool.get("bin_tris", n_entries * 4)
        cursors = self.pool.get("cursors", n_slots * 4)
        cl.enqueue_fill_buffer(queue, cursors, np.uint32(0), 0, n_slots * 4)
        prog.bin_fill(queue, g, (LOCAL,), *common, offsets, cursors, bin_tris)
        return Bins(offsets, bin_tris, n_batches, n_entries, "batches")

    def _run_tiles(self, queue, variant, prog, common, n_tiles, n_batches, offsets):
        """The tile mode: work-item (g, b) tests tiles g * TILE_PX ... against batch b; its
        count pass writes every (tile, batch) counter, so nothing needs zeroing."""
        n_slots = n_tiles * n_batches
        n_groups = -(-n_tiles // layout.TILE_PX)
        g, local = (round_up(n_groups, LOCAL_TILES), n_batches), (LOCAL_TILES, 1)
        prog.bin_count_tiles(queue, g, local, *common, np.uint32(n_tiles), offsets)
        n_entries = self.scan.run(queue, variant, offsets, n_slots, "bin entries")
        # bin_fill_tiles -> n_entries uint, the same order as bin_fill's
        bin_tris = self.pool.get("bin_tris", n_entries * 4)
        prog.bin_fill_tiles(queue, g, local, *common, np.uint32(n_tiles), offsets, bin_tris)
        return Bins(offsets, bin_tris, n_batches, n_entries, "tiles")
