"""Polygon triangulation: the vectorised paths decide exactly as the per-face path; folded,
non-finite, huge, tiny and collinear faces."""
import hashlib
import warnings

import numpy as np
import pytest

from clraster.scene import triangulate as tg


def _polygon_soup(rng, n_faces):
    """Faces of 3..10 corners: convex (regular, jittered), concave (stars), with repeated
    indices, collinear corners, non-planar, tiny and zero-area ones."""
    positions, index = [], []
    for _ in range(n_faces):
        n = int(rng.integers(3, 11))
        kind = rng.integers(0, 6)
        ang = np.sort(rng.uniform(0, 2 * np.pi, n)) if kind == 1 else np.linspace(
            0, 2 * np.pi, n, endpoint=False)
        r = np.where(np.arange(n) % 2, 0.4, 1.0) if kind == 2 else np.ones(n)
        pts = np.column_stack([r * np.cos(ang), r * np.sin(ang), np.zeros(n)])
        if kind == 3:
            pts[:, 2] = rng.normal(0, 0.3, n)                 # non-planar
        if kind == 4:
            pts *= 1e-9                                       # tiny
        if kind == 5:
            pts[:, 1] = 0.0                                   # zero area (collinear)
        if rng.uniform() < 0.5:                               # arbitrary orientation
            q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
            pts = pts @ q
        if rng.uniform() < 0.2:                               # a point twice, two indices
            k = int(rng.integers(0, n))
            pts = np.insert(pts, k, pts[k], axis=0)
            n += 1
        base = sum(len(p) for p in positions)
        idx = list(range(base, base + n))
        if rng.uniform() < 0.2:
            k = int(rng.integers(0, n))
            idx.insert(k, idx[k])                             # a consecutive repeat
        if rng.uniform() < 0.1:
            idx.append(idx[0])                                # a closing repeat
        positions.append(pts + rng.normal(0, 5, 3))
        index += idx + [-1]
    return np.concatenate(positions), np.array(index)


@pytest.mark.parametrize("seed", range(6))
def test_vectorised_path_equals_per_face_path(seed, monkeypatch):
    rng = np.random.default_rng(seed)
    positions, index = _polygon_soup(rng, 400)
    fast = tg.triangulate(index, positions)
    monkeypatch.setattr(tg, "VECTOR_MAX_CORNERS", 3)          # every polygon face by face
    slow = tg.triangulate(index, positions)
    for a, b in zip(fast, slow):
        np.testing.assert_array_equal(a, b)
    assert len(fast[0]) > 400                                 # real triangles came out


#: sha256 of the soups' triangles and faces (seeds 0-7): polygons of up to
#: SMALL_MAX_CORNERS corners keep the triangles of the corner-order ear clipper, bit for
#: bit; re-pin only for a change made on purpose, and say why
SOUP_DIGEST = "c2c1e892c7943be25d4cf1b2bef1f9edd6717a5b668dd70c00c4b0bd4c0713fe"


def test_small_polygons_keep_their_pinned_triangles():
    digest = hashlib.sha256()
    for seed in range(8):
        positions, index = _polygon_soup(np.random.default_rng(seed), 400)
        tris, faces, _ = tg.triangulate(index, positions)
        digest.update(tris.tobytes())
        digest.update(faces.tobytes())
    assert digest.hexdigest() == SOUP_DIGEST


def test_convex_quads_become_two_triangles_in_file_order():
    positions = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [2, 1, 0.0]])
    index = np.array([0, 1, 2, 3, -1, 1, 4, 5, -1, 1, 4, 5, 2, -1])
    tris, faces, n_faces = tg.triangulate(index, positions)
    assert n_faces == 3 and faces.tolist() == [0, 0, 1, 2, 2]
    assert index[tris].tolist() == [[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 4, 5], [1, 5, 2]]


def test_coincident_points_do_not_hide_a_reflex_corner():
    """An L-shaped face whose reflex corner is given four times under different indices
    (as in real exporters' files): the zero-length edges must not make it look convex, or
    the fan would overlap itself."""
    pts = np.array([[0, .5, 0], [2.5, .5, 0], [2.5, .5, 0], [2.5, .5, 0], [2.5, .5, 0],
                    [2.5, 1.85, 0], [2.85, 1.85, 0], [2.85, .15, 0], [0, .15, 0], [0, .15, 0]])
    index = np.r_[np.arange(10), -1]
    tris, _, _ = tg.triangulate(index, pts)
    p = pts[index[tris]]
    signed = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2] / 2
    assert (signed < 0).all()                   # all wound like the outline (clockwise)
    assert -signed.sum() == pytest.approx(2.85 * 0.35 + 0.35 * 1.35)  # no overlap


def test_three_corner_faces_keep_what_the_per_face_path_keeps():
    """Triangles whose corners share a position under different indices (or repeat an
    index) are dropped by the vectorised path as the per-face path's cleaning drops them."""
    rng = np.random.default_rng(7)
    positions = rng.integers(0, 3, (60, 3)).astype(float)     # 27 places for 60 points
    corners = rng.integers(0, 60, (500, 3))
    index = np.c_[corners, np.full(500, -1)].ravel()
    tris, faces, n_faces = tg.triangulate(index, positions)
    kept = [f for f in range(500)
            if len(tg._clean(np.arange(4 * f, 4 * f + 3), index, positions)) == 3]
    assert n_faces == 500 and 100 < len(kept) < 450
    assert faces.tolist() == kept
    assert (tris == 4 * faces[:, None] + np.arange(3)).all()
    one = tg.triangulate(np.array([0, 1, 2, -1]), np.array([[0, 0, 0], [1, 0, 0], [1, 0, 0.]]))
    assert one[0].shape == (0, 3)


def _folded_kite(half_width, fold_deg):
    """Kite A B C D, A B C a right triangle, folded along its diagonal A-C by ``fold_deg``
    degrees (D leaves the plane)."""
    a, b, c = np.array([0, 0, 0.]), np.array([1, 0, 0.]), np.array([1, 1, 0.])
    across = np.array([-half_width, half_width, 0])
    t = np.radians(fold_deg)
    d = (a + c) / 2 + np.cos(t) * across + np.sin(t) * np.linalg.norm(across) * np.array([0, 0, 1])
    return np.array([a, b, c, d])


def _areas(points):
    """(T,) 3-D areas of triangles given as (T, 3, 3) corner positions."""
    return np.linalg.norm(np.cross(points[:, 1] - points[:, 0], points[:, 2] - points[:, 0]),
                          axis=1) / 2


def test_folded_quads_become_two_triangles_and_are_reported():
    """Quads folded so far that their projection on the Newell plane is a bow-tie, or
    flattens one half into a line: ear clipping keeps one triangle, the fan keeps both."""
    quads = [_folded_kite(1.0, 89), _folded_kite(0.5, 135), _folded_kite(2.0, 120)]
    positions = np.concatenate(quads)
    index = np.array([0, 1, 2, 3, -1, 4, 5, 6, 7, -1, 8, 9, 10, 11, -1])
    messages = []
    tris, faces, _ = tg.triangulate(index, positions, warn=messages.append)
    assert faces.tolist() == [0, 0, 1, 1, 2, 2]
    assert (index[tris] % 4).tolist() == [[0, 1, 2], [0, 2, 3]] * 3     # fans
    for f, quad in enumerate(quads):
        expected = _areas(quad[[[0, 1, 2], [0, 2, 3]]]).sum()
        assert _areas(positions[index[tris[faces == f]]]).sum() == pytest.approx(expected)
    assert messages == ["3 folded or self-crossing faces triangulated as fans "
                        "(ear clipping lost area)"]


def test_concave_faces_anywhere_raise_no_area_warning():
    """The area check never fires on faces ear clipping tiles: stars and L shapes, tiny,
    far from the origin, turned any way."""
    rng = np.random.default_rng(3)
    positions, index, base = [], [], 0
    for _ in range(200):
        n = int(rng.integers(5, 40))
        ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
        r = rng.uniform(0.3, 1.0, n)
        pts = np.column_stack([r * np.cos(ang), r * np.sin(ang), np.zeros(n)])
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        pts = pts @ q * 10.0 ** rng.uniform(-9, 3) + rng.normal(0, 10.0 ** rng.uniform(0, 5), 3)
        index += list(range(base, base + n)) + [-1]
        positions.append(pts)
        base += n
    messages = []
    tris, faces, _ = tg.triangulate(np.array(index), np.concatenate(positions),
                                    warn=messages.append)
    assert messages == [] and len(np.unique(faces)) == 200


def test_non_finite_corners_drop_their_faces_with_one_message():
    positions = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                          [np.nan, 0, 0], [0, np.inf, 0.]])
    index = np.array([0, 1, 2, 3, -1, 0, 1, 4, -1, 0, 1, 2, 5, 3, -1, 4, 0, 1, 2, -1,
                      5, 0, 1, 2, 3, 4, 5, 0, 1, 2, 3, 4, 5, 0, 1, 2, 3, 4, 5, 2, -1])
    messages = []
    with warnings.catch_warnings():
        warnings.simplefilter("error")                        # no numpy warning leaks
        tris, faces, n_faces = tg.triangulate(index, positions, warn=messages.append)
    assert n_faces == 5 and faces.tolist() == [0, 0]
    assert messages == ["4 faces with a corner at a non-finite position dropped"]


@pytest.mark.parametrize("scale", [2.0 ** 1000, 1e300, 1e-300, 2.0 ** -1000])
def test_huge_and_tiny_coordinates_triangulate_as_at_unit_size(scale):
    """Coordinates whose products overflow or underflow float64 are triangulated as the
    same face at unit size is, without numpy warnings."""
    ell = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2.]])
    ang = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    radius = np.where(np.arange(40) % 2, 0.4, 1.0)
    star = np.column_stack([radius * np.cos(ang), radius * np.sin(ang)])
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1.]])
    faces2 = [ell, star, square, square[:3]]
    positions = np.concatenate([np.c_[f, np.full(len(f), 0.5)] for f in faces2]) + 3.0
    sizes = np.cumsum([0] + [len(f) for f in faces2])
    index = np.concatenate([np.r_[np.arange(a, b), -1] for a, b in zip(sizes[:-1], sizes[1:])])
    unit = tg.triangulate(index, positions)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        messages = []
        scaled = tg.triangulate(index, positions * scale, warn=messages.append)
    assert messages == []
    for a, b in zip(unit, scaled):
        np.testing.assert_array_equal(a, b)
    assert len(unit[0]) == 4 + 38 + 2 + 1


def test_collinear_and_repeated_faces_never_raise():
    k = np.arange(40.0)
    lines = [np.c_[k, 2 * k, 3 * k], np.c_[k * 0.1, k * 0.3 + 0.7, k * 0.7 - 0.2],
             np.c_[np.cos(k) * 1e-3 + 5, k * 0 + 1, k * 0], np.zeros((40, 3)) + 7]
    for pts in lines:
        for n in (4, 8, 40):
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                tris, _, _ = tg.triangulate(np.r_[np.arange(n), -1], pts[:n], warn=lambda m: None)
            assert _areas(pts[tris]).sum() < 1e-9                     # nothing of area
