"""Building a scene from hostile or odd node values: degenerate transforms and sizes, values
that are not finite or out of range, exponential expansion and inline cycles.  Each input
loads with warnings naming file and line (the rest of the world drawn) or ends at once with
one BudgetError naming the budget."""
import json
import warnings

import numpy as np
import pytest

import clraster
from clraster.scene.vrml import load, loads
from conftest import assert_one_line_error, run_limited

HEADER = "#VRML V1.0 ascii\n"
TRIANGLE = ("Coordinate3 { point [ 0 0 0, 1 0 0, 0 1 0 ] }\n"
            "IndexedFaceSet { coordIndex [ 0, 1, 2, -1 ] }\n")


def load_quietly(text, filename="/tmp/hostile.wrl"):
    """loads() with numpy's (and every other) warning turned into an error: nothing may
    reach stderr but the loader's own warnings."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return loads(text, filename)


def assert_drawn_with_warning(scene, pattern, triangles=12):
    """The rest of the world (a Cube, 12 triangles) is drawn, and one warning names the
    file and line of the bad node and matches ``pattern``."""
    assert scene.n_triangles == triangles
    assert np.isfinite(scene.positions).all() and np.isfinite(scene.normals).all()
    hits = [w for w in scene.warnings if pattern in w]
    assert hits, scene.warnings
    assert hits[0].startswith("/tmp/hostile.wrl:2: "), hits


# -- degenerate transforms (scale 0) --------------------------------------------------------
@pytest.mark.parametrize("shape", ["Cube {}", "Sphere {}", "Cone {}", "Cylinder {}",
                                   "Normal { vector [ 0 0 1 ] } NormalBinding { value "
                                   "OVERALL }\n" + TRIANGLE])
def test_scale_zero_before_a_shape_draws_the_rest(shape):
    s = load_quietly(HEADER + f"Separator {{ Scale {{ scaleFactor 0 0 0 }} {shape} }}\n"
                     "Translation { translation 5 0 0 } Cube {}\n")
    assert np.isfinite(s.normals).all() and np.isfinite(s.positions).all()
    p = s.positions[s.triangles]
    area = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    assert (area > 0).sum() == 12                     # the other cube; the hidden shape is flat
    assert np.allclose(s.positions[s.triangles[area > 0]].mean(axis=(0, 1)), (5, 0, 0))


def test_flattening_scale_keeps_normals_of_the_plane():
    s = load_quietly(HEADER + "Scale { scaleFactor 1 1 0 } Cube {}\n")
    front = np.flatnonzero(np.abs(s.normals[:, 2]) > 0)
    assert len(front) and np.allclose(s.normals[front][:, :2], 0)


# -- cameras and lights with values that are not finite or out of range -----------------------
@pytest.mark.parametrize("node", [
    "PerspectiveCamera { orientation 0 1 0 nan }",
    "PerspectiveCamera { position 0 inf 3 }",
    "PerspectiveCamera { heightAngle 0 }",
    "PerspectiveCamera { heightAngle nan }",
    "PerspectiveCamera { heightAngle 3.5 }",
    "OrthographicCamera { height 0 }",
    "OrthographicCamera { height -2 }",
    "Separator { Rotation { rotation 0 1 0 nan } PerspectiveCamera { } }",
    "Separator { Scale { scaleFactor 1e300 1e300 1e300 } "
    "PerspectiveCamera { position 1e300 0 0 } }",
])
def test_bad_camera_is_dropped_with_a_warning(node):
    s = load_quietly(HEADER + node + "\nCube {}\n")
    assert s.cameras == []
    assert_drawn_with_warning(s, "Camera dropped")


@pytest.mark.parametrize("node", [
    "PointLight { location nan 0 0 }",
    "PointLight { intensity nan }",
    "DirectionalLight { direction 0 0 0 }",
    "DirectionalLight { color 1 nan 1 }",
    "SpotLight { cutOffAngle nan }",
    "SpotLight { direction 0 0 0 }",
    "Separator { Scale { scaleFactor 0 0 0 } DirectionalLight { } }",
])
def test_bad_light_is_dropped_with_a_warning(node):
    s = load_quietly(HEADER + node + "\nCube {}\n")
    assert s.lights == []
    assert_drawn_with_warning(s, "Light dropped")


def test_light_values_out_of_range_are_clamped():
    s = load_quietly(HEADER + "SpotLight { color 2 0.5 -1 intensity 7 dropOffRate 3 }\n"
                     "Cube {}\n")
    (light,) = s.lights
    assert light.color == (1.0, 0.5, 0.0) and light.intensity == 1.0
    assert light.drop_off_rate == 1.0
    assert_drawn_with_warning(s, "clamped")


def test_material_values_are_checked():
    s = load_quietly(HEADER + "Material { diffuseColor 2 0.5 -1 emissiveColor nan 0 0 "
                     "transparency 3 shininess nan }\nCube {}\n")
    m = s.materials[0]
    assert m.diffuse == (1.0, 0.5, 0.0) and m.emissive == (0.0, 0.0, 0.0)
    assert m.transparency == 1.0 and m.shininess == 0.2
    assert_drawn_with_warning(s, "Material.diffuseColor outside")
    assert_drawn_with_warning(s, "Material.emissiveColor is not finite")


def test_crease_angle_and_texture_transform_values_are_checked():
    s = load_quietly(HEADER + "ShapeHints { creaseAngle nan } Texture2Transform { rotation "
                     "inf }\n" + TRIANGLE, "/tmp/hostile.wrl")
    assert s.n_triangles == 1 and np.isfinite(s.normals).all()
    assert any("creaseAngle is not finite" in w for w in s.warnings)
    assert any("Texture2Transform dropped" in w for w in s.warnings)


# -- primitive sizes ------------------------------------------------------------------------
@pytest.mark.parametrize("node", ["Cone { height 0 }", "Cylinder { height 0 }",
                                  "Cone { bottomRadius -1 }", "Cylinder { radius nan }",
                                  "Sphere { radius 0 }", "Sphere { radius inf }",
                                  "Cube { width 0 }", "Cube { depth -3 }"])
def test_primitive_without_a_positive_size_draws_nothing(node):
    s = load_quietly(HEADER + node + "\nCube {}\n")
    assert_drawn_with_warning(s, "size that is not positive")


@pytest.mark.parametrize("node", ["Cone { height 1e-320 }", "Cone { height 4e-324 bottomRadius 9 }",
                                  "Cylinder { height 1e-320 }", "Cone { height 1e-320 parts SIDES }",
                                  "Cone { height 1e-300 bottomRadius 1e-10 }"])
def test_primitive_flat_as_a_subnormal_has_unit_normals(node):
    """A size far below the others (a cone side whose slope overflows): drawn, its normals
    unit and finite in the device's float32."""
    s = load_quietly(HEADER + node + "\n")
    assert s.n_triangles > 0
    normals = s.normals.astype(np.float32)
    assert np.isfinite(normals).all()
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-6)


# -- coordinates the device cannot hold -----------------------------------------------------
@pytest.mark.parametrize("bad", ["nan", "inf", "2e38", "-1e39"])
def test_coordinates_past_the_device_range_drop_their_triangles(bad):
    s = load_quietly(HEADER + f"Coordinate3 {{ point [ 0 0 0, {bad} 0 0, 0 1 0, 1 1 0 ] }}\n"
                     "IndexedFaceSet { coordIndex [ 0, 1, 2, -1, 0, 3, 2, -1 ] }\n")
    assert s.n_triangles == 1
    assert np.abs(s.positions).max() <= clraster.math3d.MAX_COORDINATE
    # NaN and inf corners are dropped by triangulation, corners past the device's range by
    # the builder: either way one warning at the face set's line
    assert any(("1 triangles dropped" in w or "1 faces with a corner at a non-finite" in w)
               and w.startswith("/tmp/hostile.wrl:3: ") for w in s.warnings), s.warnings


def test_transform_that_overflows_drops_the_shape_only():
    s = load_quietly(HEADER + "Separator { Scale { scaleFactor 1e300 1e300 1e300 } "
                     "Sphere {} }\nCube {}\n")
    assert_drawn_with_warning(s, "triangles dropped")


# -- exponential expansion: one BudgetError, at once ------------------------------------------
def doubling_file(levels, leaf="Cube {}"):
    """A DEF/USE chain that doubles its leaf ``levels`` times (2**levels leaves)."""
    return (HEADER + f"DEF A0 Separator {{ {leaf} }}\n"
            + "".join(f"DEF A{i} Separator {{ USE A{i - 1} USE A{i - 1} }}\n"
                      for i in range(1, levels + 1)))


def timed_load(path, **kw):
    """Code for a subprocess: load ``path``; print the seconds taken and the error."""
    return ("import time, json, clraster\n"
            "t = time.perf_counter()\n"
            "try:\n"
            f"    clraster.load({str(path)!r}, **{kw!r}); err = None\n"
            "except clraster.ClrasterError as e:\n"
            "    err = [type(e).__name__, str(e)]\n"
            "print(json.dumps([time.perf_counter() - t, err]))\n")


def assert_budget_error_at_once(path, budget, how):
    proc = run_limited(["-c", timed_load(path)], timeout=10, memory_bytes=2 << 30)
    assert proc.returncode == 0, proc.stderr[-2000:]
    seconds, (kind, message) = json.loads(proc.stdout)
    assert kind == "BudgetError" and budget in message and how in message, message
    assert "\n" not in message
    assert seconds < 1.0, seconds
    assert_one_line_error(run_limited(["-m", "clraster", "info", path], timeout=10,
                                      memory_bytes=2 << 30))


def test_def_use_doubling_ends_with_a_triangle_budget_error(tmp_path):
    path = tmp_path / "doubling.wrl"
    path.write_text(doubling_file(40))
    assert len(path.read_bytes()) < 1600
    assert_budget_error_at_once(path, "max_triangles", "--max-triangles")


def test_doubling_nodes_without_geometry_ends_with_a_node_budget_error(tmp_path):
    path = tmp_path / "translations.wrl"
    path.write_text(doubling_file(40, "Translation { translation 1 0 0 }"))
    assert_budget_error_at_once(path, "max_nodes", "max_nodes=")


def test_inline_chain_ends_with_a_triangle_budget_error(tmp_path):
    for i in range(40):
        (tmp_path / f"f{i}.wrl").write_text(HEADER + f'WWWInline {{ name "f{i + 1}.wrl" }}\n'
                                            f'WWWInline {{ name "f{i + 1}.wrl" }}\n')
    (tmp_path / "f40.wrl").write_text(HEADER + "Cube {}\n")
    assert_budget_error_at_once(tmp_path / "f0.wrl", "max_triangles", "--max-triangles")


def test_triangle_budget_counts_uses_and_can_be_raised():
    text = doubling_file(4)              # every level is drawn: 1 + 2 + ... + 16 = 31 cubes
    assert loads(text, max_triangles=31 * 12).n_triangles == 31 * 12
    with pytest.raises(clraster.BudgetError, match="max_triangles"):
        loads(text, max_triangles=31 * 12 - 1)
    with pytest.raises(clraster.BudgetError, match="max_nodes"):
        loads(text, limits=clraster.LoadLimits(max_nodes=20))


# -- inline cycles: cut at the first repeat ---------------------------------------------------
def test_file_inlining_itself_draws_once_and_names_itself(tmp_path):
    (tmp_path / "self.wrl").write_text(HEADER + "Cube {}\nWWWInline { name \"self.wrl\" }\n")
    s = load(tmp_path / "self.wrl")
    assert s.n_triangles == 12
    (w,) = s.warnings
    assert w.startswith(f"{tmp_path / 'self.wrl'}:3: ") and "cycle cut" in w


def test_inline_cycle_is_cut_where_it_closes(tmp_path):
    (tmp_path / "a.wrl").write_text(HEADER + "Cube {}\nWWWInline { name \"b.wrl\" }\n")
    (tmp_path / "b.wrl").write_text(HEADER + "\nSphere {}\nWWWInline { name \"a.wrl\" }\n")
    s = load(tmp_path / "a.wrl")
    sphere = loads(HEADER + "Sphere {}\n").n_triangles
    assert s.n_triangles == 12 + sphere                 # each file once
    (w,) = s.warnings
    assert w.startswith(f"{tmp_path / 'b.wrl'}:4: ")
    assert "a.wrl -> b.wrl -> a.wrl" in w


def test_given_normals_and_texture_coordinates_that_are_not_finite():
    s = load_quietly(HEADER + "Normal { vector [ nan 0 1 ] } NormalBinding { value OVERALL }\n"
                     "Texture2 { image 1 1 3 0xff0000 }\n"
                     "TextureCoordinate2 { point [ 0 0, inf 1, 1 0 ] }\n" + TRIANGLE)
    assert s.n_triangles == 1
    assert np.isfinite(s.normals).all() and np.isfinite(s.uv).all()
    assert any("normals that are NaN" in w and w.startswith("/tmp/hostile.wrl:6: ")
               for w in s.warnings), s.warnings
    assert any("texture coordinates that are NaN" in w for w in s.warnings), s.warnings


@pytest.mark.parametrize("vector, scale", [("1e308 0 1", "1 1 1"), ("3e19 4e19 0", "1 1 1"),
                                           ("0 0 1", "1e-30 1e-30 1e-30")])
def test_normals_past_the_device_range_keep_their_direction(vector, scale):
    """Given normals (or normals under a scale near zero) too large for the device's float32
    arithmetic to normalise: drawn, their direction kept, finite and normalisable there."""
    s = load_quietly(HEADER + f"Scale {{ scaleFactor {scale} }}\n"
                     f"Normal {{ vector [ {vector} ] }} NormalBinding {{ value OVERALL }}\n"
                     + TRIANGLE)
    assert s.n_triangles == 1
    normals = s.normals.astype(np.float32)
    assert np.isfinite((normals ** 2).sum(axis=1)).all()
    given = np.array(vector.split(), float)
    given /= np.abs(given).max()
    unit = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    assert np.allclose(unit, given / np.linalg.norm(given), atol=1e-6)


def test_lights_doubled_by_def_use_are_capped_by_the_light_budget(tmp_path):
    """2**18 uses of one light: the scene keeps LoadLimits.max_lights of them and says so,
    the rest of the world is drawn, and the load ends (in a subprocess under a time limit:
    work that grew with the square of the lights would not)."""
    text = HEADER + "DEF l0 PointLight { location 0 0 2 }\n"
    for k in range(1, 19):
        text += f"DEF l{k} Group {{ USE l{k - 1} USE l{k - 1} }}\n"
    (tmp_path / "lights.wrl").write_text(text + "Cube { }\n")
    code = ("import sys, clraster\ns = clraster.load(sys.argv[1])\n"
            "print(len(s.lights), s.n_triangles)\nprint('\\n'.join(s.warnings))\n")
    proc = run_limited(["-c", code, tmp_path / "lights.wrl"], timeout=30)
    assert proc.returncode == 0, proc.stderr[-2000:]
    counts, *warned = proc.stdout.strip().splitlines()
    assert counts == f"{clraster.limits.DEFAULT_LIMITS.max_lights} 12"
    assert any("LoadLimits.max_lights" in w and "lights.wrl:2" in w for w in warned), warned
