"""Per-frame parameters: the camera, near/far, matrices, lights in camera space (float64)."""
import copy
from dataclasses import dataclass

import numpy as np

from .. import math3d
from ..errors import RenderOptionError
from ..scene.cameras import OrthographicCamera, PerspectiveCamera, scene_camera
from ..scene.model import DirectionalLight, PointLight, SpotLight
from . import layout
from .device_scene import light_table_order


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


def _view_depth_range(view_from_world, scene):
    b = scene.bounds()
    if b is None:
        return None
    corners = np.array([[x, y, z] for x in (b[0][0], b[1][0]) for y in (b[0][1], b[1][1])
                        for z in (b[0][2], b[1][2])])
    dist = -math3d.transform_points(view_from_world, corners)[:, 2]
    return dist.min(), dist.max()


def frame_params(scene, width, height, camera=None, projection=None, near=None, far=None,
                 ambient=0.2, headlight=True, depth_format="reversed", pad_lights=None):
    if width < 1 or height < 1 or width > layout.MAX_VIEWPORT_PX or height > layout.MAX_VIEWPORT_PX:
        raise RenderOptionError(f"image size {width}x{height}: each side must be 1.."
                                f"{layout.MAX_VIEWPORT_PX} pixels")
    cam = camera if camera is not None else scene_camera(scene)
    if projection is None:
        projection = "parallel" if isinstance(cam, OrthographicCamera) else "perspective"
    if projection not in ("perspective", "parallel"):
        raise RenderOptionError(f"projection {projection!r}: use 'perspective' or 'parallel'")
    world_from_cam = cam.world_from_camera()
    view_from_world = np.linalg.inv(world_from_cam)
    rng = _view_depth_range(view_from_world, scene)
    aspect = width / height

    # near and far: from the scene's bounds unless given
    if projection == "perspective":
        auto_far = rng[1] * 1.01 if rng is not None and rng[1] > 0 else 100.0
        f = float(far) if far is not None else auto_far
        auto_near = max(rng[0] * 0.99, f * 1e-5) if rng is not None else f * 1e-4
        n = float(near) if near is not None else auto_near
        if not 0 < n < f:
            raise RenderOptionError(f"near {n} / far {f}: need 0 < near < far for perspective")
    else:
        span = (rng[1] - rng[0]) if rng is not None else 1.0
        margin = 0.01 * span + 1e-6
        n = float(near) if near is not None else (rng[0] - margin if rng is not None else -1.0)
        f = float(far) if far is not None else (rng[1] + margin if rng is not None else 100.0)
        if not n < f:
            raise RenderOptionError(f"near {n} / far {f}: need near < far")

    # projection override: keep the apparent size at the focal distance
    if projection == "perspective":
        if isinstance(cam, PerspectiveCamera):
            angle = cam.height_angle
        else:
            angle = 2 * np.arctan(cam.height / 2 / max(cam.focal_distance, 1e-9))
        proj = math3d.perspective(angle, aspect, n)
        far_key = n / f
    else:
        if isinstance(cam, OrthographicCamera):
            view_h = cam.height
        else:
            view_h = 2 * max(cam.focal_distance, 1e-9) * np.tan(cam.height_angle / 2)
        proj = math3d.parallel(view_h, aspect, n, f)
        far_key = 0.0

    view_from_local = view_from_world @ math3d.translate(scene.origin)
    clip_from_local = proj @ view_from_local
    u = np.zeros(1, layout.FRAME_UNIFORMS)
    u["clip_from_local"] = clip_from_local.astype(np.float32)
    u["view_from_local"] = view_from_local.astype(np.float32)
    u["viewport"] = (width, height, layout.GUARD_BAND_PX / (width / 2.0),
                     layout.GUARD_BAND_PX / (height / 2.0))
    u["depth"] = (n, f, far_key, ambient)
    # the far plane in the variant's depth format (raster.cl), and integer quantisation
    from .variants import DEPTH_BITS
    fmt_far = {"reversed": far_key, "view_z": 0.0}.get(depth_format, 1.0)
    u["depth_format"] = (fmt_far, float(2 ** DEPTH_BITS.get(depth_format, 0) - 1), 0.0, 0.0)

    lights = [scene.lights[i] for i in light_table_order(scene)]
    if not lights and headlight:
        lights = [DirectionalLight(direction=tuple(world_from_cam[:3, :3] @ (0.0, 0.0, -1.0)))]
    if pad_lights is not None:
        # the generic kernel: up to (dir, point, spot) lights, the unused ones dark
        kinds = (DirectionalLight, PointLight, SpotLight)
        lights = [li for k, n_max in zip(kinds, pad_lights)
                  for li in ([li for li in lights if isinstance(li, k)]
                             + [k(intensity=0.0)] * n_max)[:max(n_max, 1)]]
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
    n_dir = sum(isinstance(li, DirectionalLight) for li in lights)
    n_point = sum(isinstance(li, PointLight) for li in lights)
    n_spot = sum(isinstance(li, SpotLight) for li in lights)
    return FrameParams(u, table, n_dir, n_point, n_spot, projection, n, f, copy.copy(cam))
