"""The view policy, shared by the rasterizer and the reference ray caster and free of any
device code: which camera a render uses, its projection, the near and far planes taken from
the scene's bounds, and the lights in the order the light table holds them."""
from dataclasses import dataclass
from typing import List

import numpy as np

from .. import math3d
from ..errors import RenderOptionError
from .cameras import OrthographicCamera, PerspectiveCamera, scene_camera
from .model import DirectionalLight, PointLight, SpotLight

#: the light kinds in light-table order
LIGHT_KINDS = (DirectionalLight, PointLight, SpotLight)
#: near and far from the bounds: the farthest corner times FAR_SLACK, the nearest times
#: NEAR_SLACK but no closer than far * NEAR_FAR_MIN_RATIO (perspective depth precision)
FAR_SLACK = 1.01
NEAR_SLACK = 0.99
NEAR_FAR_MIN_RATIO = 1e-5
#: without bounds (an empty scene): far, and near as a fraction of it
EMPTY_FAR = 100.0
EMPTY_NEAR_RATIO = 1e-4
#: parallel projection: the planes sit this fraction of the depth span outside the bounds
PARALLEL_MARGIN = 0.01


@dataclass(frozen=True)
class View:
    """A camera resolved for one image: its projection, near and far planes (view-axis
    distances, world units) and the transforms between camera and world space."""
    camera: object
    projection: str
    near: float
    far: float
    world_from_camera: np.ndarray
    view_from_world: np.ndarray

    @property
    def height_angle(self):
        """Full vertical angle of a perspective view, radians (for an orthographic camera:
        the angle that keeps its view height at its focal distance)."""
        cam = self.camera
        if isinstance(cam, PerspectiveCamera):
            return cam.height_angle
        return 2 * np.arctan(cam.height / 2 / max(cam.focal_distance, 1e-9))

    @property
    def view_height(self):
        """Height of a parallel view, world units (for a perspective camera: the height it
        sees at its focal distance)."""
        cam = self.camera
        if isinstance(cam, OrthographicCamera):
            return cam.height
        return 2 * max(cam.focal_distance, 1e-9) * np.tan(cam.height_angle / 2)


def view_depth_range(view_from_world, scene):
    """(nearest, farthest) view-axis distance of the scene's bounding-box corners, or None
    for an empty scene."""
    b = scene.bounds()
    if b is None:
        return None
    corners = np.array([[x, y, z] for x in (b[0][0], b[1][0]) for y in (b[0][1], b[1][1])
                        for z in (b[0][2], b[1][2])])
    dist = -math3d.transform_points(view_from_world, corners)[:, 2]
    return dist.min(), dist.max()


def check_camera(cam):
    """Raise RenderOptionError unless ``cam`` is a camera a view can be made from: a
    PerspectiveCamera with 0 < height_angle < pi or an OrthographicCamera with a positive
    height, at a finite position with a finite axis-angle orientation."""
    if not isinstance(cam, (PerspectiveCamera, OrthographicCamera)):
        raise RenderOptionError(f"camera {cam!r:.80}: give a clraster.PerspectiveCamera or "
                                "OrthographicCamera (or None for the scene's)")
    try:
        position = np.asarray(cam.position, np.float64).reshape(3)
        orientation = np.asarray(cam.orientation, np.float64).reshape(4)
        size = float(cam.height_angle if isinstance(cam, PerspectiveCamera) else cam.height)
    except (TypeError, ValueError):
        raise RenderOptionError("camera: position is 3 numbers, orientation 4 (axis, angle "
                                "in radians), and height_angle or height one") from None
    if not (np.isfinite(position).all() and np.isfinite(orientation).all()):
        raise RenderOptionError("camera: position and orientation must be finite")
    if isinstance(cam, PerspectiveCamera) and not 0 < size < np.pi:
        raise RenderOptionError(f"camera height_angle {size}: give an angle between 0 and pi "
                                "radians")
    if isinstance(cam, OrthographicCamera) and not (0 < size < np.inf and size > 1e-30):
        raise RenderOptionError(f"camera height {size}: give a positive, finite view height")


def resolve_view(scene, camera=None, projection=None, near=None, far=None) -> View:
    """The camera (``camera``, else the scene's), the projection (``projection``, else the
    camera's kind) and the near/far planes (given, else from the scene's bounds)."""
    cam = camera if camera is not None else scene_camera(scene)
    check_camera(cam)
    if projection is None:
        projection = "parallel" if isinstance(cam, OrthographicCamera) else "perspective"
    if projection not in ("perspective", "parallel"):
        raise RenderOptionError(f"projection {projection!r}: use 'perspective' or 'parallel'")
    world_from_cam = cam.world_from_camera()
    try:
        view_from_world = np.linalg.inv(world_from_cam)
    except np.linalg.LinAlgError:
        raise RenderOptionError("the camera's orientation is not a rotation; give a finite "
                                "axis and angle") from None
    rng = view_depth_range(view_from_world, scene)
    if projection == "perspective":
        auto_far = rng[1] * FAR_SLACK if rng is not None and rng[1] > 0 else EMPTY_FAR
        f = float(far) if far is not None else auto_far
        auto_near = (max(rng[0] * NEAR_SLACK, f * NEAR_FAR_MIN_RATIO) if rng is not None
                     else f * EMPTY_NEAR_RATIO)
        n = float(near) if near is not None else auto_near
        if not 0 < n < f:
            raise RenderOptionError(f"near {n} / far {f}: need 0 < near < far for perspective")
    else:
        span = (rng[1] - rng[0]) if rng is not None else 1.0
        margin = PARALLEL_MARGIN * span + 1e-6
        n = float(near) if near is not None else (rng[0] - margin if rng is not None else -1.0)
        f = float(far) if far is not None else (rng[1] + margin if rng is not None
                                                else EMPTY_FAR)
        if not n < f:
            raise RenderOptionError(f"near {n} / far {f}: need near < far")
    return View(cam, projection, n, f, world_from_cam, view_from_world)


def light_table_order(scene) -> List[int]:
    """Indices of the scene's lights that are on, in light-table order: directional, then
    point, then spot lights (each in file order)."""
    on = [i for i, li in enumerate(scene.lights) if li.on]
    return [i for k in LIGHT_KINDS for i in on if isinstance(scene.lights[i], k)]


def view_lights(scene, view: View, headlight=True):
    """(lights, scene index of each or None): the scene's lights in table order, or, when
    it has none and ``headlight`` is on, one directional light along the view."""
    order = light_table_order(scene)
    if not order and headlight:
        direction = tuple(view.world_from_camera[:3, :3] @ (0.0, 0.0, -1.0))
        return [DirectionalLight(direction=direction)], [None]
    return [scene.lights[i] for i in order], order


def count_kinds(lights):
    """(directional, point, spot) counts of ``lights``."""
    return tuple(sum(isinstance(li, k) for li in lights) for k in LIGHT_KINDS)
