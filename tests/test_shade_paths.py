"""The shade kernel's paths give the same bits: a span of one triangle (16-lane vectors), a
span of several triangles (per-lane gathers, branch-free, background lanes masked), a span
mostly background (its covered pixels gathered into a list), a run on one triangle and a
pixel on its own (kernels/shade.cl).

Which path a pixel takes depends on its neighbours and on the variant, never on its own
inputs, so the tests render the same pixels through different paths: variants with
textures shade mixed spans pixel by pixel (a textured triangle the view culls makes the
variant textured without drawing anything), and a span holding transparent fragments is
shaded run by run, pixel by pixel where a run holds one."""
import numpy as np
import pytest

import clraster
from clraster import layout
from clraster.pipeline import program
from clraster.scene import meshes
from clraster.scene.model import Texture

SPAN_PX = 32                     # pixels of a row per work-item (clraster/pipeline/shade.py)


def tiny_triangle_scene(shading_materials=False, lights=None):
    """A sphere of ~20k triangles (a few pixels each at 150x100) over a quad of two large
    triangles (uniform spans), two materials (per vertex with ``shading_materials``),
    ``lights`` or a directional and a point light."""
    sp, sn, st = meshes.uv_sphere(70, 140, radius=0.9)
    qp = np.array([[-4, -3, -1.5], [4, -3, -1.5], [4, 3, -1.5], [-4, 3, -1.5]], float)
    qn = np.array([[0, 0, 1.0]] * 4) + np.array([[-0.3, -0.2, 0], [0.3, -0.2, 0],
                                                 [0.3, 0.2, 0], [-0.3, 0.2, 0]])
    qt = np.array([[0, 1, 2], [0, 2, 3]]) + len(sp)
    pos, nrm, tri = np.concatenate([sp, qp]), np.concatenate([sn, qn]), np.concatenate([st, qt])
    mats = [clraster.Material(diffuse=(0.8, 0.3, 0.2), specular=(0.6, 0.6, 0.6), shininess=0.2),
            clraster.Material(diffuse=(0.2, 0.5, 0.9), specular=(0.3, 0.3, 0.3), shininess=0.5,
                              emissive=(0.05, 0.0, 0.1))]
    kw = {}
    if shading_materials:
        kw["vertex_material"] = (np.arange(len(pos)) % 2).astype(np.int32)
    else:
        kw["triangle_material"] = (np.arange(len(tri)) % 3 == 0).astype(np.int32)
    s = clraster.Scene(pos, nrm, tri.astype(np.int32), materials=mats,
                       lights=lights or [clraster.DirectionalLight(direction=(0.3, -0.4, -1)),
                                         clraster.PointLight(location=(1.0, 1.5, 2.5))],
                       **kw)
    s.cameras = [clraster.PerspectiveCamera(position=(0.2, 0.1, 3.0))]
    return s


def plus_hidden_textured_triangle(s):
    """``s`` with one small textured triangle appended inside the sphere (hidden, within the
    scene's bounds, so it changes no pixel and no depth range, and the other triangles keep
    their ids): the variant has textures."""
    extra = np.array([[0, 0, 0.0], [0.1, 0, 0.0], [0, 0.1, 0.0]])
    pos = np.concatenate([s.positions, extra])
    nrm = np.concatenate([s.normals, [[0, 0, 1.0]] * 3])
    tri = np.concatenate([s.triangles, [np.arange(3) + len(s.positions)]]).astype(np.int32)
    kw = {}
    if s.vertex_material is not None:
        kw["vertex_material"] = np.concatenate([s.vertex_material, [0, 0, 0]]).astype(np.int32)
    if s.triangle_material is not None:
        kw["triangle_material"] = np.concatenate([s.triangle_material, [0]]).astype(np.int32)
    image = np.full((2, 2, 4), 200, np.uint8)
    out = clraster.Scene(pos, nrm, tri, materials=s.materials, lights=s.lights,
                         uv=np.zeros((len(pos), 2)), textures=[Texture(image)],
                         triangle_texture=np.r_[np.full(len(s.triangles), -1), 0].astype(np.int32),
                         **kw)
    out.cameras = s.cameras
    return out


def span_kinds(vis, width):
    """(uniform spans on a triangle, mixed spans, sparse spans) of a visibility image: the
    spans the kernel shades in one triangle's vector loop, those it shades with per-lane
    gathers (several triangles, at least 3/4 of the pixels covered) and those whose covered
    pixels it gathers into a list first (fewer covered)"""
    uniform = mixed = sparse = 0
    for row in vis:
        for x0 in range(0, width, SPAN_PX):
            span = row[x0:x0 + SPAN_PX]
            covered = (span >= 0).sum()
            if (span == span[0]).all():
                uniform += span[0] >= 0
            elif 4 * covered >= 3 * len(span):
                mixed += 1
            else:
                sparse += covered > 0
    return uniform, mixed, sparse


def assert_same_frame(a, b, mask=None, depth_ulps=0):
    """Ids, view depths (within ``depth_ulps``) and colours equal outside ``mask``"""
    keep = np.ones(a.triangle_id.shape, bool) if mask is None else ~mask
    assert np.array_equal(a.triangle_id[keep], b.triangle_id[keep])
    ulps = np.abs(a.depth[keep].view(np.int32).astype(np.int64)
                  - b.depth[keep].view(np.int32).astype(np.int64))
    assert ulps.max() <= depth_ulps, f"view depths {ulps.max()} ulp apart"
    diff = np.abs(a.color.astype(int) - b.color.astype(int)).max(axis=2)[keep]
    assert diff.max() == 0, f"{int((diff > 0).sum())} pixels differ, by up to {diff.max()}"


@pytest.mark.parametrize("shading, vertex_materials",
                         [("phong", False), ("gouraud", False), ("flat", False), ("phong", True)],
                         ids=["phong", "gouraud", "flat", "phong_vertex_materials"])
def test_mixed_spans_match_per_pixel_shading(renderer, shading, vertex_materials):
    w, h = 150, 100                   # not a multiple of the span: short spans at row ends
    plain = tiny_triangle_scene(vertex_materials)
    textured = plus_hidden_textured_triangle(plain)
    st_plain = renderer.run_stages(plain, w, h, shading=shading)
    st_tex = renderer.run_stages(textured, w, h, shading=shading)
    assert not st_plain.variant.textures and st_tex.variant.textures
    assert st_plain.variant.vertex_materials == vertex_materials
    vis = renderer.read(st_plain.vis_tri, np.int32, w * h).reshape(h, w)
    uniform, mixed, _ = span_kinds(vis, w)
    assert uniform >= 10 and mixed >= 100, (uniform, mixed)     # both paths are exercised
    a = renderer.render(plain, w, h, shading=shading)
    b = renderer.render(textured, w, h, shading=shading)
    assert (a.triangle_id >= 0).mean() > 0.5
    assert_same_frame(a, b)


@pytest.mark.parametrize("shading", ["phong", "gouraud", "flat"])
def test_sparse_spans_match_per_pixel_shading(renderer, shading):
    """The sphere without the quad behind it, small in the view: its outline makes spans
    mostly background, whose covered pixels are gathered into a list and shaded there"""
    plain = tiny_triangle_scene()
    keep = np.arange(len(plain.triangles) - 2)              # the sphere's triangles
    sphere = clraster.Scene(plain.positions, plain.normals, plain.triangles[keep],
                            materials=plain.materials, lights=plain.lights,
                            triangle_material=plain.triangle_material[keep])
    sphere.cameras = [clraster.PerspectiveCamera(position=(0.2, 0.1, 6.0))]
    w, h = 150, 100
    st = renderer.run_stages(sphere, w, h, shading=shading)
    vis = renderer.read(st.vis_tri, np.int32, w * h).reshape(h, w)
    _, _, sparse = span_kinds(vis, w)
    assert sparse >= 20, sparse
    a = renderer.render(sphere, w, h, shading=shading)
    b = renderer.render(plus_hidden_textured_triangle(sphere), w, h, shading=shading)
    assert_same_frame(a, b)


@pytest.mark.parametrize("options", [dict(fast_math=True), dict(attenuation=True),
                                     dict(projection="parallel"), dict(samples=4)],
                         ids=["fast_math", "attenuation", "parallel", "ssaa4"])
def test_mixed_spans_match_per_pixel_shading_in_variants(renderer, options):
    """As above in other variants; under fast_math the relaxed division of the view depth
    rounds differently in vector lanes and alone (within 1 ulp)"""
    plain = tiny_triangle_scene()
    textured = plus_hidden_textured_triangle(plain)
    assert_same_frame(renderer.render(plain, 150, 100, **options),
                      renderer.render(textured, 150, 100, **options),
                      depth_ulps=1 if options.get("fast_math") else 0)


def test_many_lights_match_per_pixel_shading(renderer):
    """Eight point lights and a spot: the light loops unroll (lighting.h), so the span loop
    vectorizes here too, and gives the bits of the per-pixel path"""
    lights = [clraster.PointLight(location=(2 * np.cos(a), 1.5 * np.sin(a), 2.0), intensity=0.3)
              for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)]
    lights.append(clraster.SpotLight(location=(0.0, 0.5, 2.5), direction=(0, -0.2, -1)))
    plain = tiny_triangle_scene(lights=lights)
    a = renderer.render(plain, 150, 100)
    b = renderer.render(plus_hidden_textured_triangle(plain), 150, 100)
    assert a.stats["variant"].num_point_lights == 8
    assert_same_frame(a, b)


def test_spans_with_transparent_fragments_match(renderer):
    """A transparent quad over part of the tiny triangles: the spans it touches are shaded run
    by run (per pixel where a run holds a fragment), the rest as before; every pixel it does
    not cover keeps its bits."""
    w, h = 150, 100
    plain = tiny_triangle_scene()
    n_v = len(plain.positions)
    glass = np.array([[0.2, -0.3, 0.8], [1.2, -0.3, 0.8], [1.2, 0.5, 0.8], [0.2, 0.5, 0.8]])
    pos = np.concatenate([plain.positions, glass])
    nrm = np.concatenate([plain.normals, [[0, 0, 1.0]] * 4])
    tri = np.concatenate([plain.triangles, [[n_v, n_v + 1, n_v + 2], [n_v, n_v + 2, n_v + 3]]])
    mats = plain.materials + [clraster.Material(diffuse=(0.1, 0.9, 0.3), transparency=0.5)]
    glassy = clraster.Scene(pos, nrm, tri.astype(np.int32), materials=mats, lights=plain.lights,
                            triangle_material=np.r_[plain.triangle_material, 2, 2]
                            .astype(np.int32))
    glassy.cameras = plain.cameras
    st = renderer.run_stages(glassy, w, h)
    assert st.variant.transparency
    offsets = renderer.read(st.fragments.offsets, np.uint32, w * h + 1).astype(np.int64)
    covered = (np.diff(offsets) > 0).reshape(h, w)
    # pixels without a fragment in a run that holds one: shaded on their own here
    run_has = covered.reshape(h, -1, layout.TILE_PX).any(axis=2) if w % layout.TILE_PX == 0 \
        else np.stack([covered[:, x:x + layout.TILE_PX].any(axis=1)
                       for x in range(0, w, layout.TILE_PX)], axis=1)
    beside = np.repeat(run_has, layout.TILE_PX, axis=1)[:, :w] & ~covered
    vis = renderer.read(st.vis_tri, np.int32, w * h).reshape(h, w)
    assert covered.sum() > 200 and (beside & (vis >= 0)).sum() > 20
    a, b = renderer.render(plain, w, h), renderer.render(glassy, w, h)
    assert_same_frame(a, b, mask=covered)
    assert (a.color[covered] != b.color[covered]).any()           # the quad does show


def test_shade_builds_without_compiler_output(renderer, monkeypatch):
    """Every loop hint in shade.cl is honoured in these variants: a build that warns (a
    hinted loop left unvectorized) would also bypass the binary cache (program._built)."""
    import pyopencl as cl
    sources = []
    built = program._built

    def capture(context, src, flags):
        sources.append((src, flags))
        return built(context, src, flags)
    monkeypatch.setattr(program, "_built", capture)
    fresh = program.ProgramCache(renderer.context)       # builds each variant again
    plain = tiny_triangle_scene()
    for scene, options in ((plain, dict()), (plain, dict(shading="gouraud")),
                           (plain, dict(shading="flat", fast_math=True)),
                           (tiny_triangle_scene(True), dict(generic=True)),
                           (plus_hidden_textured_triangle(plain), dict())):
        variant = renderer.plan(scene, 64, 48, None, None, **options).variant
        fresh.get(renderer.shade.FILE, variant, renderer.shade.OPTIONS)
    assert len(sources) == 5
    for src, flags in sources:
        prog = cl.Program(renderer.context, src).build(options=flags)
        log = prog.get_build_info(renderer.device, cl.program_build_info.LOG)
        assert "warning" not in log.lower(), log[-2000:]
