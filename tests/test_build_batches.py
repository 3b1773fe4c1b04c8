"""The builder's walk and its batches of small shapes: the walk's groups of states (the
values a batch reads once per group), face sets triangulated together against the same
face sets built one by one, the material fields read by their bytes against the readers of
one node, and the cost of the walk and the batch growing with the number of shapes."""
import re
import time

import numpy as np
import pytest

import clraster
from clraster.scene import vrml_build
from clraster.scene.line_sets import LineSetBuilder
from clraster.scene.primitives import cone, cube, cylinder, sphere
from clraster.scene.vrml import loads
from clraster.scene.vrml_build import Builder, _joined
from clraster.scene.vrml_parse import parse_text
from clraster.scene.warnings_log import WarningLog

HEADER = "#VRML V1.0 ascii\n"
#: the fields of _State that a state's group stands for (all but material and coords)
GROUP_FIELDS = ("matrix", "normals", "normal_binding", "material_binding", "vertex_ordering",
                "shape_type", "crease_angle", "texture", "tex_coords", "tex_matrix", "lights",
                "identity", "font_style", "branch")


def random_world(seed, n_groups=12):
    """Separators, Groups, TransformSeparators, Switches, LODs and DEF/USE holding face
    sets (closed by a -1 or not, with bad indices, points past the device's range), cubes,
    line sets, and the state nodes between them: materials of one and of several entries,
    values that need a warning, bindings, hints, transforms (mirrors among them), lights,
    normals (every binding, normalIndex lists in and past range, NaN) and cameras."""
    rng = np.random.default_rng(seed)
    defs = []

    def shape():
        n = int(rng.integers(3, 8))
        points = rng.uniform(-5, 5, (n, 3)).round(3)
        if rng.random() < 0.05:
            points[0, 0] = 1e30
        out = ["Coordinate3 { point [ %s ] }" % ", ".join(" ".join(map(str, p))
                                                      for p in points)]
        r = rng.random()
        if r < 0.8:
            faces = []
            for _ in range(int(rng.integers(0, 4))):
                m = int(rng.integers(1, 6))
                if rng.random() < 0.6:
                    faces.append(", ".join(map(str, range(min(m + 2, n)))))
                else:
                    top = n + (1 if rng.random() < 0.1 else 0)
                    faces.append(", ".join(map(str, rng.integers(0, top, m))))
            ci = ", -1, ".join(faces) + (", -1" if faces and rng.random() < 0.6 else "")
            index = " materialIndex [ 0, 1, 2, 1 ]" if rng.random() < 0.1 else ""
            if rng.random() < 0.2:
                entries = rng.integers(-1, 5, int(rng.integers(1, 12)))
                index += " normalIndex [ %s ]" % ", ".join(map(str, entries))
            out.append(f"IndexedFaceSet {{ coordIndex [ {ci} ]{index} }}")
        elif r < 0.9:
            out.append("Cube { width %s }" % rng.choice(["1", "2", "0"]))
        else:
            out.append("IndexedLineSet { coordIndex [ 0, 1, 2, -1 ] }")
        return out

    def leaf():
        c = rng.random()
        if c < 0.35:
            colour = " ".join(map(str, rng.uniform(-0.2 if rng.random() < 0.1 else 0, 1, 3)
                                  .round(3)))
            if rng.random() < 0.1:
                colour = f"[ {colour}, 0.1 0.2 0.3, 0.4 0.5 0.6 ]"
            extra = rng.choice(["", " shininess 0.3", " transparency 0.5", " shininess nan",
                                " ambientColor [ ] diffuseColor [ ] specularColor [ ] "
                                "emissiveColor 1 0 0", " emissiveColor 0.5 0.5 0.5"])
            return f"Material {{ diffuseColor {colour}{extra} }}"
        if c < 0.45:
            return "ShapeHints { vertexOrdering %s shapeType %s creaseAngle %s }" % (
                rng.choice(["COUNTERCLOCKWISE", "CLOCKWISE", "UNKNOWN_ORDERING"]),
                rng.choice(["SOLID", "UNKNOWN_SHAPE_TYPE"]), rng.choice(["0.5", "1", "5"]))
        if c < 0.55:
            return str(rng.choice(["Translation { translation 1 2 3 }",
                                   "Scale { scaleFactor -1 1 1 }",
                                   "Rotation { rotation 0 1 0 0.5 }",
                                   "Scale { scaleFactor 2 3 1 }"]))
        if c < 0.65:
            return "MaterialBinding { value %s }" % rng.choice(
                ["PER_FACE", "OVERALL", "PER_VERTEX_INDEXED", "PER_PART"])
        if c < 0.7:
            return "DirectionalLight { direction 0 0 -1 }"
        if c < 0.73:
            vectors = rng.normal(size=(int(rng.integers(1, 7)), 3)).round(3)
            if rng.random() < 0.05:
                vectors[-1, 1] = np.nan
            binding = rng.choice(["DEFAULT", "OVERALL", "PER_PART", "PER_PART_INDEXED",
                                  "PER_FACE", "PER_FACE_INDEXED", "PER_VERTEX",
                                  "PER_VERTEX_INDEXED"])
            return "Normal { vector [ %s ] } NormalBinding { value %s }" % (
                ", ".join(" ".join(map(str, v)) for v in vectors), binding)
        if c < 0.75:
            return "PerspectiveCamera { position 0 0 10 }"
        return ""

    def group(depth):
        kids = []
        for _ in range(int(rng.integers(0, 6))):
            c = rng.random()
            if c < 0.45:
                kids.extend(shape())
            elif c < 0.75:
                kids.append(leaf())
            elif depth < 4:
                kind = str(rng.choice(["Separator", "Group", "TransformSeparator", "Switch",
                                       "LOD", "DEF"]))
                body = group(depth + 1)
                if kind == "Switch":
                    kids.append("Switch { whichChild %d %s }" % (rng.integers(-3, 2), body))
                elif kind == "LOD":
                    kids.append(f"LOD {{ range [ 5, 10 ] {body} }}")
                elif kind == "DEF":
                    defs.append(f"D{len(defs)}")
                    kids.append(f"DEF {defs[-1]} Separator {{ {body} }}")
                else:
                    kids.append(f"{kind} {{ {body} }}")
            elif defs:
                kids.append("USE " + str(rng.choice(defs)))
        return "\n".join(kids)

    return HEADER + "\n".join(f"Separator {{ {group(1)} }}" for _ in range(n_groups))


def walked(text):
    builder = Builder(WarningLog(), None)
    builder.traverse(parse_text(text, "/tmp/batches.wrl", builder.log))
    return builder


def scene_arrays(scene):
    """The scene's arrays, materials and kinds of warnings: a batch warns of its shapes'
    faces before the shapes built alone between them, and a kind of warning met again is
    counted on the first one's line, so lines and counts depend on that order."""
    kinds = {re.sub(r"[0-9]+", "#", w.split(": ", 1)[-1]) for w in scene.warnings}
    return ([b"none" if getattr(scene, k) is None else np.asarray(getattr(scene, k)).tobytes()
             for k in ("positions", "normals", "triangles", "triangle_material",
                       "vertex_material", "triangle_cull", "triangle_lights", "uv",
                       "triangle_texture")], repr(scene.materials), sorted(kinds))


# -- the walk's groups of states ----------------------------------------------------------
@pytest.mark.parametrize("seed", range(40))
def test_states_of_a_group_differ_in_material_and_coords_only(seed):
    builder = walked(random_world(seed))
    first = {}
    for _, st in builder.records + builder.line_records:
        other = first.setdefault(st.group, st)
        for name in GROUP_FIELDS:
            a, b = getattr(st, name), getattr(other, name)
            assert a is b or (type(a) is not np.ndarray and a == b), (seed, name)


def test_a_state_changed_in_a_transform_separator_leaves_it_in_another_group():
    # the hints set inside stay after it (the matrix alone is restored)
    text = HEADER + ("Separator { Coordinate3 { point [ 0 0 0, 1 0 0, 0 1 0 ] }\n"
                     "IndexedFaceSet { coordIndex [ 0, 1, 2, -1 ] }\n"
                     "TransformSeparator { Translation { translation 1 0 0 }\n"
                     "  ShapeHints { vertexOrdering CLOCKWISE } }\n"
                     "IndexedFaceSet { coordIndex [ 0, 1, 2, -1 ] } }\n")
    (_, before), (_, after) = walked(text).records
    assert before.group != after.group
    assert after.vertex_ordering == "CLOCKWISE" and after.identity
    assert loads(text).triangles.tolist() == [[0, 1, 2], [3, 5, 4]]


# -- face sets together and one by one --------------------------------------------------------
def built_both_ways(monkeypatch, text):
    """Load ``text``, then again with every face set going the way of one that cannot join
    the batch (built alone): the same arrays, materials and kinds of warnings."""
    together = scene_arrays(loads(text, "/tmp/batches.wrl"))
    monkeypatch.setattr(Builder, "_batch_face_sets",
                        lambda self, batch, groups=None, lists=None: (None, batch))
    assert scene_arrays(loads(text, "/tmp/batches.wrl")) == together


def random_face_set(rng, points=(3, 9), faces=(1, 5), far=0.05, flat=0.0):
    """(point list, coordIndex list) texts of a random face set: faces of 3 or more of its
    points; ``far``: the chance of a point past MAX_COORDINATE (its faces dropped), ``flat``:
    of a face set without a triangle."""
    n = int(rng.integers(*points))
    coords = rng.uniform(-5, 5, (n, 3)).round(3)
    if rng.random() < far:
        coords[0, 0] = 1e39
    lists = [", ".join(map(str, rng.permutation(n)[:int(rng.integers(3, n + 1))]))
             for _ in range(int(rng.integers(*faces)))]
    if rng.random() < flat:
        lists = ["0, 1"]
    return ", ".join(" ".join(map(str, p)) for p in coords), ", -1, ".join(lists)


@pytest.mark.parametrize("seed", range(40))
def test_a_batch_of_face_sets_is_those_face_sets_built_one_by_one(monkeypatch, seed):
    text = random_world(seed)
    built_both_ways(monkeypatch, text)


def normals_world(seed, n_shapes=60, clockwise=False):
    """Separators of face sets, most with a Normal node of every binding (normalIndex
    lists in and past range, NaN values, more or fewer normals than needed), under
    transforms whose normal matrix is the identity (none, a translation) or not (a
    rotation, a non-uniform scale, a mirror), with and without ShapeHints (with
    ``clockwise``: all wound clockwise, no mirror), and shapes without normals between
    them."""
    rng = np.random.default_rng(seed)
    parts = []
    for _ in range(n_shapes):
        points, faces = random_face_set(rng)
        n = points.count(",") + 1
        body = [str(rng.choice(["", "Translation { translation 1 -2 3 }",
                                "Rotation { rotation 0 1 1 0.7 }",
                                "Scale { scaleFactor 2 0.5 1 }"]
                               + ([] if clockwise else ["Scale { scaleFactor -1 1 1 }"]))),
                "ShapeHints { vertexOrdering CLOCKWISE }" if clockwise else
                str(rng.choice(["", "ShapeHints { vertexOrdering CLOCKWISE }",
                                "ShapeHints { vertexOrdering COUNTERCLOCKWISE "
                                "shapeType SOLID creaseAngle 1 }"])),
                "Material { diffuseColor %.3f %.3f %.3f }" % tuple(rng.random(3)),
                "Coordinate3 { point [ %s ] }" % points]
        index = ""
        if rng.random() < 0.8:
            vectors = rng.normal(size=(int(rng.integers(1, n + 3)), 3)).round(3)
            if rng.random() < 0.05:
                vectors[int(rng.integers(len(vectors))), 0] = np.nan
            body.append("Normal { vector [ %s ] }" % ", ".join(" ".join(map(str, v))
                                                             for v in vectors))
            body.append("NormalBinding { value %s }" % rng.choice(
                ["DEFAULT", "OVERALL", "PER_PART", "PER_PART_INDEXED", "PER_FACE",
                 "PER_FACE_INDEXED", "PER_VERTEX", "PER_VERTEX_INDEXED"]))
            if rng.random() < 0.5:
                top = len(vectors) + (1 if rng.random() < 0.1 else 0)
                entries = rng.integers(0, top, int(rng.integers(1, 4 * n)))
                index = " normalIndex [ %s ]" % ", ".join(map(str, entries))
        body.append(f"IndexedFaceSet {{ coordIndex [ {faces} ]{index} }}")
        parts.append("Separator { %s }" % "\n".join(body))
    return HEADER + "\n".join(parts)


@pytest.mark.parametrize("seed,clockwise", [(s, s % 4 == 3) for s in range(12)])
def test_face_sets_with_given_normals_in_a_batch_are_those_built_one_by_one(monkeypatch,
                                                                           seed, clockwise):
    text = normals_world(seed, clockwise=clockwise)
    built_both_ways(monkeypatch, text)


def textures_world(seed, n_shapes=60, clockwise=False):
    """Separators of face sets, most with a Texture2 (one of two inline images), with
    TextureCoordinate2 points (through a textureCoordIndex in and past range, or by
    coordinate index) or the default coordinates of the bounding box, a Texture2Transform
    (none, one near the identity, a rotation and scale, one past the device's range),
    given normals or not, wound either way (with ``clockwise``: all clockwise, no mirror),
    some without a triangle, and untextured shapes between them."""
    rng = np.random.default_rng(seed)
    images = ["image 2 1 3 0xff0000 0x00ff00", "image 1 2 1 0x40 0xc0"]
    parts = []
    for _ in range(n_shapes):
        points, faces = random_face_set(rng, flat=0.1)
        n = points.count(",") + 1
        body = ["ShapeHints { vertexOrdering CLOCKWISE }" if clockwise else
                str(rng.choice(["", "Scale { scaleFactor -1 1 1 }",
                                "ShapeHints { vertexOrdering CLOCKWISE }"])),
                "Material { diffuseColor %.3f %.3f %.3f }" % tuple(rng.random(3)),
                "Coordinate3 { point [ %s ] }" % points]
        index = ""
        if rng.random() < 0.85:
            body.append("Texture2 { %s }" % rng.choice(images))
            body.append(str(rng.choice(
                ["", "", "Texture2Transform { rotation 1e-12 }",
                 "Texture2Transform { rotation 0.7 scaleFactor 2 0.5 translation 0.1 0 }",
                 "Texture2Transform { scaleFactor 1e39 1 }"])))
            if rng.random() < 0.6:
                uv = rng.uniform(-1, 2, (int(rng.integers(1, n + 2)), 2)).round(3)
                body.append("TextureCoordinate2 { point [ %s ] }"
                            % ", ".join(" ".join(map(str, p)) for p in uv))
                if rng.random() < 0.5:
                    entries = rng.integers(-1, len(uv) + 2, int(rng.integers(1, 4 * n)))
                    index = " textureCoordIndex [ %s ]" % ", ".join(map(str, entries))
        if rng.random() < 0.3:
            body.append("Normal { vector [ 0 0 1, 0 1 0 ] } NormalBinding { value PER_FACE }")
        body.append(f"IndexedFaceSet {{ coordIndex [ {faces} ]{index} }}")
        parts.append("Separator { %s }" % "\n".join(body))
    return HEADER + "\n".join(parts)


@pytest.mark.parametrize("seed,clockwise", [(s, s % 4 == 3) for s in range(12)])
def test_textured_face_sets_in_a_batch_are_those_built_one_by_one(monkeypatch, seed,
                                                                  clockwise):
    text = textures_world(seed, clockwise=clockwise)
    built_both_ways(monkeypatch, text)


def primitives_world(seed, n_shapes=80):
    """Cubes, Spheres, Cones and Cylinders (all parts or some) of sizes drawn from a few
    and of random ones, with materials of one entry or several (bound OVERALL or
    PER_PART), under translations, rotations, scales and mirrors, some textured, some
    past the device's range."""
    rng = np.random.default_rng(seed)
    parts = []
    for _ in range(n_shapes):
        kind = str(rng.choice(["Cube", "Sphere", "Cone", "Cylinder"]))
        size = lambda: str(rng.choice(["1", "2.5", "%.4f" % rng.uniform(0.1, 3)]))
        fields = {"Cube": f"width {size()} height {size()} depth {size()}",
                  "Sphere": f"radius {size()}",
                  "Cone": f"bottomRadius {size()} height {size()}",
                  "Cylinder": f"radius {size()} height {size()}"}[kind]
        if kind in ("Cone", "Cylinder") and rng.random() < 0.3:
            fields += " parts %s" % rng.choice(["SIDES", "BOTTOM", "(SIDES | TOP)"])
        body = [str(rng.choice(["", "Translation { translation 1 -2 3 }",
                                "Rotation { rotation 0 1 1 0.7 }",
                                "Scale { scaleFactor 2 0.5 1 }",
                                "Scale { scaleFactor -1 1 1 }",
                                "Scale { scaleFactor 1e38 1e38 1e38 }"],
                               p=[0.3, 0.3, 0.1, 0.1, 0.15, 0.05])),
                "Material { diffuseColor %s }" % (
                    "%.3f %.3f %.3f" % tuple(rng.random(3)) if rng.random() < 0.7 else
                    "[ 1 0 0, 0 1 0, 0 0 1 ]"),
                "MaterialBinding { value %s }" % rng.choice(["OVERALL", "PER_PART"])]
        if rng.random() < 0.15:
            body.append("Texture2 { image 2 1 3 0xff0000 0x00ff00 }")
        body.append(f"{kind} {{ {fields} }}")
        parts.append("Separator { %s }" % "\n".join(body))
    return HEADER + "\n".join(parts)


@pytest.mark.parametrize("seed", range(8))
def test_primitives_grouped_across_sizes_and_materials_are_those_built_alone(monkeypatch,
                                                                            seed):
    text = primitives_world(seed)
    together = scene_arrays(loads(text, "/tmp/batches.wrl"))
    # each use its own group, each size tessellated by its own call
    monkeypatch.setattr(Builder, "_primitive_group_key", lambda self, use: (use.chunk,))
    kinds = {"Cube": cube, "Sphere": sphere}
    monkeypatch.setattr(Builder, "_tessellated", lambda self, key: vrml_build._Mesh(
        key, *(kinds[key[0]](*key[1]) if key[0] in kinds else
               {"Cone": cone, "Cylinder": cylinder}[key[0]](*key[1], key[2]))))
    assert scene_arrays(loads(text, "/tmp/batches.wrl")) == together


def test_textured_face_sets_without_triangles_in_a_batch(monkeypatch):
    # the only shape taking the default texture coordinates makes no triangle
    text = HEADER + (
        "Texture2 { image 1 1 1 0x80 }\n"
        "Separator { Coordinate3 { point [ 0 0 0, 1 0 0, 0 1 0 ] }\n"
        "  TextureCoordinate2 { point [ 0 0, 1 0, 0 1 ] }\n"
        "  IndexedFaceSet { coordIndex [ 0, 1, 2, -1 ] } }\n"
        "Separator { Coordinate3 { point [ 0 0 0, 1 0 0, 0 1 0 ] }\n"
        "  IndexedFaceSet { coordIndex [ 0, 1, -1 ] } }\n")
    built_both_ways(monkeypatch, text)


def transformed_world(seed, n_shapes=60):
    """Separators of face sets of 4 to 6 points (many of the same count), each under a
    MatrixTransform of full-precision random values: products whose rounding a change in
    how they are computed would show."""
    rng = np.random.default_rng(seed)
    parts = []
    for _ in range(n_shapes):
        n = int(rng.integers(4, 7))
        m = np.eye(4)
        m[:3, :3] = rng.normal(size=(3, 3))
        m[3, :3] = rng.normal(size=3) * 10
        points = rng.normal(size=(n, 3)) * 5
        parts.append("Separator { MatrixTransform { matrix %s }\n"
                     "Coordinate3 { point [ %s ] }\n"
                     "IndexedFaceSet { coordIndex [ %s, -1 ] } }"
                     % (" ".join("%.17g" % v for v in m.reshape(-1)),
                        ", ".join(" ".join("%.17g" % v for v in p) for p in points),
                        ", ".join(map(str, range(n)))))
    return HEADER + "\n".join(parts)


@pytest.mark.parametrize("seed", range(4))
def test_face_sets_under_transforms_in_a_batch_are_those_built_one_by_one(monkeypatch,
                                                                         seed):
    text = transformed_world(seed)
    built_both_ways(monkeypatch, text)


def lines_world(seed, n_shapes=80):
    """IndexedLineSets of one material and unlit (what is built in runs), with bad
    indices, points past the device's range, polylines of one point, no segment at all,
    textures and lights, under transforms; between them PointSets, line sets with given
    normals or per-part materials (built one by one), and face sets."""
    rng = np.random.default_rng(seed)
    parts = []
    for _ in range(n_shapes):
        n = int(rng.integers(1, 7))
        points = rng.normal(size=(n, 3)).round(4) * 3
        if rng.random() < 0.05:
            points[-1, 2] = 1e39
        body = [str(rng.choice(["", "Translation { translation 1 -2 3 }",
                                "MatrixTransform { matrix 0.6 0.8 0 0 -0.8 0.6 0 0 "
                                "0 0 1 0 1 2 3 1 }", "Scale { scaleFactor 2 1 0.5 }"])),
                "Material { diffuseColor %s }" % (
                    "%.3f %.3f %.3f" % tuple(rng.random(3)) if rng.random() < 0.8 else
                    "[ 1 0 0, 0 1 0 ]"),
                str(rng.choice(["", "", "MaterialBinding { value PER_PART }",
                                "DirectionalLight { direction 0 0 -1 }",
                                "Texture2 { image 1 1 1 0x80 }",
                                "Normal { vector [ 0 0 1 ] } NormalBinding { value OVERALL }"])),
                "Coordinate3 { point [ %s ] }" % ", ".join(" ".join(map(str, p))
                                                      for p in points)]
        r = rng.random()
        if r < 0.8:
            entries = rng.integers(-1, n + (1 if rng.random() < 0.1 else 0),
                                   int(rng.integers(0, 9)))
            body.append("IndexedLineSet { coordIndex [ %s ] }" % ", ".join(map(str, entries)))
        elif r < 0.9:
            body.append("PointSet { }")
        else:
            body.append("IndexedFaceSet { coordIndex [ 0, 1, 2, -1 ] }")
        parts.append("Separator { %s }" % "\n".join(body))
    return HEADER + "\n".join(parts)


def line_arrays(scene):
    return scene_arrays(scene) + ([np.asarray(getattr(scene, k)).tobytes() for k in (
        "lines", "line_material", "line_lit", "line_lights", "points", "point_material")],)


@pytest.mark.parametrize("seed", range(8))
def test_line_sets_built_in_runs_are_those_built_one_by_one(monkeypatch, seed):
    text = lines_world(seed)
    together = line_arrays(loads(text, "/tmp/batches.wrl"))
    monkeypatch.setattr(LineSetBuilder, "_plain", lambda self, st: False)
    assert line_arrays(loads(text, "/tmp/batches.wrl")) == together


def face_materials_world(seed, n_shapes=60):
    """Face sets with Materials of several entries under every MaterialBinding (more faces
    or corners than entries, or fewer; materialIndex lists in and past range, negative, a
    lone -1), a Material DEF'd once and USE'd by later shapes, values that need a warning,
    and shapes of one material, or without a triangle, between them."""
    rng = np.random.default_rng(seed)
    parts = ["DEF Shared Material { diffuseColor [ 1 0 0, 0 1 0, 0 0 1 ] }"]
    for _ in range(n_shapes):
        points, faces = random_face_set(rng, points=(3, 7), faces=(1, 6), far=0.0, flat=0.05)
        k = int(rng.integers(1, 6))
        colours = ", ".join("%.3f %.3f %.3f" % tuple(rng.random(3)) for _ in range(k))
        if rng.random() < 0.05:
            colours += ", 2 0 0"                 # clamped, with a warning
        material = str(rng.choice([f"Material {{ diffuseColor [ {colours} ] }}",
                                   f"Material {{ diffuseColor [ {colours} ] "
                                   "shininess [ 0.1, 0.9 ] }", "USE Shared", ""],
                                  p=[0.55, 0.2, 0.15, 0.1]))
        binding = str(rng.choice(["PER_FACE", "PER_PART", "OVERALL", "PER_VERTEX",
                                  "PER_FACE_INDEXED", "PER_PART_INDEXED",
                                  "PER_VERTEX_INDEXED"], p=[0.3, 0.2, 0.1, 0.1, 0.1, 0.1, 0.1]))
        index = ""
        if rng.random() < 0.6:                   # in and past range, negative, a lone -1
            entries = rng.integers(-2, 7, int(rng.integers(1, 12)))
            index = " materialIndex [ %s ]" % ", ".join(map(str, entries))
        elif rng.random() < 0.2:
            index = " materialIndex [ -1 ]"
        parts.append("Separator { %s MaterialBinding { value %s }\n"
                     "Coordinate3 { point [ %s ] }\n"
                     "IndexedFaceSet { coordIndex [ %s ]%s } }"
                     % (material, binding, points, faces, index))
    return HEADER + "\n".join(parts)


@pytest.mark.parametrize("seed", range(8))
def test_corner_materials_in_a_batch_are_those_made_one_by_one(monkeypatch, seed):
    text = face_materials_world(seed)
    built_both_ways(monkeypatch, text)


def boxes(n, closed=True, every=1):
    """``n`` Separators of a Material, Coordinate3 and a 6-quad IndexedFaceSet, as
    exporters write them; ``closed``: each coordIndex ends with a -1; a ShapeHints in every
    ``every``-th one."""
    rng = np.random.default_rng(n)
    corners = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], float)
    quads = "0, 1, 3, 2, -1, 4, 6, 7, 5, -1, 0, 4, 5, 1, -1, 1, 5, 7, 3, -1, " \
            "3, 7, 6, 2, -1, 2, 6, 4, 0" + (", -1" if closed else "")
    parts = []
    for k in range(n):
        points = ", ".join("%.4f %.4f %.4f" % tuple(p)
                           for p in corners * rng.uniform(0.5, 2) + rng.uniform(-9, 9, 3))
        hints = "ShapeHints { vertexOrdering COUNTERCLOCKWISE shapeType SOLID }\n" \
            if k % every == 0 else ""
        parts.append(f"DEF Box{k} Separator {{ {hints}"
                     "Material { diffuseColor %.3f %.3f %.3f shininess 0.3 }\n"
                     % tuple(rng.random(3)) +
                     f"Coordinate3 {{ point [ {points} ] }}\n"
                     f"IndexedFaceSet {{ coordIndex [ {quads} ] }} }}\n")
    return HEADER + "".join(parts)


@pytest.mark.parametrize("closed", [True, False])
def test_boxes_closed_by_their_own_separator_are_triangulated_as_one_by_one(monkeypatch,
                                                                           closed):
    text = boxes(50, closed, every=10)
    scene = loads(text)
    assert scene.n_triangles == 50 * 12 and len(scene.materials) == 50
    built_both_ways(monkeypatch, text)


def test_the_budget_pass_hands_the_batch_the_coordinate_indices_it_joined():
    builder = walked(boxes(20))
    shapes, cis, lengths, joined = builder._face_set_lists
    assert [s for s, _ in builder.records] == list(shapes)
    assert lengths.tolist() == [30] * 20
    assert np.array_equal(joined, np.concatenate(cis))


# -- material fields by their bytes ------------------------------------------------------------
MATERIAL_TEXTS = [
    "Material { diffuseColor 0.5 0.25 1 shininess 0.3 }",
    "Material { }",
    "Material { diffuseColor [ 0.1 0.2 0.3, 0.4 0.5 0.6 ] transparency [ 0.5, 0.2 ] }",
    "Material { ambientColor [ ] diffuseColor [ ] specularColor [ ] emissiveColor 1 0 1 }",
    "Material { specularColor 1 1 1 emissiveColor 0 0.5 0 shininess 0 transparency 1 }",
]


def material_nodes(texts):
    root = parse_text(HEADER + "\n".join(texts), "/tmp/materials.wrl", WarningLog())
    return root.children


def rows_one_by_one(nodes):
    """(nodes, 14) of what material_id makes of entry 0 of each node."""
    builder = Builder(WarningLog(), None)
    rows = []
    for node in nodes:
        m = builder.materials[builder.material_id(node, 0)]
        rows.append([*m.ambient, *m.diffuse, *m.specular, *m.emissive, m.shininess,
                     m.transparency])
    return np.array(rows)


@pytest.mark.parametrize("picks", [[0] * 5, [1] * 4, [0, 1] * 3, [2, 0, 2], [3, 0, 4],
                                   [4, 4, 1], [0, 1, 2, 3, 4] * 2])
def test_material_rows_are_the_values_of_material_id(picks):
    nodes = material_nodes([MATERIAL_TEXTS[i] for i in picks])
    assert np.array_equal(Builder._material_rows(nodes), rows_one_by_one(nodes))


def test_material_rows_of_values_that_are_not_parser_arrays_are_read_one_by_one():
    nodes = material_nodes(MATERIAL_TEXTS[:1] * 3)
    nodes[1].fields["diffuseColor"] = np.array([[0.5, 0.5, 0.5, 0.5, 0.5, 0.5]])[:, ::2]
    assert np.array_equal(Builder._material_rows(nodes), rows_one_by_one(nodes))
    nodes[2].fields["shininess"] = [0.5]                  # a list: not the parser's array
    assert np.array_equal(Builder._material_rows(nodes), rows_one_by_one(nodes))
    nodes[2].fields["shininess"] = np.array([1], np.int64)
    assert Builder._material_rows(nodes) is None


@pytest.mark.parametrize("bad", ["diffuseColor 2 0 0", "shininess nan", "transparency -1"])
def test_material_rows_of_a_value_needing_a_warning_are_refused(bad):
    nodes = material_nodes([MATERIAL_TEXTS[0], f"Material {{ {bad} }}"])
    assert Builder._material_rows(nodes) is None


def test_joined_arrays_are_those_of_concatenate():
    rng = np.random.default_rng(5)
    parts = [rng.random((int(k), 3)) for k in rng.integers(0, 9, 50)]
    assert np.array_equal(_joined(parts, np.float64, 3 * sum(map(len, parts))),
                          np.concatenate(parts).reshape(-1))
    strided = [np.arange(12.0).reshape(4, 3)[::2]] + parts[:3]
    out = _joined(strided, np.float64, 3 * sum(map(len, strided)))
    assert np.array_equal(out, np.concatenate(strided).reshape(-1)) and out.flags.writeable
    assert len(_joined([], np.int64, 0)) == 0


# -- cost ----------------------------------------------------------------------------------
def build_seconds(text, runs=3):
    """Best CPU seconds of the builder's walk and batch (not the parse) over ``runs``."""
    root = parse_text(text, "/tmp/boxes.wrl", WarningLog())
    best = np.inf
    for _ in range(runs):
        builder = Builder(WarningLog(), None)
        start = time.thread_time()
        builder.traverse(root)
        with np.errstate(all="ignore"):
            builder._blocks()
        best = min(best, time.thread_time() - start)
    return best


def test_walk_and_batch_grow_linearly_with_the_shapes():
    small, large = build_seconds(boxes(300, every=10)), build_seconds(boxes(3000, every=10))
    assert large / small < 20, (small, large)


def test_the_batch_reads_states_once_per_group(monkeypatch):
    # 200 shapes in 21 groups (the first state's, and those of a ShapeHints in every tenth
    # Separator): the light mask is worked out 21 times, not 200
    calls = []
    light_mask = Builder._light_mask

    def counted(self, st):
        calls.append(st.group)
        return light_mask(self, st)
    monkeypatch.setattr(Builder, "_light_mask", counted)
    builder = walked(boxes(200, every=10))
    with np.errstate(all="ignore"):
        builder._blocks()
    assert len(calls) == len(set(calls)) == 21
    assert vrml_build._Groups([st for _, st in builder.records]).of.max() == 20


# -- the triangle budget of a tree the budget pass counted ------------------------------------
QUAD = ("Separator { Coordinate3 { point [ 0 0 0, 1 0 0, 1 1 0, 0 1 0 ] }\n"
        "  IndexedFaceSet { coordIndex [ 0, 1, 2, 3, -1 ] } }\n")
LINES = ("Separator { Coordinate3 { point [ 0 0 0, 1 0 0, 1 1 0 ] }\n"
         "  IndexedLineSet { coordIndex [ 0, 1, 2, -1 ] } }\n")
TEXT = 'Separator { AsciiText { string "hi" } }\n'


def budget_error(text, max_triangles):
    with pytest.raises(clraster.BudgetError) as error:
        loads(text, max_triangles=max_triangles)
    return re.search(r"up to (\d+) triangles", str(error.value)).group(1)


def test_shapes_after_lines_count_against_the_budget_with_them():
    # the budget pass bounds the 5 quads (10 triangles); the walk adds the 2 segments
    text = HEADER + QUAD * 3 + LINES + QUAD * 2
    assert budget_error(text, 11) == "12"
    assert loads(text, max_triangles=14).n_lines == 2


def test_shapes_after_text_count_against_the_budget_with_it():
    text_triangles = loads(HEADER + TEXT).n_triangles
    if not text_triangles:
        pytest.skip("no font to lay out text with")
    text = HEADER + QUAD * 3 + TEXT + QUAD * 2
    at_text = 6 + text_triangles
    assert budget_error(text, at_text - 1) == str(at_text)
    assert budget_error(text, at_text) == str(at_text + 2)   # at the quad after the text
    assert loads(text, max_triangles=at_text + 4).n_triangles == at_text + 4
