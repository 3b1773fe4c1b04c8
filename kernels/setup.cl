/* Triangle setup stage: cull, clip, snap, canonicalise, for every input primitive (lines
   and points, after the triangles, take setup_segment: see there).  Six launches:

     setup_classify    a work-item per batch of primitives, a branch-free loop on scalars
                       that LLVM vectorizes: FAST ones (no clipping: culled, dropped, or one
                       record) get their exact count, SLOW ones (crossing the near plane or
                       the guard band; lines and points) are marked in the class buffer
     setup_count_slow  a work-item per chunk of primitives: the SLOW ones' counts,
                       0..MAX_SUBTRIS, by the general path (setup_triangle, setup_segment)
     (host scan)       exclusive prefix sum of the counts = output offsets, in submission order
     setup_map         a batch loop, vectorized: each FAST record's source primitive
     setup_emit_slow   a work-item per chunk: the SLOW primitives' records
     setup_emit_fast   a batch loop over the records, vectorized: the FAST records

   LLVM 14 vectorizes a loop whose body holds no vector-typed value, no call, no struct
   copy and no branch around a store (common.h, lighting.h); PoCL's vectorizer across
   work-items refuses these kernels, so each work-item runs an explicit loop over a batch.
   The fast path (fast_triangle) and the general path (setup_triangle -> setup_subtriangle)
   share every formula through the scalar helpers below, in the same operation order, so a
   record has the same bits whichever path writes it (tests/test_setup_paths.py).
   Per triangle:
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
   SSAA_FACTOR (supersampling per axis) sets the width of lines and points.
   FAST_MATH (-cl-fast-relaxed-math) leaves setup's decisions alone: snapping (x/w, y/w) and
   n.e are evaluated precisely (float_control) in both paths, as without it, so the
   vectorized path cannot take a reciprocal estimate or reassociate where the scalar one
   does not.  (Builds before this rule let the compiler approximate x/w under FAST_MATH, so
   a FAST_MATH vertex may now snap one subpixel from where those builds put it.)          */
#include "lighting.h"
#include "fixed_point.h"

/* The batch loops ask LLVM to vectorize them (assume_safety: their iterations store apart,
   or to the spare record whose contents nobody reads).  Where it cannot (flat shading
   with some light sets, e.g. scenes/primitives_and_lights.wrl: the emit loop then holds
   the whole lighting model), the loop runs scalar, with the same results; the "loop not
   vectorized" warning would only fill the build log. */
#pragma clang diagnostic ignored "-Wpass-failed"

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

/* The frame uniforms setup reads, as scalars loaded once per work-item (the fast path's
   loop then holds no vector-typed load) */
typedef struct {
    float width_px, height_px;     /* viewport */
    float guard_x, guard_y;        /* guard band, NDC */
    float far_key;                 /* far plane, as the clip-space key */
    float ambient;                 /* I_a */
    real near, far;
} SetupFrame;

CLR_INLINE SetupFrame setup_frame(__constant const FrameUniforms* u)
{
    SetupFrame f;
    f.width_px = u->viewport.x;
    f.height_px = u->viewport.y;
    f.guard_x = u->viewport.z;
    f.guard_y = u->viewport.w;
    f.far_key = u->depth.z;
    f.ambient = u->depth.w;
    f.near = (real)u->depth.x;
    f.far = (real)u->depth.y;
    return f;
}

/* Classes of primitives (setup_classify writes them, the other passes read them) */
#define SETUP_CLASS_FAST 0     /* counted exactly by setup_classify: 0 or 1 record */
#define SETUP_CLASS_SLOW 1     /* needs clipping, or a line or point: the general path */

#define IMIN(a, b) ((a) < (b) ? (a) : (b))     /* no library call: stays vectorizable */
#define IMAX(a, b) ((a) > (b) ? (a) : (b))

/* Two adjacent 32-bit fields as one 64-bit word: the fast path reads and writes records in
   pairs, which halves its vectorized loop's gathers and scatters (they cost per element).
   PAIR_FIRST / PAIR_SECOND take the field at the lower / higher address. */
#ifdef __ENDIAN_LITTLE__
#define PAIR(first, second) ((ulong)(uint)(first) | ((ulong)(uint)(second) << 32))
#define PAIR_FIRST(p) ((uint)(p))
#define PAIR_SECOND(p) ((uint)((p) >> 32))
#else
#define PAIR(first, second) ((ulong)(uint)(second) | ((ulong)(uint)(first) << 32))
#define PAIR_FIRST(p) ((uint)((p) >> 32))
#define PAIR_SECOND(p) ((uint)(p))
#endif
/* components (k, k + 1) of a float4 field of the struct at ptr, k even */
#define GLOBAL_PAIR_OF(ptr, field, k) (((__global const ulong*)&(ptr)->field)[(k) / 2])

/* signed distance of (x, y, z, w) to clip plane k (>= 0 inside): near, then the guard band
   x+, x-, y+, y- (k is a constant wherever the fast path calls it) */
CLR_INLINE float plane_distance(int k, float x, float y, float z, float w, float guard_x,
                                float guard_y)
{
    switch (k) {
    case 0: return w - z;
    case 1: return guard_x * w - x;
    case 2: return guard_x * w + x;
    case 3: return guard_y * w - y;
    default: return guard_y * w + y;
    }
}

CLR_INLINE float clip_plane_distance(int k, float4 c, float guard_x, float guard_y)
{
    return plane_distance(k, c.x, c.y, c.z, c.w, guard_x, guard_y);
}

/* outside any of the five clip planes (a NaN distance counts as inside, as in the clipper) */
CLR_INLINE bool outside_clip_planes(float x, float y, float z, float w, float guard_x,
                                    float guard_y)
{
    return (plane_distance(0, x, y, z, w, guard_x, guard_y) < 0.0f)
         | (plane_distance(1, x, y, z, w, guard_x, guard_y) < 0.0f)
         | (plane_distance(2, x, y, z, w, guard_x, guard_y) < 0.0f)
         | (plane_distance(3, x, y, z, w, guard_x, guard_y) < 0.0f)
         | (plane_distance(4, x, y, z, w, guard_x, guard_y) < 0.0f);
}

/* view-volume outcode: bit k set when outside plane k (x, y in [-w, w], near, far) */
CLR_INLINE int outcode_xyzw(float x, float y, float z, float w, float far_key)
{
    int code = 0;
    code |= (x < -w) << 0;
    code |= (x > w) << 1;
    code |= (y < -w) << 2;
    code |= (y > w) << 3;
    code |= (w - z < 0.0f) << 4;            /* in front of the near plane */
    code |= (z - far_key * w < 0.0f) << 5;  /* behind the far plane */
    return code;
}

CLR_INLINE int view_outcode(float4 c, float far_key)
{
    return outcode_xyzw(c.x, c.y, c.z, c.w, far_key);
}

/* round to nearest even, as convert_int_rte, without a library call (llvm.rint vectorizes) */
#if defined(__clang__)
#define RINT_F(x) __builtin_rintf(x)
#else
#define RINT_F(x) rint(x)
#endif

/* clip space -> subpixel grid, one axis; image row 0 at the top (y flips) */
CLR_INLINE int snap_x_subpx(float x, float w, float width_px)
{
#if FAST_MATH
#pragma float_control(precise, on)
#endif
    float x_ndc = x / w;
    float x_px = x_ndc * (0.5f * width_px) + 0.5f * width_px;
    return (int)RINT_F(x_px * (float)SUBPIXEL_SCALE);
}

CLR_INLINE int snap_y_subpx(float y, float w, float height_px)
{
#if FAST_MATH
#pragma float_control(precise, on)
#endif
    float y_ndc = y / w;
    float y_px = -y_ndc * (0.5f * height_px) + 0.5f * height_px;
    return (int)RINT_F(y_px * (float)SUBPIXEL_SCALE);
}

CLR_INLINE int2 snap_to_subpixel(float4 c, float width_px, float height_px)
{
    return (int2)(snap_x_subpx(c.x, c.w, width_px), snap_y_subpx(c.y, c.w, height_px));
}

CLR_INLINE long floor_div_subpx(long v) { return v >> SUBPIXEL_BITS; }   /* arithmetic shift */

/* The depth key of a vertex (clip z, w) in the variant's DEPTH_FORMAT (larger is nearer, see
   raster.cl).  Every format but view_z is affine in screen space; view_z (the course text's
   naive Z-buffer) is view distance interpolated as if it were. */
CLR_INLINE real depth_key_at_vertex(float z, float w, const SetupFrame* f)
{
    real near = f->near, far = f->far;
#if PROJECTION == PROJECTION_PERSPECTIVE
    real dist = (real)w;
#else
    real dist = near + ((real)1.0 - (real)z) * (far - near);
#endif
#if DEPTH_FORMAT == DEPTH_FORMAT_REVERSED
    return (real)z / (real)w;                          /* near / w (perspective) */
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

/* twice the signed area of snapped (x0, y0), (x1, y1), (x2, y2), exact */
CLR_INLINE long area2_subpx(int x0, int y0, int x1, int y1, int x2, int y2)
{
    return (long)(x1 - x0) * (long)(y2 - y0) - (long)(x2 - x0) * (long)(y1 - y0);
}

/* The pixel box (*x0, *y0, *x1, *y1) of the centres inside [min, max] (subpixels), cut to
   the viewport; returns whether it holds a pixel centre */
CLR_INLINE bool pixel_box(int min_x, int min_y, int max_x, int max_y, float width_px,
                          float height_px, int* x0, int* y0, int* x1, int* y1)
{
    /* pixel px is a candidate when its centre px*S + S/2 lies in [min, max] */
    int bx0 = (int)(-floor_div_subpx(SUBPIXEL_HALF - (long)min_x));
    int bx1 = (int)floor_div_subpx((long)max_x - SUBPIXEL_HALF);
    int by0 = (int)(-floor_div_subpx(SUBPIXEL_HALF - (long)min_y));
    int by1 = (int)floor_div_subpx((long)max_y - SUBPIXEL_HALF);
    *x0 = IMAX(bx0, 0);
    *y0 = IMAX(by0, 0);
    *x1 = IMIN(bx1, (int)width_px - 1);
    *y1 = IMIN(by1, (int)height_px - 1);
    return !(*x0 > *x1 || *y0 > *y1);
}

/* Edge p -> q: E = a x + b y + c with the top-left rule folded into c (pixels on a top or
   left edge are inside, on others outside) */
CLR_INLINE void edge_function(int px, int py, int qx, int qy, int* a, int* b, long* c)
{
    int ea = py - qy, eb = qx - px;
    long ec = -((long)ea * px + (long)eb * py);
    bool top_left = (ea > 0) | ((ea == 0) & (eb > 0));   /* no branch */
    *a = ea;
    *b = eb;
    *c = top_left ? ec : ec - 1;
}

/* The plane through (0, f0), (u, f1), (v, f2) (pixels, relative to vertex 0): its slopes
   and value at vertex 0; area = twice the triangle's area in pixels^2 */
CLR_INLINE void plane_through(real f0, real f1, real f2, real ux, real uy, real vx, real vy,
                              real area, float* g_dx, float* g_dy, float* g_c)
{
    real d1 = f1 - f0, d2 = f2 - f0;
    *g_dx = (float)((d1 * vy - d2 * uy) / area);
    *g_dy = (float)((d2 * ux - d1 * vx) / area);
    *g_c = (float)f0;
}

/* n.e of triangle p0 p1 p2 in camera space (eq. 9; parallel projection: e = +z): the
   products and sums one by one, unfused, in the order of the cross and dot builtins */
CLR_INLINE float facing_n_dot_e(float p0x, float p0y, float p0z, float p1x, float p1y,
                                float p1z, float p2x, float p2y, float p2z, float* nx,
                                float* ny, float* nz)
{
#if FAST_MATH
#pragma float_control(precise, on)
#endif
    float ax = p1x - p0x, ay = p1y - p0y, az = p1z - p0z;
    float bx = p2x - p0x, by = p2y - p0y, bz = p2z - p0z;
    float t1, t2;
    t1 = ay * bz; t2 = az * by; *nx = t1 - t2;
    t1 = az * bx; t2 = ax * bz; *ny = t1 - t2;
    t1 = ax * by; t2 = ay * bx; *nz = t1 - t2;
#if PROJECTION == PROJECTION_PERSPECTIVE
    float d1 = *nx * -p0x, d2 = *ny * -p0y, d3 = *nz * -p0z;
    float d = d1 + d2;
    return d + d3;
#else
    return *nz;
#endif
}

/* Flat shading's colour (*r, *g, *b) of a triangle: lit once, at the centroid, with the face
   normal n (flipped towards the viewer when back) and the centroid's diffuse colour kd */
CLR_INLINE void flat_triangle_color(float p0x, float p0y, float p0z, float p1x, float p1y,
                                    float p1z, float p2x, float p2y, float p2z, float nx,
                                    float ny, float nz, bool back, float kd_r, float kd_g,
                                    float kd_b, __global const Material* mat,
                                    __constant const Light* lights, float ambient,
                                    uint light_mask, float* r, float* g, float* b)
{
    float fx = back ? -nx : nx, fy = back ? -ny : ny, fz = back ? -nz : nz;
    normalize_xyz(&fx, &fy, &fz);
    float cx = (p0x + p1x + p2x) * (1.0f / 3.0f);
    float cy = (p0y + p1y + p2y) * (1.0f / 3.0f);
    float cz = (p0z + p1z + p2z) * (1.0f / 3.0f);
    shade_point_material(cx, cy, cz, fx, fy, fz, kd_r, kd_g, kd_b, mat, lights, ambient,
                         light_mask, r, g, b);
}

/* The diffuse colour at a triangle's centroid, channel k: the material's, or the mean of
   the vertices' (VERTEX_MATERIALS) */
CLR_INLINE float centroid_diffuse(__global const Material* materials,
                                  __global const int* vert_material, int material, int va,
                                  int vb, int vc, int k)
{
#if VERTEX_MATERIALS
    return (GLOBAL_SCALAR_OF(&materials[vert_material[va]], diffuse, k)
            + GLOBAL_SCALAR_OF(&materials[vert_material[vb]], diffuse, k)
            + GLOBAL_SCALAR_OF(&materials[vert_material[vc]], diffuse, k)) * (1.0f / 3.0f);
#else
    return GLOBAL_SCALAR_OF(&materials[material], diffuse, k);
#endif
}

/* Writes the record of a snapped triangle wound counter-clockwise, in scalar stores of
   adjacent field pairs (the fast path stays vectorizable).  Vertex k: snapped (sx_k, sy_k),
   clip z_k, w_k, barycentrics (b_k0, b_k1, b_k2) with respect to the source triangle;
   area2 = twice its area (> 0, subpixels^2); (x0, y0, x1, y1) its pixel box; flat colour
   (fc_r, fc_g, fc_b, fc_a). */
CLR_INLINE void write_record(__global TriSetup* out, int src_tri, int flags, int sx0, int sy0,
                             int sx1, int sy1, int sx2, int sy2, float z0, float w0, float z1,
                             float w1, float z2, float w2, float b00, float b01, float b02,
                             float b10, float b11, float b12, float b20, float b21, float b22,
                             long area2, int x0, int y0, int x1, int y1, float fc_r,
                             float fc_g, float fc_b, float fc_a, const SetupFrame* f)
{
    int ea0, eb0, ea1, eb1, ea2, eb2;
    long ec0, ec1, ec2;
    edge_function(sx0, sy0, sx1, sy1, &ea0, &eb0, &ec0);
    edge_function(sx1, sy1, sx2, sy2, &ea1, &eb1, &ec1);
    edge_function(sx2, sy2, sx0, sy0, &ea2, &eb2, &ec2);

    /* planes through the three snapped vertices of f = (l0/w, l1/w, l2/w, z/w) */
    real inv_scale = (real)1.0 / (real)SUBPIXEL_SCALE;
    real px0 = (real)sx0 * inv_scale, py0 = (real)sy0 * inv_scale;
    real px1 = (real)sx1 * inv_scale, py1 = (real)sy1 * inv_scale;
    real px2 = (real)sx2 * inv_scale, py2 = (real)sy2 * inv_scale;
#if INTERPOLATION == INTERPOLATION_PERSPECTIVE      /* l_i / w: affine in screen space, so l_i comes out exact */
    real inv_w0 = (real)1.0 / (real)w0, inv_w1 = (real)1.0 / (real)w1;
    real inv_w2 = (real)1.0 / (real)w2;
#define BARY_PLANE_VALUE(b, inv_w) ((real)(b) * (inv_w))
#else                       /* l_i itself, interpolated affinely: wrong under perspective */
#define BARY_PLANE_VALUE(b, inv_w) ((real)(b))
#endif
    real area = (real)area2 * inv_scale * inv_scale;
    real ux = px1 - px0, uy = py1 - py0, vx = px2 - px0, vy = py2 - py0;
    float dx0, dy0, c0, dx1, dy1, c1, dx2, dy2, c2, dx3, dy3, c3;
    plane_through(BARY_PLANE_VALUE(b00, inv_w0), BARY_PLANE_VALUE(b10, inv_w1),
                  BARY_PLANE_VALUE(b20, inv_w2), ux, uy, vx, vy, area, &dx0, &dy0, &c0);
    plane_through(BARY_PLANE_VALUE(b01, inv_w0), BARY_PLANE_VALUE(b11, inv_w1),
                  BARY_PLANE_VALUE(b21, inv_w2), ux, uy, vx, vy, area, &dx1, &dy1, &c1);
    plane_through(BARY_PLANE_VALUE(b02, inv_w0), BARY_PLANE_VALUE(b12, inv_w1),
                  BARY_PLANE_VALUE(b22, inv_w2), ux, uy, vx, vy, area, &dx2, &dy2, &c2);
#undef BARY_PLANE_VALUE
    plane_through(depth_key_at_vertex(z0, w0, f), depth_key_at_vertex(z1, w1, f),
                  depth_key_at_vertex(z2, w2, f), ux, uy, vx, vy, area, &dx3, &dy3, &c3);

    /* the record in 64-bit pairs of adjacent fields (layout.TRI_SETUP: edge_b follows
       edge_a, src_tri and flags follow ref_px; the planes and the box are 4-vectors) */
    __global ulong* ab = (__global ulong*)&out->edge_a[0];
    ab[0] = PAIR(ea0, ea1);
    ab[1] = PAIR(ea2, eb0);
    ab[2] = PAIR(eb1, eb2);
    __global long* ec = (__global long*)&out->edge_c[0];
    ec[0] = ec0; ec[1] = ec1; ec[2] = ec2;
    __global ulong* box = (__global ulong*)&out->bbox_px;
    box[0] = PAIR(x0, y0);
    box[1] = PAIR(x1, y1);
    __global ulong* pdx = (__global ulong*)&out->plane_dx;
    pdx[0] = PAIR(as_uint(dx0), as_uint(dx1));
    pdx[1] = PAIR(as_uint(dx2), as_uint(dx3));
    __global ulong* pdy = (__global ulong*)&out->plane_dy;
    pdy[0] = PAIR(as_uint(dy0), as_uint(dy1));
    pdy[1] = PAIR(as_uint(dy2), as_uint(dy3));
    __global ulong* pc = (__global ulong*)&out->plane_c;
    pc[0] = PAIR(as_uint(c0), as_uint(c1));
    pc[1] = PAIR(as_uint(c2), as_uint(c3));
    __global ulong* ref = (__global ulong*)&out->ref_px;
    ref[0] = PAIR(as_uint((float)px0), as_uint((float)py0));
    ref[1] = PAIR(src_tri, flags);
    __global ulong* fc = (__global ulong*)&out->flat_color;
    fc[0] = PAIR(as_uint(fc_r), as_uint(fc_g));
    fc[1] = PAIR(as_uint(fc_b), as_uint(fc_a));
}

/* Setup of fan triangle (a, b, c) of a clipped polygon.  Returns 1 if it is rasterizable
   (and writes it to *out when out is not NULL), 0 if it is dropped. */
inline int setup_subtriangle(ClipVertex a, ClipVertex b, ClipVertex c, int src_tri, int flags,
                             float4 flat_color, __constant const FrameUniforms* u,
                             __global TriSetup* out)
{
    SetupFrame f = setup_frame(u);
    float width_px = f.width_px, height_px = f.height_px;
    ClipVertex v[3] = {a, b, c};
    int2 s[3];
    for (int k = 0; k < 3; ++k) s[k] = snap_to_subpixel(v[k].clip, width_px, height_px);
    long area2 = area2_subpx(s[0].x, s[0].y, s[1].x, s[1].y, s[2].x, s[2].y);
    if (area2 == 0) return 0;
    if (area2 < 0) {   /* canonical winding: swap vertices 1 and 2 */
        ClipVertex tv = v[1]; v[1] = v[2]; v[2] = tv;
        int2 ts = s[1]; s[1] = s[2]; s[2] = ts;
        area2 = -area2;
    }
    int min_x = IMIN(s[0].x, IMIN(s[1].x, s[2].x)), max_x = IMAX(s[0].x, IMAX(s[1].x, s[2].x));
    int min_y = IMIN(s[0].y, IMIN(s[1].y, s[2].y)), max_y = IMAX(s[0].y, IMAX(s[1].y, s[2].y));
    int x0, y0, x1, y1;
    if (!pixel_box(min_x, min_y, max_x, max_y, width_px, height_px, &x0, &y0, &x1, &y1))
        return 0;
    if (out == 0) return 1;
    write_record(out, src_tri, flags, s[0].x, s[0].y, s[1].x, s[1].y, s[2].x, s[2].y,
                 v[0].clip.z, v[0].clip.w, v[1].clip.z, v[1].clip.w, v[2].clip.z, v[2].clip.w,
                 v[0].bary.x, v[0].bary.y, v[0].bary.z, v[1].bary.x, v[1].bary.y, v[1].bary.z,
                 v[2].bary.x, v[2].bary.y, v[2].bary.z, area2, x0, y0, x1, y1,
                 flat_color.x, flat_color.y, flat_color.z, flat_color.w, &f);
    return 1;
}

/* The general path of triangle i (setup_count_slow, setup_emit_slow): every case,
   clipping included.  Returns its record count and writes them from out on (out not NULL). */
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
    float nx, ny, nz;
    float n_dot_e = facing_n_dot_e(p0.x, p0.y, p0.z, p1.x, p1.y, p1.z, p2.x, p2.y, p2.z,
                                   &nx, &ny, &nz);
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
    if (out != 0) {
        float kd_r = centroid_diffuse(materials, vert_material, tri.material, tri.v[0],
                                      tri.v[1], tri.v[2], 0);
        float kd_g = centroid_diffuse(materials, vert_material, tri.material, tri.v[0],
                                      tri.v[1], tri.v[2], 1);
        float kd_b = centroid_diffuse(materials, vert_material, tri.material, tri.v[0],
                                      tri.v[1], tri.v[2], 2);
        float r, g, b;
        flat_triangle_color(p0.x, p0.y, p0.z, p1.x, p1.y, p1.z, p2.x, p2.y, p2.z, nx, ny, nz,
                            back, kd_r, kd_g, kd_b, &materials[tri.material], lights,
                            u->depth.w, tri.light_mask, &r, &g, &b);
        flat_color = (float4)(r, g, b, 1.0f);
    }
#endif

    /* 3. clip only what crosses the near plane or the guard band */
    float guard_x = u->viewport.z, guard_y = u->viewport.w;
    ClipVertex poly[2][MAX_CLIP_VERTS];
    poly[0][0].clip = v0.clip_pos; poly[0][0].bary = (float4)(1.0f, 0.0f, 0.0f, 0.0f);
    poly[0][1].clip = v1.clip_pos; poly[0][1].bary = (float4)(0.0f, 1.0f, 0.0f, 0.0f);
    poly[0][2].clip = v2.clip_pos; poly[0][2].bary = (float4)(0.0f, 0.0f, 1.0f, 0.0f);
    if (!(outside_clip_planes(v0.clip_pos.x, v0.clip_pos.y, v0.clip_pos.z, v0.clip_pos.w,
                              guard_x, guard_y)
          | outside_clip_planes(v1.clip_pos.x, v1.clip_pos.y, v1.clip_pos.z, v1.clip_pos.w,
                                guard_x, guard_y)
          | outside_clip_planes(v2.clip_pos.x, v2.clip_pos.y, v2.clip_pos.z, v2.clip_pos.w,
                                guard_x, guard_y)))   /* wholly inside: no clipping */
        return setup_subtriangle(poly[0][0], poly[0][1], poly[0][2], i, flags, flat_color, u,
                                 out);
    int n_poly = 3, cur = 0;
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

/* The fast path of primitive i: the whole setup of a triangle that needs no clipping, on
   scalars and without branches, so that LLVM vectorizes the batch loops calling it.  Returns
   its record count, 0 or 1, and sets *slow (count 0) for a primitive the general path must
   take: a line or point, or a triangle not culled that crosses the near plane or the guard band.
   With emit, writes the record to *out whatever the count (the caller points out at a spare
   record when there is none to write). */
CLR_INLINE int fast_triangle(int i, __global const TriIn* tris, __global const uchar* tri_flags,
                             __global const VertexOut* verts, __global const int* vert_material,
                             __global const Material* materials, const SetupFrame* f,
                             __constant const Light* lights, bool emit, __global TriSetup* out,
                             bool* slow)
{
    int kind = tri_flags[i];
    ulong v_ab = ((__global const ulong*)&tris[i].v[0])[0];
    int ia = (int)PAIR_FIRST(v_ab), ib = (int)PAIR_SECOND(v_ab), ic = tris[i].v[2];
    __global const VertexOut* va = &verts[ia];
    __global const VertexOut* vb = &verts[ib];
    __global const VertexOut* vc = &verts[ic];
    ulong a_xy = GLOBAL_PAIR_OF(va, clip_pos, 0), a_zw = GLOBAL_PAIR_OF(va, clip_pos, 2);
    ulong b_xy = GLOBAL_PAIR_OF(vb, clip_pos, 0), b_zw = GLOBAL_PAIR_OF(vb, clip_pos, 2);
    ulong c_xy = GLOBAL_PAIR_OF(vc, clip_pos, 0), c_zw = GLOBAL_PAIR_OF(vc, clip_pos, 2);
    float ax = as_float(PAIR_FIRST(a_xy)), ay = as_float(PAIR_SECOND(a_xy));
    float az = as_float(PAIR_FIRST(a_zw)), aw = as_float(PAIR_SECOND(a_zw));
    float bx = as_float(PAIR_FIRST(b_xy)), by = as_float(PAIR_SECOND(b_xy));
    float bz = as_float(PAIR_FIRST(b_zw)), bw = as_float(PAIR_SECOND(b_zw));
    float cx = as_float(PAIR_FIRST(c_xy)), cy = as_float(PAIR_SECOND(c_xy));
    float cz = as_float(PAIR_FIRST(c_zw)), cw = as_float(PAIR_SECOND(c_zw));

    /* 1. view-volume culling (and LOD levels this view does not draw) */
    float far_key = f->far_key;
    bool culled = (outcode_xyzw(ax, ay, az, aw, far_key) & outcode_xyzw(bx, by, bz, bw, far_key)
                   & outcode_xyzw(cx, cy, cz, cw, far_key)) != 0;
    culled |= (kind & TRI_FLAG_HIDDEN) != 0;

    /* 2. back faces */
    ulong pa_xy = GLOBAL_PAIR_OF(va, view_pos, 0), pb_xy = GLOBAL_PAIR_OF(vb, view_pos, 0);
    ulong pc_xy = GLOBAL_PAIR_OF(vc, view_pos, 0);
    float pax = as_float(PAIR_FIRST(pa_xy)), pay = as_float(PAIR_SECOND(pa_xy));
    float pbx = as_float(PAIR_FIRST(pb_xy)), pby = as_float(PAIR_SECOND(pb_xy));
    float pcx = as_float(PAIR_FIRST(pc_xy)), pcy = as_float(PAIR_SECOND(pc_xy));
    float paz = GLOBAL_SCALAR_OF(va, view_pos, 2), pbz = GLOBAL_SCALAR_OF(vb, view_pos, 2);
    float pcz = GLOBAL_SCALAR_OF(vc, view_pos, 2);
    float nx, ny, nz;
    bool back = facing_n_dot_e(pax, pay, paz, pbx, pby, pbz, pcx, pcy, pcz, &nx, &ny, &nz)
                < 0.0f;
#if CULL == CULL_BACK
    culled |= back;
#elif CULL == CULL_AUTO
    culled |= back && (kind & TRI_FLAG_CULL_BACK);
#endif
    int flags = (back ? SETUP_FLAG_BACKFACING : 0) | (kind & TRI_FLAG_CLASSES);

    /* 3. the general path clips what crosses the near plane or the guard band */
    float guard_x = f->guard_x, guard_y = f->guard_y;
    bool clips = outside_clip_planes(ax, ay, az, aw, guard_x, guard_y)
               | outside_clip_planes(bx, by, bz, bw, guard_x, guard_y)
               | outside_clip_planes(cx, cy, cz, cw, guard_x, guard_y);
    bool segment = (kind & (TRI_FLAG_LINE | TRI_FLAG_POINT)) != 0;
    *slow = segment || (!culled && clips);

    /* 4. snap; counter-clockwise order (a, p1, p2): b and c swap when clockwise */
    float width_px = f->width_px, height_px = f->height_px;
    int sax = snap_x_subpx(ax, aw, width_px), say = snap_y_subpx(ay, aw, height_px);
    int sbx = snap_x_subpx(bx, bw, width_px), sby = snap_y_subpx(by, bw, height_px);
    int scx = snap_x_subpx(cx, cw, width_px), scy = snap_y_subpx(cy, cw, height_px);
    long area2 = area2_subpx(sax, say, sbx, sby, scx, scy);
    bool swap = area2 < 0;
    int min_x = IMIN(sax, IMIN(sbx, scx)), max_x = IMAX(sax, IMAX(sbx, scx));
    int min_y = IMIN(say, IMIN(sby, scy)), max_y = IMAX(say, IMAX(sby, scy));
    int x0, y0, x1, y1;
    bool boxed = pixel_box(min_x, min_y, max_x, max_y, width_px, height_px, &x0, &y0, &x1, &y1);
    int count = (!culled && !clips && !segment && area2 != 0 && boxed) ? 1 : 0;
    if (!emit) return count;

    float fc_r = 0.0f, fc_g = 0.0f, fc_b = 0.0f, fc_a = 0.0f;
#if SHADING == SHADING_FLAT
    int material = tris[i].material;
    flat_triangle_color(pax, pay, paz, pbx, pby, pbz, pcx, pcy, pcz, nx, ny, nz, back,
                        centroid_diffuse(materials, vert_material, material, ia, ib, ic, 0),
                        centroid_diffuse(materials, vert_material, material, ia, ib, ic, 1),
                        centroid_diffuse(materials, vert_material, material, ia, ib, ic, 2),
                        &materials[material], lights, f->ambient, tris[i].light_mask,
                        &fc_r, &fc_g, &fc_b);
    fc_a = 1.0f;
#endif
    write_record(out, i, flags, sax, say, swap ? scx : sbx, swap ? scy : sby,
                 swap ? sbx : scx, swap ? sby : scy, az, aw, swap ? cz : bz, swap ? cw : bw,
                 swap ? bz : cz, swap ? bw : cw,
                 1.0f, 0.0f, 0.0f,
                 0.0f, swap ? 0.0f : 1.0f, swap ? 1.0f : 0.0f,
                 0.0f, swap ? 1.0f : 0.0f, swap ? 0.0f : 1.0f,
                 swap ? -area2 : area2, x0, y0, x1, y1, fc_r, fc_g, fc_b, fc_a, f);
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
    t.edge_c[0] = ec0; t.edge_c[1] = ec1; t.edge_c[2] = 0;
    t.bbox_px = (int4)(x0, y0, x1, y1);

    /* 4. planes along the major axis, through the two snapped endpoints */
    real inv_scale = (real)1.0 / (real)SUBPIXEL_SCALE;
    SetupFrame frame = setup_frame(u);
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
        f[k][3] = depth_key_at_vertex(e[k].clip.z, e[k].clip.w, &frame);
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
    t.ref_px = (float2)((float)((real)s0.x * inv_scale), (float)((real)s0.y * inv_scale));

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

/* whether classes[begin, end) holds a SLOW primitive: an OR of the bytes, a loop LLVM
   vectorizes, so that the general-path kernels skip most chunks at once */
CLR_INLINE bool chunk_has_slow(__global const uchar* classes, int begin, int end)
{
    uint any = 0;
    for (int i = begin; i < end; ++i) any |= classes[i];
    return any != SETUP_CLASS_FAST;
}

/* General path of primitive i: its count (out NULL) or its records from out on */
inline int setup_general(int i, __global const TriIn* tris, __global const uchar* tri_flags,
                         __global const VertexOut* verts, __global const int* vert_material,
                         __global const Material* materials, __constant const FrameUniforms* u,
                         __constant const Light* lights, __global TriSetup* out)
{
    return (tri_flags[i] & (TRI_FLAG_LINE | TRI_FLAG_POINT))
        ? setup_segment(i, tris, tri_flags, verts, vert_material, materials, u, lights, out)
        : setup_triangle(i, tris, tri_flags, verts, vert_material, materials, u, lights, out);
}

/* The scene and frame data the setup kernels read (their first parameters; `restrict` for
   the fast path's loops, which LLVM vectorizes) */
#define SETUP_SCENE_PARAMS(RESTRICT) __global const TriIn* RESTRICT tris, \
    __global const uchar* RESTRICT tri_flags, const int n_tris, \
    __global const VertexOut* RESTRICT verts, __global const int* RESTRICT vert_material, \
    __global const Material* RESTRICT materials, __constant const FrameUniforms* RESTRICT u, \
    __constant const Light* RESTRICT lights

/* One work-item per batch of primitives, a loop that LLVM vectorizes (branch-free body,
   restrict pointers, the uniforms loaded before it).  The padding (primitives past n_tris:
   the last one again) writes count 0, class FAST, so that no store is conditional. */
__kernel void setup_classify(SETUP_SCENE_PARAMS(restrict), const int batch,
                             const int general_only,   /* 1: every primitive SLOW (tests) */
                             __global uint* restrict counts,     /* the padded size + 1 */
                             __global uchar* restrict classes)   /* the padded size */
{
    SetupFrame f = setup_frame(u);
    int begin = get_global_id(0) * batch;
#pragma clang loop vectorize(assume_safety) vectorize_width(16)   /* measured best */
    for (int k = 0; k < batch; ++k) {
        int i = begin + k;
        bool in_range = i < n_tris;
        bool slow;
        int count = fast_triangle(in_range ? i : n_tris - 1, tris, tri_flags, verts,
                                  vert_material, materials, &f, lights, false, 0, &slow);
        slow |= general_only != 0;
        counts[i] = in_range && !slow ? (uint)count : 0u;
        classes[i] = in_range && slow ? SETUP_CLASS_SLOW : SETUP_CLASS_FAST;
    }
}

/* One work-item per chunk of primitives: the counts of the SLOW ones (rare: a loop with a
   branch, not vectorized) */
__kernel void setup_count_slow(SETUP_SCENE_PARAMS(), const int chunk,
                               __global const uchar* classes, __global uint* counts)
{
    int begin = get_global_id(0) * chunk;
    int end = IMIN(begin + chunk, n_tris);
    if (!chunk_has_slow(classes, begin, end)) return;
    for (int i = begin; i < end; ++i)
        if (classes[i] == SETUP_CLASS_SLOW)
            counts[i] = setup_general(i, tris, tri_flags, verts, vert_material, materials, u,
                                      lights, 0);
}

/* The source of each FAST record: src_of[offsets[i]] = i for a FAST primitive with a record;
   the other iterations write the spare slot src_of[n_setup] (no conditional store).  One
   work-item per batch of primitives, a loop that LLVM vectorizes. */
__kernel void setup_map(__global const uint* restrict offsets,   /* n_tris + 1, scanned */
                        __global const uchar* restrict classes, const int n_tris,
                        const int n_setup, const int batch,
                        __global int* restrict src_of)            /* n_setup + 1 */
{
    int begin = get_global_id(0) * batch;
#pragma clang loop vectorize(assume_safety)     /* iterations write apart (or the spare) */
    for (int k = 0; k < batch; ++k) {
        int i = begin + k;
        int t = i < n_tris ? i : n_tris - 1;
        uint o = offsets[t];
        bool emits = i < n_tris && offsets[t + 1] > o && classes[t] == SETUP_CLASS_FAST;
        src_of[emits ? (int)o : n_setup] = t;
    }
}

/* One work-item per chunk: the SLOW primitives' records, their src_of entries set to -1 */
__kernel void setup_emit_slow(SETUP_SCENE_PARAMS(), const int chunk,
                              __global const uchar* classes,
                              __global const uint* offsets,      /* n_tris + 1 */
                              __global int* src_of,              /* n_setup + 1 */
                              __global TriSetup* out)            /* n_setup + 1 */
{
    int begin = get_global_id(0) * chunk;
    int end = IMIN(begin + chunk, n_tris);
    if (!chunk_has_slow(classes, begin, end)) return;
    for (int i = begin; i < end; ++i) {
        uint o = offsets[i], o_end = offsets[i + 1];
        if (classes[i] != SETUP_CLASS_SLOW || o == o_end) continue;
        setup_general(i, tris, tri_flags, verts, vert_material, materials, u, lights, out + o);
        for (uint r = o; r < o_end; ++r) src_of[r] = -1;
    }
}

/* One work-item per batch of records, a loop that LLVM vectorizes: the FAST records; the
   iterations of a SLOW record or past n_setup write the spare record out[n_setup] instead
   (no conditional store) */
__kernel void setup_emit_fast(SETUP_SCENE_PARAMS(restrict), const int batch,
                              __global const int* restrict src_of,   /* n_setup + 1 */
                              const int n_setup,
                              __global TriSetup* restrict out)       /* n_setup + 1 */
{
    SetupFrame f = setup_frame(u);
    int begin = get_global_id(0) * batch;
#pragma clang loop vectorize(assume_safety)     /* iterations write apart (or the spare) */
    for (int k = 0; k < batch; ++k) {
        int j = begin + k;
        int src = src_of[j < n_setup ? j : n_setup - 1];
        bool mine = j < n_setup && src >= 0;
        bool slow;
        fast_triangle(src >= 0 ? src : 0, tris, tri_flags, verts, vert_material, materials, &f,
                      lights, true, out + (mine ? j : n_setup), &slow);
    }
}
