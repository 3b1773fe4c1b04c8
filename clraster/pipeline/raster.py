"""Raster stage (kernels/raster.cl): per-tile visibility (depth key, setup index)."""
import numpy as np

from .. import layout
from ..errors import RenderOptionError
from .bin import large_triangles
from .buffers import BufferPool, round_up

LOCAL_TILES = 8                 # raster_tiles: work-items (tiles) per work-group
# raster_rows is taken for bins of large triangles (bin.large_triangles): its work-item per
# row walks the whole list for every row of the tile, which pays when the
# entries meet most rows (large triangles: in registers, it is the faster of the two),
# while raster_tiles walks the list once and visits only the rows an entry's box meets (a
# fine mesh's triangles meet one or two).  Measured at 1920x1080: the 1M-triangle sphere
# (1.2 entries a triangle) 23 -> 12 ms with raster_tiles; 64 layers after coarse culling
# (8,000 entries a triangle) 5.6 ms with raster_rows against 7.7 with raster_tiles.


def raster_mode(n_setup, n_entries):
    """"rows" or "tiles": the kernel for bins of ``n_entries`` entries of ``n_setup``
    triangles (the cost model above; the same pixels either way)."""
    return "rows" if large_triangles(n_setup, n_entries) else "tiles"


class RasterStage:
    FILE = "raster.cl"
    OPTIONS = ("SUBPIXEL_BITS", "DEPTH_FORMAT", "TRANSPARENCY", "ALPHA_TEST",
               "TEXTURE_FILTER")

    def __init__(self, context, programs):
        self.programs = programs
        self.pool = BufferPool(context)

    def run(self, queue, variant, tris, n_setup, bins, lists, tiles_x, tiles_y, width,
            height, uniforms, dscene, mode=None):
        """Returns (depth key buffer W*H float32, visible setup index buffer W*H int32) of
        the tiles' ``lists`` (:class:`~.coarse.TileLists` of ``bins``).  ``dscene``: the
        DeviceScene, whose textures the alpha test of cut-outs reads.  mode: "rows" or
        "tiles" (the same pixels), None: :func:`raster_mode` picks."""
        if mode is None:
            mode = raster_mode(n_setup, bins.n_entries)
        elif mode not in ("rows", "tiles"):
            raise RenderOptionError(f"raster mode {mode!r:.40}: use rows or tiles")
        n_px = width * height
        depth_key = self.pool.get("depth_key", n_px * 4)
        vis_tri = self.pool.get("vis_tri", n_px * 4)
        prog = self.programs.get(self.FILE, variant, self.OPTIONS)
        n_tiles = tiles_x * tiles_y
        args = (tris, lists.ranges, lists.tris, np.int32(tiles_x), np.int32(n_tiles),
                uniforms, depth_key, vis_tri, dscene.tri_in, dscene.vert_uv,
                dscene.texture_info, dscene.texels)
        if mode == "rows":
            prog.raster_rows(queue, (n_tiles * layout.TILE_PX,), (layout.TILE_PX,), *args)
        else:
            prog.raster_tiles(queue, (round_up(n_tiles, LOCAL_TILES),), (LOCAL_TILES,), *args)
        return depth_key, vis_tri
