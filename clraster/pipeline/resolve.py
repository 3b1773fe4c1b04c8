"""Resolve stage (kernels/resolve.cl): supersampled frame -> output pixels."""
import numpy as np

from .buffers import BufferPool, round_up

LOCAL = 64


class ResolveStage:
    FILE = "resolve.cl"
    OPTIONS = ("SSAA_FACTOR",)

    def __init__(self, context, programs):
        self.programs = programs
        self.pool = BufferPool(context)

    def run(self, queue, variant, color_in, depth_in, id_in, width, height):
        """Returns (colour RGBA8, depth float32, triangle id int32) buffers, W*H each."""
        n_px = width * height
        color = self.pool.get("color", n_px * 4)
        depth = self.pool.get("depth", n_px * 4)
        tri_id = self.pool.get("tri_id", n_px * 4)
        prog = self.programs.get(self.FILE, variant, self.OPTIONS)
        prog.resolve(queue, (round_up(n_px, LOCAL),), (LOCAL,), np.int32(width),
                     np.int32(height), color_in, depth_in, id_in, color, depth, tri_id)
        return color, depth, tri_id
