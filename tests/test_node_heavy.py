"""Files of many small nodes: the parser's count of a tree that is its own expansion (the
budget check reads it instead of walking the tree), the common numeric fields the parse
loop reads itself, and the builder's block passes over many small shapes (materials read
as one block, vertices shared by position), each checked against the general readers or
the one-by-one computation they stand in for."""
import numpy as np
import pytest

import clraster
from clraster.errors import ParseError
from clraster.scene import vrml_build
from clraster.scene.vrml import loads
from clraster.scene.vrml_build import Builder, _first_seen, _first_seen_corners
from clraster.scene.vrml_parse import parse_text
from clraster.scene.warnings_log import WarningLog

HEADER = "#VRML V1.0 ascii\n"
BOX = ("Separator { Material { diffuseColor 0.5 0.25 1 shininess 0.3 }\n"
       "  Coordinate3 { point [ 0 0 0, 1 0 0, 1 1 0, 0 1 0 ] }\n"
       "  IndexedFaceSet { coordIndex [ 0, 1, 2, 3, -1 ] } }\n")


def parse(text):
    return parse_text(HEADER + text, "/tmp/node_heavy.wrl", WarningLog())


# -- the census ---------------------------------------------------------------------------------
def test_plain_tree_is_counted_by_the_parser():
    root = parse(BOX * 3)
    nodes, shapes = root.census
    assert nodes == 1 + 3 * 4
    assert [s.type for s in shapes] == ["IndexedFaceSet"] * 3


@pytest.mark.parametrize("text", [
    "DEF B " + BOX + "USE B\n",
    "Switch { whichChild -1 " + BOX + "}\n",
    "LOD { range [1] " + BOX + BOX + "}\n",
    'WWWInline { name "missing.wrl" }\n' + BOX,
    "Material { " + BOX + "}\n",                     # a child the traversal never enters
    "Ext { fields [ SFFloat a ] isA \"Group\" a 1 }\n" + BOX,
])
def test_tree_that_is_not_its_own_expansion_has_no_census(text):
    assert parse(text).census is None


def test_budgets_of_a_counted_tree_are_those_of_the_full_pass():
    text = HEADER + BOX * 5 + "Cube {}\n"
    # 5 quads (2 triangles each) and a cube (12); 1 + 5 * 4 + 1 nodes
    assert loads(text, max_triangles=22).n_triangles == 22
    with pytest.raises(clraster.BudgetError, match=r"up to 22 triangles.*max_triangles"):
        loads(text, max_triangles=21)
    assert loads(text, limits=clraster.LoadLimits(max_nodes=22)).n_triangles == 22
    with pytest.raises(clraster.BudgetError, match=r"up to 22 nodes.*max_nodes"):
        loads(text, limits=clraster.LoadLimits(max_nodes=21))


def test_children_the_traversal_skips_do_not_count_against_the_budget():
    # the Switch hides a thousand boxes: the full pass, not the census, bounds this tree
    text = HEADER + "Switch { whichChild -1 " + BOX * 1000 + "}\n" + BOX
    scene = loads(text, max_triangles=2, limits=None)
    assert scene.n_triangles == 2


# -- numeric fields read in the parse loop --------------------------------------------------
def test_common_values_are_the_arrays_of_the_general_readers():
    root = parse("Separator { Translation { translation 1 2.5 -3e2 }\n"
                 "  Material { diffuseColor 0.5 0.25 1 shininess 0.3 }\n"
                 "  Material { diffuseColor [ 1 0 0, 0 1 0 ] transparency [ 0.5 ] }\n"
                 "  ShapeHints { creaseAngle 0.5 }\n"
                 "  Coordinate3 { point [ 0 0 0, 1 0 0, 1 1 0 ] }\n"
                 "  IndexedFaceSet { coordIndex [ 0, 1, 2, -1 ] materialIndex 1 } }\n")
    tr, m1, m2, hints, co, ifs = root.children[0].children
    assert tr.fields["translation"].shape == (3,)
    assert tr.fields["translation"].tolist() == [1.0, 2.5, -300.0]
    assert m1.fields["diffuseColor"].shape == (1, 3)
    assert m1.fields["shininess"].tolist() == [0.3]
    assert m2.fields["diffuseColor"].tolist() == [[1, 0, 0], [0, 1, 0]]
    assert m2.fields["transparency"].tolist() == [0.5]
    assert hints.fields["creaseAngle"] == 0.5
    assert co.fields["point"].shape == (3, 3) and co.fields["point"].dtype == np.float64
    assert ifs.fields["coordIndex"].dtype == np.int64
    assert ifs.fields["coordIndex"].tolist() == [0, 1, 2, -1]
    assert ifs.fields["materialIndex"].tolist() == [1]


@pytest.mark.parametrize("text, token", [
    # a number too many starts an unknown field, whose value is missing
    ("Translation { translation 1 0 0 2 }", "expected a value, found '}'"),
    ("Translation { translation 1 0 }", "'}'"),                # one too few
    ("Material { diffuseColor 1 0 0 0.5 }", "expected a value, found '}'"),
    ("Coordinate3 { point [ 0 0 0, 1 0 ] }", "not a multiple of 3"),
    ("Coordinate3 { point [ 0 0 0, 1 0 x ] }", "'x'"),
    ("IndexedFaceSet { coordIndex [ 0, 1, 2.5, -1 ] }", "'2.5'"),
])
def test_a_bad_common_value_is_an_error_at_its_place(text, token):
    with pytest.raises(ParseError) as info:
        parse(text)
    assert token in str(info.value)
    assert "node_heavy.wrl:2:" in str(info.value)


def test_lists_with_comments_and_hex_are_read_by_the_general_reader():
    root = parse("Coordinate3 { point [ 0 0 0, # ] in a comment\n 1 0 0 ] }\n"
                 "IndexedFaceSet { coordIndex [ 0x0, 01, 2, -1 ] }\n")
    co, ifs = root.children
    assert co.fields["point"].tolist() == [[0, 0, 0], [1, 0, 0]]
    assert ifs.fields["coordIndex"].tolist() == [0, 1, 2, -1]


# -- materials ------------------------------------------------------------------------------
def test_many_materials_are_numbered_in_the_traversal_order_and_shared():
    colours = [(0.1, 0.2, 0.3), (0.4, 0.5, 0.6), (0.1, 0.2, 0.3)]
    text = HEADER + "".join(BOX.replace("0.5 0.25 1", "%g %g %g" % c) for c in colours)
    scene = loads(text)
    assert [m.diffuse for m in scene.materials] == colours[:2]
    assert scene.triangle_material.tolist() == [0, 0, 1, 1, 0, 0]


# -- states shared until changed ------------------------------------------------------------
def test_a_state_change_after_a_shape_leaves_that_shape_as_it_was():
    scene = loads(HEADER + "Material { diffuseColor 1 0 0 } Cube {}\n"
                  "Material { diffuseColor 0 1 0 } Cube {}\n"
                  "Separator { Material { diffuseColor 0 0 1 } Translation { translation 5 0 0 }"
                  " Cube {} }\n"
                  "Cube {}\n"
                  "TransformSeparator { Material { diffuseColor 1 1 0 }"
                  " Translation { translation 0 9 0 } Cube {} }\n"
                  "Cube {}\n")
    colours = [scene.materials[m].diffuse for m in scene.triangle_material[::12].tolist()]
    assert colours == [(1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 1, 0), (1, 1, 0), (1, 1, 0)]
    centres = scene.positions[scene.triangles].reshape(6, 12 * 3, 3).mean(axis=1)
    assert np.allclose(centres, [[0, 0, 0], [0, 0, 0], [5, 0, 0], [0, 0, 0], [0, 9, 0],
                                 [0, 0, 0]])


@pytest.mark.parametrize("lists", [
    "[ 0, 1, -, 2, -1 ]",
    "[ 0, 1, 2, - ] } IndexedFaceSet { coordIndex [ 5, 6, 7 ]",      # before another list
    "[ 0, 1, + 2, -1 ]",
    "[ 0, 1, 2, " + "3, " * 3000 + "- 5 ]",                          # a list read alone
])
def test_a_sign_standing_alone_in_an_integer_list_is_an_error(lists):
    with pytest.raises(ParseError, match=r"node_heavy.wrl:2:\d+: expected an integer for "
                                         r"IndexedFaceSet.coordIndex, found '[-+]'"):
        parse("IndexedFaceSet { coordIndex " + lists + " }")


# -- block passes of the builder ------------------------------------------------------------
MATERIALS = [
    "Material { diffuseColor 0.5 0.25 1 shininess 0.3 }",
    "Material { }",
    "Material { diffuseColor [ 1 0 0, 0 1 0 ] transparency [ 0.5, 0.1 ] }",
    "Material { ambientColor [ ] diffuseColor [ ] specularColor [ ] emissiveColor 1 0 0 }",
    "Material { diffuseColor [ ] shininess [ ] }",
    "Material { diffuseColor -0 0.5 0.5 }",            # -0.0: shares the material of 0
    "Material { diffuseColor 0 0.5 0.5 }",
    "Material { diffuseColor 0.5 0.25 1 shininess 0.3 }",   # a repeat: shared
    "Material { emissiveColor 0.2 0.2 0.2 shininess 1e30 transparency 1 }",
]
BAD_MATERIALS = [
    "Material { diffuseColor 1.5 0 0 }",
    "Material { shininess -1 }",
    "Material { transparency [ 2 ] }",
]


def material_nodes(texts):
    root = parse("".join(texts))
    return [None] + root.children + root.children[:3]      # None: the default material


def numbered_one_by_one(nodes):
    b = Builder(WarningLog(), None)
    ids = [b._material(node, 0) for node in nodes]
    return ids, repr(b.materials), b.log.messages()


def numbered_as_block(nodes, before=()):
    b = Builder(WarningLog(), None)
    for node in before:                     # materials numbered earlier, one by one
        b._material(node, 0)
    ids = b._first_materials(nodes)
    return ids, repr(b.materials), b.log.messages()


@pytest.mark.parametrize("texts", [MATERIALS, MATERIALS + BAD_MATERIALS[:1],
                                   BAD_MATERIALS[1:] + MATERIALS])
def test_materials_read_as_a_block_are_numbered_as_one_by_one(texts):
    nodes = material_nodes(texts)
    assert numbered_as_block(nodes) == numbered_one_by_one(nodes)


def test_materials_read_as_a_block_after_others_share_theirs():
    nodes = material_nodes(MATERIALS)
    ids, materials, _ = numbered_as_block(nodes[4:], before=nodes[:4])
    all_ids, all_materials, _ = numbered_one_by_one(nodes)
    assert ids == all_ids[4:] and materials == all_materials


def mixed_world(n):
    """Face sets of one and of several materials, primitives, a face set with a bad index,
    given normals and mirrors, interleaved: the batch's materials are numbered in segments
    between the other shapes."""
    rng = np.random.default_rng(3)
    parts = []
    for k in range(n):
        colour = "%.3f %.3f %.3f" % tuple(rng.random(3))
        extra = ["", "MaterialBinding { value PER_FACE }\n", "Scale { scaleFactor -1 1 1 }\n",
                 "ShapeHints { creaseAngle 3 }\n"][k % 4]
        corners = rng.uniform(-1, 1, (4, 3)) + k
        points = ", ".join("%.4f %.4f %.4f" % tuple(p) for p in corners)
        parts.append(f"Separator {{ Material {{ diffuseColor [ {colour}, 0 0 1 ] }}\n{extra}"
                     f"Coordinate3 {{ point [ {points} ] }}\n"
                     "IndexedFaceSet { coordIndex [ 0, 1, 2, -1, 0, 2, 3, -1, 1, 3, 2 ] } }\n")
        if k % 5 == 2:
            parts.append(f"Separator {{ Material {{ diffuseColor {colour} }} Cube {{ }} }}\n")
        if k % 7 == 3:
            parts.append("Separator { Coordinate3 { point [ 0 0 0, 1 0 0, 0 1 0 ] }\n"
                         "IndexedFaceSet { coordIndex [ 0, 1, 2, -1, 0, 1, 9, -1 ] } }\n")
        if k % 9 == 4:
            parts.append("Separator { Normal { vector [ 0 0 1 ] } "
                         "NormalBinding { value OVERALL }\n"
                         "Coordinate3 { point [ 0 0 0, 1 0 0, 0 1 0 ] }\n"
                         "IndexedFaceSet { coordIndex [ 0, 1, 2, -1 ] } }\n")
    return HEADER + "".join(parts)


def scene_arrays(scene):
    return ([np.asarray(getattr(scene, k)).tobytes() for k in (
        "positions", "normals", "triangles", "triangle_material", "vertex_material",
        "triangle_cull")], repr(scene.materials), scene.warnings)


def test_a_scene_of_block_materials_is_that_of_one_by_one(monkeypatch):
    text = mixed_world(60)
    block = scene_arrays(loads(text))
    monkeypatch.setattr(Builder, "_material_rows", staticmethod(lambda nodes, entries=None: None))
    assert scene_arrays(loads(text)) == block


@pytest.mark.parametrize("hashed", [True, False])
def test_corners_shared_by_position_are_those_of_one_sort(monkeypatch, hashed):
    rng = np.random.default_rng(4)
    n = 5000
    positions = rng.integers(0, 300, n)
    # a few distinct normals a position, and some positions with more than the rounds
    normals = rng.integers(0, 3, (n, 3)).astype(float) + positions[:, None] % 2
    many = positions < 20
    normals[many, 0] = rng.integers(0, 4 * vrml_build.GROUP_ROUNDS, int(many.sum()))
    normals[::11, 1] = -0.0 * normals[::11, 1]       # -0.0 is 0.0
    np.add(normals, 0.0, out=normals)                # (as the builder gives them)
    materials = rng.integers(0, 2, n)
    if not hashed:                                   # every hash collides: the exact path
        monkeypatch.setattr(vrml_build, "_row_hash",
                            lambda columns: np.zeros(len(columns[0]), np.uint64))
    first, inverse = _first_seen_corners(positions, [normals, materials])
    key = np.column_stack([positions, normals, materials]).astype(float)
    ref_first, ref_inverse = _first_seen(np.ascontiguousarray(key).view(
        np.dtype((np.void, key.itemsize * key.shape[1]))).reshape(-1))
    assert np.array_equal(first, ref_first) and np.array_equal(inverse, ref_inverse)


def hinges_at_the_crease(n, angle, seed=5):
    """``n`` pairs of triangles, each pair sharing an edge and a corner at ``angle`` between
    their planes (to rounding: each pair turned and moved at random), apart."""
    rng = np.random.default_rng(seed)
    local = np.array([[0, 0, 0], [1, 0, 0], [0.5, -1, 0],
                      [0.5, np.cos(angle), np.sin(angle)]])
    q = rng.normal(size=(n, 3, 3))
    turns = np.linalg.qr(q)[0]                            # random rotations
    positions = (local[None] @ turns.transpose(0, 2, 1) + rng.uniform(-50, 50, (n, 1, 3)))
    tris = np.array([[0, 2, 1], [0, 1, 3]]) + 4 * np.arange(n)[:, None, None]
    return positions.reshape(-1, 3), tris.reshape(-1, 3)


def test_angles_at_the_crease_are_compared_alike_by_blocks_and_passes(monkeypatch):
    from clraster.scene import normals
    angle = 0.5
    positions, tris = hinges_at_the_crease(3000, angle)
    blocks = normals.crease_normals(positions, tris, angle)
    taken = np.abs(blocks[0::2, 0] - blocks[1::2, 0]).sum(axis=1) < 1e-9   # pair merged
    assert 0 < taken.sum() < len(taken)                   # both sides of the threshold
    monkeypatch.setattr(normals, "BLOCK_MAX_DEGREE", 0)   # every vertex by the passes
    passes = normals.crease_normals(positions, tris, angle)
    assert np.array_equal(blocks.view(np.uint64), passes.view(np.uint64))


@pytest.mark.parametrize("top", [1, 300, 1 << 16, 1 << 20, 1 << 40, 1 << 50])
def test_stable_order_is_numpys_stable_sort(top):
    from clraster.scene.normals import stable_order
    keys = np.random.default_rng(top % 97).integers(0, top, 20_000)
    assert np.array_equal(stable_order(keys), np.argsort(keys, kind="stable"))
    assert np.array_equal(stable_order(keys.astype(np.int32) if top < 1 << 31 else keys),
                          np.argsort(keys, kind="stable"))
