"""An independent float64 renderer: one ray per pixel centre, exact barycentrics.

It shares only conventions with the kernels: the view policy of :mod:`clraster.scene.view`
(camera, near/far defaults, light order), the options of :class:`clraster.RenderOptions` and
the lighting equations; it imports nothing of the device pipeline.  No fixed point, no
clipping, no interpolation planes.  Where it may legally differ
from the rasterizer: pixels whose centre lies on (or within float error of) a triangle edge —
the rasterizer decides those by the top-left rule on snapped vertices — and silhouettes moved
by the subpixel snap (at most 1/512 px per vertex).  Transparent triangles (the policy of
:mod:`clraster.scene.transparency`) blend over the nearest opaque hit in depth order, equal
depths in triangle order; cut-out textures hide the hits where their texel alpha is below
the threshold.  Lines and points follow the coverage rule
of :mod:`clraster.layout` on their exact (unsnapped) projections, clipped at the near plane
in camera space."""
from dataclasses import dataclass

import numpy as np

from ..errors import RenderOptionError
from ..options import RenderOptions
from ..scene.model import DirectionalLight, SpotLight
from ..scene.transparency import ALPHA_TEST_THRESHOLD, alpha_classes, material_transparency
from ..scene.lod import hidden_primitives, select_levels
from ..scene.view import resolve_view, view_lights

_BLOCK = 1 << 22          # pixel x triangle pairs per vectorised block
_EDGE_EPS = 1e-9          # barycentric (and relative depth) within which a hit is on an edge


@dataclass
class ReferenceFrame:
    color: np.ndarray          # (H, W, 3) uint8
    color_float: np.ndarray    # (H, W, 3) float64 in [0, 1]
    depth: np.ndarray          # (H, W) float64 distance along the view axis, inf if empty
    triangle_id: np.ndarray    # (H, W) int32, -1 if empty


def _unit(v):
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def mip_chain(image):
    """[level 0, 1, ...] of an (H, W, 4) uint8 image down to 1x1, as the texture model
    defines them: level k + 1 averages 2x2 texels of level k (1x2 or 2x1 once a side is 1),
    each side halving, rounded down, to at least 1 (an odd last row or column is dropped);
    the averages are exact and only the stored texels round to nearest."""
    levels = [image]
    cur = image.astype(np.float64)
    while cur.shape[0] > 1 or cur.shape[1] > 1:
        h, w = max(cur.shape[0] // 2, 1), max(cur.shape[1] // 2, 1)
        fy, fx = (2 if cur.shape[0] > 1 else 1), (2 if cur.shape[1] > 1 else 1)
        cur = cur[:h * fy, :w * fx].reshape(h, fy, w, fx, -1).mean(axis=(1, 3))
        levels.append(np.floor(cur + 0.5).astype(np.uint8))
    return levels


def _power(x, m):
    return np.where(x > 0, np.where(m > 0, np.abs(x) ** m, 1.0), 0.0)


def shade_world(p, n, eye, mat, lights, ambient, attenuation, reach=None):
    """Colour (k, 3) in [0,1] of points p (k,3) with unit normals n, unit vectors to the eye
    e, material arrays mat (dict of (k,3)/(k,)), in world space, float64.  reach: (k, L)
    bool, which lights reach each point (None: all)."""
    c = mat["emissive"] + ambient * mat["ambient"]
    for j, li in enumerate(lights):
        inten = np.asarray(li.color, float) * li.intensity
        if isinstance(li, DirectionalLight):
            l = np.broadcast_to(_unit(-np.asarray(li.direction, float)), p.shape)
            scale = np.ones(len(p))
        else:
            d = np.asarray(li.location, float) - p
            dist2 = (d * d).sum(axis=1)
            l = _unit(d)
            scale = np.where(dist2 > 0, 1.0 / np.where(attenuation & (dist2 > 0), dist2, 1.0),
                             0.0)
            if isinstance(li, SpotLight):
                cos_a = (-l * _unit(np.asarray(li.direction, float))).sum(axis=1)
                inside = cos_a >= np.cos(min(max(li.cut_off_angle, 0.0), np.pi))
                scale = scale * np.where(inside, _power(cos_a, 128.0 * min(max(
                    li.drop_off_rate, 0.0), 1.0)), 0.0)
        if reach is not None:
            scale = scale * reach[:, j]
        ndl = (n * l).sum(axis=1)
        lit = ndl > 0
        s = _unit(eye + l)
        nds = (n * s).sum(axis=1)
        spec = _power(nds, mat["exponent"])
        term = inten * (ndl[:, None] * mat["diffuse"] + spec[:, None] * mat["specular"])
        c = c + np.where(lit[:, None], term * scale[:, None], 0.0)
    return np.clip(c, 0.0, 1.0)


def _bilinear(img, st, tex):
    h, w = img.shape[:2]

    def wrap(i, size, mode):
        return np.clip(i, 0, size - 1) if mode == "CLAMP" else np.mod(i, size)
    x, y = st[:, 0] * w - 0.5, st[:, 1] * h - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    ax, ay = (x - x0)[:, None], (y - y0)[:, None]
    x0, y0 = x0.astype(int), y0.astype(int)
    xs = [wrap(x0, w, tex.wrap_s), wrap(x0 + 1, w, tex.wrap_s)]
    ys = [wrap(y0, h, tex.wrap_t), wrap(y0 + 1, h, tex.wrap_t)]
    return ((img[ys[0], xs[0]] * (1 - ax) + img[ys[0], xs[1]] * ax) * (1 - ay)
            + (img[ys[1], xs[0]] * (1 - ax) + img[ys[1], xs[1]] * ax) * ay)


def sample_texture(tex, st, filter_mode, st_dx=None, st_dy=None):
    """(k, 4) float64 texels of Texture ``tex`` at (k, 2) coordinates; rows bottom-up.
    mipmap: trilinear between the levels around log2 of the larger derivative (texels per
    pixel) of the coordinates, st_dx and st_dy (k, 2)."""
    img = tex.image.astype(np.float64) / 255.0
    h, w = img.shape[:2]
    if filter_mode == "nearest":
        ix = np.floor(st[:, 0] * w).astype(int)
        iy = np.floor(st[:, 1] * h).astype(int)
        ix = np.clip(ix, 0, w - 1) if tex.wrap_s == "CLAMP" else np.mod(ix, w)
        iy = np.clip(iy, 0, h - 1) if tex.wrap_t == "CLAMP" else np.mod(iy, h)
        return img[iy, ix]
    if filter_mode == "bilinear":
        return _bilinear(img, st, tex)
    levels = [lv.astype(np.float64) / 255.0 for lv in mip_chain(tex.image)]
    size = np.array([w, h], float)
    rho = np.maximum(np.linalg.norm(st_dx * size, axis=1), np.linalg.norm(st_dy * size, axis=1))
    lod = np.minimum(np.where(rho > 1, np.log2(np.maximum(rho, 1)), 0.0), len(levels) - 1)
    l0 = np.floor(lod).astype(int)
    a = (lod - l0)[:, None]
    out = np.zeros((len(st), 4))
    for k in np.unique(l0):
        sel = l0 == k
        k1 = min(k + 1, len(levels) - 1)
        out[sel] = (_bilinear(levels[k], st[sel], tex) * (1 - a[sel])
                    + _bilinear(levels[k1], st[sel], tex) * a[sel])
    return out


def render_reference(scene, width, height, options=None, **overrides):
    """Float64 ray-cast image of ``scene``: ``options`` (a :class:`clraster.RenderOptions`)
    and ``overrides`` (its field names) as for ``Renderer.render``.  The view, model and
    sampling fields are honoured (samples 4 or 16: a regular grid of 2x2 or 4x4 rays per
    pixel, box filtered); the quality fields choose how the rasterizer approximates and
    change nothing here.  camera: a camera object (default: the scene's)."""
    camera = overrides.pop("camera", None)
    if options is not None and not isinstance(options, RenderOptions):
        raise RenderOptionError("options: give a clraster.RenderOptions")
    opts = RenderOptions.from_mapping(overrides, base=options)
    return _render(scene, int(width), int(height), camera, opts)


def _render(scene, width, height, camera, opts, line_px=1):
    """The frame at ``width`` x ``height``; lines and points ``line_px`` pixels wide."""
    samples = opts.samples
    if samples != 1:
        k = {4: 2, 16: 4}[samples]
        big = _render(scene, width * k, height * k, camera, opts.with_(samples=1), k)
        col = big.color_float.reshape(height, k, width, k, 3).mean(axis=(1, 3))
        byte = big.color.astype(np.int64).reshape(height, k, width, k, 3).sum(axis=(1, 3))
        dep = big.depth.reshape(height, k, width, k).transpose(0, 2, 1, 3).reshape(height, width, -1)
        ids = big.triangle_id.reshape(height, k, width, k).transpose(0, 2, 1, 3).reshape(height, width, -1)
        nearest = np.argmin(dep, axis=2)
        pick = lambda a: np.take_along_axis(a, nearest[..., None], 2)[..., 0]
        return ReferenceFrame(((byte + k * k // 2) // (k * k)).astype(np.uint8), col,
                              pick(dep), np.where(np.isfinite(pick(dep)), pick(ids), -1))
    shading, cull, ambient = opts.shading, opts.cull, opts.ambient
    attenuation, texture_filter = opts.attenuation, opts.texture_filter
    fp = resolve_view(scene, camera, opts.projection, opts.near, opts.far)
    cam = fp.camera
    w2c = fp.world_from_camera
    rot, cam_pos = w2c[:3, :3], w2c[:3, 3]
    aspect = width / height

    def rays(px, py):
        """World-space ray origins and directions through image points (px, py) (pixels)."""
        gx = (px / width) * 2 - 1
        gy = 1 - (py / height) * 2
        n = len(px)
        if fp.projection == "perspective":
            th = np.tan(fp.height_angle / 2)
            d_cam = np.column_stack([gx * th * aspect, gy * th, -np.ones(n)])
            o = np.broadcast_to(cam_pos, (n, 3))
        else:
            vh = fp.view_height
            o = np.column_stack([gx * vh / 2 * aspect, gy * vh / 2, np.zeros(n)]) @ rot.T + cam_pos
            d_cam = np.tile([0.0, 0.0, -1.0], (n, 1))
        return o, d_cam @ rot.T     # |d_cam.z| = 1: the ray parameter is the view depth

    py_c, px_c = np.mgrid[0:height, 0:width]
    px_c = px_c.reshape(-1) + 0.5
    py_c = py_c.reshape(-1) + 0.5
    n_px = width * height
    origins, dirs = rays(px_c, py_c)

    tri = scene.triangles
    p0, p1, p2 = (scene.positions[tri[:, k]] for k in range(3))
    e1, e2 = p1 - p0, p2 - p0
    fn = np.cross(e1, e2)
    blend, cutout = alpha_classes(scene)

    def bary_at(pix, ids, dx, dy):
        """Barycentrics on triangles ``ids`` of the rays through the centres of pixels
        ``pix`` offset by (dx, dy) pixels."""
        o, d = rays(px_c[pix] + dx, py_c[pix] + dy)
        a, e1_, e2_ = p0[ids], e1[ids], e2[ids]
        pv = np.cross(d, e2_)
        inv = 1.0 / (e1_ * pv).sum(1)
        tv = o - a
        u_ = (tv * pv).sum(1) * inv
        v_ = (d * np.cross(tv, e1_)).sum(1) * inv
        return np.column_stack([1 - u_ - v_, u_, v_])

    def texels_at(pix, ids, bary):
        """(k, 4) texels (1 where untextured) of triangles ``ids`` at barycentrics ``bary``
        (k, 3), hit by the rays of pixels ``pix``."""
        out = np.ones((len(ids), 4))
        tex_ids = scene.triangle_texture[ids]
        for k in np.unique(tex_ids[tex_ids >= 0]):
            sel = tex_ids == k
            uvs = scene.uv[tri[ids[sel]]]
            st = (bary[sel][:, :, None] * uvs).sum(axis=1)
            st_dx = st_dy = None
            if texture_filter == "mipmap":          # central differences of exact rays
                h_, ps, ts = 1e-3, pix[sel], ids[sel]
                st_dx = ((bary_at(ps, ts, h_, 0) - bary_at(ps, ts, -h_, 0))[:, :, None]
                         * uvs).sum(1) / (2 * h_)
                st_dy = ((bary_at(ps, ts, 0, h_) - bary_at(ps, ts, 0, -h_))[:, :, None]
                         * uvs).sum(1) / (2 * h_)
            out[sel] = sample_texture(scene.textures[k], st, texture_filter, st_dx, st_dy)
        return out

    best_t = np.full(n_px, np.inf)
    best_id = np.full(n_px, -1, np.int64)
    best_u = np.zeros(n_px)
    best_v = np.zeros(n_px)
    layers = []           # transparent hits per block: (pixel, triangle, t, u, v)
    n_t = len(tri)
    if n_t:
        cull_tri = (np.ones(n_t, bool) if cull == "back" else
                    scene.triangle_cull if cull == "auto" else np.zeros(n_t, bool))
        # the LOD levels this view draws: the renderer's policy (clraster.scene.lod)
        drawn = ~hidden_primitives(scene.triangle_branch, scene.lods,
                                   select_levels(scene.lods, cam_pos))
        step = max(1, _BLOCK // n_t)
        for a in range(0, n_px, step):
            o, d = origins[a:a + step], dirs[a:a + step]
            pv = np.cross(d[:, None, :], e2[None])                  # (P, T, 3)
            det = (e1[None] * pv).sum(-1)
            ok_det = det != 0
            inv = np.where(ok_det, 1.0 / np.where(ok_det, det, 1.0), 0.0)
            tv = o[:, None, :] - p0[None]
            u = (tv * pv).sum(-1) * inv
            qv = np.cross(tv, e1[None])
            v = (d[:, None, :] * qv).sum(-1) * inv
            t = (e2[None] * qv).sum(-1) * inv
            if fp.projection == "perspective":
                n_dot_e = (fn[None] * (o[:, None, :] - p0[None])).sum(-1)
            else:
                n_dot_e = -(fn[None] * d[:, None, :]).sum(-1)
            hit = ok_det & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= fp.near) & (t <= fp.far)
            hit &= ~((n_dot_e < 0) & cull_tri[None])
            hit &= drawn[None]
            if blend.any():                 # transparent: kept aside, not visible surfaces
                bp, bt = np.nonzero(hit & blend[None])
                layers.append((bp + a, bt, t[bp, bt], u[bp, bt], v[bp, bt]))
                hit &= ~blend[None]
            if cutout.any():                # cut-outs: hit only where the texel is opaque
                cp, ct = np.nonzero(hit & cutout[None])
                uc, vc = u[cp, ct], v[cp, ct]
                alpha = texels_at(cp + a, ct, np.column_stack([1 - uc - vc, uc, vc]))[:, 3]
                clear = alpha < ALPHA_TEST_THRESHOLD
                hit[cp[clear], ct[clear]] = False
            tt = np.where(hit, t, np.inf)
            idx = np.argmin(tt, axis=1)                              # first of equal depths
            rows = np.arange(len(o))
            tmin = tt[rows, idx]
            got = np.isfinite(tmin)
            sl = slice(a, a + len(o))
            best_t[sl] = tmin
            best_id[sl] = np.where(got, idx, -1)
            best_u[sl] = u[rows, idx]
            best_v[sl] = v[rows, idx]

    lights, light_ids = view_lights(scene, fp, opts.headlight)
    mats = scene.materials
    diffuse = np.array([m.diffuse for m in mats], float)
    transparency = np.array([material_transparency(m) for m in mats], float)

    def mat_arrays(mat_ids):
        return {"ambient": np.array([mats[i].ambient for i in mat_ids], float).reshape(-1, 3),
                "diffuse": np.array([mats[i].diffuse for i in mat_ids], float).reshape(-1, 3),
                "specular": np.array([mats[i].specular for i in mat_ids], float).reshape(-1, 3),
                "emissive": np.array([mats[i].emissive for i in mat_ids], float).reshape(-1, 3),
                "exponent": np.array([mats[i].exponent for i in mat_ids], float)}

    def shade_hits(pix, ids, t_hit, u, v):
        """(colour (k, 3) in [0, 1], opacity (k,)) of triangles ``ids`` where the rays of
        pixels ``pix`` hit them, at ray parameters ``t_hit`` and barycentrics (u, v)."""
        t_ = tri[ids]
        bary = np.column_stack([1 - u - v, u, v])
        p = origins[pix] + dirs[pix] * t_hit[:, None]
        eye = (_unit(cam_pos - p) if fp.projection == "perspective" else -dirs[pix])
        f_n = fn[ids]
        pp0 = p0[ids]
        n_dot_e = ((f_n * (cam_pos - pp0)).sum(1) if fp.projection == "perspective"
                   else -(f_n * dirs[pix]).sum(1))
        back = n_dot_e < 0
        sign = np.where(back, -1.0, 1.0)[:, None]
        if scene.triangle_lights is not None and light_ids != [None]:
            masks = scene.triangle_lights[ids].astype(np.uint64)
            reach = np.stack([((masks >> np.uint64(i)) & np.uint64(1)).astype(bool) if i < 32
                              else np.ones(len(ids), bool) for i in light_ids], axis=1) \
                if light_ids else None
        else:
            reach = None
        vert_kd = diffuse[scene.vertex_material[t_]]            # (k, 3 corners, 3)
        if shading == "flat":
            cen = (p0[ids] + p1[ids] + scene.positions[t_[:, 2]]) / 3
            e_c = (_unit(cam_pos - cen) if fp.projection == "perspective" else eye)
            ma = mat_arrays(scene.triangle_material[ids])
            if scene.per_vertex_material:
                ma["diffuse"] = vert_kd.mean(axis=1)
            c = shade_world(cen, _unit(f_n) * sign, e_c, ma, lights, ambient, attenuation, reach)
        elif shading == "gouraud":
            c = np.zeros((len(ids), 3))
            vn = _unit(scene.normals)
            for k in range(3):
                vk = t_[:, k]
                pk = scene.positions[vk]
                e_k = (_unit(cam_pos - pk) if fp.projection == "perspective" else eye)
                ck = shade_world(pk, vn[vk] * sign, e_k, mat_arrays(scene.vertex_material[vk]),
                                 lights, ambient, attenuation, reach)
                c += bary[:, k:k + 1] * ck
            c = np.clip(c, 0, 1)
        else:
            vn = _unit(scene.normals)
            n = _unit(sum(bary[:, k:k + 1] * vn[t_[:, k]] for k in range(3))) * sign
            ma = mat_arrays(scene.triangle_material[ids])
            if scene.per_vertex_material:
                ma["diffuse"] = (bary[:, :, None] * vert_kd).sum(axis=1)
            c = shade_world(p, n, eye, ma, lights, ambient, attenuation, reach)
        # transparency interpolates like the diffuse colour (per vertex materials)
        opacity = 1 - ((bary * transparency[scene.vertex_material[t_]]).sum(axis=1)
                       if scene.per_vertex_material else
                       transparency[scene.triangle_material[ids]])
        textured = scene.triangle_texture[ids] >= 0
        if textured.any():
            texel = texels_at(pix[textured], ids[textured], bary[textured])
            intensity = np.array([scene.textures[k].components <= 2
                                  for k in scene.triangle_texture[ids][textured]], bool)
            c[textured] *= np.where(intensity[:, None], texel[:, :1], texel[:, :3])
            opacity[textured] *= texel[:, 3]
        return c, np.clip(opacity, 0.0, 1.0)

    color = np.zeros((n_px, 3))
    hit = best_id >= 0
    if hit.any():
        color[hit] = shade_hits(np.flatnonzero(hit), best_id[hit], best_t[hit], best_u[hit],
                                best_v[hit])[0]
    if scene.n_lines or scene.n_points:
        _draw_lines_points(scene, fp, opts, width, height, color, best_t, best_id, line_px)
    if layers:
        f_pix, f_tri, f_t, f_u, f_v = (np.concatenate(c) for c in zip(*layers))
        front = f_t < best_t[f_pix]         # strictly nearer than the opaque surface
        # per pixel, nearest first, equal depths in triangle (submission) order
        order = np.lexsort((f_tri, f_t, f_pix))
        order = order[front[order]]
        f_pix, f_tri, f_t, f_u, f_v = (x[order] for x in (f_pix, f_tri, f_t, f_u, f_v))
        # a ray through an edge or corner that triangles share hits each of them at one
        # point: it counts once (the first triangle), as the rasterizer covers such a pixel
        # once, so a mesh does not blend twice along its edges
        on_edge = np.minimum(np.minimum(f_u, f_v), 1 - f_u - f_v) <= _EDGE_EPS
        same = ((f_pix[1:] == f_pix[:-1]) & (np.abs(f_t[1:] - f_t[:-1]) <= _EDGE_EPS * f_t[1:])
                & on_edge[1:] & on_edge[:-1])
        keep = np.r_[True, ~same]
        f_pix, f_tri, f_t, f_u, f_v = (x[keep] for x in (f_pix, f_tri, f_t, f_u, f_v))
        if len(f_pix):
            c_f, a_f = shade_hits(f_pix, f_tri, f_t, f_u, f_v)
            # blended front to back: C = a c_front + (1 - a) C_behind, layer by layer
            starts = np.flatnonzero(np.r_[True, f_pix[1:] != f_pix[:-1]])
            rank = np.arange(len(f_pix)) - np.repeat(starts, np.diff(np.r_[starts,
                                                                          len(f_pix)]))
            acc = np.zeros((n_px, 3))
            transmit = np.ones(n_px)
            for r in range(int(rank.max()) + 1):
                sel = rank == r
                q = f_pix[sel]
                acc[q] += (transmit[q] * a_f[sel])[:, None] * c_f[sel]
                transmit[q] *= 1 - a_f[sel]
            color = np.clip(acc + transmit[:, None] * color, 0.0, 1.0)
    color = color.reshape(height, width, 3)
    return ReferenceFrame(np.floor(color * 255 + 0.5).astype(np.uint8), color,
                          best_t.reshape(height, width),
                          best_id.reshape(height, width).astype(np.int32))


def _screen(fp, width, height, p_world):
    """(x_px, y_px, view depth) of world points (k, 3), float64, by the view's projection."""
    w2c = fp.world_from_camera
    p_cam = (p_world - w2c[:3, 3]) @ w2c[:3, :3]
    depth = -p_cam[:, 2]
    aspect = width / height
    if fp.projection == "perspective":
        th = np.tan(fp.height_angle / 2)
        with np.errstate(divide="ignore", invalid="ignore"):
            gx, gy = p_cam[:, 0] / (depth * th * aspect), p_cam[:, 1] / (depth * th)
    else:
        vh = fp.view_height
        gx, gy = p_cam[:, 0] / (vh / 2 * aspect), p_cam[:, 1] / (vh / 2)
    return (gx + 1) / 2 * width, (1 - gy) / 2 * height, depth


def _diamond_side(x, y, x_major):
    """-1 / +1 when point (x, y) lies inside the diamond |x - cx| + |y - cy| < 1/2 of the
    pixel holding it with that pixel's centre below / above it along the major axis."""
    ax, ay = x - (np.floor(x) + 0.5), y - (np.floor(y) + 0.5)
    if abs(ax) + abs(ay) >= 0.5:
        return 0
    along = ax if x_major else ay
    return -1 if along > 0 else (1 if along < 0 else 0)


def _across(p, line_px):
    """(k, line_px) pixel indices whose centres lie in (p - line_px/2, p + line_px/2]."""
    first = np.floor(p - line_px / 2 - 0.5) + 1
    return first[:, None] + np.arange(line_px)[None, :]


def _line_point_fragments(scene, fp, width, height, line_px=1):
    """Every pixel a line or point covers by the coverage rule, ``line_px`` pixels wide, in
    drawing order: (pixel index, view depth, primitive id, vertex a, vertex b, t), the
    covered point being (1 - t) a + t b in world space."""
    frags = []
    near = fp.near
    n_t = scene.n_triangles
    for j, (a, b) in enumerate(scene.lines):
        pa, pb = scene.positions[a], scene.positions[b]
        _, _, (da, db) = _screen(fp, width, height, np.stack([pa, pb]))
        ta, tb = 0.0, 1.0                       # the part in front of the near plane
        if da < near and db < near:
            continue
        if da < near:
            ta = (near - da) / (db - da)
        elif db < near:
            tb = (near - da) / (db - da)
        ends = np.stack([pa + ta * (pb - pa), pa + tb * (pb - pa)])
        x, y, d = _screen(fp, width, height, ends)
        dx, dy = x[1] - x[0], y[1] - y[0]
        if dx == 0 and dy == 0:
            continue
        major, minor = (x, y) if abs(dx) >= abs(dy) else (y, x)
        k0, k1 = (0, 1) if major[1] > major[0] else (1, 0)
        lo, hi = major[k0], major[k1]
        # centres in [start, end) along the way it runs, the diamond-exit ends
        x_major = abs(dx) >= abs(dy)
        side_lo = _diamond_side(x[k0], y[k0], x_major)
        side_hi = _diamond_side(x[k1], y[k1], x_major)
        if k0 == 0:                              # runs from lo to hi: [lo, hi)
            first = np.ceil(lo - 0.5) - (side_lo < 0)
            last = np.ceil(hi - 0.5) - (side_hi < 0)
        else:                                    # from hi to lo: (lo, hi]
            first = np.floor(lo - 0.5) + 1 + (side_lo > 0)
            last = np.floor(hi - 0.5) + 1 + (side_hi > 0)
        centres = np.arange(first, last) + 0.5
        s = (centres - lo) / (hi - lo)                       # screen parameter from k0
        across = _across(minor[k0] + s * (minor[k1] - minor[k0]), line_px).reshape(-1)
        along = np.repeat(np.floor(centres), line_px)
        s = np.repeat(s, line_px)
        px, py = (along, across) if abs(dx) >= abs(dy) else (across, along)
        d0, d1 = d[k0], d[k1]
        if fp.projection == "perspective":       # 1/depth is affine on the screen
            t3 = s / d1 / ((1 - s) / d0 + s / d1)
        else:
            t3 = s
        depth = d0 + t3 * (d1 - d0)
        t_e = (ta, tb) if k0 == 0 else (tb, ta)
        t = t_e[0] + t3 * (t_e[1] - t_e[0])
        inside = (px >= 0) & (px < width) & (py >= 0) & (py < height)
        frags.append((py[inside] * width + px[inside], depth[inside],
                      np.full(inside.sum(), n_t + j), np.full(inside.sum(), a),
                      np.full(inside.sum(), b), t[inside]))
    if scene.n_points:
        v = scene.points
        x, y, d = _screen(fp, width, height, scene.positions[v])
        n = line_px * line_px                     # a block of line_px x line_px pixels
        px = np.repeat(_across(x, line_px), line_px, axis=1).reshape(-1)
        py = np.tile(_across(y, line_px), (1, line_px)).reshape(-1)
        v, d = np.repeat(v, n), np.repeat(d, n)
        inside = (d >= near) & (px >= 0) & (px < width) & (py >= 0) & (py < height)
        ids = n_t + scene.n_lines + np.repeat(np.arange(scene.n_points), n)
        frags.append(((py * width + px)[inside], d[inside], ids[inside], v[inside],
                      v[inside], np.zeros(inside.sum())))
    if not frags:
        return None
    return [np.concatenate([f[k] for f in frags]) for k in range(6)]


def _draw_lines_points(scene, fp, opts, width, height, color, best_t, best_id, line_px=1):
    """Lines and points drawn over the triangles' frame (in place): a pixel takes the first
    fragment of least depth, when it is nearer than the triangle there (triangles are
    drawn first: they win ties) and within [near, far]."""
    frags = _line_point_fragments(scene, fp, width, height, line_px)
    if frags is None:
        return
    pix, depth, prim, va, vb, t = frags
    pix = pix.astype(np.int64)
    # the LOD levels this view draws, as for the triangles
    drawn = ~hidden_primitives(np.concatenate([scene.line_branch, scene.point_branch]),
                               scene.lods, select_levels(scene.lods, fp.world_from_camera[:3, 3]))
    ok = (depth >= fp.near) & (depth <= fp.far) & drawn[prim - scene.n_triangles]
    order = np.arange(len(pix))
    sel = np.lexsort((order, depth, pix))
    sel = sel[ok[sel]]
    first = np.r_[True, pix[sel][1:] != pix[sel][:-1]]
    sel = sel[first]
    sel = sel[depth[sel] < best_t[pix[sel]]]
    if len(sel) == 0:
        return
    pix, depth, prim, va, vb, t = (a[sel] for a in (pix, depth, prim, va, vb, t))
    n_t, n_l = scene.n_triangles, scene.n_lines
    is_line = prim < n_t + n_l
    mat = np.where(is_line, scene.line_material[np.minimum(prim - n_t, max(n_l - 1, 0))]
                   if n_l else 0,
                   scene.point_material[np.maximum(prim - n_t - n_l, 0)]
                   if scene.n_points else 0)
    lit = np.where(is_line, scene.line_lit[np.minimum(prim - n_t, max(n_l - 1, 0))]
                   if n_l else False,
                   scene.point_lit[np.maximum(prim - n_t - n_l, 0)]
                   if scene.n_points else False)
    mats = scene.materials
    diffuse = np.array([m.diffuse for m in mats], float)
    wa, wb = (1 - t)[:, None], t[:, None]
    if opts.shading == "flat":           # one colour per primitive: at its midpoint
        wa = wb = np.full((len(t), 1), 0.5)
    if scene.per_vertex_material:
        kd = wa * diffuse[scene.vertex_material[va]] + wb * diffuse[scene.vertex_material[vb]]
    else:
        kd = diffuse[mat]
    c = np.clip(kd, 0, 1)
    if lit.any():
        c[lit] = _lit_line_colors(scene, fp, opts, prim[lit], mat[lit], va[lit], vb[lit],
                                  t[lit], kd[lit])
    color[pix] = c
    best_t[pix] = depth
    best_id[pix] = prim


def _lit_line_colors(scene, fp, opts, prim, mat, va, vb, t, kd):
    """Colours of the covered points of lit lines and points (with normals), by the
    shading model: flat at the midpoint, Gouraud between the lit ends, Phong at the point."""
    mats = scene.materials
    cam_pos = fp.world_from_camera[:3, 3]
    lights, light_ids = view_lights(scene, fp, opts.headlight)
    masks = np.concatenate([
        np.full(scene.n_triangles, 0xFFFFFFFF, np.uint64) if scene.triangle_lights is None
        else scene.triangle_lights.astype(np.uint64),
        np.full(scene.n_lines, 0xFFFFFFFF, np.uint64) if scene.line_lights is None
        else scene.line_lights.astype(np.uint64),
        np.full(scene.n_points, 0xFFFFFFFF, np.uint64) if scene.point_lights is None
        else scene.point_lights.astype(np.uint64)])[prim]
    reach = (np.stack([((masks >> np.uint64(i)) & np.uint64(1)).astype(bool) if i is not None
                       and i < 32 else np.ones(len(prim), bool) for i in light_ids], axis=1)
             if light_ids else None)
    diffuse = np.array([m.diffuse for m in mats], float)

    def material(ids, kd_):
        return {"ambient": np.array([mats[i].ambient for i in ids], float).reshape(-1, 3),
                "diffuse": kd_,
                "specular": np.array([mats[i].specular for i in ids], float).reshape(-1, 3),
                "emissive": np.array([mats[i].emissive for i in ids], float).reshape(-1, 3),
                "exponent": np.array([mats[i].exponent for i in ids], float)}

    def eye(p):
        if fp.projection == "perspective":
            return _unit(cam_pos - p)
        return np.broadcast_to(fp.world_from_camera[:3, 2], p.shape)
    vn = _unit(scene.normals)
    pos = scene.positions
    shade = lambda p, n, ids, kd_: shade_world(p, n, eye(p), material(ids, kd_), lights,
                                               opts.ambient, opts.attenuation, reach)
    if opts.shading == "flat":
        p = (pos[va] + pos[vb]) / 2       # kd: already the mean of the ends' (flat)
        return shade(p, _unit(vn[va] + vn[vb]), mat, kd)
    wa, wb = (1 - t)[:, None], t[:, None]
    if opts.shading == "gouraud":
        ca = shade(pos[va], vn[va], scene.vertex_material[va], diffuse[scene.vertex_material[va]])
        cb = shade(pos[vb], vn[vb], scene.vertex_material[vb], diffuse[scene.vertex_material[vb]])
        return np.clip(wa * ca + wb * cb, 0, 1)
    return shade(wa * pos[va] + wb * pos[vb], _unit(wa * vn[va] + wb * vn[vb]), mat, kd)
