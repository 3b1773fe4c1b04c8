"""Numpy twins of the pipeline stages, written from the same specification as the kernels
(same float32 operation order where results must match bit for bit, float64 where the kernel
uses double).  Slow (Python loops over triangles); for small test inputs."""
import numpy as np

from .. import layout

f32 = np.float32


def transform_np(arrays, uniforms):
    """clip_pos, view_pos, view_normal (n, 4) float32 for the uploaded ``arrays``."""
    p = arrays["pos_local"].astype(np.float32).copy()
    p[:, 3] = 1
    m_clip = uniforms["clip_from_local"][0].astype(np.float64)
    m_view = uniforms["view_from_local"][0].astype(np.float64)
    clip = (p.astype(np.float64) @ m_clip.T).astype(np.float32)
    view = (p.astype(np.float64) @ m_view.T).astype(np.float32)
    n = arrays["normal_local"][:, :3].astype(np.float64) @ m_view[:3, :3].T
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
    return clip, view, np.column_stack([n, np.zeros(len(n))]).astype(np.float32)


def _snap(c, w_px, h_px, bits=layout.SUBPIXEL_BITS):
    x_ndc = f32(c[0]) / f32(c[3])
    y_ndc = f32(c[1]) / f32(c[3])
    x_px = x_ndc * (f32(0.5) * f32(w_px)) + f32(0.5) * f32(w_px)
    y_px = -y_ndc * (f32(0.5) * f32(h_px)) + f32(0.5) * f32(h_px)
    return (int(np.rint(f32(x_px * f32(1 << bits)))), int(np.rint(f32(y_px * f32(1 << bits)))))


def _plane_dist(k, c, gx, gy):
    x, y, z, w = (f32(v) for v in c)
    return [w - z, gx * w - x, gx * w + x, gy * w - y, gy * w + y][k]


def _outcode(c, far_key):
    x, y, z, w = (f32(v) for v in c)
    return ((x < -w) << 0 | (x > w) << 1 | (y < -w) << 2 | (y > w) << 3
            | ((w - z) < 0) << 4 | ((z - far_key * w) < 0) << 5)


def _depth_key(c, u, projection, depth_format):
    near, far = float(u["depth"][0]), float(u["depth"][1])
    dist = float(c[3]) if projection == "perspective" else near + (1 - float(c[2])) * (far - near)
    if depth_format == "reversed":
        return float(c[2]) / float(c[3])
    if depth_format == "view_z":
        return 1 - dist / far
    if projection == "perspective":
        return 2 - far * (dist - near) / (dist * (far - near))
    return 2 - (dist - near) / (far - near)


def _subtri(verts, src, flags, w_px, h_px, bits, u, projection, depth_format, affine):
    v = list(verts)
    s = [_snap(c, w_px, h_px, bits) for c, _ in v]
    area2 = (s[1][0] - s[0][0]) * (s[2][1] - s[0][1]) - (s[2][0] - s[0][0]) * (s[1][1] - s[0][1])
    if area2 == 0:
        return None
    if area2 < 0:
        v[1], v[2] = v[2], v[1]
        s[1], s[2] = s[2], s[1]
        area2 = -area2
    xs, ys = [p[0] for p in s], [p[1] for p in s]
    S, H = 1 << bits, 1 << (bits - 1)
    x0 = max(-((H - min(xs)) // S), 0)
    x1 = min((max(xs) - H) // S, int(w_px) - 1)
    y0 = max(-((H - min(ys)) // S), 0)
    y1 = min((max(ys) - H) // S, int(h_px) - 1)
    if x0 > x1 or y0 > y1:
        return None
    rec = np.zeros((), layout.TRI_SETUP)
    rec["src_tri"], rec["flags"] = src, flags
    for k in range(3):
        p, q = s[k], s[(k + 1) % 3]
        ea, eb = p[1] - q[1], q[0] - p[0]
        ec = -(ea * p[0] + eb * p[1])
        top_left = ea > 0 or (ea == 0 and eb > 0)
        rec["edge_a"][k], rec["edge_b"][k] = ea, eb
        rec["edge_c"][k] = ec if top_left else ec - 1
    rec["bbox_px"] = (x0, y0, x1, y1)
    px = [p[0] / S for p in s]
    py = [p[1] / S for p in s]
    f = [[float(b[k]) if affine else float(b[k]) / float(c[3]) for k in range(3)]
         + [_depth_key(c, u, projection, depth_format)] for c, b in v]
    area = area2 / (S * S)
    ux, uy, vx, vy = px[1] - px[0], py[1] - py[0], px[2] - px[0], py[2] - py[0]
    for j in range(4):
        d1, d2 = f[1][j] - f[0][j], f[2][j] - f[0][j]
        rec["plane_dx"][j] = (d1 * vy - d2 * uy) / area
        rec["plane_dy"][j] = (d2 * ux - d1 * vx) / area
        rec["plane_c"][j] = f[0][j]
    rec["ref_px"][:2] = (px[0], py[0])
    return rec


def setup_np(arrays, clip, view, uniforms, cull="auto", projection="perspective",
             subpixel_bits=layout.SUBPIXEL_BITS, depth_format="reversed", interpolation="perspective",
             ssaa_factor=1):
    """(counts per input triangle, TriSetup records in output order); ssaa_factor: the
    supersampling per axis (lines and points are that many rendered pixels wide)."""
    u = uniforms[0]
    w_px, h_px, gx, gy = (f32(v) for v in u["viewport"])
    far_key = f32(u["depth"][2])
    out, counts = [], []
    for i, t in enumerate(arrays["tri_in"]):
        if arrays["tri_flags"][i] & layout.TRI_FLAG_HIDDEN:     # an LOD level not drawn
            counts.append(0)
            continue
        vi = t["v"]
        cs = [clip[k] for k in vi]
        if arrays["tri_flags"][i] & (layout.TRI_FLAG_LINE | layout.TRI_FLAG_POINT):
            rec = segment_setup_np(i, arrays["tri_flags"][i], cs[0], cs[1], u, projection,
                                   subpixel_bits, depth_format, interpolation == "affine",
                                   ssaa_factor)
            counts.append(0 if rec is None else 1)
            out += [] if rec is None else [rec]
            continue
        if _outcode(cs[0], far_key) & _outcode(cs[1], far_key) & _outcode(cs[2], far_key):
            counts.append(0)
            continue
        p0, p1, p2 = (view[k][:3].astype(np.float64) for k in vi)
        n = np.cross(p1 - p0, p2 - p0)
        n_dot_e = float(np.dot(n, -p0)) if projection == "perspective" else float(n[2])
        back = n_dot_e < 0
        cull_this = (cull == "back") or (cull == "auto" and arrays["tri_flags"][i] & 1)
        if back and cull_this:
            counts.append(0)
            continue
        flags = layout.SETUP_FLAG_BACKFACING if back else 0
        flags |= int(arrays["tri_flags"][i]) & layout.TRI_FLAG_CLASSES
        poly = [(cs[k].astype(np.float32), np.eye(3, dtype=np.float32)[k]) for k in range(3)]
        inside = all(_plane_dist(k, c, gx, gy) >= 0 for k in range(5) for c, _ in poly)
        if not inside:
            for k in range(5):
                if len(poly) < 3:
                    break
                nxt = []
                for j in range(len(poly)):
                    a, b = poly[j], poly[(j + 1) % len(poly)]
                    da, db = _plane_dist(k, a[0], gx, gy), _plane_dist(k, b[0], gx, gy)
                    if da >= 0:
                        nxt.append(a)
                    if (da >= 0) != (db >= 0):
                        tt = f32(da / (da - db))
                        c = (a[0] + tt * (b[0] - a[0])).astype(np.float32)
                        if k == 0:
                            c[2] = c[3]
                        nxt.append((c, (a[1] + tt * (b[1] - a[1])).astype(np.float32)))
                poly = nxt
        recs = []
        for j in range(1, len(poly) - 1):
            r = _subtri((poly[0], poly[j], poly[j + 1]), i, flags, w_px, h_px, subpixel_bits,
                        u, projection, depth_format, interpolation == "affine")
            if r is not None:
                recs.append(r)
        counts.append(len(recs))
        out += recs
    tris = np.array(out, dtype=layout.TRI_SETUP) if out else np.zeros(0, layout.TRI_SETUP)
    return np.array(counts, np.uint32), tris


def _diamond_side(p, x_major, bits):
    """-1 / +1 when snapped point p lies inside the diamond of the pixel holding it with
    that pixel's centre below / above p along the major axis, else 0 (setup.cl's
    diamond_side)."""
    S, H = 1 << bits, 1 << (bits - 1)
    ax, ay = p[0] - ((p[0] // S) * S + H), p[1] - ((p[1] // S) * S + H)
    if abs(ax) + abs(ay) >= H:
        return 0
    along = ax if x_major else ay
    return -1 if along > 0 else (1 if along < 0 else 0)


def _major_span(s_lo, s_hi, x_major, flipped, bits):
    """setup.cl's major_span: the columns (rows) (c0, c1) of an ordered segment."""
    S, H = 1 << bits, 1 << (bits - 1)
    k = 0 if x_major else 1
    lo, hi = s_lo[k], s_hi[k]
    side_lo, side_hi = _diamond_side(s_lo, x_major, bits), _diamond_side(s_hi, x_major, bits)
    if not flipped:
        return -((H - lo) // S) - (side_lo < 0), (hi - 1 - H) // S - (side_hi < 0)
    return (lo - H) // S + 1 + (side_lo > 0), (hi - H) // S + (side_hi > 0)


def segment_setup_np(i, kind, c0, c1, u, projection, bits, depth_format, affine,
                     ssaa_factor=1):
    """The TriSetup record of line segment or point ``i`` (tri_flags ``kind``) with clip
    positions c0, c1 (equal for a point), or None: the twin of setup.cl's setup_segment,
    the coverage rule of clraster/layout.py (``ssaa_factor`` rendered pixels wide)."""
    w_px, h_px, gx, gy = (f32(v) for v in u["viewport"])
    far_key = f32(u["depth"][2])
    c0, c1 = c0.astype(np.float32), c1.astype(np.float32)
    is_point = bool(kind & layout.TRI_FLAG_POINT)
    if _outcode(c0, far_key) & _outcode(c1, far_key):
        return None
    t0, t1, near0, near1 = f32(0), f32(1), False, False
    for k in range(5):
        d0, d1 = _plane_dist(k, c0, gx, gy), _plane_dist(k, c1, gx, gy)
        if d0 < 0 and d1 < 0:
            return None
        if is_point:
            continue
        if d0 < 0:
            t = f32(d0 / (d0 - d1))
            if t > t0:
                t0, near0 = t, k == 0
        elif d1 < 0:
            t = f32(d0 / (d0 - d1))
            if t < t1:
                t1, near1 = t, k == 0
    if t0 > t1:
        return None
    e = [c0 + t0 * (c1 - c0) if t0 > 0 else c0.copy(),
         c0 + t1 * (c1 - c0) if t1 < 1 else c1.copy()]
    for k, on_near in enumerate((near0, near1)):
        if on_near:
            e[k][2] = e[k][3]
    bary = [(f32(1) - t0, t0), (f32(1) - t1, t1)]
    s0, s1 = _snap(e[0], w_px, h_px, bits), _snap(e[1], w_px, h_px, bits)
    dx, dy = s1[0] - s0[0], s1[1] - s0[1]
    x_major = abs(dx) >= abs(dy)
    flipped = not is_point and (dx if x_major else dy) < 0
    if flipped:
        e, bary, s0, s1, dx, dy = e[::-1], bary[::-1], s1, s0, -dx, -dy
    S, H = 1 << bits, 1 << (bits - 1)
    W = H * ssaa_factor
    edges = [(0, 0, 0), (0, 0, 0)]
    if is_point:
        x0, x1 = -((W + H - 1 - s0[0]) // S), (s0[0] + W - H) // S
        y0, y1 = -((W + H - 1 - s0[1]) // S), (s0[1] + W - H) // S
    elif dx == 0 and dy == 0:
        return None
    elif x_major:
        x0, x1 = _major_span(s0, s1, True, flipped, bits)
        y0, y1 = (min(s0[1], s1[1]) - W) // S, (max(s0[1], s1[1]) + W) // S
        edges = [(dy, -dx, -dy * s0[0] + (s0[1] + W) * dx),
                 (-dy, dx, dy * s0[0] + (W - s0[1]) * dx - 1)]
    else:
        y0, y1 = _major_span(s0, s1, False, flipped, bits)
        x0, x1 = (min(s0[0], s1[0]) - W) // S, (max(s0[0], s1[0]) + W) // S
        edges = [(-dy, dx, -dx * s0[1] + (s0[0] + W) * dy),
                 (dy, -dx, dx * s0[1] + (W - s0[0]) * dy - 1)]
    x0, y0 = max(x0, 0), max(y0, 0)
    x1, y1 = min(x1, int(w_px) - 1), min(y1, int(h_px) - 1)
    if x0 > x1 or y0 > y1:
        return None
    rec = np.zeros((), layout.TRI_SETUP)
    rec["src_tri"] = i
    rec["flags"] = layout.SETUP_FLAG_UNLIT if kind & layout.TRI_FLAG_UNLIT else 0
    for k, (ea, eb, ec) in enumerate(edges):
        rec["edge_a"][k], rec["edge_b"][k], rec["edge_c"][k] = ea, eb, ec
    rec["bbox_px"] = (x0, y0, x1, y1)
    f = [[float(b[0]) if affine else float(b[0]) / float(c[3]),
          float(b[1]) if affine else float(b[1]) / float(c[3]), 0.0,
          _depth_key(c, u, projection, depth_format)] for c, b in zip(e, bary)]
    run = 1.0 if is_point else (dx if x_major else dy) / S
    grad = [0.0 if is_point else (f[1][j] - f[0][j]) / run for j in range(4)]
    rec["plane_dx" if x_major else "plane_dy"] = grad
    rec["plane_c"] = f[0]
    rec["ref_px"][:2] = (s0[0] / S, s0[1] / S)
    return rec


def _edge_values(t, px, py, bits=layout.SUBPIXEL_BITS):
    """int64 edge functions (3, ...) at pixel centres px, py (integer arrays)."""
    S, H = 1 << bits, 1 << (bits - 1)
    xs = px.astype(np.int64) * S + H
    ys = py.astype(np.int64) * S + H
    return np.stack([np.int64(t["edge_a"][k]) * xs + np.int64(t["edge_b"][k]) * ys
                     + np.int64(t["edge_c"][k]) for k in range(3)])


def coverage_np(t, width, height, bits=layout.SUBPIXEL_BITS):
    """(H, W) bool: pixel centres inside setup record t (exact, fill rule included) and
    its pixel box (a line's span; every pixel a triangle's edges cover lies in its box)."""
    py, px = np.mgrid[0:height, 0:width]
    e = _edge_values(t, px, py, bits)
    b = t["bbox_px"]
    return ((e >= 0).all(axis=0) & (px >= b[0]) & (px <= b[2]) & (py >= b[1])
            & (py <= b[3]))


def tile_overlap_np(t, tx, ty, bits=layout.SUBPIXEL_BITS):
    """The binning rule: box of pixel centres meets the tile, no edge negative everywhere;
    a box within one tile is listed there without the edge test."""
    T = layout.TILE_PX
    b = t["bbox_px"]
    x0, x1 = max(tx * T, int(b[0])), min(tx * T + T - 1, int(b[2]))
    y0, y1 = max(ty * T, int(b[1])), min(ty * T + T - 1, int(b[3]))
    if x0 > x1 or y0 > y1:
        return False
    if int(b[0]) // T == int(b[2]) // T and int(b[1]) // T == int(b[3]) // T:
        return True
    for k in range(3):
        a, bb = int(t["edge_a"][k]), int(t["edge_b"][k])
        x = (x1 if a > 0 else x0) * (1 << bits) + (1 << (bits - 1))
        y = (y1 if bb > 0 else y0) * (1 << bits) + (1 << (bits - 1))
        if a * x + bb * y + int(t["edge_c"][k]) < 0:
            return False
    return True


def bin_np(tris, tiles_x, tiles_y, bits=layout.SUBPIXEL_BITS):
    """Per tile, the list of setup-triangle indices binned there, in submission order."""
    bins = [[] for _ in range(tiles_x * tiles_y)]
    for i, t in enumerate(tris):
        for ty in range(tiles_y):
            for tx in range(tiles_x):
                if tile_overlap_np(t, tx, ty, bits):
                    bins[ty * tiles_x + tx].append(i)
    return bins


def _key_plane(t, width, height, depth_steps):
    """(H, W) float32 depth keys of setup triangle t at the pixel centres, as raster.cl."""
    py, px = np.mgrid[0:height, 0:width]
    cx = px.astype(np.float32) + f32(0.5)
    cy = py.astype(np.float32) + f32(0.5)
    d = (f32(t["plane_c"][3]) + f32(t["plane_dx"][3]) * (cx - f32(t["ref_px"][0]))
         + f32(t["plane_dy"][3]) * (cy - f32(t["ref_px"][1])))
    if depth_steps:
        steps = f32(depth_steps)
        d = f32(2) - np.floor((f32(2) - d) * steps + f32(0.5)) * (f32(1) / steps)
    return d


def raster_np(tris, width, height, far_key, bits=layout.SUBPIXEL_BITS, depth_steps=0.0):
    """(depth key (H, W) float32, visible setup index (H, W) int32), all triangles in order
    but the transparent ones (TRI_FLAG_BLEND: fragment lists); no alpha test.
    depth_steps > 0: keys quantised to that many integer steps (int24/int16 formats)."""
    depth = np.zeros((height, width), np.float32)
    vis = np.full((height, width), -1, np.int32)
    for i, t in enumerate(tris):
        if int(t["flags"]) & layout.TRI_FLAG_BLEND:
            continue
        cov = coverage_np(t, width, height, bits)
        d = _key_plane(t, width, height, depth_steps)
        take = cov & (d > depth) & (d >= f32(far_key))
        depth[take] = d[take]
        vis[take] = i
    return depth, vis


def fragments_np(tris, depth_key, far_key, bits=layout.SUBPIXEL_BITS, depth_steps=0.0):
    """The fragment lists of fragments.cl: (counts (H*W,) uint32 per pixel, FRAGMENT
    records pixel-major, each pixel's in submission order).  A fragment: a TRI_FLAG_BLEND
    triangle covering the pixel centre with a key nearer than the opaque ``depth_key``
    ((H, W) float32, raster's) and not below ``far_key``."""
    height, width = depth_key.shape
    lists = [[] for _ in range(width * height)]
    for i, t in enumerate(tris):
        if not int(t["flags"]) & layout.TRI_FLAG_BLEND:
            continue
        d = _key_plane(t, width, height, depth_steps)
        take = coverage_np(t, width, height, bits) & (d > depth_key) & (d >= f32(far_key))
        for p in np.flatnonzero(take):
            lists[p].append((d.flat[p], i))
    counts = np.array([len(fr) for fr in lists], np.uint32)
    frags = np.array([f for fr in lists for f in fr], layout.FRAGMENT)
    return counts, frags


def sort_fragments_np(counts, frags):
    """Each pixel's fragments as shade.cl leaves them: nearest (largest key) first, equal
    keys in submission order (a stable sort)."""
    out = frags.copy()
    ends = np.cumsum(counts.astype(np.int64))
    for end, n in zip(ends, counts):
        part = out[end - n:end]
        out[end - n:end] = part[np.argsort(-part["depth_key"], kind="stable")]
    return out


#: coarse.cl's KEY_SLACK: the relative widening of a plane's key range over a tile
COARSE_KEY_SLACK = f32(1e-6)


def _tile_key_range(t, cx0, cx1, cy0, cy1, depth_steps):
    c, a, b = f32(t["plane_c"][3]), f32(t["plane_dx"][3]), f32(t["plane_dy"][3])
    rx, ry = f32(t["ref_px"][0]), f32(t["ref_px"][1])
    u0, u1 = a * (cx0 - rx), a * (cx1 - rx)
    v0, v1 = b * (cy0 - ry), b * (cy1 - ry)
    slack = COARSE_KEY_SLACK * (abs(c) + max(abs(u0), abs(u1)) + max(abs(v0), abs(v1)))
    lo = c + min(u0, u1) + min(v0, v1) - slack
    hi = c + max(u0, u1) + max(v0, v1) + slack
    if depth_steps:
        steps = f32(depth_steps)
        lo, hi = (f32(2) - np.floor((f32(2) - k) * steps + f32(0.5)) * (f32(1) / steps)
                  for k in (lo, hi))
    return f32(lo), f32(hi)


def _covers_tile(t, x0, x1, y0, y1, bits):
    if int(t["flags"]) & (layout.TRI_FLAG_BLEND | layout.TRI_FLAG_ALPHA_TEST):
        return False
    b = t["bbox_px"]
    if b[0] > x0 or b[2] < x1 or b[1] > y0 or b[3] < y1:
        return False
    S, H = 1 << bits, 1 << (bits - 1)
    for k in range(3):
        a, e = int(t["edge_a"][k]), int(t["edge_b"][k])
        x = (x0 if a >= 0 else x1) * S + H
        y = (y0 if e >= 0 else y1) * S + H
        if a * x + e * y + int(t["edge_c"][k]) < 0:
            return False
    return True


def coarse_np(tris, bins, tiles_x, width, height, bits=layout.SUBPIXEL_BITS,
              depth_steps=0.0):
    """coarse.cl's lists: per tile, its bin less the entries whose greatest depth key over
    the tile lies below the occluder key (the greatest least key of an opaque triangle
    covering the tile), key ranges widened by COARSE_KEY_SLACK, found back to front with the
    kept entries filtered again by the final key (the same lists as the kernel's).  An entry
    is behind when its greatest key over its own pixel box, or else over the tile, is."""
    T = layout.TILE_PX
    box_keys = []
    for t in tris:
        b = t["bbox_px"]
        box_keys.append(_tile_key_range(t, f32(b[0]) + f32(0.5), f32(b[2]) + f32(0.5),
                                        f32(b[1]) + f32(0.5), f32(b[3]) + f32(0.5),
                                        depth_steps)[1])
    out = []
    for tile, entries in enumerate(bins):
        x0, y0 = (tile % tiles_x) * T, (tile // tiles_x) * T
        x1, y1 = min(x0 + T, width) - 1, min(y0 + T, height) - 1
        cx0, cx1 = f32(x0) + f32(0.5), f32(x1) + f32(0.5)
        cy0, cy1 = f32(y0) + f32(0.5), f32(y1) + f32(0.5)
        occluder, kept = f32(-np.inf), []

        def behind(i):
            return box_keys[i] < occluder or \
                _tile_key_range(tris[i], cx0, cx1, cy0, cy1, depth_steps)[1] < occluder
        for idx in reversed(entries):
            t = tris[idx]
            if box_keys[idx] < occluder:
                continue
            lo, hi = _tile_key_range(t, cx0, cx1, cy0, cy1, depth_steps)
            if hi < occluder:
                continue
            kept.append(idx)
            if lo > occluder and _covers_tile(t, x0, x1, y0, y1, bits):
                occluder = lo
        kept.reverse()
        out.append([i for i in kept if not behind(i)])
    return out


def bins_from_device(offsets, bin_tris, n_tiles, n_batches):
    return [bin_tris[offsets[t * n_batches]:offsets[(t + 1) * n_batches]].tolist()
            for t in range(n_tiles)]


__all__ = ["transform_np", "setup_np", "segment_setup_np", "coverage_np", "tile_overlap_np",
           "bin_np", "coarse_np", "raster_np", "fragments_np", "sort_fragments_np", "bins_from_device"]
