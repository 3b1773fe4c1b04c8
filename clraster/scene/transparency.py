"""Which triangles draw transparent: the one policy the renderer (its tri_flags) and the
float64 reference (clraster.reference.raycast) both follow.

A triangle BLENDS (drawn in depth order over what lies behind it) when its material's
transparency is above 0 (under per-vertex materials, any of its vertices' materials: the
transparency then interpolates like the diffuse colour) or its texture has alpha strictly
between 0 and 255 (Texture.alpha_kind "blend").  It is ALPHA-TESTED (drawn opaque where its
texel alpha is at least 1/2, not at all elsewhere) when its texture is a cut-out (alpha only
0 or 255, some 0) and it does not blend otherwise.  Its opacity at a point is
(1 - transparency) * texel alpha."""
import numpy as np

#: a cut-out texel covers where its alpha (0..1) is at least this
ALPHA_TEST_THRESHOLD = 0.5


def material_transparency(material):
    """A material's transparency as drawn: in [0, 1], 0 for NaN."""
    t = float(material.transparency)
    return min(max(t, 0.0), 1.0) if t == t else 0.0


def alpha_classes(scene):
    """(blend, alpha_tested): (T,) bool arrays over the scene's triangles."""
    t_mat = np.array([material_transparency(m) for m in scene.materials], np.float64)
    blend = t_mat[scene.triangle_material] > 0
    if scene.per_vertex_material and scene.n_triangles:
        blend |= (t_mat[scene.vertex_material[scene.triangles]] > 0).any(axis=1)
    kinds = np.array([tex.alpha_kind for tex in scene.textures] + ["opaque"])
    tex_kind = kinds[scene.triangle_texture]          # index -1: the "opaque" sentinel
    blend |= tex_kind == "blend"
    return blend, (tex_kind == "cutout") & ~blend
