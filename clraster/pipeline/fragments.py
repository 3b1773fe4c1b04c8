"""Fragment-list stage (kernels/fragments.cl): per pixel, the transparent fragments in front
of the opaque surface, sized by a count pass and a scan, in submission order."""
from dataclasses import dataclass

import numpy as np

from ..errors import CapacityError, printable
from .. import layout
from .buffers import BufferPool


@dataclass(frozen=True)
class Fragments:
    """The fragment stage's output: ``offsets`` (W*H + 1 uint, scanned) into ``frags``
    (n_fragments FRAGMENT records, pixel-major, each pixel's in submission order until shade
    sorts them by depth in place); pixel p's list is frags[offsets[p]:offsets[p + 1]].
    Without transparent triangles in the variant both are placeholders and n_fragments 0."""
    offsets: object
    frags: object
    n_fragments: int


class FragmentStage:
    FILE = "fragments.cl"
    OPTIONS = ("SUBPIXEL_BITS", "DEPTH_FORMAT")

    def __init__(self, context, programs, scan, max_alloc_bytes):
        self.programs = programs
        self.scan = scan
        self.pool = BufferPool(context)
        #: the most fragments one frame may hold: layout.MAX_FRAGMENTS, and what one
        #: device buffer holds
        self.max_fragments = min(layout.MAX_FRAGMENTS,
                                 int(max_alloc_bytes) // layout.FRAGMENT.itemsize)

    def run(self, queue, variant, tris, lists, tiles_x, tiles_y, width, height, uniforms,
            depth_key, scene_name=""):
        """Returns the :class:`Fragments` of the blend triangles of ``tris`` (walked in the
        tiles' ``lists``, :class:`~.coarse.TileLists`) in front of
        raster's ``depth_key`` (W*H float32); a CapacityError naming ``scene_name`` when
        they are more than ``max_fragments``."""
        n_px = width * height
        if not variant.transparency:
            return Fragments(self.pool.get("offsets", 4), self.pool.get("frags", 8), 0)
        # fragment_count -> scan: W*H + 1 uint, counts then offsets (offsets[W*H] = total)
        offsets = self.pool.get("offsets", (n_px + 1) * 4)
        prog = self.programs.get(self.FILE, variant, self.OPTIONS)
        g, lo = (tiles_x * tiles_y * layout.TILE_PX,), (layout.TILE_PX,)
        common = (tris, lists.ranges, lists.tris, np.int32(tiles_x), uniforms, depth_key)
        prog.fragment_count(queue, g, lo, *common, offsets)
        n_frags = self.scan.run(queue, variant, offsets, n_px, "transparent fragments")
        if n_frags > self.max_fragments:
            name = printable(scene_name) if scene_name else "the scene"
            raise CapacityError(
                f"{name}: {n_frags} transparent fragments at {width}x{height} pixels, past "
                f"the {self.max_fragments} one frame holds; render at a smaller size or "
                "with fewer overlapping transparent surfaces")
        # fragment_fill -> n_frags FRAGMENT: pixel-major, submission order (shade sorts)
        frags = self.pool.get("frags", max(n_frags, 1) * layout.FRAGMENT.itemsize)
        if n_frags:
            prog.fragment_fill(queue, g, lo, *common, offsets, frags)
        return Fragments(offsets, frags, n_frags)
