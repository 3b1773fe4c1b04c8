/* Shading stage, run after raster resolved visibility, so each pixel is shaded exactly once.
   Writes the three outputs of a frame:
     color      RGBA8, byte = floor(255 c + 0.5) of the clamped colour; black where empty
     depth_view distance along the view axis; +inf where empty
     tri_id     the scene's (source) triangle index; -1 where empty
   Interpolation is perspective-correct: q_i = l_i/w are affine in screen space (planes from
   setup), l_i = q_i / (q0 + q1 + q2).

   One work-item per span of SHADE_SPAN_PX (32) pixels of an image row:

       row y:  | x0 .. x0+31 |  vis_tri of the span
                 one triangle, no transparent fragment -> a uniform span: the triangle's
                     data is read once and the loop over the pixels runs in 16-lane vectors,
                     two at a time (no gathers; the lighting model is scalar and branch-free
                     for this, see lighting.h)
                 several triangles, at least 3/4 of the pixels covered, no transparent
                 fragment, no textures in the variant -> a mixed span: each lane gathers its
                     own triangle's data in a branch-free loop that LLVM vectorizes (8 lanes,
                     four vector iterations interleaved, so that their loads overlap)
                 fewer covered, but some, no transparent fragment, no textures -> a sparse
                     span: the span cleared, its covered pixels listed, and the list shaded
                     in one loop with per-pixel gathers, so background costs no shading
                 otherwise, run by run of TILE_PX pixels (a raster tile row):
                     nothing covers it                  -> the run is cleared
                     one triangle, no fragment          -> a uniform run (8-lane vectors)
                     otherwise                          -> each pixel on its own (scalar)

   Every path runs the same shade_triangle in the same operation order, so they give the
   same bits (tests/test_shade_paths.py).  Large triangles make most spans uniform.  Small
   ones are bound by the latency of their loads (visibility, setup record, source triangle,
   vertices, material, one after another), which the mixed span's gathers do not shorten
   but its interleaved iterations overlap (the 1M-triangle sphere's shade 33-36 -> 24-34
   CPU ms at 1920x1080); the coverage rule keeps a span that is mostly background off it,
   since its empty lanes would cost a full pixel each: such a span lists its covered
   pixels instead (the outlines of 1000 small spheres at 1920x1080: their shade 36 -> 33
   CPU ms, against shading those spans run by run and pixel by pixel).  Textured triangles
   sample in loops and branches (mip levels, wrap modes), so textured variants keep
   per-run shading.
   Variant options read here:
     TEXTURES          1: textured triangles modulate their lit colour by a texel (course
                       text 8.4; VRML 1.0 modulates); the texture coordinates interpolate
                       perspective-correctly; 0: no texture code at all
     TEXTURE_FILTER    as texture.h samples (nearest, bilinear or mipmap)
     VERTEX_MATERIALS  1: the diffuse colour interpolates between the vertices' materials
     TRANSPARENCY      1: each pixel blends its transparent fragments (fragments.cl) over
                       the opaque surface, nearest first; 0: no fragment code at all     */
#include "lighting.h"

#define SHADE_SPAN_PX 32     /* pixels of a row per work-item (as clraster/pipeline/shade.py) */

#if TEXTURES
#include "texture.h"
#endif

/* The scene and frame data every pixel function below reads, as parameters and as the
   arguments that pass them on */
#define SHADE_SCENE_PARAMS __global const TriIn* tri_in, __global const VertexOut* verts, \
    __global const int* vert_material, __global const float2* vert_uv, \
    __global const Material* materials, __global const TextureInfo* texture_info, \
    __global const uchar4* texels, __constant const FrameUniforms* u, \
    __constant const Light* lights
#define SHADE_SCENE_ARGS tri_in, verts, vert_material, vert_uv, materials, texture_info, \
    texels, u, lights

/* The colour (c_r, c_g, c_b) of setup triangle t at pixel (x, y), lit and textured, clamped
   to [0, 1], and its opacity (1 - transparency) * texel alpha, which only the blend of
   transparent fragments reads.  Run once for the opaque surface and once per transparent
   fragment. */
CLR_INLINE void shade_triangle(__global const TriSetup* t, int x, int y,
                               SHADE_SCENE_PARAMS, float* c_r, float* c_g,
                               float* c_b, float* opacity)
{
    __global const TriIn* src = &tri_in[t->src_tri];
#if SHADING != SHADING_FLAT || TEXTURES || (TRANSPARENCY && VERTEX_MATERIALS)
    float dx = (float)x + 0.5f - GLOBAL_SCALAR_OF(t, ref_px, 0);
    float dy = (float)y + 0.5f - GLOBAL_SCALAR_OF(t, ref_px, 1);
    float q0 = GLOBAL_SCALAR_OF(t, plane_c, 0) + GLOBAL_SCALAR_OF(t, plane_dx, 0) * dx
               + GLOBAL_SCALAR_OF(t, plane_dy, 0) * dy;
    float q1 = GLOBAL_SCALAR_OF(t, plane_c, 1) + GLOBAL_SCALAR_OF(t, plane_dx, 1) * dx
               + GLOBAL_SCALAR_OF(t, plane_dy, 1) * dy;
    float q2 = GLOBAL_SCALAR_OF(t, plane_c, 2) + GLOBAL_SCALAR_OF(t, plane_dx, 2) * dx
               + GLOBAL_SCALAR_OF(t, plane_dy, 2) * dy;
    float inv_sum = 1.0f / (q0 + q1 + q2);
    float l0 = q0 * inv_sum, l1 = q1 * inv_sum, l2 = q2 * inv_sum;
#endif
#if SHADING == SHADING_FLAT
    float r = GLOBAL_SCALAR_OF(t, flat_color, 0), g = GLOBAL_SCALAR_OF(t, flat_color, 1);
    float b = GLOBAL_SCALAR_OF(t, flat_color, 2);
#else
    bool back = (t->flags & SETUP_FLAG_BACKFACING) != 0;
    __global const VertexOut* v0 = &verts[src->v[0]];
    __global const VertexOut* v1 = &verts[src->v[1]];
    __global const VertexOut* v2 = &verts[src->v[2]];
#if SHADING == SHADING_GOURAUD
    __global const float* g0 = back ? &GLOBAL_SCALAR_OF(v0, color_back, 0)
                                    : &GLOBAL_SCALAR_OF(v0, color_front, 0);
    __global const float* g1 = back ? &GLOBAL_SCALAR_OF(v1, color_back, 0)
                                    : &GLOBAL_SCALAR_OF(v1, color_front, 0);
    __global const float* g2 = back ? &GLOBAL_SCALAR_OF(v2, color_back, 0)
                                    : &GLOBAL_SCALAR_OF(v2, color_front, 0);
    float r = clamp01(l0 * g0[0] + l1 * g1[0] + l2 * g2[0]);
    float g = clamp01(l0 * g0[1] + l1 * g1[1] + l2 * g2[1]);
    float b = clamp01(l0 * g0[2] + l1 * g1[2] + l2 * g2[2]);
#else
    float p_x = l0 * GLOBAL_SCALAR_OF(v0, view_pos, 0) + l1 * GLOBAL_SCALAR_OF(v1, view_pos, 0)
                + l2 * GLOBAL_SCALAR_OF(v2, view_pos, 0);
    float p_y = l0 * GLOBAL_SCALAR_OF(v0, view_pos, 1) + l1 * GLOBAL_SCALAR_OF(v1, view_pos, 1)
                + l2 * GLOBAL_SCALAR_OF(v2, view_pos, 1);
    float p_z = l0 * GLOBAL_SCALAR_OF(v0, view_pos, 2) + l1 * GLOBAL_SCALAR_OF(v1, view_pos, 2)
                + l2 * GLOBAL_SCALAR_OF(v2, view_pos, 2);
    float n_x = l0 * GLOBAL_SCALAR_OF(v0, view_normal, 0)
                + l1 * GLOBAL_SCALAR_OF(v1, view_normal, 0)
                + l2 * GLOBAL_SCALAR_OF(v2, view_normal, 0);
    float n_y = l0 * GLOBAL_SCALAR_OF(v0, view_normal, 1)
                + l1 * GLOBAL_SCALAR_OF(v1, view_normal, 1)
                + l2 * GLOBAL_SCALAR_OF(v2, view_normal, 1);
    float n_z = l0 * GLOBAL_SCALAR_OF(v0, view_normal, 2)
                + l1 * GLOBAL_SCALAR_OF(v1, view_normal, 2)
                + l2 * GLOBAL_SCALAR_OF(v2, view_normal, 2);
    normalize_xyz(&n_x, &n_y, &n_z);
    n_x = back ? -n_x : n_x;
    n_y = back ? -n_y : n_y;
    n_z = back ? -n_z : n_z;
    __global const Material* mat = &materials[src->material];
#if VERTEX_MATERIALS
    __global const Material* m0 = &materials[vert_material[src->v[0]]];
    __global const Material* m1 = &materials[vert_material[src->v[1]]];
    __global const Material* m2 = &materials[vert_material[src->v[2]]];
    float kd_r = l0 * GLOBAL_SCALAR_OF(m0, diffuse, 0) + l1 * GLOBAL_SCALAR_OF(m1, diffuse, 0)
                 + l2 * GLOBAL_SCALAR_OF(m2, diffuse, 0);
    float kd_g = l0 * GLOBAL_SCALAR_OF(m0, diffuse, 1) + l1 * GLOBAL_SCALAR_OF(m1, diffuse, 1)
                 + l2 * GLOBAL_SCALAR_OF(m2, diffuse, 1);
    float kd_b = l0 * GLOBAL_SCALAR_OF(m0, diffuse, 2) + l1 * GLOBAL_SCALAR_OF(m1, diffuse, 2)
                 + l2 * GLOBAL_SCALAR_OF(m2, diffuse, 2);
#else
    float kd_r = GLOBAL_SCALAR_OF(mat, diffuse, 0), kd_g = GLOBAL_SCALAR_OF(mat, diffuse, 1);
    float kd_b = GLOBAL_SCALAR_OF(mat, diffuse, 2);
#endif
    float r, g, b;
    shade_point_material(p_x, p_y, p_z, n_x, n_y, n_z, kd_r, kd_g, kd_b, mat, lights,
                         CONSTANT_SCALAR_OF(u, depth, 3), src->light_mask, &r, &g, &b);
#endif
    /* lines and points without normals: the material's diffuse colour, unlit (VRML 1.0) */
    bool unlit = (t->flags & SETUP_FLAG_UNLIT) != 0;
#if VERTEX_MATERIALS
    __global const Material* d0 = &materials[vert_material[src->v[0]]];
    __global const Material* d1 = &materials[vert_material[src->v[1]]];
    __global const Material* d2 = &materials[vert_material[src->v[2]]];
    float d_r = clamp01(l0 * GLOBAL_SCALAR_OF(d0, diffuse, 0)
                        + l1 * GLOBAL_SCALAR_OF(d1, diffuse, 0)
                        + l2 * GLOBAL_SCALAR_OF(d2, diffuse, 0));
    float d_g = clamp01(l0 * GLOBAL_SCALAR_OF(d0, diffuse, 1)
                        + l1 * GLOBAL_SCALAR_OF(d1, diffuse, 1)
                        + l2 * GLOBAL_SCALAR_OF(d2, diffuse, 1));
    float d_b = clamp01(l0 * GLOBAL_SCALAR_OF(d0, diffuse, 2)
                        + l1 * GLOBAL_SCALAR_OF(d1, diffuse, 2)
                        + l2 * GLOBAL_SCALAR_OF(d2, diffuse, 2));
#else
    __global const Material* d0 = &materials[src->material];
    float d_r = clamp01(GLOBAL_SCALAR_OF(d0, diffuse, 0));
    float d_g = clamp01(GLOBAL_SCALAR_OF(d0, diffuse, 1));
    float d_b = clamp01(GLOBAL_SCALAR_OF(d0, diffuse, 2));
#endif
    r = unlit ? d_r : r;
    g = unlit ? d_g : g;
    b = unlit ? d_b : b;
#endif
    float op = 1.0f;
#if TRANSPARENCY      /* diffuse.w: the transparency, interpolated as the diffuse colour */
#if VERTEX_MATERIALS
    op = 1.0f - (l0 * GLOBAL_SCALAR_OF(&materials[vert_material[src->v[0]]], diffuse, 3)
                 + l1 * GLOBAL_SCALAR_OF(&materials[vert_material[src->v[1]]], diffuse, 3)
                 + l2 * GLOBAL_SCALAR_OF(&materials[vert_material[src->v[2]]], diffuse, 3));
#else
    op = 1.0f - GLOBAL_SCALAR_OF(&materials[src->material], diffuse, 3);
#endif
#endif
#if TEXTURES
    if (src->texture >= 0) {
        float4 texel = triangle_texel(t, *src, vert_uv, texture_info, texels, l0, l1, l2,
                                      inv_sum);
        bool intensity = (texture_info[src->texture].flags & TEXTURE_FLAG_INTENSITY) != 0;
        r *= texel.x;
        g *= intensity ? texel.x : texel.y;
        b *= intensity ? texel.x : texel.z;
        op *= texel.w;
    }
#endif
    *c_r = r;
    *c_g = g;
    *c_b = b;
    *opacity = clamp01(op);
}

/* The distance along the view axis that a depth key of the variant's DEPTH_FORMAT holds */
CLR_INLINE float view_distance(float key, __constant const FrameUniforms* u)
{
    float near = CONSTANT_SCALAR_OF(u, depth, 0), far = CONSTANT_SCALAR_OF(u, depth, 1);
#if DEPTH_FORMAT == DEPTH_FORMAT_VIEW_Z
    return (1.0f - key) * far;
#elif PROJECTION == PROJECTION_PERSPECTIVE && DEPTH_FORMAT == DEPTH_FORMAT_REVERSED
    return near / key;
#elif DEPTH_FORMAT == DEPTH_FORMAT_REVERSED
    return near + (1.0f - key) * (far - near);
#elif PROJECTION == PROJECTION_PERSPECTIVE
    return far * near / (far - (2.0f - key) * (far - near));
#else
    return near + (2.0f - key) * (far - near);
#endif
}

/* c in [0, 1] as RGBA8 in one uint, bytes r, g, b, 255 in memory order (little-endian
   devices): truncation is floor(255 c + 0.5) */
CLR_INLINE uint pack_rgba8(float r, float g, float b)
{
    return (uint)(int)(r * 255.0f + 0.5f) | ((uint)(int)(g * 255.0f + 0.5f) << 8)
           | ((uint)(int)(b * 255.0f + 0.5f) << 16) | 0xff000000u;
}

#if TRANSPARENCY
/* The order a pixel's fragments blend in: nearer (larger key) first, equal keys by setup
   index, which is submission order.  A total order, so any sort gives the same list. */
CLR_INLINE bool fragment_before(Fragment a, Fragment b)
{
    return a.depth_key > b.depth_key || (a.depth_key == b.depth_key && a.setup < b.setup);
}

/* n fragments sorted in place: insertion sort for short lists (they arrive in submission
   order, often nearly sorted), heapsort past SORT_INSERTION_MAX so that a pixel under
   thousands of layers costs n log n, not n^2. */
#define SORT_INSERTION_MAX 32
CLR_INLINE void sort_fragments(__global Fragment* f, uint n)
{
    if (n <= SORT_INSERTION_MAX) {
        for (uint k = 1; k < n; ++k) {
            Fragment v = f[k];
            uint j = k;
            while (j > 0 && fragment_before(v, f[j - 1])) {
                f[j] = f[j - 1];
                --j;
            }
            f[j] = v;
        }
        return;
    }
    /* heapsort: a heap whose root is the fragment that goes last, popped to the end */
    for (uint end = n, start = n / 2; end > 1;) {
        if (start > 0) {
            --start;                                   /* building the heap */
        } else {
            --end;                                     /* popping the root to f[end] */
            Fragment t = f[end]; f[end] = f[0]; f[0] = t;
        }
        uint root = start;
        Fragment v = f[root];
        for (uint child = 2 * root + 1; child < end; child = 2 * root + 1) {
            if (child + 1 < end && fragment_before(f[child], f[child + 1])) ++child;
            if (!fragment_before(v, f[child])) break;
            f[root] = f[child];
            root = child;
        }
        f[root] = v;
    }
}
#endif

/* Pixel i at (x, y) on setup triangle s (-1: nothing covers it), with its transparent
   fragments blended when the variant has them: the general path */
CLR_INLINE void shade_any_pixel(int i, int x, int y, __global const TriSetup* tris,
                                SHADE_SCENE_PARAMS,
                                __global const float* depth_key, __global const int* vis_tri,
                                __global const uint* frag_offsets, __global Fragment* frags,
                                __global uint* color, __global float* depth_view,
                                __global int* tri_id)
{
    int s = vis_tri[i];
    float r = 0.0f, g = 0.0f, b = 0.0f, opacity;        /* the background: black */
    if (s < 0) {
        depth_view[i] = INFINITY;
        tri_id[i] = -1;
    } else {
        depth_view[i] = view_distance(depth_key[i], u);
        tri_id[i] = tris[s].src_tri;
        shade_triangle(&tris[s], x, y, SHADE_SCENE_ARGS, &r, &g, &b, &opacity);
    }
#if TRANSPARENCY
    /* The pixel's transparent fragments (fragments.cl: all nearer than the opaque surface,
       in submission order), sorted nearest first, equal keys in submission order; then
       front to back
         C = a_f c_f + (1 - a_f) C_behind,  a_f = (1 - transparency) * texel alpha,
       accumulated as C = sum_f T_f a_f c_f + T C_opaque with T_f the product of (1 - a)
       of the fragments in front of f.  Depth and triangle id stay the opaque surface's. */
    uint begin = frag_offsets[i], end = frag_offsets[i + 1];
    sort_fragments(frags + begin, end - begin);
    float acc_r = 0.0f, acc_g = 0.0f, acc_b = 0.0f, transmit = 1.0f;
    for (uint k = begin; k < end && transmit != 0.0f; ++k) {   /* nothing shows past T = 0 */
        float f_r, f_g, f_b, f_a;
        shade_triangle(&tris[frags[k].setup], x, y, SHADE_SCENE_ARGS, &f_r, &f_g, &f_b, &f_a);
        float w = transmit * f_a;
        acc_r += w * f_r;
        acc_g += w * f_g;
        acc_b += w * f_b;
        transmit *= 1.0f - f_a;
    }
    r = clamp01(acc_r + transmit * r);
    g = clamp01(acc_g + transmit * g);
    b = clamp01(acc_b + transmit * b);
#endif
    color[i] = pack_rgba8(r, g, b);
}

/* Pixel base + k at (x0 + k, y) on setup triangle t (source triangle src_tri), without
   transparent fragments: the body of the loops over a run on one triangle, whose loads of
   the triangle's data LLVM hoists out of the loop before vectorizing it */
CLR_INLINE void shade_uniform_pixel(__global const TriSetup* t, int src_tri, int base, int k,
                                    int x0, int y, SHADE_SCENE_PARAMS,
                                    __global const float* depth_key, __global uint* color,
                                    __global float* depth_view, __global int* tri_id)
{
    float r, g, b, opacity;
    shade_triangle(t, x0 + k, y, SHADE_SCENE_ARGS, &r, &g, &b, &opacity);
    color[base + k] = pack_rgba8(r, g, b);
    depth_view[base + k] = view_distance(depth_key[base + k], u);
    tri_id[base + k] = src_tri;
}

#if !TEXTURES
/* Pixels base .. base + n - 1 of row y, from column x0 on, each on its own setup triangle
   or none (vis_tri < 0), without transparent fragments: every lane gathers its triangle's
   data, and an empty lane shades setup triangle `some` (one of the span's) and stores the
   background instead.  Branch-free, so LLVM vectorizes the loop on its own (a vector-width
   hint warns: LLVM declines it when the program is built and vectorizes only when PoCL
   compiles the work-group function); the same shade_triangle per lane gives the same bits
   as the per-pixel path.  Variants with textures shade such spans per pixel. */
CLR_INLINE void shade_mixed_span(__global const TriSetup* tris, int some, int base, int x0,
                                 int y, int n, SHADE_SCENE_PARAMS,
                                 __global const float* depth_key,
                                 __global const int* vis_tri, __global uint* color,
                                 __global float* depth_view, __global int* tri_id)
{
    /* four 8-lane iterations in flight: their chains of dependent loads overlap (an
       interleave hint LLVM honours; a vector-width hint it declines here) */
#pragma clang loop interleave_count(4)
    for (int k = 0; k < n; ++k) {
        int s = vis_tri[base + k];
        bool empty = s < 0;
        __global const TriSetup* t = &tris[empty ? some : s];
        float r, g, b, opacity;
        shade_triangle(t, x0 + k, y, SHADE_SCENE_ARGS, &r, &g, &b, &opacity);
        color[base + k] = empty ? 0xff000000u : pack_rgba8(r, g, b);
        depth_view[base + k] = empty ? INFINITY : view_distance(depth_key[base + k], u);
        tri_id[base + k] = empty ? -1 : t->src_tri;
    }
}
#endif

/* Pixels base .. base + n - 1 of row y from column x0 on, each on its own setup triangle or
   none, without transparent fragments, few of them covered: every pixel cleared, then the
   covered ones, gathered into a list, shaded in a loop over that list */
CLR_INLINE void shade_sparse_span(__global const TriSetup* tris, int base, int x0, int y,
                                  int n, SHADE_SCENE_PARAMS, __global const float* depth_key,
                                  __global const int* vis_tri, __global uint* color,
                                  __global float* depth_view, __global int* tri_id)
{
    int lanes[SHADE_SPAN_PX];
    int m = 0;
    for (int k = 0; k < n; ++k) {
        lanes[m] = k;
        m += vis_tri[base + k] >= 0;
    }
    for (int k = 0; k < n; ++k) {
        color[base + k] = 0xff000000u;
        depth_view[base + k] = INFINITY;
        tri_id[base + k] = -1;
    }
    for (int j = 0; j < m; ++j) {
        int k = lanes[j];
        __global const TriSetup* t = &tris[vis_tri[base + k]];
        float r, g, b, opacity;
        shade_triangle(t, x0 + k, y, SHADE_SCENE_ARGS, &r, &g, &b, &opacity);
        color[base + k] = pack_rgba8(r, g, b);
        depth_view[base + k] = view_distance(depth_key[base + k], u);
        tri_id[base + k] = t->src_tri;
    }
}

/* Pixels base .. base + n - 1 of row y from column x0 on (a run of at most TILE_PX): cleared,
   shaded as one triangle's run, or each on its own (the general path) */
CLR_INLINE void shade_run(int base, int x0, int y, int n, __global const TriSetup* tris,
                          SHADE_SCENE_PARAMS, __global const float* depth_key,
                          __global const int* vis_tri, __global const uint* frag_offsets,
                          __global Fragment* frags, __global uint* color,
                          __global float* depth_view, __global int* tri_id)
{
    int first = vis_tri[base], differ = 0;      /* a bit-or reduction, vectorized */
    for (int k = 1; k < n; ++k)
        differ |= vis_tri[base + k] ^ first;
#if TRANSPARENCY
    bool uniform = differ == 0 && frag_offsets[base] == frag_offsets[base + n];
#else
    bool uniform = differ == 0;
#endif
    if (uniform && first < 0) {
        for (int k = 0; k < n; ++k) {
            color[base + k] = 0xff000000u;
            depth_view[base + k] = INFINITY;
            tri_id[base + k] = -1;
        }
    } else if (uniform) {         /* LLVM vectorizes this loop on its own (8 lanes) */
        __global const TriSetup* t = &tris[first];
        int src_tri = t->src_tri;
        for (int k = 0; k < n; ++k)
            shade_uniform_pixel(t, src_tri, base, k, x0, y, SHADE_SCENE_ARGS, depth_key,
                                color, depth_view, tri_id);
    } else {
        for (int k = 0; k < n; ++k)
            shade_any_pixel(base + k, x0 + k, y, tris, SHADE_SCENE_ARGS, depth_key, vis_tri,
                            frag_offsets, frags, color, depth_view, tri_id);
    }
}

/* One work-item per span of SHADE_SPAN_PX pixels of an image row (clraster/pipeline/shade.py
   launches that many); the paths as the head of this file describes them */
__kernel void shade(__global const TriSetup* restrict tris,
                    __global const TriIn* restrict tri_in,
                    __global const VertexOut* restrict verts,
                    __global const int* restrict vert_material,
                    __global const float2* restrict vert_uv,
                    __global const Material* restrict materials,
                    __global const TextureInfo* restrict texture_info,
                    __global const uchar4* restrict texels,
                    __constant const FrameUniforms* u, __constant const Light* lights,
                    __global const float* restrict depth_key,
                    __global const int* restrict vis_tri,
                    __global const uint* restrict frag_offsets,  /* W*H + 1 (TRANSPARENCY) */
                    __global Fragment* restrict frags,  /* frag_offsets[W*H], sorted here */
                    __global uint* restrict color,      /* RGBA8 (pack_rgba8) */
                    __global float* restrict depth_view, __global int* restrict tri_id)
{
    int width = (int)u->viewport.x, height = (int)u->viewport.y;
    int spans_x = (width + SHADE_SPAN_PX - 1) / SHADE_SPAN_PX;
    int span = get_global_id(0);
    int y = span / spans_x, x0 = (span % spans_x) * SHADE_SPAN_PX;
    if (y >= height) return;
    int n = min_int(SHADE_SPAN_PX, width - x0), base = y * width + x0;
#if !TEXTURES
    /* bit-or, max and sum reductions (no builtin max: a call into PoCL's library), which
       LLVM vectorizes; a short-circuit && it does not */
    int first = vis_tri[base], differ = 0, some = first, covered = first >= 0;
    for (int k = 1; k < n; ++k) {
        int s = vis_tri[base + k];
        differ |= s ^ first;
        some = s > some ? s : some;
        covered += s >= 0;
    }
#if TRANSPARENCY
    bool opaque = frag_offsets[base] == frag_offsets[base + n];
#else
    bool opaque = true;
#endif
    if (differ == 0 && first >= 0 && opaque) {
        __global const TriSetup* t = &tris[first];
        int src_tri = t->src_tri;
        /* 16-lane vectors, two at a time: their long chains of divisions, square roots and
           polynomials overlap.  The loop must vectorize (a hinted loop left scalar makes the
           build warn, and a build that warns bypasses the binary cache): its body holds no
           loop once lighting.h's light loops unroll. */
#pragma clang loop vectorize_width(16) interleave_count(2)
        for (int k = 0; k < n; ++k)
            shade_uniform_pixel(t, src_tri, base, k, x0, y, SHADE_SCENE_ARGS, depth_key,
                                color, depth_view, tri_id);
        return;
    }
    if (opaque && 4 * covered >= 3 * n) {
        shade_mixed_span(tris, some, base, x0, y, n, SHADE_SCENE_ARGS, depth_key, vis_tri,
                         color, depth_view, tri_id);
        return;
    }
    if (opaque && covered > 0) {
        shade_sparse_span(tris, base, x0, y, n, SHADE_SCENE_ARGS, depth_key, vis_tri, color,
                          depth_view, tri_id);
        return;
    }
#endif
    for (int k = 0; k < n; k += TILE_PX)
        shade_run(base + k, x0 + k, y, min_int(TILE_PX, n - k), tris, SHADE_SCENE_ARGS,
                  depth_key, vis_tri, frag_offsets, frags, color, depth_view, tri_id);
}
