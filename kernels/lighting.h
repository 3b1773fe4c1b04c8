/* The lighting model (course text 8.2), run by transform (Gouraud, per vertex), setup (flat,
   per triangle) and shade (Phong, per pixel).  Variant options read here:
     PROJECTION       PROJECTION_PERSPECTIVE | PROJECTION_PARALLEL (the eye vector)
     NUM_DIR_LIGHTS, NUM_POINT_LIGHTS, NUM_SPOT_LIGHTS   lights in the __constant Light
                      array, in that order
     LIGHT_MASKS      1: each triangle carries a bit mask of the lights that reach it (lights
                      scoped by VRML Separators); 0: every light reaches everything
     ATTENUATION      1: point and spot lights fall off as 1/d^2 (the course text's model)
     FAST_MATH        1: built with -cl-fast-relaxed-math, Schlick's approximation of the
                      specular power                                                      */
#ifndef CLRASTER_LIGHTING_H
#define CLRASTER_LIGHTING_H
#include "common.h"

/* log2 x for x >= FLT_MIN: the exponent, plus log2 of the mantissa taken to
   [sqrt(1/2), sqrt(2)) as 2 atanh(t) / ln 2 with t = (m - 1) / (m + 1), |t| <= 0.172; the
   series to t^9 leaves under 1e-9, so the error is float rounding (about 2e-7 absolute). */
CLR_INLINE float log2_approx(float x)
{
    int bits = as_int(x);
    int e = ((bits >> 23) & 0xff) - 127;
    float m = as_float((bits & 0x007fffff) | 0x3f800000);          /* [1, 2) */
    bool big = m > 1.41421356f;
    m = big ? m * 0.5f : m;
    e = big ? e + 1 : e;
    float t = (m - 1.0f) / (m + 1.0f);
    float t2 = t * t;
    float atanh2 = t * (2.0f + t2 * (2.0f / 3.0f + t2 * (2.0f / 5.0f + t2 * (2.0f / 7.0f
                                                                        + t2 * (2.0f / 9.0f)))));
    return (float)e + atanh2 * 1.44269504f;
}

/* 2^y for y in [-126, 126]: 2^k (k = y rounded) by the exponent bits, times 2^f for
   f = y - k in [-1/2, 1/2] as exp(f ln 2) to the 7th power (truncation under 6e-9). */
CLR_INLINE float exp2_approx(float y)
{
    y = y > -126.0f ? (y < 126.0f ? y : 126.0f) : -126.0f;
    int k = (int)(y + (y >= 0.0f ? 0.5f : -0.5f));
    float z = (y - (float)k) * 0.693147181f;
    float p = 1.0f + z * (1.0f + z * (1.0f / 2.0f + z * (1.0f / 6.0f + z * (1.0f / 24.0f
              + z * (1.0f / 120.0f + z * (1.0f / 720.0f + z * (1.0f / 5040.0f)))))));
    return p * as_float((k + 127) << 23);
}

/* The lighting model below is written on scalars (x, y, z), branch-free, with every struct
   field read as a scalar (GLOBAL_SCALAR_OF, CONSTANT_SCALAR_OF): LLVM 14's loop vectorizer
   (PoCL's across work-items, and LLVM's own on a loop inside a kernel) gives up on a loop
   body that holds a vector-typed value (float3/float4 arithmetic or a float4 field load), a
   value returned as a struct, a call left in the loop, or a divergent branch around a store
   ("loop not vectorized: instruction return type cannot be vectorized" under
   POCL_VECTORIZER_REMARKS=1).  Shade calls the scalar form in its loops over the pixels of
   a span, which LLVM vectorizes (shade.cl); transform and setup call shade_point, its float3
   wrapper.  Each result is computed in the same operation order as the float3
   form, so both give the same bits. */

/* x^m for x in [0,1] as exp2(m log2 x) (the power builtin is slow and scalar on PoCL);
   x^0 = 1 for x > 0; 0 for x <= 0 */
CLR_INLINE float specular_power(float x, float m)
{
#if FAST_MATH   /* Schlick (1994): x^m ~ x / (m - m x + x), no transcendental at all */
    float p = x / (m - m * x + x);
#else
    float xs = x > 1.17549435e-38f ? x : 1.17549435e-38f;          /* FLT_MIN */
    float p = exp2_approx(m * log2_approx(xs));
#endif
    return x <= 0.0f ? 0.0f : (m > 0.0f ? p : 1.0f);
}

/* component k of a float4 field of the struct at ptr, read as one scalar */
#define GLOBAL_SCALAR_OF(ptr, field, k) (((__global const float*)&(ptr)->field)[k])
#define CONSTANT_SCALAR_OF(ptr, field, k) (((__constant const float*)&(ptr)->field)[k])

/* (x, y, z) scaled to unit length in place; zero stays zero (never NaN) */
CLR_INLINE void normalize_xyz(float* x, float* y, float* z)
{
    float len2 = *x * *x + *y * *y + *z * *z;
    float inv = len2 > 0.0f ? 1.0f / SQRT_F(len2) : 0.0f;
    *x *= inv;
    *y *= inv;
    *z *= inv;
}

/* The contribution of one light (course text eq. 15-17) added to (c_r, c_g, c_b): diffuse
   max(0,n.l) kd I, specular max(0,n.s)^m ks I with s = normalize(e + l) (= (e - i)/|e - i|,
   i = -l); nothing where n.l <= 0 or where the light does not reach (reach false). */
CLR_INLINE void add_light_term(float n_x, float n_y, float n_z, float l_x, float l_y, float l_z,
                               float e_x, float e_y, float e_z, float i_r, float i_g, float i_b,
                               float kd_r, float kd_g, float kd_b, float ks_r, float ks_g,
                               float ks_b, float m, bool reach, float* c_r, float* c_g,
                               float* c_b)
{
    float ndl = n_x * l_x + n_y * l_y + n_z * l_z;
    float s_x = e_x + l_x, s_y = e_y + l_y, s_z = e_z + l_z;
    normalize_xyz(&s_x, &s_y, &s_z);
    float spec = specular_power(n_x * s_x + n_y * s_y + n_z * s_z, m);
    bool lit = reach && ndl > 0.0f;
    *c_r += lit ? i_r * (ndl * kd_r + spec * ks_r) : 0.0f;
    *c_g += lit ? i_g * (ndl * kd_g + spec * ks_g) : 0.0f;
    *c_b += lit ? i_b * (ndl * kd_b + spec * ks_b) : 0.0f;
}

#if LIGHT_MASKS
#define LIGHT_REACHES(mask, i) ((((mask) >> (i)) & 1u) != 0u)
#else
#define LIGHT_REACHES(mask, i) 1
#endif

/* A positional light (point or spot) seen from (p_x, p_y, p_z): the intensity reaching it and
   the unit vector to the light; zero when the light lies on the surface itself (no
   direction) or, for a spot, when the point is outside its cone (spot factor
   cos^(128 dropOffRate) inside, as OpenGL). */
CLR_INLINE void positional_light(__constant const Light* li, float p_x, float p_y, float p_z,
                                 bool spot, float* l_x, float* l_y, float* l_z,
                                 float* i_r, float* i_g, float* i_b)
{
    float t_x = CONSTANT_SCALAR_OF(li, vector, 0) - p_x;
    float t_y = CONSTANT_SCALAR_OF(li, vector, 1) - p_y;
    float t_z = CONSTANT_SCALAR_OF(li, vector, 2) - p_z;
    float dist2 = t_x * t_x + t_y * t_y + t_z * t_z;
    bool has_dir = dist2 > 0.0f;
    float inv = has_dir ? 1.0f / SQRT_F(dist2) : 0.0f;
    *l_x = t_x * inv;
    *l_y = t_y * inv;
    *l_z = t_z * inv;
    float r = CONSTANT_SCALAR_OF(li, color, 0), g = CONSTANT_SCALAR_OF(li, color, 1);
    float b = CONSTANT_SCALAR_OF(li, color, 2);
#if ATTENUATION
    float fall = 1.0f / dist2;
    r *= fall;
    g *= fall;
    b *= fall;
#endif
    if (spot) {                     /* a compile-time constant once the light loop unrolls */
        float cos_angle = -(*l_x * CONSTANT_SCALAR_OF(li, spot, 0)
                            + *l_y * CONSTANT_SCALAR_OF(li, spot, 1)
                            + *l_z * CONSTANT_SCALAR_OF(li, spot, 2));
        float f = specular_power(cos_angle, CONSTANT_SCALAR_OF(li, color, 3));
        has_dir = has_dir && !(cos_angle < CONSTANT_SCALAR_OF(li, spot, 3));
        r *= f;
        g *= f;
        b *= f;
    }
    *i_r = has_dir ? r : 0.0f;
    *i_g = has_dir ? g : 0.0f;
    *i_b = has_dir ? b : 0.0f;
}

/* Lit colour (c_r, c_g, c_b) of a point p in camera space with normal n, clamped to [0,1]
   (course text 8.2.4): emissive ke + I_a ka + the lights, with diffuse colour kd (the
   material's, or interpolated per vertex), specular ks and exponent m.  Run by shade (Phong,
   per pixel) directly and through shade_point by transform (Gouraud, per vertex) and setup
   (flat, per triangle).  Light loops have compile-time trip counts and unroll fully (forced:
   left as loops past a few lights, they would keep shade's pixel loops from vectorizing). */
CLR_INLINE void shade_point_xyz(float p_x, float p_y, float p_z, float n_x, float n_y,
                                float n_z, float kd_r, float kd_g, float kd_b, float ka_r,
                                float ka_g, float ka_b, float ks_r, float ks_g, float ks_b,
                                float ke_r, float ke_g, float ke_b, float m,
                                __constant const Light* lights, float ambient, uint light_mask,
                                float* c_r, float* c_g, float* c_b)
{
#if PROJECTION == PROJECTION_PERSPECTIVE
    float e_x = -p_x, e_y = -p_y, e_z = -p_z;
    normalize_xyz(&e_x, &e_y, &e_z);
#else
    float e_x = 0.0f, e_y = 0.0f, e_z = 1.0f;
#endif
    float r = ke_r + ambient * ka_r, g = ke_g + ambient * ka_g, b = ke_b + ambient * ka_b;
#if NUM_DIR_LIGHTS > 0
#pragma unroll
    for (int i = 0; i < NUM_DIR_LIGHTS; ++i)
        add_light_term(n_x, n_y, n_z, CONSTANT_SCALAR_OF(&lights[i], vector, 0),
                       CONSTANT_SCALAR_OF(&lights[i], vector, 1),
                       CONSTANT_SCALAR_OF(&lights[i], vector, 2), e_x, e_y, e_z,
                       CONSTANT_SCALAR_OF(&lights[i], color, 0),
                       CONSTANT_SCALAR_OF(&lights[i], color, 1),
                       CONSTANT_SCALAR_OF(&lights[i], color, 2), kd_r, kd_g, kd_b, ks_r, ks_g,
                       ks_b, m, LIGHT_REACHES(light_mask, i), &r, &g, &b);
#endif
#if NUM_POINT_LIGHTS + NUM_SPOT_LIGHTS > 0
#pragma unroll
    for (int i = NUM_DIR_LIGHTS; i < NUM_DIR_LIGHTS + NUM_POINT_LIGHTS + NUM_SPOT_LIGHTS; ++i) {
        float l_x, l_y, l_z, i_r, i_g, i_b;
        positional_light(&lights[i], p_x, p_y, p_z, i >= NUM_DIR_LIGHTS + NUM_POINT_LIGHTS,
                         &l_x, &l_y, &l_z, &i_r, &i_g, &i_b);
        add_light_term(n_x, n_y, n_z, l_x, l_y, l_z, e_x, e_y, e_z, i_r, i_g, i_b, kd_r, kd_g,
                       kd_b, ks_r, ks_g, ks_b, m, LIGHT_REACHES(light_mask, i), &r, &g, &b);
    }
#endif
    *c_r = clamp01(r);
    *c_g = clamp01(g);
    *c_b = clamp01(b);
}

/* shade_point_xyz on float3 values and a private Material (transform, setup) */
/* shade_point_xyz with the ambient, specular, emissive colours and exponent of material
   *mat read as scalars in global memory (shade per pixel, setup's fast path per triangle) */
CLR_INLINE void shade_point_material(float p_x, float p_y, float p_z, float n_x, float n_y,
                                     float n_z, float kd_r, float kd_g, float kd_b,
                                     __global const Material* mat,
                                     __constant const Light* lights, float ambient,
                                     uint light_mask, float* c_r, float* c_g, float* c_b)
{
    shade_point_xyz(p_x, p_y, p_z, n_x, n_y, n_z, kd_r, kd_g, kd_b,
                    GLOBAL_SCALAR_OF(mat, ambient, 0), GLOBAL_SCALAR_OF(mat, ambient, 1),
                    GLOBAL_SCALAR_OF(mat, ambient, 2), GLOBAL_SCALAR_OF(mat, specular, 0),
                    GLOBAL_SCALAR_OF(mat, specular, 1), GLOBAL_SCALAR_OF(mat, specular, 2),
                    GLOBAL_SCALAR_OF(mat, emissive, 0), GLOBAL_SCALAR_OF(mat, emissive, 1),
                    GLOBAL_SCALAR_OF(mat, emissive, 2), GLOBAL_SCALAR_OF(mat, emissive, 3),
                    lights, ambient, light_mask, c_r, c_g, c_b);
}

CLR_INLINE float3 shade_point(float3 view_pos, float3 n, float3 kd, Material mat,
                              __constant const Light* lights, float ambient, uint light_mask)
{
    float r, g, b;
    shade_point_xyz(view_pos.x, view_pos.y, view_pos.z, n.x, n.y, n.z, kd.x, kd.y, kd.z,
                    mat.ambient.x, mat.ambient.y, mat.ambient.z, mat.specular.x,
                    mat.specular.y, mat.specular.z, mat.emissive.x, mat.emissive.y,
                    mat.emissive.z, mat.emissive.w, lights, ambient, light_mask, &r, &g, &b);
    return (float3)(r, g, b);
}

#endif
