"""Crease-angle normals against a brute-force statement of the rule, corner by corner."""
import numpy as np
import pytest

from clraster.scene.normals import crease_normals, face_normals


def polygon_normals(positions, tris, faces):
    """Each triangle's polygon normal: the normalized sum of the polygon's triangle area
    vectors."""
    p = positions[tris]
    area = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    out = np.zeros_like(area)
    for f in np.unique(faces):
        total = area[faces == f].sum(axis=0)
        length = np.linalg.norm(total)
        out[faces == f] = total / length if length > 0 else 0.0
    return out


def brute_force(positions, tris, crease, faces):
    """Per corner: the normalized sum over the faces at its vertex of each face's normal,
    taking its own face always and the others when within the crease angle of its own."""
    fn = polygon_normals(positions, tris, faces)
    out = np.zeros((len(tris), 3, 3))
    for t, tri in enumerate(tris):
        for k, v in enumerate(tri):
            rep = {}
            for u, other in enumerate(tris):
                if v in other and faces[u] not in rep:
                    rep[faces[u]] = fn[u]
            acc = np.zeros(3)
            for f, n in rep.items():
                if f == faces[t] or n @ fn[t] > np.cos(crease):
                    acc += n
            length = np.linalg.norm(acc)
            out[t, k] = acc / length if length > 0 else 0.0
    return out


def test_a_non_planar_quad_has_one_normal():
    positions = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.3], [0, 1, 0.0]])
    tris = np.array([[0, 1, 2], [0, 2, 3]])
    n = crease_normals(positions, tris, 0.0, np.array([0, 0]))
    assert np.allclose(n, n[0, 0]) and n[0, 0] @ n[1, 2] == pytest.approx(1.0)


@pytest.mark.parametrize("seed", range(12))
def test_crease_normals_match_the_rule(seed):
    rng = np.random.default_rng(seed)
    n_p = int(rng.integers(4, 30))
    positions = rng.normal(size=(n_p, 3))
    tris = rng.integers(0, n_p, size=(int(rng.integers(1, 60)), 3))
    faces = (np.sort(rng.integers(0, len(tris), len(tris))) if seed % 2
             else np.arange(len(tris)))
    crease = float(rng.uniform(0.0, 3.2))
    got = crease_normals(positions, tris, crease, faces if seed % 2 else None)
    # degenerate triangles (repeated indices) cover no pixel: their normals are unspecified
    real = face_normals(positions, tris).any(axis=1) & \
        polygon_normals(positions, tris, faces).any(axis=1)
    np.testing.assert_allclose(got[real], brute_force(positions, tris, crease, faces)[real],
                               atol=1e-9)
    vertex, corners = crease_normals(positions, tris, crease, faces if seed % 2 else None,
                                     per_vertex=True)
    if vertex is not None:                      # the fast path: one normal per position
        np.testing.assert_allclose(vertex[tris], got, atol=1e-12)
    else:
        np.testing.assert_allclose(corners, got, atol=0)


def test_smooth_sphere_takes_the_per_vertex_path():
    from clraster.scene import meshes
    pos, _, tris = meshes.uv_sphere(20, 24)
    vertex, corners = crease_normals(pos, tris, 1.0, per_vertex=True)
    assert corners is None
    used = np.unique(tris)
    np.testing.assert_allclose(np.linalg.norm(vertex[used], axis=1), 1.0, atol=1e-12)
    # on a sphere the vertex normal points along the position
    radial = pos[used] / np.linalg.norm(pos[used], axis=1, keepdims=True)
    assert np.einsum("ij,ij->i", vertex[used], radial).min() > 0.99
