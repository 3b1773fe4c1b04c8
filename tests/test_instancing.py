"""DEF/USE instancing: a large face set USE'd under the same state is triangulated and
normalled once, and each use costs a transform.  The result matches building every use in
its own world space (to rounding), and the triangle budget counts every use."""
import time

import numpy as np
import pytest

import clraster
from clraster.scene import vrml_build
from clraster.scene.vrml import loads

HEADER = "#VRML V1.0 ascii\n"


def grid_mesh(k):
    """A (k x k)-point bumpy grid of (k - 1)^2 quads: creases and smooth parts."""
    pts = ", ".join(f"{i} {j} {((i * j) % 5) * 0.1:g}" for i in range(k) for j in range(k))
    ci = ", ".join(f"{i * k + j}, {i * k + j + 1}, {(i + 1) * k + j + 1}, {(i + 1) * k + j}, -1"
                   for i in range(k - 1) for j in range(k - 1))
    return f"Coordinate3 {{ point [ {pts} ] }}\nIndexedFaceSet {{ coordIndex [ {ci} ] }}\n"


#: 2,401 quads (12,005 coordIndex entries): over INSTANCE_MIN_CORNERS
MESH = grid_mesh(50)
TRANSFORMS = ["Translation { translation 60 0 0 }",
              "Rotation { rotation 0 1 0 0.7 }",
              "Transform { translation 0 0 -80 rotation 1 1 0 2 scaleFactor 3 3 3 }",
              "Scale { scaleFactor -1 1 1 }",                           # a mirror
              "MatrixTransform { matrix 0 1 0 0  -1 0 0 0  0 0 1 0  5 5 5 1 }"]


def world(uses, mesh=MESH, prefix=""):
    text = HEADER + prefix + f"DEF M Separator {{ {mesh} }}\n"
    for i in range(uses - 1):
        text += (f"Separator {{ {TRANSFORMS[i % len(TRANSFORMS)]} "
                 f"Translation {{ translation 0 {10 * i} 0 }} USE M }}\n")
    return text


def counting(monkeypatch):
    """Count the coordIndex entries triangulated and the triangles given to the crease
    analysis while loading."""
    seen = {"corners": 0, "creased": 0}
    triangulate, crease = vrml_build.triangulate, vrml_build.crease_vertices

    def counted_triangulate(ci, positions, warn=None):
        seen["corners"] += len(ci)
        return triangulate(ci, positions, warn)

    def counted_crease(positions, tris, *args):
        seen["creased"] += len(tris)
        return crease(positions, tris, *args)
    monkeypatch.setattr(vrml_build, "triangulate", counted_triangulate)
    monkeypatch.setattr(vrml_build, "crease_vertices", counted_crease)
    return seen


def rebuilt(text, monkeypatch):
    """The scene with instancing off: every use built in its own world space."""
    with monkeypatch.context() as m:
        m.setattr(vrml_build, "INSTANCE_MIN_CORNERS", 10 ** 12)
        return loads(text, "x.wrl")


def corner_set(scene):
    """The scene's triangles as sorted rows of corner positions, rounded (winding kept
    up to rotation of the corners)."""
    p = np.round(scene.positions[scene.triangles], 6)
    rolled = np.stack([np.roll(t, -int(np.lexsort(t.T[::-1])[0]), axis=0) for t in p])
    flat = rolled.reshape(len(p), -1)
    return flat[np.lexsort(flat.T[::-1])]


def sorted_unit_normals(scene):
    """Per triangle (in the order of its rounded corner positions), its corners' unit
    normals, sorted."""
    n = scene.normals[scene.triangles]
    n = n / np.linalg.norm(n, axis=2, keepdims=True)
    order = np.lexsort(np.round(scene.positions[scene.triangles], 6)
                       .reshape(len(scene.triangles), -1).T[::-1])
    return np.sort(n[order].reshape(-1, 9), axis=1)


def test_each_use_is_a_transform_not_a_rebuild(monkeypatch):
    seen = counting(monkeypatch)
    s = loads(world(10), "x.wrl")
    quads = 49 * 49
    assert s.n_triangles == 10 * 2 * quads
    assert seen["corners"] < 2 * 5 * quads        # one mesh triangulated, not ten
    assert seen["creased"] == 2 * quads            # and its normals made once


def test_instances_match_building_each_use_in_world_space(monkeypatch):
    text = world(len(TRANSFORMS) + 1)
    s, ref = loads(text, "x.wrl"), rebuilt(text, monkeypatch)
    assert s.n_triangles == ref.n_triangles
    np.testing.assert_allclose(corner_set(s), corner_set(ref), atol=1e-6)
    # normals point the same way: the unit normals of each triangle's corners
    assert s.n_vertices == ref.n_vertices
    np.testing.assert_allclose(sorted_unit_normals(s), sorted_unit_normals(ref), atol=1e-6)
    assert s.materials == ref.materials


def test_non_uniform_scale_is_built_in_world_space(monkeypatch):
    text = (HEADER + f"DEF M Separator {{ {MESH} }}\n"
            "Separator { Scale { scaleFactor 1 1 4 } USE M }\n")
    seen = counting(monkeypatch)
    s = loads(text, "x.wrl")
    assert seen["creased"] == 2 * 2 * 49 * 49       # no shared template: each built alone
    ref = rebuilt(text, monkeypatch)
    assert np.array_equal(s.positions, ref.positions)
    assert np.array_equal(s.normals, ref.normals)


def test_a_change_of_state_makes_another_instance(monkeypatch):
    text = (HEADER + f"DEF M Separator {{ {MESH} }}\n"
            "Separator { Translation { translation 60 0 0 } USE M }\n"
            "Separator { ShapeHints { creaseAngle 3 } Translation { translation 0 60 0 } "
            "USE M }\n"
            "Separator { ShapeHints { creaseAngle 3 } Translation { translation 60 60 0 } "
            "USE M }\n")
    seen = counting(monkeypatch)
    s = loads(text, "x.wrl")
    assert seen["creased"] == 2 * 2 * 49 * 49        # two states, two templates
    ref = rebuilt(text, monkeypatch)
    np.testing.assert_allclose(corner_set(s), corner_set(ref), atol=1e-6)
    assert s.n_vertices == ref.n_vertices


def test_budget_counts_every_use():
    with pytest.raises(clraster.BudgetError, match="max_triangles"):
        loads(world(10), "x.wrl", max_triangles=9 * 2 * 49 * 49)


def test_cost_of_uses_grows_linearly():
    def seconds(uses):
        best = float("inf")
        for _ in range(2):
            t = time.process_time()
            loads(world(uses), "x.wrl")
            best = min(best, time.process_time() - t)
        return best
    t10, t100 = seconds(10), seconds(100)
    assert t100 / t10 < 20, (t10, t100)


def test_a_use_scaled_past_the_device_range_drops_its_triangles(monkeypatch):
    # the grid spans 0..49: scaled by 1e37, the points past 10 leave the device's range
    text = (HEADER + f"DEF M Separator {{ {MESH} }}\n"
            "Separator { Scale { scaleFactor 1e37 1e37 1e37 } USE M }\n")
    seen = counting(monkeypatch)
    s = loads(text, "x.wrl")
    assert seen["creased"] == 2 * 49 * 49                 # instanced
    assert s.n_triangles == 2 * 49 * 49 + 2 * 10 * 10      # the first use, and a 10x10 corner
    assert np.isfinite(s.positions).all() and np.isfinite(s.normals).all()
    assert np.abs(s.positions).max() <= clraster.math3d.MAX_COORDINATE
    assert any("triangles dropped" in w for w in s.warnings), s.warnings
