"""The two raster kernels (a work-item per tile row, a work-item per tile) give the same
depth keys and triangles, and the cost model picks the one that suits the bins."""
import numpy as np
import pytest

import clraster
from clraster.errors import RenderOptionError
from clraster.pipeline import raster
from clraster.reference import stages as twin
from clraster.scene import meshes
from clraster import layout


def fine_mesh_scene():
    s = meshes.sphere_scene(6000, radius=0.9)
    s.cameras = [clraster.PerspectiveCamera(position=(0.2, 0.1, 2.6))]
    return s


def big_triangles_scene():
    p, n, t = meshes.quad_layers(6)
    p[:, 2] += 0.2 * p[:, 0]                      # slanted, so keys vary along rows
    s = clraster.Scene(p, n, t)
    s.cameras = [clraster.PerspectiveCamera(position=(0.0, 0.0, 0.0))]
    return s


def lines_points_scene():
    s = fine_mesh_scene()
    lines = np.array([[0, 40], [40, 800], [800, 1500]], np.int32)
    return clraster.Scene(s.positions, s.normals, s.triangles, lines=lines,
                          points=np.array([5, 60, 700], np.int32), cameras=s.cameras)


def both_modes(renderer, scene, w, h, **kw):
    st = renderer.run_stages(scene, w, h, **kw)
    out = {}
    for mode in ("rows", "tiles"):
        depth_key, vis = renderer.raster.run(
            renderer.queue, st.variant, st.tris, st.n_setup, st.bins, st.lists, st.tiles_x,
            st.tiles_y, w, h, st.uniforms, st.scene_buffers, mode=mode)
        out[mode] = (renderer.read(depth_key, np.float32, w * h),
                     renderer.read(vis, np.int32, w * h))
    return st, out


@pytest.mark.parametrize("make", [fine_mesh_scene, big_triangles_scene, lines_points_scene])
@pytest.mark.parametrize("size", [(96, 64), (77, 50)])
def test_modes_agree_with_each_other_and_the_twin(renderer, make, size):
    w, h = size
    st, out = both_modes(renderer, make(), w, h)
    for a, b in zip(out["rows"], out["tiles"]):
        assert np.array_equal(a, b)
    assert (out["tiles"][1] >= 0).mean() > 0.3
    tris = renderer.read(st.tris, layout.TRI_SETUP, st.n_setup)
    depth, vis = twin.raster_np(tris, w, h, st.params.uniforms[0]["depth"][2])
    assert np.array_equal(out["tiles"][1].reshape(h, w), vis)
    assert np.array_equal(out["tiles"][0].reshape(h, w), depth)


@pytest.mark.parametrize("kw", [dict(depth_format="int16"), dict(samples=4),
                                dict(projection="parallel")])
def test_modes_agree_under_options(renderer, kw):
    for make in (fine_mesh_scene, big_triangles_scene):
        _, out = both_modes(renderer, make(), 64, 48, **kw)
        for a, b in zip(out["rows"], out["tiles"]):
            assert np.array_equal(a, b)


def test_modes_agree_on_transparent_and_cut_out_triangles(renderer):
    s = fine_mesh_scene()
    mats = [clraster.Material(diffuse=(0.8, 0.3, 0.2)),
            clraster.Material(diffuse=(0.2, 0.3, 0.8), transparency=0.5)]
    which = (np.arange(s.n_triangles) % 3 == 0).astype(np.int32)
    s = clraster.Scene(s.positions, s.normals, s.triangles, materials=mats,
                       triangle_material=which, cameras=s.cameras)
    _, out = both_modes(renderer, s, 80, 60)
    for a, b in zip(out["rows"], out["tiles"]):
        assert np.array_equal(a, b)


def test_cost_model_and_bad_mode(renderer):
    assert raster.raster_mode(1_000_000, 1_200_000) == "tiles"
    assert raster.raster_mode(128, 128 * 8000) == "rows"
    s = fine_mesh_scene()
    st = renderer.run_stages(s, 32, 32)
    with pytest.raises(RenderOptionError, match="raster mode"):
        renderer.raster.run(renderer.queue, st.variant, st.tris, st.n_setup, st.bins,
                            st.lists, st.tiles_x, st.tiles_y, 32, 32, st.uniforms,
                            st.scene_buffers, mode="columns")
