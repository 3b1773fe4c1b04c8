"""IndexedLineSet and PointSet: the builder's arrays, the kernels' coverage rule (one pixel
per column or row, shared endpoints drawn once), depth tests and clipping, against the numpy
twins buffer by buffer and the float64 reference image."""
import numpy as np
import pytest

import clraster
from clraster import layout
from clraster.pipeline.device_scene import host_arrays
from clraster.reference import stages as twin
from clraster.reference.raycast import render_reference
from clraster.scene.model import Material

RED = Material(diffuse=(1.0, 0.0, 0.0), ambient=(0, 0, 0))
GREEN = Material(diffuse=(0.0, 1.0, 0.0), ambient=(0, 0, 0))
BLUE = Material(diffuse=(0.0, 0.0, 1.0), ambient=(0, 0, 0))


def ortho(height=2.0, z=5.0):
    return clraster.OrthographicCamera(position=(0.0, 0.0, z), height=height)


def line_scene(positions, lines=(), points=(), tris=(), camera=None, **kw):
    p = np.asarray(positions, float)
    s = clraster.Scene(p, np.zeros_like(p), np.asarray(tris, np.int32).reshape(-1, 3),
                       lines=np.asarray(lines, np.int32).reshape(-1, 2),
                       points=np.asarray(points, np.int32).reshape(-1), **kw)
    s.cameras = [camera or ortho()]
    return s


def load_text(tmp_path, text, name="t.wrl"):
    path = tmp_path / name
    path.write_text("#VRML V1.0 ascii\n" + text)
    return clraster.load(path)


def read_stages(renderer, scene, w, h, **kw):
    st = renderer.run_stages(scene, w, h, **kw)
    rd = renderer.read
    verts = rd(st.verts, layout.VERTEX_OUT, scene.n_vertices)
    tris = rd(st.tris, layout.TRI_SETUP, st.n_setup)
    return st, verts, tris


# -- builder ---------------------------------------------------------------------------------

def test_line_set_polylines_and_material_bindings(tmp_path):
    coords = "Coordinate3 { point [0 0 0, 1 0 0, 2 0 0, 3 0 0, 4 0 0] }"
    mats = "Material { diffuseColor [1 0 0, 0 1 0, 0 0 1] }"
    body = "IndexedLineSet { coordIndex [0, 1, 2, -1, 3, 4] materialIndex [2, 1, 0, -1, 1, 2] }"
    got = {}
    for binding in ("OVERALL", "PER_PART", "PER_FACE", "PER_VERTEX", "PER_PART_INDEXED",
                    "PER_FACE_INDEXED", "PER_VERTEX_INDEXED"):
        s = load_text(tmp_path, f"{coords} {mats} MaterialBinding {{ value {binding} }} {body}")
        assert s.n_lines == 3 and s.n_triangles == 0
        kd = np.array([m.diffuse for m in s.materials])
        got[binding] = kd[s.vertex_material[s.lines]].argmax(axis=2).tolist()
        assert (s.line_material == s.vertex_material[s.lines[:, 0]]).all()
        assert not s.line_lit.any()
    assert got["OVERALL"] == [[0, 0], [0, 0], [0, 0]]
    assert got["PER_PART"] == [[0, 0], [1, 1], [2, 2]]          # per segment
    assert got["PER_FACE"] == [[0, 0], [0, 0], [1, 1]]          # per polyline
    assert got["PER_VERTEX"] == [[0, 1], [1, 2], [2, 2]]        # coordIndex value, clamped
    assert got["PER_PART_INDEXED"] == [[2, 2], [1, 1], [0, 0]]
    assert got["PER_FACE_INDEXED"] == [[2, 2], [2, 2], [1, 1]]   # -1 entries clamp to 0
    assert got["PER_VERTEX_INDEXED"] == [[2, 1], [1, 0], [1, 2]]
    p = s.positions[s.lines]
    assert np.array_equal(p[:, :, 0], [[0, 1], [1, 2], [3, 4]])


def test_line_set_normals_light_it_and_too_few_leave_it_unlit(tmp_path):
    coords = "Coordinate3 { point [0 0 0, 1 0 0, 1 1 0] }"
    s = load_text(tmp_path, coords + "IndexedLineSet { coordIndex [0, 1, 2] }")
    assert not s.line_lit.any() and not s.warnings
    s = load_text(tmp_path, coords + "Normal { vector [0 0 1, 0 1 0, 1 0 0] } "
                  "Rotation { rotation 0 1 0 1.5707963 } IndexedLineSet { coordIndex [0, 1, 2] }")
    assert s.line_lit.all()
    # rotated about y: (0 0 1) -> (1 0 0); per vertex by coordIndex
    assert np.allclose(s.normals[s.lines[0]], [[1, 0, 0], [0, 1, 0]], atol=1e-6)
    s = load_text(tmp_path, coords + "Normal { vector [0 0 1] } "
                  "IndexedLineSet { coordIndex [0, 1, 2] }")
    assert not s.line_lit.any()
    assert any("drawn unlit" in w for w in s.warnings)
    s = load_text(tmp_path, coords + "Normal { vector [0 0 1, 1 0 0] } "
                  "NormalBinding { value PER_PART } IndexedLineSet { coordIndex [0, 1, 2] }")
    assert s.line_lit.all()
    assert np.allclose(s.normals[s.lines[:, 0]], [[0, 0, 1], [1, 0, 0]])


def test_point_set_start_index_num_points(tmp_path):
    coords = "Coordinate3 { point [0 0 0, 1 0 0, 2 0 0, 3 0 0] }"
    for fields, xs in (("", [0, 1, 2, 3]), ("startIndex 1", [1, 2, 3]),
                       ("startIndex 1 numPoints 2", [1, 2]), ("numPoints 0", []),
                       ("startIndex 4", [])):
        s = load_text(tmp_path, f"{coords} PointSet {{ {fields} }} Cube {{}}")
        assert s.positions[s.points][:, 0].tolist() == xs, fields
        assert not s.warnings
    s = load_text(tmp_path, f"{coords} PointSet {{ startIndex 2 numPoints 5 }}")
    assert s.positions[s.points][:, 0].tolist() == [2, 3]
    assert any("past the 4 points" in w for w in s.warnings)
    # per-point materials take entry startIndex + i
    s = load_text(tmp_path, coords + "Material { diffuseColor [1 0 0, 0 1 0, 0 0 1, 1 1 1] }"
                  " MaterialBinding { value PER_VERTEX } PointSet { startIndex 1 }")
    kd = np.array([m.diffuse for m in s.materials])
    assert kd[s.point_material].tolist() == [[0, 1, 0], [0, 0, 1], [1, 1, 1]]


def test_def_use_separators_and_transforms(tmp_path):
    s = load_text(tmp_path, """
        Coordinate3 { point [0 0 0, 1 0 0] }
        DEF L IndexedLineSet { coordIndex [0, 1] }
        Separator { Translation { translation 0 2 0 } USE L DEF P PointSet { } }
        Translation { translation 0 0 3 } USE L USE P
    """)
    assert s.n_lines == 3 and s.n_points == 4
    ends = s.positions[s.lines]
    assert ends[:, 0].tolist() == [[0, 0, 0], [0, 2, 0], [0, 0, 3]]
    assert s.positions[s.points].tolist() == [[0, 2, 0], [1, 2, 0], [0, 0, 3], [1, 0, 3]]
    assert not s.warnings


def test_bad_line_index_warns_and_the_rest_is_drawn(tmp_path):
    s = load_text(tmp_path, "Coordinate3 { point [0 0 0, 1 0 0, 1 1 0] }"
                  "IndexedLineSet { coordIndex [0, 1, 9, 2, -1, 1, 2] }")
    assert s.n_lines == 2
    assert any("coordIndex 9 out of range" in w for w in s.warnings)


@pytest.mark.parametrize("text, n_lines, n_points, warning", [
    ("PointSet { startIndex -5 numPoints 3 }", 0, 1, "past the 1 points"),
    ("Coordinate3 { point [] } PointSet {} IndexedLineSet { coordIndex [0, 1] }", 0, 0,
     "out of range"),
    ("Normal { vector [0 0 1] } NormalBinding { value PER_PART_INDEXED }"
     " IndexedLineSet { coordIndex [0, 0, -1, 0] normalIndex [3] }", 1, 0, "drawn unlit"),
    ("MaterialBinding { value PER_VERTEX_INDEXED } Material { diffuseColor [1 0 0, 0 1 0] }"
     " IndexedLineSet { coordIndex [0, 0] materialIndex [-9, 99] }", 1, 0, None),
    ("Coordinate3 { point [0 0 0, 1e39 0 0] } IndexedLineSet { coordIndex [0, 1] }"
     " PointSet {}", 0, 1, "beyond"),
    ("IndexedLineSet { coordIndex [] } PointSet { numPoints 0 }", 0, 0, None),
    ("Texture2 { image 1 1 3 0xff0000 } PointSet { }", 0, 1, "without the current texture"),
])
def test_odd_line_and_point_sets_warn_and_draw_the_rest(renderer, tmp_path, text, n_lines,
                                                        n_points, warning):
    s = load_text(tmp_path, text)
    assert (s.n_lines, s.n_points) == (n_lines, n_points)
    if warning is None:
        assert not s.warnings
    else:
        assert any(warning in w for w in s.warnings), s.warnings
    if n_lines + n_points:
        renderer.render(s, 16, 12)


def test_lines_count_in_the_triangle_budget(tmp_path):
    text = ("Coordinate3 { point [0 0 0, 1 0 0] } DEF A Separator { "
            + "IndexedLineSet { coordIndex [" + ", ".join(["0, 1"] * 50) + "] } }"
            + " USE A" * 30)
    path = tmp_path / "many.wrl"
    path.write_text("#VRML V1.0 ascii\n" + text)
    with pytest.raises(clraster.BudgetError):
        clraster.load(path, max_triangles=1000)
    assert clraster.load(path, max_triangles=100_000).n_lines == 31 * 99


def test_scene_validation_and_bounds():
    pos = [[0, 0, 0], [4, 1, 0], [-2, 3, 1]]
    with pytest.raises(clraster.SceneError):
        line_scene(pos, lines=[[0, 3]])
    with pytest.raises(clraster.SceneError):
        line_scene(pos, points=[0], point_material=[5])
    with pytest.raises(clraster.SceneError):
        line_scene(pos, lines=[[0, 1]], line_lit=[True, False])
    s = line_scene(pos, lines=[[0, 1]], points=[2])
    lo, hi = s.bounds()
    assert lo.tolist() == [-2, 0, 0] and hi.tolist() == [4, 3, 1]
    # vertices shared by primitives of different materials are split
    s = line_scene(pos, lines=[[0, 1]], points=[0], line_material=[1], point_material=[2],
                   materials=[RED, GREEN, BLUE])
    assert s.vertex_material[s.lines[0]].tolist() == [1, 1]
    assert s.vertex_material[s.points].tolist() == [2]
    moved = s.translated((1, 0, 0))
    assert not moved.lines.flags.writeable
    assert np.array_equal(moved.bounds()[0], s.bounds()[0] + [1, 0, 0])


# -- kernels ---------------------------------------------------------------------------------

def test_line_across_the_view_covers_one_pixel_per_column(renderer):
    w, h = 64, 48
    s = line_scene([[-3, -0.4, 0], [3, 0.55, 0]], lines=[[0, 1]], materials=[RED],
                   camera=ortho(2.0))
    f = renderer.render(s, w, h)
    drawn = f.triangle_id == 0
    assert drawn.sum(axis=0).tolist() == [1] * w
    assert (f.color[drawn] == [255, 0, 0]).all()
    assert (f.color[~drawn] == 0).all()
    # each pixel holds the line's point at its column centre
    y_world = -0.4 + (((np.arange(w) + 0.5) / w * 2 - 1) * (2.0 * w / h / 2) + 3) / 6 * 0.95
    rows = np.floor((1 - y_world) / 2 * h)
    assert np.array_equal(drawn.argmax(axis=0), rows)
    # a y-major line: one pixel per row
    s = line_scene([[-0.3, -3, 0], [0.2, 3, 0]], lines=[[0, 1]], camera=ortho(2.0))
    drawn = renderer.render(s, w, h).triangle_id == 0
    assert drawn.sum(axis=1).tolist() == [1] * h


def test_ten_points_draw_ten_pixels(renderer):
    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(-1.2, 1.2, 10), rng.uniform(-0.9, 0.9, 10),
                           np.zeros(10)])
    s = line_scene(pts, points=np.arange(10), materials=[GREEN], camera=ortho(2.0))
    w, h = 80, 60
    f = renderer.render(s, w, h)
    assert (f.triangle_id >= 0).sum() == 10
    assert sorted(f.triangle_id[f.triangle_id >= 0].tolist()) == list(range(10))
    assert (f.color[f.triangle_id >= 0] == [0, 255, 0]).all()
    # each in the pixel holding it
    x = np.floor((pts[:, 0] / (2.0 * w / h / 2) + 1) / 2 * w).astype(int)
    y = np.floor((1 - pts[:, 1]) / 2 * h).astype(int)
    assert (f.triangle_id[y, x] == np.arange(10)).all()


def test_lines_depth_tested_against_triangles(renderer):
    quad = [[-0.5, -1, 0], [0.5, -1, 0], [0.5, 1, 0], [-0.5, 1, 0]]
    pos = quad + [[-2, 0.1, -1], [2, 0.1, -1], [-2, -0.5, 1], [2, -0.5, 1]]
    s = line_scene(pos, tris=[[0, 1, 2], [0, 2, 3]], lines=[[4, 5], [6, 7]],
                   line_material=[1, 2], materials=[Material(), RED, BLUE],
                   camera=clraster.PerspectiveCamera(position=(0, 0, 6)))
    w, h = 96, 72
    f = renderer.render(s, w, h)
    behind, front = f.triangle_id == 2, f.triangle_id == 3
    quad_px = (f.triangle_id == 0) | (f.triangle_id == 1)
    cols_behind = np.flatnonzero(behind.any(axis=0))
    cols_front = np.flatnonzero(front.any(axis=0))
    cols_quad = np.flatnonzero(quad_px.any(axis=0))
    assert len(cols_front) > len(cols_quad)
    assert set(cols_quad) <= set(cols_front)               # in front: over the quad
    assert not set(cols_behind) & set(cols_quad[2:-2])     # behind: hidden by it
    span = set(range(cols_behind.min(), cols_behind.max() + 1))
    assert span <= set(cols_behind) | set(cols_quad)       # drawn but where it is hidden
    ref = render_reference(s, w, h)
    assert (ref.triangle_id != f.triangle_id).mean() < 0.002


def test_segment_crossing_the_camera_plane_is_clipped(renderer):
    # from in front of the camera to behind it, seen off-axis
    pos = [[-0.5, -0.3, 2.0], [0.4, 0.2, 9.0]]
    s = line_scene(pos, lines=[[0, 1]], materials=[RED],
                   camera=clraster.PerspectiveCamera(position=(0, 0, 5)))
    w, h = 80, 60
    st, verts, tris = read_stages(renderer, s, w, h, near=0.1, far=10.0)
    assert verts["clip_pos"][1, 3] < 0                     # the far end is behind the eye
    assert len(tris) == 1
    f = renderer.render(s, w, h, near=0.1, far=10.0)
    ref = render_reference(s, w, h, near=0.1, far=10.0)
    got, want = f.triangle_id == 0, ref.triangle_id == 0
    assert got.sum() > 20
    assert (got != want).sum() <= 2
    major = got.sum(axis=0) if np.ptp(np.nonzero(got)[1]) >= np.ptp(np.nonzero(got)[0]) \
        else got.sum(axis=1)
    assert major.max() == 1
    near = np.isfinite(f.depth) & got
    assert np.allclose(f.depth[near], ref.depth[near], rtol=1e-3)


@pytest.mark.parametrize("axis", ["x", "y"])
def test_shared_endpoints_neither_double_draw_nor_gap(renderer, axis):
    """A polyline of segments of one major axis and varying slope: every column (row) of
    its span is drawn exactly once, the shared ends included, run either way."""
    xs = np.array([-1.3, -0.71, -0.2, 0.137, 0.52, 1.3])
    ys = np.array([-0.2, 0.3, 0.05, -0.2, 0.1, 0.4])
    if axis == "y":
        xs, ys = ys * 0.7, xs * 0.7
    pos = np.column_stack([xs, ys, np.zeros(len(xs))])
    chain = [[k, k + 1] for k in range(len(xs) - 1)]
    w, h = 90, 70
    for lines in (chain, [[b, a] for a, b in reversed(chain)]):
        s = line_scene(pos, lines=lines, camera=ortho(2.0))
        st, verts, tris = read_stages(renderer, s, w, h)
        count = np.zeros((h, w), int)
        for r in tris:
            count += twin.coverage_np(r, w, h)
        per = count.sum(axis=0 if axis == "x" else 1)
        span = np.flatnonzero(per)
        assert per.max() == 1 and count.max() == 1, "a column drawn twice"
        assert len(span) == span[-1] - span[0] + 1, "a gap at a shared end"
        f = renderer.render(s, w, h)
        assert np.array_equal(f.triangle_id >= 0, count > 0)


def diamond_pixel(x, y):
    """The pixel whose diamond |x - cx| + |y - cy| < 1/2 holds (x, y), or None."""
    px, py = int(np.floor(x)), int(np.floor(y))
    return (py, px) if abs(x - px - 0.5) + abs(y - py - 0.5) < 0.5 else None


def test_polyline_of_mixed_axes_draws_each_shared_end_once(renderer):
    """Diamond exit: where segments of any axes meet, the pixel whose diamond holds the
    shared end is drawn by exactly one of them; a pixel is drawn twice only beside a
    corner, where both segments cross its diamond (as OpenGL's rule)."""
    w, h = 64, 64
    rng = np.random.default_rng(2)
    found = twice = 0
    for trial in range(12):
        # a convex outline: vertices on an ellipse, in pixel units, some inside diamonds
        ang = np.linspace(0, 2 * np.pi, 7, endpoint=False) + rng.uniform(0, 0.6, 7)
        px = 32 + 22 * np.cos(ang) + rng.uniform(-0.5, 0.5, 7)
        py = 32 + 15 * np.sin(ang) + rng.uniform(-0.5, 0.5, 7)
        px, py = np.round(px * 256) / 256, np.round(py * 256) / 256    # on the grid
        pos = np.column_stack([(px / w * 2 - 1), (1 - py / h * 2), np.zeros(7)])
        loop = [[k, (k + 1) % 7] for k in range(7)]
        s = line_scene(pos, lines=loop, camera=ortho(2.0))
        st, verts, tris = read_stages(renderer, s, w, h)
        assert len(tris) == 7
        count = np.zeros((h, w), int)
        for r in tris:
            count += twin.coverage_np(r, w, h)
        for y, x in zip(*np.nonzero(count > 1)):
            assert (np.maximum(abs(px - x - 0.5), abs(py - y - 0.5)) < 1.5).any(), \
                f"trial {trial}: pixel {x, y} drawn twice away from the corners"
        twice += int((count > 1).sum())
        for x, y in zip(px, py):
            d = diamond_pixel(x, y)
            if d is not None:
                found += 1
                assert count[d] == 1, f"trial {trial}: the end's diamond pixel not drawn"
        f = renderer.render(s, w, h)
        assert np.array_equal(f.triangle_id >= 0, count > 0)
        ref = render_reference(s, w, h)
        assert ((ref.triangle_id >= 0) != (count > 0)).sum() <= 2
    assert found > 10
    assert twice <= 12


def mixed_scene(projection="perspective"):
    rng = np.random.default_rng(11)
    n = 25
    a = rng.uniform(-1.5, 1.5, (n, 3))
    b = a + rng.uniform(-1.2, 1.2, (n, 3))
    pts = rng.uniform(-1.5, 1.5, (15, 3))
    quad = np.array([[-1, -1, -0.3], [1, -1, 0.2], [1, 1, 0.1], [-1, 1, -0.4]])
    pos = np.concatenate([quad, a, b, pts])
    lines = np.column_stack([4 + np.arange(n), 4 + n + np.arange(n)])
    normals = np.zeros_like(pos)
    normals[4:] = rng.normal(size=(len(pos) - 4, 3))
    normals[:4] = [0, 0, 1]
    cam = (clraster.PerspectiveCamera(position=(0.3, 0.2, 4.0)) if projection == "perspective"
           else clraster.OrthographicCamera(position=(0, 0, 4.0), height=4.0))
    s = clraster.Scene(pos, normals, np.array([[0, 1, 2], [0, 2, 3]]),
                       lines=lines, points=4 + 2 * n + np.arange(15),
                       line_material=np.arange(n) % 3, point_material=np.arange(15) % 3,
                       line_lit=np.arange(n) % 2 == 0, point_lit=np.arange(15) % 2 == 1,
                       materials=[RED, GREEN, BLUE])
    s.cameras = [cam]
    return s


@pytest.mark.parametrize("projection", ["perspective", "parallel"])
def test_setup_bin_raster_match_twins(renderer, projection):
    s = mixed_scene(projection)
    w, h = 77, 61
    st, verts, got = read_stages(renderer, s, w, h)
    counts, ref = twin.setup_np(host_arrays(s), verts["clip_pos"], verts["view_pos"],
                                st.params.uniforms, projection=st.params.projection)
    assert len(got) == len(ref) == counts.sum()
    assert (got["src_tri"] >= 2).sum() > 30                 # lines and points were set up
    for f in ("src_tri", "flags", "edge_a", "edge_b", "bbox_px"):
        assert np.array_equal(got[f], ref[f]), f
    assert np.array_equal(got["edge_c"][:, :3], ref["edge_c"][:, :3])
    for f in ("plane_dx", "plane_dy", "plane_c", "ref_px"):
        assert np.allclose(got[f], ref[f], rtol=1e-6, atol=1e-7), f
    rd = renderer.read
    b = st.bins
    offsets = rd(b.offsets, np.uint32, st.tiles_x * st.tiles_y * b.n_batches + 1)
    bins = twin.bins_from_device(offsets, rd(b.tris, np.uint32, b.n_entries),
                                 st.tiles_x * st.tiles_y, b.n_batches)
    assert bins == twin.bin_np(got, st.tiles_x, st.tiles_y)
    depth, vis = twin.raster_np(got, w, h, st.params.uniforms[0]["depth"][2])
    assert np.array_equal(rd(st.vis_tri, np.int32, w * h).reshape(h, w), vis)
    assert np.array_equal(rd(st.depth_key, np.float32, w * h).reshape(h, w), depth)


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_lines_and_points_match_the_reference(renderer, shading):
    s = mixed_scene()
    w, h = 120, 90
    f = renderer.render(s, w, h, shading=shading)
    ref = render_reference(s, w, h, shading=shading)
    n_t = s.n_triangles
    mine, theirs = f.triangle_id >= n_t, ref.triangle_id >= n_t
    assert mine.sum() > 300
    # coverage may differ where the snap moves a line across a pixel boundary
    assert (mine != theirs).sum() <= 0.03 * mine.sum()
    same = (f.triangle_id == ref.triangle_id) & mine
    err = np.abs(f.color[same].astype(int) - ref.color[same].astype(int)).max(axis=1)
    unlit = np.zeros(n_t + s.n_lines + s.n_points, bool)
    unlit[n_t:] = ~np.concatenate([s.line_lit, s.point_lit])
    exact = unlit[f.triangle_id[same]]
    assert exact.any() and (err[exact] == 0).all()         # unlit: the diffuse colour
    assert np.percentile(err, 99) <= 3 and err.max() <= 12
    # Frame.triangle_id: lines after the triangles, then the points
    assert set(np.unique(f.triangle_id[mine])) <= set(range(n_t, n_t + s.n_lines
                                                             + s.n_points))


def test_lines_only_world_is_framed_and_drawn(renderer, tmp_path):
    s = load_text(tmp_path, """
        Material { diffuseColor 1 1 0 }
        Coordinate3 { point [10 10 0, 14 10 0, 14 13 0, 10 13 0] }
        IndexedLineSet { coordIndex [0, 1, 2, 3, 0] }
    """)
    f = renderer.render(s, 64, 48)
    drawn = f.triangle_id >= 0
    assert drawn.sum() > 60
    assert (f.color[drawn] == [255, 255, 0]).all()
    rows, cols = np.nonzero(drawn)
    assert rows.min() > 0 and cols.min() > 0 and rows.max() < 47 and cols.max() < 63


@pytest.mark.parametrize("samples", [4, 16])
def test_supersampled_lines_and_points_stay_one_output_pixel_wide(renderer, samples):
    k = {4: 2, 16: 4}[samples]
    w, h = 40, 30
    s = line_scene([[-3, -0.4, 0], [3, 0.3, 0], [0.31, 0.52, 0]], lines=[[0, 1]], points=[2],
                   point_material=[1], materials=[RED, GREEN], camera=ortho(2.0))
    st, verts, got = read_stages(renderer, s, w, h, samples=samples)
    counts, ref = twin.setup_np(host_arrays(s), verts["clip_pos"], verts["view_pos"],
                                st.params.uniforms, projection=st.params.projection,
                                ssaa_factor=k)
    for f in ("src_tri", "flags", "edge_a", "edge_b", "bbox_px"):
        assert np.array_equal(got[f], ref[f]), f
    assert np.array_equal(got["edge_c"][:, :3], ref["edge_c"][:, :3])
    line = twin.coverage_np(got[0], w * k, h * k)
    assert line.sum(axis=0).tolist() == [k] * (w * k)      # k rendered pixels a column
    assert twin.coverage_np(got[1], w * k, h * k).sum() == k * k
    f = renderer.render(s, w, h, samples=samples)
    red = f.color[:, :, 0].astype(int)
    # each output column holds one pixel's worth of the line (rounding per pixel aside)
    assert np.abs(red.sum(axis=0) - 255).max() <= 2 * k
    assert abs(int(f.color[:, :, 1].astype(int).sum()) - 255) <= 2   # the point: one pixel
    ref_frame = render_reference(s, w, h, samples=samples)
    assert np.abs(ref_frame.color.astype(int) - f.color.astype(int)).max() <= 128
    assert np.abs(ref_frame.color.astype(int) - f.color.astype(int)).mean() < 1.0


def test_info_counts_lines_and_points(tmp_path):
    from clraster.info import format_info, scene_info
    s = load_text(tmp_path, "Coordinate3 { point [0 0 0, 1 0 0, 1 1 0] }"
                  " IndexedLineSet { coordIndex [0, 1, 2] } PointSet { }")
    info = scene_info(s)
    assert (info["triangles"], info["lines"], info["points"]) == (0, 2, 3)
    assert "2 segments, 3 points" in format_info(info)


@pytest.mark.parametrize("shading", ["flat", "phong"])
def test_per_vertex_colours_interpolate_along_a_line(renderer, tmp_path, shading):
    s = load_text(tmp_path, """
        Material { diffuseColor [1 0 0, 0 0 1] }
        MaterialBinding { value PER_VERTEX }
        Coordinate3 { point [-2 -0.5 0, 2 0.5 0] }
        IndexedLineSet { coordIndex [0, 1] }
        PerspectiveCamera { position 0 0 4 }
    """)
    assert s.vertex_material[s.lines[0]].tolist() == [0, 1]
    w, h = 96, 72
    f = renderer.render(s, w, h, shading=shading)
    ref = render_reference(s, w, h, shading=shading)
    drawn = f.triangle_id == 0
    assert drawn.sum(axis=0).max() == 1 and drawn.sum() > 60
    assert (drawn != (ref.triangle_id == 0)).sum() <= 2
    both = drawn & (ref.triangle_id == 0)
    c, rc = f.color[both].astype(int), ref.color[both].astype(int)
    if shading == "flat":                # one colour: the mean of the ends'
        assert (np.abs(c - [128, 0, 128]) <= 1).all()
        assert np.array_equal(c, rc)
    else:                                # red at the left end to blue at the right
        cols = np.nonzero(both)[1]
        assert c[np.argmin(cols), 0] > 240 and c[np.argmax(cols), 2] > 240
        assert np.abs(c - rc).max() <= 2


@pytest.mark.parametrize("opts", [dict(cull="back"), dict(depth_format="int16"),
                                  dict(depth_format="view_z", projection="perspective"),
                                  dict(generic=True), dict(interpolation="affine"),
                                  dict(subpixel_bits=4)])
def test_lines_and_points_under_every_variant(renderer, opts):
    w, h = 64, 48
    s = line_scene([[-3, -0.4, 0.2], [3, 0.55, -0.3], [0.2, -0.7, 0]], lines=[[0, 1]],
                   points=[2], materials=[RED], camera=ortho(2.0))
    f = renderer.render(s, w, h, **opts)
    assert (f.triangle_id == 0).sum(axis=0).tolist() == [1] * w
    assert (f.triangle_id == 1).sum() == 1
    assert (f.color[f.triangle_id >= 0] == [255, 0, 0]).all()
