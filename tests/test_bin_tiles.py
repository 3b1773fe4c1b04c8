"""The bin stage's two walks (over batches, over tiles): the same bins, bit for bit, as the
brute-force twin; the cost model picks the tile walk for few large triangles."""
import numpy as np
import pytest

import clraster
from clraster import layout
from clraster.pipeline import bin as bin_stage
from clraster.reference import stages as twin
from clraster.scene import meshes

from conftest import SHARED_VRML


def _scene(mesh, position=(0.0, 0.0, 2.6)):
    p, n, t = mesh[:3]
    s = clraster.Scene(p, n, t)
    s.cameras = [clraster.PerspectiveCamera(position=position)]
    return s


def _grid_and_cover():
    """A jittered grid of small triangles and one pair over every tile, drawn last."""
    small = meshes.grid_mesh(9, 9, size=2.0, jitter=0.25, seed=5)
    big = meshes.grid_mesh(1, 1, size=40.0, z=-1.0)
    return _scene(meshes.merge(small, big)[:3])


def _tiny_in_one_tile(n=3000):
    """``n`` tiny triangles inside one tile: many batches, one very full bin."""
    rng = np.random.default_rng(2)
    c = rng.uniform(-0.005, 0.005, (n, 2)) + (0.31, -0.31)
    pos = np.concatenate([np.column_stack([c, np.zeros(n)]),
                          np.column_stack([c + (0.05, 0.0), np.zeros(n)]),
                          np.column_stack([c + (0.0, 0.05), np.zeros(n)])])
    tri = np.column_stack([np.arange(n), np.arange(n) + n, np.arange(n) + 2 * n])
    return _scene((pos, np.tile([0, 0, 1.0], (3 * n, 1)), tri), position=(0, 0, 3))


def _layers():
    s = _scene(meshes.quad_layers(16), position=(0.0, 0.0, 0.0))
    return s


def _both_modes(renderer, scene, w, h):
    st = renderer.run_stages(scene, w, h)
    n_tiles = st.tiles_x * st.tiles_y
    out = {}
    for mode in ("batches", "tiles"):
        b = renderer.bin.run(renderer.queue, st.variant, st.tris, st.n_setup, st.tiles_x,
                             st.tiles_y, mode=mode)
        assert b.mode == mode
        out[mode] = (renderer.read(b.offsets, np.uint32, n_tiles * b.n_batches + 1),
                     renderer.read(b.tris, np.uint32, b.n_entries), b.n_batches)
    return st, out


@pytest.mark.parametrize("make, w, h", [(_grid_and_cover, 100, 70),    # 7x5 tiles: rows wrap
                                        (_grid_and_cover, 33, 250),     # 3 tiles a row
                                        (_tiny_in_one_tile, 64, 64),
                                        (_layers, 200, 120)],
                         ids=["grid-100x70", "grid-33x250", "tiny-one-tile", "layers"])
def test_tile_walk_gives_the_batch_walks_bins_bit_for_bit(renderer, make, w, h):
    st, out = _both_modes(renderer, make(), w, h)
    (off_b, tris_b, nb), (off_t, tris_t, nt) = out["batches"], out["tiles"]
    assert nb == nt
    assert np.array_equal(off_b, off_t)
    assert np.array_equal(tris_b, tris_t)
    tris = renderer.read(st.tris, layout.TRI_SETUP, st.n_setup)
    n_tiles = st.tiles_x * st.tiles_y
    assert twin.bins_from_device(off_t, tris_t, n_tiles, nt) == \
        twin.bin_np(tris, st.tiles_x, st.tiles_y)


def test_tiny_triangles_span_several_batches_in_the_tile_walk(renderer):
    st, out = _both_modes(renderer, _tiny_in_one_tile(), 64, 64)
    assert out["tiles"][2] > 1
    assert int(out["tiles"][0][-1]) >= 3000


def test_cost_model_takes_the_tile_walk_for_few_large_triangles():
    tiles_1080p = 120 * 68
    assert bin_stage.bin_mode(128, tiles_1080p) == "tiles"            # 64 layers
    assert bin_stage.bin_mode(128, 240 * 135) == "tiles"              # the same at 3840x2160
    assert bin_stage.bin_mode(2_000, tiles_1080p) == "batches"
    assert bin_stage.bin_mode(1_000_000, tiles_1080p) == "batches"
    assert bin_stage.bin_mode(1_000_000, 1) == "batches"


def test_render_picks_the_tile_walk_and_draws_the_same_image(renderer):
    s = _layers()
    st = renderer.run_stages(s, 160, 96)
    assert st.bins.mode == "tiles"
    frame = renderer.render(s, 160, 96)
    # the same frame with the batch walk: bins equal, so the image is equal
    tiles = renderer.read(st.bins.tris, np.uint32, st.bins.n_entries)
    b = renderer.bin.run(renderer.queue, st.variant, st.tris, st.n_setup, st.tiles_x,
                         st.tiles_y, mode="batches")
    assert np.array_equal(tiles, renderer.read(b.tris, np.uint32, b.n_entries))
    assert (frame.triangle_id >= 0).all()


def test_unknown_mode_is_an_option_error(renderer):
    st = renderer.run_stages(_layers(), 32, 32)
    with pytest.raises(clraster.RenderOptionError):
        renderer.bin.run(renderer.queue, st.variant, st.tris, st.n_setup, st.tiles_x,
                         st.tiles_y, mode="diagonal")


@pytest.mark.parametrize("seed, w, h", [(1, 47, 29), (2, 250, 33), (3, 130, 130)])
def test_random_triangles_of_every_size_bin_alike(renderer, seed, w, h):
    """Triangles from slivers to several screens wide, some reaching past the edges and
    behind the camera (clipped), in random order."""
    rng = np.random.default_rng(seed)
    n = 300
    centre = rng.uniform(-1.5, 1.5, (n, 1, 3)) * (1, 1, 0.3)
    size = np.exp(rng.uniform(np.log(0.01), np.log(4.0), (n, 1, 1)))
    pos = (centre + size * rng.normal(size=(n, 3, 3))).reshape(-1, 3)
    tri = np.arange(3 * n, dtype=np.int32).reshape(n, 3)
    s = _scene((pos, np.tile([0, 0, 1.0], (3 * n, 1)), tri), position=(0.0, 0.0, 2.5))
    st, out = _both_modes(renderer, s, w, h)
    assert st.n_setup > 100
    for k in range(2):
        assert np.array_equal(out["batches"][k], out["tiles"][k])
    tris = renderer.read(st.tris, layout.TRI_SETUP, st.n_setup)
    assert twin.bins_from_device(out["tiles"][0], out["tiles"][1], st.tiles_x * st.tiles_y,
                                 out["tiles"][2]) == twin.bin_np(tris, st.tiles_x, st.tiles_y)


def _real_worlds():
    lst = SHARED_VRML / "LIST.txt"
    return lst.read_text().split() if lst.is_file() else []


@pytest.mark.slow
@pytest.mark.skipif(not _real_worlds(), reason="../shared/vrml1 not present")
def test_real_worlds_bin_alike_in_both_walks(renderer):
    """Every third real world, at a size where the cost model may pick either walk."""
    checked = 0
    for name in _real_worlds()[::3]:
        s = clraster.load(SHARED_VRML / name)
        if not s.n_triangles:
            continue
        st, out = _both_modes(renderer, s, 160, 120)
        for k in range(2):
            assert np.array_equal(out["batches"][k], out["tiles"][k]), name
        checked += 1
    assert checked > 5
