"""One frame's plan: the compiled kernel variant and the per-frame uniforms, decided together
from the render options and the scene's features, so the two cannot disagree."""
import copy
from dataclasses import dataclass, fields
from typing import Optional, Tuple

import numpy as np

from .. import math3d
from ..errors import RenderOptionError
from ..options import RenderOptions
from ..scene.lod import select_levels
from ..scene.model import DirectionalLight, SpotLight
from ..scene.view import LIGHT_KINDS, count_kinds, resolve_view, view_lights
from .. import layout
from .device_scene import MAX_MASKED_LIGHTS
from .variants import DEPTH_BITS, SSAA_FACTOR, Variant

#: light slots of the generic kernel: directional, point, spot (more for a scene with more)
GENERIC_LIGHTS = (4, 4, 4)
#: the scene features the generic kernel handles at run time, whatever the scene uses
GENERIC_FEATURES = dict(light_masks=True, textures=True, vertex_materials=True, two_sided=True)


@dataclass(frozen=True)
class SceneFeatures:
    """What a scene uses, as far as the kernels specialise on it (see DeviceScene)."""
    light_masks: bool           # lights scoped by Separators: per-triangle masks
    textures: bool
    vertex_materials: bool      # diffuse colour varies per vertex
    any_two_sided: bool         # some triangle may be seen from its back
    transparency: bool = False  # some triangle blends (TRI_FLAG_BLEND)
    alpha_test: bool = False    # some triangle is a cut-out (TRI_FLAG_ALPHA_TEST)


@dataclass
class FrameParams:
    uniforms: np.ndarray          # (1,) FRAME_UNIFORMS
    lights: np.ndarray            # (n,) LIGHT: directional, point, spot
    n_dir: int
    n_point: int
    n_spot: int
    projection: str
    near: float
    far: float
    camera: object


@dataclass(frozen=True)
class FramePlan:
    """What one render runs: the options, the kernel variant, the uniforms and light table,
    the image sizes (``width`` x ``height`` are rendered, supersampled when
    options.samples > 1, and resolved to ``out_width`` x ``out_height``), and for the
    generic kernel the slot each light of the scene's table takes in the padded table (the
    scene's light masks are remapped to it: DeviceScene.with_light_slots)."""
    options: RenderOptions
    variant: Variant
    params: FrameParams
    width: int
    height: int
    out_width: int
    out_height: int
    light_slots: Optional[Tuple[int, ...]] = None   # generic: slot of each table light
    #: the child each of the scene's LODs draws from this view, -1 for an LOD in a level
    #: not drawn (clraster.scene.lod.select_levels); () without LODs
    lod_levels: Tuple[int, ...] = ()


def kernel_features(options, features):
    """The scene features the variant is compiled for: the scene's own, or all of them for
    the generic kernel (but transparency and the alpha test, which follow the scene)."""
    # transparency and alpha testing follow the scene in the generic kernel too: what they
    # add is a pass over the scene's own transparent and cut-out triangles
    classes = dict(transparency=features.transparency, alpha_test=features.alpha_test)
    if options.generic:
        return dict(GENERIC_FEATURES, **classes)
    two_sided = options.cull == "none" or (options.cull == "auto" and features.any_two_sided)
    return dict(light_masks=features.light_masks, textures=features.textures,
                vertex_materials=features.vertex_materials, two_sided=two_sided, **classes)


def plan_frame(options, scene, features, width, height, camera=None, setup_fp64=True):
    """The :class:`FramePlan` of one render of ``scene`` at ``width`` x ``height`` output
    pixels with :class:`RenderOptions` ``options``."""
    factor = SSAA_FACTOR[options.samples]
    for side in (width, height):
        if side < 1 or side > layout.MAX_VIEWPORT_PX:
            raise RenderOptionError(f"image size {width}x{height}: each side must be 1.."
                                    f"{layout.MAX_VIEWPORT_PX} pixels")
    w, h = width * factor, height * factor
    if max(w, h) > layout.MAX_VIEWPORT_PX:
        raise RenderOptionError(f"{width}x{height} with {options.samples} samples renders "
                                f"{w}x{h}, past {layout.MAX_VIEWPORT_PX} px")
    view = resolve_view(scene, camera, options.projection, options.near, options.far)
    lights, _ = view_lights(scene, view, options.headlight)
    light_slots = None
    if options.generic:          # the generic kernel: fixed light slots, the unused ones dark
        counts = count_kinds(lights)
        slots = tuple(max(n_max, n) for n_max, n in zip(GENERIC_LIGHTS, counts))
        if sum(slots) > MAX_MASKED_LIGHTS:
            raise RenderOptionError(
                f"generic: the scene's {len(lights)} lights need {sum(slots)} light slots, "
                f"past the {MAX_MASKED_LIGHTS} a light mask addresses; render without generic")
        # table light j (kinds in order) moves to the first slot of its kind plus its rank
        starts = (0, slots[0], slots[0] + slots[1])
        light_slots = tuple(starts[k] + rank for k, n in enumerate(counts)
                            for rank in range(n))
        lights = padded_lights(lights, slots)
    n_dir, n_point, n_spot = count_kinds(lights)
    compiled = {f.name: getattr(options, f.name) for f in fields(options)
                if f.metadata["compiled"]}
    compiled["projection"] = view.projection            # resolved: the camera's when unset
    variant = Variant(**compiled, num_dir_lights=n_dir, num_point_lights=n_point,
                      num_spot_lights=n_spot, setup_fp64=setup_fp64,
                      **kernel_features(options, features))
    params = FrameParams(_uniforms(variant, view, scene, w, h, options.ambient),
                         _light_table(lights, view.view_from_world), n_dir, n_point, n_spot,
                         view.projection, view.near, view.far, copy.copy(view.camera))
    lod_levels = select_levels(scene.lods, view.world_from_camera[:3, 3])
    return FramePlan(options, variant, params, w, h, width, height, light_slots, lod_levels)


def padded_lights(lights, slots):
    """The lights by kind, each kind padded with dark lights (intensity 0) to its number of
    ``slots`` (directional, point, spot; each at least the lights of that kind)."""
    out = []
    for kind, n_slots in zip(LIGHT_KINDS, slots):
        own = [li for li in lights if isinstance(li, kind)]
        out += own + [kind(intensity=0.0)] * (n_slots - len(own))
    return out


def _uniforms(variant, view, scene, width, height, ambient):
    """FRAME_UNIFORMS of a frame of ``width`` x ``height`` pixels (supersampled size) in the
    projection and depth format of ``variant``."""
    n, f = view.near, view.far
    aspect = width / height
    # a projection other than the camera's keeps the apparent size at the focal distance
    if variant.projection == "perspective":
        proj = math3d.perspective(view.height_angle, aspect, n)
        far_key = n / f
    else:
        proj = math3d.parallel(view.view_height, aspect, n, f)
        far_key = 0.0
    with np.errstate(all="ignore"):       # checked below: float32 must hold every value
        view_from_local = view.view_from_world @ math3d.translate(scene.origin)
        clip_from_local = proj @ view_from_local
        u = np.zeros(1, layout.FRAME_UNIFORMS)
        u["clip_from_local"] = clip_from_local.astype(np.float32)
        u["view_from_local"] = view_from_local.astype(np.float32)
        u["viewport"] = (width, height, layout.GUARD_BAND_PX / (width / 2.0),
                         layout.GUARD_BAND_PX / (height / 2.0))
        u["depth"] = (n, f, far_key, ambient)
    for name in ("clip_from_local", "view_from_local", "depth"):
        if not np.isfinite(u[name]).all():
            raise RenderOptionError(
                "the view does not fit the device's float32 numbers: the camera's position, "
                "field of view or height, near/far or ambient is too large or too small")
    # the far plane in the variant's depth format (raster.cl), and integer quantisation
    fmt = variant.depth_format
    fmt_far = {"reversed": far_key, "view_z": 0.0}.get(fmt, 1.0)
    u["depth_format"] = (fmt_far, float(2 ** DEPTH_BITS.get(fmt, 0) - 1), 0.0, 0.0)
    return u


def _light_table(lights, view_from_world):
    """LIGHT records of ``lights`` in camera space (at least one record, all zero when there
    is no light)."""
    table = np.zeros(max(len(lights), 1), layout.LIGHT)
    rot = view_from_world[:3, :3]
    for i, li in enumerate(lights):
        table[i]["color"][:3] = np.asarray(li.color, float) * li.intensity
        if isinstance(li, DirectionalLight):
            d = rot @ np.asarray(li.direction, float)
            norm = np.linalg.norm(d)
            table[i]["vector"][:3] = -d / norm if norm > 0 else 0.0
            continue
        table[i]["vector"][:3] = math3d.transform_points(view_from_world, [li.location])[0]
        table[i]["vector"][3] = 1.0
        if isinstance(li, SpotLight):
            d = rot @ np.asarray(li.direction, float)
            norm = np.linalg.norm(d)
            table[i]["spot"][:3] = d / norm if norm > 0 else (0.0, 0.0, -1.0)
            table[i]["spot"][3] = np.cos(min(max(li.cut_off_angle, 0.0), np.pi))
            table[i]["color"][3] = 128.0 * min(max(li.drop_off_rate, 0.0), 1.0)
    return table
