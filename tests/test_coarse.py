"""The coarse stage (hierarchical depth culling per tile): its lists against the numpy twin,
and every image it touches the same, bit for bit, as without it."""
import numpy as np
import pytest

import clraster
from clraster import layout
from clraster.pipeline import coarse
from clraster.reference import stages as twin
from clraster.scene import meshes


def layers_scene(n_layers, order="back_to_front", size=2.2, tilt=0.0, seed=0):
    """Screen-filling quads; ``order``: back_to_front, front_to_back, shuffled, or equal
    (every quad at one depth: ties go to the first submitted); ``tilt`` slants them."""
    p, n, t = meshes.quad_layers(n_layers, size=size)
    if order == "equal":
        p[:, 2] = -2.0
        p[:, :2] = np.sign(p[:, :2]) * 2.2 * 2.0
    if tilt:
        p[:, 2] += tilt * p[:, 0]
    quads = np.arange(n_layers)
    if order == "front_to_back":
        quads = quads[::-1]
    elif order == "shuffled":
        quads = np.random.default_rng(seed).permutation(n_layers)
    t = t.reshape(n_layers, 2, 3)[quads].reshape(-1, 3)
    mats = [clraster.Material(diffuse=(0.2 + 0.8 * k / n_layers, 0.5, 1.0 - 0.8 * k / n_layers))
            for k in range(n_layers)]
    s = clraster.Scene(p, n, t, materials=mats,
                       triangle_material=np.repeat(quads, 2).astype(np.int32))
    s.cameras = [clraster.PerspectiveCamera(position=(0.0, 0.0, 0.0))]
    s.lights = [clraster.PointLight(location=(0.3, 0.2, 0.5))]
    return s


def mixed_scene():
    """A sphere in front of a wall, a wall behind it, a small quad between: occluders,
    partly covered tiles and entries that must survive."""
    wall = meshes.grid_mesh(2, 2, size=6.0, z=-1.5)
    back = meshes.grid_mesh(3, 3, size=8.0, z=-3.0)
    ball = meshes.uv_sphere(12, 16, radius=0.5, center=(0.3, -0.2, -0.5))
    p, n, t, which = meshes.merge(back, wall, ball)
    mats = [clraster.Material(diffuse=c) for c in ((0.9, 0.2, 0.2), (0.2, 0.9, 0.2),
                                                     (0.2, 0.2, 0.9))]
    s = clraster.Scene(p, n, t, materials=mats, triangle_material=which.astype(np.int32))
    s.cameras = [clraster.PerspectiveCamera(position=(0.0, 0.0, 2.0))]
    return s


def frame_buffers(renderer, scene, w, h, cull, monkeypatch, **kw):
    monkeypatch.setattr(coarse, "culls", lambda *a: cull)
    st = renderer.run_stages(scene, w, h, **kw)
    assert st.lists.culled == cull
    rd = renderer.read
    n = w * h
    lists, bins = device_lists(renderer, st), device_bins(renderer, st)
    tris = rd(st.tris, layout.TRI_SETUP, st.n_setup)
    images = (rd(st.depth_key, np.float32, n), rd(st.vis_tri, np.int32, n))
    f = renderer.render(scene, w, h, **kw)
    return (st, lists, bins, tris), images + (f.color, f.depth, f.triangle_id)


def assert_same_with_and_without(renderer, scene, w, h, monkeypatch, **kw):
    """(StageBuffers, tile lists, bins, setup records) of the culled run, whose raster
    buffers and frame are checked equal to those without culling"""
    on, on_images = frame_buffers(renderer, scene, w, h, True, monkeypatch, **kw)
    off, off_images = frame_buffers(renderer, scene, w, h, False, monkeypatch, **kw)
    for a, b in zip(on_images, off_images):
        assert np.array_equal(a, b)
    assert off[1] == off[2]                       # without culling the lists are the bins
    return on


def device_lists(renderer, st):
    n_tiles = st.tiles_x * st.tiles_y
    ranges = renderer.read(st.lists.ranges, np.uint32, 2 * n_tiles).reshape(n_tiles, 2)
    tris = renderer.read(st.lists.tris, np.uint32, st.bins.n_entries)
    return [tris[a:b].tolist() for a, b in ranges]


def device_bins(renderer, st):
    n_tiles = st.tiles_x * st.tiles_y
    return twin.bins_from_device(
        renderer.read(st.bins.offsets, np.uint32, n_tiles * st.bins.n_batches + 1),
        renderer.read(st.bins.tris, np.uint32, st.bins.n_entries), n_tiles, st.bins.n_batches)


@pytest.mark.parametrize("order", ["back_to_front", "front_to_back", "shuffled", "equal"])
def test_layers_same_image_and_culled(renderer, monkeypatch, order):
    s = layers_scene(24, order)
    w, h = 100, 61                                # partial tiles on the right and bottom
    st, lists, bins, _ = assert_same_with_and_without(renderer, s, w, h, monkeypatch)
    assert min(len(b) for b in bins) >= 24
    if order == "equal":                          # ties: nothing is strictly behind
        assert lists == bins
    else:       # off the quads' diagonals, the nearest quad's triangles alone are left
        assert np.mean([len(x) <= 2 for x in lists]) > 0.6
        assert sum(map(len, lists)) < 0.4 * sum(map(len, bins))


@pytest.mark.parametrize("depth_format", ["reversed", "zw", "int24", "int16", "view_z"])
@pytest.mark.parametrize("projection", ["perspective", "parallel"])
def test_lists_match_twin(renderer, monkeypatch, depth_format, projection):
    s = layers_scene(10, "shuffled", tilt=0.3, seed=4)
    w, h = 75, 50
    st, lists, bins, tris = assert_same_with_and_without(
        renderer, s, w, h, monkeypatch, depth_format=depth_format, projection=projection)
    steps = float(st.params.uniforms[0]["depth_format"][1]) \
        if depth_format in ("int24", "int16") else 0.0
    want = twin.coarse_np(tris, bins, st.tiles_x, w, h, depth_steps=steps)
    assert lists == want
    assert sum(map(len, want)) < sum(map(len, bins))


def test_mixed_scene_same_image(renderer, monkeypatch):
    _, lists, bins, tris = assert_same_with_and_without(renderer, mixed_scene(), 128, 96,
                                                        monkeypatch)
    assert sum(map(len, lists)) < sum(map(len, bins))
    assert lists == twin.coarse_np(tris, bins, 8, 128, 96)


def test_supersampled_and_interpenetrating(renderer, monkeypatch):
    """Two slanted quads crossing each other inside tiles: neither may cull the other."""
    s = layers_scene(2, "back_to_front", tilt=1.5)
    p = s.positions.copy()
    p[4:, 2] = -2.0 - 1.5 * p[4:, 0]              # the second quad slants the other way
    s = clraster.Scene(p, s.normals, s.triangles, materials=s.materials,
                       triangle_material=s.triangle_material)
    s.cameras = [clraster.PerspectiveCamera(position=(0.0, 0.0, 0.0))]
    assert_same_with_and_without(renderer, s, 64, 48, monkeypatch)
    assert_same_with_and_without(renderer, s, 40, 30, monkeypatch, samples=4)
    f = renderer.render(s, 64, 48)
    assert len(np.unique(f.triangle_id)) >= 3     # both quads show


def test_transparent_and_cut_out_triangles_never_occlude(renderer, monkeypatch):
    """A transparent layer in front, opaque ones behind: the fragment lists and the blend
    are the same with the culled lists; the transparent layer culls nothing."""
    s = layers_scene(6, "back_to_front")
    mats = list(s.materials)
    mats[5] = clraster.Material(diffuse=(1.0, 1.0, 1.0), transparency=0.5)
    s = clraster.Scene(s.positions, s.normals, s.triangles, materials=mats,
                       triangle_material=s.triangle_material)
    s.cameras = [clraster.PerspectiveCamera(position=(0.0, 0.0, 0.0))]
    st, lists, _, _ = assert_same_with_and_without(renderer, s, 48, 40, monkeypatch)
    assert st.fragments.n_fragments == 48 * 40     # the front layer over every pixel
    assert min(len(x) for x in lists) >= 2         # the glass and the opaque layer behind it


def test_cost_model():
    assert coarse.culls(128, 128 * 64, 8160 // 8)          # big triangles, deep bins
    assert not coarse.culls(1_000_000, 1_200_000, 8160)    # a fine mesh: about a tile each
    assert not coarse.culls(0, 0, 100)
    assert not coarse.culls(10, 100, 1000)                 # shallow bins
