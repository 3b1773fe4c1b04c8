"""Vertex normals from a crease angle (VRML 1.0 ShapeHints.creaseAngle)."""
import numpy as np


def face_normals(positions, triangles):
    """(T, 3) unit normals of CCW triangles (zero for degenerate ones)."""
    p = positions[triangles]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0)


def crease_normals(positions, triangles, crease_angle, faces_of_tri=None):
    """(T, 3, 3) normal per triangle corner: the normalized mean of the unit normals of the
    faces around that vertex whose angle to this face's normal is below ``crease_angle``
    (this face always counts).  ``faces_of_tri`` maps triangles to their polygon so that a
    polygon's triangles count once; default: each triangle is its own face.

    Work is sum over vertices of degree**2, done as vectorised passes over the corners of
    vertices of at least a given degree."""
    tri = np.asarray(triangles)
    n_t = len(tri)
    fn = face_normals(positions, tri)
    face_id = np.arange(n_t) if faces_of_tri is None else np.asarray(faces_of_tri)
    corner_vertex = tri.reshape(-1)
    corner_tri = np.repeat(np.arange(n_t), 3)
    order = np.argsort(corner_vertex, kind="stable")
    sorted_v = corner_vertex[order]
    starts = np.flatnonzero(np.r_[True, sorted_v[1:] != sorted_v[:-1]])
    lengths = np.diff(np.r_[starts, len(sorted_v)])
    group_start = np.repeat(starts, lengths)          # per sorted corner
    group_len = np.repeat(lengths, lengths)
    by_len = np.argsort(-group_len, kind="stable")    # corners of high-degree vertices first
    glen_sorted = group_len[by_len]
    cos_crease = np.cos(crease_angle)
    own = fn[corner_tri[order]]                        # (C, 3) this corner's face normal
    own_face = face_id[corner_tri[order]]
    # a face counts once per vertex: only its first corner in the vertex's group is summed
    vf = np.lexsort((np.arange(len(sorted_v)), own_face, sorted_v))
    first = np.ones(len(sorted_v), bool)
    first[vf[1:]] = (sorted_v[vf[1:]] != sorted_v[vf[:-1]]) | (own_face[vf[1:]] != own_face[vf[:-1]])
    # every corner sums its vertex's faces in the same (group) order, so corners that take
    # the same faces get bit-identical normals and merge into one vertex
    acc = np.zeros_like(own)
    max_len = int(lengths.max()) if len(lengths) else 0
    for k in range(max_len):
        idx = by_len[:np.count_nonzero(glen_sorted > k)]
        other = group_start[idx] + k                   # k-th corner of the same vertex
        other_n = own[other]
        take = first[other] & ((own_face[other] == own_face[idx])
                               | ((own[idx] * other_n).sum(axis=1) > cos_crease))
        acc[idx[take]] += other_n[take]
    length = np.linalg.norm(acc, axis=1, keepdims=True)
    acc = np.divide(acc, length, out=np.zeros_like(acc), where=length > 0)
    out = np.empty((n_t * 3, 3))
    out[order] = acc
    return out.reshape(n_t, 3, 3)
