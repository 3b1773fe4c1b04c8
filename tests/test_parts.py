"""Cone and Cylinder parts: a primitive is solid (back faces culled) only with all its parts."""
import numpy as np
import pytest

import clraster
from clraster.reference import render_reference
from clraster.scene.vrml import loads

HEADER = "#VRML V1.0 ascii\n"
UNLIT = "Material { emissiveColor 1 0.5 0 diffuseColor 0 0 0 ambientColor 0 0 0 }\n"
ORANGE = (255, 128, 0)


def view(renderer, scene, eye, up=(0.0, 0.0, 1.0), size=32):
    """(renderer frame, reference frame) seen from ``eye`` towards the origin."""
    cam = clraster.PerspectiveCamera(position=eye, height_angle=0.6).look_at((0, 0, 0), up)
    return (renderer.render(scene, size, size, camera=cam),
            render_reference(scene, size, size, camera=cam))


def drawn_pixels(frame):
    return int((frame.triangle_id >= 0).sum())


@pytest.mark.parametrize("shape, eye", [
    ("Cylinder { parts TOP }", (0.0, -6.0, 0.0)),            # the top disk from below
    ("Cylinder { parts (TOP|BOTTOM) }", (0.0, -6.0, 0.0)),   # both disks: the top behind
    ("Cylinder { parts SIDES }", (0.0, 6.0, 0.0)),           # the tube's inside from above
    ("Cone { parts BOTTOM }", (0.0, 6.0, 0.0)),              # the bottom disk from above
    ("Cone { parts SIDES }", (0.0, -6.0, 0.0)),              # the inside from below
])
def test_a_primitive_with_some_parts_is_seen_from_behind(renderer, shape, eye):
    s = loads(HEADER + UNLIT + shape)
    assert s.n_triangles and not s.triangle_cull.any()
    frame, ref = view(renderer, s, eye)
    assert drawn_pixels(frame) > 100
    for img in (frame.color, ref.color):
        assert {tuple(int(v) for v in c) for c in img.reshape(-1, 3)} == {ORANGE, (0, 0, 0)}
    assert abs(drawn_pixels(frame) - drawn_pixels(ref)) <= 0.02 * drawn_pixels(ref)


def test_a_single_disk_seen_from_behind_is_as_big_as_from_the_front(renderer):
    s = loads(HEADER + UNLIT + "Cylinder { parts TOP }")
    behind, _ = view(renderer, s, (0.0, -5.0, 0.0))
    front, _ = view(renderer, s, (0.0, 7.0, 0.0))           # the disk is at y = 1: both 6 away
    assert abs(drawn_pixels(behind) - drawn_pixels(front)) <= 0.02 * drawn_pixels(front)


@pytest.mark.parametrize("shape", [
    "Cylinder {}", "Cylinder { parts ALL }", "Cylinder { parts (SIDES|TOP|BOTTOM) }",
    "Cone {}", "Cone { parts ALL }", "Cone { parts (SIDES|BOTTOM) }", "Cube {}", "Sphere {}",
])
def test_a_primitive_with_all_its_parts_stays_solid(renderer, shape):
    s = loads(HEADER + UNLIT + shape)
    assert s.triangle_cull.all()
    # from inside, every face is a back face: all culled
    cam = clraster.PerspectiveCamera(position=(0.0, 0.0, 0.1), height_angle=1.0)
    frame = renderer.render(s, 16, 16, camera=cam, near=0.01)
    assert drawn_pixels(frame) == 0
    assert drawn_pixels(renderer.render(s, 16, 16, camera=cam, near=0.01, cull="none")) > 0


def test_solidity_is_per_primitive_in_one_scene():
    s = loads(HEADER + UNLIT + "Cylinder { parts TOP }\n"
              "Translation { translation 3 0 0 } Cone {}\n"
              "Translation { translation 3 0 0 } Cone { parts BOTTOM }")
    n_top, n_cone = (len(clraster.scene.primitives.cylinder(parts=("TOP",))[3]),
                     len(clraster.scene.primitives.cone()[3]))
    expect = np.repeat([False, True, False], [n_top, n_cone, s.n_triangles - n_top - n_cone])
    assert (s.triangle_cull == expect).all()
