"""Numerical stability on hard cases, each against the float64 reference."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import clraster
from clraster.reference import render_reference
from clraster.reference import stages as twin
from clraster.scene import meshes
from clraster.scene.vrml import loads
from conftest import compare_to_reference

W, H = 96, 72


def scene(pos, tris, mats=None, tri_mat=None, normals=None, cam=None, lights=None):
    pos = np.asarray(pos, float)
    s = clraster.Scene(pos, normals if normals is not None else np.tile([0, 0, 1.0], (len(pos), 1)),
                       np.asarray(tris), triangle_material=tri_mat,
                       materials=mats or [clraster.Material()])
    s.cameras = [cam or clraster.PerspectiveCamera(position=(0, 0, 4))]
    s.lights = lights or []
    return s


def test_depth_precision_near_planes(renderer):
    """Two large planes 1e-3 apart at distance 100, near 1e-3, far 1e5, farther submitted
    first: reversed float depth shows only the nearer one."""
    quad = lambda z: [(-60, -60, z), (60, -60, z), (60, 60, z), (-60, 60, z)]
    pos = quad(-100.001) + quad(-100.0)
    tris = [(0, 1, 2), (0, 2, 3), (4, 5, 6), (4, 6, 7)]
    mats = [clraster.Material(diffuse=(1, 0, 0)), clraster.Material(diffuse=(0, 0, 1))]
    s = scene(pos, tris, mats, [0, 0, 1, 1], cam=clraster.PerspectiveCamera(position=(0, 0, 0)))
    f = renderer.render(s, W, H, near=1e-3, far=1e5)
    assert (f.triangle_id >= 2).all(), "the farther plane shows through"


@pytest.mark.slow
def test_floor_to_the_horizon(renderer):
    p, n, t = meshes.grid_mesh(40, 40, size=4000.0)
    p = p[:, [0, 2, 1]] * (1, 1, -1)          # rotated onto the XZ plane, facing +Y
    mats = [clraster.Material(diffuse=(0.2, 0.8, 0.3))]
    s = scene(p, t, mats, normals=np.tile([0, 1.0, 0], (len(p), 1)),
              cam=clraster.PerspectiveCamera(position=(0, 0.5, 0)).look_at((0, 0.45, -10)),
              lights=[clraster.PointLight(location=(0, 2, -3))])
    f, ref = renderer.render(s, W, H), render_reference(s, W, H)
    compare_to_reference("horizon", f, ref, max_cov_frac=6e-3)


def test_subpixel_triangles_cover_only_centres(renderer):
    rng = np.random.default_rng(5)
    pos, tris = [], []
    for k in range(300):          # triangles ~0.3 px across, some around a pixel centre
        c = rng.uniform(-1.5, 1.5, 2)
        d = rng.uniform(-0.02, 0.02, (3, 2))
        base = len(pos)
        pos += [(c[0] + d[i, 0], c[1] + d[i, 1], 0.0) for i in range(3)]
        tris.append((base, base + 1, base + 2))
    s = scene(pos, tris)
    st_ = renderer.run_stages(s, W, H, cull="none")
    setup = renderer.read(st_.tris, clraster.layout.TRI_SETUP, st_.n_setup)
    count = np.zeros((H, W), int)
    for r in setup:
        count += twin.coverage_np(r, W, H)
    vis = renderer.read(st_.vis_tri, np.int32, W * H).reshape(H, W)
    assert ((vis >= 0) == (count > 0)).all()
    ref = render_reference(s, W, H, cull="none")
    assert ((ref.triangle_id >= 0) != (vis >= 0)).mean() < 3e-3


def test_vertices_on_pixel_centres_and_edges(renderer):
    """An orthographic grid whose vertices sit exactly on pixel centres and pixel edges:
    every pixel covered exactly once (fill-rule ties)."""
    w = h = 32
    for offset in (0.5, 0.0):          # vertex on a centre, then on a pixel edge
        xs = np.arange(0, 33, 4) + offset - 16.0
        gx, gy = np.meshgrid(xs, xs)
        pos = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
        n = len(xs)
        i = np.arange(n * n).reshape(n, n)
        a, b, c, d = i[:-1, :-1], i[:-1, 1:], i[1:, :-1], i[1:, 1:]
        tris = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3),
                               np.stack([a, d, c], -1).reshape(-1, 3)])
        s = scene(pos, tris, cam=clraster.OrthographicCamera(position=(0, 0, 5), height=32.0))
        st_ = renderer.run_stages(s, w, h)
        setup = renderer.read(st_.tris, clraster.layout.TRI_SETUP, st_.n_setup)
        count = np.zeros((h, w), int)
        for r in setup:
            count += twin.coverage_np(r, w, h)
        inner = count[1:-1, 1:-1]
        assert inner.min() == 1 and inner.max() == 1, f"offset {offset}"


def test_long_thin_nearly_edge_on(renderer):
    pos = [(-3, -0.001, 0), (3, 0.001, -0.2), (3, -0.001, 0.05), (-3, -1, 0), (3, -1, 0), (0, 1, -1)]
    s = scene(pos, [(0, 1, 2), (3, 4, 5)],
              cam=clraster.PerspectiveCamera(position=(0, 0.02, 3)),
              lights=[clraster.DirectionalLight(direction=(0, 0, -1))])
    f, ref = renderer.render(s, W, H, cull="none"), render_reference(s, W, H, cull="none")
    assert np.isfinite(f.depth[f.triangle_id >= 0]).all()
    compare_to_reference("edge_on", f, ref, max_cov_frac=5e-3)


@pytest.mark.parametrize("shininess", [0.0, 1.0])
def test_shininess_extremes(renderer, shininess):
    s = meshes.sphere_scene(800, material=clraster.Material(
        diffuse=(0.5, 0.3, 0.2), specular=(0.8, 0.8, 0.8), shininess=shininess))
    s.cameras = [clraster.PerspectiveCamera(position=(0, 0, 3))]
    s.lights = [clraster.DirectionalLight(direction=(-0.2, -0.3, -1))]
    for shading in ("gouraud", "phong"):
        f, ref = renderer.render(s, W, H, shading=shading), render_reference(s, W, H, shading=shading)
        compare_to_reference(f"shininess_{shininess}_{shading}", f, ref)


def test_point_light_on_the_surface(renderer):
    pos = [(-2, -2, 0), (2, -2, 0), (2, 2, 0), (-2, 2, 0)]
    s = scene(pos, [(0, 1, 2), (0, 2, 3)], mats=[clraster.Material(specular=(1, 1, 1))],
              lights=[clraster.PointLight(location=(0.0, 0.0, 0.0)),
                      clraster.PointLight(location=(2.0, 2.0, 0.0))])
    for shading in ("flat", "gouraud", "phong"):
        f, ref = renderer.render(s, W, H, shading=shading), render_reference(s, W, H, shading=shading)
        assert f.color.max() <= 255 and np.isfinite(f.depth[f.triangle_id >= 0]).all()
        compare_to_reference(f"light_on_surface_{shading}", f, ref)


def test_zero_and_non_unit_normals_in_file(renderer):
    s = loads("#VRML V1.0 ascii\nPerspectiveCamera { position 0 0 4 }\n"
              "DirectionalLight { direction 0 0 -1 }\n"
              "Normal { vector [0 0 0, 0 0 7, 0.1 0 3, 0 0 -2] }\n"
              "NormalBinding { value PER_VERTEX }\n"
              "Coordinate3 { point [-2 -2 0, 2 -2 0, 2 2 0, -2 2 0] }\n"
              "IndexedFaceSet { coordIndex [0 1 2 3 -1] }", "n.wrl")
    for shading in ("gouraud", "phong"):
        f, ref = renderer.render(s, W, H, shading=shading), render_reference(s, W, H, shading=shading)
        compare_to_reference(f"odd_normals_{shading}", f, ref)


def test_colours_outside_unit_range(renderer):
    mats = [clraster.Material(diffuse=(3.0, -1.0, 0.5), ambient=(-2, 5, 0), emissive=(0.1, 2, -1),
                              specular=(4, 4, 4), shininess=0.3)]
    s = meshes.sphere_scene(800, material=mats[0])
    s.cameras = [clraster.PerspectiveCamera(position=(0, 0, 3))]
    s.lights = [clraster.PointLight(location=(1, 1, 2), color=(2, 2, -1))]
    for shading in ("flat", "gouraud", "phong"):
        f, ref = renderer.render(s, W, H, shading=shading), render_reference(s, W, H, shading=shading)
        compare_to_reference(f"out_of_range_{shading}", f, ref)


@pytest.mark.parametrize("offset", [1e5, 1e7])
def test_translated_world_same_image(renderer, offset):
    s = meshes.sphere_scene(1500, material=clraster.Material(specular=(0.5, 0.5, 0.5)))
    s.cameras = [clraster.PerspectiveCamera(position=(0.3, 0.4, 3)).look_at((0, 0, 0))]
    s.lights = [clraster.PointLight(location=(1, 2, 2))]
    a = renderer.render(s, W, H)
    b = renderer.render(s.translated((offset, offset, -offset)), W, H)
    same = (a.triangle_id == b.triangle_id) & (a.triangle_id >= 0)
    assert ((a.triangle_id >= 0) != (b.triangle_id >= 0)).mean() < 3e-3
    err = np.abs(a.color.astype(int) - b.color.astype(int)).max(axis=2)[same]
    assert err.max() <= 2, f"translated by {offset}: {err.max()} levels"


# -- property-based -----------------------------------------------------------------------
coords = st.floats(-3, 3, allow_nan=False, allow_infinity=False, width=32)


@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.lists(st.tuples(*[st.tuples(coords, coords, st.floats(-4, 1, width=32))] * 3),
                min_size=1, max_size=12))
def test_random_triangles_no_nan_and_match_reference(renderer, tris):
    pos = np.array([v for t in tris for v in t], float)
    idx = np.arange(len(pos)).reshape(-1, 3)
    s = scene(pos, idx, lights=[clraster.PointLight(location=(0, 0, 2))])
    f = renderer.render(s, 48, 36, cull="none", near=0.05, far=50)
    hit = f.triangle_id >= 0
    assert np.isfinite(f.depth[hit]).all() and np.isinf(f.depth[~hit]).all()
    ref = render_reference(s, 48, 36, cull="none", near=0.05, far=50)
    same = (f.triangle_id == ref.triangle_id) & hit
    # pixels hitting the same triangle agree, away from edges where the two may differ
    interior = same.copy()
    interior[1:] &= same[:-1]; interior[:-1] &= same[1:]
    interior[:, 1:] &= same[:, :-1]; interior[:, :-1] &= same[:, 1:]
    err = np.abs(f.color.astype(int) - ref.color.astype(int)).max(axis=2)
    assert (err[interior] <= 8).all()


@settings(max_examples=15, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.integers(0, 10_000), st.integers(3, 12))
def test_random_closed_mesh_no_holes_no_double_cover(renderer, seed, n):
    rng = np.random.default_rng(seed)
    pos, _, tri = meshes.uv_sphere(n, n + 2)
    pos = pos * rng.uniform(0.6, 1.4, 3) + rng.uniform(-0.3, 0.3, 3)
    s = scene(pos, tri, cam=clraster.PerspectiveCamera(position=tuple(rng.uniform(-0.5, 0.5, 2)) + (4.0,)))
    s.triangle_cull = np.ones(len(tri), bool)
    st_ = renderer.run_stages(s, 64, 48)
    setup = renderer.read(st_.tris, clraster.layout.TRI_SETUP, st_.n_setup)
    count = np.zeros((48, 64), int)
    for r in setup:
        count += twin.coverage_np(r, 64, 48)
    assert count.max() <= 1, "front faces of a convex closed mesh overlap"
    ref = render_reference(s, 64, 48)
    inside = ref.triangle_id >= 0
    core = inside.copy()
    for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        core &= np.roll(np.roll(inside, dy, 0), dx, 1)
    assert (count[core] == 1).all(), "a hole in a closed mesh"
