"""Cameras: VRML 1.0's two kinds, aiming (look_at), framing a scene (fit) and orbits.

A camera looks down its own -Z with +Y up; ``orientation`` rotates that default camera
(axis x y z, angle in radians) and ``position`` moves it, both in world space."""
import copy
from dataclasses import dataclass

import numpy as np

from .. import math3d
from ..errors import SceneError

DEFAULT_HEIGHT_ANGLE = 0.785398     # VRML's default: 45 degrees, full vertical angle
FIT_MARGIN = 1.05                   # fit() leaves 5 % of the view free around the bounds


@dataclass
class _Camera:
    position: tuple = (0.0, 0.0, 1.0)
    orientation: tuple = (0.0, 0.0, 1.0, 0.0)   # axis x y z, angle (radians)
    focal_distance: float = 5.0

    def world_from_camera(self):
        """4x4: camera space (looking down -Z, +Y up) -> world."""
        ax = self.orientation
        return math3d.translate(self.position) @ math3d.rotate_axis_angle(ax[:3], ax[3])

    def basis(self):
        """(right, up, forward): the camera's unit axes in world space."""
        rot = self.world_from_camera()[:3, :3]
        return rot[:, 0].copy(), rot[:, 1].copy(), -rot[:, 2]

    def look_at(self, target, up=(0.0, 1.0, 0.0)):
        """A copy of this camera pointed at ``target`` (world space), keeping ``up`` up and
        the distance to ``target`` as its focal distance.  Looking along ``up`` itself, the
        camera keeps world X (or Z) to its right.  This camera is not changed."""
        pos = np.asarray(self.position, float)
        fwd = np.asarray(target, float) - pos
        if np.linalg.norm(fwd) == 0:
            raise SceneError("look_at: target equals the camera position")
        fwd /= np.linalg.norm(fwd)
        right = np.cross(fwd, np.asarray(up, float))
        if np.linalg.norm(right) < 1e-12:
            right = np.cross(fwd, (1.0, 0.0, 0.0) if abs(fwd[0]) < 0.9 else (0.0, 0.0, 1.0))
        right /= np.linalg.norm(right)
        true_up = np.cross(right, fwd)
        rot = np.column_stack([right, true_up, -fwd])
        out = copy.deepcopy(self)
        out.orientation = axis_angle_from_matrix(rot)
        out.focal_distance = float(np.linalg.norm(np.asarray(target, float) - pos))
        return out

    def fit(self, scene, aspect=1.0, margin=FIT_MARGIN):
        """A copy of this camera framing ``scene``'s bounding box from the same view
        direction, for an image of ``aspect`` = width / height: centred on the bounds and
        moved along its view axis (perspective) or given a view height (orthographic) so
        that all eight corners are inside the view with ``margin`` to spare.  The default
        aspect, 1, also fits every wider image.  For an empty scene the copy is unchanged.
        This camera is not changed."""
        out = copy.deepcopy(self)
        bounds = scene.bounds()
        if bounds is None:
            return out
        corners, center = _corners(bounds), (bounds[0] + bounds[1]) / 2
        out._apply_fit(center, corners, out._fit_value(corners, center, aspect, margin))
        return out

    def _place(self, center, fwd, distance):
        self.position = tuple(float(v) for v in np.asarray(center) - fwd * distance)
        self.focal_distance = float(distance)


@dataclass
class PerspectiveCamera(_Camera):
    height_angle: float = DEFAULT_HEIGHT_ANGLE  # full vertical angle, radians

    def fit_distance(self, corners, center, aspect, margin=FIT_MARGIN):
        """The distance from ``center`` along the view axis at which every corner is in
        the view: for a corner at (x, y, z) in the camera's axes relative to ``center``,
        |x| <= (d + z) tan(half width) and |y| <= (d + z) tan(half height)."""
        right, up, fwd = self.basis()
        rel = corners - center
        tan_v = np.tan(self.height_angle / 2) / margin
        tan_h = np.tan(self.height_angle / 2) * aspect / margin
        need = np.maximum(np.abs(rel @ right) / tan_h, np.abs(rel @ up) / tan_v) - rel @ fwd
        extent = float(np.abs(rel).max())
        return max(float(need.max()), 1e-6 * (extent + float(np.abs(center).max()) + 1e-30))

    _fit_value = fit_distance

    def _apply_fit(self, center, corners, distance):
        self._place(center, self.basis()[2], distance)


@dataclass
class OrthographicCamera(_Camera):
    height: float = 2.0                     # full view height, world units

    def fit_height(self, corners, center, aspect, margin=FIT_MARGIN):
        """The view height that holds every corner: 2 max(|y|, |x| / aspect) * margin."""
        right, up, _ = self.basis()
        rel = corners - center
        half = max(float(np.abs(rel @ up).max()), float(np.abs(rel @ right).max()) / aspect)
        return 2 * half * margin if half > 0 else self.height

    _fit_value = fit_height

    def _apply_fit(self, center, corners, height):
        self.height = height
        # parallel projection: the distance only has to put the camera outside the bounds
        self._place(center, self.basis()[2], 2 * float(np.abs(corners - center).max()) + height)


def default_camera(scene):
    """A camera on +Z looking at the bounds' centre, framing the bounding sphere."""
    b = scene.bounds()
    if b is None:
        return PerspectiveCamera(position=(0.0, 0.0, 1.0))
    center = (b[0] + b[1]) / 2
    radius = max(np.linalg.norm(b[1] - b[0]) / 2, 1e-9)
    dist = radius / np.sin(DEFAULT_HEIGHT_ANGLE / 2) * FIT_MARGIN
    return PerspectiveCamera(position=tuple(center + (0.0, 0.0, dist)),
                             height_angle=DEFAULT_HEIGHT_ANGLE, focal_distance=dist)


def scene_camera(scene):
    """The camera a render uses when none is given: the file's first, else the default."""
    return scene.cameras[0] if scene.cameras else default_camera(scene)


def world_up(scene, camera=None):
    """The world's up direction: the axis (+-X, +-Y, +-Z) nearest the up of ``camera`` (by
    default the scene's first camera) when it is within 45 degrees of one, else +Y, VRML's
    up.  Z-up worlds (many CAD and GIS exports) thus orbit and aim the way they were
    authored."""
    cam = camera if camera is not None else (scene.cameras[0] if scene.cameras else None)
    if cam is None:
        return (0.0, 1.0, 0.0)
    cam_up = cam.basis()[1]
    k = int(np.argmax(np.abs(cam_up)))
    if abs(cam_up[k]) < np.cos(np.pi / 4):
        return (0.0, 1.0, 0.0)
    axis = [0.0, 0.0, 0.0]
    axis[k] = float(np.sign(cam_up[k]))
    return tuple(axis)


#: frames an orbit may have: every camera is made before the first frame (they share the
#: largest distance any of them needs)
MAX_ORBIT_FRAMES = 36_000


def orbit(scene, frames, elevation_deg=None, camera=None, up=None, aspect=1.0,
          degrees=360.0, margin=FIT_MARGIN):
    """``frames`` cameras circling the scene's bounds centre about ``up``, a turntable.

    They start at the azimuth of ``camera`` (default: the scene's camera) and step by
    ``degrees`` / frames.  up: the axis of the orbit (default: :func:`world_up`);
    elevation_deg: the angle above the plane normal to ``up`` (default: the camera's own).  All frames share one distance (perspective) or view
    height (orthographic), the largest that any frame needs to hold the whole bounding box,
    so the model does not pulse in size as it turns."""
    if not 1 <= int(frames) <= MAX_ORBIT_FRAMES:
        raise SceneError(f"orbit: frames {frames}: give 1 to {MAX_ORBIT_FRAMES} (a frame "
                         "every 0.01 degrees)")
    base = copy.deepcopy(camera if camera is not None else scene_camera(scene))
    bounds = scene.bounds()
    if bounds is None:
        return [copy.deepcopy(base) for _ in range(int(frames))]
    center = (bounds[0] + bounds[1]) / 2
    corners = _corners(bounds)
    up = np.asarray(world_up(scene, base) if up is None else up, float)
    if np.linalg.norm(up) == 0:
        raise SceneError("orbit: the up vector is zero")
    up /= np.linalg.norm(up)
    e1 = np.cross(up, (0.0, 0.0, 1.0) if abs(up[2]) < 0.9 else (1.0, 0.0, 0.0))
    e1 = np.cross(e1, up)
    e1 /= np.linalg.norm(e1)             # +Z for up = +Y: azimuth 0 is the default camera
    e2 = np.cross(up, e1)
    back = -base.basis()[2]
    flat = back - (back @ up) * up
    azimuth0 = np.arctan2(flat @ e2, flat @ e1) if np.linalg.norm(flat) > 1e-9 else 0.0
    elevation = (np.radians(elevation_deg) if elevation_deg is not None
                 else np.arcsin(np.clip(back @ up, -1.0, 1.0)))
    cams = []
    for i in range(int(frames)):
        az = azimuth0 + np.radians(degrees) * i / int(frames)
        direction = (np.cos(elevation) * (np.cos(az) * e1 + np.sin(az) * e2)
                     + np.sin(elevation) * up)
        cam = copy.deepcopy(base)
        cam.position = tuple(center + direction)
        cams.append(cam.look_at(center, up))       # a new camera; ``cam`` is dropped
    shared = max(c._fit_value(corners, center, aspect, margin) for c in cams)
    for c in cams:
        c._apply_fit(center, corners, shared)
    return cams


def _corners(bounds):
    lo, hi = bounds
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])], float)


def axis_angle_from_matrix(r):
    angle = np.arccos(np.clip((np.trace(r) - 1) / 2, -1.0, 1.0))
    if angle < 1e-12:
        return (0.0, 0.0, 1.0, 0.0)
    if np.pi - angle < 1e-6:
        # axis from the largest diagonal of (R + I) / 2
        m = (r + np.eye(3)) / 2
        k = int(np.argmax(np.diag(m)))
        axis = m[:, k] / np.sqrt(m[k, k])
    else:
        axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
        axis /= 2 * np.sin(angle)
    return (float(axis[0]), float(axis[1]), float(axis[2]), float(angle))
