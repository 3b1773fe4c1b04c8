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
     TEXTURE_FILTER    nearest, bilinear or mipmap (trilinear: the level of detail is
                       log2 of the larger screen-space derivative of the texel position,
                       taken analytically from the interpolation planes); wrap REPEAT or
                       CLAMP per axis
     VERTEX_MATERIALS  1: the diffuse colour interpolates between the vertices' materials */
#include "lighting.h"

#if TEXTURES
CLR_INLINE int wrap_texel(int i, int size, bool clamp_mode)
{
    if (clamp_mode) return clamp(i, 0, size - 1);
    int m = i % size;
    return m < 0 ? m + size : m;
}

/* level k of a texture: its offset, width and height (levels are stored one after another) */
CLR_INLINE TextureInfo texture_level(TextureInfo ti, int level)
{
    int w = ti.width, h = ti.height, off = ti.offset;
    for (int k = 0; k < level; ++k) {
        off += w * h;
        w = max(1, w >> 1);
        h = max(1, h >> 1);
    }
    ti.offset = off;
    ti.width = w;
    ti.height = h;
    return ti;
}

CLR_INLINE float4 fetch_texel(__global const uchar4* texels, TextureInfo ti, int x, int y)
{
    x = wrap_texel(x, ti.width, (ti.flags & TEXTURE_FLAG_CLAMP_S) != 0);
    y = wrap_texel(y, ti.height, (ti.flags & TEXTURE_FLAG_CLAMP_T) != 0);
    return convert_float4(texels[ti.offset + y * ti.width + x]) * (1.0f / 255.0f);
}

CLR_INLINE float4 sample_bilinear(__global const uchar4* texels, TextureInfo ti, float2 st)
{
    float x = st.x * (float)ti.width - 0.5f, y = st.y * (float)ti.height - 0.5f;
    float fx = floor(x), fy = floor(y);
    int x0 = (int)fx, y0 = (int)fy;
    float ax = x - fx, ay = y - fy;
    float4 c00 = fetch_texel(texels, ti, x0, y0), c10 = fetch_texel(texels, ti, x0 + 1, y0);
    float4 c01 = fetch_texel(texels, ti, x0, y0 + 1), c11 = fetch_texel(texels, ti, x0 + 1, y0 + 1);
    return (c00 * (1.0f - ax) + c10 * ax) * (1.0f - ay) + (c01 * (1.0f - ax) + c11 * ax) * ay;
}

/* texel colour at (s, t); rows run bottom-up (t = 0 is row 0); d_dx, d_dy: derivatives of
   (s, t) per pixel (mipmap only) */
CLR_INLINE float4 sample_texture(__global const uchar4* texels, TextureInfo ti, float2 st,
                             float2 d_dx, float2 d_dy)
{
#if TEXTURE_FILTER == TEXTURE_FILTER_NEAREST
    return fetch_texel(texels, ti, (int)floor(st.x * (float)ti.width),
                       (int)floor(st.y * (float)ti.height));
#elif TEXTURE_FILTER == TEXTURE_FILTER_BILINEAR
    return sample_bilinear(texels, ti, st);
#else
    float2 size = (float2)((float)ti.width, (float)ti.height);
    float rho = fmax(length(d_dx * size), length(d_dy * size));
    float lod = rho > 1.0f ? log2(rho) : 0.0f;
    lod = fmin(lod, (float)(ti.levels - 1));
    int l0 = (int)floor(lod);
    int l1 = min(l0 + 1, ti.levels - 1);
    float a = lod - (float)l0;
    float4 c0 = sample_bilinear(texels, texture_level(ti, l0), st);
    if (a == 0.0f) return c0;
    return c0 * (1.0f - a) + sample_bilinear(texels, texture_level(ti, l1), st) * a;
#endif
}
#endif

__kernel void shade(__global const TriSetup* tris, __global const TriIn* tri_in,
                    __global const VertexOut* verts, __global const int* vert_material,
                    __global const float2* vert_uv, __global const Material* materials,
                    __global const TextureInfo* texture_info, __global const uchar4* texels,
                    __constant const FrameUniforms* u, __constant const Light* lights,
                    __global const float* depth_key, __global const int* vis_tri,
                    __global uchar4* color, __global float* depth_view, __global int* tri_id)
{
    int i = get_global_id(0);
    int width = (int)u->viewport.x, height = (int)u->viewport.y;
    if (i >= width * height) return;
    int s = vis_tri[i];
    if (s < 0) {
        color[i] = (uchar4)(0, 0, 0, 255);
        depth_view[i] = INFINITY;
        tri_id[i] = -1;
        return;
    }
    __global const TriSetup* t = &tris[s];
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
    tri_id[i] = t->src_tri;
    TriIn src = tri_in[t->src_tri];
#if SHADING != SHADING_FLAT || TEXTURES
    float dx = (float)(i % width) + 0.5f - t->ref_px.x;
    float dy = (float)(i / width) + 0.5f - t->ref_px.y;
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
#if TEXTURES
    if (src.texture >= 0) {
        TextureInfo ti = texture_info[src.texture];
        float2 uv0 = vert_uv[src.v[0]], uv1 = vert_uv[src.v[1]], uv2 = vert_uv[src.v[2]];
        float2 st = l0 * uv0 + l1 * uv1 + l2 * uv2;
#if TEXTURE_FILTER == TEXTURE_FILTER_MIPMAP
        /* d l_i / dx = (dq_i/dx - l_i dS/dx) / S with S = q0 + q1 + q2 */
        float sdx = t->plane_dx.x + t->plane_dx.y + t->plane_dx.z;
        float sdy = t->plane_dy.x + t->plane_dy.y + t->plane_dy.z;
        float2 st_dx = ((t->plane_dx.x - l0 * sdx) * uv0 + (t->plane_dx.y - l1 * sdx) * uv1
                        + (t->plane_dx.z - l2 * sdx) * uv2) * inv_sum;
        float2 st_dy = ((t->plane_dy.x - l0 * sdy) * uv0 + (t->plane_dy.y - l1 * sdy) * uv1
                        + (t->plane_dy.z - l2 * sdy) * uv2) * inv_sum;
#else
        float2 st_dx = (float2)(0.0f), st_dy = (float2)(0.0f);
#endif
        float4 texel = sample_texture(texels, ti, st, st_dx, st_dy);
        c *= (ti.flags & TEXTURE_FLAG_INTENSITY) ? texel.xxx : texel.xyz;
    }
#endif
    /* c is in [0, 1]: truncation is floor(255 c + 0.5) */
    color[i] = (uchar4)((uchar)(int)(c.x * 255.0f + 0.5f), (uchar)(int)(c.y * 255.0f + 0.5f),
                        (uchar)(int)(c.z * 255.0f + 0.5f), (uchar)255);
}
