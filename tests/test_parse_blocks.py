"""Groups of simple leaves read by template (``Parser.simple_group``): the tree, the DEF
table, the census, warnings and errors are those of the token by token reading, which each
case here is also read by (``TEMPLATE_KEYS`` set to 0), for the shapes exporters write and
for bodies that differ from a template only in ways that must not be read as it."""
import numpy as np
import pytest

from clraster.errors import ParseError
from clraster.scene import vrml_parse
from clraster.scene.warnings_log import WarningLog

HEADER = "#VRML V1.0 ascii\n"


@pytest.fixture(autouse=True, params=["lists", "runs"])
def cuts(request, monkeypatch):
    """Every case both with bodies cut at their lists only (while a file has made few
    templates) and at their runs of number words too (from the first template on)."""
    if request.param == "runs":
        monkeypatch.setattr(vrml_parse, "RUN_CUTS_AFTER", 0)
    return request.param


def shape(i, points=8):
    """Exporter shape ``i``: a DEF'd Separator of ShapeHints, Material, Coordinate3 and an
    IndexedFaceSet, its numbers (and its name) depending on ``i``."""
    pts = ",\n".join(f"        {i}.{k:06d} {k}.500000 -{i % 7}.250000" for k in range(points))
    return (f"DEF Object_{i:05d} Separator {{\n"
            "  ShapeHints { vertexOrdering COUNTERCLOCKWISE creaseAngle 0.5 }\n"
            f"  Material {{\n    diffuseColor 0.{i:06d} 0.200000 0.300000\n"
            f"    shininess 0.{i % 10}\n  }}\n"
            f"  Coordinate3 {{\n    point [\n{pts},\n    ]\n  }}\n"
            f"  IndexedFaceSet {{\n    coordIndex [ 0, 1, 2, -1, {i % points}, 3, 1, -1 ]\n  }}\n"
            "}\n")


def dump(root):
    """Every node of the tree (shared ones once), with fields, values, dtypes, shapes and
    lines; and the census by node index."""
    seen, out, stack = {}, [], [root]
    while stack:
        n = stack.pop()
        if id(n) in seen:
            out.append(("use", seen[id(n)]))
            continue
        seen[id(n)] = len(seen)
        fields = []
        for k, v in n.fields.items():
            if isinstance(v, np.ndarray):
                fields.append((k, v.dtype.str, v.shape, v.tobytes()))
            else:
                fields.append((k, type(v).__name__, repr(v)))
        out.append((n.type, n.is_a, n.line, fields, len(n.children)))
        stack.extend(reversed(n.children))
    census = None if root.census is None else (root.census[0],
                                                [seen[id(s)] for s in root.census[1]])
    return out, census


def read(text, templates=True):
    """(parser, tree dump, warnings) or (parser, the ParseError's text, warnings)."""
    log = WarningLog()
    keys = vrml_parse.TEMPLATE_KEYS
    vrml_parse.TEMPLATE_KEYS = keys if templates else 0
    try:
        p = vrml_parse.Parser(text, "blocks.wrl", log)
        p.pos = text.find("\n")
        try:
            root = p.parse()
            p.resolve_is_a()
        except ParseError as e:
            return p, str(e), log.messages()
    finally:
        vrml_parse.TEMPLATE_KEYS = keys
    return p, (dump(root), sorted((k, v.type, v.line) for k, v in p.defs.items())), \
        log.messages()


def same_both_ways(text):
    """Read ``text`` both ways, check they agree; the templated parser."""
    p, tree, warnings = read(text)
    _, tree_tokens, warnings_tokens = read(text, templates=False)
    assert tree == tree_tokens
    assert warnings == warnings_tokens
    return p, tree, warnings


def used_templates(p):
    return [t for t in p.templates.values() if t is not None]


def test_exporter_shapes_share_one_template():
    text = HEADER + "Separator {\n" + "".join(shape(i) for i in range(200)) + "}\n"
    p, tree, warnings = same_both_ways(text)
    assert len(used_templates(p)) == 1 and not warnings
    (nodes, census), defs = tree
    assert census[0] == 2 + 200 * 5 and len(census[1]) == 200     # root, outer Separator
    assert ("Object_00199", "Separator", text[:text.index("DEF Object_00199")].count("\n") + 1) \
        in defs


def test_fields_values_dtypes_and_lines_match_token_reading():
    text = HEADER + "".join(shape(i, points=3 + i % 5) for i in range(50))
    p, tree, _ = same_both_ways(text)
    assert used_templates(p)
    sep = p.defs["Object_00007"]
    mat, coords, faces = sep.children[1], sep.children[2], sep.children[3]
    assert mat.fields["diffuseColor"].shape == (1, 3)
    assert mat.fields["diffuseColor"].dtype == np.float64
    assert mat.fields["shininess"].tolist() == [0.7]
    assert coords.fields["point"].shape == (3 + 7 % 5, 3)
    assert faces.fields["coordIndex"].dtype == np.int64
    assert sep.children[0].fields == {"vertexOrdering": "COUNTERCLOCKWISE", "creaseAngle": 0.5}
    assert coords.line == text[:text.index("Coordinate3", text.index("Object_00007"))] \
        .count("\n") + 1


@pytest.mark.parametrize("variant", [
    "Texture2 { wrapS CLAMP }",                   # a type word with digits differs
    "Coordinate3 { point [ 1 2 3 ] }",
    "ShapeHints { vertexOrdering 1 }",            # enum words with digits
    "ShapeHints { vertexOrdering 2 }",
    "PointLight { on 1 }",                        # booleans with digits, and a bad one
    "PointLight { on 0 }",
    "PointLight { on 2 }",
    "Cube { width 1_0 }",                         # what float() reads and numpy does not
    "Cube { width 1.5 }",
    "Material { diffuseColor 0.1 0.2 }",          # too few, too many words
    "Material { diffuseColor 0.1 0.2 0.3 0.4 }",
    "Material { diffuseColor [ 0.1 0.2 0.3, 0.4 ] }",
    "Material { diffuseColor [ 0.1 0.2 0.3 ] shininess [ 0x1F ] }",
    "Material { diffuseColor 0.1 0.2 0.3 shininess nan }",
    "IndexedFaceSet { coordIndex [ 0 1 2 -1 3 ] materialIndex 07 }",
    "IndexedFaceSet { coordIndex [ 0 1 2 -1 3 } ] }",   # odd characters inside a list
    'IndexedFaceSet { coordIndex [ 0 1 "2" ] }',
    "IndexedFaceSet { coordIndex [ 0 1 2 # ] }\n ] }",  # a comment inside a list
    "Material { diffuseColor 0.1 1.2.3 0.3 ambientColor [ 4..4 ] }",  # two bad values:
    "Material { ambientColor [ 0.1 4..4 ] diffuseColor 0.1 1.2.3 0.3 }",  # the first one
    "Material { shininess [ 0.1 ] diffuseColor 0.1 0.2 0.3 transparency [ 1-1 ] }",
    "IndexedFaceSet { coordIndex [ 0 1 2 ] coordIndex [ 4 5 ] }",   # a field twice
    "IndexedFaceSet { coordIndex [ 0 1 2 ] bogus 3 }",  # an unknown field: a warning
    "IndexedFaceSet { coordIndex [ 0 1 2.0 ] }",
    "IndexedFaceSet { coordIndex [ 0 1 2.5 ] }",
    "IndexedFaceSet { coordIndex [ 0 1 99999999999 ] }",
    "IndexedFaceSet { coordIndex [ - 1 ] }",
    "IndexedFaceSet { coordIndex [ ] }",
    "IndexedFaceSet { coordIndex [\n] }",
    "IndexedFaceSet { coordIndex[0,1,2]}",
    "DEF Object_00003 Material { }",              # a DEF inside, named as the group
    "USE Object_00001",
    "Separator { }",
    "WWWInline { bboxSize 1 1 1 }",               # drops the census
    "Info { string \"x\" }",
    'Info { string "two words" }',                # strings a template does not read
    'Info { string "a,b" }',
    'Info { string "a\\"b" }',
    'Info { string "a}b" }',
    'Info { string "a#b" }',
    'Info { string "" }',
    'Info { string bare }',
    'Info { string "x" string "y" }',
    'Texture2 { filename "t.png" wrapS "CLAMP" }',  # a quote in a field of another type
    'Texture2 { filename "t.png"x }',
    'WWWInline { name "in.wrl" }',                # a string that drops the census
    'Texture2 { filename "t\u00e9.png" }',
    "Bogus { a 1 }",
])
def test_bodies_near_a_template(variant):
    """Shapes made from one template, then one shape whose body differs from it in one
    leaf: read as the token by token reading reads it, and those after it still right."""
    shapes = [shape(i) for i in range(6)]
    odd = shape(6).replace("  IndexedFaceSet {", "  " + variant + "\n  IndexedFaceSet {", 1)
    text = HEADER + "".join(shapes[:4]) + odd + "".join(shapes[4:])
    p, tree, warnings = same_both_ways(text)
    assert used_templates(p)


def test_digits_changing_a_word_of_the_template():
    """Bodies equal but for digits: DEF names, enums with digits, floats, booleans come
    from each body, not from the first."""
    text = HEADER + "".join(
        f"Separator {{ DEF L{i} PointLight {{ on {i % 2} intensity 0.{i} }} "
        f"ShapeHints {{ vertexOrdering V{i} }} Cube {{ width {i}.5 }} }}\n" for i in range(10))
    p, tree, _ = same_both_ways(text)
    assert len(used_templates(p)) == 1
    assert [p.defs[f"L{i}"].fields["on"] for i in range(10)] == [bool(i % 2) for i in range(10)]
    assert p.defs["L7"].fields["intensity"] == 0.7


def textured_shape(i):
    """shape(i) with a Texture2 naming an image (its digits depending on ``i``) and an Info."""
    return shape(i).replace("  Material {", f'  Texture2 {{ filename "tex{i % 3}.png" '
                            f'wrapS CLAMP }}\n  Info {{ string "" }}\n  Material {{', 1)


def transformed_shape(i):
    """shape(i) under a Transform and with a Cube whose numbers differ from body to body
    in width and sign."""
    return shape(i).replace("  Material {", (
        f"  Transform {{ translation {(-1) ** i * i * 1.5:g} {i % 7 - 3}.5 {10 ** (i % 4)}\n"
        f"    rotation 0 1 0 {i / 7:.{i % 5}f} }}\n"
        f"  Cube {{ width {i + 0.25:g} height 2 }}\n  Material {{"), 1)


def test_bodies_whose_number_runs_differ_in_width_share_templates(cuts):
    text = HEADER + "".join(transformed_shape(i) for i in range(60))
    p, tree, warnings = same_both_ways(text)
    if cuts == "runs":
        assert len(used_templates(p)) <= 3 and p.template_hits >= 57
    t = p.defs["Object_00013"].children[1].fields
    assert t["translation"].tolist() == [-19.5, 3.5, 10.0] and t["rotation"][3] == 1.857


@pytest.mark.parametrize("odd", [
    "translation 1 2", "translation 1 2 3 4", "translation 1,2,3", "translation 1 2 3}",
    "translation 1.2.3 0 0", "translation 0x1F 0 0", "translation nan 0 0",
    "translation +.5 -.5e3 1E2", "scaleFactor 1 1 1 translation 1 2 3",
    "translation" + " 1" * 40,                  # longer than any run cut out
])
def test_a_run_unlike_the_template_runs(odd):
    """Bodies cut at their runs, then one whose run has another count of words, a
    separator, a bad or odd number, or a field more: read as token by token reads it."""
    shapes = [transformed_shape(i) for i in range(12)]
    i = shapes[9].index("translation")
    shapes[9] = shapes[9][:i] + odd + shapes[9][shapes[9].index("\n", i):]
    p, tree, warnings = same_both_ways(HEADER + "".join(shapes))


def test_a_name_starting_with_a_digit_is_no_run():
    text = HEADER + "".join(shape(i).replace(f"DEF Object_{i:05d}", f"DEF {i}x") if i % 2 else
                            transformed_shape(i) for i in range(20))
    p, tree, warnings = same_both_ways(text)


def using_shape(i, name):
    """shape(i) taking a shared Material: USE ``name`` in place of its own."""
    body = shape(i)
    start = body.index("  Material {")
    return body[:start] + f"  USE {name}\n" + body[body.index("  }\n", start) + 4:]


@pytest.mark.parametrize("odd", ["USE Mat_9", "DEF Mat_1 Material { }\n  USE Mat_1",
                                 "USE", "USE Mat_1 USE Mat_2"])
def test_bodies_using_shared_nodes(odd):
    """Bodies that USE a Material DEF'd before them (the name's digits differ from body to
    body; one name DEF'd again between them), then one whose USE names no node, DEFs the
    name it uses, lacks its name, or uses two: read as token by token reads them."""
    mats = "".join(f"DEF Mat_{k} Material {{ diffuseColor 0.{k} 0 0 }}\n" for k in range(3))
    shapes = [using_shape(i, f"Mat_{i % 3}") for i in range(12)]
    shapes[6] = "DEF Mat_2 Material { diffuseColor 0 0 1 }\n" + shapes[6]
    p, tree, warnings = same_both_ways(HEADER + mats + "".join(shapes))
    assert p.template_hits >= 10 and p.defs["Object_00008"].children[1] is p.defs["Mat_2"]
    shapes[9] = shapes[9].replace("USE Mat_0", odd, 1)
    same_both_ways(HEADER + mats + "".join(shapes))


def test_simple_strings_are_read_from_each_body_by_template():
    text = HEADER + "".join(textured_shape(i) for i in range(30))
    p, tree, warnings = same_both_ways(text)
    assert len(used_templates(p)) == 1 and not warnings
    assert [p.defs[f"Object_{i:05d}"].children[1].fields["filename"] for i in range(4)] == \
        ["tex0.png", "tex1.png", "tex2.png", "tex0.png"]
    assert p.defs["Object_00005"].children[2].fields["string"] == ""


@pytest.mark.parametrize("bad", ["1.2.3", "0x", "1e", "--1", "- 1"])
def test_bad_number_in_a_templated_list_names_its_line(bad):
    shapes = [shape(i) for i in range(300)]
    shapes[250] = shapes[250].replace("2.500000", bad, 1)
    text = HEADER + "".join(shapes)
    p, message, _ = same_both_ways(text)
    assert isinstance(message, str) and "Coordinate3.point" in message
    line = text[:text.index(bad, text.index("Object_00250"))].count("\n") + 1
    assert message.startswith(f"blocks.wrl:{line}:")


def test_template_bodies_lists_read_as_columns():
    """The bodies read by one template have their lists read together, a column per field:
    each body's points are a slice of one array."""
    text = HEADER + "".join(shape(i) for i in range(40))
    p, tree, _ = same_both_ways(text)
    points = [p.defs[f"Object_{i:05d}"].children[2].fields["point"] for i in range(40)]
    assert len({id(pt.base) for pt in points}) == 1
    assert points[7][3].tolist() == [7.000003, 3.5, -0.25]


@pytest.mark.parametrize("first", [False, True])
def test_template_columns_that_numpy_cannot_read_keep_file_order(first):
    """A hex index in one template's column and a bad number in another's: the column that
    fails sends every pending list, of both templates and of the token reading, to the
    list by list reading in file order, so the hex value is read and the first bad number
    is the one reported, wherever the columns stand."""
    shapes = [alternating(i) if i % 3 else shape(i) for i in range(60)]
    hex_at, bad_at = (10, 40) if first else (40, 10)
    shapes[hex_at] = shapes[hex_at].replace("-1", "0x1", 1)
    bad_text = shapes[bad_at].replace("]", "1.2.3 ]", 1)
    shapes[bad_at] = bad_text
    text = HEADER + "".join(shapes)
    p, message, _ = same_both_ways(text)
    line = text[:text.index("1.2.3")].count("\n") + 1
    assert isinstance(message, str) and message.startswith(f"blocks.wrl:{line}:")
    shapes[bad_at] = bad_text.replace("1.2.3 ", "")
    p, tree, _ = same_both_ways(HEADER + "".join(shapes))
    assert isinstance(tree, tuple)


def test_unclosed_group_after_templates():
    text = HEADER + "".join(shape(i) for i in range(20)) + shape(20)[:-2]
    _, message, _ = same_both_ways(text)
    assert "never closed" in message or "unexpected end of file" in message


def distinct_group(i):
    """A group whose body differs from that of group j != i beyond digits and lists."""
    return (f"Separator {{ DEF {'m' * (1 + i)} Material {{ diffuseColor 1 0 0 }} "
            f"Coordinate3 {{ point [ {' '.join(['1 2 3'] * (1 + i % 5))} ] }} Sphere {{ }} }}\n")


def test_groups_that_never_repeat_stop_being_tried():
    text = HEADER + "".join(distinct_group(i) for i in range(200))
    p, tree, warnings = same_both_ways(text)
    assert len(p.templates) == vrml_parse.TEMPLATE_MISSES + 1
    assert p.template_misses > p.template_hits


def test_more_bodies_than_the_template_cap():
    """Each body three times: templates are used, up to TEMPLATE_KEYS of them; the bodies
    beyond are read token by token, all alike."""
    n = vrml_parse.TEMPLATE_KEYS + 40
    text = HEADER + "".join(distinct_group(i) * 3 for i in range(n))
    p, tree, warnings = same_both_ways(text)
    assert len(p.templates) == vrml_parse.TEMPLATE_KEYS
    assert p.template_hits == 2 * vrml_parse.TEMPLATE_KEYS


@pytest.mark.parametrize("old, new", [("Coordinate3 {", "Coordinate4 {"),
                                      ("creaseAngle 0.5", "creaseAngle 0.5.5"),
                                      ("-1, 6, 3", "-1, 6 3")])
def test_one_body_equal_but_for_digits_that_matter(old, new):
    """A type word, a float or a separator changed in one body whose digit pattern still
    matches the template: an unknown node, an error, a list read as written."""
    shapes = [shape(i) for i in range(10)]
    shapes[6] = shapes[6].replace(old, new, 1)
    p, tree, warnings = same_both_ways(HEADER + "".join(shapes))
    assert used_templates(p)


def test_bodies_a_template_cannot_take_stop_being_tried():
    """Bodies of one template that it cannot take (a type word whose digits differ, a
    boolean of 2): read token by token, and after a few no longer tried."""
    good = "Separator { Coordinate3 { point [ 1 2 3 ] } }\n"
    text = HEADER + good * 3 + "Separator { Coordinate4 { point [ 1 2 3 ] } }\n" * 100
    p, tree, warnings = same_both_ways(text)
    assert warnings and p.template_hits == 2
    assert p.template_misses == vrml_parse.TEMPLATE_MISSES + 1
    text = HEADER + "Separator { PointLight { on 1 } }\n" + \
        "Separator { PointLight { on 2 } }\n" * 3
    p, message, _ = same_both_ways(text)
    assert "TRUE or FALSE" in message and p.template_hits == 0


def alternating(i):
    """Two templates in turn, as exporters write a ShapeHints every few shapes."""
    body = shape(i)
    return body if i % 3 else body.replace(
        "  ShapeHints { vertexOrdering COUNTERCLOCKWISE creaseAngle 0.5 }\n", "", 1)


@pytest.mark.parametrize("window", [64, 700, 1 << 20])
def test_bodies_across_the_digit_window(monkeypatch, window, cuts):
    """Bodies checked against the templates last used, their digits read through a window
    of the text: bodies that straddle its edge, or lie past it, are read alike."""
    monkeypatch.setattr(vrml_parse, "ZERO_WINDOW_CHARS", window)
    text = HEADER + "Separator {\n" + "".join(alternating(i) for i in range(60)) + "}\n"
    p, tree, warnings = same_both_ways(text)
    # (cut at runs from the first template on, the first kind of body has two: one made
    # before, one after)
    templates = 2 if cuts == "lists" else 3
    assert len(used_templates(p)) <= templates and p.template_hits >= 60 - templates
    assert not warnings


@pytest.mark.parametrize("old, new", [
    ("-1, 3, 1, -1 ]", "-1, 3, 1, -1 " + "7 " * 2100 + "]"),      # a list past the cap
    ("-1, 3, 1, -1 ]", "-1, 3, 1, -1 # ]\n ]"),                    # a comment in a list
    ("point [", "point [ 1 [ 2 3 ]"),                             # a bracket inside
    ("0.200000 0.300000", "0.200000 0.3000000"),                  # a digit more
    ("vertexOrdering", "vertexOrdering "),                        # a space more
    ("Object_", "Object_\u00e9"),                                 # text not ASCII
])
def test_bodies_near_the_template_last_used(old, new):
    """One body that the template used just before almost fits: read as the token by
    token reading reads it (or not by that template), and the bodies after it too."""
    shapes = [alternating(i) for i in range(12)]
    shapes[7] = shapes[7].replace(old, new, 1)
    p, tree, warnings = same_both_ways(HEADER + "".join(shapes))
    assert used_templates(p)


def test_list_never_closed_after_templates():
    text = HEADER + "".join(shape(i) for i in range(5)) + shape(5).split("-1, 5")[0]
    _, message, _ = same_both_ways(text)
    assert isinstance(message, str)
