"""Transform stage (kernels/transform.cl): vertices to clip and camera space."""
import numpy as np

from .. import layout
from .buffers import BufferPool, round_up

LOCAL = 64


class TransformStage:
    FILE = "transform.cl"
    OPTIONS = ("SHADING", "PROJECTION", "NUM_DIR_LIGHTS", "NUM_POINT_LIGHTS", "NUM_SPOT_LIGHTS",
               "LIGHT_MASKS", "ATTENUATION", "TWO_SIDED",
               "FAST_MATH")

    def __init__(self, context, programs):
        self.programs = programs
        self.pool = BufferPool(context)

    def run(self, queue, variant, dscene, uniforms, lights):
        """Returns the VertexOut buffer (n_vertices * VERTEX_OUT)."""
        n = dscene.n_vertices
        out = self.pool.get("vertex_out", n * layout.VERTEX_OUT.itemsize)
        if n:
            prog = self.programs.get(self.FILE, variant, self.OPTIONS)
            prog.transform(queue, (round_up(n, LOCAL),), (LOCAL,), dscene.pos_local,
                           dscene.normal_local, dscene.vert_material, dscene.vert_light_mask,
                           np.int32(n), uniforms,
                           lights, dscene.materials, out)
        return out
