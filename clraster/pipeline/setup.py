"""Setup stage (kernels/setup.cl): cull, clip, snap; counted, scanned, emitted in order."""
import numpy as np

from .. import layout
from .buffers import BufferPool, round_up

LOCAL = 64


class SetupStage:
    FILE = "setup.cl"
    OPTIONS = ("SHADING", "PROJECTION", "CULL", "NUM_DIR_LIGHTS", "NUM_POINT_LIGHTS",
               "NUM_SPOT_LIGHTS", "LIGHT_MASKS", "VERTEX_MATERIALS", "ATTENUATION",
               "SETUP_FP64", "SUBPIXEL_BITS", "INTERPOLATION", "DEPTH_FORMAT", "FAST_MATH",
               "SSAA_FACTOR")

    def __init__(self, context, programs, scan):
        self.programs = programs
        self.scan = scan
        self.pool = BufferPool(context)

    def run(self, queue, variant, dscene, verts, uniforms, lights):
        """Returns (TriSetup buffer, n_setup): the triangles', then the lines' and points'."""
        n = dscene.n_primitives
        # setup_count -> scan: n + 1 uint, counts then offsets (offsets[n] = n_setup)
        offsets = self.pool.get("offsets", (n + 1) * 4)
        if n == 0:
            return self.pool.get("tri_setup", layout.TRI_SETUP.itemsize), 0
        prog = self.programs.get(self.FILE, variant, self.OPTIONS)
        g = (round_up(n, LOCAL),)
        args = (dscene.tri_in, dscene.tri_flags, np.int32(n), verts, dscene.vert_material,
                dscene.materials, uniforms, lights)
        prog.setup_count(queue, g, (LOCAL,), *args, offsets)
        n_setup = self.scan.run(queue, variant, offsets, n, "setup triangles")
        # setup_emit -> n_setup * TriSetup (bin, raster and shade read it)
        out = self.pool.get("tri_setup", max(n_setup, 1) * layout.TRI_SETUP.itemsize)
        if n_setup:
            prog.setup_emit(queue, g, (LOCAL,), *args, offsets, out)
        return out, n_setup
