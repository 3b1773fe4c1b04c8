"""Shade stage (kernels/shade.cl): colour, view depth and triangle id, once per pixel."""
from .buffers import BufferPool, round_up

LOCAL = 8                       # work-items (spans of SPAN_PX pixels) per work-group
SPAN_PX = 32                    # pixels of an image row per work-item (SHADE_SPAN_PX, shade.cl)


class ShadeStage:
    FILE = "shade.cl"
    OPTIONS = ("SHADING", "PROJECTION", "NUM_DIR_LIGHTS", "NUM_POINT_LIGHTS", "NUM_SPOT_LIGHTS",
               "LIGHT_MASKS", "TEXTURES", "TEXTURE_FILTER", "VERTEX_MATERIALS", "ATTENUATION",
               "DEPTH_FORMAT", "FAST_MATH", "TRANSPARENCY")

    def __init__(self, context, programs):
        self.programs = programs
        self.pool = BufferPool(context)

    def run(self, queue, variant, dscene, tris, verts, uniforms, lights, depth_key, vis_tri,
            fragments, width, height):
        """Returns (colour RGBA8, view depth float32, triangle id int32) buffers, W*H each;
        the transparent ``fragments`` (:class:`~.fragments.Fragments`) blend over the opaque
        colour, each pixel's list sorted by depth in place."""
        n_px = width * height
        color = self.pool.get("color", n_px * 4)
        depth = self.pool.get("depth", n_px * 4)
        tri_id = self.pool.get("tri_id", n_px * 4)
        prog = self.programs.get(self.FILE, variant, self.OPTIONS)
        n_spans = -(-width // SPAN_PX) * height       # one work-item per span of a row
        prog.shade(queue, (round_up(n_spans, LOCAL),), (LOCAL,), tris, dscene.tri_in, verts,
                   dscene.vert_material, dscene.vert_uv, dscene.materials, dscene.texture_info,
                   dscene.texels, uniforms, lights, depth_key, vis_tri, fragments.offsets,
                   fragments.frags, color, depth, tri_id)
        return color, depth, tri_id
