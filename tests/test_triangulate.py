"""Polygon triangulation: the vectorised convex path decides exactly as the per-face path."""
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
