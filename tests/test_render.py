"""End-to-end images against the independent float64 ray caster, and the hard cases."""
import numpy as np
import pytest

import clraster
from clraster.reference import render_reference
from clraster.scene import meshes
from conftest import SCENES, compare_to_reference

W, H = 96, 72


def render_both(renderer, scene, w=W, h=H, **kw):
    return renderer.render(scene, w, h, **kw), render_reference(scene, w, h, **kw)


def lit_sphere(n=600, center=(0.0, 0.0, 0.0), lights=None, **kw):
    s = meshes.sphere_scene(n, center=center, **kw)
    c = np.asarray(center, float)
    s.cameras = [clraster.PerspectiveCamera(position=tuple(c + (0.5, 0.8, 3.2))).look_at(c)]
    s.lights = lights if lights is not None else [
        clraster.DirectionalLight(direction=(-0.3, -0.5, -1.0)),
        clraster.PointLight(location=tuple(c + (1.5, 1.5, 1.5)), color=(0.4, 0.4, 0.6))]
    return s


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_sphere_matches_reference(renderer, shading):
    s = lit_sphere()
    f, ref = render_both(renderer, s, shading=shading)
    compare_to_reference(f"sphere_{shading}", f, ref)
    both = (f.triangle_id >= 0) & (ref.triangle_id >= 0)
    assert np.allclose(f.depth[both], ref.depth[both], rtol=1e-3)
    assert np.isinf(f.depth[f.triangle_id < 0]).all()


@pytest.mark.parametrize("path", sorted(SCENES.glob("*.wrl")), ids=lambda p: p.name)
@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_shipped_scenes_match_reference(renderer, path, shading):
    s = clraster.load(path)
    f, ref = render_both(renderer, s, shading=shading)
    assert (f.triangle_id >= 0).any(), "nothing drawn"
    compare_to_reference(f"{path.stem}_{shading}", f, ref)


@pytest.mark.parametrize("projection", ["perspective", "parallel"])
def test_projection_override(renderer, projection):
    s = lit_sphere()
    f, ref = render_both(renderer, s, projection=projection)
    compare_to_reference(f"proj_{projection}", f, ref)


def room_scene():
    """A box room [-2, 2]^3, walls facing inwards, camera standing inside: the side walls
    cross the camera plane."""
    walls = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            g, _, t = meshes.grid_mesh(4, 4, size=4.0)
            u_ax, v_ax = [k for k in range(3) if k != axis]
            p = np.zeros_like(g)
            p[:, u_ax], p[:, v_ax], p[:, axis] = g[:, 0], g[:, 1], 2.0 * sign
            inward = np.zeros(3)
            inward[axis] = -sign
            e_u, e_v = np.eye(3)[u_ax], np.eye(3)[v_ax]
            if np.dot(np.cross(e_u, e_v), inward) < 0:
                t = t[:, [0, 2, 1]]
            walls.append((p, np.tile(inward, (len(p), 1)), t))
    pos, nrm, tri, which = meshes.merge(*walls)
    mats = [clraster.Material(diffuse=c) for c in
            [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (0, 1, 1), (1, 0, 1)]]
    s = clraster.Scene(pos, nrm, tri, triangle_material=which, materials=mats)
    s.cameras = [clraster.PerspectiveCamera(position=(1.8, 0.2, 0.5), height_angle=1.3)
                 .look_at((1.5, 0.0, -2.0))]
    s.lights = [clraster.PointLight(location=(0.0, 1.0, 0.0))]
    return s


@pytest.mark.parametrize("shading", ["flat", "phong"])
def test_camera_inside_room(renderer, shading):
    s = room_scene()
    f, ref = render_both(renderer, s, shading=shading, near=0.05)
    assert (f.triangle_id >= 0).all(), "a room seen from inside has no empty pixel"
    assert np.isfinite(f.depth).all()
    compare_to_reference(f"room_{shading}", f, ref)


def test_huge_triangles_off_screen(renderer):
    """Vertices 1e4 units off screen, close to the camera: guard-band clipping keeps the
    fixed-point edge functions in range."""
    pos = np.array([[-1e4, -1e4, -5.0], [1e4, -1e4, -5.0], [0.0, 1e4, -5.0],
                    [-3e4, -2e4, -8.0], [2e4, -1e4, -2.0], [1e4, 4e4, -9.0]])
    tri = np.array([[0, 1, 2], [3, 4, 5]])
    s = clraster.Scene(pos, np.tile([0, 0, 1.0], (6, 1)), tri, triangle_material=[0, 1],
                       materials=[clraster.Material(diffuse=(1, 0.5, 0)),
                                  clraster.Material(diffuse=(0, 0.5, 1))])
    s.cameras = [clraster.PerspectiveCamera(position=(0, 0, 0))]
    f, ref = render_both(renderer, s, near=0.1, far=100.0, cull="none")
    assert (f.triangle_id >= 0).all()
    compare_to_reference("huge", f, ref)


def test_degenerate_triangles_make_no_nan(renderer):
    """Needles of aspect 1e-4, collinear and repeated-vertex triangles: dropped or drawn,
    never NaN, never a crash; the rest of the image is right."""
    rng = np.random.default_rng(1)
    pos = [[-1, -1, 0], [1, -1, 0], [0, 1, 0]]          # a normal triangle
    tris = [[0, 1, 2]]
    for _ in range(20):
        a = rng.uniform(-1, 1, 3)
        d = rng.uniform(-1, 1, 3)
        base = len(pos)
        pos += [a, a + d, a + d * 0.5 + np.cross(d, [0, 0, 1]) * 1e-4]   # needle
        pos += [a, a + d, a + 2 * d]                                       # collinear
        tris += [[base, base + 1, base + 2], [base + 3, base + 4, base + 5],
                 [base, base, base + 1]]                                   # repeated vertex
    pos = np.array(pos, float)
    s = clraster.Scene(pos, np.tile([0, 0, 1.0], (len(pos), 1)), np.array(tris))
    s.cameras = [clraster.PerspectiveCamera(position=(0, 0, 4))]
    for shading in ("flat", "gouraud", "phong"):
        f, ref = render_both(renderer, s, shading=shading, cull="none")
        assert np.isfinite(f.depth[f.triangle_id >= 0]).all()
        assert (f.triangle_id[ref.triangle_id == 0] >= 0).mean() > 0.99
        compare_to_reference(f"degenerate_{shading}", f, ref, max_cov_frac=5e-3)


@pytest.mark.parametrize("offset", [1e5])
def test_sphere_far_from_origin(renderer, offset):
    base = lit_sphere()
    far = base.translated((offset, -offset, offset))
    f0 = renderer.render(base, W, H)
    f1 = renderer.render(far, W, H)
    ref = render_reference(far, W, H)
    err = np.abs(f1.color.astype(int) - ref.color.astype(int)).max()
    assert (f0.triangle_id != f1.triangle_id).mean() < 3e-3
    compare_to_reference("far_1e5", f1, ref)
    same = (f1.triangle_id >= 0) & (ref.triangle_id >= 0)
    both_err = np.abs(f1.color.astype(int) - ref.color.astype(int)).max(axis=2)[same]
    assert both_err.max() <= 16, f"error {err} levels at 1e5 from the origin"


def test_first_submitted_wins_equal_depth(renderer):
    s0 = meshes.sphere_scene(800)
    n_t = s0.n_triangles
    tri = np.concatenate([s0.triangles, s0.triangles])
    mats = [clraster.Material(diffuse=(1, 0, 0)), clraster.Material(diffuse=(0, 0, 1))]
    s = clraster.Scene(s0.positions, s0.normals, tri,
                       triangle_material=np.repeat([0, 1], n_t), materials=mats)
    s.cameras = [clraster.PerspectiveCamera(position=(0, 0, 3.5))]
    first_only = clraster.Scene(s0.positions, s0.normals, s0.triangles, materials=mats[:1],
                                cameras=s.cameras)
    for shading in ("flat", "phong"):
        f = renderer.render(s, W, H, shading=shading)
        hit = f.triangle_id >= 0
        assert hit.any()
        assert (f.triangle_id[hit] < n_t).all(), "the second copy won somewhere"
        assert np.array_equal(f.color, renderer.render(first_only, W, H, shading=shading).color)


def test_eight_coloured_point_lights(renderer):
    lights = [clraster.PointLight(location=(2 * np.cos(a), 1.5 * np.sin(2 * a), 2 * np.sin(a)),
                                  color=tuple(np.abs([np.cos(a), np.sin(a), np.cos(2 * a)])),
                                  intensity=0.6)
              for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)]
    s = lit_sphere(lights=lights)
    for shading in ("gouraud", "phong"):
        f, ref = render_both(renderer, s, shading=shading)
        assert f.stats["variant"].num_point_lights == 8
        compare_to_reference(f"eight_lights_{shading}", f, ref)


def test_perspective_floor_near_point_light(renderer):
    """A floor under a nearby point light seen at an angle: attributes must be interpolated
    perspective-correctly (affine interpolation would move the highlight)."""
    p, n, t = meshes.grid_mesh(2, 2, size=20.0)
    p = p[:, [0, 2, 1]] * (1, 1, -1)          # rotated onto the XZ plane, facing +Y
    n = np.tile([0, 1.0, 0], (len(p), 1))
    mat = clraster.Material(diffuse=(0.7, 0.7, 0.7), specular=(1, 1, 1), shininess=0.1)
    s = clraster.Scene(p, n, t, materials=[mat])
    s.cameras = [clraster.PerspectiveCamera(position=(0, 1.0, 4.0)).look_at((0, 0, -2.0))]
    s.lights = [clraster.PointLight(location=(0.5, 0.4, 0.0))]
    for shading in ("gouraud", "phong"):
        f, ref = render_both(renderer, s, 128, 96, shading=shading)
        compare_to_reference(f"floor_{shading}", f, ref)


def test_repeated_renders_bit_identical(renderer):
    s = lit_sphere(3000)
    a = renderer.render(s, 200, 150)
    b = renderer.render(s, 200, 150)
    assert np.array_equal(a.color, b.color)
    assert np.array_equal(a.depth, b.depth)
    assert np.array_equal(a.triangle_id, b.triangle_id)


def test_render_reuses_buffers_and_programs(renderer):
    s = lit_sphere(500)
    renderer.render(s, 64, 48)
    builds = renderer.programs.builds
    ds = renderer.device_scene(s)
    for _ in range(3):
        renderer.render(s, 64, 48)
    assert renderer.programs.builds == builds
    assert renderer.device_scene(s) is ds


def test_headlight_and_default_camera(renderer):
    s = meshes.sphere_scene(400)
    f = renderer.render(s, 64, 48)
    assert (f.triangle_id >= 0).mean() > 0.1
    assert f.color[24, 32].max() > 100           # lit from the viewer


def test_bad_options_raise_typed_errors(renderer):
    s = meshes.sphere_scene(100)
    with pytest.raises(clraster.RenderOptionError):
        renderer.render(s, 64, 48, shading="toon")
    with pytest.raises(clraster.RenderOptionError):
        renderer.render(s, 0, 48)
    with pytest.raises(clraster.RenderOptionError):
        renderer.render(s, 64, 48, near=5, far=1)
    with pytest.raises(clraster.DeviceError):
        clraster.Renderer("no-such-device-name")


def test_empty_scene_renders_black(renderer):
    s = clraster.Scene(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3), np.int32))
    f = renderer.render(s, 40, 30)
    assert (f.color == 0).all() and (f.triangle_id == -1).all() and np.isinf(f.depth).all()
