"""Coarse stage (kernels/coarse.cl): per tile, the bin less what an opaque triangle covering
the whole tile hides; raster and fragments walk these lists."""
from dataclasses import dataclass

import numpy as np

from .bin import large_triangles
from .buffers import BufferPool, round_up

LOCAL = 8                       # coarse: tiles per work-group
LOCAL_RECORDS = 64              # key_ranges: setup records per work-group
#: the culling pass runs on bins of large triangles (bin.large_triangles): only a triangle
#: spanning several tiles can cover a whole one, so bins of small triangles would pay the
#: walk for nothing (measured at 1920x1080: 2-3 ms for the 1M-triangle sphere's 1.2M
#: entries); and with at least this many entries a tile: with less there is no depth to cull
CULL_MIN_ENTRIES_PER_TILE = 2.0


def culls(n_setup, n_entries, n_tiles):
    """Whether the coarse stage runs its culling pass (the cost model above); the lists are
    the same pixels' either way."""
    return (large_triangles(n_setup, n_entries)
            and n_entries >= CULL_MIN_ENTRIES_PER_TILE * n_tiles)


@dataclass(frozen=True)
class TileLists:
    """What raster and fragments walk: per tile ``ranges`` (n_tiles uint2, [begin, end))
    into ``tris`` (setup-triangle indices in submission order): the culled lists, or the
    bins' own entries when ``culled`` is False."""
    tris: object
    ranges: object
    culled: bool


class CoarseStage:
    FILE = "coarse.cl"
    OPTIONS = ("SUBPIXEL_BITS", "DEPTH_FORMAT")

    def __init__(self, context, programs):
        self.programs = programs
        self.pool = BufferPool(context)

    def run(self, queue, variant, tris, n_setup, bins, tiles_x, tiles_y, uniforms, cull=None):
        """Returns the :class:`TileLists` of ``bins``; cull: None lets :func:`culls` decide,
        True or False forces it (tests compare both)."""
        n_tiles = tiles_x * tiles_y
        if cull is None:
            cull = culls(n_setup, bins.n_entries, n_tiles)
        ranges = self.pool.get("tile_range", n_tiles * 8)
        prog = self.programs.get(self.FILE, variant, self.OPTIONS)
        g = (round_up(n_tiles, LOCAL),)
        if not cull or bins.n_entries == 0:
            prog.tile_lists(queue, g, (LOCAL,), bins.offsets, np.uint32(bins.n_batches),
                            np.int32(n_tiles), ranges)
            return TileLists(bins.tris, ranges, False)
        # key_ranges -> n_setup float2: each record's key range over its box
        box_keys = self.pool.get("box_keys", n_setup * 8)
        prog.key_ranges(queue, (round_up(n_setup, LOCAL_RECORDS),), (LOCAL_RECORDS,), tris,
                        np.uint32(n_setup), uniforms, box_keys)
        tile_tris = self.pool.get("tile_tris", bins.n_entries * 4)
        prog.coarse(queue, g, (LOCAL,), tris, bins.offsets, np.uint32(bins.n_batches),
                    bins.tris, np.int32(tiles_x), np.int32(n_tiles), uniforms, box_keys,
                    tile_tris, ranges)
        return TileLists(tile_tris, ranges, True)
