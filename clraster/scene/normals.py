"""Vertex normals from a crease angle (VRML 1.0 ShapeHints.creaseAngle)."""
import numpy as np


def face_normals(positions, triangles):
    """(T, 3) unit normals of CCW triangles (zero for degenerate ones)."""
    p = positions[triangles]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0)


def _pairwise(own, own_face, first, starts, lengths, cos_crease):
    """Per corner (sorted by vertex, groups given by starts/lengths), the sum of the unit
    normals of the faces at its vertex within the crease angle (its own face always; each
    face once).  Every corner sums its vertex's faces in the same (group) order, so corners
    taking the same faces get bit-identical normals and merge into one vertex later.

    Pass k adds the k-th corner of each vertex to the corners of vertices of degree > k;
    corners are kept ordered by degree (descending) so each pass reads a prefix.  Work is
    the sum over vertices of degree**2."""
    group_start = np.repeat(starts, lengths)
    group_len = np.repeat(lengths, lengths)
    by_len = np.argsort(-group_len, kind="stable")
    neg_len = -group_len[by_len]                       # ascending
    own_d, face_d, start_d = own[by_len], own_face[by_len], group_start[by_len]
    acc_d = np.zeros_like(own_d)
    for k in range(int(lengths.max()) if len(lengths) else 0):
        cnt = int(np.searchsorted(neg_len, -k, side="left"))   # corners with degree > k
        other = start_d[:cnt] + k                      # k-th corner of the same vertex
        other_n = own[other]
        take = first[other] & ((own_face[other] == face_d[:cnt])
                               | (np.einsum("ij,ij->i", own_d[:cnt], other_n) > cos_crease))
        acc_d[:cnt] += np.where(take[:, None], other_n, 0.0)
    acc = np.empty_like(acc_d)
    acc[by_len] = acc_d
    return acc


def crease_normals(positions, triangles, crease_angle, faces_of_tri=None, per_vertex=False):
    """(T, 3, 3) normal per triangle corner: the normalized mean of the unit normals of the
    faces around that vertex whose angle to this face's normal is below ``crease_angle``
    (this face always counts).  ``faces_of_tri`` maps triangles to their polygon so that a
    polygon's triangles count once; default: each triangle is its own face.

    Fast path: where every face at a vertex is within crease_angle / 2 of the vertex's mean
    normal, every pair is within crease_angle (triangle inequality), so all its corners get
    the vertex's whole sum; the other vertices take the pairwise passes.

    per_vertex=True: returns (vertex normals, None) when every vertex took the fast path --
    (V, 3) indexed by position, unused positions zero -- else (None, corner normals)."""
    tri = np.asarray(triangles)
    n_t = len(tri)
    fn = face_normals(positions, tri)
    face_id = np.arange(n_t) if faces_of_tri is None else np.asarray(faces_of_tri)
    corner_vertex = tri.reshape(-1)
    corner_tri = np.repeat(np.arange(n_t), 3)
    order = np.argsort(corner_vertex)      # any deterministic grouping will do
    sorted_v = corner_vertex[order]
    starts = np.flatnonzero(np.r_[True, sorted_v[1:] != sorted_v[:-1]])
    lengths = np.diff(np.r_[starts, len(sorted_v)])
    group = np.repeat(np.arange(len(starts)), lengths)
    own = fn[corner_tri[order]]                        # (C, 3) this corner's face normal
    own_face = face_id[corner_tri[order]]
    # a face counts once per vertex: only its first corner in the vertex's group is summed
    # (a triangle touches a vertex once, so this only matters for polygons' triangles)
    first = np.ones(len(sorted_v), bool)
    diffs = np.diff(face_id)
    shared = (diffs == 0).any() if (diffs >= 0).all() else len(np.unique(face_id)) < n_t
    if faces_of_tri is not None and shared:
        vf = np.lexsort((np.arange(len(sorted_v)), own_face, sorted_v))
        first[vf[1:]] = ((sorted_v[vf[1:]] != sorted_v[vf[:-1]])
                         | (own_face[vf[1:]] != own_face[vf[:-1]]))

    n_g = len(starts)
    w = np.where(first[:, None], own, 0.0)
    total = np.stack([np.bincount(group, weights=w[:, d], minlength=n_g) for d in range(3)], 1)
    mean = total / np.maximum(np.linalg.norm(total, axis=1, keepdims=True), 1e-300)
    ok = (np.einsum("ij,ij->i", own, mean[group]) > np.cos(crease_angle / 2)) | \
        ~own.any(axis=1)
    uniform = np.bincount(group, weights=~ok, minlength=n_g) == 0
    if per_vertex and uniform.all():
        length = np.linalg.norm(total, axis=1, keepdims=True)
        out = np.zeros((len(positions), 3))
        out[sorted_v[starts]] = np.divide(total, length, out=np.zeros_like(total),
                                          where=length > 0)
        return out, None
    acc = total[group]
    slow = ~uniform[group]
    if slow.any():
        idx = np.flatnonzero(slow)
        sub_len = lengths[~uniform]
        sub_starts = np.r_[0, np.cumsum(sub_len)[:-1]]
        acc[idx] = _pairwise(own[idx], own_face[idx], first[idx], sub_starts, sub_len,
                             np.cos(crease_angle))
    length = np.linalg.norm(acc, axis=1, keepdims=True)
    acc = np.divide(acc, length, out=np.zeros_like(acc), where=length > 0)
    out = np.empty((n_t * 3, 3))
    out[order] = acc
    return (None, out.reshape(n_t, 3, 3)) if per_vertex else out.reshape(n_t, 3, 3)
