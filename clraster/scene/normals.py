"""Vertex normals from a crease angle (VRML 1.0 ShapeHints.creaseAngle)."""
import numpy as np


#: triangles per slice of the per-triangle passes below: the temporaries of a slice (about
#: a MB) stay in cache and small next to the arrays of a mesh of millions of triangles
#: (slices of 16k ran 10-20% faster than slices of 64k on a 1M-triangle mesh)
ROWS_PER_SLICE = 1 << 14


def stable_order(keys):
    """``np.argsort(keys, kind="stable")`` of (n,) integers, by passes over 16 bits of the
    keys at a time from the lowest (numpy sorts 16-bit keys by counting, in linear time,
    and each pass keeps the order of the last): for keys from 0 below 2**48, a few linear
    passes instead of a merge sort (3.5x faster on a million keys below 2**20)."""
    keys = np.asarray(keys)
    if not len(keys) or keys.dtype.kind not in "iu":
        return np.argsort(keys, kind="stable")
    top = int(keys.max())
    if int(keys.min()) < 0 or top >= 1 << 48:
        return np.argsort(keys, kind="stable")
    order, shift = None, 0
    while order is None or top >> shift:
        digits = ((keys if order is None else keys[order]) >> shift) & 0xFFFF
        step = np.argsort(digits.astype(np.uint16), kind="stable")
        order = step if order is None else order[step]
        shift += 16
    return order


def _slices(n):
    return (slice(a, a + ROWS_PER_SLICE) for a in range(0, n, ROWS_PER_SLICE))


def face_normals(positions, triangles, faces_of_tri=None):
    """(T, 3) unit normals of CCW triangles (zero for degenerate ones).  With
    ``faces_of_tri`` (each triangle's polygon, in order), every triangle of a polygon gets
    the polygon's normal: the sum of its triangles' area vectors (Newell's normal of the
    polygon), so a non-planar quad's two triangles agree.  The cross product is written out
    per component: np.cross's general machinery costs twice as much on a million
    triangles, for the same operations in the same order; it runs ROWS_PER_SLICE
    triangles at a time, so its temporaries stay small."""
    tri = np.asarray(triangles)
    n = np.empty((len(tri), 3))
    for rows in _slices(len(tri)):
        t = tri[rows]
        p0 = np.take(positions, t[:, 0], axis=0)
        e1 = np.take(positions, t[:, 1], axis=0) - p0
        e2 = np.take(positions, t[:, 2], axis=0) - p0
        out = n[rows]
        out[:, 0] = e1[:, 1] * e2[:, 2] - e1[:, 2] * e2[:, 1]
        out[:, 1] = e1[:, 2] * e2[:, 0] - e1[:, 0] * e2[:, 2]
        out[:, 2] = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    if faces_of_tri is not None and len(tri):
        _polygon_sums(n, np.asarray(faces_of_tri))
    return _normalized(n, out=n)


#: vertices of up to this many corners go through _pairwise's blocks; those of more through
#: the passes of _pairwise_prefix
BLOCK_MAX_DEGREE = 12


def _pairwise(fn, face_id, tri_of, counts, starts, lengths, cos_crease, out, dest):
    """Normals of the corners at creased vertices, into ``out[dest]``.  The corners are
    sorted by vertex (groups given by starts/lengths; ``tri_of``: each one's triangle,
    ``counts``: whether it counts its face at its vertex); a corner's normal is the
    normalised sum of the unit normals ``fn`` of the faces at its vertex within the crease
    angle (its own face always; each face once); ``cos_crease`` is one cosine or one per
    corner.  Every corner sums its vertex's faces in the same (group) order, so corners
    taking the same faces get bit-identical normals and merge into one vertex later.

    Vertices of the same degree d (up to BLOCK_MAX_DEGREE) go as (vertices, d) blocks (see
    :func:`_pairwise_block`), ROWS_PER_SLICE corners at a time; higher degrees go through
    :func:`_pairwise_prefix`.  Work is the sum over vertices of degree**2; a face that is
    not taken adds nothing (rather than 0.0, which leaves a sum that starts at +0.0 as it
    is)."""
    per_corner = np.ndim(cos_crease) > 0
    fn_xyz = tuple(np.ascontiguousarray(fn[:, c]) for c in range(3))    # for the blocks
    # (np.unique would import numpy.ma on its first call: 15 ms of a first load)
    degrees = np.flatnonzero(np.bincount(np.minimum(lengths, BLOCK_MAX_DEGREE + 1)))
    for d in degrees[degrees <= BLOCK_MAX_DEGREE].tolist():
        of_d = starts[lengths == d]
        step = max(1, ROWS_PER_SLICE // d)            # vertices a slice: small temporaries
        for at in range(0, len(of_d), step):
            rows = (of_d[at:at + step, None] + np.arange(d)).reshape(-1)
            _pairwise_block(fn, fn_xyz, face_id, tri_of[rows], counts[rows], d,
                            cos_crease[rows].reshape(-1, d, 1) if per_corner else cos_crease,
                            out, dest[rows])
    high = lengths > BLOCK_MAX_DEGREE
    if high.any():
        h_len = lengths[high]
        h_start = np.cumsum(h_len) - h_len
        rows = np.repeat(starts[high] - h_start, h_len) + np.arange(int(h_len.sum()))
        tris = tri_of[rows]
        sums = _pairwise_prefix(np.take(fn, tris, axis=0), face_id[tris], counts[rows],
                                h_start, h_len, cos_crease[rows] if per_corner else cos_crease)
        out[dest[rows]] = _normalized(sums, out=sums)


def _pairwise_block(fn, fn_xyz, face_id, tris, counts, d, limit, out, dest):
    """_pairwise for the corners of vertices of degree ``d``, each vertex's d corners in a
    row (``fn_xyz``: the face normals' x, y and z columns; ``tris``: each corner's
    triangle; ``limit``: the cosine, or one per corner shaped (vertices, d, 1)): the
    (d, d, vertices) angles at once, then d passes, pass k adding the face of each
    vertex's corner k to the corners of that vertex that take it.  The arrays are laid
    out (d, vertices), so that every operation runs along the vertices (a few corners of
    a vertex make inner loops too short); the angles are einsum's, as in
    :func:`_pairwise_prefix`."""
    corner = tris.reshape(-1, d).T                       # (d, vertices)
    normals = np.take(fn, corner, axis=0)                # (d, vertices, 3)
    # [k, j, g]: the cosine between the faces of corners j and k of vertex g
    cosines = np.einsum("jgc,kgc->kjg", normals, normals)
    x, y, z = (np.take(column, corner) for column in fn_xyz)
    face = face_id[corner]
    counted = counts.reshape(-1, d).T
    if np.ndim(limit):
        limit = limit.reshape(-1, d).T
    sx, sy, sz = np.zeros_like(x), np.zeros_like(x), np.zeros_like(x)
    for k in range(d):
        # [j, g]: corner j of vertex g takes the face of its corner k
        take = cosines[k] > limit
        take |= face == face[k]
        take &= counted[k]
        np.add(sx, x[k], out=sx, where=take)
        np.add(sy, y[k], out=sy, where=take)
        np.add(sz, z[k], out=sz, where=take)
    sums = np.stack([sx.T, sy.T, sz.T], axis=-1).reshape(-1, 3)
    out[dest] = _normalized(sums, out=sums)


def _pairwise_prefix(own, own_face, first, starts, lengths, cos_crease):
    """The sums of :func:`_pairwise` (not normalised) for corners ``own`` sorted by vertex.
    Pass k adds the k-th corner of each vertex to the corners of vertices of degree > k;
    corners are kept ordered by degree (descending) so each pass reads a prefix."""
    group_start = np.repeat(starts, lengths)
    group_len = np.repeat(lengths, lengths)
    by_len = np.argsort(-group_len, kind="stable")
    neg_len = -group_len[by_len]                       # ascending
    own_d, face_d, start_d = own[by_len], own_face[by_len], group_start[by_len]
    cos_d = cos_crease[by_len] if np.ndim(cos_crease) else None   # one per corner: a batch
    acc_d = np.zeros_like(own_d)
    for k in range(int(lengths.max()) if len(lengths) else 0):
        cnt = int(np.searchsorted(neg_len, -k, side="left"))   # corners with degree > k
        other = start_d[:cnt] + k                      # k-th corner of the same vertex
        other_n = own[other]
        take = first[other] & ((own_face[other] == face_d[:cnt])
                               | (np.einsum("ij,ij->i", own_d[:cnt], other_n)
                                  > (cos_crease if cos_d is None else cos_d[:cnt])))
        acc_d[:cnt] += np.where(take[:, None], other_n, 0.0)
    acc = np.empty_like(acc_d)
    acc[by_len] = acc_d
    return acc


def _first_corners(corner_vertex, tri_face, shared):
    """(C,) bool: the corners that count their face at their vertex (``tri_face``: each
    triangle's face).  A face counts once per vertex, so of a polygon's triangles meeting
    at a vertex only the first corner does (a triangle touches a vertex once, so without
    shared faces every corner counts)."""
    first = np.ones(len(corner_vertex), bool)
    if shared and not _first_by_lags(corner_vertex, tri_face, first):
        # one int64 key per (face, vertex); a stable sort keeps equal keys in corner order,
        # and is near linear here because the corners already come face by face
        key = (_dense_ids(np.repeat(tri_face, 3)).astype(np.int64)
               * (int(corner_vertex.max()) + 1) + corner_vertex)
        vf = stable_order(key)
        first[vf[1:]] = key[vf[1:]] != key[vf[:-1]]
    return first


def _polygon_sums(n, faces):
    """Each row of ``n`` replaced, in place, by the sum of the rows of its face (rows in
    order, from 0.0, as bincount sums them).  When every face has the same number of
    adjacent triangles (a mesh of quads) the sums run over a (faces, m, 3) view."""
    run = _face_runs(faces)
    if run is not None and int(run.min()) == int(run.max()):
        per_face = n.reshape(len(run), int(run[0]), 3)
        sums = per_face[:, 0] + 0.0
        for lag in range(1, per_face.shape[1]):
            sums += per_face[:, lag]
        per_face[:] = sums[:, None]
        return
    face = _dense_ids(faces)
    np.take(_sum_rows_by(face, n, None, int(face.max()) + 1), face, axis=0, out=n)


def _face_runs(face):
    """(F,) triangles of each face when the faces' triangles are adjacent (``face``
    non-decreasing) and at most MAX_LAG + 1 a face; else None."""
    if not len(face) or (face[1:] < face[:-1]).any():
        return None
    run = np.diff(np.r_[0, np.flatnonzero(face[1:] != face[:-1]) + 1, len(face)])
    return run if int(run.max()) <= MAX_LAG + 1 else None


#: _first_corners compares a triangle with the triangles before it in its face, up to
#: this many triangles back (a face of up to MAX_LAG + 2 corners), instead of sorting
MAX_LAG = 6


def _first_by_lags(corner_vertex, face, first):
    """_first_corners without a sort, for faces whose triangles are adjacent and at most
    MAX_LAG + 1 (small polygons, as exporters write them): each corner is compared with the
    corners before it in its triangle and in the triangles before it in its face.  Sets
    ``first`` and returns True, or returns False (``first`` untouched) for other faces."""
    run = _face_runs(face)
    if run is None:
        return False
    tri = corner_vertex.reshape(-1, 3)
    out = first.reshape(-1, 3)
    out[:, 1] = tri[:, 1] != tri[:, 0]
    out[:, 2] = (tri[:, 2] != tri[:, 0]) & (tri[:, 2] != tri[:, 1])
    m = int(run.max())
    if m == int(run.min()):                 # equal faces (quads): over (faces, m, 3) views
        tri_f, out_f = tri.reshape(-1, m, 3), out.reshape(-1, m, 3)
        for t in range(1, m):
            for j in range(3):
                c = tri_f[:, t, j]
                for earlier in range(t):
                    e = tri_f[:, earlier]
                    out_f[:, t, j] &= (e[:, 0] != c) & (e[:, 1] != c) & (e[:, 2] != c)
        return True
    for lag in range(1, m):
        rows = np.flatnonzero(face[lag:] == face[:-lag])     # triangles rows + lag
        if not len(rows):
            break
        earlier, now = np.take(tri, rows, axis=0), np.take(tri, rows + lag, axis=0)
        for j in range(3):
            c = now[:, j]
            seen = (earlier[:, 0] == c) | (earlier[:, 1] == c) | (earlier[:, 2] == c)
            out[rows[seen] + lag, j] = False
    return True


def _dense_ids(ids):
    """``ids`` renumbered 0, 1, ... in sorted order (cheap when they are already sorted)."""
    ids = np.asarray(ids).reshape(-1)
    if len(ids) and (np.diff(ids) >= 0).all():
        return np.r_[0, np.cumsum(np.diff(ids) != 0)]
    return np.unique(ids, return_inverse=True)[1].reshape(-1)


def _sum_rows_by(index, values, weights_ok, n):
    """(n, 3): row k sums the rows of ``values`` whose ``index`` is k (rows where
    ``weights_ok`` is False are skipped; None: every row counts)."""
    w = values if weights_ok is None else values * weights_ok[:, None]
    return np.stack([np.bincount(index, weights=w[:, d], minlength=n) for d in range(3)], 1)


def _normalized(v, out=None):
    """Rows of ``v`` at unit length (zero rows stay zero), into ``out`` (may be ``v``),
    ROWS_PER_SLICE rows at a time."""
    out = np.empty_like(v) if out is None else out
    for rows in _slices(len(v)):
        part = v[rows]
        length = np.sqrt(np.einsum("ij,ij->i", part, part))[:, None]
        zero = ~(length > 0)                             # NaN too
        np.divide(part, np.where(zero, 1.0, length), out=out[rows])
        out[rows][zero[:, 0]] = 0.0
    return out


def _per_triangle_cos(crease_angle, n_t, half):
    """cos(angle / 2) (half) or cos(angle) per triangle, for one angle or one per triangle.
    Each distinct angle's cosine is taken once, as a scalar, so a batch of shapes compares
    against bit-for-bit the thresholds each shape alone would use."""
    if np.ndim(crease_angle) == 0:
        return np.cos(crease_angle / 2) if half else np.cos(crease_angle)
    angles = np.asarray(crease_angle, np.float64)
    uniq, inverse = np.unique(angles, return_inverse=True)
    cos = np.array([np.cos(float(a) / 2) if half else np.cos(float(a)) for a in uniq])
    return cos[inverse.reshape(-1)] if n_t else np.zeros(0)


def crease_vertices(positions, triangles, crease_angle, faces_of_tri=None):
    """The first half of :func:`crease_normals`: (vertex normals (V, 3), creased (V,) bool,
    corner normals function).  ``crease_angle`` is one angle or one per triangle (a batch of
    shapes, each with its own ShapeHints; shapes must not share positions).  A vertex is
    creased when one of its faces is more than half the crease angle from its mean normal;
    the corner normals function returns the (T, 3, 3) corner normals, computed pairwise only
    at creased vertices.  Every number is the one :func:`crease_normals` gives each shape
    alone: sums run per vertex in triangle order, thresholds are the same scalars."""
    tri = np.asarray(triangles)
    n_t, n_p = len(tri), len(positions)
    face_id = np.arange(n_t) if faces_of_tri is None else np.asarray(faces_of_tri)
    shared = faces_of_tri is not None and (
        (face_id[1:] == face_id[:-1]).any() if (face_id[1:] >= face_id[:-1]).all()
        else len(np.unique(face_id)) < n_t)
    fn = face_normals(positions, tri, face_id if shared else None)
    if shared:
        first = _first_corners(tri.reshape(-1), face_id, True).reshape(n_t, 3)
    else:                               # without shared faces every corner counts
        first = np.broadcast_to(True, (n_t, 3))

    # the fast path works a triangle column at a time (corner k of every triangle), so no
    # (corners, 3) array is made: on a million triangles those are 72 MB each
    total = np.zeros((n_p, 3))
    for k in range(3):
        corner_k = np.ascontiguousarray(tri[:, k], np.intp)
        for d in range(3):
            w = fn[:, d] * first[:, k] if shared else fn[:, d]
            total[:, d] += np.bincount(corner_k, weights=w, minlength=n_p)
        del corner_k
    # normalised in place: a corner that takes its vertex's whole sum gets this row
    mean = _normalized(total, out=total)
    del total
    cos_half = _per_triangle_cos(crease_angle, n_t, True)
    creased = np.zeros(n_p, bool)
    for rows in _slices(n_t):               # a slice at a time: small temporaries
        t, f = tri[rows], fn[rows]
        limit = cos_half[rows] if np.ndim(cos_half) else cos_half
        flat_face = (f[:, 0] == 0) & (f[:, 1] == 0) & (f[:, 2] == 0)
        for k in range(3):
            ok = (np.einsum("ij,ij->i", f, np.take(mean, t[:, k], axis=0)) > limit) | flat_face
            creased[t[~ok, k]] = True

    def corner_normals(subset=None):
        """(S, 3, 3) normals of the corners of triangles ``subset`` (default: all); a
        creased vertex's triangles must all be in it."""
        sub = np.arange(n_t) if subset is None else np.asarray(subset)
        corner_vertex = (tri if subset is None else tri[sub]).reshape(-1).astype(np.intp)
        slow = np.flatnonzero(creased[corner_vertex])
        if len(slow) == len(corner_vertex):          # every corner is set below
            acc = np.empty((len(corner_vertex), 3))
        else:                                         # normalised; the others set below
            acc = np.take(mean, corner_vertex, axis=0)
        if len(slow):
            order = slow[stable_order(corner_vertex[slow])]
            counts = first[sub].reshape(-1)[order]
            tri_of = sub[order // 3]
            cos_full = _per_triangle_cos(crease_angle, n_t, False)
            if np.ndim(cos_full):
                cos_full = cos_full[tri_of]
            copies = _later_corners(order, counts, corner_vertex, face_id[tri_of], cos_full)
            if copies is not None:              # only the first corners are summed
                keep = counts
                order, tri_of, counts = order[keep], tri_of[keep], counts[keep]
                if np.ndim(cos_full):
                    cos_full = cos_full[keep]
            sorted_v = corner_vertex[order]
            starts = np.flatnonzero(np.r_[True, sorted_v[1:] != sorted_v[:-1]])
            lengths = np.diff(np.r_[starts, len(sorted_v)])
            _pairwise(fn, face_id, tri_of, counts, starts, lengths, cos_full, acc, order)
            if copies is not None:              # rows copied as 24-byte items: one gather
                rows = acc.view(np.dtype((np.void, acc.itemsize * 3))).reshape(-1)
                rows[copies[0]] = rows[copies[1]]
        return acc.reshape(len(sub), 3, 3)
    return mean, creased, corner_normals


def _later_corners(order, counts, corner_vertex, face, cos):
    """(corners, their sources) for the corners ``order`` (sorted by vertex; ``face``: each
    one's face, ``cos``: the cosine, or each one's) that do not count their face at their
    vertex (``counts`` False): such a corner takes the faces that the first corner of its
    face there takes (with the same face normal, face and angle: the same numbers), so its
    sum is that corner's, bit for bit.  The source is the last
    counting corner before it, which is that first corner when a face's triangles are
    adjacent (as the builder gives them); None when every corner counts, or when a source
    differs in vertex, face or angle (then every corner is summed)."""
    if counts.all():
        return None
    later = np.flatnonzero(~counts)
    src = np.maximum.accumulate(np.where(counts, np.arange(len(order)), 0))[later]
    same = face[src] == face[later]
    same &= corner_vertex[order[src]] == corner_vertex[order[later]]
    if np.ndim(cos):
        same &= cos[src] == cos[later]
    if not same.all():
        return None
    return order[later], order[src]


def crease_normals(positions, triangles, crease_angle, faces_of_tri=None, per_vertex=False):
    """(T, 3, 3) normal per triangle corner: the normalized mean of the unit normals of the
    faces around that vertex whose angle to this face's normal is below ``crease_angle``
    (this face always counts).  ``faces_of_tri`` maps triangles to their polygon: a
    polygon counts once, with its own normal (see face_normals); default: each triangle is
    its own face.

    Fast path: where every face at a vertex is within crease_angle / 2 of the vertex's mean
    normal, every pair is within crease_angle (triangle inequality), so all its corners get
    the vertex's whole sum.  It sums by position with bincount, one triangle corner column
    at a time; only the corners of the other vertices are sorted by vertex for the pairwise
    passes.

    per_vertex=True: returns (vertex normals, None) when every vertex took the fast path --
    (V, 3) indexed by position, unused positions zero -- else (None, corner normals)."""
    mean, creased, corner_normals = crease_vertices(positions, triangles, crease_angle,
                                                    faces_of_tri)
    if per_vertex and not creased.any():
        return mean, None
    out = corner_normals()
    return (None, out) if per_vertex else out
