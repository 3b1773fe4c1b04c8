/* Texture sampling (course text 8.4), run by shade (texel colour) and raster (the alpha
   test of cut-out textures), so that both read the same texel at a pixel.  Variant options
   read here:
     TEXTURE_FILTER    nearest, bilinear or mipmap (trilinear: the level of detail is
                       log2 of the larger screen-space derivative of the texel position,
                       taken analytically from the interpolation planes); wrap REPEAT or
                       CLAMP per axis                                                      */
/* floor, fmin, fmax, min, max and clamp as clang builtins or common.h's helpers: PoCL's are
   library calls (a tenth of a textured frame); length and log2 stay PoCL's, whose roundings
   the images keep. */
#ifndef CLRASTER_TEXTURE_H
#define CLRASTER_TEXTURE_H
#include "common.h"

CLR_INLINE int wrap_texel(int i, int size, bool clamp_mode)
{
    if (clamp_mode) return min_int(max_int(i, 0), size - 1);
    int m = i % size;
    return m < 0 ? m + size : m;
}

/* level k of a texture: its offset, width and height (levels are stored one after another) */
CLR_INLINE TextureInfo texture_level(TextureInfo ti, int level)
{
    int w = ti.width, h = ti.height, off = ti.offset;
    for (int k = 0; k < level; ++k) {
        off += w * h;
        w = max_int(1, w >> 1);
        h = max_int(1, h >> 1);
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
    float fx = __builtin_floorf(x), fy = __builtin_floorf(y);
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
    return fetch_texel(texels, ti, (int)__builtin_floorf(st.x * (float)ti.width),
                       (int)__builtin_floorf(st.y * (float)ti.height));
#elif TEXTURE_FILTER == TEXTURE_FILTER_BILINEAR
    return sample_bilinear(texels, ti, st);
#else
    float2 size = (float2)((float)ti.width, (float)ti.height);
    float rho = __builtin_fmaxf(length(d_dx * size), length(d_dy * size));
    float lod = rho > 1.0f ? log2(rho) : 0.0f;
    lod = __builtin_fminf(lod, (float)(ti.levels - 1));
    int l0 = (int)__builtin_floorf(lod);
    int l1 = min_int(l0 + 1, ti.levels - 1);
    float a = lod - (float)l0;
    float4 c0 = sample_bilinear(texels, texture_level(ti, l0), st);
    if (a == 0.0f) return c0;
    return c0 * (1.0f - a) + sample_bilinear(texels, texture_level(ti, l1), st) * a;
#endif
}

/* The texel of source triangle ``src`` at the pixel whose perspective-correct barycentrics
   are l0, l1, l2 (q = the interpolated planes of setup triangle t, inv_sum = 1 / (q0 + q1 +
   q2)): texture coordinates interpolated from the vertices, derivatives from the planes
   (mipmap only). */
CLR_INLINE float4 triangle_texel(__global const TriSetup* t, TriIn src,
                                 __global const float2* vert_uv,
                                 __global const TextureInfo* texture_info,
                                 __global const uchar4* texels,
                                 float l0, float l1, float l2, float inv_sum)
{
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
    return sample_texture(texels, ti, st, st_dx, st_dy);
}

#endif
