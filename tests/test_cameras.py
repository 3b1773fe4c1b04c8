"""Cameras: look_at, fit (every bounding-box corner in view, tight), orbits, CameraSpec."""
import numpy as np
import pytest

import clraster
from clraster.scene import meshes
from clraster.scene.cameras import _corners, orbit, world_up
from clraster.values import parse_vector
from clraster.frames.camera_spec import CameraSpec


def _ndc(cam, points, aspect):
    """Corner positions in normalised view coordinates: |x|, |y| <= 1 is inside."""
    view = np.linalg.inv(cam.world_from_camera())
    q = points @ view[:3, :3].T + view[:3, 3]
    if isinstance(cam, clraster.OrthographicCamera):
        return np.column_stack([q[:, 0] / (cam.height / 2 * aspect), q[:, 1] / (cam.height / 2)])
    t = np.tan(cam.height_angle / 2)
    return np.column_stack([q[:, 0] / (-q[:, 2] * t * aspect), q[:, 1] / (-q[:, 2] * t)])


def _box_scene(lo, hi):
    s = meshes.sphere_scene(200)
    s.positions = lo + (s.positions + 1) / 2 * (np.asarray(hi) - lo)
    s.__dict__.pop("_bounds_cache", None)
    return s


@pytest.mark.parametrize("kind", ["perspective", "orthographic"])
@pytest.mark.parametrize("aspect", [0.5, 1.0, 16 / 9])
@pytest.mark.parametrize("direction", [(0, 0, -1), (1, -2, -0.5), (0, -1, 0)])
def test_fit_holds_every_corner_tightly(kind, aspect, direction):
    scene = _box_scene(np.array([-3.0, 10.0, 5.0]), np.array([1.0, 10.5, 9.0]))
    cam = (clraster.PerspectiveCamera(position=(0, 0, 0)) if kind == "perspective"
           else clraster.OrthographicCamera(position=(0, 0, 0)))
    cam = cam.look_at(direction, up=(0, 1, 0))
    before = cam.basis()[2]
    cam = cam.fit(scene, aspect)
    np.testing.assert_allclose(cam.basis()[2], before, atol=1e-12)   # same direction
    ndc = np.abs(_ndc(cam, _corners(scene.bounds()), aspect))
    assert ndc.max() <= 1 / 1.05 + 1e-9                 # inside, with the margin
    assert ndc.max() >= 1 / 1.05 - 1e-6                 # and touching it: tight
    # the camera looks at the centre of the bounds
    center = (scene.bounds()[0] + scene.bounds()[1]) / 2
    to_center = center - np.asarray(cam.position)
    np.testing.assert_allclose(to_center / np.linalg.norm(to_center), before, atol=1e-9)


def test_fit_empty_scene_keeps_camera():
    empty = clraster.Scene(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3), int))
    cam = clraster.PerspectiveCamera(position=(1, 2, 3))
    assert cam.fit(empty).position == (1, 2, 3)


def test_fit_renders_the_whole_object(renderer):
    scene = meshes.sphere_scene(2000)
    cam = clraster.PerspectiveCamera(position=(0.3, 40, 0.2)).look_at((0, 0, 0))
    frame = renderer.render(scene, 160, 120, camera=cam.fit(scene, 160 / 120))
    hit = frame.triangle_id >= 0
    rows, cols = np.nonzero(hit)
    # the sphere is in view and large (its box, a bit bigger in perspective, fits)
    assert rows.min() > 0 and rows.max() < 119 and cols.min() > 0 and cols.max() < 159
    assert rows.max() - rows.min() > 0.5 * 120


@pytest.mark.parametrize("elevation", [None, 0.0, 35.0, 90.0, -60.0])
def test_orbit_shares_one_distance_and_keeps_the_box_in_view(elevation):
    scene = _box_scene(np.array([-1.0, -0.2, -3.0]), np.array([2.0, 0.2, 3.0]))
    cams = orbit(scene, 24, elevation, aspect=4 / 3)
    center = (scene.bounds()[0] + scene.bounds()[1]) / 2
    dists = [np.linalg.norm(np.asarray(c.position) - center) for c in cams]
    np.testing.assert_allclose(dists, dists[0], rtol=1e-9)
    worst = max(np.abs(_ndc(c, _corners(scene.bounds()), 4 / 3)).max() for c in cams)
    assert worst <= 1 / 1.05 + 1e-9 and worst >= 1 / 1.05 - 1e-6
    up = np.array([0.0, 1.0, 0.0])
    for c in cams:
        back = (np.asarray(c.position) - center) / np.linalg.norm(np.asarray(c.position) - center)
        expect = 0.0 if elevation is None else np.radians(elevation)   # default camera: +Z
        assert np.arcsin(np.clip(back @ up, -1, 1)) == pytest.approx(expect, abs=1e-9)
    # evenly spaced azimuths, starting on the default camera's side (+Z)
    if elevation is not None and abs(elevation) < 90:
        az = [np.arctan2(c.position[0] - center[0], c.position[2] - center[2]) for c in cams]
        steps = np.diff(np.unwrap(az))
        np.testing.assert_allclose(steps, 2 * np.pi / 24, atol=1e-9)
        assert az[0] == pytest.approx(0.0, abs=1e-9)


def test_orbit_of_orthographic_camera_shares_height():
    scene = _box_scene(np.array([-1.0, -1, -4]), np.array([1.0, 1, 4]))
    cams = orbit(scene, 8, 10, camera=clraster.OrthographicCamera(), aspect=1.0)
    assert len({round(c.height, 12) for c in cams}) == 1
    assert all(isinstance(c, clraster.OrthographicCamera) for c in cams)


def test_camera_spec_resolves_against_the_scene():
    scene = _box_scene(np.array([1.0, 1, 1]), np.array([3.0, 3, 3]))
    assert CameraSpec().resolve(scene) is None          # nothing asked: the scene's camera
    cam = CameraSpec(position="10,2,2").resolve(scene)  # look at the centre by default
    np.testing.assert_allclose(cam.basis()[2], (-1, 0, 0), atol=1e-12)
    cam = CameraSpec(position=(2, 2, 10), look_at=(2, 2, 0), fov_deg=30).resolve(scene)
    assert cam.height_angle == pytest.approx(np.radians(30))
    cam = CameraSpec(view_height=7.5).resolve(scene)
    assert isinstance(cam, clraster.OrthographicCamera) and cam.height == 7.5
    rolled = CameraSpec(up=(1, 0, 0)).resolve(scene)     # only up: same direction, rolled
    base = clraster.scene.cameras.scene_camera(scene)
    np.testing.assert_allclose(rolled.basis()[2], base.basis()[2], atol=1e-12)
    np.testing.assert_allclose(rolled.basis()[1], (1, 0, 0), atol=1e-12)
    with pytest.raises(clraster.RenderOptionError):
        CameraSpec(fov_deg=30, view_height=2)
    with pytest.raises(clraster.RenderOptionError):
        CameraSpec(fov_deg=180)
    with pytest.raises(clraster.RenderOptionError):
        parse_vector("1,2", "look-at")
    with pytest.raises(clraster.RenderOptionError):
        parse_vector("1,nan,2")


def test_world_up_follows_the_world_camera():
    scene = _box_scene(np.array([-5.0, -5, 0]), np.array([5.0, 5, 2]))
    assert world_up(scene) == (0.0, 1.0, 0.0)                 # no camera: VRML's +Y
    scene.cameras = [clraster.PerspectiveCamera(position=(0, -20, 6)).look_at((0, 0, 1),
                                                                            up=(0, 0, 1))]
    assert world_up(scene) == (0.0, 0.0, 1.0)                 # a Z-up world
    center = (scene.bounds()[0] + scene.bounds()[1]) / 2
    for c in orbit(scene, 8, 30):
        back = np.asarray(c.position) - center
        assert np.degrees(np.arcsin(back[2] / np.linalg.norm(back))) == pytest.approx(30)
        assert c.basis()[1][2] > 0.8                          # the image keeps Z up
    # a camera override aims with the world's up too
    cam = CameraSpec(position=(30, 0, 1)).resolve(scene)
    np.testing.assert_allclose(cam.basis()[1], (0, 0, 1), atol=1e-12)
