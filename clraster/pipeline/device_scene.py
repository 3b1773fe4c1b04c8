"""A scene's arrays on the device, uploaded once and reused by every render of that scene."""
import copy

import numpy as np

from ..scene.transparency import alpha_classes, material_transparency
from ..scene.lod import hidden_primitives
from ..scene.view import light_table_order
from .. import layout
from .buffers import upload

MAX_MASKED_LIGHTS = 32          # bits of TriIn.light_mask
ALL_LIGHTS = 0xFFFFFFFF         # the mask of a triangle every light reaches
#: LOD selections whose tri_flags buffers a DeviceScene keeps (the most recently used): a
#: turntable crossing ranges back and forth reuses them; many LODs on a long orbit could
#: otherwise keep a buffer of one byte per triangle for every frame
LOD_FLAG_VIEWS = 8


def light_masks(scene):
    """(T + L + P,) uint32 masks over the light table of the triangles, then the lines, then
    the points, or None when every light reaches every one (or the table is too long to
    mask: then every light reaches everything)."""
    order = light_table_order(scene)
    given = (scene.triangle_lights, scene.line_lights, scene.point_lights)
    if all(m is None for m in given) or not order or len(order) > MAX_MASKED_LIGHTS:
        return None
    counts = (scene.n_triangles, scene.n_lines, scene.n_points)
    src = np.concatenate([np.full(n, ALL_LIGHTS, np.uint64) if m is None else
                          m.astype(np.uint64) for m, n in zip(given, counts)])
    out = np.zeros(len(src), np.uint64)
    for j, i in enumerate(order):
        bit = (src >> np.uint64(i)) & np.uint64(1) if i < 32 else np.ones_like(src)
        out |= bit << np.uint64(j)
    full = (1 << len(order)) - 1
    if (out == full).all():
        return None
    return out.astype(np.uint32)


def material_table(materials):
    """(n,) MATERIAL records; emissive.w holds the specular exponent, diffuse.w the
    transparency (clamped to [0, 1])."""
    table = np.zeros(len(materials), layout.MATERIAL)
    for i, m in enumerate(materials):
        table[i]["ambient"][:3] = m.ambient
        table[i]["diffuse"][:3] = m.diffuse
        table[i]["diffuse"][3] = material_transparency(m)
        table[i]["specular"][:3] = m.specular
        table[i]["emissive"][:3] = m.emissive
        table[i]["emissive"][3] = m.exponent
    return table


def triangle_classes(scene):
    """(T,) uint8 TRI_FLAG_BLEND / TRI_FLAG_ALPHA_TEST bits of each triangle (the policy of
    clraster.scene.transparency)."""
    blend, cutout = alpha_classes(scene)
    return (np.where(blend, layout.TRI_FLAG_BLEND, 0)
            | np.where(cutout, layout.TRI_FLAG_ALPHA_TEST, 0)).astype(np.uint8)


def mip_levels(image):
    """[level 0, 1, ...] of an (H, W, 4) uint8 image down to 1x1.  Level k + 1 averages 2x2
    texels of level k (1x2 or 2x1 once a side is 1); sizes halve, rounding down, to at least
    1, so an odd last row or column is dropped."""
    levels = [image]
    cur = image.astype(np.float64)
    while cur.shape[0] > 1 or cur.shape[1] > 1:
        if cur.shape[0] > 1:
            h = cur.shape[0] // 2
            cur = (cur[0:2 * h:2] + cur[1:2 * h:2]) / 2
        if cur.shape[1] > 1:
            w = cur.shape[1] // 2
            cur = (cur[:, 0:2 * w:2] + cur[:, 1:2 * w:2]) / 2
        levels.append(np.floor(cur + 0.5).astype(np.uint8))
    return levels


def texture_tables(textures):
    """(TEXTURE_INFO records, texels (n, 4) uint8) packing every texture, with its mip
    chain, into one buffer."""
    info = np.zeros(max(len(textures), 1), layout.TEXTURE_INFO)
    chunks, offset = [], 0
    for k, tex in enumerate(textures):
        h, w = tex.image.shape[:2]
        flags = ((layout.TEXTURE_FLAG_CLAMP_S if tex.wrap_s == "CLAMP" else 0)
                 | (layout.TEXTURE_FLAG_CLAMP_T if tex.wrap_t == "CLAMP" else 0)
                 | (layout.TEXTURE_FLAG_INTENSITY if tex.components <= 2 else 0))
        levels = mip_levels(tex.image)
        info[k] = (offset, w, h, flags, len(levels))
        for lv in levels:
            chunks.append(lv.reshape(-1, 4))
            offset += lv.shape[0] * lv.shape[1]
    texels = np.concatenate(chunks) if chunks else np.zeros((1, 4), np.uint8)
    return info, np.ascontiguousarray(texels, np.uint8)


def primitive_branches(scene):
    """(N,) int32 LOD branch of each primitive in tri_flags order (-1: under no LOD):
    triangles, then segments, then points."""
    return np.concatenate([scene.triangle_branch, scene.line_branch, scene.point_branch])


def lod_flags(flags, branches, lods, lod_levels):
    """``flags`` (tri_flags) with TRI_FLAG_HIDDEN set on the primitives (of LOD branches
    ``branches``, as primitive_branches gives) in the levels of ``lods`` that ``lod_levels``
    (clraster.scene.lod.select_levels) does not draw."""
    hidden = hidden_primitives(branches, lods, lod_levels)
    return flags | np.where(hidden, layout.TRI_FLAG_HIDDEN, 0).astype(np.uint8)


def host_arrays(scene, lod_levels=()):
    """The arrays uploaded for ``scene`` (also what the numpy twins of the stages read);
    with ``lod_levels``, tri_flags hides the LOD levels not drawn (as
    DeviceScene.with_lod_levels uploads them)."""
    n_v = scene.n_vertices
    pos = np.zeros((n_v, 4), np.float32)
    pos[:, :3] = scene.positions - scene.origin        # float64 difference, then float32
    pos[:, 3] = 1.0
    nrm = np.zeros((n_v, 4), np.float32)
    nrm[:, :3] = scene.normals
    masks = light_masks(scene)
    n_t, n_l = scene.n_triangles, scene.n_lines
    # the triangles, then the segments (a, b, b), then the points (a, a, a): drawn in
    # that order (the scene's primitive ids, Frame.triangle_id)
    tri_in = np.zeros(n_t + n_l + scene.n_points, layout.TRI_IN)
    tri_in["v"][:n_t] = scene.triangles
    tri_in["v"][n_t:n_t + n_l] = scene.lines[:, [0, 1, 1]]
    tri_in["v"][n_t + n_l:] = scene.points[:, None]
    tri_in["material"] = np.concatenate([scene.triangle_material, scene.line_material,
                                         scene.point_material])
    tri_in["texture"][:n_t] = scene.triangle_texture
    tri_in["texture"][n_t:] = -1
    tri_in["light_mask"] = ALL_LIGHTS if masks is None else masks
    vert_mask = np.full(n_v, ALL_LIGHTS, np.uint32)
    if masks is not None:
        vert_mask[tri_in["v"].reshape(-1)] = np.repeat(masks, 3)
    uv = np.zeros((n_v, 2), np.float32)
    if scene.uv is not None:
        uv[:] = scene.uv
    flags = np.concatenate([
        np.where(scene.triangle_cull, layout.TRI_FLAG_CULL_BACK, 0) | triangle_classes(scene),
        np.where(scene.line_lit, 0, layout.TRI_FLAG_UNLIT) | layout.TRI_FLAG_LINE,
        np.where(scene.point_lit, 0, layout.TRI_FLAG_UNLIT) | layout.TRI_FLAG_POINT,
    ]).astype(np.uint8)
    if lod_levels:
        flags = lod_flags(flags, primitive_branches(scene), scene.lods, lod_levels)
    tex_info, texels = texture_tables(scene.textures)
    return {"pos_local": pos, "normal_local": nrm,
            "vert_material": scene.vertex_material.astype(np.int32), "vert_light_mask": vert_mask,
            "vert_uv": uv, "tri_in": tri_in, "tri_flags": flags,
            "materials": material_table(scene.materials), "texture_info": tex_info,
            "texels": texels}


class DeviceScene:
    def __init__(self, context, scene):
        self.n_vertices = scene.n_vertices
        self.n_triangles = scene.n_triangles
        #: records of tri_in: the triangles, then the lines and the points
        self.n_primitives = scene.n_triangles + scene.n_lines + scene.n_points
        self.origin = scene.origin
        self.any_two_sided = bool(self.n_triangles and not scene.triangle_cull.all())
        self.name = scene.name
        arrays = host_arrays(scene)
        # transparency: some triangle blends (fragment lists); alpha_test: some triangle is
        # a cut-out (raster tests its texel alpha)
        self.transparency = bool((arrays["tri_flags"] & layout.TRI_FLAG_BLEND).any())
        self.alpha_test = bool((arrays["tri_flags"] & layout.TRI_FLAG_ALPHA_TEST).any())
        # scoped lights: some triangle is not reached by every light (light_masks() is None
        # exactly when all masks are ALL_LIGHTS)
        self.light_masks = bool((arrays["tri_in"]["light_mask"] != ALL_LIGHTS).any())
        self.textures = bool((scene.triangle_texture >= 0).any())
        prims = arrays["tri_in"]
        self.vertex_materials = bool(scene.per_vertex_material and self.n_primitives and (
            scene.vertex_material[prims["v"]] != prims["material"][:, None]).any())
        for name, arr in arrays.items():
            setattr(self, name, upload(context, arr))
        self._context = context
        # the masks by light-table index, kept to address another table layout (generic)
        self._host_masks = ((arrays["tri_in"], arrays["vert_light_mask"]) if self.light_masks
                            else None)
        self._slot_views = {}
        # LOD: the flags, branches and LOD records, kept when the scene has LODs, to hide
        # the levels a view does not draw (with_lod_levels; not the scene itself: renderers
        # cache these buffers in a dictionary weakly keyed by the scene)
        self._lod_source = ((arrays["tri_flags"], primitive_branches(scene), tuple(scene.lods))
                            if scene.lods else None)
        self._lod_views = {}
        #: tri_flags buffers uploaded for LOD selections (one per distinct selection)
        self.lod_uploads = 0

    def with_lod_levels(self, lod_levels):
        """These buffers with tri_flags hiding the triangles of the LOD levels that
        ``lod_levels`` (clraster.scene.lod.select_levels) does not draw; ``self`` for a
        scene without LODs.  Uploaded once per distinct selection: a turntable that
        switches between two levels uploads twice (at most LOD_FLAG_VIEWS kept)."""
        if self._lod_source is None or not lod_levels:
            return self
        view = self._lod_views.pop(lod_levels, None)
        if view is None:
            flags, branches, lods = self._lod_source
            view = copy.copy(self)
            view._slot_views, view._lod_views, view._lod_source = {}, {}, None
            view.tri_flags = upload(self._context, lod_flags(flags, branches, lods, lod_levels))
            self.lod_uploads += 1
            if len(self._lod_views) >= LOD_FLAG_VIEWS:         # the least recently used
                del self._lod_views[next(iter(self._lod_views))]
        self._lod_views[lod_levels] = view                      # now the most recent
        return view

    def with_light_slots(self, slots):
        """These buffers with light masks that address a light table in which table light j
        sits at slot ``slots[j]`` (the generic kernel's fixed slots per kind); ``self`` when
        no triangle's mask excludes a light.  Uploaded once per layout."""
        if self._host_masks is None:
            return self
        view = self._slot_views.get(slots)
        if view is None:
            tri_in, vert_mask = self._host_masks
            tri_in = tri_in.copy()
            tri_in["light_mask"] = _remap_bits(tri_in["light_mask"], slots)
            view = copy.copy(self)
            view._slot_views = {}
            view.tri_in = upload(self._context, tri_in)
            view.vert_light_mask = upload(self._context, _remap_bits(vert_mask, slots))
            self._slot_views[slots] = view
        return view


def _remap_bits(masks, slots):
    """(n,) uint32 masks with bit j moved to bit slots[j] (slots < 32)."""
    out = np.zeros(len(masks), np.uint32)
    for j, slot in enumerate(slots):
        out |= ((masks >> np.uint32(j)) & np.uint32(1)) << np.uint32(slot)
    return out
