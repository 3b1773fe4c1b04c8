"""Raster stage (kernels/raster.cl): per-tile visibility (depth key, setup index)."""
import numpy as np

from .. import layout
from .buffers import BufferPool, round_up

LOCAL = 8                       # work-items (tiles) per work-group


class RasterStage:
    FILE = "raster.cl"
    OPTIONS = ("SUBPIXEL_BITS", "DEPTH_FORMAT", "TRANSPARENCY", "ALPHA_TEST",
               "TEXTURE_FILTER")

    def __init__(self, context, programs):
        self.programs = programs
        self.pool = BufferPool(context)

    def run(self, queue, variant, tris, lists, tiles_x, tiles_y, width, height, uniforms,
            dscene):
        """Returns (depth key buffer W*H float32, visible setup index buffer W*H int32) of
        the tiles' ``lists`` (:class:`~.coarse.TileLists`).  ``dscene``: the DeviceScene,
        whose textures the alpha test of cut-outs reads."""
        n_px = width * height
        depth_key = self.pool.get("depth_key", n_px * 4)
        vis_tri = self.pool.get("vis_tri", n_px * 4)
        prog = self.programs.get(self.FILE, variant, self.OPTIONS)
        n_tiles = tiles_x * tiles_y
        prog.raster(queue, (round_up(n_tiles, LOCAL),), (LOCAL,), tris, lists.ranges,
                    lists.tris, np.int32(tiles_x), np.int32(n_tiles), uniforms, depth_key,
                    vis_tri, dscene.tri_in, dscene.vert_uv, dscene.texture_info, dscene.texels)
        return depth_key, vis_tri
