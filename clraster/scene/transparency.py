"""Which triangles draw transparent: the one policy the renderer (its tri_flags) and the
float64 reference (clraster.reference.raycast) both follow.

A texture's alpha is classified from its content, as Castle Game Engine does
(TCastleImage.AlphaChannel): an alpha within ALPHA_TOLERANCE of 0 or 255 counts as clear or
opaque; when more than BLEND_TEXEL_FRACTION of the texels lie between, the texture BLENDS;
else it is a CUT-OUT when some texel is below the test threshold (the few texels between are
then decided by the test), and OPAQUE otherwise.  One and three component images are opaque.

A triangle BLENDS (drawn in depth order over what lies behind it) when its material's
transparency is above 0 (under per-vertex materials, any of its vertices' materials: the
transparency then interpolates like the diffuse colour) or its texture blends.  It is
ALPHA-TESTED (drawn opaque where its texel alpha is at least ALPHA_TEST_THRESHOLD, not at
all elsewhere) when its texture is a cut-out and it does not blend otherwise.  Its opacity
at a point is (1 - transparency) * texel alpha."""
import numpy as np

from ..errors import SceneError

#: a cut-out texel covers where its alpha (0..1) is at least this
ALPHA_TEST_THRESHOLD = 0.5
#: alpha values (0..255) this close to 0 or 255 count as clear or opaque
ALPHA_TOLERANCE = 5
#: a texture blends when more than this fraction of its texels lie between
BLEND_TEXEL_FRACTION = 0.01


def texture_alpha_kind(image, components):
    """"opaque", "cutout" or "blend" for an (H, W, 4) uint8 image of ``components``."""
    if components not in (2, 4):
        return "opaque"
    alpha = np.asarray(image)[..., 3]
    between = (alpha > ALPHA_TOLERANCE) & (alpha < 255 - ALPHA_TOLERANCE)
    if between.sum() > BLEND_TEXEL_FRACTION * alpha.size:
        return "blend"
    if (alpha < ALPHA_TEST_THRESHOLD * 255).any():
        return "cutout"
    return "opaque"


def material_transparency(material):
    """A material's transparency as drawn: in [0, 1], 0 for NaN."""
    try:
        t = float(material.transparency)
    except (TypeError, ValueError, OverflowError):
        raise SceneError(f"Material transparency {material.transparency!r:.40}: give a "
                         "number from 0 (opaque) to 1 (clear)") from None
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
