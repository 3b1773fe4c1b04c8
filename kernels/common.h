/* Shared helpers for every stage.  The generated header (constants, structs, row types) comes
   first, then the variant's -D options:
     SHADING          SHADING_FLAT | SHADING_GOURAUD | SHADING_PHONG
     PROJECTION       PROJECTION_PERSPECTIVE | PROJECTION_PARALLEL
     NUM_DIR_LIGHTS, NUM_POINT_LIGHTS, NUM_SPOT_LIGHTS   lights in the __constant Light
                      array, in that order
     LIGHT_MASKS      1: each triangle carries a bit mask of the lights that reach it (lights
                      scoped by VRML Separators); 0: every light reaches everything
     ATTENUATION      1: point and spot lights fall off as 1/d^2 (the course text's model)
     TWO_SIDED        1: back faces survive culling and are lit with the flipped normal
     TEXTURES, TEXTURE_FILTER, VERTEX_MATERIALS   see shade.cl
     SUBPIXEL_BITS    fixed-point precision of snapped vertices (setup, bin, raster)
     INTERPOLATION    0 perspective-correct, 1 affine in screen space (the course text's
                      scanline interpolation, eq. 10-14 and 19-24): setup's planes
     DEPTH_FORMAT     see raster.cl
     FAST_MATH        1: built with -cl-fast-relaxed-math, Schlick's approximation of the
                      specular power                                                      */
#ifndef CLRASTER_COMMON_H
#define CLRASTER_COMMON_H

/* the fixed-point grid: SUBPIXEL_BITS (4 or 8) comes from the variant; the range proof in
   clraster/pipeline/layout.py holds for 8 and so for fewer bits */
#define SUBPIXEL_SCALE (1 << SUBPIXEL_BITS)
#define SUBPIXEL_HALF (SUBPIXEL_SCALE >> 1)

#define SHADING_FLAT 0
#define SHADING_GOURAUD 1
#define SHADING_PHONG 2
#define PROJECTION_PERSPECTIVE 0
#define PROJECTION_PARALLEL 1
#define CULL_NONE 0
#define CULL_AUTO 1
#define CULL_BACK 2

/* rows[0..3] . p, written out so that no compiler fuses it differently from the numpy twin */
inline float4 mat_rows_mul(__constant const float4* rows, float4 p)
{
    return (float4)(rows[0].x * p.x + rows[0].y * p.y + rows[0].z * p.z + rows[0].w * p.w,
                    rows[1].x * p.x + rows[1].y * p.y + rows[1].z * p.z + rows[1].w * p.w,
                    rows[2].x * p.x + rows[2].y * p.y + rows[2].z * p.z + rows[2].w * p.w,
                    rows[3].x * p.x + rows[3].y * p.y + rows[3].z * p.z + rows[3].w * p.w);
}

/* unit vector, or zero for a zero vector (never NaN) */
inline float3 safe_normalize(float3 v)
{
    float len2 = dot(v, v);
    return len2 > 0.0f ? v * (1.0f / sqrt(len2)) : (float3)(0.0f);
}

/* x^m for x in [0,1] as exp2(m log2 x) (the power builtin is slow and scalar on PoCL);
   x^0 = 1 for x > 0; 0 for x <= 0 */
inline float specular_power(float x, float m)
{
    if (x <= 0.0f) return 0.0f;
#if FAST_MATH   /* Schlick (1994): x^m ~ x / (m - m x + x), no transcendental at all */
    return m > 0.0f ? x / (m - m * x + x) : 1.0f;
#else
    return m > 0.0f ? exp2(m * log2(x)) : 1.0f;
#endif
}

/* The contribution of one light (course text eq. 15-17): diffuse max(0,n.l) kd I, specular
   max(0,n.s)^m ks I with s = normalize(e + l) (= (e - i)/|e - i|, i = -l), none where n.l <= 0. */
inline float3 light_term(float3 n, float3 l, float3 e, float3 intensity, float3 kd,
                         Material mat)
{
    float ndl = dot(n, l);
    if (ndl <= 0.0f) return (float3)(0.0f);
    float3 s = safe_normalize(e + l);
    float spec = specular_power(dot(n, s), mat.emissive.w);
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
inline float3 positional_light(__constant const Light* li, float3 view_pos, bool spot,
                               float3* l_out)
{
    float3 to_light = li->vector.xyz - view_pos;
    float dist2 = dot(to_light, to_light);
    *l_out = (float3)(0.0f);
    if (dist2 <= 0.0f) return (float3)(0.0f);
    float3 l = to_light * (1.0f / sqrt(dist2));
    *l_out = l;
    float3 intensity = li->color.xyz;
#if ATTENUATION
    intensity *= 1.0f / dist2;
#endif
    if (spot) {
        float cos_angle = dot(-l, li->spot.xyz);
        if (cos_angle < li->spot.w) return (float3)(0.0f);
        intensity *= specular_power(cos_angle, li->color.w);
    }
    return intensity;
}

/* Lit colour of a point in camera space, clamped to [0,1] (course text 8.2.4), with diffuse
   colour kd (the material's, or interpolated per vertex).  Run by transform (Gouraud, per
   vertex), setup (flat, per triangle) and shade (Phong, per pixel).  Light loops have
   compile-time trip counts and unroll. */
inline float3 shade_point(float3 view_pos, float3 n, float3 kd, Material mat,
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
    return clamp(c, 0.0f, 1.0f);
}

#endif
