"""Crease normals and vertex sharing on random small meshes: the fast paths give the bits of
the general ones.

Random meshes (soups, integer grids with ties and coplanar faces, quads, degenerate and
repeated corners, shared and unshared positions, polygons of adjacent or scattered
triangles) at crease angles 0, 0.5, pi and one per triangle.  Each property compares two
ways of computing the same numbers bit for bit: pairwise blocks against prefix passes,
copied corners against summed ones, a subset against the whole, the quads' one
normalisation per face against one per triangle, offsets found by lags against a sort, and
the vertices numbered by each corner's first equal corner against the hashing of the
corners' values."""
import numpy as np
import pytest

from clraster.scene import normals
from clraster.scene.normals import crease_normals, crease_vertices, face_normals
from clraster.scene.vrml_build import _first_seen_by_rep, _first_seen_corners

ANGLES = (0.0, 0.5, np.pi, "per triangle")


def random_mesh(seed):
    """(positions, triangles, faces or None): a small random mesh of one of several kinds."""
    rng = np.random.default_rng(seed)
    kind = seed % 4
    n_p = int(rng.integers(3, 40))
    if kind == 0:                                           # a soup
        positions = rng.normal(size=(n_p, 3))
    elif kind == 1:                                         # ties and coplanar faces
        positions = rng.integers(-2, 3, (n_p, 3)).astype(float)
    else:
        positions = np.round(rng.normal(size=(n_p, 3)), 1)
    n_t = int(rng.integers(1, 90))
    tris = rng.integers(0, n_p, (n_t, 3))                    # degenerate ones too
    if rng.random() < 0.3:
        tris[rng.random(n_t) < 0.5, 0] = 0                   # a vertex of high degree
    faces = [None, np.sort(rng.integers(0, n_t, n_t)),       # polygons, triangles adjacent
             np.repeat(np.arange((n_t + 1) // 2), 2)[:n_t],  # quads
             rng.integers(0, max(1, n_t // 3), n_t)][int(rng.integers(0, 4))]   # apart
    return positions, tris, faces


def angle_of(angle, tris, faces, seed):
    if angle != "per triangle":
        return angle
    rng = np.random.default_rng(seed)
    if faces is None:
        return rng.choice([0.0, 0.5, np.pi, 1.0], len(tris))
    return rng.choice([0.0, 0.5, np.pi, 1.0], int(faces.max()) + 1)[faces]   # per face


def bits(a):
    return np.ascontiguousarray(a).view(np.uint64)


def quad_boxes(n, seed):
    """``n`` boxes of 6 quads, each two adjacent triangles of one face, apart."""
    corners = np.array([(x, y, z) for z in (0, 1) for y in (0, 1) for x in (0, 1)], float)
    quads = np.array([[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4],
                      [1, 5, 7, 3]])
    tri = np.stack([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]], 1).reshape(-1, 3)
    shift = np.random.default_rng(seed).uniform(-50, 50, (n, 1, 3))
    positions = (corners[None] * np.r_[1.0, 2.0, 0.5] + shift).reshape(-1, 3)
    tris = (tri[None] + 8 * np.arange(n)[:, None, None]).reshape(-1, 3)
    faces = (np.repeat(np.arange(6), 2)[None] + 6 * np.arange(n)[:, None]).reshape(-1)
    return positions, tris, faces


@pytest.mark.parametrize("few", [0, normals.FEW_VERTICES])
@pytest.mark.parametrize("angle", ANGLES)
def test_blocks_give_the_bits_of_the_prefix_passes(monkeypatch, angle, few):
    meshes = [random_mesh(seed) for seed in range(40)] + [quad_boxes(30, 1)]
    monkeypatch.setattr(normals, "FEW_VERTICES", few)         # 0: every block pair by pair
    got = [crease_normals(p, t, angle_of(angle, t, f, i), f)
           for i, (p, t, f) in enumerate(meshes)]
    monkeypatch.setattr(normals, "BLOCK_MAX_DEGREE", 0)       # every vertex by the passes
    for i, ((p, t, f), g) in enumerate(zip(meshes, got)):
        assert np.array_equal(bits(g), bits(crease_normals(p, t, angle_of(angle, t, f, i), f)))


@pytest.mark.parametrize("angle", ANGLES)
def test_copied_corners_give_the_bits_of_summed_ones(monkeypatch, angle):
    meshes = [random_mesh(seed) for seed in range(40, 80)] + [quad_boxes(30, 2)]
    got = [crease_normals(p, t, angle_of(angle, t, f, i), f)
           for i, (p, t, f) in enumerate(meshes)]
    monkeypatch.setattr(normals, "_later_corners", lambda *args: None)   # sum every corner
    for i, ((p, t, f), g) in enumerate(zip(meshes, got)):
        assert np.array_equal(bits(g), bits(crease_normals(p, t, angle_of(angle, t, f, i), f)))


@pytest.mark.parametrize("seed", range(30))
def test_a_subset_gets_the_rows_of_the_whole(seed):
    p, t, f = random_mesh(seed + 100)
    _, creased, corner_normals = crease_vertices(p, t, angle_of(0.5, t, f, seed), f)
    # every triangle of each creased vertex, and some others
    keep = np.flatnonzero(creased[t].any(axis=1)
                          | (np.random.default_rng(seed).random(len(t)) < 0.5))
    assert np.array_equal(bits(corner_normals(keep)), bits(corner_normals()[keep]))


@pytest.mark.parametrize("seed", range(30))
def test_quads_normalised_once_per_face_as_per_triangle(seed):
    rng = np.random.default_rng(seed)
    p, t, f = quad_boxes(5, seed) if seed % 2 else random_mesh(seed)
    if f is None or seed % 2 == 0:
        f = np.repeat(np.arange((len(t) + 1) // 2), 2)[:len(t)]
        t = t[:len(t) // 2 * 2] if len(t) > 1 else t
        f = f[:len(t)]
    p = p + rng.normal(0, 0.05, p.shape)                     # non-planar quads
    runs = normals._face_runs(f)
    fast = normals._face_normals(p, t, f, runs)
    general = normals._face_normals(p, t, f, None)            # a sum per face by bincount
    assert np.array_equal(bits(fast), bits(general))
    assert np.array_equal(bits(fast), bits(face_normals(p, t, f)))


@pytest.mark.parametrize("seed", range(40))
def test_first_corner_offsets_by_lags_and_by_sort_agree(seed):
    p, t, f = random_mesh(seed + 200)
    if f is None or (np.diff(f) < 0).any():
        f = np.sort(np.random.default_rng(seed).integers(0, len(t), len(t)))
    corner_vertex = t.reshape(-1)
    runs = normals._face_runs(f)
    first, back = normals._first_corners(corner_vertex, f, runs)
    first_s, back_s = normals._first_corners(corner_vertex, f, None)   # by the sort
    assert np.array_equal(first, first_s) and np.array_equal(back, back_s)
    # the offset leads to the earliest corner of the same face at the same vertex
    face = np.repeat(f, 3)
    at = np.arange(len(corner_vertex))
    src = at - back
    assert (corner_vertex[src] == corner_vertex).all() and (face[src] == face).all()
    for c in range(len(corner_vertex)):
        earlier = np.flatnonzero((face[:c] == face[c]) & (corner_vertex[:c] == corner_vertex[c]))
        assert src[c] == (earlier[0] if len(earlier) else c)


@pytest.mark.parametrize("few", [0, normals.FEW_VERTICES])
@pytest.mark.parametrize("angle", ANGLES)
def test_vertices_of_corners_are_their_positions_and_normals(monkeypatch, angle, few):
    monkeypatch.setattr(normals, "FEW_VERTICES", few)
    for seed in range(30):
        p, t, f = random_mesh(seed + 300) if seed else quad_boxes(20, 3)
        a = angle_of(angle, t, f, seed)
        _, creased, corner_normals = crease_vertices(p, t, a, f)
        keep = None if seed % 3 else np.flatnonzero(
            creased[t].any(axis=1) | (np.arange(len(t)) % 2 == 0))
        whole = corner_normals(keep).reshape(-1, 3) + 0.0
        rep, normals_of = corner_normals(keep, vertices=True)
        at = (t if keep is None else t[keep]).reshape(-1)
        index = np.arange(len(at))
        assert (rep <= index).all() and np.array_equal(rep[rep], rep)
        # the same first corner exactly when the same position and normal bits
        seen = {}
        by_value = [seen.setdefault((int(v),) + tuple(b), i)
                    for i, (v, b) in enumerate(zip(at, bits(whole).tolist()))]
        assert rep.tolist() == by_value
        assert np.array_equal(bits(normals_of(index) + 0.0), bits(whole))


@pytest.mark.parametrize("seed", range(20))
def test_vertex_numbering_by_first_corners_is_that_of_hashing(seed):
    rng = np.random.default_rng(seed)
    p, t, f = random_mesh(seed + 400) if seed else quad_boxes(20, 4)
    _, _, corner_normals = crease_vertices(p, t, 0.5, f)
    rep, _ = corner_normals(vertices=True)
    corner_pos = t.reshape(-1)
    cn = corner_normals().reshape(-1, 3) + 0.0
    n_mat = [1, 2, 5][seed % 3]            # one material per vertex, or per corner at times
    material = rng.integers(0, n_mat, len(t)).repeat(3) if seed % 2 else \
        rng.integers(0, n_mat, len(corner_pos))
    uv = (np.zeros((len(corner_pos), 2)) if seed % 4 < 2
          else rng.integers(0, 2, (len(corner_pos), 2)).astype(float))
    for others in ([material], [material, uv]):
        first, inverse = _first_seen_by_rep(rep, others)
        ref_first, ref_inverse = _first_seen_corners(corner_pos, [cn] + others)
        assert np.array_equal(first, ref_first) and np.array_equal(inverse, ref_inverse)
