"""Read-back stage (kernels/readback.cl): the final RGBA8 colour packed to the RGB8 image."""
import numpy as np

from .buffers import BufferPool, round_up

LOCAL = 64
PIXELS_PER_ITEM = 4             # pack_rgb: one work-item per 4 pixels


class ReadbackStage:
    FILE = "readback.cl"
    OPTIONS = ()

    def __init__(self, context, programs):
        self.programs = programs
        self.pool = BufferPool(context)

    def run(self, queue, variant, color_rgba, n_px):
        """Returns the RGB8 buffer (3 * n_px bytes) of ``color_rgba``; it is rewritten by the
        next frame's read-back, after this frame's copies (in-order queue)."""
        rgb = self.pool.get("rgb", 3 * n_px)
        prog = self.programs.get(self.FILE, variant, self.OPTIONS)
        n_items = -(-n_px // PIXELS_PER_ITEM)
        prog.pack_rgb(queue, (round_up(max(n_items, 1), LOCAL),), (LOCAL,), np.int32(n_px),
                      color_rgba, rgb)
        return rgb
