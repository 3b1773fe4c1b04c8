"""Each kernel alone against the numpy twin of its stage, buffer by buffer."""
from dataclasses import dataclass

import numpy as np
import pytest

import clraster
from clraster import layout
from clraster.pipeline.device_scene import host_arrays
from clraster.reference import stages as twin
from clraster.scene import meshes


@dataclass
class HostStages:
    """Every stage's device buffers of one frame read back (and the StageBuffers)."""
    st: object
    verts: np.ndarray
    tris: np.ndarray
    offsets: np.ndarray
    bin_tris: np.ndarray
    depth_key: np.ndarray
    vis: np.ndarray


def run(renderer, scene, w, h, **kw):
    st = renderer.run_stages(scene, w, h, **kw)
    rd = renderer.read
    b = st.bins
    return HostStages(st, rd(st.verts, layout.VERTEX_OUT, scene.n_vertices),
                      rd(st.tris, layout.TRI_SETUP, st.n_setup),
                      rd(b.offsets, np.uint32, st.tiles_x * st.tiles_y * b.n_batches + 1),
                      rd(b.tris, np.uint32, b.n_entries),
                      rd(st.depth_key, np.float32, w * h).reshape(h, w),
                      rd(st.vis_tri, np.int32, w * h).reshape(h, w))


def scene_with_camera(mesh, cam, **kw):
    p, n, t = mesh
    s = clraster.Scene(p, n, t, **kw)
    s.cameras = [cam]
    return s


def jittered_grid_scene(n=12, seed=3):
    mesh = meshes.grid_mesh(n, n, size=2.0, jitter=0.25, seed=seed)
    p, _, t = mesh
    assert (np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])[:, 2] > 0).all(), \
        "test input folds over itself"
    s = scene_with_camera(mesh,
                          clraster.PerspectiveCamera(position=(0.1, -0.2, 2.6)))
    return s


def test_transform_matches_twin(renderer):
    s = meshes.sphere_scene(500, center=(3.0, -1.0, 2.0))
    s.cameras = [clraster.PerspectiveCamera(position=(4, 0, 6)).look_at((3, -1, 2))]
    st = run(renderer, s, 64, 48)
    clip, view, normal = twin.transform_np(host_arrays(s), st.st.params.uniforms)
    v = st.verts
    assert np.allclose(v["clip_pos"], clip, rtol=1e-5, atol=1e-5)
    assert np.allclose(v["view_pos"], view, rtol=1e-5, atol=1e-5)
    assert np.allclose(v["view_normal"], normal, atol=1e-5)


@pytest.mark.parametrize("case", ["sphere", "room", "huge", "parallel"])
def test_setup_matches_twin(renderer, case):
    """Culling decisions, clipped triangles, snapped vertices, edges, boxes and planes."""
    kw = {}
    if case == "sphere":
        s = meshes.sphere_scene(400)
        s.cameras = [clraster.PerspectiveCamera(position=(0.3, 0.2, 3.0))]
    elif case == "parallel":
        s = meshes.sphere_scene(400)
        s.cameras = [clraster.OrthographicCamera(position=(0.0, 0.0, 3.0), height=2.5)]
    elif case == "room":
        from test_render import room_scene
        s = room_scene()
        kw = dict(near=0.05)
    else:
        pos = np.array([[-1e4, -1e4, -5.0], [1e4, -1e4, -5.0], [0.0, 1e4, -5.0],
                        [-1, -1, 1.0], [1, -1, -3.0], [0, 1, -3.0]])
        s = scene_with_camera((pos, np.tile([0, 0, 1.0], (6, 1)), np.array([[0, 1, 2], [3, 4, 5]])),
                              clraster.PerspectiveCamera(position=(0, 0, 0)))
        kw = dict(near=0.1, far=100.0)
    st = run(renderer, s, 80, 60, **kw)
    v = st.verts
    counts, ref = twin.setup_np(host_arrays(s), v["clip_pos"], v["view_pos"],
                                st.st.params.uniforms, projection=st.st.params.projection)
    got = st.tris
    assert len(got) == len(ref) == counts.sum()
    for f in ("src_tri", "flags", "edge_a", "edge_b", "bbox_px"):
        assert np.array_equal(got[f], ref[f]), f
    assert np.array_equal(got["edge_c"][:, :3], ref["edge_c"][:, :3])
    for f in ("plane_dx", "plane_dy", "plane_c", "ref_px"):
        assert np.allclose(got[f], ref[f], rtol=1e-6, atol=1e-7), f
    if case == "huge":
        assert (np.bincount(got["src_tri"]) > 1).any(), "no triangle was clipped"
    if case == "room":   # some drawn triangles cross the near plane (vertices behind it)
        behind = v["clip_pos"][:, 3] < st.st.near
        src = host_arrays(s)["tri_in"]["v"][got["src_tri"]]
        assert behind[src].any(axis=1).any(), "no drawn triangle crosses the near plane"


def test_snapping_at_rounding_boundaries(renderer):
    """Vertices placed at exact half-subpixel positions round to even, as the twin does."""
    w = h = 64
    half = 0.5 / layout.SUBPIXEL_SCALE
    xs = np.array([10.0 + half, 20.0 + 3 * half, 30.0 - half, 40.25 + half])
    pos, tris = [], []
    for k, x in enumerate(xs):
        # parallel camera with height 64 over a 64 px image: 1 world unit = 1 pixel
        px = np.array([[x, 10.0 + half * (2 * k + 1)], [x + 7.0, 12.0], [x + 1.0, 30.0 + half]])
        world = np.column_stack([px[:, 0] - 32.0, 32.0 - px[:, 1], np.zeros(3)])
        pos += list(world)
        tris.append([3 * k, 3 * k + 2, 3 * k + 1])
    s = scene_with_camera((np.array(pos), np.tile([0, 0, 1.0], (len(pos), 1)), np.array(tris)),
                          clraster.OrthographicCamera(position=(0, 0, 5), height=64.0))
    st = run(renderer, s, w, h, cull="none")
    v = st.verts
    _, ref = twin.setup_np(host_arrays(s), v["clip_pos"], v["view_pos"], st.st.params.uniforms,
                           projection="parallel")
    got = st.tris
    assert np.array_equal(got["edge_a"], ref["edge_a"])
    assert np.array_equal(got["edge_c"][:, :3], ref["edge_c"][:, :3])


def test_bin_matches_brute_force(renderer):
    s = jittered_grid_scene(10)
    big = meshes.grid_mesh(1, 1, size=40.0, z=-1.0)     # one triangle pair over all tiles
    p, n, t, _ = meshes.merge((s.positions, s.normals, s.triangles), big)
    s = scene_with_camera((p, n, t), s.cameras[0])
    w, h = 100, 70
    st = run(renderer, s, w, h)
    tx, ty = st.st.tiles_x, st.st.tiles_y
    tris = st.tris
    got = twin.bins_from_device(st.offsets, st.bin_tris, tx * ty, st.st.n_batches)
    assert got == twin.bin_np(tris, tx, ty)
    big_ids = [i for i, r in enumerate(tris) if r["src_tri"] >= s.n_triangles - 2]
    assert all(any(i in b for i in big_ids) for b in got), "a tile misses the big triangles"
    T = layout.TILE_PX
    for i, r in enumerate(tris):                 # no tile misses a pixel its triangle covers
        cov = twin.coverage_np(r, w, h)
        for yy, xx in zip(*np.nonzero(cov)):
            assert i in got[(yy // T) * tx + xx // T]


def test_bin_tile_beyond_any_fixed_capacity(renderer):
    """5000 tiny triangles in one tile: more than any fixed bin; all listed, in order."""
    rng = np.random.default_rng(0)
    n = 5000
    c = rng.uniform(-0.005, 0.005, (n, 2)) + (0.31, -0.31)   # inside tile (2, 2)
    pos = np.concatenate([np.column_stack([c, np.zeros(n)]),
                          np.column_stack([c + (0.05, 0.0), np.zeros(n)]),
                          np.column_stack([c + (0.0, 0.05), np.zeros(n)])])
    tri = np.column_stack([np.arange(n), np.arange(n) + n, np.arange(n) + 2 * n])
    s = scene_with_camera((pos, np.tile([0, 0, 1.0], (3 * n, 1)), tri),
                          clraster.PerspectiveCamera(position=(0, 0, 3)))
    st = run(renderer, s, 64, 64)
    tx, ty = st.st.tiles_x, st.st.tiles_y
    got = twin.bins_from_device(st.offsets, st.bin_tris, tx * ty, st.st.n_batches)
    assert max(len(b) for b in got) >= n
    assert st.st.n_batches > 1
    for b in got:
        assert b == sorted(b)
    assert got == twin.bin_np(st.tris, tx, ty)


def test_raster_matches_twin(renderer):
    s = jittered_grid_scene(8)
    s2 = meshes.sphere_scene(300, center=(0.2, 0.1, 0.3), radius=0.6)
    p, n, t, _ = meshes.merge((s.positions, s.normals, s.triangles),
                                  (s2.positions, s2.normals, s2.triangles))
    s = scene_with_camera((p, n, t), s.cameras[0])
    w, h = 90, 67
    st = run(renderer, s, w, h)
    depth, vis = twin.raster_np(st.tris, w, h, st.st.params.uniforms[0]["depth"][2])
    assert np.array_equal(st.vis, vis)
    assert np.array_equal(st.depth_key, depth)


@pytest.mark.parametrize("mesh", ["fan256", "jittered_grid"])
def test_watertight_each_pixel_covered_once(renderer, mesh):
    """Count coverage of every setup triangle (exact edge functions, fill rule from setup):
    inside the mesh's outline every pixel is covered exactly once; the raster agrees."""
    if mesh == "fan256":
        s = scene_with_camera(meshes.fan_mesh(256, radius=1.0),
                              clraster.PerspectiveCamera(position=(0.013, -0.007, 2.2)))
    else:
        s = jittered_grid_scene(16, seed=7)
    w, h = 120, 96
    st = run(renderer, s, w, h)
    count = np.zeros((h, w), int)
    for r in st.tris:
        count += twin.coverage_np(r, w, h)
    assert count.max() == 1, "a pixel is covered twice"
    ref = clraster.reference.render_reference(s, w, h)
    inside = ref.triangle_id >= 0
    core = inside.copy()
    for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        core &= np.roll(np.roll(inside, dy, 0), dx, 1)
    assert (count[core] == 1).all(), "a hole inside the mesh"
    assert ((st.vis >= 0) == (count == 1)).all()
