"""The block passes of the loader give the arrays of the element-by-element ones.

Crease normals at creased vertices are summed per vertex degree over (vertices, degree)
blocks, and vertex sharing ranks rows by one unstable sort: each is checked here against
the straightforward computation it replaces (bit for bit), at degrees on both sides of the
block limit, and for cost by growth (10x the shapes, about 10x the CPU time)."""
import time

import numpy as np
import pytest

from clraster.scene import normals
from clraster.scene.normals import crease_normals, crease_vertices
from clraster.scene.vrml_build import _first_seen, _unique_rows


def fan_and_noise(n_rim, n_noise, seed):
    """A fan whose centre has ``n_rim`` triangles (a vertex of high degree) and a cloud of
    random triangles (low degrees, creased and smooth vertices, some degenerate)."""
    rng = np.random.default_rng(seed)
    ang = np.linspace(0, 2 * np.pi, n_rim, endpoint=False)
    rim = np.column_stack([np.cos(ang), np.sin(ang), rng.normal(0, 0.3, n_rim)])
    cloud = rng.normal(size=(40, 3))
    positions = np.vstack([[0.0, 0.0, 1.0], rim, cloud])
    fan = [(0, 1 + i, 1 + (i + 1) % n_rim) for i in range(n_rim)]
    noise = [tuple(rng.choice(40, 3, replace=False) + n_rim + 1) for _ in range(n_noise)]
    noise.append((n_rim + 1, n_rim + 1, n_rim + 2))           # a degenerate triangle
    return positions, np.array(fan + noise, np.int64)


def reference_corner_normals(positions, triangles, crease_angle, faces):
    """Each corner's normal by the definition: the normalised sum, in triangle order, of
    the unit normals of the faces at its vertex within the crease angle of its own face
    (its own face always, each face once)."""
    tri = np.asarray(triangles)
    face_id = np.arange(len(tri)) if faces is None else np.asarray(faces)
    fn = normals.face_normals(positions, tri, face_id if faces is not None else None)
    angle = np.broadcast_to(np.asarray(crease_angle, float), (len(tri),))
    out = np.zeros((len(tri), 3, 3))
    for t in range(len(tri)):
        for j in range(3):
            v = tri[t, j]
            total, seen = np.zeros(3), set()
            for u in range(len(tri)):
                if v not in tri[u] or face_id[u] in seen:
                    continue
                seen.add(face_id[u])
                cos_t = np.cos(float(angle[t]))
                if face_id[u] == face_id[t] or np.einsum("i,i", fn[t], fn[u]) > cos_t:
                    total = total + fn[u]
            length = np.sqrt(total @ total)
            out[t, j] = total / length if length > 0 else 0.0
    return out


@pytest.mark.parametrize("n_rim", [5, normals.BLOCK_MAX_DEGREE, normals.BLOCK_MAX_DEGREE + 1, 40])
def test_block_and_prefix_passes_give_the_same_bits(monkeypatch, n_rim):
    positions, tris = fan_and_noise(n_rim, 60, seed=n_rim)
    rng = np.random.default_rng(n_rim)
    faces = np.sort(rng.integers(0, len(tris), len(tris)))     # polygons of several triangles
    angles = [0.0, 0.5, 1.2, 3.0, rng.uniform(0, 3, len(tris))]
    blocks = [crease_normals(positions, tris, a, faces) for a in angles]
    monkeypatch.setattr(normals, "BLOCK_MAX_DEGREE", 0)           # every vertex by prefix
    prefix = [crease_normals(positions, tris, a, faces) for a in angles]
    for b, p in zip(blocks, prefix):
        assert np.array_equal(b.view(np.uint64), p.view(np.uint64))


def test_creased_corner_normals_follow_the_definition():
    positions, tris = fan_and_noise(14, 25, seed=3)
    tris = tris[:-1]                  # without the degenerate one (it takes its vertex's mean)
    for angle in (0.3, 1.0, np.linspace(0.1, 2.5, len(tris))):
        got = crease_normals(positions, tris, angle)
        assert np.allclose(got, reference_corner_normals(positions, tris, angle, None),
                           atol=1e-12)


def test_a_subset_of_triangles_gets_the_rows_of_the_whole():
    positions, tris = fan_and_noise(20, 50, seed=7)
    _, creased, corner_normals = crease_vertices(positions, tris, 0.7)
    assert creased.any() and not creased.all()
    whole = corner_normals()
    # a subset holding every triangle of each creased vertex it touches: here, all but the
    # triangles touching no creased vertex
    keep = np.flatnonzero(creased[tris].any(axis=1))
    assert np.array_equal(corner_normals(keep), whole[keep])


@pytest.mark.parametrize("n,distinct", [(0, 1), (1, 1), (1000, 7), (5000, 5000)])
def test_first_seen_numbers_distinct_values_in_order_of_appearance(n, distinct):
    values = np.random.default_rng(n).integers(0, distinct, n).astype(np.uint64)
    first, inverse = _first_seen(values)
    order = list(dict.fromkeys(values.tolist()))                 # first-seen order
    assert values[first].tolist() == order
    assert first.tolist() == [values.tolist().index(v) for v in order]
    assert np.array_equal(values[first][inverse], values)


def test_unique_rows_keep_first_seen_order_and_bits():
    rng = np.random.default_rng(2)
    rows = rng.integers(0, 4, (3000, 3)).astype(float)
    rows[::7, 1] = -0.0                                          # -0.0 counts as 0.0
    uniq, inverse = _unique_rows(rows)
    plain = rows + 0.0
    order = list(dict.fromkeys(map(tuple, plain.tolist())))
    assert list(map(tuple, uniq.tolist())) == order
    assert np.array_equal(uniq[inverse], plain)
    # the exact path (rows themselves sorted) gives the same
    view = np.ascontiguousarray(plain).view(np.dtype((np.void, 24))).reshape(-1)
    first, inv = _first_seen(view)
    assert np.array_equal(plain[first], uniq) and np.array_equal(inv, inverse)


def boxes(n, seed=1):
    """``n`` boxes of 6 quads (12 triangles, creased at every corner), apart."""
    corners = np.array([(x, y, z) for z in (0, 1) for y in (0, 1) for x in (0, 1)], float)
    quads = np.array([[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4],
                      [1, 5, 7, 3]])
    tri = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    face = np.r_[np.arange(6), np.arange(6)]
    order = np.argsort(face, kind="stable")
    tri, face = tri[order], face[order]
    shift = np.random.default_rng(seed).uniform(-100, 100, (n, 1, 3))
    positions = (corners[None] + shift).reshape(-1, 3)
    tris = (tri[None] + 8 * np.arange(n)[:, None, None]).reshape(-1, 3)
    faces = (face[None] + 6 * np.arange(n)[:, None]).reshape(-1)
    return positions, tris, faces


def corner_seconds(n):
    positions, tris, faces = boxes(n)
    best = float("inf")
    for _ in range(2):
        t = time.process_time()
        crease_normals(positions, tris, 0.5, faces)
        best = min(best, time.process_time() - t)
    return best


def test_crease_normals_of_many_small_shapes_grow_linearly():
    t1, t10 = corner_seconds(2000), corner_seconds(20_000)
    # linear: ~10x; a cost per vertex that grew with the number of vertices would be ~100x
    assert t10 / max(t1, 1e-3) < 25, (t1, t10)


def quad_grid(n, seed):
    """An n x n grid of bumpy quads, each two triangles of one face (adjacent)."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:n + 1, 0:n + 1]
    positions = np.column_stack([x.ravel(), y.ravel(), rng.normal(0, 0.4, (n + 1) ** 2)])
    at = (y[:-1, :-1] * (n + 1) + x[:-1, :-1]).ravel()
    quads = np.column_stack([at, at + 1, at + n + 2, at + n + 1])
    tris = np.stack([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]], axis=1).reshape(-1, 3)
    return positions, tris, np.repeat(np.arange(len(quads)), 2)


@pytest.mark.parametrize("angle", [0.2, 0.6, "per triangle", "one per triangle"])
def test_later_corners_of_a_polygon_copy_its_first_corner(monkeypatch, angle):
    positions, tris, faces = quad_grid(12, seed=4)
    if angle == "per triangle":          # a face's triangles differ: every corner summed
        angle = np.random.default_rng(5).uniform(0.1, 1.0, len(tris))
    elif angle == "one per triangle":    # given per triangle, the same for all
        angle = np.full(len(tris), 0.5)
    copied = crease_normals(positions, tris, angle, faces)
    monkeypatch.setattr(normals, "_later_corners", lambda *args: None)
    summed = crease_normals(positions, tris, angle, faces)
    assert np.array_equal(copied.view(np.uint64), summed.view(np.uint64))
    if np.ndim(angle) == 0 or (angle == angle[0]).all():
        # (a vertex whose faces differ in angle is not what the definition below covers)
        assert np.allclose(copied, reference_corner_normals(positions, tris, angle, faces),
                           atol=1e-12)


def test_faces_whose_triangles_are_apart_are_summed_corner_by_corner():
    positions, tris, faces = quad_grid(6, seed=8)
    order = np.random.default_rng(9).permutation(len(tris))    # a face's triangles apart
    tris, faces = tris[order], faces[order]
    got = crease_normals(positions, tris, 0.4, faces)
    assert np.allclose(got, reference_corner_normals(positions, tris, 0.4, faces), atol=1e-12)
