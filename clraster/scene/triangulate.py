"""Robust polygon triangulation for IndexedFaceSet faces, whatever faceType claims.

Per face: drop repeated consecutive points (the same index, or the same position) and a
closing repeat of the first; fewer than 3 distinct vertices -> dropped; a corner at a
non-finite position -> the face is dropped (reported); project onto the best-fit plane
(Newell normal); a triangle as it is, a convex polygon as a fan, anything else by ear
clipping (which also handles outlines that touch themselves through a repeated vertex, as
MGF converters write holes).  Polygons of up to SMALL_MAX_CORNERS corners are clipped by
``ear_clip``, which takes the first ear in corner order; larger ones by ``ear_clip_indexed``,
whose cost grows as n log n on ordinary outlines.  When ear clipping fails, or its triangles
do not span the face (their vector areas do not sum to the face's: a folded face whose
projection is a bow-tie), the face becomes a fan in its own corner order, and ``warn``
reports it.  A face whose Newell normal is zero but whose fan has area (a bow-tie whose
lobes cancel) is a fan too, reported; one with no area at all is dropped.
Triangles come back as indices into the face's corner list, so per-corner attributes
(normalIndex, textureCoordIndex, materialIndex) follow them."""
import bisect
import math

import numpy as np


def split_faces(coord_index):
    """Corner ranges of the faces in a coordIndex array: list of (start, end) into it."""
    idx = np.asarray(coord_index)
    ends = np.flatnonzero(idx < 0)
    bounds = np.r_[-1, ends, len(idx)]
    starts, stops = bounds[:-1] + 1, bounds[1:]
    keep = stops > starts
    if keep.all():                          # no empty face (a mesh as exporters write it)
        return starts, stops
    return starts[keep], stops[keep]


def _clean(corners, coord_index, positions):
    """Corner array without consecutive repeats (cyclically) of the same point: the same
    coordinate index, or another index at the same position (a zero-length edge would hide
    the turn at its corner from the convexity test).  "The same point" is an equivalence,
    so comparing neighbours in the input equals comparing with the last corner kept, and
    after that at most one closing repeat remains."""
    corners = np.asarray(corners)
    v = coord_index[corners]
    p = positions[v]
    same = (v[1:] == v[:-1]) | (p[1:] == p[:-1]).all(axis=1)
    out = corners[np.r_[True, ~same]]
    if len(out) > 1:
        first, last = coord_index[out[0]], coord_index[out[-1]]
        if first == last or (positions[first] == positions[last]).all():
            out = out[:-1]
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


def _corner_turns(p2):
    """(cross products, dot products) of the edges meeting at each corner of p2, (n,) each."""
    a, c = np.roll(p2, 1, axis=0), np.roll(p2, -1, axis=0)
    cross = (p2[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (p2[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    dot = (p2[:, 0] - a[:, 0]) * (c[:, 0] - p2[:, 0]) + (p2[:, 1] - a[:, 1]) * (c[:, 1] - p2[:, 1])
    return cross, dot


def _is_convex_large(p2):
    """_is_convex for polygons of many corners, vectorised: no right turn, one full turn."""
    cross, dot = _corner_turns(p2)
    if (cross < 0).any():
        return False
    return abs(np.arctan2(cross, dot).sum() - 2 * np.pi) < 1e-6


def _point_in_tri(p, a, b, c):
    """Inside or on the boundary of CCW triangle abc."""
    return _cross2(a, b, p) >= 0 and _cross2(b, c, p) >= 0 and _cross2(c, a, p) >= 0


def ear_clip(p2):
    """Triangles (indices into p2) of a CCW polygon, possibly touching itself; None when no
    ear can be found (self-intersecting outline).  It takes the first ear in corner order
    each time and tests it against every corner left: cost n**3 at worst, for small
    polygons only (SMALL_MAX_CORNERS)."""
    idx = list(range(len(p2)))
    tris = []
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
    if len(idx) == 3 and _cross2(p2[idx[0]], p2[idx[1]], p2[idx[2]]) > 0:
        tris.append(tuple(idx))
    return tris


class _GaveUp(Exception):
    """ear_clip_indexed spent its work budget (a pathological, self-intersecting outline)."""


def ear_clip_indexed(p2):
    """Triangles (indices into p2) of a CCW polygon, possibly touching itself, as ear_clip
    gives them but in another order, at a cost near n log n: None when no ear can be found
    (self-intersecting outline); raises _GaveUp past a work budget of WORK_PER_CORNER
    corner visits, index strips and point tests per corner.

    The corners form a doubly linked ring (prev_k, next_k).  Corners of zero area (straight,
    or a spike back along an edge) leave it as soon as they appear, as ear_clip drops them
    when it is stuck.  Only corners that turn right (reflex) can lie inside an ear of an
    outline that does not cross itself, so only they are tested.  They sit in about sqrt(r)
    strips across the polygon's longer side, each sorted along it, so that an ear looks
    only at the reflex corners in its bounding box (two bisections a strip).  Clipping an
    ear only lessens its neighbours' inner angles: reflex corners turn convex and leave the
    index lazily (is_reflex false); the rare way back (a degenerate outline) puts the corner
    in again.  The walk round the ring is mapbox/earcut's: after an ear, go on two corners
    further (fewer slivers).  Once a lap round the ring finds ears at fewer than one corner
    in eight (a spiral, whose ears are only at its ends), the walk goes back to the corner
    before each ear instead, zipping along.  A whole turn without an ear gives up."""
    n = len(p2)
    budget = WORK_PER_CORNER * n
    xs, ys = p2[:, 0].tolist(), p2[:, 1].tolist()
    next_k = list(range(1, n)) + [0]
    prev_k = [n - 1] + list(range(n - 1))
    alive = [True] * n
    cross0, _ = _corner_turns(p2)
    is_reflex = (cross0 < 0).tolist()
    reflex = set(np.flatnonzero(cross0 < 0).tolist())         # live reflex corners
    # the index: reflex corners in strips across the polygon's longer side, each strip
    # sorted along that side (ss: the coordinate across strips, ts: along them)
    extent = p2.max(axis=0) - p2.min(axis=0)
    along = 0 if extent[0] >= extent[1] else 1
    ss, ts = (ys, xs) if along == 0 else (xs, ys)
    s_min = float(p2[:, 1 - along].min())
    n_strips = int(math.sqrt(len(reflex))) + 1
    per_strip = n_strips / float(extent[1 - along]) if extent[1 - along] > 0 else 0.0
    if not math.isfinite(per_strip):                      # a subnormal extent
        per_strip = 0.0
    members = np.fromiter(reflex, np.int64, len(reflex))
    strip_k = np.minimum(((p2[members, 1 - along] - s_min) * per_strip).astype(np.int64),
                         n_strips - 1)
    order = np.lexsort((p2[members, along], strip_k))
    members, strip_k = members[order], strip_k[order]
    bounds = np.searchsorted(strip_k, np.arange(n_strips + 1))
    strip_ids = [members[bounds[i]:bounds[i + 1]].tolist() for i in range(n_strips)]
    strip_ts = [[ts[k] for k in ids] for ids in strip_ids]
    in_index = [False] * n
    for k in reflex:
        in_index[k] = True

    def strip_of(s):
        return min(int((s - s_min) * per_strip), n_strips - 1)

    def put(k):
        i = strip_of(ss[k])
        at = bisect.bisect_right(strip_ts[i], ts[k])
        strip_ts[i].insert(at, ts[k])
        strip_ids[i].insert(at, k)
        in_index[k] = True

    def turn(k):
        a, c = prev_k[k], next_k[k]
        ax, ay = xs[a], ys[a]
        return (xs[k] - ax) * (ys[c] - ay) - (ys[k] - ay) * (xs[c] - ax)

    left = n

    def unlink(k):
        """Take corner k out of the ring, then any neighbour left with zero area."""
        nonlocal left
        doomed = [k]
        while doomed and left > 3:
            k = doomed.pop()
            if not alive[k]:
                continue
            a, c = prev_k[k], next_k[k]
            next_k[a], prev_k[c] = c, a
            alive[k] = False
            left -= 1
            if is_reflex[k]:
                is_reflex[k] = False
                reflex.discard(k)
            for m in (a, c):
                t = turn(m)
                if t == 0:
                    doomed.append(m)
                elif t > 0:
                    if is_reflex[m]:
                        is_reflex[m] = False
                        reflex.discard(m)
                elif not is_reflex[m]:
                    is_reflex[m] = True
                    reflex.add(m)
                    if not in_index[m]:
                        put(m)

    work = 0

    def is_ear(b):
        nonlocal work
        a, c = prev_k[b], next_k[b]
        ax, ay, bx, by, cx, cy = xs[a], ys[a], xs[b], ys[b], xs[c], ys[c]
        if (bx - ax) * (cy - ay) - (by - ay) * (cx - ax) <= 0:
            return False
        if not reflex:
            return True
        lo_x, hi_x = min(ax, bx, cx), max(ax, bx, cx)
        lo_y, hi_y = min(ay, by, cy), max(ay, by, cy)
        lo_s, hi_s, lo_t, hi_t = ((lo_y, hi_y, lo_x, hi_x) if along == 0
                                  else (lo_x, hi_x, lo_y, hi_y))
        spans = []
        count = 0
        first, last = strip_of(lo_s), strip_of(hi_s)
        work += last - first + 1
        for i in range(first, last + 1):
            row = strip_ts[i]
            j0, j1 = bisect.bisect_left(row, lo_t), bisect.bisect_right(row, hi_t)
            if j1 > j0:
                spans.append((i, j0, j1))
                count += j1 - j0
        if count > len(reflex):                           # stale entries: the live set
            groups = (reflex,)
        else:
            groups = [strip_ids[i][j0:j1] for i, j0, j1 in spans]
        for group in groups:
            work += len(group)
            for p in group:
                px, py = xs[p], ys[p]
                if (px < lo_x or px > hi_x or py < lo_y or py > hi_y or not is_reflex[p]
                        or p == a or p == b or p == c):
                    continue
                # corners at the ear's corners (a bridge's repeated vertex) never block it
                if (px == ax and py == ay) or (px == bx and py == by) or (px == cx and py == cy):
                    continue
                if ((bx - ax) * (py - ay) - (by - ay) * (px - ax) >= 0
                        and (cx - bx) * (py - by) - (cy - by) * (px - bx) >= 0
                        and (ax - cx) * (py - cy) - (ay - cy) * (px - cx) >= 0):
                    return False
        return True

    for k in np.flatnonzero(cross0 == 0).tolist():
        if alive[k] and turn(k) == 0:
            unlink(k)
    ear = 0
    while not alive[ear]:
        ear += 1
    stop = ear
    tris = []
    zip_back = False
    lap_left, lap_steps, lap_ears = left, 0, 0
    while left > 3:
        work += 1
        if work > budget:
            raise _GaveUp
        lap_steps += 1
        if lap_steps >= lap_left:                         # a lap round the ring done
            zip_back = zip_back or 8 * lap_ears < lap_left
            lap_left, lap_steps, lap_ears = left, 0, 0
        if is_ear(ear):
            a, c = prev_k[ear], next_k[ear]
            tris.append((a, ear, c))
            unlink(ear)
            lap_ears += 1
            if zip_back:
                while not alive[a]:                       # a dead corner's prev leads on
                    a = prev_k[a]
                ear = stop = a
            else:
                while not alive[c]:                       # a dead corner's next leads on
                    c = next_k[c]
                ear = stop = next_k[c]
            continue
        ear = next_k[ear]
        if ear == stop:                                   # a whole turn without an ear
            return None
    if turn(ear) > 0:
        tris.append((prev_k[ear], ear, next_k[ear]))
    return tris


#: polygons of up to SMALL_MAX_CORNERS corners are clipped by ear_clip, whose first-ear
#: order the triangles of existing worlds follow; above it ear_clip_indexed takes over
#: (a star of 16 corners: 0.5 ms by ear_clip, 32: 6 ms, 64: 26 ms, growing as n**3;
#: ear_clip_indexed: 0.3-0.5 ms for all three)
SMALL_MAX_CORNERS = 16
#: ear_clip_indexed gives up (the face becomes a fan, reported) past this much work per
#: corner: wobbly circles, stars and combs of 1k-100k corners take 4-30, spirals 8-45, stars
#: of random radii 20-120 (10k corners); a self-crossing outline of 100k random points
#: ends after 1.6e7 (about 10 s)
WORK_PER_CORNER = 160
#: faces whose largest |coordinate| lies outside 2**-SCALE_LOG2 .. 2**SCALE_LOG2 are scaled
#: by a power of two (exact, so it changes no decision) before any product: Newell sums and
#: cross products of such coordinates would overflow or underflow float64
SCALE_LOG2 = 400


def _doubled_areas(a, b):
    """(k, 3) cross products of edge vectors a and b, (k, 3) each: twice the vector areas."""
    return np.column_stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
                            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]])


def _area_mismatch(pts, local):
    """Whether triangles ``local`` (indices into pts, (n, 3)) fail to span the face: their
    vector areas do not sum to the face's own (its fan's, Newell's), beyond rounding.  Any
    triangulation whose triangles make one sheet bounded by the face's outline sums to it,
    flat or not; ear clipping a projection that is a bow-tie (a folded face seen on its
    Newell plane), or that flattens a fold into a line, loses a part and misses it."""
    d = pts - pts[0]
    fan = _doubled_areas(d[1:-1], d[2:])
    t = pts[np.asarray(local, dtype=np.int64).reshape(-1, 3)]
    ears = _doubled_areas(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    extent = float((pts.max(axis=0) - pts.min(axis=0)).max())
    sizes = np.sqrt((fan * fan).sum(axis=1)).sum() + np.sqrt((ears * ears).sum(axis=1)).sum()
    tolerance = 1e-6 * sizes + 16 * len(pts) * np.finfo(float).eps * extent * extent
    gap = ears.sum(axis=0) - fan.sum(axis=0)
    return bool(np.sqrt(gap @ gap) > tolerance)


def _has_area_3d(pts):
    """Whether a face whose Newell normal is zero still has area in its fan (a bow-tie
    whose two lobes cancel): any fan triangle of more than rounding's area."""
    d = pts - pts[0]
    doubled = np.abs(_doubled_areas(d[1:-1], d[2:])).max()
    extent = float((pts.max(axis=0) - pts.min(axis=0)).max())
    return bool(doubled > 1e-9 * extent * extent)


#: polygons of 4 .. VECTOR_MAX_CORNERS corners go through the vectorised convex path; its
#: sums over corners run corner by corner, the order numpy's np.sum uses below 8 elements,
#: so its decisions are bit-for-bit those of the per-face path
VECTOR_MAX_CORNERS = 7


def _convex_fans(ci, positions, starts, n):
    """The per-face path's result for faces of ``n`` corners that need no cleaning and
    are convex, all at once: (fan triangles as corner indices, their face positions in
    ``starts``, mask of the faces handled).  It works one corner at a time over
    FACES_PER_SLICE faces, with (faces,) arrays, so half a million quads need a few MB
    rather than hundreds."""
    count = len(starts)
    handled = np.empty(count, bool)
    for part in _slices(count):
        handled[part] = _convex_faces(ci, positions, starts[part], n)
    local = np.array([(0, k, k + 1) for k in range(1, n - 1)])           # (n - 2, 3)
    kept = starts if handled.all() else starts[handled]
    tris = (kept[:, None, None] + local[None]).reshape(-1, 3)
    faces = np.repeat(np.flatnonzero(handled), n - 2)
    return tris, faces, handled


def _convex_faces(ci, positions, starts, n):
    """(F,) bool: the faces of ``n`` corners at ``starts`` that need no cleaning and are
    convex (as the per-face path decides it)."""
    count = len(starts)
    pts = [np.take(positions, ci[starts + k], axis=0) for k in range(n)]   # n x (F, 3)
    repeats = np.zeros(count, bool)                           # cyclic consecutive repeat
    normal = np.zeros((count, 3))
    for k in range(n):                                        # newell_normal's sums
        p, q = pts[k], pts[(k + 1) % n]
        repeats |= (p[:, 0] == q[:, 0]) & (p[:, 1] == q[:, 1]) & (p[:, 2] == q[:, 2])
        normal[:, 0] += (p[:, 1] - q[:, 1]) * (p[:, 2] + q[:, 2])
        normal[:, 1] += (p[:, 2] - q[:, 2]) * (p[:, 0] + q[:, 0])
        normal[:, 2] += (p[:, 0] - q[:, 0]) * (p[:, 1] + q[:, 1])
    # np.argmax(|normal|, axis=1) (the first largest), by comparing the columns
    size = np.abs(normal)
    axis = (size[:, 1] > size[:, 0]).astype(np.intp)
    axis[size[:, 2] > np.maximum(size[:, 0], size[:, 1])] = 2
    u = np.array([1, 2, 0])[axis]
    w = np.array([2, 0, 1])[axis]
    at = np.arange(count) * 3
    swap = np.take(normal.reshape(-1), at + axis) < 0
    u, w = np.where(swap, w, u), np.where(swap, u, w)         # _project's axes and flip
    at_u, at_w = at + u, at + w                               # into each p.reshape(-1)
    xy = [(np.take(p.reshape(-1), at_u), np.take(p.reshape(-1), at_w)) for p in pts]
    turn = np.zeros(count)
    reflex = np.zeros(count, bool)
    # the edge into each corner (b - a), shared by its own and the next corner's terms
    edges = [(xy[k][0] - xy[k - 1][0], xy[k][1] - xy[k - 1][1]) for k in range(n)]
    for k in range(n):                                        # _is_convex, corner by corner
        (ax, ay), (cx, cy) = xy[k - 1], xy[(k + 1) % n]
        (ex, ey), (fx, fy) = edges[k], edges[(k + 1) % n]     # b - a, c - b
        cr = ex * (cy - ay) - ey * (cx - ax)                  # _cross2(a, b, c)
        reflex |= cr < 0
        turn += np.arctan2(cr, ex * fx + ey * fy)
    # faces with a zero normal go face by face, which looks for area in their fan
    flat = (normal[:, 0] == 0) & (normal[:, 1] == 0) & (normal[:, 2] == 0)
    return ~repeats & ~flat & ~reflex & (np.abs(turn - 2 * np.pi) < 1e-6)


def _fan(n):
    return [(0, k, k + 1) for k in range(1, n - 1)]


def triangulate(coord_index, positions, warn=None):
    """(T, 3) int64 corner indices into ``coord_index``, (T,) int64 face numbers in file
    order, and the number of faces.

    ``coord_index`` must hold valid indices (>= 0) except the -1 separators; ``positions``
    is (N, 3) float64.  ``warn(message)`` is called once per kind of problem met, with a
    message that holds the count of faces, e.g. "3 self-intersecting faces fan-triangulated".
    Never raises on odd geometry (non-finite, huge or collinear points, huge faces)."""
    with np.errstate(all="ignore"):
        return _triangulate(np.asarray(coord_index, dtype=np.int64),
                            np.asarray(positions, dtype=np.float64), warn)


def _face_sizes(ci, corner_size, starts, lengths):
    """(F,) largest |coordinate| of each face's corners (NaN or inf where one is not
    finite), from ``corner_size``, each position's largest |coordinate|: faces of up to
    VECTOR_MAX_CORNERS corners a corner column at a time (arrays of (faces,) only), the
    others by one reduction over their corners."""
    face_size = np.zeros(len(starts))
    short = lengths <= VECTOR_MAX_CORNERS
    for n in range(1, VECTOR_MAX_CORNERS + 1):
        of_n = lengths == n
        every = bool(of_n.all())            # a mesh of one kind of face: no selection
        group = slice(None) if every else np.flatnonzero(of_n)
        if not every and not len(group):
            continue
        for rows in _slices(len(starts) if every else len(group)):
            s = starts[rows] if every else starts[group[rows]]
            size = corner_size[ci[s]]
            for k in range(1, n):
                np.maximum(size, corner_size[ci[s + k]], out=size)
            face_size[rows if every else group[rows]] = size
        if every:
            break
    long = np.flatnonzero(~short)
    if len(long):
        n_long = lengths[long]
        offsets = np.r_[0, np.cumsum(n_long)[:-1]]
        corners = np.repeat(starts[long] - offsets, n_long) + np.arange(int(n_long.sum()))
        face_size[long] = np.maximum.reduceat(corner_size[ci[corners]], offsets)
    return face_size


def _distinct_triangles(ci, positions, s):
    """(K,) bool: the 3-corner faces starting at corners ``s`` whose three points are
    distinct: neither the same index nor another index at the same position, as the
    per-face path's cleaning would keep them.  Positions are compared in full only where
    the x coordinates already agree."""
    x = positions[:, 0]
    ok = np.ones(len(s), bool)
    for part in _slices(len(s)):            # a slice at a time: small temporaries
        sp = s[part]
        v = [ci[sp], ci[sp + 1], ci[sp + 2]]
        px = [x[i] for i in v]
        good = ok[part]
        for i, j in ((0, 1), (1, 2), (0, 2)):
            good &= v[i] != v[j]
            rows = np.flatnonzero(px[i] == px[j])
            if len(rows):
                a, b = v[i][rows], v[j][rows]
                good[rows[(positions[a] == positions[b]).all(axis=1)]] = False
    return ok


#: faces per slice of the vectorised passes: their temporaries (a few MB for convex fans)
#: stay in cache; slices of 16k made fans of 500k quads 30% faster than slices of 64k
FACES_PER_SLICE = 1 << 14


def _slices(n):
    return (slice(a, a + FACES_PER_SLICE) for a in range(0, n, FACES_PER_SLICE))


def _triangulate(ci, positions, warn):
    starts, stops = split_faces(ci)
    lengths = stops - starts
    problems = {}                                            # message -> count of faces

    def note(message, count=1):
        problems[message] = problems.get(message, 0) + count

    # faces with a corner at a non-finite position are dropped; the largest |coordinate|
    # of each face decides whether it must be scaled before products
    size = np.abs(positions)               # each position's largest |coordinate| (NaN kept)
    face_size = _face_sizes(ci, np.maximum(np.maximum(size[:, 0], size[:, 1]), size[:, 2]),
                            starts, lengths)
    del size
    finite = np.isfinite(face_size)
    if not finite.all():
        note("faces with a corner at a non-finite position dropped", int((~finite).sum()))
    ordinary = (face_size <= 2.0 ** SCALE_LOG2) & (face_size >= 2.0 ** -SCALE_LOG2)
    tris, faces = [], []
    # vectorised: faces that are plain triangles with three distinct points, as the per-face
    # path's cleaning would keep them
    tri3 = (lengths == 3) & finite
    if tri3.all():                          # a mesh of triangles
        ok = _distinct_triangles(ci, positions, starts)
        every = bool(ok.all())
        s = starts if every else starts[ok]
        tris.append(s[:, None] + np.arange(3))
        faces.append(np.arange(len(starts)) if every else np.flatnonzero(ok))
    elif tri3.any():
        group = np.flatnonzero(tri3)
        s = starts[group]
        ok = _distinct_triangles(ci, positions, s)
        s = s[ok]
        tris.append(s[:, None] + np.arange(3))
        faces.append(group[ok])
    # vectorised: small convex polygons, as fans; the rest go face by face below
    rest = ~(lengths == 3) & finite
    for n in range(4, VECTOR_MAX_CORNERS + 1):
        group = np.flatnonzero((lengths == n) & ordinary & finite)
        if len(group):
            t, f, handled = _convex_fans(ci, positions, starts[group], n)
            tris.append(t)
            faces.append(group[f])
            rest[group[handled]] = False
    for f in np.flatnonzero(rest):
        corners = _clean(np.arange(starts[f], stops[f]), ci, positions)
        if len(corners) < 3:
            continue
        if len(corners) == 3:
            tris.append(corners[None])
            faces.append(np.array([f]))
            continue
        pts = positions[ci[corners]]
        if not ordinary[f] and face_size[f] > 0:
            pts = np.ldexp(pts, -int(np.frexp(face_size[f])[1]))
        local = _triangulate_face(pts, note)
        if local:
            tris.append(corners[np.asarray(local)])
            faces.append(np.full(len(local), f))
    if warn:
        for message, count in problems.items():
            warn(f"{count} {message}")
    if not tris:
        return np.zeros((0, 3), np.int64), np.zeros(0, np.int64), len(starts)
    # one part (a mesh of one kind of face) is returned as it is, without a copy
    t = (tris[0] if len(tris) == 1 else np.concatenate(tris)).astype(np.int64, copy=False)
    fc = (faces[0] if len(faces) == 1 else np.concatenate(faces)).astype(np.int64,
                                                                         copy=False)
    if (fc[1:] < fc[:-1]).any():                          # keep the file's face order
        order = np.argsort(fc, kind="stable")
        t, fc = t[order], fc[order]
    return t, fc, len(starts)


def _triangulate_face(pts, note):
    """Triangles (indices into pts, (n, 3) finite, n >= 4, no consecutive repeats) of one
    face; ``note(message)`` counts the faces that had to become fans."""
    n = len(pts)
    normal = newell_normal(pts)
    if not np.any(normal):
        if _has_area_3d(pts):
            note("folded faces triangulated as fans (their area cancels on any plane)")
            return _fan(n)
        return []                          # no area at all
    p2 = _project(pts, normal)
    small = n <= SMALL_MAX_CORNERS
    if _is_convex(p2) if small else _is_convex_large(p2):
        return _fan(n)
    try:
        local = ear_clip(p2) if small else ear_clip_indexed(p2)
    except _GaveUp:
        note("faces too complex for ear clipping fan-triangulated")
        return _fan(n)
    if local is None:
        note("self-intersecting faces fan-triangulated")
        return _fan(n)
    if _area_mismatch(pts, local):
        note("folded or self-crossing faces triangulated as fans (ear clipping lost area)")
        return _fan(n)
    return local
