"""Setup stage (kernels/setup.cl): cull, clip, snap; counted, scanned, emitted in order.

Most triangles need no clipping: setup_classify counts them exactly, and setup_emit_fast
writes their records, each work-item a branch-free loop over a batch that LLVM vectorizes.
The rest (triangles crossing the near plane or the guard band, lines and points) take the
general path in setup_count_slow and setup_emit_slow, a work-item per chunk of primitives;
both paths give the same records (tests/test_setup_paths.py)."""
import numpy as np

from .. import layout
from .buffers import BufferPool, round_up

LOCAL = 64
FAST_BATCH = 32        # primitives (records) a fast-path work-item loops over, vectorized
SLOW_CHUNK = 256       # primitives a general-path work-item walks (most of them it skips)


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

    def run(self, queue, variant, dscene, verts, uniforms, lights, general_only=False):
        """Returns (TriSetup buffer, n_setup): the triangles', then the lines' and points'.
        general_only: every primitive takes the general path (the records are the same; tests
        compare the two paths)."""
        n = dscene.n_primitives
        if n == 0:
            return self.pool.get("tri_setup", layout.TRI_SETUP.itemsize), 0
        prog = self.programs.get(self.FILE, variant, self.OPTIONS)
        n_items = round_up(n, LOCAL * FAST_BATCH)       # padded: no store is conditional
        g = (n_items // FAST_BATCH,)
        batch = np.int32(FAST_BATCH)
        g_chunks = (round_up(-(-n // SLOW_CHUNK), LOCAL),)
        chunk = np.int32(SLOW_CHUNK)
        args = (dscene.tri_in, dscene.tri_flags, np.int32(n), verts, dscene.vert_material,
                dscene.materials, uniforms, lights)
        # setup_classify, setup_count_slow -> scan: (n_items + 1) uint, the counts, then
        # their offsets (offsets[n] = n_setup); n_items uchar, the class of each primitive
        # (FAST / SLOW, kernels/setup.cl); padded to whole batches, so no store is conditional
        offsets = self.pool.get("offsets", (n_items + 1) * 4)
        classes = self.pool.get("classes", n_items)
        prog.setup_classify(queue, g, (LOCAL,), *args, batch, np.int32(general_only), offsets,
                            classes)
        prog.setup_count_slow(queue, g_chunks, (LOCAL,), *args, chunk, classes, offsets)
        n_setup = self.scan.run(queue, variant, offsets, n, "setup triangles")
        # -> (n_setup + 1) TriSetup (bin, raster and shade read the first n_setup); the
        # spare record and the spare src_of slot take the branch-free kernels' writes that
        # have no place
        out = self.pool.get("tri_setup", (n_setup + 1) * layout.TRI_SETUP.itemsize)
        if n_setup:
            # setup_map -> (n_setup + 1) int, the source of each FAST record;
            # setup_emit_slow writes the SLOW records and marks theirs -1 there, which
            # setup_emit_fast, run after it, skips
            src_of = self.pool.get("src_of", (n_setup + 1) * 4)
            n_s = np.int32(n_setup)
            prog.setup_map(queue, g, (LOCAL,), offsets, classes, np.int32(n), n_s, batch,
                           src_of)
            prog.setup_emit_slow(queue, g_chunks, (LOCAL,), *args, chunk, classes, offsets,
                                 src_of, out)
            g_emit = (round_up(n_setup, LOCAL * FAST_BATCH) // FAST_BATCH,)
            prog.setup_emit_fast(queue, g_emit, (LOCAL,), *args, batch, src_of, n_s, out)
        return out, n_setup
