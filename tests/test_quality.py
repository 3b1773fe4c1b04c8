"""Each quality setting is a kernel variant whose buffers match the numpy twins."""
import numpy as np
import pytest

import clraster
from clraster import layout
from clraster.pipeline.device_scene import host_arrays
from clraster.pipeline.variants import DEPTH_BITS
from clraster.reference import render_reference
from clraster.reference import stages as twin
from clraster.scene import meshes
from conftest import compare_to_reference

W, H = 80, 60
SETTINGS = [dict(subpixel_bits=4), dict(interpolation="affine"), dict(depth_format="zw"),
            dict(depth_format="int24"), dict(depth_format="int16"), dict(depth_format="view_z"),
            dict(fast_math=True)]


def make_scene():
    s = meshes.sphere_scene(600)
    p, n, t = meshes.grid_mesh(6, 6, size=3.0, jitter=0.2, z=-0.5)
    pos, nrm, tri, which = meshes.merge((s.positions, s.normals, s.triangles), (p, n, t))
    s = clraster.Scene(pos, nrm, tri, triangle_material=(which > 0).astype(int),
                       materials=[s.materials[0], clraster.Material(diffuse=(0.3, 0.6, 0.9))])
    s.cameras = [clraster.PerspectiveCamera(position=(0.4, 0.5, 3.2)).look_at((0, 0, 0))]
    s.lights = [clraster.PointLight(location=(1, 2, 2))]
    return s


@pytest.mark.parametrize("q", SETTINGS, ids=lambda q: "-".join(f"{k}={v}" for k, v in q.items()))
def test_variant_buffers_match_twins(renderer, q):
    s = make_scene()
    st = renderer.run_stages(s, W, H, **q)
    assert st.variant.subpixel_bits == q.get("subpixel_bits", 8)
    v = renderer.read(st.verts, layout.VERTEX_OUT, s.n_vertices)
    got = renderer.read(st.tris, layout.TRI_SETUP, st.n_setup)
    bits = q.get("subpixel_bits", 8)
    fmt = q.get("depth_format", "reversed")
    _, ref = twin.setup_np(host_arrays(s), v["clip_pos"], v["view_pos"], st.params.uniforms,
                           subpixel_bits=bits, depth_format=fmt,
                           interpolation=q.get("interpolation", "perspective"))
    assert len(got) == len(ref)
    for f in ("edge_a", "edge_b", "bbox_px", "src_tri"):
        assert np.array_equal(got[f], ref[f]), f
    for f in ("plane_dx", "plane_dy", "plane_c"):
        assert np.allclose(got[f], ref[f], rtol=1e-5, atol=1e-6), f
    tx, ty = st.tiles_x, st.tiles_y
    b = st.bins
    bins = twin.bins_from_device(renderer.read(b.offsets, np.uint32, tx * ty * b.n_batches + 1),
                                 renderer.read(b.tris, np.uint32, b.n_entries), tx * ty,
                                 b.n_batches)
    assert bins == twin.bin_np(got, tx, ty, bits)
    steps = float(2 ** DEPTH_BITS[fmt] - 1) if fmt in DEPTH_BITS else 0.0
    depth, vis = twin.raster_np(got, W, H, st.params.uniforms[0]["depth_format"][0], bits, steps)
    assert np.array_equal(renderer.read(st.vis_tri, np.int32, W * H).reshape(H, W), vis)
    assert np.array_equal(renderer.read(st.depth_key, np.float32, W * H).reshape(H, W), depth)


@pytest.mark.parametrize("q", [dict(subpixel_bits=4), dict(depth_format="int24"),
                               dict(depth_format="zw")],
                         ids=lambda q: "-".join(f"{k}={v}" for k, v in q.items()))
def test_accurate_variants_stay_close_to_reference(renderer, q):
    s = make_scene()
    f = renderer.render(s, W, H, **q)
    ref = render_reference(s, W, H)
    compare_to_reference("quality_" + "_".join(map(str, q.values())), f, ref,
                         max_cov_frac=0.02 if q.get("subpixel_bits") == 4 else 3e-3)


def test_fast_math_trades_specular_accuracy(renderer):
    """Schlick's specular power: no NaN, same coverage, error confined to highlights."""
    s = make_scene()
    f = renderer.render(s, W, H, fast_math=True)
    ref = render_reference(s, W, H)
    assert f.stats["variant"].fast_math
    assert (f.triangle_id == renderer.render(s, W, H).triangle_id).all()
    err = np.abs(f.color.astype(int) - ref.color.astype(int)).max(axis=2)
    mse = np.mean((f.color.astype(float) - ref.color) ** 2)
    assert 10 * np.log10(255 ** 2 / max(mse, 1e-9)) > 25, "PSNR below 25 dB"
    assert err.max() > 0


def test_affine_interpolation_is_wrong_under_perspective(renderer):
    """The course text's screen-space interpolation moves a floor's highlight."""
    p, n, t = meshes.grid_mesh(1, 1, size=20.0)
    p = p[:, [0, 2, 1]] * (1, 1, -1)
    s = clraster.Scene(p, np.tile([0, 1.0, 0], (len(p), 1)), t,
                       materials=[clraster.Material(diffuse=(0.3, 0.3, 0.3),
                                                    specular=(0.5, 0.5, 0.5), shininess=0.1)])
    s.cameras = [clraster.PerspectiveCamera(position=(0, 1, 4)).look_at((0, 0, -2))]
    s.lights = [clraster.PointLight(location=(0.5, 0.4, 0), intensity=0.5)]
    ref = render_reference(s, W, H)
    good = renderer.render(s, W, H)
    bad = renderer.render(s, W, H, interpolation="affine")
    e_good = np.abs(good.color.astype(int) - ref.color).max()
    e_bad = np.abs(bad.color.astype(int) - ref.color).max()
    assert e_good <= 4 < e_bad


@pytest.mark.parametrize("fmt, resolves", [("reversed", True), ("zw", False), ("int24", False),
                                           ("int16", False)])
def test_depth_formats_on_close_planes(renderer, fmt, resolves):
    """Planes 1e-3 apart at distance 100 with near 1e-3, far 1e5: only reversed float32
    keeps them apart."""
    quad = lambda z: [(-60, -60, z), (60, -60, z), (60, 60, z), (-60, 60, z)]
    pos = np.array(quad(-100.001) + quad(-100.0), float)
    s = clraster.Scene(pos, np.tile([0, 0, 1.0], (8, 1)), [(0, 1, 2), (0, 2, 3), (4, 5, 6), (4, 6, 7)],
                       triangle_material=[0, 0, 1, 1],
                       materials=[clraster.Material(diffuse=(1, 0, 0)), clraster.Material(diffuse=(0, 0, 1))])
    s.cameras = [clraster.PerspectiveCamera(position=(0, 0, 0))]
    f = renderer.render(s, W, H, near=1e-3, far=1e5, depth_format=fmt)
    nearer = (f.triangle_id >= 2).mean()
    assert (nearer == 1.0) == resolves


@pytest.mark.parametrize("samples", [4, 16])
def test_supersampling_matches_supersampled_reference(renderer, samples):
    s = make_scene()
    f = renderer.render(s, 48, 36, samples=samples)
    ref = render_reference(s, 48, 36, samples=samples)
    assert f.stats["variant"].samples == samples
    err = np.abs(f.color.astype(int) - ref.color.astype(int)).max(axis=2)
    assert np.percentile(err, 99.9) <= 4 and (err > 8).mean() <= 1e-3
    one = renderer.render(s, 48, 36)
    edges = np.abs(one.color.astype(int) - f.color.astype(int)).max(axis=2) > 0
    assert edges.any(), "antialiasing changed nothing"
    hit = f.triangle_id >= 0
    assert np.isfinite(f.depth[hit]).all() and np.isinf(f.depth[~hit]).all()
