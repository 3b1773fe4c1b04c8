"""Robust polygon triangulation for IndexedFaceSet faces, whatever faceType claims.

Per face: drop repeated consecutive points (the same index, or the same position) and a
closing repeat of the first; fewer than 3
distinct vertices -> dropped; project onto the best-fit plane (Newell normal); a triangle as
it is, a convex polygon as a fan, anything else by ear clipping (which also handles outlines
that touch themselves through a repeated vertex, as MGF converters write holes).
Triangles come back as indices into the face's corner list, so per-corner attributes
(normalIndex, textureCoordIndex, materialIndex) follow them."""
import numpy as np


def split_faces(coord_index):
    """Corner ranges of the faces in a coordIndex array: list of (start, end) into it."""
    idx = np.asarray(coord_index)
    ends = np.flatnonzero(idx < 0)
    bounds = np.r_[-1, ends, len(idx)]
    starts, stops = bounds[:-1] + 1, bounds[1:]
    keep = stops > starts
    return starts[keep], stops[keep]


def _clean(corners, coord_index, positions):
    """Corner list without consecutive repeats (cyclically) of the same point: the same
    coordinate index, or another index at the same position (a zero-length edge would hide
    the turn at its corner from the convexity test)."""
    def same(a, b):
        ia, ib = coord_index[a], coord_index[b]
        return ia == ib or (positions[ia] == positions[ib]).all()
    out = []
    for c in corners:
        if not out or not same(c, out[-1]):
            out.append(c)
    while len(out) > 1 and same(out[0], out[-1]):
        out.pop()
    return out


def newell_normal(pts):
    nxt = np.roll(pts, -1, axis=0)
    return np.array([np.sum((pts[:, 1] - nxt[:, 1]) * (pts[:, 2] + nxt[:, 2])),
                     np.sum((pts[:, 2] - nxt[:, 2]) * (pts[:, 0] + nxt[:, 0])),
                     np.sum((pts[:, 0] - nxt[:, 0]) * (pts[:, 1] + nxt[:, 1]))])


def _project(pts, normal):
    """2-D coordinates in the plane of ``normal``, counter-clockwise seen from its front."""
    axis = int(np.argmax(np.abs(normal)))
    u, v = [(1, 2), (2, 0), (0, 1)][axis]
    p2 = pts[:, [u, v]]
    if normal[axis] < 0:
        p2 = p2[:, ::-1]
    return p2


def _cross2(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _is_convex(p2):
    n = len(p2)
    turn = 0.0
    for i in range(n):
        a, b, c = p2[i - 1], p2[i], p2[(i + 1) % n]
        cr = _cross2(a, b, c)
        if cr < 0:
            return False
        d = (b[0] - a[0]) * (c[0] - b[0]) + (b[1] - a[1]) * (c[1] - b[1])   # as _convex_fans
        turn += np.arctan2(cr, d)
    return abs(turn - 2 * np.pi) < 1e-6


def _point_in_tri(p, a, b, c):
    """Inside or on the boundary of CCW triangle abc."""
    return _cross2(a, b, p) >= 0 and _cross2(b, c, p) >= 0 and _cross2(c, a, p) >= 0


def ear_clip(p2):
    """Triangles (indices into p2) of a CCW polygon, possibly touching itself; None when no
    ear can be found (self-intersecting outline)."""
    idx = list(range(len(p2)))
    tris = []
    guard = 0
    while len(idx) > 3:
        n = len(idx)
        found = False
        for k in range(n):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % n]
            a, b, c = p2[i0], p2[i1], p2[i2]
            if _cross2(a, b, c) <= 0:
                continue
            blocked = False
            for j in idx:
                if j in (i0, i1, i2):
                    continue
                q = p2[j]
                # vertices at the ear's corners (a bridge's repeated vertex) never block it
                if (q == a).all() or (q == b).all() or (q == c).all():
                    continue
                if _point_in_tri(q, a, b, c):
                    blocked = True
                    break
            if not blocked:
                tris.append((i0, i1, i2))
                idx.pop(k)
                found = True
                break
        if not found:
            # collinear or repeated remnants: drop a zero-area corner, else give up
            for k in range(n):
                if _cross2(p2[idx[k - 1]], p2[idx[k]], p2[idx[(k + 1) % n]]) == 0:
                    idx.pop(k)
                    found = True
                    break
            if not found:
                return None
        guard += 1
        if guard > 4 * len(p2) + 8:
            return None
    if len(idx) == 3 and _cross2(p2[idx[0]], p2[idx[1]], p2[idx[2]]) > 0:
        tris.append(tuple(idx))
    return tris


#: polygons of 4 .. VECTOR_MAX_CORNERS corners go through the vectorised convex path; its
#: sums over corners run corner by corner, the order numpy's np.sum uses below 8 elements,
#: so its decisions are bit-for-bit those of the per-face path
VECTOR_MAX_CORNERS = 7


def _convex_fans(ci, positions, starts, n):
    """The per-face path's result for faces of ``n`` corners that need no cleaning and
    are convex, all at once: (fan triangles as corner indices, their face positions in
    ``starts``, mask of the faces handled; zero-area faces count as handled, with no
    triangles).  It works one corner at a time over all faces, with (faces,) arrays, so
    half a million quads need tens of MB rather than hundreds."""
    count = len(starts)
    pts = [positions[ci[starts + k]] for k in range(n)]       # n x (F, 3)
    repeats = np.zeros(count, bool)                           # cyclic consecutive repeat
    normal = np.zeros((count, 3))
    for k in range(n):                                        # newell_normal's sums
        p, q = pts[k], pts[(k + 1) % n]
        repeats |= (p == q).all(axis=1)
        normal[:, 0] += (p[:, 1] - q[:, 1]) * (p[:, 2] + q[:, 2])
        normal[:, 1] += (p[:, 2] - q[:, 2]) * (p[:, 0] + q[:, 0])
        normal[:, 2] += (p[:, 0] - q[:, 0]) * (p[:, 1] + q[:, 1])
    flat = ~normal.any(axis=1)
    axis = np.argmax(np.abs(normal), axis=1)
    u = np.array([1, 2, 0])[axis]
    w = np.array([2, 0, 1])[axis]
    swap = normal[np.arange(count), axis] < 0
    u, w = np.where(swap, w, u), np.where(swap, u, w)         # _project's axes and flip
    rows = np.arange(count)
    xy = [(p[rows, u], p[rows, w]) for p in pts]              # n x 2 x (F,)
    turn = np.zeros(count)
    reflex = np.zeros(count, bool)
    for k in range(n):                                        # _is_convex, corner by corner
        (ax, ay), (bx, by), (cx, cy) = xy[k - 1], xy[k], xy[(k + 1) % n]
        cr = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)    # _cross2(a, b, c)
        reflex |= cr < 0
        turn += np.arctan2(cr, (bx - ax) * (cx - bx) + (by - ay) * (cy - by))
    convex = ~reflex & (np.abs(turn - 2 * np.pi) < 1e-6)
    handled = ~repeats & (flat | convex)
    fan = handled & ~flat
    local = np.array([(0, k, k + 1) for k in range(1, n - 1)])           # (n - 2, 3)
    tris = (starts[fan][:, None, None] + local[None]).reshape(-1, 3)
    faces = np.repeat(np.flatnonzero(fan), n - 2)
    return tris, faces, handled


def triangulate(coord_index, positions, warn=None):
    """(T, 3) corner indices into ``coord_index`` and (T,) face numbers, for all faces.

    ``coord_index`` must hold valid indices (>= 0) except the -1 separators."""
    ci = np.asarray(coord_index, dtype=np.int64)
    starts, stops = split_faces(ci)
    lengths = stops - starts
    tris, faces = [], []
    # vectorised: faces that are plain triangles with three distinct indices
    tri3 = lengths == 3
    if tri3.any():
        s = starts[tri3]
        c = np.column_stack([s, s + 1, s + 2])
        v = ci[c]
        ok = (v[:, 0] != v[:, 1]) & (v[:, 1] != v[:, 2]) & (v[:, 0] != v[:, 2])
        tris.append(c[ok])
        faces.append(np.flatnonzero(tri3)[ok])
    # vectorised: small convex polygons, as fans; the rest go face by face below
    rest = ~tri3
    for n in range(4, VECTOR_MAX_CORNERS + 1):
        group = np.flatnonzero(lengths == n)
        if len(group):
            t, f, handled = _convex_fans(ci, positions, starts[group], n)
            tris.append(t)
            faces.append(group[f])
            rest[group[handled]] = False
    failed = 0
    for f in np.flatnonzero(rest):
        corners = _clean(range(starts[f], stops[f]), ci, positions)
        if len(corners) < 3:
            continue
        if len(corners) == 3:
            tris.append(np.array([corners]))
            faces.append(np.array([f]))
            continue
        pts = positions[ci[corners]]
        normal = newell_normal(pts)
        if not np.any(normal):
            continue                       # no area at all
        p2 = _project(pts, normal)
        if _is_convex(p2):
            local = [(0, k, k + 1) for k in range(1, len(corners) - 1)]
        else:
            local = ear_clip(p2)
            if local is None:
                failed += 1
                local = [(0, k, k + 1) for k in range(1, len(corners) - 1)]
        if not local:                      # ear clipping left only zero-area corners
            continue
        cc = np.asarray(corners)
        tris.append(cc[np.asarray(local)])
        faces.append(np.full(len(local), f))
    if failed and warn:
        warn(failed)
    if not tris:
        return np.zeros((0, 3), np.int64), np.zeros(0, np.int64), len(starts)
    t = np.concatenate(tris).astype(np.int64)
    fc = np.concatenate(faces).astype(np.int64)
    if (np.diff(fc) < 0).any():                           # keep the file's face order
        order = np.argsort(fc, kind="stable")
        t, fc = t[order], fc[order]
    return t, fc, len(starts)
