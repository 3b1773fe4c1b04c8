"""Camera overrides as plain data (CLI options, batch jobs), turned into a camera per scene.

A :class:`CameraSpec` travels with a job (it pickles small) and is resolved against the scene
once it is loaded, because "look at the centre" and "fit" need the scene's bounds."""
import copy
from dataclasses import dataclass

import numpy as np

from ..errors import RenderOptionError
from ..math3d import MAX_COORDINATE
from ..values import convert, parse_bool, parse_vector
from ..scene.cameras import OrthographicCamera, PerspectiveCamera, scene_camera, world_up


@dataclass
class CameraSpec:
    """What to change of the scene's camera.  Unset fields keep the scene's camera (its
    first one, or the default camera on +Z).

    position, look_at, up: world-space points / vector (look_at defaults to the bounds'
    centre when only the position is given; up defaults to the world's, see
    :func:`world_up`; an up alone turns the camera about its view axis to keep that
    direction up); fov_deg: a perspective camera with this full
    vertical angle; view_height: an orthographic camera this many world units high; fit:
    then frame the bounding box from the resulting view direction."""
    position: tuple = None
    look_at: tuple = None
    up: tuple = None
    fov_deg: float = None
    view_height: float = None
    fit: bool = False

    def __post_init__(self):
        for name in ("position", "look_at", "up"):
            if getattr(self, name) is not None:
                setattr(self, name, parse_vector(getattr(self, name), name.replace("_", "-")))
        for name in ("fov_deg", "view_height"):
            if getattr(self, name) is not None:
                setattr(self, name, convert(name, float, getattr(self, name)))
        self.fit = parse_bool(self.fit)
        if self.fov_deg is not None and self.view_height is not None:
            raise RenderOptionError("give either a field of view (perspective) or a view "
                                    "height (orthographic), not both")
        if self.fov_deg is not None and not 0 < self.fov_deg < 180:
            raise RenderOptionError(f"fov {self.fov_deg}: need 0 < degrees < 180")
        if self.view_height is not None and not 0 < self.view_height <= MAX_COORDINATE:
            raise RenderOptionError(f"height {self.view_height}: need a positive, finite view "
                                    f"height (at most {MAX_COORDINATE:g})")
        for name in ("position", "look_at", "up"):          # what the device's float32 holds
            v = getattr(self, name)
            if v is not None and not (np.abs(np.asarray(v, float)) <= MAX_COORDINATE).all():
                raise RenderOptionError(f"{name.replace('_', '-')} {v}: each coordinate at "
                                        f"most {MAX_COORDINATE:g} in size")
        if self.up is not None and not np.any(self.up):
            raise RenderOptionError("up 0,0,0: give a direction (e.g. 0,1,0)")

    @property
    def changes_anything(self):
        return (self.position is not None or self.look_at is not None or self.fit
                or self.fov_deg is not None or self.view_height is not None
                or self.up is not None)

    def base_camera(self, scene):
        """A copy of the scene's camera, of the kind and angle or height asked for."""
        base = scene_camera(scene)
        keep = dict(position=base.position, orientation=base.orientation,
                    focal_distance=base.focal_distance)
        if self.fov_deg is not None:
            return PerspectiveCamera(height_angle=float(np.radians(self.fov_deg)), **keep)
        if self.view_height is not None:
            return OrthographicCamera(height=float(self.view_height), **keep)
        return copy.deepcopy(base)

    def resolve(self, scene, aspect=1.0):
        """The camera to render ``scene`` with (None: the scene's own, unchanged)."""
        if not self.changes_anything:
            return None
        cam = self.base_camera(scene)
        if self.position is not None:
            cam.position = self.position
        target = self.look_at
        if target is None and self.position is not None:
            target = tuple(scene.origin)
        if target is None and self.up is not None:       # only a new up: keep the direction
            target = tuple(np.asarray(cam.position) + cam.basis()[2] * cam.focal_distance)
        if target is not None:
            cam = cam.look_at(target, self.up if self.up is not None else world_up(scene))
        if self.fit:
            cam = cam.fit(scene, aspect)
        return cam
