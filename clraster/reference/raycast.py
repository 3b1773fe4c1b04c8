"""An independent float64 renderer: one ray per pixel centre, exact barycentrics.

It shares only conventions with the kernels: the view policy of :mod:`clraster.scene.view`
(camera, near/far defaults, light order), the options of :class:`clraster.RenderOptions` and
the lighting equations; it imports nothing of the device pipeline.  No fixed point, no
clipping, no interpolation planes.  Where it may legally differ
from the rasterizer: pixels whose centre lies on (or within float error of) a triangle edge —
the rasterizer decides those by the top-left rule on snapped vertices — and silhouettes moved
by the subpixel snap (at most 1/512 px per vertex)."""
from dataclasses import dataclass

import numpy as np

from ..errors import RenderOptionError
from ..options import RenderOptions
from ..scene.model import DirectionalLight, SpotLight
from ..scene.lod import hidden_primitives, select_levels
from ..scene.view import resolve_view, view_lights

_BLOCK = 1 << 22          # pixel x triangle pairs per vectorised block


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


def _render(scene, width, height, camera, opts):
    samples = opts.samples
    if samples != 1:
        k = {4: 2, 16: 4}[samples]
        big = _render(scene, width * k, height * k, camera, opts.with_(samples=1))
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
    best_t = np.full(n_px, np.inf)
    best_id = np.full(n_px, -1, np.int64)
    best_u = np.zeros(n_px)
    best_v = np.zeros(n_px)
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

    color = np.zeros((n_px, 3))
    hit = best_id >= 0
    if hit.any():
        ids = best_id[hit]
        t_ = tri[ids]
        u, v = best_u[hit], best_v[hit]
        bary = np.column_stack([1 - u - v, u, v])
        p = origins[hit] + dirs[hit] * best_t[hit][:, None]
        eye = (_unit(cam_pos - p) if fp.projection == "perspective"
               else np.broadcast_to(-dirs[hit][0], p.shape))
        f_n = fn[ids]
        pp0 = p0[ids]
        n_dot_e = ((f_n * (cam_pos - pp0)).sum(1) if fp.projection == "perspective"
                   else -(f_n * dirs[hit]).sum(1))
        back = n_dot_e < 0
        sign = np.where(back, -1.0, 1.0)[:, None]
        lights, light_ids = view_lights(scene, fp, opts.headlight)
        if scene.triangle_lights is not None and light_ids != [None]:
            masks = scene.triangle_lights[ids].astype(np.uint64)
            reach = np.stack([((masks >> np.uint64(i)) & np.uint64(1)).astype(bool) if i < 32
                              else np.ones(len(ids), bool) for i in light_ids], axis=1) \
                if light_ids else None
        else:
            reach = None
        mats = scene.materials
        diffuse = np.array([m.diffuse for m in mats], float)

        def mat_arrays(mat_ids):
            return {"ambient": np.array([mats[i].ambient for i in mat_ids], float).reshape(-1, 3),
                    "diffuse": np.array([mats[i].diffuse for i in mat_ids], float).reshape(-1, 3),
                    "specular": np.array([mats[i].specular for i in mat_ids], float).reshape(-1, 3),
                    "emissive": np.array([mats[i].emissive for i in mat_ids], float).reshape(-1, 3),
                    "exponent": np.array([mats[i].exponent for i in mat_ids], float)}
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
        tex_ids = scene.triangle_texture[ids]

        def bary_at(sel, dx, dy):
            """Barycentrics of the hit triangles for rays through offset image points."""
            o, d = rays(px_c[hit][sel] + dx, py_c[hit][sel] + dy)
            a, e1_, e2_ = p0[ids[sel]], (p1 - p0)[ids[sel]], (p2 - p0)[ids[sel]]
            pv = np.cross(d, e2_)
            inv = 1.0 / (e1_ * pv).sum(1)
            tv = o - a
            u_ = (tv * pv).sum(1) * inv
            v_ = (d * np.cross(tv, e1_)).sum(1) * inv
            return np.column_stack([1 - u_ - v_, u_, v_])
        for k in np.unique(tex_ids[tex_ids >= 0]):
            sel = tex_ids == k
            tex = scene.textures[k]
            uvs = scene.uv[t_[sel]]
            st = (bary[sel][:, :, None] * uvs).sum(axis=1)
            st_dx = st_dy = None
            if texture_filter == "mipmap":          # central differences of exact rays
                h_ = 1e-3
                st_dx = ((bary_at(sel, h_, 0) - bary_at(sel, -h_, 0))[:, :, None] * uvs).sum(1) / (2 * h_)
                st_dy = ((bary_at(sel, 0, h_) - bary_at(sel, 0, -h_))[:, :, None] * uvs).sum(1) / (2 * h_)
            texel = sample_texture(tex, st, texture_filter, st_dx, st_dy)
            c[sel] = c[sel] * (texel[:, :1] if tex.components <= 2 else texel[:, :3])
        color[hit] = c
    color = color.reshape(height, width, 3)
    return ReferenceFrame(np.floor(color * 255 + 0.5).astype(np.uint8), color,
                          best_t.reshape(height, width),
                          best_id.reshape(height, width).astype(np.int32))
