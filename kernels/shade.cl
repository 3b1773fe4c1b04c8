/* Shading stage: one work-item per pixel, run after raster resolved visibility, so each pixel
   is shaded exactly once.  Writes the three outputs of a frame:
     color      RGBA8, byte = floor(255 c + 0.5) of the clamped colour; black where empty
     depth_view distance along the view axis; +inf where empty
     tri_id     the scene's (source) triangle index; -1 where empty
   Interpolation is perspective-correct: q_i = l_i/w are affine in screen space (planes from
   setup), l_i = q_i / (q0 + q1 + q2).  PoCL runs it as a scalar loop over the
   work-group's pixels: LLVM 14's loop vectorizer refuses its float3 code (see common.h).
   Variant options read here:
     TEXTURES          1: textured triangles modulate their lit colour by a texel (course
                       text 8.4; VRML 1.0 modulates); the texture coordinates interpolate
                       perspective-correctly; 0: no texture code at all
     TEXTURE_FILTER    as texture.h samples (nearest, bilinear or mipmap)
     VERTEX_MATERIALS  1: the diffuse colour interpolates between the vertices' materials
     TRANSPARENCY      1: each pixel blends its transparent fragments (fragments.cl) over
                       the opaque surface, nearest first; 0: no fragment code at all     */
#include "lighting.h"

#if TEXTURES
#include "texture.h"
#endif

/* The colour of setup triangle s at pixel (x, y), lit and textured, clamped to [0, 1]; .w
   its opacity (1 - transparency) * texel alpha, which only the blend of transparent
   fragments reads.  Run once for the opaque surface and once per transparent fragment. */
CLR_INLINE float4 shade_triangle(__global const TriSetup* tris, int s, int x, int y,
                                 __global const TriIn* tri_in,
                                 __global const VertexOut* verts,
                                 __global const int* vert_material,
                                 __global const float2* vert_uv,
                                 __global const Material* materials,
                                 __global const TextureInfo* texture_info,
                                 __global const uchar4* texels,
                                 __constant const FrameUniforms* u,
                                 __constant const Light* lights)
{
    __global const TriSetup* t = &tris[s];
    TriIn src = tri_in[t->src_tri];
#if SHADING != SHADING_FLAT || TEXTURES || (TRANSPARENCY && VERTEX_MATERIALS)
    float dx = (float)x + 0.5f - t->ref_px.x;
    float dy = (float)y + 0.5f - t->ref_px.y;
    float4 q = t->plane_c + t->plane_dx * dx + t->plane_dy * dy;
    float inv_sum = 1.0f / (q.x + q.y + q.z);
    float l0 = q.x * inv_sum, l1 = q.y * inv_sum, l2 = q.z * inv_sum;
#endif
#if SHADING == SHADING_FLAT
    float3 c = t->flat_color.xyz;
#else
    bool back = (t->flags & SETUP_FLAG_BACKFACING) != 0;
    __global const VertexOut* v0 = &verts[src.v[0]];
    __global const VertexOut* v1 = &verts[src.v[1]];
    __global const VertexOut* v2 = &verts[src.v[2]];
#if SHADING == SHADING_GOURAUD
    float4 c4 = back ? l0 * v0->color_back + l1 * v1->color_back + l2 * v2->color_back
                     : l0 * v0->color_front + l1 * v1->color_front + l2 * v2->color_front;
    float3 c = clamp01_3(c4.xyz);
#else
    float3 pos = l0 * v0->view_pos.xyz + l1 * v1->view_pos.xyz + l2 * v2->view_pos.xyz;
    float3 n = safe_normalize(l0 * v0->view_normal.xyz + l1 * v1->view_normal.xyz
                              + l2 * v2->view_normal.xyz);
    if (back) n = -n;
    Material mat = materials[src.material];
#if VERTEX_MATERIALS
    float3 kd = l0 * materials[vert_material[src.v[0]]].diffuse.xyz
              + l1 * materials[vert_material[src.v[1]]].diffuse.xyz
              + l2 * materials[vert_material[src.v[2]]].diffuse.xyz;
#else
    float3 kd = mat.diffuse.xyz;
#endif
    float3 c = shade_point(pos, n, kd, mat, lights, u->depth.w, src.light_mask);
#endif
    /* lines and points without normals: the material's diffuse colour, unlit (VRML 1.0) */
    if (t->flags & SETUP_FLAG_UNLIT) {
#if VERTEX_MATERIALS
        c = clamp01_3(l0 * materials[vert_material[src.v[0]]].diffuse.xyz
                      + l1 * materials[vert_material[src.v[1]]].diffuse.xyz
                      + l2 * materials[vert_material[src.v[2]]].diffuse.xyz);
#else
        c = clamp01_3(materials[src.material].diffuse.xyz);
#endif
    }
#endif
    float opacity = 1.0f;
#if TRANSPARENCY      /* diffuse.w: the transparency, interpolated as the diffuse colour */
#if VERTEX_MATERIALS
    opacity = 1.0f - (l0 * materials[vert_material[src.v[0]]].diffuse.w
                      + l1 * materials[vert_material[src.v[1]]].diffuse.w
                      + l2 * materials[vert_material[src.v[2]]].diffuse.w);
#else
    opacity = 1.0f - materials[src.material].diffuse.w;
#endif
#endif
#if TEXTURES
    if (src.texture >= 0) {
        float4 texel = triangle_texel(t, src, vert_uv, texture_info, texels, l0, l1, l2,
                                      inv_sum);
        c *= (texture_info[src.texture].flags & TEXTURE_FLAG_INTENSITY) ? texel.xxx
                                                                         : texel.xyz;
        opacity *= texel.w;
    }
#endif
    return (float4)(c, clamp01(opacity));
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

__kernel void shade(__global const TriSetup* tris, __global const TriIn* tri_in,
                    __global const VertexOut* verts, __global const int* vert_material,
                    __global const float2* vert_uv, __global const Material* materials,
                    __global const TextureInfo* texture_info, __global const uchar4* texels,
                    __constant const FrameUniforms* u, __constant const Light* lights,
                    __global const float* depth_key, __global const int* vis_tri,
                    __global const uint* frag_offsets,  /* W*H + 1 (TRANSPARENCY) */
                    __global Fragment* frags,           /* frag_offsets[W*H], sorted here */
                    __global uchar4* color, __global float* depth_view, __global int* tri_id)
{
    int i = get_global_id(0);
    int width = (int)u->viewport.x, height = (int)u->viewport.y;
    if (i >= width * height) return;
    int x = i % width, y = i / width;
    int s = vis_tri[i];
    float3 c = (float3)(0.0f);                  /* the background: black */
    if (s < 0) {
        depth_view[i] = INFINITY;
        tri_id[i] = -1;
    } else {
        float key = depth_key[i];
        float near = u->depth.x, far = u->depth.y;
        /* the distance the depth buffer holds, decoded from the variant's DEPTH_FORMAT */
#if DEPTH_FORMAT == DEPTH_FORMAT_VIEW_Z
        depth_view[i] = (1.0f - key) * far;
#elif PROJECTION == PROJECTION_PERSPECTIVE && DEPTH_FORMAT == DEPTH_FORMAT_REVERSED
        depth_view[i] = near / key;
#elif DEPTH_FORMAT == DEPTH_FORMAT_REVERSED
        depth_view[i] = near + (1.0f - key) * (far - near);
#elif PROJECTION == PROJECTION_PERSPECTIVE
        depth_view[i] = far * near / (far - (2.0f - key) * (far - near));
#else
        depth_view[i] = near + (2.0f - key) * (far - near);
#endif
        tri_id[i] = tris[s].src_tri;
        c = shade_triangle(tris, s, x, y, tri_in, verts, vert_material, vert_uv, materials,
                           texture_info, texels, u, lights).xyz;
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
    float3 acc = (float3)(0.0f);
    float transmit = 1.0f;
    for (uint k = begin; k < end && transmit != 0.0f; ++k) {   /* nothing shows past T = 0 */
        float4 cf = shade_triangle(tris, frags[k].setup, x, y, tri_in, verts, vert_material,
                                   vert_uv, materials, texture_info, texels, u, lights);
        acc += (transmit * cf.w) * cf.xyz;
        transmit *= 1.0f - cf.w;
    }
    c = clamp01_3(acc + transmit * c);
#endif
    /* c is in [0, 1]: truncation is floor(255 c + 0.5) */
    color[i] = (uchar4)((uchar)(int)(c.x * 255.0f + 0.5f), (uchar)(int)(c.y * 255.0f + 0.5f),
                        (uchar)(int)(c.z * 255.0f + 0.5f), (uchar)255);
}
