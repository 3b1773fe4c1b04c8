"""The builder's cost grows linearly with the file: 10x the shapes, transforms or nesting
costs about 10x the time (not 100x).  The trees are made directly (no parsing: its cost is
the parser's), and only the build (traversal and scene) is timed, in this thread's CPU
seconds (the build is single-threaded; process time would count idle OpenCL and BLAS
threads left by earlier tests)."""
import time

import numpy as np

from clraster.limits import DEFAULT_LIMITS
from clraster.scene.vrml_build import Builder
from clraster.scene.vrml_parse import Node
from clraster.scene.warnings_log import WarningLog

CUBE_CORNERS = np.array([(x, y, z) for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
CUBE_INDEX = np.array([0, 1, 3, 2, -1, 4, 6, 7, 5, -1, 0, 4, 5, 1, -1,
                       2, 3, 7, 6, -1, 0, 2, 6, 4, -1, 1, 5, 7, 3, -1], np.int64)


def node(kind, children=(), **fields):
    return Node(type=kind, fields=fields, children=list(children), filename="gen.wrl")


def exporter_world(n_shapes):
    """``n_shapes`` Separators as exporters write them: Material, Coordinate3 of 8 points
    and an IndexedFaceSet of 6 quads each."""
    rng = np.random.default_rng(1)
    shapes = [node("Separator", [
        node("Material", diffuseColor=rng.random((1, 3))),
        node("Coordinate3", point=CUBE_CORNERS + rng.uniform(-100, 100, 3)),
        node("IndexedFaceSet", coordIndex=CUBE_INDEX.copy())]) for _ in range(n_shapes)]
    return node("Separator", shapes)


def shapes_between_primitives(n_shapes):
    """Exporter boxes with a Cube after every other one, some boxes of a Material per face:
    the boxes' materials are numbered in segments between the Cubes'."""
    rng = np.random.default_rng(2)
    shapes = []
    for k in range(n_shapes):
        face_colours = k % 3 == 0
        shapes.append(node("Separator", [
            node("Material", diffuseColor=rng.random((6 if face_colours else 1, 3))),
            node("MaterialBinding", value="PER_FACE" if face_colours else "OVERALL"),
            node("Coordinate3", point=CUBE_CORNERS + rng.uniform(-100, 100, 3)),
            node("IndexedFaceSet", coordIndex=CUBE_INDEX.copy())]))
        if k % 2:
            shapes.append(node("Separator", [node("Material", diffuseColor=rng.random((1, 3))),
                                             node("Cube")]))
    return node("Separator", shapes)


def flat_translations(n):
    return node("Separator", [node("Translation", translation=np.array([i % 7, 0.5, 0.0]))
                              for i in range(n)] + [node("Cube")])


def nested_separators(depth):
    inner = node("Cube")
    for _ in range(depth):
        inner = node("Separator", [inner])
    return node("Separator", [inner])


def build_seconds(root, repeats=2):
    """Best CPU time of building ``root`` (traversal and scene); the scene too."""
    best = float("inf")
    for _ in range(repeats):
        log = WarningLog()
        t = time.thread_time()
        b = Builder(log, lambda path: None, DEFAULT_LIMITS)
        b.traverse(root)
        scene = b.scene("gen")
        best = min(best, time.thread_time() - t)
    return best, scene


def assert_linear(make, small, repeats=2):
    t1, s1 = build_seconds(make(small), repeats)
    t10, s10 = build_seconds(make(10 * small), repeats)
    # linear: ~10x; quadratic growth would be ~100x.  Small inputs carry fixed costs, so
    # the ratio may come out below 10.
    assert t10 / max(t1, 1e-3) < 25, (t1, t10)
    return s1, s10


def test_many_small_shapes_build_in_linear_time():
    s1, s10 = assert_linear(exporter_world, 300)
    assert s1.n_triangles == 300 * 12 and s10.n_triangles == 3000 * 12
    assert len(s10.materials) == 3000


def test_shapes_between_primitives_build_in_linear_time():
    s1, s10 = assert_linear(shapes_between_primitives, 300)
    assert s10.n_triangles == 3000 * 12 + 1500 * 12
    # one material per box (six for a third of them) and per Cube, in the traversal's order
    assert len(s10.materials) == 1000 * 6 + 2000 + 1500
    first_of = np.unique(s10.triangle_material, return_index=True)[1]
    assert (np.diff(first_of) > 0).all()


def test_many_flat_transforms_build_in_linear_time():
    s1, s10 = assert_linear(flat_translations, 10_000)
    assert s10.n_triangles == 12
    assert np.allclose(s10.positions.mean(axis=0)[1], 0.5 * 100_000)


def test_deep_nesting_builds_in_linear_time_without_recursion():
    s1, s10 = assert_linear(nested_separators, 20_000, repeats=1)
    assert s10.n_triangles == 12
