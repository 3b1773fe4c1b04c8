"""Parse cost grows linearly with the file: 1x against 10x input of each shape that real and
hostile files take (node-heavy exports, flat and deeply nested nodes, big numeric lists,
warnings on every node, runs of whitespace).  Ratios, not absolute times: a quadratic cost
gives about 100, a linear one about 10."""
import time
import tracemalloc

import numpy as np

from clraster.scene.vrml_parse import parse_text
from clraster.scene.warnings_log import WarningLog

HEADER = "#VRML V1.0 ascii\n"
LINEAR = 20          # allowed time ratio for 10x the input (noise included)


def exporter_file(n_shapes):
    """Shapes as exporters write them: a Separator of ShapeHints, Material, Coordinate3 and
    an IndexedFaceSet of six quads each."""
    rng = np.random.default_rng(n_shapes)
    parts = [HEADER, "Separator {\n"]
    for p, c in zip(rng.random((n_shapes, 8, 3)) * 10, rng.random((n_shapes, 3))):
        points = ",\n".join("      %.6f %.6f %.6f" % tuple(r) for r in p)
        parts.append(
            "Separator {\n  ShapeHints { vertexOrdering COUNTERCLOCKWISE creaseAngle 0.5 }\n"
            "  Material { diffuseColor %.4f %.4f %.4f }\n" % tuple(c)
            + "  Coordinate3 { point [\n" + points + ",\n    ] }\n"
            "  IndexedFaceSet { coordIndex [\n      0, 3, 2, 1, -1, 4, 5, 6, 7, -1,\n"
            "      0, 1, 5, 4, -1, 2, 3, 7, 6, -1, 1, 2, 6, 5, -1, 0, 4, 7, 3, -1,\n    ] }\n}\n")
    parts.append("}\n")
    return "".join(parts)


def parse_seconds(text, runs=2):
    """Best CPU time of ``runs`` parses of ``text`` (and the last root)."""
    best = float("inf")
    for _ in range(runs):
        t0 = time.process_time()
        root = parse_text(text, "speed.wrl", WarningLog())
        best = min(best, time.process_time() - t0)
    return best, root


def growth(make, small, runs=2):
    t_small, _ = parse_seconds(make(small), runs)
    t_large, root = parse_seconds(make(10 * small), runs)
    return t_large / max(t_small, 1e-4), root


def test_node_heavy_export_is_linear():
    ratio, root = growth(exporter_file, 1500)
    assert len(root.children[0].children) == 15000
    shape = root.children[0].children[-1]
    assert shape.children[2].fields["point"].shape == (8, 3)
    assert shape.children[3].fields["coordIndex"].shape == (30,)
    assert ratio < LINEAR, ratio


def test_node_heavy_export_of_distinct_bodies_is_linear():
    """Shapes whose bodies differ beyond digits (colors written at varying precision): read
    token by token once templates stop paying, at a cost linear in the file."""
    def distinct(n_shapes):
        rng = np.random.default_rng(n_shapes)
        return HEADER + "".join(
            "Separator {\n  Material { diffuseColor " +
            " ".join("%.*f" % (int(d), c) for d, c in zip(rng.integers(1, 9, 3), rng.random(3)))
            + " }\n  Coordinate3 { point [ 0 0 0, 1 0 0, 0 1 0 ] }\n"
            "  IndexedFaceSet { coordIndex [ 0, 1, 2, -1 ] }\n}\n" for _ in range(n_shapes))
    ratio, root = growth(distinct, 1500)
    assert len(root.children) == 15000
    assert root.children[-1].children[1].fields["point"].shape == (3, 3)
    assert ratio < LINEAR, ratio


def test_flat_nodes_are_linear():
    ratio, root = growth(lambda n: HEADER + "".join(
        f"Translation {{ translation {i % 97} 0.5 0 }}\n" for i in range(n)), 10_000)
    assert len(root.children) == 100_000
    assert root.children[-1].fields["translation"].tolist() == [99_999 % 97, 0.5, 0.0]
    assert ratio < LINEAR, ratio


def test_deep_nesting_is_linear_and_iterative():
    ratio, root = growth(lambda n: HEADER + "Separator {\n" * n + "Cube { }\n" + "}\n" * n,
                         20_000, runs=1)
    depth, node = 0, root
    while node.children:
        node, depth = node.children[0], depth + 1
    assert depth == 200_001 and node.type == "Cube"
    assert ratio < LINEAR, ratio


def test_big_lists_are_linear_and_lean():
    def mesh(n_faces):
        return HEADER + "Coordinate3 { point [\n" + "0.5 -1.25 3e-2,\n" * (n_faces // 2) + \
            "] }\nIndexedFaceSet { coordIndex [\n" + "10, 11, 12, -1,\n" * n_faces + "] }\n"
    ratio, root = growth(mesh, 40_000)
    assert root.children[1].fields["coordIndex"].shape == (1_600_000,)
    assert ratio < LINEAR, ratio
    text = mesh(400_000)
    tracemalloc.start()
    root = parse_text(text, "mesh.wrl", WarningLog())
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    arrays = sum(c.fields[k].nbytes for c in root.children for k in c.fields)
    assert peak < 1.3 * arrays + (8 << 20), (peak, arrays)      # no copies of the text


def test_positions_for_warnings_on_every_node_are_linear():
    def unknown_fields(n):
        return HEADER + "".join(f"Translation {{ translation 1 0 0 extra{i % 7} 1 }}\n"
                                for i in range(n))
    ratio, _ = growth(unknown_fields, 5_000)
    assert ratio < LINEAR, ratio
    log = WarningLog()
    parse_text(unknown_fields(50), "w.wrl", log)
    assert log.messages()[0].startswith("w.wrl:2:")


def test_whitespace_runs_are_linear():
    def spaces(n):
        pad = " " * (n * 10)
        return HEADER + pad + "Coordinate3 { point [" + pad + "] }" + "Fog {" + pad + "}" + \
            "Info { string \"" + pad + "\" }\n"
    ratio, root = growth(spaces, 50_000)
    assert root.children[0].fields["point"].shape == (0, 3)
    assert ratio < LINEAR, ratio
