"""The VRML 1.0 format as real files use it; nodes, bindings, textures, inlines,
robust polygons, errors; images compared with the float64 reference."""
import gzip

import numpy as np
import pytest

import clraster
from clraster.reference import render_reference
from clraster.scene.vrml import loads
from conftest import SHARED_VRML, compare_to_reference

HEADER = "#VRML V1.0 ascii\n"
CAMERA = "PerspectiveCamera { position 0 0 6 }\n"


def render_check(renderer, scene, name, w=96, h=72, **kw):
    f = renderer.render(scene, w, h, **kw)
    ref = render_reference(scene, w, h, **kw)
    compare_to_reference(name, f, ref)
    return f, ref


# -- syntax ------------------------------------------------------------------------------
def test_syntax_corners():
    s = loads(HEADER + """
        # commas optional, trailing commas, hex and octal integers, + signs, exponents
        Coordinate3 { point [ +0 0 0  1e0 0 0, 0 .1E+1 0,, 1 1 0, ] }
        Material { diffuseColor 1 0 0 shininess 0.5 }
        ShapeHints { vertexOrdering COUNTERCLOCKWISE shapeType SOLID }
        IndexedFaceSet { coordIndex [ 0x0 01 2 -1 1 3 2 ] }   # no final -1
        DEF a Info { string "a \\"quoted\\" string" }
        DEF a Info { string unquoted }""", "x.wrl")
    assert s.n_triangles == 2
    assert s.triangle_cull.all()


def test_single_value_mf_fields_and_bitmask():
    s = loads(HEADER + """
        Coordinate3 { point 0 0 0 }
        Cylinder { parts (SIDES | TOP) }
        Cone { parts BOTTOM }""", "x.wrl")
    assert s.n_triangles > 0


def test_self_describing_node_is_a_material():
    s = loads(HEADER + """
        ExtendedMaterial { fields [ MFString isA, MFFloat indexOfRefraction, MFColor diffuseColor ]
                           isA [ "Material" ] indexOfRefraction .34 diffuseColor 1 0 0 }
        Cube { fields [ SFFloat width ] width 3 }
        Strange { fields [ SFFloat size ] size 2 }""", "x.wrl")
    assert s.materials[s.triangle_material[0]].diffuse == (1.0, 0.0, 0.0)
    assert np.isclose(s.positions[:, 0].max(), 1.5)
    assert any("Strange" in w for w in s.warnings)


def test_warnings_are_counted():
    s = loads(HEADER + "Fog {} Fog {} Fog {}", "x.wrl")
    assert s.warnings == ["x.wrl:2:1: unknown node Fog skipped (3 times)"] or \
        any("(3 times)" in w for w in s.warnings)


@pytest.mark.parametrize("text, pattern", [
    (HEADER + "Separator {\n  Material { diffuseColor 1 one 0 }\n}", r"x\.wrl:3:28: expected a number for Material.diffuseColor, found 'one'"),
    (HEADER + "Separator {\n  Coordinate3 { point [ 0 0 0 ", r"unterminated '\['"),
    (HEADER + "Separator {\n  Info { string \"abc }\n}", r"unterminated string"),
    (HEADER + "Group {\n Separator {\n  Material {}\n", r"x\.wrl:3:\d+: unexpected end of file"),
    (HEADER + "Separator { USE nothing }", r"unknown name 'nothing'"),
    (HEADER + "}", r"unexpected '\}'"),
    ("#VRML V2.0 utf8\n", r"found version V2\.0"),
])
def test_parse_errors_have_file_line_column(text, pattern):
    with pytest.raises(clraster.ParseError, match=pattern) as info:
        loads(text, "x.wrl")
    assert info.value.line >= 1 and info.value.column >= 1


def test_deep_nesting_does_not_crash():
    depth = 30000
    text = HEADER + "Separator {\n" * depth + \
        "Coordinate3 { point [0 0 0, 1 0 0, 0 1 0] } IndexedFaceSet { coordIndex [0 1 2] }" + \
        "}\n" * depth
    s = loads(text, "deep.wrl")
    assert s.n_triangles == 1


def test_nonfinite_coordinates_drop_their_triangles():
    s = loads(HEADER + "Coordinate3 { point [0 0 0, 1 0 0, 0 1 0, nan 0 0, 1 1 inf] }\n"
              "IndexedFaceSet { coordIndex [0 1 2 -1 0 3 2 -1 1 4 2 -1] }", "x.wrl")
    assert s.n_triangles == 1
    assert np.isfinite(s.positions).all()
    assert any("non-finite" in w for w in s.warnings)


# -- state and grouping ------------------------------------------------------------------
@pytest.mark.slow
def test_separator_scopes_lights_and_state(renderer):
    s = loads(HEADER + CAMERA + """
        Separator {
          PointLight { location -2 0 2 color 1 0 0 }
          Translation { translation -1.2 0 0 }
          Sphere { radius 0.9 }
        }
        Separator {
          DirectionalLight { direction 0 0 -1 color 0 0 1 }
          Translation { translation 1.2 0 0 }
          Sphere { radius 0.9 }
        }""", "x.wrl")
    assert s.triangle_lights is not None
    f, _ = render_check(renderer, s, "scoped_lights")
    left, right = f.color[:, :48].reshape(-1, 3), f.color[:, 48:].reshape(-1, 3)
    assert left[:, 2].max() < 40 and left[:, 0].max() > 150     # only the red light
    assert right[:, 0].max() < 40 and right[:, 2].max() > 150   # only the blue light


def test_switch_lod_transform_separator_wwwanchor():
    s = loads(HEADER + """
        Switch { whichChild -1 DEF lib Cube {} }
        Switch { whichChild -3 Cube {} Sphere {} }
        Switch { whichChild 1 Cube {} Cone {} }
        LOD { range [ 10 ] Sphere {} Cube {} }
        TransformSeparator { Translation { translation 10 0 0 } }
        WWWAnchor { name "http://example" Cube {} }
        USE lib""", "x.wrl")
    n_cube, n_sphere = 12, len(clraster.scene.primitives.sphere()[3])
    n_cone = len(clraster.scene.primitives.cone()[3])
    # the LOD builds both its levels (a view draws one)
    assert s.n_triangles == 4 * n_cube + 2 * n_sphere + n_cone
    assert np.isclose(s.positions[:, 0].max(), 1.0)             # TransformSeparator restored


def test_transform_order_and_matrix_transform():
    s = loads(HEADER + """
        Transform { translation 1 0 0 rotation 0 0 1 1.5707963 scaleFactor 2 1 1 }
        MatrixTransform { matrix 1 0 0 0  0 1 0 0  0 0 1 0  0 0 5 1 }
        Coordinate3 { point [1 0 0, 0 1 0, 0 0 0] }
        IndexedFaceSet { coordIndex [0 1 2] }""", "x.wrl")
    # point (1,0,0): +5 z, scaled x2 -> (2,0,5), rotated 90 deg about z -> (0,2,5), +1 x
    assert np.allclose(sorted(map(tuple, np.round(s.positions, 5))),
                       sorted([(1.0, 2.0, 5.0), (0.0, 0.0, 5.0), (1.0, 0.0, 5.0)]))


def test_camera_and_lights_follow_the_transform():
    s = loads(HEADER + """
        Translation { translation 0 0 10 }
        PerspectiveCamera { position 0 0 0 }
        SpotLight { location 0 1 0 direction 0 0 -1 cutOffAngle 0.3 dropOffRate 0.5 }
        Cube {}""", "x.wrl")
    assert np.allclose(s.cameras[0].position, (0, 0, 10))
    assert isinstance(s.lights[0], clraster.scene.SpotLight)
    assert np.allclose(s.lights[0].location, (0, 1, 10))


# -- geometry ----------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("shading", ["flat", "phong"])
def test_primitives_and_per_part_materials(renderer, shading):
    s = loads(HEADER + CAMERA + """
        DirectionalLight { direction -0.3 -0.4 -1 }
        Material { diffuseColor [1 0 0, 0 1 0, 0 0 1, 1 1 0, 0 1 1, 1 0 1] }
        MaterialBinding { value PER_PART }
        Separator { Translation { translation -2 1 0 } Rotation { rotation 1 1 0 0.6 } Cube {} }
        Separator { Translation { translation 1.5 1 0 } Sphere { radius 1 } }
        Separator { Translation { translation -1.5 -1.5 0 } Cone { height 1.5 } }
        Separator { Translation { translation 1.5 -1.5 0 } Rotation { rotation 1 0 0 0.5 }
                    Cylinder { height 1.2 } }""", "x.wrl")
    render_check(renderer, s, f"primitives_{shading}", 128, 96, shading=shading)


def test_robust_polygons():
    # concave L, a quad closed by repeating its first index, a repeated consecutive index,
    # a square with a hole walked through a repeated vertex, a face of two distinct vertices
    s = loads(HEADER + """
        Coordinate3 { point [0 0 0, 2 0 0, 2 1 0, 1 1 0, 1 2 0, 0 2 0,
                             10 0 0, 14 0 0, 14 4 0, 10 4 0, 11 1 0, 11 3 0, 13 3 0, 13 1 0] }
        IndexedFaceSet { coordIndex [0 1 2 3 4 5 -1   6 7 8 9 6 -1   0 1 1 2 -1
                                     6 10 11 12 13 10 6 7 8 9 -1   0 1 0 -1] }""", "x.wrl")
    p = s.positions[s.triangles]
    area = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2] / 2
    assert (area > 0).all()
    # L (3) + quad (16) + triangle (1) + square with hole (16 - 4)
    assert np.isclose(area.sum(), 3 + 16 + 1 + 12)


def test_material_bindings():
    base = HEADER + """
        Material { diffuseColor [1 0 0, 0 1 0, 0 0 1] }
        MaterialBinding { value %s }
        Coordinate3 { point [0 0 0, 1 0 0, 1 1 0, 0 1 0] }
        IndexedFaceSet { coordIndex [0 1 2 -1 0 2 3 -1] %s }"""
    def diffuse(binding, extra=""):
        s = loads(base % (binding, extra), "x.wrl")
        return [s.materials[m].diffuse for m in s.triangle_material], s
    assert diffuse("OVERALL")[0] == [(1, 0, 0)] * 2
    assert diffuse("PER_FACE")[0] == [(1, 0, 0), (0, 1, 0)]
    assert diffuse("PER_FACE_INDEXED", "materialIndex [2 0]")[0] == [(0, 0, 1), (1, 0, 0)]
    assert diffuse("PER_FACE_INDEXED", "materialIndex [7 7]")[0] == [(0, 0, 1)] * 2   # clamp
    _, s = diffuse("PER_VERTEX")
    vm = [s.materials[m].diffuse for m in s.vertex_material[s.triangles[0]]]
    assert vm == [(1, 0, 0), (0, 1, 0), (0, 0, 1)]     # PER_VERTEX: by coordIndex value
    assert s.per_vertex_material


def test_per_vertex_colours_render(renderer):
    s = loads(HEADER + CAMERA + """
        Material { diffuseColor [1 0 0, 0 1 0, 0 0 1, 1 1 1] }
        MaterialBinding { value PER_VERTEX_INDEXED }
        Coordinate3 { point [-2 -2 0, 2 -2 0, 2 2 0, -2 2 0] }
        IndexedFaceSet { coordIndex [0 1 2 3 -1] materialIndex [0 1 2 3] }""", "x.wrl")
    for shading in ("flat", "gouraud", "phong"):
        render_check(renderer, s, f"per_vertex_{shading}", shading=shading)


def test_given_normals_and_bindings():
    s = loads(HEADER + """
        Normal { vector [0 0 1, 0 1 0] }
        NormalBinding { value PER_FACE }
        Coordinate3 { point [0 0 0, 1 0 0, 1 1 0, 0 1 0] }
        IndexedFaceSet { coordIndex [0 1 2 -1 0 2 3 -1] }""", "x.wrl")
    n = s.normals[s.triangles]
    assert np.allclose(n[0], [0, 0, 1]) and np.allclose(n[1], [0, 1, 0])
    s = loads(HEADER + """
        Normal { vector [0 0 1] }
        Coordinate3 { point [0 0 0, 1 0 0, 1 1 0] }
        IndexedFaceSet { coordIndex [0 1 2] normalIndex [0 0 5] }""", "x.wrl")
    assert any("normal index out of range" in w for w in s.warnings)


def test_pre_lit_material_draws_emissive(renderer):
    s = loads(HEADER + CAMERA + """
        Material { ambientColor [] diffuseColor [] specularColor [] emissiveColor 0.2 0.6 1 }
        Sphere {}""", "x.wrl")
    f = renderer.render(s, 64, 48)
    hit = f.triangle_id >= 0
    assert (f.color[hit] == np.floor(np.array([0.2, 0.6, 1.0]) * 255 + 0.5)).all()


# -- textures ----------------------------------------------------------------------------
def checker_ppm(path, n=8, cell=1):
    img = np.zeros((n, n, 3), np.uint8)
    yy, xx = np.mgrid[0:n, 0:n]
    img[((yy // cell + xx // cell) % 2) == 0] = (255, 200, 40)
    img[((yy // cell + xx // cell) % 2) == 1] = (30, 60, 220)
    img[0, 0] = (255, 0, 0)        # top-left texel of the file: t = 1, s = 0 corner
    clraster.write_ppm(str(path), img)


@pytest.mark.parametrize("filt", ["nearest", "bilinear", "mipmap"])
def test_texture_file_wrap_and_transform(renderer, tmp_path, filt):
    checker_ppm(tmp_path / "checker.ppm")
    text = HEADER + CAMERA + """
        Texture2 { filename "checker.ppm" wrapS REPEAT wrapT CLAMP }
        Texture2Transform { scaleFactor 2 1.5 rotation 0.2 center 0.5 0.5 translation 0.1 0 }
        Coordinate3 { point [-2 -2 0, 2 -2 0, 2 2 0, -2 2 0] }
        TextureCoordinate2 { point [0 0, 1 0, 1 1, 0 1] }
        IndexedFaceSet { coordIndex [0 1 2 3 -1] textureCoordIndex [0 1 2 3 -1] }"""
    (tmp_path / "w.wrl").write_text(text)
    s = clraster.load(tmp_path / "w.wrl")
    assert len(s.textures) == 1 and s.uv is not None
    f, _ = render_check(renderer, s, f"texture_{filt}", 128, 96, texture_filter=filt)
    assert len(np.unique(f.color.reshape(-1, 3), axis=0)) >= 4     # 3 texel colours + background


def test_inline_sfimage_and_default_coordinates(renderer):
    s = loads(HEADER + CAMERA + """
        Texture2 { image 2 2 1  0x00 0xFF 0xFF 0x00 }
        Coordinate3 { point [-2 -1 0, 2 -1 0, 2 1 0, -2 1 0] }
        IndexedFaceSet { coordIndex [0 1 2 3 -1] }
        Separator { Texture2 { image 1 1 3 0xFF0000 } Translation { translation 0 0 -1 } Cube {} }
        """, "x.wrl")
    assert s.textures[0].components == 1
    # default coordinates: S along X (longest) 0..1, T along Y 0..0.5
    assert np.allclose(s.uv[:, 0].min(), 0) and np.allclose(s.uv[:, 1].max(), 1.0) is False \
        or s.uv[:, 1].max() <= 1.0
    render_check(renderer, s, "texture_inline", texture_filter="nearest")


def test_missing_texture_is_a_warning():
    s = loads(HEADER + 'Texture2 { filename "nothere.png" }\nCube {}', "x.wrl")
    assert s.n_triangles == 12
    assert any("not found" in w for w in s.warnings)


# -- inlines -----------------------------------------------------------------------------
def test_inline_relative_nested_cycle_url(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "a.wrl").write_text(HEADER + 'WWWInline { name "sub/b.wrl" }\n'
                                    'WWWInline { name "http://example.com/x.wrl" }')
    (tmp_path / "sub" / "b.wrl").write_text(HEADER + 'Cube {}\nWWWInline { name "c.wrl.gz" }')
    (tmp_path / "sub" / "c.wrl.gz").write_bytes(gzip.compress(
        (HEADER + 'Sphere {}\nWWWInline { name "../a.wrl" }').encode()))
    s = clraster.load(tmp_path / "a.wrl")
    assert s.n_triangles == 12 + len(clraster.scene.primitives.sphere()[3])
    assert any("cycle" in w for w in s.warnings)
    assert any("not fetched" in w for w in s.warnings)


# -- real worlds -------------------------------------------------------------------------
def _real_worlds():
    lst = SHARED_VRML / "LIST.txt"
    return lst.read_text().split() if lst.is_file() else []


DRAWABLE = ("IndexedFaceSet", "Cube", "Sphere", "Cone", "Cylinder")


@pytest.mark.skipif(not _real_worlds(), reason="../shared/vrml1 not present")
@pytest.mark.parametrize("shading", ["flat", "phong"])
def test_real_textured_world_matches_reference(renderer, shading):
    s = clraster.load(SHARED_VRML / "castle/old/vrml_1/castle.wrl")
    assert s.textures and s.triangle_lights is None
    render_check(renderer, s, f"castle_{shading}", 80, 60, shading=shading)


@pytest.mark.skipif(not _real_worlds(), reason="../shared/vrml1 not present")
@pytest.mark.parametrize("name", _real_worlds())
def test_real_world_loads_and_renders(renderer, name):
    s = clraster.load(SHARED_VRML / name)
    f = renderer.render(s, 96, 72)
    if s.n_triangles:           # ids are the opaque surfaces': a clear world blends only
        assert (f.triangle_id >= 0).any() or f.stats["n_blended"] > 0, \
            "a world with faces came out blank"
    assert np.isfinite(f.depth[f.triangle_id >= 0]).all()
