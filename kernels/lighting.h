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

/* x^m for x in [0,1] as exp2(m log2 x) (the power builtin is slow and scalar on PoCL);
   x^0 = 1 for x > 0; 0 for x <= 0 */
CLR_INLINE float specular_power(float x, float m)
{
    if (x <= 0.0f) return 0.0f;
#if FAST_MATH   /* Schlick (1994): x^m ~ x / (m - m x + x), no transcendental at all */
    return m > 0.0f ? x / (m - m * x + x) : 1.0f;
#else
    float xs = x > 1.17549435e-38f ? x : 1.17549435e-38f;          /* FLT_MIN */
    return m > 0.0f ? exp2_approx(m * log2_approx(xs)) : 1.0f;
#endif
}

/* The contribution of one light (course text eq. 15-17): diffuse max(0,n.l) kd I, specular
   max(0,n.s)^m ks I with s = normalize(e + l) (= (e - i)/|e - i|, i = -l), none where n.l <= 0. */
CLR_INLINE float3 light_term(float3 n, float3 l, float3 e, float3 intensity, float3 kd,
                             Material mat)
{
    float ndl = dot3(n, l);
    if (ndl <= 0.0f) return (float3)(0.0f);
    float3 s = safe_normalize(e + l);
    float spec = specular_power(dot3(n, s), mat.emissive.w);
    return intensity * (ndl * kd + spec * mat.specular.xyz);
}

#if LIGHT_MASKS
#define LIGHT_REACHES(mask, i) ((((mask) >> (i)) & 1u) != 0u)
#else
#define LIGHT_REACHES(mask, i) 1
#endif

/* A positional light (point or spot): intensity reaching view_pos and the unit vector to the
   light; zero when the light lies on the surface itself (no direction) or, for a spot, when
   the point is outside its cone (spot factor cos^(128 dropOffRate) inside, as OpenGL). */
CLR_INLINE float3 positional_light(__constant const Light* li, float3 view_pos, bool spot,
                                   float3* l_out)
{
    float3 to_light = li->vector.xyz - view_pos;
    float dist2 = dot3(to_light, to_light);
    *l_out = (float3)(0.0f);
    if (dist2 <= 0.0f) return (float3)(0.0f);
    float3 l = to_light * (1.0f / SQRT_F(dist2));
    *l_out = l;
    float3 intensity = li->color.xyz;
#if ATTENUATION
    intensity *= 1.0f / dist2;
#endif
    if (spot) {                     /* a compile-time constant once the light loop unrolls */
        float cos_angle = -dot3(l, li->spot.xyz);
        if (cos_angle < li->spot.w) return (float3)(0.0f);
        intensity *= specular_power(cos_angle, li->color.w);
    }
    return intensity;
}

/* Lit colour of a point in camera space, clamped to [0,1] (course text 8.2.4), with diffuse
   colour kd (the material's, or interpolated per vertex).  Run by transform (Gouraud, per
   vertex), setup (flat, per triangle) and shade (Phong, per pixel).  Light loops have
   compile-time trip counts and unroll. */
CLR_INLINE float3 shade_point(float3 view_pos, float3 n, float3 kd, Material mat,
                              __constant const Light* lights, float ambient, uint light_mask)
{
#if PROJECTION == PROJECTION_PERSPECTIVE
    float3 e = safe_normalize(-view_pos);
#else
    float3 e = (float3)(0.0f, 0.0f, 1.0f);
#endif
    float3 c = mat.emissive.xyz + ambient * mat.ambient.xyz;
#if NUM_DIR_LIGHTS > 0
    for (int i = 0; i < NUM_DIR_LIGHTS; ++i)
        if (LIGHT_REACHES(light_mask, i))
            c += light_term(n, lights[i].vector.xyz, e, lights[i].color.xyz, kd, mat);
#endif
#if NUM_POINT_LIGHTS + NUM_SPOT_LIGHTS > 0
    for (int i = NUM_DIR_LIGHTS; i < NUM_DIR_LIGHTS + NUM_POINT_LIGHTS + NUM_SPOT_LIGHTS; ++i) {
        if (!LIGHT_REACHES(light_mask, i)) continue;
        float3 l;
        float3 intensity = positional_light(&lights[i], view_pos,
                                            i >= NUM_DIR_LIGHTS + NUM_POINT_LIGHTS, &l);
        c += light_term(n, l, e, intensity, kd, mat);
    }
#endif
    return clamp01_3(c);
}

#endif
