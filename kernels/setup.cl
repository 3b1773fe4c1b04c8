/* Triangle setup stage: cull, clip, snap, canonicalise.  One work-item per input triangle
   (lines and points, after the triangles, take setup_segment: see there).

     setup_count   how many rasterizable triangles each input triangle yields, 0..MAX_SUBTRIS
     (host scan)   exclusive prefix sum of the counts = output offsets, in submission order
     setup_emit    writes those TriSetup records at their offsets

   Both passes call setup_triangle(), so they agree exactly.  Per triangle:
     1. view-volume culling: all three vertices outside one plane of the view volume -> none;
     2. back faces by the course text's n.e test (eq. 9) in camera space; culled where the
        variant's CULL mode says so, else flagged and later lit with the flipped normal;
     3. clipping in homogeneous space, only for triangles that cross the near plane (w = z,
        so nothing ever divides by w <= 0) or the guard band (keeps the fixed-point range of
        clraster/layout.py); Sutherland-Hodgman, at most MAX_CLIP_VERTS vertices;
     4. each fan triangle of the result is snapped to the subpixel grid, wound counter-
        clockwise on screen, dropped if its area is zero or its box holds no pixel centre,
        and gets its edge functions with the top-left fill rule folded into C, and its
        interpolation planes for l_i/w (perspective-correct barycentrics of the *source*
        triangle) and the depth key z/w, which are affine in screen space.
   Plane and area arithmetic is in double where the device has it (SETUP_FP64).
   SSAA_FACTOR (supersampling per axis) sets the width of lines and points.                */
#include "lighting.h"
#include "fixed_point.h"

#if SETUP_FP64
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double real;
#else
typedef float real;
#endif

typedef struct {
    float4 clip;    /* homogeneous clip-space position */
    float4 bary;    /* barycentric coordinates with respect to the source triangle (.w unused) */
} ClipVertex;

/* signed distance to clip plane k (>= 0 inside): near, then the guard band x+, x-, y+, y- */
inline float clip_plane_distance(int k, float4 c, float guard_x, float guard_y)
{
    switch (k) {
    case 0: return c.w - c.z;
    case 1: return guard_x * c.w - c.x;
    case 2: return guard_x * c.w + c.x;
    case 3: return guard_y * c.w - c.y;
    default: return guard_y * c.w + c.y;
    }
}

/* view-volume outcode: bit k set when outside plane k (x, y in [-w, w], near, far) */
inline int view_outcode(float4 c, float far_key)
{
    int code = 0;
    code |= (c.x < -c.w) << 0;
    code |= (c.x > c.w) << 1;
    code |= (c.y < -c.w) << 2;
    code |= (c.y > c.w) << 3;
    code |= (c.w - c.z < 0.0f) << 4;            /* in front of the near plane */
    code |= (c.z - far_key * c.w < 0.0f) << 5;  /* behind the far plane */
    return code;
}

/* clip space -> subpixel grid; image row 0 at the top (y flips) */
inline int2 snap_to_subpixel(float4 c, float width_px, float height_px)
{
    float x_ndc = c.x / c.w;
    float y_ndc = c.y / c.w;
    float x_px = x_ndc * (0.5f * width_px) + 0.5f * width_px;
    float y_px = -y_ndc * (0.5f * height_px) + 0.5f * height_px;
    return (int2)(convert_int_rte(x_px * (float)SUBPIXEL_SCALE),
                  convert_int_rte(y_px * (float)SUBPIXEL_SCALE));
}

inline long floor_div_subpx(long v) { return v >> SUBPIXEL_BITS; }   /* arithmetic shift */

/* The depth key of a vertex in the variant's DEPTH_FORMAT (larger is nearer, see raster.cl).
   Every format but view_z is affine in screen space; view_z (the course text's naive Z-buffer) is
   view distance interpolated as if it were. */
inline real depth_key_at_vertex(float4 c, __constant const FrameUniforms* u)
{
    real near = (real)u->depth.x, far = (real)u->depth.y;
#if PROJECTION == PROJECTION_PERSPECTIVE
    real dist = (real)c.w;
#else
    real dist = near + ((real)1.0 - (real)c.z) * (far - near);
#endif
#if DEPTH_FORMAT == DEPTH_FORMAT_REVERSED
    return (real)c.z / (real)c.w;                      /* near / w (perspective) */
#elif DEPTH_FORMAT == DEPTH_FORMAT_VIEW_Z
    return (real)1.0 - dist / far;
#else            /* 2 - z01, z01 the standard [0,1] depth: keeps z01's absolute precision */
#if PROJECTION == PROJECTION_PERSPECTIVE
    return (real)2.0 - far * (dist - near) / (dist * (far - near));
#else
    return (real)2.0 - (dist - near) / (far - near);
#endif
#endif
}

/* Setup of fan triangle (a, b, c) of a clipped polygon.  Returns 1 if it is rasterizable
   (and writes it to *out when out is not NULL), 0 if it is dropped. */
inline int setup_subtriangle(ClipVertex a, ClipVertex b, ClipVertex c, int src_tri, int flags,
                             float4 flat_color, __constant const FrameUniforms* u,
                             __global TriSetup* out)
{
    float width_px = u->viewport.x, height_px = u->viewport.y;
    ClipVertex v[3] = {a, b, c};
    int2 s[3];
    for (int k = 0; k < 3; ++k) s[k] = snap_to_subpixel(v[k].clip, width_px, height_px);
    long area2 = (long)(s[1].x - s[0].x) * (long)(s[2].y - s[0].y)
               - (long)(s[2].x - s[0].x) * (long)(s[1].y - s[0].y);
    if (area2 == 0) return 0;
    if (area2 < 0) {   /* canonical winding: swap vertices 1 and 2 */
        ClipVertex tv = v[1]; v[1] = v[2]; v[2] = tv;
        int2 ts = s[1]; s[1] = s[2]; s[2] = ts;
        area2 = -area2;
    }
    int min_x = min(s[0].x, min(s[1].x, s[2].x)), max_x = max(s[0].x, max(s[1].x, s[2].x));
    int min_y = min(s[0].y, min(s[1].y, s[2].y)), max_y = max(s[0].y, max(s[1].y, s[2].y));
    /* pixel px is a candidate when its centre px*S + S/2 lies in [min, max] */
    int x0 = (int)(-floor_div_subpx(SUBPIXEL_HALF - (long)min_x));
    int x1 = (int)floor_div_subpx((long)max_x - SUBPIXEL_HALF);
    int y0 = (int)(-floor_div_subpx(SUBPIXEL_HALF - (long)min_y));
    int y1 = (int)floor_div_subpx((long)max_y - SUBPIXEL_HALF);
    x0 = max(x0, 0); y0 = max(y0, 0);
    x1 = min(x1, (int)width_px - 1); y1 = min(y1, (int)height_px - 1);
    if (x0 > x1 || y0 > y1) return 0;
    if (out == 0) return 1;

    TriSetup t;
    t.src_tri = src_tri;
    t.flags = flags;
    long edge_c[3];
    for (int k = 0; k < 3; ++k) {
        int2 p = s[k], q = s[(k + 1) % 3];
        int ea = p.y - q.y, eb = q.x - p.x;
        long ec = -((long)ea * p.x + (long)eb * p.y);
        /* top-left rule: pixels on a top or left edge are inside, on others outside */
        bool top_left = ea > 0 || (ea == 0 && eb > 0);
        t.edge_a[k] = ea;
        t.edge_b[k] = eb;
        edge_c[k] = top_left ? ec : ec - 1;
    }
    t.edge_c = (long4)(edge_c[0], edge_c[1], edge_c[2], 0);
    t.bbox_px = (int4)(x0, y0, x1, y1);

    /* planes through the three snapped vertices of f = (l0/w, l1/w, l2/w, z/w) */
    real inv_scale = (real)1.0 / (real)SUBPIXEL_SCALE;
    real px[3], py[3];
    real f[3][4];
    for (int k = 0; k < 3; ++k) {
        px[k] = (real)s[k].x * inv_scale;
        py[k] = (real)s[k].y * inv_scale;
        real inv_w = (real)1.0 / (real)v[k].clip.w;
#if INTERPOLATION == INTERPOLATION_PERSPECTIVE      /* l_i / w: affine in screen space, so l_i comes out exact */
        f[k][0] = (real)v[k].bary.x * inv_w;
        f[k][1] = (real)v[k].bary.y * inv_w;
        f[k][2] = (real)v[k].bary.z * inv_w;
#else                       /* l_i itself, interpolated affinely: wrong under perspective */
        f[k][0] = (real)v[k].bary.x;
        f[k][1] = (real)v[k].bary.y;
        f[k][2] = (real)v[k].bary.z;
#endif
        f[k][3] = depth_key_at_vertex(v[k].clip, u);
    }
    real area = (real)area2 * inv_scale * inv_scale;
    real ux = px[1] - px[0], uy = py[1] - py[0], vx = px[2] - px[0], vy = py[2] - py[0];
    float g_dx[4], g_dy[4], g_c[4];
    for (int j = 0; j < 4; ++j) {
        real d1 = f[1][j] - f[0][j], d2 = f[2][j] - f[0][j];
        g_dx[j] = (float)((d1 * vy - d2 * uy) / area);
        g_dy[j] = (float)((d2 * ux - d1 * vx) / area);
        g_c[j] = (float)f[0][j];
    }
    t.plane_dx = (float4)(g_dx[0], g_dx[1], g_dx[2], g_dx[3]);
    t.plane_dy = (float4)(g_dy[0], g_dy[1], g_dy[2], g_dy[3]);
    t.plane_c = (float4)(g_c[0], g_c[1], g_c[2], g_c[3]);
    t.ref_px = (float4)((float)px[0], (float)py[0], 0.0f, 0.0f);
    t.flat_color = flat_color;
    *out = t;
    return 1;
}

inline int setup_triangle(int i, __global const TriIn* tris, __global const uchar* tri_flags,
                          __global const VertexOut* verts, __global const int* vert_material,
                          __global const Material* materials,
                          __constant const FrameUniforms* u, __constant const Light* lights,
                          __global TriSetup* out)
{
    if (tri_flags[i] & TRI_FLAG_HIDDEN) return 0;      /* an LOD level this view does not draw */
    TriIn tri = tris[i];
    VertexOut v0 = verts[tri.v[0]], v1 = verts[tri.v[1]], v2 = verts[tri.v[2]];
    float far_key = u->depth.z;

    /* 1. view-volume culling */
    if (view_outcode(v0.clip_pos, far_key) & view_outcode(v1.clip_pos, far_key)
        & view_outcode(v2.clip_pos, far_key))
        return 0;

    /* 2. back faces: n.e >= 0 is front (eq. 9), n = (p1 - p0) x (p2 - p0), CCW is front */
    float3 p0 = v0.view_pos.xyz, p1 = v1.view_pos.xyz, p2 = v2.view_pos.xyz;
    float3 n = cross(p1 - p0, p2 - p0);
#if PROJECTION == PROJECTION_PERSPECTIVE
    float n_dot_e = dot(n, -p0);
#else
    float n_dot_e = n.z;
#endif
    bool back = n_dot_e < 0.0f;
#if CULL == CULL_BACK
    if (back) return 0;
#elif CULL == CULL_AUTO
    if (back && (tri_flags[i] & TRI_FLAG_CULL_BACK)) return 0;
#endif
    int flags = back ? SETUP_FLAG_BACKFACING : 0;
    flags |= tri_flags[i] & TRI_FLAG_CLASSES;   /* blend / alpha test, for raster and shade */

    float4 flat_color = (float4)(0.0f);
#if SHADING == SHADING_FLAT
    if (out != 0) {   /* lit once, at the centroid, with the face normal (towards the viewer) */
        float3 face_n = safe_normalize(back ? -n : n);
        float3 centroid = (p0 + p1 + p2) * (1.0f / 3.0f);
        Material mat = materials[tri.material];
#if VERTEX_MATERIALS   /* the diffuse colour at the centroid: the mean of the vertices' */
        float3 kd = (materials[vert_material[tri.v[0]]].diffuse.xyz
                     + materials[vert_material[tri.v[1]]].diffuse.xyz
                     + materials[vert_material[tri.v[2]]].diffuse.xyz) * (1.0f / 3.0f);
#else
        float3 kd = mat.diffuse.xyz;
#endif
        flat_color = (float4)(shade_point(centroid, face_n, kd, mat, lights, u->depth.w,
                                          tri.light_mask), 1.0f);
    }
#endif

    /* 3. clip only what crosses the near plane or the guard band */
    float guard_x = u->viewport.z, guard_y = u->viewport.w;
    ClipVertex poly[2][MAX_CLIP_VERTS];
    poly[0][0].clip = v0.clip_pos; poly[0][0].bary = (float4)(1.0f, 0.0f, 0.0f, 0.0f);
    poly[0][1].clip = v1.clip_pos; poly[0][1].bary = (float4)(0.0f, 1.0f, 0.0f, 0.0f);
    poly[0][2].clip = v2.clip_pos; poly[0][2].bary = (float4)(0.0f, 0.0f, 1.0f, 0.0f);
    int n_poly = 3, cur = 0;
    for (int k = 0; k < 5; ++k) {
        float d[3];
        bool any_out = false;
        for (int j = 0; j < 3; ++j) {
            d[j] = clip_plane_distance(k, poly[0][j].clip, guard_x, guard_y);
            any_out |= d[j] < 0.0f;
        }
        if (any_out) break;
        if (k == 4) {   /* wholly inside: the common case, no clipping */
            return setup_subtriangle(poly[0][0], poly[0][1], poly[0][2], i, flags, flat_color,
                                     u, out);
        }
    }
    for (int k = 0; k < 5 && n_poly >= 3; ++k) {
        int nxt = 1 - cur, n_out = 0;
        for (int j = 0; j < n_poly; ++j) {
            ClipVertex a = poly[cur][j], b = poly[cur][(j + 1) % n_poly];
            float da = clip_plane_distance(k, a.clip, guard_x, guard_y);
            float db = clip_plane_distance(k, b.clip, guard_x, guard_y);
            if (da >= 0.0f) poly[nxt][n_out++] = a;
            if ((da >= 0.0f) != (db >= 0.0f)) {
                float t = da / (da - db);
                ClipVertex m;
                m.clip = a.clip + t * (b.clip - a.clip);
                m.bary = a.bary + t * (b.bary - a.bary);
                if (k == 0) m.clip.z = m.clip.w;   /* exactly on the near plane */
                poly[nxt][n_out++] = m;
            }
        }
        n_poly = n_out;
        cur = nxt;
    }
    /* 4. the clipped polygon as a fan */
    int count = 0;
    for (int j = 1; j + 1 < n_poly; ++j)
        count += setup_subtriangle(poly[cur][0], poly[cur][j], poly[cur][j + 1], i, flags,
                                   flat_color, u, out ? out + count : out);
    return count;
}

/* Where snapped point p lies in the diamond |x - cx| + |y - cy| < 1/2 of the pixel holding
   it, along the major axis (x or y): -1 inside, the centre below p; +1 inside, the centre
   above p; 0 outside it or on the centre (the diamond-exit ends of the coverage rule,
   clraster/layout.py) */
inline int diamond_side(int2 p, bool x_major)
{
    long cx = (floor_div_subpx((long)p.x) << SUBPIXEL_BITS) + SUBPIXEL_HALF;
    long cy = (floor_div_subpx((long)p.y) << SUBPIXEL_BITS) + SUBPIXEL_HALF;
    long ax = (long)p.x - cx, ay = (long)p.y - cy;
    if ((ax < 0 ? -ax : ax) + (ay < 0 ? -ay : ay) >= SUBPIXEL_HALF) return 0;
    long along = x_major ? ax : ay;
    return along > 0 ? -1 : (along < 0 ? 1 : 0);
}

/* The columns (rows) [*c0, *c1] a segment with ends s_lo, s_hi ordered along its major axis
   covers: those whose centres lie in [lo, hi) when it runs from lo to hi, in (lo, hi]
   when it runs from hi to lo (flipped); then, diamond exit, a start inside the diamond of
   a pixel whose centre lies behind it adds that pixel's column (the segment leaves the
   diamond), an end inside the diamond of a pixel whose centre it has passed drops that
   column (the segment stops inside). */
inline void major_span(int2 s_lo, int2 s_hi, bool x_major, bool flipped, int* c0, int* c1)
{
    long lo = x_major ? s_lo.x : s_lo.y, hi = x_major ? s_hi.x : s_hi.y;
    long H = SUBPIXEL_HALF;
    int side_lo = diamond_side(s_lo, x_major), side_hi = diamond_side(s_hi, x_major);
    if (!flipped) {             /* start lo (closed), end hi (open) */
        *c0 = (int)(-floor_div_subpx(H - lo)) - (side_lo < 0);
        *c1 = (int)floor_div_subpx(hi - 1 - H) - (side_hi < 0);
    } else {                    /* start hi (closed), end lo (open) */
        *c0 = (int)floor_div_subpx(lo - H) + 1 + (side_lo > 0);
        *c1 = (int)floor_div_subpx(hi - H) + (side_hi > 0);
    }
}

/* Setup of a line segment or a point (tri_flags TRI_FLAG_LINE / TRI_FLAG_POINT, TriIn.v =
   (a, b, b) or (a, a, a)): 0 or 1 record, by the coverage rule of clraster/layout.py.
     1. view-volume culling as for triangles; no facing, so nothing is culled as a back;
     2. a segment is clipped to the near plane and the guard band (parametrically: the
        same five planes); a point must lie inside them all;
     3. the endpoints are snapped; the record's pixel box is the segment's span of pixel
        centres along its major axis, half-open from its start (v[0]) to its end (v[1]),
        with the diamond-exit ends (and the rows, or columns, it can reach across), and
        edges 0 and 1 bound the one pixel per column (row) on the segment;
        edge 2 is 0 (always inside), so bin.cl's overlap test and raster.cl's coverage
        need no case of their own;
     4. the planes of (l0/w, l1/w, l2/w, depth key) vary along the major axis only: each
        pixel takes the values of the segment's point at its column (row) centre; l2 = 0.
   A point's box is its pixel; its planes are constant.  Supersampled (SSAA_FACTOR F > 1),
   both are one output pixel wide: F rendered pixels across (a point F x F), the pixels whose
   centres lie in (p - F/2, p + F/2] of the segment's point p (F = 1: the rule above). */
inline int setup_segment(int i, __global const TriIn* tris, __global const uchar* tri_flags,
                         __global const VertexOut* verts, __global const int* vert_material,
                         __global const Material* materials,
                         __constant const FrameUniforms* u, __constant const Light* lights,
                         __global TriSetup* out)
{
    TriIn tri = tris[i];
    uchar kind = tri_flags[i];
    if (kind & TRI_FLAG_HIDDEN) return 0;              /* an LOD level this view does not draw */
    bool is_point = (kind & TRI_FLAG_POINT) != 0;
    VertexOut v0 = verts[tri.v[0]], v1 = verts[tri.v[1]];
    float far_key = u->depth.z;
    if (view_outcode(v0.clip_pos, far_key) & view_outcode(v1.clip_pos, far_key)) return 0;

    /* 2. clip [t0, t1] of c0 + t (c1 - c0) */
    float guard_x = u->viewport.z, guard_y = u->viewport.w;
    float4 c0 = v0.clip_pos, c1 = v1.clip_pos;
    float t0 = 0.0f, t1 = 1.0f;
    bool near0 = false, near1 = false;    /* endpoint moved onto the near plane */
    for (int k = 0; k < 5; ++k) {
        float d0 = clip_plane_distance(k, c0, guard_x, guard_y);
        float d1 = clip_plane_distance(k, c1, guard_x, guard_y);
        if (d0 < 0.0f && d1 < 0.0f) return 0;
        if (is_point) continue;             /* d0 == d1 for a point */
        if (d0 < 0.0f) {
            float t = d0 / (d0 - d1);
            if (t > t0) { t0 = t; near0 = k == 0; }
        } else if (d1 < 0.0f) {
            float t = d0 / (d0 - d1);
            if (t < t1) { t1 = t; near1 = k == 0; }
        }
    }
    if (t0 > t1) return 0;
    ClipVertex e[2];
    e[0].clip = t0 > 0.0f ? c0 + t0 * (c1 - c0) : c0;
    e[1].clip = t1 < 1.0f ? c0 + t1 * (c1 - c0) : c1;
    if (near0) e[0].clip.z = e[0].clip.w;  /* exactly on the near plane */
    if (near1) e[1].clip.z = e[1].clip.w;
    e[0].bary = (float4)(1.0f - t0, t0, 0.0f, 0.0f);
    e[1].bary = (float4)(1.0f - t1, t1, 0.0f, 0.0f);

    /* 3. snap; order the endpoints along the major axis */
    float width_px = u->viewport.x, height_px = u->viewport.y;
    int2 s0 = snap_to_subpixel(e[0].clip, width_px, height_px);
    int2 s1 = snap_to_subpixel(e[1].clip, width_px, height_px);
    int dx = s1.x - s0.x, dy = s1.y - s0.y;
    bool x_major = abs(dx) >= abs(dy);
    bool flipped = !is_point && (x_major ? dx : dy) < 0;     /* runs towards lower x (y) */
    if (flipped) {
        ClipVertex te = e[0]; e[0] = e[1]; e[1] = te;
        int2 ts = s0; s0 = s1; s1 = ts;
        dx = -dx; dy = -dy;
    }
    int x0, x1, y0, y1;
    long ea0 = 0, eb0 = 0, ec0 = 0, ea1 = 0, eb1 = 0, ec1 = 0;
    long H = SUBPIXEL_HALF;
    long W = SUBPIXEL_HALF * SSAA_FACTOR;     /* half the width, in subpixels */
    if (is_point) {
        x0 = (int)(-floor_div_subpx(W + H - 1 - (long)s0.x));
        x1 = (int)floor_div_subpx((long)s0.x + W - H);
        y0 = (int)(-floor_div_subpx(W + H - 1 - (long)s0.y));
        y1 = (int)floor_div_subpx((long)s0.y + W - H);
    } else if (dx == 0 && dy == 0) {
        return 0;
    } else if (x_major) {       /* columns of the span; row floor(y_line) */
        major_span(s0, s1, true, flipped, &x0, &x1);
        y0 = (int)floor_div_subpx((long)min(s0.y, s1.y) - W);
        y1 = (int)floor_div_subpx((long)max(s0.y, s1.y) + W);
        ea0 = dy; eb0 = -dx; ec0 = -(long)dy * s0.x + ((long)s0.y + W) * dx;
        ea1 = -dy; eb1 = dx; ec1 = (long)dy * s0.x + (W - (long)s0.y) * dx - 1;
    } else {                    /* rows of the span; column floor(x_line) */
        major_span(s0, s1, false, flipped, &y0, &y1);
        x0 = (int)floor_div_subpx((long)min(s0.x, s1.x) - W);
        x1 = (int)floor_div_subpx((long)max(s0.x, s1.x) + W);
        ea0 = -dy; eb0 = dx; ec0 = -(long)dx * s0.y + ((long)s0.x + W) * dy;
        ea1 = dy; eb1 = -dx; ec1 = (long)dx * s0.y + (W - (long)s0.x) * dy - 1;
    }
    x0 = max(x0, 0); y0 = max(y0, 0);
    x1 = min(x1, (int)width_px - 1); y1 = min(y1, (int)height_px - 1);
    if (x0 > x1 || y0 > y1) return 0;
    if (out == 0) return 1;

    TriSetup t;
    t.src_tri = i;
    t.flags = (kind & TRI_FLAG_UNLIT) ? SETUP_FLAG_UNLIT : 0;
    t.edge_a[0] = (int)ea0; t.edge_b[0] = (int)eb0;
    t.edge_a[1] = (int)ea1; t.edge_b[1] = (int)eb1;
    t.edge_a[2] = 0; t.edge_b[2] = 0;
    t.edge_c = (long4)(ec0, ec1, 0, 0);
    t.bbox_px = (int4)(x0, y0, x1, y1);

    /* 4. planes along the major axis, through the two snapped endpoints */
    real inv_scale = (real)1.0 / (real)SUBPIXEL_SCALE;
    real f[2][4];
    for (int k = 0; k < 2; ++k) {
#if INTERPOLATION == INTERPOLATION_PERSPECTIVE
        real inv_w = (real)1.0 / (real)e[k].clip.w;
#else
        real inv_w = (real)1.0;
#endif
        f[k][0] = (real)e[k].bary.x * inv_w;
        f[k][1] = (real)e[k].bary.y * inv_w;
        f[k][2] = (real)0.0;
        f[k][3] = depth_key_at_vertex(e[k].clip, u);
    }
    real run_px = is_point ? (real)1.0 : (real)(x_major ? dx : dy) * inv_scale;
    float g_d[4], g_c[4];
    for (int j = 0; j < 4; ++j) {
        g_d[j] = is_point ? 0.0f : (float)((f[1][j] - f[0][j]) / run_px);
        g_c[j] = (float)f[0][j];
    }
    float4 grad = (float4)(g_d[0], g_d[1], g_d[2], g_d[3]);
    t.plane_dx = x_major ? grad : (float4)(0.0f);
    t.plane_dy = x_major ? (float4)(0.0f) : grad;
    t.plane_c = (float4)(g_c[0], g_c[1], g_c[2], g_c[3]);
    t.ref_px = (float4)((float)((real)s0.x * inv_scale), (float)((real)s0.y * inv_scale),
                        0.0f, 0.0f);

    float4 flat_color = (float4)(0.0f);
#if SHADING == SHADING_FLAT     /* one colour: at the midpoint, the mean of the normals */
    Material mat = materials[tri.material];
#if VERTEX_MATERIALS
    float3 kd = (materials[vert_material[tri.v[0]]].diffuse.xyz
                 + materials[vert_material[tri.v[1]]].diffuse.xyz) * 0.5f;
#else
    float3 kd = mat.diffuse.xyz;
#endif
    if (kind & TRI_FLAG_UNLIT) {
        flat_color = (float4)(clamp01_3(kd), 1.0f);
    } else {
        float3 mid = (v0.view_pos.xyz + v1.view_pos.xyz) * 0.5f;
        float3 nrm = safe_normalize(v0.view_normal.xyz + v1.view_normal.xyz);
        flat_color = (float4)(shade_point(mid, nrm, kd, mat, lights, u->depth.w,
                                          tri.light_mask), 1.0f);
    }
#endif
    t.flat_color = flat_color;
    *out = t;
    return 1;
}

__kernel void setup_count(__global const TriIn* tris, __global const uchar* tri_flags,
                          const int n_tris, __global const VertexOut* verts,
                          __global const int* vert_material,
                          __global const Material* materials, __constant const FrameUniforms* u,
                          __constant const Light* lights,
                          __global uint* counts)                /* n_tris */
{
    int i = get_global_id(0);
    if (i >= n_tris) return;
    counts[i] = (tri_flags[i] & (TRI_FLAG_LINE | TRI_FLAG_POINT))
        ? setup_segment(i, tris, tri_flags, verts, vert_material, materials, u, lights, 0)
        : setup_triangle(i, tris, tri_flags, verts, vert_material, materials, u, lights, 0);
}

__kernel void setup_emit(__global const TriIn* tris, __global const uchar* tri_flags,
                         const int n_tris, __global const VertexOut* verts,
                         __global const int* vert_material,
                         __global const Material* materials, __constant const FrameUniforms* u,
                         __constant const Light* lights,
                         __global const uint* offsets,          /* n_tris + 1, scanned counts */
                         __global TriSetup* out)                /* offsets[n_tris] */
{
    int i = get_global_id(0);
    if (i >= n_tris) return;
    if (offsets[i + 1] == offsets[i]) return;
    if (tri_flags[i] & (TRI_FLAG_LINE | TRI_FLAG_POINT))
        setup_segment(i, tris, tri_flags, verts, vert_material, materials, u, lights,
                      out + offsets[i]);
    else
        setup_triangle(i, tris, tri_flags, verts, vert_material, materials, u, lights,
                       out + offsets[i]);
}
