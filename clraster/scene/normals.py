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
        part = keys if order is None else keys[order]
        # the cast keeps the low 16 bits of the (non-negative) keys
        step = np.argsort((part >> shift if shift else part).astype(np.uint16), kind="stable")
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
    faces = None if faces_of_tri is None else np.asarray(faces_of_tri)
    return _face_normals(positions, np.asarray(triangles), faces,
                         None if faces is None else _face_runs(faces))


def _face_normals(positions, tri, faces, runs):
    """:func:`face_normals`, given the faces' runs of triangles (:func:`_face_runs`)."""
    n = np.empty((len(tri), 3))
    for rows in _slices(len(tri)):
        # the corners' positions in one gather (rows, corner, xyz); edges by component
        p = np.take(positions, tri[rows], axis=0)
        e1 = [p[:, 1, c] - p[:, 0, c] for c in range(3)]
        e2 = [p[:, 2, c] - p[:, 0, c] for c in range(3)]
        del p
        out = n[rows]
        out[:, 0] = e1[1] * e2[2] - e1[2] * e2[1]
        out[:, 1] = e1[2] * e2[0] - e1[0] * e2[2]
        out[:, 2] = e1[0] * e2[1] - e1[1] * e2[0]
    if faces is not None and len(tri):
        if runs is not None and int(runs.min()) == int(runs.max()):
            # every face of m adjacent triangles (a mesh of quads): each face's sum,
            # normalised once, is the row of its m triangles
            per_face = n.reshape(len(runs), int(runs[0]), 3)
            sums = np.empty((len(runs), 3))
            for c in range(3):              # by component: rows of 3 make short loops
                np.add(per_face[:, 0, c], 0.0, out=sums[:, c])
                for lag in range(1, per_face.shape[1]):
                    sums[:, c] += per_face[:, lag, c]
            _normalized(sums, out=sums)
            for lag in range(per_face.shape[1]):
                for c in range(3):
                    per_face[:, lag, c] = sums[:, c]
            return n
        _polygon_sums(n, faces)
    return _normalized(n, out=n)


#: vertices of up to this many corners go through _pairwise's blocks; those of more through
#: the passes of _pairwise_prefix
BLOCK_MAX_DEGREE = 12
#: blocks of up to this many vertices compare all their pairs of corners at once; larger
#: ones pair by pair (the per-call cost of the d * (d - 1) / 2 pairs ruled small blocks;
#: the (d, d, vertices) temporaries large ones)
FEW_VERTICES = 256


def _pairwise(fn, face_id, tri_of, counts, lengths, cos_crease):
    """((n, 3) normals, (n,) first equal corners) of the n corners at creased vertices in
    the layout of :func:`_block_layout` (``lengths``: each vertex's corners, in that
    order; ``tri_of``: each corner's triangle, ``counts``: whether it counts its face at
    its vertex).  A corner's normal is the normalised sum of the unit normals ``fn`` of the
    faces at its vertex within the crease angle (its own face always; each face once);
    ``cos_crease`` is one cosine or one per corner.  Every corner sums its vertex's faces
    in the same order (the corners' order), so corners taking the same faces get
    bit-identical normals; the second array gives each corner the first corner of its
    vertex whose normal equals its own (zero signs aside): the corners that make one
    vertex of the scene.

    Vertices of the same degree d (up to BLOCK_MAX_DEGREE) go as (d, vertices) blocks (see
    :func:`_pairwise_block`), ROWS_PER_SLICE corners at a time; higher degrees go through
    :func:`_pairwise_prefix`.  Work is the sum over vertices of degree**2; a face that is
    not taken adds nothing (rather than 0.0, which leaves a sum that starts at +0.0 as it
    is)."""
    n = len(tri_of)
    per_corner = np.ndim(cos_crease) > 0
    unit, equal_to = np.empty((n, 3)), np.empty(n, np.intp)
    blocks, high = _block_runs(lengths)
    for d, at, end in blocks:
        rows = slice(at, end)
        first_equal = _pairwise_block(fn, face_id, tri_of[rows], counts[rows], d,
                                      cos_crease[rows] if per_corner else cos_crease,
                                      unit[rows].reshape(d, -1, 3))
        n_v = (end - at) // d
        equal_to[rows] = (first_equal * n_v + np.arange(at, at + n_v)).reshape(-1)
    if high < len(lengths):
        at = int(np.sum(lengths[:high]))
        h_len = lengths[high:]
        tris = tri_of[at:]
        sums = _pairwise_prefix(np.take(fn, tris, axis=0), face_id[tris], counts[at:],
                                np.cumsum(h_len) - h_len, h_len,
                                cos_crease[at:] if per_corner else cos_crease)
        unit[at:] = _normalized(sums, out=sums)
        equal_to[at:] = at + _first_equal_rows(np.repeat(np.arange(len(h_len)), h_len),
                                               unit[at:])
    return unit, equal_to


def _block_runs(lengths):
    """([(d, first row, end row)], first high group) of corners grouped by vertex
    (``lengths``: each vertex's corners), the vertices ordered by min(degree,
    BLOCK_MAX_DEGREE + 1): the blocks of :func:`_pairwise`, up to ROWS_PER_SLICE corners
    of vertices of one degree each, and the first vertex of a higher degree."""
    degree = np.minimum(lengths, BLOCK_MAX_DEGREE + 1)
    group_at = np.searchsorted(degree, np.arange(1, BLOCK_MAX_DEGREE + 2)).tolist()
    row_at = np.r_[0, np.cumsum(lengths)][group_at].tolist()
    blocks = []
    for d in range(1, BLOCK_MAX_DEGREE + 1):
        step = max(1, ROWS_PER_SLICE // d) * d        # whole vertices: small temporaries
        blocks += [(d, at, min(at + step, row_at[d])) for at in range(row_at[d - 1],
                                                                       row_at[d], step)]
    return blocks, group_at[BLOCK_MAX_DEGREE]


def _block_layout(lengths, order):
    """(lengths, order) for corners ``order`` sorted by vertex (``lengths``: each vertex's
    corners): the vertices ordered by min(degree, BLOCK_MAX_DEGREE + 1), keeping their
    order otherwise, and in each block of :func:`_block_runs` the corners laid out
    (d, vertices) (corner 0 of each vertex, then corner 1, ...), so that a block's arrays
    are read and written in place.  ``order`` is changed in place unless the vertices move."""
    degree = np.minimum(lengths, BLOCK_MAX_DEGREE + 1)
    if (degree[1:] < degree[:-1]).any():
        by_degree = stable_order(degree)
        moved = lengths[by_degree]
        starts = np.cumsum(lengths) - lengths
        order = order[np.repeat(starts[by_degree] - (np.cumsum(moved) - moved), moved)
                      + np.arange(len(order))]
        lengths = moved
    for d, at, end in _block_runs(lengths)[0]:
        if d > 1:
            order[at:end] = order[at:end].reshape(-1, d).T.reshape(-1)
    return lengths, order


def _pairwise_block(fn, face_id, tris, counts, d, limit, out):
    """_pairwise for the corners of vertices of degree ``d`` laid out (d, vertices)
    (``tris``: each corner's triangle; ``limit``: the cosine, or one per corner), their
    normals into ``out`` (d, vertices, 3): the cosine of each of a vertex's d * (d - 1) / 2
    pairs of faces gives which corners take which faces; a corner taking its own face
    alone gets that face's normal, normalised as its sum would be, and the vertices with a
    corner taking more go through d passes, pass k adding the face of each vertex's corner
    k to the corners of that vertex that take it.  Every operation runs along the vertices
    (a few corners of a vertex make inner loops too short); the cosines are einsum's sums
    of three products, as in :func:`_pairwise_prefix` (over (vertices, 3) rows pair by
    pair, or over the block at once: the same sums).  Returns (d, vertices): for each
    corner, the first corner of its vertex with an equal normal (zero signs aside)."""
    corner = tris.reshape(d, -1)                         # (d, vertices)
    normals = np.take(fn, corner, axis=0)                # (d, vertices, 3)
    n_v = corner.shape[1]
    counted = counts.reshape(d, n_v)
    # a vertex's counted corners have faces of their own: faces are compared only where
    # a corner does not count its face (it takes it from the corner that does)
    face = None if counts.all() else face_id[corner]
    limits = limit.reshape(d, n_v) if np.ndim(limit) else (limit,) * d
    # [k, j, g]: corner j of vertex g takes the face of its corner k (its own face when
    # it counts it).  Few vertices go at once, in (d, d, vertices) arrays; many pair by
    # pair (a pair's cosine is the same both ways), which keeps the temporaries small
    if n_v <= FEW_VERTICES:
        take = np.einsum("jgc,kgc->kjg", normals, normals) > (
            limits[None] if np.ndim(limit) else limit)
        if face is not None:
            take |= face[None] == face[:, None]
            take &= counted[:, None]
        take[np.arange(d), np.arange(d)] = counted
        busy = (take.sum(axis=0) != 1).any(axis=0)
    else:
        take = np.empty((d, d, n_v), bool)
        busy = np.zeros(n_v, bool)               # a corner takes more than its own face
        for j in range(d):
            take[j, j] = counted[j]
            for k in range(j + 1, d):
                cosine = np.einsum("ij,ij->i", normals[j], normals[k])
                np.greater(cosine, limits[j], out=take[k, j])
                np.greater(cosine, limits[k], out=take[j, k])
                if face is not None:
                    same_face = face[j] == face[k]
                    take[k, j] |= same_face
                    take[k, j] &= counted[k]
                    take[j, k] |= same_face
                    take[j, k] &= counted[j]
                busy |= take[k, j]
                busy |= take[j, k]
    if face is not None:
        busy |= ~counted.all(axis=0)
    # 0.0 + its own face's normal (a sum from +0.0), normalised
    np.add(normals, 0.0, out=out)
    _normalized(out.reshape(-1, 3), out=out.reshape(-1, 3))
    busy = np.flatnonzero(busy)
    if len(busy):
        part, taken = normals[:, busy], take[:, :, busy]
        sums = np.zeros_like(part)
        for k in range(d):
            for c in range(3):              # by component: a (d, busy, 1) mask runs slowly
                np.add(sums[:, :, c], part[k, :, c], out=sums[:, :, c], where=taken[k])
        out[:, busy] = _normalized(sums.reshape(-1, 3), out=sums.reshape(-1, 3)) \
            .reshape(d, len(busy), 3)
    # a unit normal normalised again has no -0.0 (its components over a length of about 1
    # do not round to zero); a sum of several may
    bits = (out + 0.0 if len(busy) else out).view(np.uint64)
    if n_v <= FEW_VERTICES:                 # [i, j, g]: corners i and j of g are equal
        same = bits[:, None, :, 0] == bits[None, :, :, 0]
        same &= bits[:, None, :, 1] == bits[None, :, :, 1]
        same &= bits[:, None, :, 2] == bits[None, :, :, 2]
        return same.argmax(axis=0)                   # the first (j itself at the latest)
    first_equal = np.broadcast_to(np.arange(d)[:, None], (d, n_v)).copy()
    for j in range(1, d):
        for i in range(j - 1, -1, -1):               # the lowest i equal to j is kept
            same = bits[i, :, 0] == bits[j, :, 0]
            same &= bits[i, :, 1] == bits[j, :, 1]
            same &= bits[i, :, 2] == bits[j, :, 2]
            np.copyto(first_equal[j], i, where=same)
    return first_equal


def _first_equal_rows(group, rows):
    """(n,) for each of the (n, 3) ``rows`` the first row of its ``group`` equal to it
    (zero signs aside), by one stable sort of (group, bits)."""
    bits = (rows + 0.0).view(np.uint64)
    order = np.lexsort((bits[:, 2], bits[:, 1], bits[:, 0], group))
    g, b = group[order], bits[order]
    new = np.r_[True, (g[1:] != g[:-1]) | (b[1:] != b[:-1]).any(axis=1)]
    run_first = order[np.maximum.accumulate(np.where(new, np.arange(len(order)), 0))]
    out = np.empty(len(rows), np.intp)
    out[order] = run_first
    return out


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


def _first_corners(corner_vertex, tri_face, runs):
    """((C,) bool, (C,) ints): the corners that count their face at their vertex
    (``tri_face``: each triangle's face), and for each corner how many corners before it
    is the first corner of its face at its vertex (0 for that corner itself).  A face
    counts once per vertex, so of a polygon's triangles meeting at a vertex only the first
    corner does.  ``runs``: :func:`_face_runs` of the faces."""
    back = _first_by_lags(corner_vertex, tri_face, runs)
    if back is None:
        # one int64 key per (face, vertex); a stable sort keeps equal keys in corner order,
        # and is near linear here because the corners already come face by face
        key = (_dense_ids(np.repeat(tri_face, 3)).astype(np.int64)
               * (int(corner_vertex.max()) + 1) + corner_vertex)
        vf = stable_order(key)
        new = np.empty(len(vf), bool)
        new[:1] = True
        new[1:] = key[vf[1:]] != key[vf[:-1]]
        back = np.empty(len(vf), np.intp)
        back[vf] = vf - vf[np.maximum.accumulate(np.where(new, np.arange(len(vf)), 0))]
    return back == 0, back


def _polygon_sums(n, faces):
    """Each row of ``n`` replaced, in place, by the sum of the rows of its face (rows in
    order, from 0.0, as bincount sums them)."""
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


def _first_by_lags(corner_vertex, face, run):
    """The offsets of :func:`_first_corners` without a sort, for faces whose triangles are
    adjacent and at most MAX_LAG + 1 (small polygons, as exporters write them), as (C,)
    int8; None for other faces.  Each corner is compared with the corners before it in its
    triangle and in the triangles before it in its face, the nearest first, so that the
    earliest equal corner is the one kept (``run``: :func:`_face_runs` of the faces)."""
    if run is None:
        return None
    m = int(run.max())
    if m == int(run.min()):                 # equal faces (quads): over (faces, 3 m) views
        corners = corner_vertex.reshape(-1, 3 * m)
        back = np.zeros(corners.shape, np.int8)
        for p in range(1, 3 * m):
            c, out = corners[:, p], back[:, p]
            for q in range(p - 1, -1, -1):
                np.copyto(out, p - q, where=corners[:, q] == c)
        return back.reshape(-1)
    tri = corner_vertex.reshape(-1, 3)
    back = np.zeros(tri.shape, np.int8)
    np.copyto(back[:, 1], 1, where=tri[:, 1] == tri[:, 0])
    np.copyto(back[:, 2], 1, where=tri[:, 2] == tri[:, 1])
    np.copyto(back[:, 2], 2, where=tri[:, 2] == tri[:, 0])
    for lag in range(1, m):
        rows = np.flatnonzero(face[lag:] == face[:-lag])     # triangles rows + lag
        if not len(rows):
            break
        earlier, now = np.take(tri, rows, axis=0), np.take(tri, rows + lag, axis=0)
        for j in range(3):
            c, out = now[:, j], back[rows + lag, j]
            for i in range(2, -1, -1):
                np.copyto(out, 3 * lag + j - i, where=earlier[:, i] == c)
            back[rows + lag, j] = out
    return back.reshape(-1)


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
        part, to = v[rows], out[rows]
        length = np.sqrt(np.einsum("ij,ij->i", part, part))
        zero = ~(length > 0)                             # NaN too
        length[zero] = 1.0
        for c in range(part.shape[1]):      # by column: a (rows, 1) divisor runs row by row
            np.divide(part[:, c], length, out=to[:, c])
        to[zero] = 0.0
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
    at creased vertices (or, for the builder, the vertices the corners make: each corner's
    first corner of the same position and normal, and those normals).  Every number is the
    one :func:`crease_normals` gives each shape alone: sums run per vertex in triangle
    order, thresholds are the same scalars.  Of a polygon's corners at a vertex only the
    first is summed; the others take its sum."""
    tri = np.asarray(triangles)
    n_t, n_p = len(tri), len(positions)
    face_id = np.arange(n_t) if faces_of_tri is None else np.asarray(faces_of_tri)
    shared = faces_of_tri is not None and (
        (face_id[1:] == face_id[:-1]).any() if (face_id[1:] >= face_id[:-1]).all()
        else len(np.unique(face_id)) < n_t)
    runs = _face_runs(face_id) if shared else None
    fn = _face_normals(positions, tri, face_id if shared else None, runs)
    if shared:
        first, back = _first_corners(tri.reshape(-1), face_id, runs)
        first = first.reshape(n_t, 3)
    else:                               # without shared faces every corner counts
        first, back = np.broadcast_to(True, (n_t, 3)), None
    del runs

    # the fast path works a triangle column at a time (corner k of every triangle), so no
    # (corners, 3) array is made: on a million triangles those are 72 MB each
    total = np.zeros((n_p, 3))
    for k in range(3):
        corner_k = np.ascontiguousarray(tri[:, k], np.intp)
        # (weights times True are the weights themselves)
        counts_k = first[:, k] if shared and not first[:, k].all() else None
        for d in range(3):
            w = fn[:, d] if counts_k is None else fn[:, d] * counts_k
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
        at = np.take(mean, t, axis=0)       # (rows, corner, xyz): one gather
        for k in range(3):
            ok = (np.einsum("ij,ij->i", f, at[:, k]) > limit) | flat_face
            creased[t[:, k][~ok]] = True
    if not creased.any():                   # (the offsets serve creased corners only)
        back = None

    def corner_normals(subset=None, vertices=False):
        """(S, 3, 3) normals of the corners of triangles ``subset`` (default: all); a
        creased vertex's triangles must all be in it.  vertices=True returns instead the
        vertices the corners make (see :func:`_vertex_corners`)."""
        sub = None if subset is None else np.asarray(subset)
        corner_vertex = (tri if sub is None else tri[sub]).reshape(-1)
        slow = creased[corner_vertex]
        unit = copies = order = equal_to = None
        if slow.any():
            counts_all = first.reshape(-1) if sub is None else first[sub].reshape(-1)
            cos_full = _per_triangle_cos(crease_angle, n_t, False)
            summed = slow
            if back is not None:
                later = np.flatnonzero(slow & ~counts_all)
                if len(later):
                    copies = _later_corners(later, back, sub, cos_full)
                if copies is not None:              # only the first corners are summed
                    summed = slow & counts_all
            summed = np.flatnonzero(summed)
            order = summed[stable_order(corner_vertex[summed])]
            del summed
            sorted_v = corner_vertex[order]
            starts = np.flatnonzero(np.r_[True, sorted_v[1:] != sorted_v[:-1]])
            del sorted_v
            lengths, order = _block_layout(np.diff(np.r_[starts, len(order)]), order)
            tri_of = order // 3 if sub is None else sub[order // 3]
            if np.ndim(cos_full):
                cos_full = cos_full[tri_of]
            unit, equal_to = _pairwise(fn, face_id, tri_of, counts_all[order], lengths,
                                       cos_full)
            del tri_of
        if vertices:
            return _vertex_corners(corner_vertex, slow, order, equal_to if unit is not None
                                   else None, copies, mean, unit)
        if slow.all():                               # every corner is set below
            acc = np.empty((len(corner_vertex), 3))
        else:                                         # normalised; the others set below
            acc = np.take(mean, corner_vertex, axis=0)
        if order is not None:                       # rows moved as 24-byte items
            rows = acc.view(np.dtype((np.void, acc.itemsize * 3))).reshape(-1)
            rows[order] = unit.view(rows.dtype).reshape(-1)
            if copies is not None:
                rows[copies[0]] = rows[copies[1]]
        return acc.reshape(-1, 3, 3)
    return mean, creased, corner_normals


def _vertex_corners(corner_vertex, slow, order, equal_to, copies, mean, unit):
    """The vertices that corners make, for :func:`crease_vertices`' corner normals: ((C,)
    each corner's first corner with the same position and normal (zero signs aside),
    normals of corners) -- the function gives the (k, 3) normals of k corners, the rows
    the (C / 3, 3, 3) array would hold (zero signs aside).  ``slow``: the corners at creased
    vertices; ``order``: those summed, in :func:`_pairwise`'s layout, with its normals
    ``unit`` and first equal corners ``equal_to``; ``copies``: the (corners, sources) that
    take their source's normal."""
    n = len(corner_vertex)
    first = np.empty(n, np.intp)
    smooth = None if order is not None and len(order) + (
        0 if copies is None else len(copies[0])) == n else np.flatnonzero(~slow)
    if smooth is not None and len(smooth):      # a smooth vertex's corners share its mean
        first_at = np.full(len(mean), n, np.intp)
        at = corner_vertex[smooth]
        np.minimum.at(first_at, at, smooth)
        first[smooth] = first_at[at]
        del first_at, at
    row = None
    if order is not None:
        first[order] = order[equal_to]          # (corners sorted by vertex: the first)
        if copies is not None:
            first[copies[0]] = first[copies[1]]
        row = np.empty(n, np.intp)              # each creased corner's row of ``unit``
        row[order] = np.arange(len(order))
        if copies is not None:
            row[copies[0]] = row[copies[1]]

    def normals_of(corners):
        if row is None:
            return np.take(mean, corner_vertex[corners], axis=0)
        at_slow = slow[corners]
        if at_slow.all():
            return np.take(unit, row[corners], axis=0)
        out = np.take(mean, corner_vertex[corners], axis=0)
        rows = np.flatnonzero(at_slow)                  # moved as 24-byte items
        out.view(np.dtype((np.void, 24))).reshape(-1)[rows] = \
            unit.view(np.dtype((np.void, 24))).reshape(-1)[row[corners[rows]]]
        return out
    return first, normals_of


def _later_corners(later, back, subset, cos):
    """(corners, their sources) for the corners ``later`` of the triangles ``subset``
    (None: all) that do not count their face at their vertex, ``back`` (of every corner)
    giving how far before each one the first corner of its face at its vertex is: a later
    corner takes the faces that its source takes (with the same face normal and face: the
    same numbers), so its sum is the source's, bit for bit, when their crease angles agree
    (``cos``: the cosine, or each triangle's).  None where an angle differs or a source is
    not in the subset (then every corner is summed)."""
    if subset is None:
        src = later - back[later]
    else:
        at = subset[later // 3] * 3 + later % 3               # corners of all triangles
        src_all = at - back[at]
        local = np.full(len(back) // 3, -1, np.intp)
        local[subset] = np.arange(len(subset))
        src_tri = local[src_all // 3]
        if (src_tri < 0).any():
            return None
        src = src_tri * 3 + src_all % 3
    if np.ndim(cos):
        tri_of = (later, src) if subset is None else (at, src_all)
        if not (cos[tri_of[0] // 3] == cos[tri_of[1] // 3]).all():
            return None
    return later, src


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
