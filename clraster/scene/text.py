"""AsciiText as filled triangles: the outlines of a real font's glyphs, laid out as VRML 1.0
lays out text.

Font source.  TrueType fonts read by fontTools: DejaVu Serif, DejaVu Sans and DejaVu Sans
Mono (FontStyle ``family`` SERIF, SANS, TYPEWRITER), each with its Bold, Italic/Oblique and
Bold Italic faces (``style`` BOLD, ITALIC).  The files are those matplotlib ships in
``mpl-data/fonts/ttf`` (found without importing matplotlib), else Debian's fonts-dejavu
in ``/usr/share/fonts/truetype/dejavu``.  Both come with the ``text`` extra
(``pip install clraster[text]``); without fontTools or the fonts, :func:`unavailable` says
why and the builder warns and draws no text.

Glyphs.  A glyph's outline (quadratic curves in TrueType, cubic in CFF) is flattened into
polygons with a chord error of at most :data:`FLATTEN_TOLERANCE_EM` (em units).  The fill is
the nonzero winding rule: each contour is kept as an outer boundary (filled inside, empty
outside), a hole (empty inside, filled outside) or dropped (the same on both sides: a
contour inside a filled area of the same direction), judged by the winding of all the
glyph's contours at points just inside and just outside it.  Each hole is joined to the
outer boundary that holds it by a bridge (two coincident edges, David Eberly's construction,
as mapbox/earcut does it) and each outer boundary with its holes is ear-clipped by
:func:`clraster.scene.triangulate.ear_clip_indexed`.  Triangles are counter-clockwise seen
from +Z.  Meshes are cached per (font file, glyph) in a module-level LRU (:func:`glyph_mesh`).

Layout (VRML 1.0).  The em is ``size`` object units.  Line i has its baseline at
y = -i * spacing * size (the first line on y = 0); a line is an entry of ``string``, or a
part of one between line breaks (CR, LF or CRLF).  Glyphs advance by the font's advance
widths and its kerning pairs (the ``kern`` table; GPOS kerning is not read).  Justification
LEFT starts each line at x = 0, RIGHT ends it there, CENTER centres it on it.  ``width[i]``
> 0 scales line i along x to that width.  Text lies in z = 0 and faces +Z; it is not solid.
Other control characters are skipped; characters the font lacks draw its .notdef glyph;
both are reported once per node."""
import contextlib
import functools
import importlib.util
import math
import re
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import SceneError
from .triangulate import _GaveUp, ear_clip_indexed

#: largest distance between a curve and the chords that replace it, in em units: 1/1000 em
#: is under a pixel for text up to 1000 pixels to the em (DejaVu Serif's 'O': 94 triangles;
#: the printable ASCII glyphs: 37-45 on average, 177 at most)
FLATTEN_TOLERANCE_EM = 1e-3
#: glyph meshes kept by the module's cache (a DejaVu glyph: about 2 KiB of arrays)
GLYPH_CACHE_SIZE = 4096
#: relative difference between the triangles' area and the outline's area above which a
#: glyph is reported as badly filled (ear clipping of a polygon that crosses itself)
AREA_TOLERANCE = 1e-6

_FAMILIES = ("SERIF", "SANS", "TYPEWRITER")
#: font file of each (family, bold, italic)
_FACE_FILES = {
    ("SERIF", False, False): "DejaVuSerif.ttf",
    ("SERIF", True, False): "DejaVuSerif-Bold.ttf",
    ("SERIF", False, True): "DejaVuSerif-Italic.ttf",
    ("SERIF", True, True): "DejaVuSerif-BoldItalic.ttf",
    ("SANS", False, False): "DejaVuSans.ttf",
    ("SANS", True, False): "DejaVuSans-Bold.ttf",
    ("SANS", False, True): "DejaVuSans-Oblique.ttf",
    ("SANS", True, True): "DejaVuSans-BoldOblique.ttf",
    ("TYPEWRITER", False, False): "DejaVuSansMono.ttf",
    ("TYPEWRITER", True, False): "DejaVuSansMono-Bold.ttf",
    ("TYPEWRITER", False, True): "DejaVuSansMono-Oblique.ttf",
    ("TYPEWRITER", True, True): "DejaVuSansMono-BoldOblique.ttf",
}
#: where Debian's fonts-dejavu (-core, -extra) put the files, looked at after matplotlib's
_DEBIAN_FOLDER = Path("/usr/share/fonts/truetype/dejavu")
_LINE_BREAK = re.compile(r"\r\n|\r|\n")
#: a point this far (in font units) beside a contour's edge tests which side is filled
_SIDE_STEP_UNITS = 1e-3


class FontReadError(SceneError):
    """A font file that fontTools could not read (damaged, or not the expected font)."""


class TextMesh(NamedTuple):
    """The triangles of one AsciiText in its own space."""
    positions: np.ndarray          # (P, 3) float64 object units, z = 0
    triangles: np.ndarray          # (T, 3) int64 indices into positions, CCW seen from +Z
    vertex_line: np.ndarray        # (P,) int64 line of each vertex (PER_PART materials)
    uv: np.ndarray                 # (P, 2) float64 position / size: texture coordinates
    characters: int                # characters given, each line's end counting as one
    notes: tuple                   # (kind, message) of what was skipped or substituted


class _Glyph(NamedTuple):
    """A glyph's filled outline in em units."""
    positions: np.ndarray          # (P, 2) float64 em units, the baseline at y = 0
    triangles: np.ndarray          # (T, 3) int64 CCW
    advance: float                 # em units
    area_ok: bool                  # the triangles cover the outline's area


class _Font(NamedTuple):
    path: str
    units_per_em: float
    cmap: dict                     # code point -> glyph name
    glyph_set: object              # fontTools glyph set
    advances: dict                 # glyph name -> advance width, font units
    kerning: dict                  # (left, right) glyph names -> adjustment, font units
    notdef: str                    # the glyph drawn for characters the font lacks


def _font_folders():
    """Folders that may hold the DejaVu files: matplotlib's (its package folder found
    without importing it), then Debian's."""
    folders = []
    try:
        spec = importlib.util.find_spec("matplotlib")
    except (ImportError, ValueError):
        spec = None
    if spec is not None and spec.origin:
        folders.append(Path(spec.origin).parent / "mpl-data" / "fonts" / "ttf")
    folders.append(_DEBIAN_FOLDER)
    return folders


@functools.lru_cache(maxsize=None)
def font_file(family, bold, italic):
    """Path (str) of the font file for a FontStyle, or None when none is installed."""
    name = _FACE_FILES[(family, bool(bold), bool(italic))]
    for folder in _font_folders():
        path = folder / name
        if path.is_file():
            return str(path)
    return None


def unavailable():
    """None when text can be drawn; else why not (a sentence naming what to install)."""
    try:
        found = importlib.util.find_spec("fontTools") is not None
    except (ImportError, ValueError):          # a module entry without a spec
        found = False
    if not found:
        return "AsciiText needs the 'text' extra: pip install clraster[text] (fontTools)"
    missing = sorted({f for f, b, i in _FACE_FILES if font_file(f, b, i) is None})
    if missing:
        return ("AsciiText needs the 'text' extra: pip install clraster[text] (the DejaVu "
                f"fonts matplotlib ships; none found for {', '.join(missing)})")
    return None


@functools.lru_cache(maxsize=len(_FACE_FILES))
def _font(path):
    """The font at ``path``, read once (tables are decoded as glyphs are asked for)."""
    with _font_errors(path):
        from fontTools.ttLib import TTFont       # the 'text' extra; checked by unavailable()
        tt = TTFont(path, lazy=True)
        metrics = tt["hmtx"].metrics
        kerning = {}
        if "kern" in tt:
            for table in tt["kern"].kernTables:
                if getattr(table, "format", None) == 0:
                    for pair, value in table.kernTable.items():
                        kerning.setdefault(pair, value)
        upem = tt["head"].unitsPerEm
        if not 16 <= upem <= 16384:                      # the range OpenType allows
            raise FontReadError(f"font file {path} has {upem} units to the em")
        return _Font(path, float(upem), dict(tt.getBestCmap() or {}),
                     tt.getGlyphSet(), {g: m[0] for g, m in metrics.items()}, kerning,
                     tt.getGlyphOrder()[0])


@contextlib.contextmanager
def _font_errors(path):
    """fontTools' failures on a damaged font file (or a broken fontTools) as a FontReadError
    naming the file: it raises what its parsers meet (struct.error, KeyError,
    AssertionError, TTLibError ...), so every Exception is caught here, around the reading
    of the file only."""
    try:
        yield
    except FontReadError:
        raise
    except Exception as exc:
        raise FontReadError(f"font file {path} could not be read ({type(exc).__name__})") \
            from exc


def _pen_class():
    """A fontTools pen that flattens an outline into closed polygons (lists of points)."""
    from fontTools.pens.basePen import BasePen

    class FlatteningPen(BasePen):
        def __init__(self, glyph_set, tolerance_units):
            super().__init__(glyph_set)
            self.tolerance = tolerance_units
            self.contours = []
            self._points = None

        def _moveTo(self, pt):
            self._points = [pt]

        def _lineTo(self, pt):
            self._points.append(pt)

        def _qCurveToOne(self, p1, p2):
            p0 = self._getCurrentPoint()
            # a quadratic's chords of parameter step h stray by |p0 - 2 p1 + p2| h^2 / 4
            dev = math.hypot(p0[0] - 2 * p1[0] + p2[0], p0[1] - 2 * p1[1] + p2[1])
            n = max(1, math.ceil(math.sqrt(dev / (4 * self.tolerance))))
            for i in range(1, n + 1):
                t = i / n
                a, b, c = (1 - t) ** 2, 2 * t * (1 - t), t * t
                self._points.append((a * p0[0] + b * p1[0] + c * p2[0],
                                     a * p0[1] + b * p1[1] + c * p2[1]))

        def _curveToOne(self, p1, p2, p3):
            p0 = self._getCurrentPoint()
            # a cubic's second derivative is at most 6 max|p_i - 2 p_i+1 + p_i+2|, and its
            # chords of step h stray by at most that times h^2 / 8
            dev = max(math.hypot(p0[0] - 2 * p1[0] + p2[0], p0[1] - 2 * p1[1] + p2[1]),
                      math.hypot(p1[0] - 2 * p2[0] + p3[0], p1[1] - 2 * p2[1] + p3[1]))
            n = max(1, math.ceil(math.sqrt(6 * dev / (8 * self.tolerance))))
            for i in range(1, n + 1):
                t = i / n
                a, b, c, d = (1 - t) ** 3, 3 * t * (1 - t) ** 2, 3 * t * t * (1 - t), t ** 3
                self._points.append((a * p0[0] + b * p1[0] + c * p2[0] + d * p3[0],
                                     a * p0[1] + b * p1[1] + c * p2[1] + d * p3[1]))

        def _closePath(self):
            if self._points:
                self.contours.append(self._points)
            self._points = None

        _endPath = _closePath          # an open contour is filled as if closed

    return FlatteningPen


def _clean(points):
    """(n, 2) float64 of a closed contour without consecutive repeats (cyclically) nor
    straight corners; None when fewer than 3 corners or no area are left."""
    p = np.asarray(points, np.float64)
    keep = np.r_[True, (p[1:] != p[:-1]).any(axis=1)]
    p = p[keep]
    if len(p) > 1 and (p[0] == p[-1]).all():
        p = p[:-1]
    while len(p) >= 3:
        prev, nxt = np.roll(p, 1, axis=0), np.roll(p, -1, axis=0)
        cross = ((p[:, 0] - prev[:, 0]) * (nxt[:, 1] - prev[:, 1])
                 - (p[:, 1] - prev[:, 1]) * (nxt[:, 0] - prev[:, 0]))
        straight = cross == 0
        if not straight.any():
            break
        p = p[~straight]
    if len(p) < 3 or _signed_area(p) == 0:
        return None
    return p


def _signed_area(p):
    """Shoelace area of a closed polygon (n, 2): positive when counter-clockwise."""
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _winding(contours, pts):
    """(k,) int winding numbers of the closed polygons ``contours`` at points (k, 2)."""
    w = np.zeros(len(pts), np.int64)
    px, py = pts[:, 0][:, None], pts[:, 1][:, None]
    for c in contours:
        x0, y0 = c[:, 0][None], c[:, 1][None]
        x1, y1 = np.roll(c[:, 0], -1)[None], np.roll(c[:, 1], -1)[None]
        side = (x1 - x0) * (py - y0) - (px - x0) * (y1 - y0)      # > 0: point left of edge
        up = (y0 <= py) & (y1 > py) & (side > 0)
        down = (y1 <= py) & (y0 > py) & (side < 0)
        w += up.sum(axis=1) - down.sum(axis=1)
    return w


def _side_points(c, area):
    """Points just inside and just outside contour ``c`` (beside its longest edge)."""
    nxt = np.roll(c, -1, axis=0)
    d = nxt - c
    k = int(np.argmax(np.hypot(d[:, 0], d[:, 1])))
    mid = (c[k] + nxt[k]) / 2
    left = np.array([-d[k, 1], d[k, 0]]) / math.hypot(d[k, 0], d[k, 1])
    inward = left if area > 0 else -left
    return mid + _SIDE_STEP_UNITS * inward, mid - _SIDE_STEP_UNITS * inward


def _fill_regions(contours):
    """[(outer (n, 2) CCW, [holes (m, 2) CW])] of a glyph's polygons under the nonzero
    rule (see the module docstring)."""
    areas = [_signed_area(c) for c in contours]
    sides = np.array([p for c, a in zip(contours, areas) for p in _side_points(c, a)])
    filled = (_winding(contours, sides) != 0).reshape(-1, 2)
    outers, holes = [], []
    for c, a, (inside, outside) in zip(contours, areas, filled):
        if inside and not outside:
            outers.append((c if a > 0 else c[::-1], abs(a)))
        elif outside and not inside:
            holes.append(c if a < 0 else c[::-1])
    regions = [(outer, []) for outer, _ in outers]
    for hole in holes:
        # the smallest outer boundary around the hole holds it
        best = None
        for i, (outer, a) in enumerate(outers):
            if _winding([outer], hole[:1])[0] != 0 and (best is None or a < outers[best][1]):
                best = i
        if best is not None:
            regions[best][1].append(hole)
    return regions


def _in_wedge(ring, k, d):
    """Whether direction ``d`` from corner k of ``ring`` (list of (x, y)) points into the
    filled side of that corner (the filled side is on the left of every edge)."""
    n = len(ring)
    v, a, c = ring[k], ring[k - 1], ring[(k + 1) % n]
    t_next = math.atan2(c[1] - v[1], c[0] - v[0])
    t_prev = math.atan2(a[1] - v[1], a[0] - v[0])
    t_d = math.atan2(d[1], d[0])
    span = (t_prev - t_next) % (2 * math.pi)
    off = (t_d - t_next) % (2 * math.pi)
    return 0 < off < span or span == 0


def _bridge_corner(ring, m):
    """Index of the corner of ``ring`` that point ``m`` (inside the ring's filled area, the
    rightmost corner of a hole) is joined to: Eberly's visible corner along +x, or None."""
    mx, my = m
    n = len(ring)
    best_x, best_k = math.inf, None
    for k in range(n):
        (ax, ay), (bx, by) = ring[k], ring[(k + 1) % n]
        if not (ay <= my <= by and ay < by):          # edges going up have inside on west
            continue
        x = ax + (my - ay) * (bx - ax) / (by - ay)
        if mx <= x < best_x:
            best_x, best_k = x, k
    if best_k is None:
        return None
    a, b = best_k, (best_k + 1) % n
    if ring[a] == (best_x, my):
        p = a
    elif ring[b] == (best_x, my):
        p = b
    else:
        p = a if ring[a][0] > ring[b][0] else b
        # a reflex corner inside the triangle (m, hit point, p) hides p: take the one
        # nearest the ray in angle, then in distance
        px, py = ring[p]
        tri = ((mx, my), (best_x, my), (px, py))
        best_key = None
        for k in range(n):
            q = ring[k]
            if q == ring[p] or not _in_triangle(q, tri) or not _reflex(ring, k):
                continue
            key = (abs(math.atan2(q[1] - my, q[0] - mx)), math.hypot(q[0] - mx, q[1] - my))
            if best_key is None or key < best_key:
                best_key, p = key, k
    # several corners at p's position (earlier bridges): take the one m is seen from
    copies = [k for k in range(n) if ring[k] == ring[p]]
    if len(copies) > 1:
        d = (mx - ring[p][0], my - ring[p][1])
        seen = [k for k in copies if _in_wedge(ring, k, d)]
        p = seen[0] if seen else p
    return p


def _in_triangle(q, tri):
    (ax, ay), (bx, by), (cx, cy) = tri
    d1 = (bx - ax) * (q[1] - ay) - (by - ay) * (q[0] - ax)
    d2 = (cx - bx) * (q[1] - by) - (cy - by) * (q[0] - bx)
    d3 = (ax - cx) * (q[1] - cy) - (ay - cy) * (q[0] - cx)
    return (d1 >= 0 and d2 >= 0 and d3 >= 0) or (d1 <= 0 and d2 <= 0 and d3 <= 0)


def _reflex(ring, k):
    n = len(ring)
    (ax, ay), (bx, by), (cx, cy) = ring[k - 1], ring[k], ring[(k + 1) % n]
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax) < 0


def _merge_holes(outer, holes):
    """One ring ((n, 2) float64, filled on its left) of an outer boundary joined to its
    holes by bridges, or None when a hole finds no corner to join."""
    ring = [tuple(p) for p in outer.tolist()]
    for hole in sorted(holes, key=lambda h: -float(h[:, 0].max())):
        m = int(np.argmax(hole[:, 0]))
        start = [tuple(p) for p in np.roll(hole, -m, axis=0).tolist()]
        k = _bridge_corner(ring, start[0])
        if k is None:
            return None
        ring = ring[:k + 1] + start + [start[0]] + ring[k:]
    return np.array(ring, np.float64)


def _triangulate_region(outer, holes):
    """(positions (n, 2), triangles (t, 3)) of one filled region, or None on failure."""
    ring = _merge_holes(outer, holes) if holes else outer
    if ring is None:
        return None
    try:
        tris = ear_clip_indexed(ring)
    except _GaveUp:
        return None
    if tris is None:
        return None
    return ring, np.asarray(tris, np.int64).reshape(-1, 3)


@functools.lru_cache(maxsize=GLYPH_CACHE_SIZE)
def glyph_mesh(path, glyph_name):
    """The filled outline of glyph ``glyph_name`` of the font file ``path`` in em units,
    flattened to FLATTEN_TOLERANCE_EM (cached: see :data:`GLYPH_CACHE_SIZE`)."""
    font = _font(path)
    upem = font.units_per_em
    with _font_errors(path):
        pen = _pen_class()(font.glyph_set, FLATTEN_TOLERANCE_EM * upem)
        font.glyph_set[glyph_name].draw(pen)
    contours = [c for c in map(_clean, pen.contours) if c is not None]
    positions, triangles, base = [], [], 0
    area_ok, outline_area, tri_area = True, 0.0, 0.0
    for outer, holes in (_fill_regions(contours) if contours else []):
        outline_area += _signed_area(outer) + sum(_signed_area(h) for h in holes)
        done = _triangulate_region(outer, holes)
        if done is None:
            area_ok = False
            continue
        ring, tris = done
        p = ring[tris]
        tri_area += 0.5 * float(np.sum((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
                                       - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0])))
        positions.append(ring)
        triangles.append(tris + base)
        base += len(ring)
    if abs(tri_area - outline_area) > AREA_TOLERANCE * max(abs(outline_area), 1.0):
        area_ok = False
    pos = np.concatenate(positions) / upem if positions else np.zeros((0, 2))
    tris = np.concatenate(triangles) if triangles else np.zeros((0, 3), np.int64)
    pos.flags.writeable = tris.flags.writeable = False
    return _Glyph(pos, tris, font.advances.get(glyph_name, 0) / upem, area_ok)


def _ragged_range(counts):
    """(sum(counts),) 0..c-1 for each c in counts, concatenated."""
    total = int(counts.sum())
    starts = np.repeat(np.cumsum(counts) - counts, counts)
    return np.arange(total, dtype=np.int64) - starts


def layout(strings, family="SERIF", style=(), size=10.0, spacing=1.0,
           justification="LEFT", widths=(), max_characters=None):
    """A :class:`TextMesh` of AsciiText ``strings`` (list of str) under a FontStyle
    (``family`` SERIF/SANS/TYPEWRITER, ``style`` a set of BOLD/ITALIC, ``size`` object
    units to the em), ``spacing`` (lines apart, in ems), ``justification``
    LEFT/CENTER/RIGHT and ``widths`` (object units per line, 0: natural).  At most
    ``max_characters`` characters are laid out (None: all); ``characters`` says how many
    there were (each line's end counts as one).  Raises FontReadError for a font file that
    cannot be read.  Call only when :func:`unavailable` is None."""
    family = family if family in _FAMILIES else "SERIF"
    path = font_file(family, "BOLD" in style, "ITALIC" in style)
    font = _font(path)
    notes = []
    characters = sum(len(s) + 1 for s in strings)
    if max_characters is not None and characters > max_characters:
        kept, left = [], max_characters
        for s in strings:
            if left <= 0:
                break
            kept.append(s[:left])
            left -= len(s) + 1
        strings = kept
    lines = [part for s in strings for part in _LINE_BREAK.split(s)]
    cmap, kerning = font.cmap, font.kerning
    glyph_ids, names = {}, []
    inst_glyph, inst_x, inst_line, inst_scale = [], [], [], []
    controls = unknown = 0
    for i, line in enumerate(lines):
        pen_units, prev, first = 0.0, None, len(inst_glyph)
        for ch in line:
            cp = ord(ch)
            if cp < 0x20 or 0x7F <= cp < 0xA0:
                controls += 1
                continue
            name = cmap.get(cp)
            if name is None:
                unknown += 1
                name = font.notdef
            if prev is not None:
                pen_units += kerning.get((prev, name), 0)
            g = glyph_ids.get(name)
            if g is None:
                g = glyph_ids[name] = len(names)
                names.append(name)
            inst_glyph.append(g)
            inst_x.append(pen_units)
            pen_units += font.advances.get(name, 0)
            prev = name
        natural = pen_units / font.units_per_em * size          # object units
        width = float(widths[i]) if i < len(widths) else 0.0
        scale = width / natural if width > 0 and natural > 0 else 1.0
        shift = {"LEFT": 0.0, "RIGHT": -natural * scale, "CENTER": -natural * scale / 2}
        n_line = len(inst_glyph) - first
        inst_line.extend([i] * n_line)
        inst_scale.extend([(scale, shift.get(justification, 0.0))] * n_line)
    if controls:
        notes.append(("text-control", f"{controls} control characters skipped"))
    if unknown:
        notes.append(("text-glyph", f"{unknown} characters the font {Path(path).name} lacks "
                      "drawn as its .notdef glyph"))
    glyphs = [glyph_mesh(path, name) for name in names]
    bad = [name for name, g in zip(names, glyphs) if not g.area_ok]
    if bad:
        notes.append(("text-fill", f"glyphs {', '.join(bad[:5])} of {Path(path).name} could "
                      "not be filled exactly; parts of them are missing"))
    if not inst_glyph:
        return TextMesh(np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros(0, np.int64),
                        np.zeros((0, 2)), characters, tuple(notes))
    gid = np.asarray(inst_glyph, np.int64)
    n_pos = np.array([len(g.positions) for g in glyphs], np.int64)
    n_tri = np.array([len(g.triangles) for g in glyphs], np.int64)
    all_pos = np.concatenate([g.positions for g in glyphs])               # em units
    all_tri = np.concatenate([g.triangles for g in glyphs])
    pos_start = np.cumsum(n_pos) - n_pos
    tri_start = np.cumsum(n_tri) - n_tri
    line = np.asarray(inst_line, np.int64)
    scale_shift = np.asarray(inst_scale, np.float64).reshape(-1, 2)
    # vertices of every character: its glyph's, placed on its line
    v_inst = np.repeat(np.arange(len(gid)), n_pos[gid])
    v_src = pos_start[gid][v_inst] + _ragged_range(n_pos[gid])
    em = all_pos[v_src] * size                                           # object units
    x = (np.asarray(inst_x, np.float64)[v_inst] / font.units_per_em * size + em[:, 0]) \
        * scale_shift[v_inst, 0] + scale_shift[v_inst, 1]
    y = em[:, 1] - line[v_inst] * float(spacing) * size
    positions = np.column_stack([x, y, np.zeros(len(x))])
    # triangles of every character, moved to its vertices
    t_inst = np.repeat(np.arange(len(gid)), n_tri[gid])
    t_src = tri_start[gid][t_inst] + _ragged_range(n_tri[gid])
    v_base = np.cumsum(n_pos[gid]) - n_pos[gid]
    triangles = all_tri[t_src] + v_base[t_inst][:, None]
    return TextMesh(positions, triangles, line[v_inst], positions[:, :2] / size, characters,
                    tuple(notes))
