"""AsciiText and FontStyle: glyphs of a real font drawn as filled triangles, laid out as
VRML 1.0 lays out text (scene/text.py and the builder's AsciiText hook)."""
import sys
import time

import numpy as np
import pytest

import clraster
from clraster.reference import render_reference
from clraster.scene import text
from conftest import SHARED_VRML, compare_to_reference, run_limited

needs_text = pytest.mark.skipif(text.unavailable() is not None,
                                reason=f"{text.unavailable()}")

#: pixels to the object unit of the test views (an orthographic camera of this height)
W, H = 480, 160
VIEW_HEIGHT = 4.0
PX_PER_UNIT = H / VIEW_HEIGHT
#: unlit white: the pixels are exactly covered or not
PRELIT = ("Material { ambientColor [] diffuseColor [] specularColor [] "
          "emissiveColor 1 1 1 }")


def world(tmp_path, body, camera_x=0.0, camera_y=0.0, name="t.wrl"):
    """A file showing ``body`` to an orthographic camera centred on (camera_x, camera_y)."""
    path = tmp_path / name
    path.write_text("#VRML V1.0 ascii\nSeparator {\n"
                    f" OrthographicCamera {{ position {camera_x} {camera_y} 10 "
                    f"height {VIEW_HEIGHT} }}\n {PRELIT}\n{body}\n}}\n", encoding="utf-8")
    return path


def coverage(renderer, path, **kw):
    """(H, W) bool: the pixels text covers, and the scene."""
    scene = clraster.load(path, **kw)
    frame = renderer.render(scene, W, H, cull="back")
    return frame.color.max(axis=2) > 0, scene


def runs(flags):
    """[(start, stop)] of the runs of True in a 1-D bool array."""
    d = np.diff(np.r_[0, flags.astype(np.int8), 0])
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def column_px(x_units, camera_x=0.0):
    """Pixel column of object x in the test views."""
    return W / 2 + (x_units - camera_x) * PX_PER_UNIT


def glyph_area_em(path, name):
    """The area of a glyph's outline (curves exact) by fontTools' own AreaPen, in em^2."""
    from fontTools.pens.areaPen import AreaPen
    from fontTools.ttLib import TTFont
    font = TTFont(path)
    pen = AreaPen(font.getGlyphSet())
    font.getGlyphSet()[name].draw(pen)
    return abs(pen.value) / font["head"].unitsPerEm ** 2


@needs_text
def test_hello_draws_a_row_of_five_glyphs(renderer, tmp_path):
    mask, scene = coverage(renderer, world(
        tmp_path, 'FontStyle { size 1 family SANS } AsciiText { string "HELLO" }', 1.5, 0.5))
    assert scene.warnings == []
    cols = runs(mask.any(axis=0))
    assert len(cols) == 5, cols
    widths = [b - a for a, b in cols]
    starts = [a for a, _ in cols]
    assert starts == sorted(starts)
    assert abs(widths[2] - widths[3]) <= 1                    # L, L
    assert min(widths[0], widths[4]) > widths[2]              # H and O are wider than L
    # LEFT: the row starts at x = 0 (plus H's side bearing, under 0.15 em)
    assert 0 <= starts[0] - column_px(0, 1.5) < 0.15 * PX_PER_UNIT
    # the glyphs sit on the baseline y = 0: the capitals span 0 .. 0.73 em (DejaVu Sans)
    rows = np.flatnonzero(mask.any(axis=1))
    baseline_row = H / 2 + 0.5 * PX_PER_UNIT
    assert abs(rows[-1] + 1 - baseline_row) <= 1
    assert abs(baseline_row - rows[0] - 0.73 * PX_PER_UNIT) <= 2
    # the 'O' is a ring: its middle row is covered, open, covered
    o_lo, o_hi = cols[4]
    middle = mask[int(baseline_row - 0.36 * PX_PER_UNIT), o_lo:o_hi]
    assert len(runs(middle)) == 2, middle.astype(int)


@needs_text
def test_justification_shifts_the_line(renderer, tmp_path):
    extents = {}
    for just in ("LEFT", "CENTER", "RIGHT"):
        mask, _ = coverage(renderer, world(
            tmp_path, f'FontStyle {{ size 1 }} AsciiText {{ string "HELLO" '
                      f'justification {just} }}', name=f"{just}.wrl"))
        cols = np.flatnonzero(mask.any(axis=0))
        extents[just] = (cols[0], cols[-1] + 1, mask)
    (l0, l1, left), (c0, c1, center), (r0, r1, right) = (extents[j] for j in
                                                         ("LEFT", "CENTER", "RIGHT"))
    assert l1 - l0 == c1 - c0 == r1 - r0
    shift = l0 - r0
    assert shift > 0
    assert np.array_equal(left[:, l0:l1], right[:, r0:r1])
    assert abs((l0 - c0) - shift / 2) <= 1
    # RIGHT ends the line at x = 0 (less O's right side bearing), LEFT starts it there
    assert 0 <= column_px(0) - r1 < 0.15 * PX_PER_UNIT
    assert 0 <= l0 - column_px(0) < 0.15 * PX_PER_UNIT


@needs_text
@pytest.mark.parametrize("spacing", [1.0, 1.5])
def test_strings_stack_down_by_spacing(renderer, tmp_path, spacing):
    mask, _ = coverage(renderer, world(
        tmp_path, f'FontStyle {{ size 0.5 }} AsciiText {{ string ["HELLO", "HELLO"] '
                  f'spacing {spacing} }}', 0.8, -0.2))
    bands = runs(mask.any(axis=1))
    assert len(bands) == 2, bands
    (a0, a1), (b0, b1) = bands
    assert a1 - a0 == b1 - b0
    assert abs((b0 - a0) - spacing * 0.5 * PX_PER_UNIT) <= 1
    assert np.array_equal(mask[a0:a1], mask[b0:b1])


@needs_text
def test_width_scales_the_line(renderer, tmp_path):
    natural, _ = coverage(renderer, world(
        tmp_path, 'FontStyle { size 0.5 } AsciiText { string "HELLO" }', 1.0, 0.1, "a.wrl"))
    wide, _ = coverage(renderer, world(
        tmp_path, 'FontStyle { size 0.5 } AsciiText { string "HELLO" width 3 }', 1.0, 0.1,
        "b.wrl"))
    n_cols, w_cols = np.flatnonzero(natural.any(axis=0)), np.flatnonzero(wide.any(axis=0))
    advance = text.layout(["HELLO"], size=0.5).positions[:, 0].max()   # about the ink's end
    ratio = (w_cols[-1] - w_cols[0]) / (n_cols[-1] - n_cols[0])
    assert abs(ratio - 3 / advance) < 0.05 * ratio, (ratio, 3 / advance)
    assert (natural.any(axis=1) == wide.any(axis=1)).all()       # the height is kept
    assert wide[:, int(column_px(3.02, 1.0)):].sum() == 0           # nothing past width
    right, _ = coverage(renderer, world(
        tmp_path, 'FontStyle { size 0.5 } AsciiText { string "HELLO" width 3 '
                  'justification RIGHT }', -2.0, 0.1, "c.wrl"))
    r_cols = np.flatnonzero(right.any(axis=0))
    assert r_cols[-1] - r_cols[0] == w_cols[-1] - w_cols[0]
    assert 0 <= column_px(0, -2.0) - (r_cols[-1] + 1) < 0.15 * 0.5 * 3 / advance * PX_PER_UNIT


@needs_text
def test_family_and_style_change_the_glyphs(renderer, tmp_path):
    masks = {}
    for family in ("SERIF", "SANS", "TYPEWRITER"):
        for style in ("NONE", "BOLD", "ITALIC", "(BOLD|ITALIC)"):
            masks[family, style] = coverage(renderer, world(
                tmp_path, f'FontStyle {{ size 0.8 family {family} style {style} }} '
                          'AsciiText { string "Hamburg" }', 1.5, 0.2, "f.wrl"))[0]
    keys = list(masks)
    for i, a in enumerate(keys):
        for b in keys[i + 1:]:
            assert not np.array_equal(masks[a], masks[b]), (a, b)
    for family in ("SERIF", "SANS", "TYPEWRITER"):
        assert masks[family, "BOLD"].sum() > 1.15 * masks[family, "NONE"].sum()
    # TYPEWRITER is monospaced: a row of i's is as long as a row of M's
    ext = {}
    for family in ("SANS", "TYPEWRITER"):
        for s in ("iiiiiiiiii", "MMMMMMMMMM"):
            ext[family, s] = text.layout([s], family, size=1.0).positions[:, 0].max()
    assert ext["SANS", "MMMMMMMMMM"] > 2 * ext["SANS", "iiiiiiiiii"]
    assert abs(ext["TYPEWRITER", "MMMMMMMMMM"] - ext["TYPEWRITER", "iiiiiiiiii"]) < 0.6


@needs_text
@pytest.mark.parametrize("family", ["SERIF", "SANS", "TYPEWRITER"])
@pytest.mark.parametrize("char", list("OoAB8e@%&"))
def test_glyph_triangles_cover_its_outline_and_not_its_holes(family, char):
    """The triangles' area equals the outline's (fontTools' AreaPen, curves exact, holes
    subtracted) to the flattening tolerance: a filled hole would add its area, a dropped
    part remove it; and no two triangles overlap (their areas are all positive)."""
    path = text.font_file(family, False, False)
    name = text._font(path).cmap[ord(char)]
    g = text.glyph_mesh(path, name)
    p = g.positions[g.triangles]
    doubled = ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
               - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
    assert (doubled >= 0).all()
    area = doubled.sum() / 2
    exact = glyph_area_em(path, name)
    # chords cut inside convex arcs and outside concave ones by at most the tolerance
    perimeter = np.hypot(*np.diff(g.positions, axis=0).T).sum()
    assert abs(area - exact) <= text.FLATTEN_TOLERANCE_EM * perimeter, (area, exact)
    assert g.area_ok


@needs_text
def test_o_has_a_hole_at_its_centre(renderer, tmp_path):
    mask, _ = coverage(renderer, world(
        tmp_path, 'FontStyle { size 2 family SANS } AsciiText { string "O" }', 0.8, 0.75))
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    cy, cx = (rows[0] + rows[-1]) // 2, (cols[0] + cols[-1]) // 2
    assert not mask[cy - 5:cy + 6, cx - 5:cx + 6].any()
    assert mask[cy, cols[0] + 3] and mask[cy, cols[-1] - 3]
    assert mask[rows[0] + 3, cx] and mask[rows[-1] - 3, cx]


@needs_text
def test_glyphs_are_cached(tmp_path):
    path = tmp_path / "t.wrl"
    path.write_text('#VRML V1.0 ascii\nAsciiText { string "HELLO" }\n')
    text.glyph_mesh.cache_clear()
    clraster.load(path)
    first = text.glyph_mesh.cache_info()
    assert (first.misses, first.hits) == (4, 0)            # H, E, L, O
    clraster.load(path)
    second = text.glyph_mesh.cache_info()
    assert (second.misses, second.hits) == (4, 4)


@needs_text
def test_text_joins_the_scene_two_sided_in_its_material_and_transform(tmp_path):
    path = tmp_path / "t.wrl"
    path.write_text("#VRML V1.0 ascii\nSeparator {\n"
                    " Material { diffuseColor [1 0 0, 0 1 0, 0 0 1] }\n"
                    " MaterialBinding { value PER_PART }\n"
                    " Transform { translation 5 0 0 rotation 0 1 0 3.14159265 }\n"
                    ' AsciiText { string ["I", "I", "I"] }\n'
                    " Cube { }\n}\n")
    s = clraster.load(path)
    text_tris = ~s.triangle_cull
    assert text_tris.sum() > 0 and s.triangle_cull.sum() == 12      # the cube is solid
    diffuse = {s.materials[m].diffuse for m in s.triangle_material[text_tris]}
    assert diffuse == {(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)}
    v = np.unique(s.triangles[text_tris])
    assert np.allclose(s.positions[v, 2], 0.0, atol=1e-6)
    assert (s.positions[v, 0] < 5 + 1e-6).all()                     # turned to face -Z
    assert np.allclose(s.normals[v] / np.linalg.norm(s.normals[v], axis=1)[:, None],
                       (0, 0, -1), atol=1e-6)


@needs_text
def test_control_and_unknown_characters(tmp_path):
    path = tmp_path / "t.wrl"
    path.write_text('#VRML V1.0 ascii\nAsciiText { string "A\x01B\tC\u4e00\ufffe" }\n',
                    encoding="utf-8")
    s = clraster.load(path)
    assert any("t.wrl:2" in w and "2 control characters skipped" in w for w in s.warnings)
    assert any("t.wrl:2" in w and "2 characters" in w and ".notdef" in w for w in s.warnings)
    plain = text.layout(["ABC"])
    notdef_font = text._font(text.font_file("SERIF", False, False))
    notdef = text.glyph_mesh(notdef_font.path, notdef_font.notdef)
    assert s.n_triangles == len(plain.triangles) + 2 * len(notdef.triangles)


@needs_text
def test_line_breaks_inside_a_string_start_lines():
    one = text.layout(["AB\nCD\r\nEF\rGH"])
    four = text.layout(["AB", "CD", "EF", "GH"])
    assert np.array_equal(one.positions, four.positions)
    assert np.array_equal(one.triangles, four.triangles)


@needs_text
def test_a_huge_string_is_capped_with_a_warning(tmp_path):
    path = tmp_path / "big.wrl"
    path.write_text('#VRML V1.0 ascii\nAsciiText { string "' + "HELLO world " * 900_000
                    + '" }\n')                                   # 10.8 MB of text
    code = ("import clraster, sys; s = clraster.load(sys.argv[1], "
            "limits=clraster.LoadLimits(max_text_characters=20_000)); "
            "print(s.n_triangles); print('\\n'.join(s.warnings))")
    proc = run_limited(["-c", code, path], timeout=60, memory_bytes=4 << 30)
    assert proc.returncode == 0, proc.stderr[-2000:]
    n_tris, *warned = proc.stdout.splitlines()
    assert 0 < int(n_tris) < 20_000 * 200
    assert any("big.wrl:2" in w and "LoadLimits.max_text_characters" in w for w in warned)


@needs_text
def test_line_breaks_count_in_the_character_budget(tmp_path):
    """A string of nothing but line breaks (or a list of empty strings) costs a character a
    line, so it cannot make millions of empty lines."""
    path = tmp_path / "breaks.wrl"
    path.write_text('#VRML V1.0 ascii\nSeparator { AsciiText { string "' + "\n" * 2_000_000
                    + 'A" }\nAsciiText { string [' + '"", ' * 200_000 + '"B"] } }\n')
    start = time.perf_counter()
    s = clraster.load(path, limits=clraster.LoadLimits(max_text_characters=1000))
    assert time.perf_counter() - start < 20
    assert s.n_triangles == 0
    assert sum("max_text_characters" in w for w in s.warnings) == 1
    assert text.layout(["\n" * 10 + "A"], max_characters=10).characters == 12
    assert len(text.layout(["\n" * 10 + "A"], max_characters=10).triangles) == 0
    assert len(text.layout(["\n" * 10 + "A"], max_characters=11).triangles) > 0


@needs_text
def test_kerning_pairs_are_applied():
    """DejaVu Sans kerns 'AV' closer than its advance widths put the two glyphs."""
    path = text.font_file("SANS", False, False)
    font = text._font(path)
    a, v = font.cmap[ord("A")], font.cmap[ord("V")]
    kern = font.kerning.get((a, v), 0)
    assert kern < 0
    alone = text.layout(["V"], "SANS", size=1.0).positions[:, 0].min()
    paired = text.layout(["AV"], "SANS", size=1.0).positions
    v_min = paired[len(text.glyph_mesh(path, a).positions):, 0].min()
    expected = (font.advances[a] + kern) / font.units_per_em
    assert abs(v_min - (alone + expected)) < 1e-12


def test_a_damaged_font_file_is_a_warning(tmp_path, monkeypatch):
    if text.unavailable() is not None and "fontTools" in text.unavailable():
        pytest.skip(text.unavailable())
    fonts = tmp_path / "fonts"
    fonts.mkdir()
    for name in text._FACE_FILES.values():
        (fonts / name).write_bytes(b"\x00\x01\x00\x00" + b"\xff" * 200)
    monkeypatch.setattr(text, "_font_folders", lambda: [fonts])
    text.font_file.cache_clear()
    text._font.cache_clear()
    path = tmp_path / "t.wrl"
    path.write_text('#VRML V1.0 ascii\nSeparator {\nCube { }\nAsciiText { string "HI" }\n}\n')
    try:
        s = clraster.load(path)
    finally:
        monkeypatch.undo()
        text.font_file.cache_clear()
        text._font.cache_clear()
    assert s.n_triangles == 12
    assert any("t.wrl:4" in w and "could not be read" in w for w in s.warnings), s.warnings


@needs_text
def test_text_uses_share_the_character_budget(tmp_path):
    """2**16 uses of one AsciiText: the uses past max_text_characters are not drawn, and
    say so (a use is 6 characters, with its line's end: 166 of them fit, then "HELL")."""
    body = 'DEF T Separator { AsciiText { string "HELLO" } }'
    for _ in range(16):
        body = f"DEF T Separator {{ {body} USE T }}"
    path = tmp_path / "uses.wrl"
    path.write_text(f"#VRML V1.0 ascii\n{body}\n")
    limits = clraster.LoadLimits(max_text_characters=1000)
    s = clraster.load(path, limits=limits)
    per_use = len(text.layout(["HELLO"]).triangles)
    assert s.n_triangles == 166 * per_use + len(text.layout(["HELL"]).triangles)
    assert any("uses.wrl:2" in w and "max_text_characters" in w for w in s.warnings)


@needs_text
def test_text_triangles_count_in_the_triangle_budget(tmp_path):
    path = tmp_path / "t.wrl"
    path.write_text('#VRML V1.0 ascii\nAsciiText { string "HELLO HELLO HELLO" }\n')
    with pytest.raises(clraster.BudgetError):
        clraster.load(path, max_triangles=100)


@needs_text
def test_layout_cost_grows_linearly():
    def cost(n):   # this thread's CPU time: other processes and this process's other
        start = time.thread_time()                   # threads (PoCL's, BLAS's) aside
        text.layout(["The quick brown fox jumps over the lazy dog. " * n])
        return time.thread_time() - start
    cost(10)                                         # glyphs into the cache
    # both sizes past the allocator's reuse of small blocks: arrays of 0.2 M and 2 M vertices
    small = min(cost(100) for _ in range(3))
    large = min(cost(1000) for _ in range(3))
    assert large / small < 20, (small, large)


@needs_text
def test_bad_numbers_take_defaults_with_a_warning(tmp_path):
    path = tmp_path / "t.wrl"
    path.write_text("#VRML V1.0 ascii\nSeparator { FontStyle { size -3 family FANCY "
                    "style (BOLD|WAVY) }\nAsciiText { string [\"A\", \"B\"] spacing nan "
                    "width [-1, inf] justification JUSTIFIED } }\n")
    s = clraster.load(path)
    joined = " ".join(s.warnings)
    assert "FontStyle.size" in joined and "AsciiText.spacing" in joined
    assert "AsciiText.width" in joined
    for what in ("FontStyle.family 'FANCY'", "FontStyle.style 'WAVY'",
                 "AsciiText.justification 'JUSTIFIED'"):
        assert what in joined, (what, s.warnings)
    assert s.n_triangles == len(text.layout(["A", "B"], style={"BOLD"}).triangles)


def test_without_the_text_extra_a_warning_and_nothing_drawn(tmp_path, monkeypatch):
    """fontTools missing (its import blocked), then the fonts missing: each is a warning
    naming the node's file and line, and the rest of the world is drawn."""
    path = tmp_path / "t.wrl"
    path.write_text('#VRML V1.0 ascii\nSeparator {\nCube { }\nAsciiText { string "HI" }\n}\n')
    monkeypatch.setitem(sys.modules, "fontTools", None)
    s = clraster.load(path)
    assert s.n_triangles == 12
    assert any("t.wrl:4" in w and "pip install clraster[text]" in w for w in s.warnings), \
        s.warnings
    monkeypatch.undo()
    if text.unavailable() is None:              # fontTools here: hide the font files
        monkeypatch.setattr(text, "_font_folders", lambda: [tmp_path / "no-fonts"])
        text.font_file.cache_clear()
        try:
            s = clraster.load(path)
        finally:
            monkeypatch.undo()
            text.font_file.cache_clear()
        assert s.n_triangles == 12
        assert any("t.wrl:4" in w and "pip install clraster[text]" in w and "DejaVu" in w
                   for w in s.warnings), s.warnings


@needs_text
@pytest.mark.slow
def test_lit_text_from_behind_matches_the_reference(renderer, tmp_path):
    """Text is two-sided: seen from behind, lit, it is drawn as the float64 reference
    draws it."""
    path = tmp_path / "t.wrl"
    path.write_text("#VRML V1.0 ascii\nSeparator {\n"
                    " PerspectiveCamera { position 1.2 0.3 -3 orientation 0 1 0 3.14159 }\n"
                    " DirectionalLight { direction 0.2 -0.3 1 }\n"
                    " Material { diffuseColor 0.9 0.6 0.2 }\n"
                    ' FontStyle { size 0.8 family SANS style BOLD }\n'
                    ' AsciiText { string ["HELLO", "B8@"] }\n}\n')
    s = clraster.load(path)
    frame = renderer.render(s, 128, 96)
    ref = render_reference(s, 128, 96)
    assert (frame.triangle_id >= 0).sum() > 600
    compare_to_reference("text_from_behind", frame, ref, max_cov_frac=1e-2)


@needs_text
def test_shared_text_world_renders(renderer):
    path = SHARED_VRML / "text" / "vrml_1" / "text.wrl"
    if not path.is_file():
        pytest.skip(f"no {path}")
    s = clraster.load(path)
    assert not [w for w in s.warnings if "AsciiText" in w], s.warnings
    assert s.n_triangles > 10_000
    f = renderer.render(s, 320, 320)
    hit = f.triangle_id >= 0
    assert hit.sum() > 1000
    cols = np.flatnonzero(hit.any(axis=0))
    assert cols[-1] - cols[0] > 160                   # lines across half the view and more
