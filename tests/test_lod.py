"""LOD by range: every level is built, and each view draws the level its distance picks."""
import numpy as np
import pytest

import clraster
from clraster import layout
from clraster.pipeline.device_scene import host_arrays
from clraster.reference import render_reference
from clraster.reference import stages as twin
from clraster.scene.cameras import orbit
from clraster.scene.lod import Lod, hidden_primitives, select_levels
from clraster.scene.vrml import loads

HEADER = "#VRML V1.0 ascii\n"
#: unlit colours: emissive only, so a pixel shows exactly the colour of its level
RED, GREEN, BLUE = (255, 0, 0), (0, 255, 0), (0, 0, 255)


def solid(rgb, shape="Cube {}"):
    r, g, b = (c / 255 for c in rgb)
    return (f"Separator {{ Material {{ emissiveColor {r} {g} {b} diffuseColor 0 0 0 "
            f"ambientColor 0 0 0 }} {shape} }}\n")


def camera_at(x, y, z, target=(0.0, 0.0, 0.0)):
    return clraster.PerspectiveCamera(position=(x, y, z), height_angle=0.4).look_at(target)


def centre_colour(renderer, scene, cam, size=24):
    """The colour at the image centre drawn by the renderer, checked against the float64
    reference drawing the same level."""
    frame = renderer.render(scene, size, size, camera=cam)
    ref = render_reference(scene, size, size, camera=cam)
    got = tuple(int(c) for c in frame.color[size // 2, size // 2])
    assert got == tuple(int(c) for c in ref.color[size // 2, size // 2])
    return got, frame


TWO_LEVELS = HEADER + "LOD { range [10] " + solid(RED) + solid(GREEN, "Sphere {}") + "}\n"


def test_lod_switches_between_its_children_at_its_range(renderer):
    s = loads(TWO_LEVELS)
    n_cube, n_sphere = 12, len(clraster.scene.primitives.sphere()[3])
    assert s.n_triangles == n_cube + n_sphere                   # both levels built
    assert s.lods == [Lod((0.0, 0.0, 0.0), (10.0,), -1, (0, 1))]
    assert (s.triangle_branch == np.repeat([0, 1], [n_cube, n_sphere])).all()
    for z, colour, level in ((3.0, RED, 0), (9.9, RED, 0), (10.1, GREEN, 1), (30.0, GREEN, 1)):
        got, frame = centre_colour(renderer, s, camera_at(0, 0, z))
        assert got == colour, z
        assert frame.stats["lod_levels"] == (level,)
        drawn = np.unique(frame.triangle_id[frame.triangle_id >= 0])
        assert (s.triangle_branch[drawn] == level).all()


def test_distance_is_taken_to_the_world_centre_of_the_lod():
    # the LOD's centre (0 0 -4 in its space) moves with the Translation above it
    s = loads(HEADER + "Translation { translation 5 0 0 } LOD { range [2] center 0 0 -4 "
              + solid(RED) + solid(GREEN) + "}\n")
    assert s.lods[0].center == (5.0, 0.0, -4.0)
    assert select_levels(s.lods, (5.0, 0.0, -2.5)) == (0,)
    assert select_levels(s.lods, (5.0, 0.0, -1.5)) == (1,)
    assert select_levels(s.lods, (5.0, 0.0, -6.0)) == (1,)      # exactly at a range: the next
    assert select_levels(s.translated((1.0, 0.0, 0.0)).lods, (6.0, 0.0, -2.5)) == (0,)


def test_without_a_range_the_first_level_is_drawn(renderer):
    s = loads(HEADER + "LOD { " + solid(RED) + solid(GREEN, "Sphere {}") + "}\n")
    assert s.n_triangles == 12 and s.lods == [] and (s.triangle_branch == -1).all()
    for z in (3.0, 50.0):
        assert centre_colour(renderer, s, camera_at(0, 0, z))[0] == RED


def test_levels_past_the_last_child_draw_the_last_child(renderer):
    # three ranges: four levels for two children
    s = loads(HEADER + "LOD { range [4, 6, 8] " + solid(RED) + solid(GREEN) + "}\n")
    assert s.lods[0].branches == (0, 1) and s.n_triangles == 24
    for z, colour in ((3.0, RED), (5.0, GREEN), (7.0, GREEN), (20.0, GREEN)):
        assert centre_colour(renderer, s, camera_at(0, 0, z))[0] == colour, z
    # more children than levels: the children past the last level are never drawn
    s = loads(HEADER + "LOD { range [5] " + solid(RED) + solid(GREEN) + solid(BLUE) + "}\n")
    assert s.n_triangles == 24 and s.lods[0].branches == (0, 1)


def test_nested_lod_is_drawn_only_in_its_parent_level(renderer):
    inner = "LOD { range [5] " + solid(RED) + solid(GREEN) + "}\n"
    s = loads(HEADER + "LOD { range [10] Separator { " + inner + "} " + solid(BLUE) + "}\n")
    outer, nested = s.lods
    assert outer.parent == -1 and nested.parent == outer.branches[0]
    for z, colour, levels in ((3.0, RED, (0, 0)), (7.0, GREEN, (0, 1)),
                              (12.0, BLUE, (1, -1))):
        got, frame = centre_colour(renderer, s, camera_at(0, 0, z))
        assert (got, frame.stats["lod_levels"]) == (colour, levels), z


def test_def_use_of_an_lod_picks_its_level_at_each_place(renderer):
    s = loads(HEADER + "Separator { Translation { translation -3 0 0 } DEF L LOD { range [5] "
              + solid(RED) + solid(GREEN) + "} }\n"
              "Separator { Translation { translation 3 0 0 } USE L }\n")
    assert [lod.center for lod in s.lods] == [(-3.0, 0.0, 0.0), (3.0, 0.0, 0.0)]
    assert s.n_triangles == 4 * 12
    # 4 from the left LOD, sqrt(36 + 16) = 7.2 from the right one
    cam = clraster.PerspectiveCamera(position=(-3.0, 0.0, 4.0), height_angle=1.6)
    frame = renderer.render(s, 64, 32, camera=cam)
    ref = render_reference(s, 64, 32, camera=cam)
    assert frame.stats["lod_levels"] == (0, 1)
    for img in (frame.color, ref.color):
        left, right = ({tuple(c) for c in half.reshape(-1, 3)} - {(0, 0, 0)}
                       for half in (img[:, :42], img[:, 42:]))
        assert left == {RED} and right == {GREEN}


def test_turntable_switches_levels_between_frames_and_uploads_once_per_selection(renderer):
    # the LOD's centre is off the orbit's centre: the orbit comes near it and goes away
    s = loads(HEADER + "LOD { range [1] center 0 0 3 " + solid(RED) + solid(GREEN) + "}\n")
    cams = orbit(s, 8, elevation_deg=0.0)
    dist = [np.linalg.norm(np.asarray(c.position) - (0, 0, 3)) for c in cams]
    # a range between two of the frames' distances
    near_to_far = sorted(dist)
    mid = (near_to_far[2] + near_to_far[3]) / 2
    s = loads(HEADER + f"LOD {{ range [{mid}] center 0 0 3 " + solid(RED) + solid(GREEN)
              + "}\n")
    uploads = renderer.uploads
    seen = []
    for cam, d in zip(cams, dist):
        frame = renderer.render(s, 24, 24, camera=cam)
        level = frame.stats["lod_levels"][0]
        assert level == (0 if d < mid else 1)
        colours = {tuple(c) for c in frame.color.reshape(-1, 3)} - {(0, 0, 0)}
        assert colours == {RED if level == 0 else GREEN}
        seen.append(level)
    assert 0 < sum(seen) < len(seen) and seen != sorted(seen)    # it switched both ways
    assert renderer.uploads == uploads + 1                      # one scene upload
    assert renderer.device_scene(s).lod_uploads == 2            # one flags buffer per level


def test_a_scene_without_lods_uploads_no_flags():
    s = loads(HEADER + solid(RED))
    assert s.lods == [] and select_levels(s.lods, (0, 0, 5)) == ()


def test_setup_drops_hidden_triangles_as_its_twin(renderer):
    s = loads(TWO_LEVELS)
    s.cameras = [camera_at(0, 0, 4.0)]
    st = renderer.run_stages(s, 32, 24)
    assert st.plan.lod_levels == (0,)
    verts = renderer.read(st.verts, layout.VERTEX_OUT, s.n_vertices)
    arrays = host_arrays(s, st.plan.lod_levels)
    hidden = (arrays["tri_flags"] & layout.TRI_FLAG_HIDDEN) != 0
    assert (hidden == (s.triangle_branch == 1)).all()
    counts, ref = twin.setup_np(arrays, verts["clip_pos"], verts["view_pos"],
                                st.params.uniforms, projection=st.params.projection)
    got = renderer.read(st.tris, layout.TRI_SETUP, st.n_setup)
    assert st.n_setup == counts.sum() == len(ref) > 0
    assert (counts[hidden] == 0).all()
    assert np.array_equal(got["src_tri"], ref["src_tri"])


def test_the_first_levels_state_goes_on_after_the_lod():
    # LOD is not a Separator: what its first level changes holds after it, as when the
    # first level alone is drawn; the other levels leave nothing behind
    s = loads(HEADER + "LOD { range [10] Material { diffuseColor 1 0 0 } "
              "Material { diffuseColor 0 0 1 } } Cube {}")
    assert s.materials[int(s.triangle_material[0])].diffuse == pytest.approx((1, 0, 0))
    assert (s.triangle_branch == -1).all()


def test_ranges_that_cannot_be_used_draw_the_first_level_with_a_warning():
    for ranges in ("[5, 2]", "[nan]", "[1e999]"):
        s = loads(HEADER + f"LOD {{ range {ranges} " + solid(RED) + solid(GREEN) + "}\n",
                  "bad.wrl")
        assert s.n_triangles == 12 and s.lods == []
        assert any("bad.wrl:2" in w and "LOD range" in w for w in s.warnings), s.warnings


def test_budgets_count_every_level():
    text = HEADER + "LOD { range [1] Cube {} Cube {} }\n"
    assert loads(text, max_triangles=24).n_triangles == 24
    with pytest.raises(clraster.BudgetError, match="max_triangles"):
        loads(text, max_triangles=23)


def test_scene_checks_its_lod_records():
    p = np.eye(3)
    tri = np.array([[0, 1, 2]])
    lod = Lod((0.0, 0.0, 0.0), (1.0,), -1, (0, 1))
    s = clraster.Scene(p, p, tri, triangle_branch=[1], lods=[lod])
    assert hidden_primitives(s.triangle_branch, s.lods, (1,)).tolist() == [False]
    assert hidden_primitives(s.triangle_branch, s.lods, (0,)).tolist() == [True]
    assert not s.triangle_branch.flags.writeable
    bad = [dict(triangle_branch=[2], lods=[lod]),                       # past the branches
           dict(triangle_branch=[0, 0], lods=[lod]),                    # wrong length
           dict(triangle_branch=[-2], lods=[lod]),
           dict(lods=[Lod((0.0, 0.0, 0.0), (1.0,), 0, (0, 1))]),        # its own parent
           dict(lods=[Lod((0.0, 0.0, 0.0), (2.0, 1.0), -1, (0, 1))]),   # decreasing
           dict(lods=[Lod((0.0, np.nan, 0.0), (1.0,), -1, (0, 1))]),
           dict(lods=[lod, Lod((0.0, 0.0, 0.0), (1.0,), -1, (0, 1))])]  # numbering restarts
    for kw in bad:
        with pytest.raises(clraster.SceneError):
            clraster.Scene(p, p, tri, **kw)


def test_lods_that_double_by_def_use_are_refused_before_building():
    # each LOD builds both levels, and each level uses the LOD before: 2**40 cubes
    text = HEADER + "DEF L0 LOD { range [1] Cube {} Cube {} }\n" + "".join(
        f"DEF L{i} LOD {{ range [1] USE L{i - 1} USE L{i - 1} }}\n" for i in range(1, 40))
    with pytest.raises(clraster.BudgetError, match="max_triangles"):
        loads(text)


def test_generic_kernel_with_scoped_lights_draws_the_same_levels(renderer):
    # light masks remapped to the generic kernel's slots, on top of the LOD's own flags
    s = loads(HEADER + "Separator { DirectionalLight { direction 0 0 -1 } "
              "Translation { translation 0 3 0 } Cube {} }\n" + TWO_LEVELS[len(HEADER):])
    assert s.triangle_lights is not None
    for z in (4.0, 20.0):
        cam = camera_at(0, 0, z)
        plain = renderer.render(s, 24, 24, camera=cam)
        generic = renderer.render(s, 24, 24, camera=cam, generic=True)
        assert np.array_equal(plain.triangle_id, generic.triangle_id)
        assert np.array_equal(plain.color, generic.color)


def test_info_lists_each_lod_with_its_ranges_and_levels():
    from clraster.info import format_info, scene_info
    s = loads(HEADER + "LOD { range [10, 20] center 1 2 3 Cube {} Cube {} Cube {} }\n")
    info = scene_info(s)
    assert info["lods"] == [{"center": [1.0, 2.0, 3.0], "ranges": [10.0, 20.0],
                             "parent_branch": -1, "level_triangles": [12, 12, 12]}]
    assert "ranges 10, 20: levels of 12, 12, 12 triangles" in format_info(info)
    assert "LODs" not in format_info(scene_info(loads(HEADER + "Cube {}")))


def test_flag_buffers_are_kept_for_the_recent_selections_only(renderer):
    from clraster.pipeline.device_scene import LOD_FLAG_VIEWS
    # four uses of one LOD: 16 selections
    s = loads(HEADER + "DEF L LOD { range [1] Cube {} Cube {} }\n"
              + "Translation { translation 3 0 0 } USE L\n" * 3)
    ds = renderer.device_scene(s)
    selections = [tuple((k >> i) & 1 for i in range(4)) for k in range(16)]
    views = [ds.with_lod_levels(sel) for sel in selections]
    assert ds.lod_uploads == 16
    assert ds.with_lod_levels(selections[-1]) is views[-1]          # recent: kept
    assert ds.with_lod_levels(selections[16 - LOD_FLAG_VIEWS]) is views[16 - LOD_FLAG_VIEWS]
    assert ds.lod_uploads == 16
    assert ds.with_lod_levels(selections[0]) is not views[0]        # dropped: uploaded again
    assert ds.lod_uploads == 17
    flags = renderer.read(views[5].tri_flags, np.uint8, s.n_triangles)
    assert ((flags & layout.TRI_FLAG_HIDDEN) != 0).tolist() == \
        hidden_primitives(s.triangle_branch, s.lods, selections[5]).tolist()


def test_lines_and_points_in_lod_levels_switch_with_them(renderer):
    lines = ("Coordinate3 { point [ -1 0 0, 1 0 0 ] } IndexedLineSet { coordIndex [ 0, 1 ] } "
             "PointSet {}")
    # lines and points without normals take the diffuse colour, unlit
    level = "Separator { Material { diffuseColor RGB } " + lines + " }"
    s = loads(HEADER + "LOD { range [10] " + level.replace("RGB", "1 0 0")
              + level.replace("RGB", "0 1 0") + "}\n")
    assert (s.n_lines, s.n_points) == (2, 4)
    assert list(s.line_branch) == [0, 1] and list(s.point_branch) == [0, 0, 1, 1]
    for z, colour in ((5.0, RED), (20.0, GREEN)):
        cam = camera_at(0, 0, z)
        frame = renderer.render(s, 48, 48, camera=cam)
        ref = render_reference(s, 48, 48, camera=cam)
        assert np.array_equal(frame.color, ref.color), z
        drawn = {tuple(int(c) for c in px) for px in frame.color.reshape(-1, 3)} - {(0, 0, 0)}
        assert drawn == {colour}, z
