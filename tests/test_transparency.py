"""Material transparency and texture alpha: exact, order-independent blending in depth order
(fragment lists), cut-out textures by an alpha test, against the numpy twin and the float64
reference."""
import itertools

import numpy as np
import pytest

import clraster
from clraster import layout
from clraster.errors import CapacityError
from clraster.reference import stages as twin
from clraster.scene import meshes
from clraster.scene.model import Material, Scene, Texture
from clraster.scene.textures import load_image, sfimage_to_rgba

from conftest import save_failure

#: three nested quads seen from z = 2 (colour, transparency, z, half size): the opaque one
#: farthest, t = 0.5 in the middle, t = 0.6 nearest; at W x H with the default 45 degree
#: camera their half sizes are 17.4, 12.7 and 7.2 pixels
QUADS = (((0.88, 0.25, 0.12), 0.0, -3.0, 1.2),
         ((0.15, 0.8, 0.3), 0.5, -2.0, 0.7),
         ((0.2, 0.3, 0.7), 0.6, -1.0, 0.3))
W, H = 80, 60


def quads_wrl(order, extra=""):
    """A VRML world of QUADS written in ``order``; unlit (emissive colour only)."""
    parts = ["#VRML V1.0 ascii\nPerspectiveCamera { position 0 0 2 }\n" + extra]
    for k in order:
        col, t, z, h = QUADS[k]
        pts = ", ".join(f"{x} {y} {z}" for x, y in ((-h, -h), (h, -h), (h, h), (-h, h)))
        parts.append("Separator { Material { ambientColor 0 0 0 diffuseColor 0 0 0 "
                     f"emissiveColor {col[0]} {col[1]} {col[2]} transparency {t} }}\n"
                     f"  Coordinate3 {{ point [ {pts} ] }}\n"
                     "  IndexedFaceSet { coordIndex [ 0, 1, 2, 3, -1 ] } }\n")
    return "".join(parts)


def load_text(tmp_path, text, name="w.wrl"):
    path = tmp_path / name
    path.write_text(text)
    return clraster.load(path)


def blend_bytes(layers, behind=(0.0, 0.0, 0.0)):
    """floor(255 C + 0.5) of C = (1 - t) c + t C_behind, ``layers`` (colour, t) nearest
    first, in float64; refuses values within 1e-3 of a rounding boundary."""
    c = np.asarray(behind, float)
    for col, t in reversed(layers):
        c = (1 - t) * np.asarray(col, float) + t * c
    scaled = 255 * c + 0.5
    assert (np.abs(scaled - np.round(scaled)) > 1e-3).all(), "test colours on a boundary"
    return np.floor(scaled).astype(np.uint8)


def test_three_quads_blend_exactly_in_every_file_order(renderer, tmp_path):
    frames = []
    for order in itertools.permutations(range(3)):
        scene = load_text(tmp_path, quads_wrl(order), f"q{''.join(map(str, order))}.wrl")
        assert not [w for w in scene.warnings if "transparen" in str(w)]
        frame = renderer.render(scene, W, H, headlight=False)
        assert frame.stats["variant"].transparency
        frames.append(frame)
    first = frames[0]
    for f in frames[1:]:
        assert np.array_equal(f.color, first.color)
        assert np.array_equal(f.depth, first.depth)
        assert f.stats["n_blended"] == first.stats["n_blended"]
    (red, _, _, _), (green, t_g, _, _), (blue, t_b, _, _) = QUADS
    cy, cx = H // 2, W // 2
    three = blend_bytes([(blue, t_b), (green, t_g), (red, 0.0)])
    two = blend_bytes([(green, t_g), (red, 0.0)])
    one = blend_bytes([(red, 0.0)])
    for d in range(-6, 6):
        assert np.array_equal(first.color[cy + d, cx + d], three)
    for d in (-12, -9, 8, 11):
        assert np.array_equal(first.color[cy, cx + d], two)
        assert np.array_equal(first.color[cy + d, cx], two)
    for d in (-17, -14, 13, 16):
        assert np.array_equal(first.color[cy, cx + d], one)
    assert np.array_equal(first.color[cy, cx + 19], [0, 0, 0])
    # depth and triangle ids stay the opaque quad's
    opaque = first.triangle_id >= 0
    assert set(np.unique(first.triangle_id[opaque]).tolist()) <= {0, 1, 2, 3, 4, 5}
    assert np.array_equal(opaque, (first.color != 0).any(axis=2))   # all over the red quad
    assert abs(first.depth[cy, cx] - 5.0) < 1e-4
    # one fragment a pixel of the green quad (25.3 px square), one of the blue (14.4 px)
    n = first.stats["n_blended"]
    assert 0.9 * (25.3 ** 2 + 14.4 ** 2) < n < 1.1 * (25.3 ** 2 + 14.4 ** 2)


def test_rerun_is_bit_identical(renderer, tmp_path):
    scene = load_text(tmp_path, quads_wrl((2, 0, 1)))
    a = renderer.render(scene, W, H, headlight=False)
    b = renderer.render(scene, W, H, headlight=False)
    c = clraster.Renderer(renderer.device.name).render(scene, W, H, headlight=False)
    for other in (b, c):
        assert np.array_equal(a.color, other.color)
        assert np.array_equal(a.depth, other.depth)
        assert np.array_equal(a.triangle_id, other.triangle_id)


def test_transparent_behind_opaque_is_hidden_and_over_background_blends(renderer, tmp_path):
    far = ("Separator { Material { ambientColor 0 0 0 diffuseColor 0 0 0 emissiveColor "
           "0.3 0.9 0.7 transparency 0.6 }\n Coordinate3 { point [ -2 -2 -4, 2 -2 -4, "
           "2 2 -4, -2 2 -4 ] }\n IndexedFaceSet { coordIndex [ 0, 1, 2, 3, -1 ] } }\n")
    frame = renderer.render(load_text(tmp_path, quads_wrl((0,), far)), W, H, headlight=False)
    cy, cx = H // 2, W // 2
    assert np.array_equal(frame.color[cy, cx], blend_bytes([(QUADS[0][0], 0.0)]))
    assert np.array_equal(frame.color[cy, cx + 20], blend_bytes([((0.3, 0.9, 0.7), 0.6)]))
    assert frame.triangle_id[cy, cx + 20] == -1 and np.isinf(frame.depth[cy, cx + 20])


def test_fully_transparent_draws_nothing_and_opaque_scenes_compile_no_fragments(renderer,
                                                                                tmp_path):
    text = quads_wrl((0, 1)).replace("transparency 0.5", "transparency 1")
    frame = renderer.render(load_text(tmp_path, text), W, H, headlight=False)
    alone = renderer.render(load_text(tmp_path, quads_wrl((0,)), "a.wrl"), W, H,
                            headlight=False)
    assert np.array_equal(frame.color, alone.color)
    assert frame.stats["n_blended"] > 0
    assert not alone.stats["variant"].transparency and alone.stats["n_blended"] == 0


def cutout_wrl(filter_line=""):
    """A 2x2 RGBA texture (alpha 0/255) on a quad in front of an opaque blue quad."""
    return ("#VRML V1.0 ascii\nPerspectiveCamera { position 0 0 2 }\n"
            "Separator { Material { ambientColor 0 0 0 diffuseColor 0 0 0 "
            "emissiveColor 0.1 0.2 0.9 }\n"
            " Coordinate3 { point [ -2 -2 -3, 2 -2 -3, 2 2 -3, -2 2 -3 ] }\n"
            " IndexedFaceSet { coordIndex [ 0, 1, 2, 3, -1 ] } }\n"
            "Separator { Material { ambientColor 0 0 0 diffuseColor 0 0 0 "
            "emissiveColor 1 1 1 }\n"
            " Texture2 { image 2 2 4 0xFF0000FF 0x00FF0000 0xFFFF00FF 0x00000000 "
            "wrapS CLAMP wrapT CLAMP }\n"
            " Coordinate3 { point [ -0.5 -0.5 -1, 0.5 -0.5 -1, 0.5 0.5 -1, -0.5 0.5 -1 ] }\n"
            " TextureCoordinate2 { point [ 0 0, 1 0, 1 1, 0 1 ] }\n"
            " IndexedFaceSet { coordIndex [ 0, 1, 2, 3, -1 ] "
            "textureCoordIndex [ 0, 1, 2, 3, -1 ] } }\n")


@pytest.mark.parametrize("texture_filter", ["nearest", "bilinear", "mipmap"])
def test_cutout_texture_shows_the_shape_behind_exactly_where_alpha_is_0(renderer, tmp_path,
                                                                        texture_filter):
    scene = load_text(tmp_path, cutout_wrl())
    assert scene.textures[0].alpha_kind == "cutout"
    frame = renderer.render(scene, W, H, headlight=False, texture_filter=texture_filter)
    v = frame.stats["variant"]
    assert v.alpha_test and not v.transparency and frame.stats["n_blended"] == 0
    behind = [26, 51, 230]
    # the front quad's half size is 12 px, centred; texel quadrants (rows bottom-up):
    # (0, 0) red opaque, (1, 0) clear, (0, 1) yellow opaque, (1, 1) clear
    cy, cx = H // 2, W // 2
    front_ids = set(np.unique(frame.triangle_id[cy - 10:cy + 10, cx - 10:cx - 1]).tolist())
    clear = frame.triangle_id[cy - 10:cy + 10, cx + 1:cx + 10]
    assert (frame.color[cy - 10:cy + 10, cx + 1:cx + 10] == behind).all()
    assert not front_ids & set(np.unique(clear).tolist())   # the quad behind shows there
    if texture_filter == "nearest":        # texel colours exact: nothing blends
        assert (frame.color[cy + 1:cy + 11, cx - 11:cx - 1] == [255, 0, 0]).all()
        assert (frame.color[cy - 11:cy - 1, cx - 11:cx - 1] == [255, 255, 0]).all()
    ref = clraster.reference.render_reference(scene, W, H, headlight=False,
                                              texture_filter=texture_filter)
    assert (frame.color != ref.color).any(axis=2).mean() < 0.01
    assert (frame.triangle_id != ref.triangle_id).mean() < 0.01


def test_texture_alpha_kind_from_content_and_kept_by_the_loaders(tmp_path):
    img = np.full((2, 2, 4), 255, np.uint8)
    assert Texture(img, components=4).alpha_kind == "opaque"
    img[0, 0, 3] = 0
    assert Texture(img, components=4).alpha_kind == "cutout"
    assert Texture(img, components=3).alpha_kind == "opaque"     # no alpha channel
    img[1, 1, 3] = 128
    tex = Texture(img, components=4)
    assert tex.alpha_kind == "blend"
    tex.image = np.full((2, 2, 4), 255, np.uint8)                # worked out again
    assert tex.alpha_kind == "opaque"
    # a cut-out with antialiased borders (a few texels between, as the crown of
    # kings_head.wrl) is tested, not blended; with more than 1 % between, it blends
    big = np.full((100, 100, 4), 255, np.uint8)
    big[:50, :, 3] = 0
    big[50, :99, 3] = 128
    assert Texture(big, components=4).alpha_kind == "cutout"
    big[51, :3, 3] = 3                                            # near 0: clear
    big[52, :3, 3] = 252                                          # near 255: opaque
    assert Texture(big, components=4).alpha_kind == "cutout"
    big[51, :10, 3] = 200
    assert Texture(big, components=4).alpha_kind == "blend"
    two = sfimage_to_rgba(2, 1, 2, [0xFF80, 0x7F00])
    assert two[..., 3].tolist() == [[128, 0]]
    four = sfimage_to_rgba(1, 1, 4, [0x11223344])
    assert four[0, 0].tolist() == [0x11, 0x22, 0x33, 0x44]
    PIL = pytest.importorskip("PIL.Image")
    png = tmp_path / "la.png"
    PIL.fromarray(np.array([[[200, 0], [100, 255]]], np.uint8), "LA").save(png)
    rgba, comps = load_image(png)
    assert comps == 2 and rgba[..., 3].tolist() == [[0, 255]]


def assert_close_to_reference(name, frame, ref, level=2, max_frac=0.005):
    """Kernel and reference agree but on pixels where an edge of a transparent triangle
    crosses (each side decides those by its own rule): at most ``max_frac`` of the pixels
    more than ``level`` off, and the same visible opaque triangles."""
    err = np.abs(frame.color.astype(int) - ref.color.astype(int)).max(axis=2)
    frac = float((err > level).mean())
    if frac > max_frac:
        save_failure(name, frame.color, ref.color)
    assert frac <= max_frac, f"{name}: {frac:.2%} of the pixels more than {level} off"
    assert (frame.triangle_id != ref.triangle_id).mean() <= max_frac


def read_stages(renderer, scene, w, h, **kw):
    st = renderer.run_stages(scene, w, h, **kw)
    fr = st.fragments
    return (st, renderer.read(st.tris, layout.TRI_SETUP, st.n_setup),
            renderer.read(st.depth_key, np.float32, w * h).reshape(h, w),
            renderer.read(fr.offsets, np.uint32, w * h + 1),
            renderer.read(fr.frags, layout.FRAGMENT, fr.n_fragments))


def random_layers_scene(n=14, seed=5):
    """An opaque quad behind ``n`` random transparent triangles crossing each other."""
    rng = np.random.default_rng(seed)
    pos = [(-1.5, -1.5, -3.0), (1.5, -1.5, -3.0), (1.5, 1.5, -3.0), (-1.5, 1.5, -3.0)]
    tris = [(0, 1, 2), (0, 2, 3)]
    for k in range(n):
        base = len(pos)
        pos += [tuple(rng.uniform(-1.2, 1.2, 2)) + (rng.uniform(-3.5, -1.0),) for _ in range(3)]
        tris.append((base, base + 1, base + 2))
    mats = [Material(emissive=(0.8, 0.5, 0.2), diffuse=(0, 0, 0), ambient=(0, 0, 0))]
    mats += [Material(emissive=tuple(rng.uniform(0, 1, 3)), diffuse=(0.5, 0.5, 0.5),
                      transparency=float(rng.uniform(0.1, 0.9))) for _ in range(4)]
    tri_mat = [0, 0] + [1 + k % 4 for k in range(n)]
    pos = np.array(pos)
    s = Scene(pos, np.tile([0, 0, 1.0], (len(pos), 1)), tris, triangle_material=tri_mat,
              materials=mats)
    s.cameras = [clraster.PerspectiveCamera(position=(0, 0, 2))]
    s.lights = [clraster.DirectionalLight(direction=(0.2, -0.3, -1.0))]
    return s


@pytest.mark.parametrize("depth_format", ["reversed", "int16"])
def test_fragment_lists_match_the_twin_buffer_by_buffer(renderer, depth_format):
    s = random_layers_scene()
    w, h = 53, 41
    st, tris, depth_key, offsets, frags = read_stages(renderer, s, w, h,
                                                      depth_format=depth_format)
    u = st.params.uniforms[0]
    steps = float(u["depth_format"][1]) if depth_format == "int16" else 0.0
    ref_depth, _ = twin.raster_np(tris, w, h, u["depth_format"][0], depth_steps=steps)
    assert np.array_equal(depth_key, ref_depth)
    counts, ref_frags = twin.fragments_np(tris, depth_key, u["depth_format"][0],
                                          depth_steps=steps)
    assert counts.max() >= 4                          # several layers at some pixel
    assert np.array_equal(offsets, np.r_[0, np.cumsum(counts)].astype(np.uint32))
    assert st.n_blended == len(ref_frags) == len(frags)
    # shade leaves each pixel's list sorted, nearest first, ties in submission order
    assert np.array_equal(frags, twin.sort_fragments_np(counts, ref_frags))


@pytest.mark.parametrize("shading, samples", [("phong", 1), ("gouraud", 1), ("flat", 1),
                                              ("phong", 4)])
def test_lit_transparent_scene_matches_the_reference(renderer, shading, samples):
    s = random_layers_scene(8, seed=11)
    frame = renderer.render(s, 96, 72, shading=shading, samples=samples)
    ref = clraster.reference.render_reference(s, 96, 72, shading=shading, samples=samples)
    assert_close_to_reference(f"transparent_{shading}_{samples}", frame, ref)


def test_texture_alpha_and_per_vertex_transparency_match_the_reference(renderer):
    """A blend texture (alpha ramp) and transparency per vertex over an opaque quad."""
    pos = np.array([(-1.5, -1.5, -3), (1.5, -1.5, -3), (1.5, 1.5, -3), (-1.5, 1.5, -3),
                    (-1, -1, -2), (1, -1, -2), (1, 1, -2), (-1, 1, -2),
                    (-1.2, -0.2, -1.5), (0.8, -1.2, -1.5), (0.3, 1.1, -1.5)], float)
    img = np.zeros((4, 4, 4), np.uint8)
    img[..., 0] = 250
    img[..., 1] = np.arange(4)[None, :] * 60
    img[..., 3] = np.arange(4)[:, None] * 60 + 40
    uv = np.zeros((len(pos), 2))
    uv[4:8] = [(0, 0), (1, 0), (1, 1), (0, 1)]
    mats = [Material(emissive=(0.2, 0.3, 0.9), diffuse=(0, 0, 0), ambient=(0, 0, 0)),
            Material(emissive=(1, 1, 1), diffuse=(0, 0, 0), ambient=(0, 0, 0)),
            Material(emissive=(0.9, 0.1, 0.1), diffuse=(0, 0, 0), ambient=(0, 0, 0),
                     transparency=0.2),
            Material(emissive=(0.1, 0.9, 0.1), diffuse=(0, 0, 0), ambient=(0, 0, 0),
                     transparency=0.8)]
    s = Scene(pos, np.tile([0, 0, 1.0], (len(pos), 1)),
              [(0, 1, 2), (0, 2, 3), (4, 5, 6), (4, 6, 7), (8, 9, 10)],
              triangle_material=[0, 0, 1, 1, 2], vertex_material=[0] * 4 + [1] * 4 + [2, 3, 2],
              uv=uv, triangle_texture=[-1, -1, 0, 0, -1],
              textures=[Texture(img, "CLAMP", "CLAMP", components=4)], materials=mats)
    s.cameras = [clraster.PerspectiveCamera(position=(0, 0, 2))]
    assert s.textures[0].alpha_kind == "blend"
    for texture_filter in ("nearest", "bilinear"):
        frame = renderer.render(s, 96, 72, headlight=False, texture_filter=texture_filter)
        v = frame.stats["variant"]
        assert v.transparency and v.vertex_materials
        ref = clraster.reference.render_reference(s, 96, 72, headlight=False,
                                                  texture_filter=texture_filter)
        assert_close_to_reference(f"alpha_{texture_filter}", frame, ref)


def test_too_many_fragments_is_a_capacity_error_naming_the_scene(renderer, tmp_path,
                                                                 monkeypatch):
    scene = load_text(tmp_path, quads_wrl((0, 1, 2)), "layers.wrl")
    monkeypatch.setattr(renderer.fragments, "max_fragments", 100)
    with pytest.raises(CapacityError, match=r"layers\.wrl.*transparent fragments"):
        renderer.render(scene, W, H, headlight=False)
    monkeypatch.undo()
    assert renderer.render(scene, W, H, headlight=False).stats["n_blended"] > 100


def test_bench_has_a_transparency_row_against_the_same_scene_opaque(renderer):
    from clraster import bench
    clear, opaque = bench._glass(quick=True), bench._glass_opaque(quick=True)
    assert np.array_equal(clear.positions, opaque.positions)
    a, b = renderer.render(clear, 64, 48), renderer.render(opaque, 64, 48)
    assert a.stats["n_blended"] > 64 * 48 // 2 and b.stats["n_blended"] == 0
    assert not b.stats["variant"].transparency
    rows = [bench.Row("glass", "default", 3.0, 1, 40, 1, 0, 0),
            bench.Row("glass-opaque", "default", 2.0, 1, 40, 1, 0, 0),
            bench.Row("glass", "flat", 1.0, 1, 30, 9, 0, 0)]
    assert bench.transparency_cost(rows) == [("glass", "default", 3.0, 2.0, 1.5)]
    assert "| glass | default | 3.00 | 2.00 | 1.50 |" in bench.markdown(rows, "t")


def layers_scene(n_layers, seed=0, ties=False):
    """``n_layers`` screen-filling transparent quads over an opaque one, submitted in a
    random order; with ``ties``, each depth twice (two quads on the same plane)."""
    rng = np.random.default_rng(seed)
    n_planes = n_layers // 2 if ties else n_layers
    p, nrm, t = meshes.quad_layers(n_planes + 1)
    quads = [(p[4 * k:4 * k + 4], t[2 * k:2 * k + 2] - 4 * k) for k in range(n_planes + 1)]
    order = [0] + list(1 + rng.permutation(np.repeat(np.arange(n_planes), 2 if ties else 1)))
    pos, tris, tri_mat = [], [], []
    for j, k in enumerate(order):
        tris += (quads[k][1] + len(pos) * 4).tolist()
        pos.append(quads[k][0])
        tri_mat += [0 if j == 0 else 1 + j % 5] * 2
    mats = [Material(emissive=(0.8, 0.5, 0.2), diffuse=(0, 0, 0), ambient=(0, 0, 0))]
    mats += [Material(emissive=tuple(rng.uniform(0, 1, 3)), diffuse=(0, 0, 0),
                      ambient=(0, 0, 0), transparency=0.8 + 0.03 * k) for k in range(5)]
    pos = np.concatenate(pos)
    s = Scene(pos, np.tile([0, 0, 1.0], (len(pos), 1)), tris, triangle_material=tri_mat,
              materials=mats)
    s.cameras = [clraster.PerspectiveCamera(position=(0, 0, 0))]
    return s


def test_deep_lists_sort_as_the_twin_with_ties_in_submission_order(renderer):
    s = layers_scene(80, seed=2, ties=True)
    w, h = 24, 18
    st, tris, depth_key, offsets, frags = read_stages(renderer, s, w, h)
    counts, ref_frags = twin.fragments_np(tris, depth_key, st.params.uniforms[0][
        "depth_format"][0])
    assert counts.min() == 80                      # past the insertion sort's 32
    assert np.array_equal(offsets, np.r_[0, np.cumsum(counts)].astype(np.uint32))
    assert np.array_equal(frags, twin.sort_fragments_np(counts, ref_frags))
    short = layers_scene(20, seed=2, ties=True)    # the insertion sort, same rule
    st, tris, depth_key, offsets, frags = read_stages(renderer, short, w, h)
    counts, ref_frags = twin.fragments_np(tris, depth_key, st.params.uniforms[0][
        "depth_format"][0])
    assert np.array_equal(frags, twin.sort_fragments_np(counts, ref_frags))


def test_a_transparency_that_is_not_a_number_is_a_scene_error(renderer):
    s = Scene([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 1]] * 3, [[0, 1, 2]],
              materials=[Material(transparency="half")])
    with pytest.raises(clraster.SceneError, match="transparency 'half'"):
        renderer.render(s, 8, 8)
    s.materials = [Material(transparency=float("nan"))]
    assert not renderer.plan(s, 8, 8).variant.transparency


@pytest.mark.parametrize("binding", ["PER_FACE", "PER_VERTEX"])
def test_transparency_under_material_bindings_matches_the_reference(renderer, tmp_path,
                                                                   binding):
    text = ("#VRML V1.0 ascii\nPerspectiveCamera { position 0 0 2 }\n"
            "Separator { Material { ambientColor 0 0 0 diffuseColor 0 0 0 "
            "emissiveColor 0.9 0.9 0.2 }\n"
            " Coordinate3 { point [ -2 -2 -3, 2 -2 -3, 2 2 -3, -2 2 -3 ] }\n"
            " IndexedFaceSet { coordIndex [ 0, 1, 2, 3, -1 ] } }\n"
            "Separator { Material { ambientColor [ 0 0 0, 0 0 0, 0 0 0, 0 0 0 ] "
            "diffuseColor [ 0 0 0, 0 0 0, 0 0 0, 0 0 0 ] "
            "emissiveColor [ 1 0 0, 0 1 0, 0 0 1, 1 1 1 ] "
            "transparency [ 0.1, 0.5, 0.9, 0.3 ] }\n"
            f" MaterialBinding {{ value {binding} }}\n"
            " Coordinate3 { point [ -0.8 -0.8 -1, 0.8 -0.8 -1, 0.8 0.8 -1, -0.8 0.8 -1, "
            "0.031 -0.017 -1.5 ] }\n"
            " IndexedFaceSet { coordIndex [ 0, 1, 4, -1, 1, 2, 4, -1, 2, 3, 4, -1, "
            "3, 0, 4, -1 ] } }\n")
    scene = load_text(tmp_path, text)
    frame = renderer.render(scene, 96, 72, headlight=False)
    assert frame.stats["variant"].transparency
    assert frame.stats["variant"].vertex_materials == (binding == "PER_VERTEX")
    ref = clraster.reference.render_reference(scene, 96, 72, headlight=False)
    assert_close_to_reference(f"binding_{binding}", frame, ref)
    colours = {tuple(c) for c in frame.color[10:62, 20:76].reshape(-1, 3).tolist()}
    assert len(colours) >= (4 if binding == "PER_FACE" else 50)
