/* Shared helpers for every stage: inlining, the matrix product and plain arithmetic.  The
   generated header comes first (clraster/layout.py: constants and structs;
   clraster/pipeline/variants.py: the code of every choice of an option, as
   OPTION_CHOICE, e.g. DEPTH_FORMAT_INT16, SHADING_PHONG), then the -D options the stage
   reads (its Stage.OPTIONS).  Nothing here reads a variant option: fixed_point.h holds the
   subpixel grid (setup, bin, raster), lighting.h the lighting model (transform, setup,
   shade). */
#ifndef CLRASTER_COMMON_H
#define CLRASTER_COMMON_H

/* Helpers are always_inline: PoCL's work-group compiler only inlines those before it
   vectorizes a kernel across work-items, and a call left in the loop stops that. */
#define CLR_INLINE inline __attribute__((always_inline))

/* A hint that the cache line at p will be read soon (no value changes): clang's builtin,
   a prefetch instruction on PoCL's CPU device (where OpenCL's prefetch() does nothing
   measurable), OpenCL's prefetch() under other compilers */
#ifdef __clang__
#define PREFETCH_LINE(p) __builtin_prefetch(p)
#else
#define PREFETCH_LINE(p) prefetch((__global const char*)(p), 64)
#endif

/* rows[0..3] . p, written out so that no compiler fuses it differently from the numpy twin */
CLR_INLINE float4 mat_rows_mul(__constant const float4* rows, float4 p)
{
    return (float4)(rows[0].x * p.x + rows[0].y * p.y + rows[0].z * p.z + rows[0].w * p.w,
                    rows[1].x * p.x + rows[1].y * p.y + rows[1].z * p.z + rows[1].w * p.w,
                    rows[2].x * p.x + rows[2].y * p.y + rows[2].z * p.z + rows[2].w * p.w,
                    rows[3].x * p.x + rows[3].y * p.y + rows[3].z * p.z + rows[3].w * p.w);
}

/* Arithmetic without PoCL's library calls.  Its builtins (dot, sqrt, clamp, exp2, any,
   select, vloadn / vstoren,
   log2, ...) are calls into its kernel library that stay calls in the compiled work-group
   loop (POCL_VECTORIZER_REMARKS=1 lists them), so the helpers below are plain arithmetic,
   clang's sqrt intrinsic and polynomial exp2/log2.  PoCL does not vectorize transform or
   setup across work-items (LLVM 14 refuses their float3 code), so their early-outs stay
   branches; setup's fast path (triangles needing no clipping) is a branch-free scalar loop
   over a batch that LLVM's loop vectorizer takes instead, and the lighting model is scalar
   and branch-free (lighting.h) so that shade's loop over a span of pixels vectorizes. */
/* any lane of v negative (a mask of -1 / 0 lanes: any lane set), as OR folds of its halves:
   the builtin any() is such a library call, taken per triangle and row by raster */
CLR_INLINE bool any_row(row_int v)
{
#if TILE_PX == 16
    int8 h8 = v.lo | v.hi;
#else
    int8 h8 = v;
#endif
    int4 h4 = h8.lo | h8.hi;
    int2 h2 = h4.lo | h4.hi;
    return (h2.x | h2.y) < 0;
}

/* min / max of ints and of row_int lanes: the builtins are library calls */
CLR_INLINE int min_int(int a, int b) { return a < b ? a : b; }
CLR_INLINE int max_int(int a, int b) { return a > b ? a : b; }
CLR_INLINE uint min_uint(uint a, uint b) { return a < b ? a : b; }
CLR_INLINE row_int min_row(row_int a, row_int b) { return a < b ? a : b; }
CLR_INLINE row_int max_row(row_int a, row_int b) { return a > b ? a : b; }

/* A row vector in memory at the alignment of its lanes (an image row starts anywhere):
   stores through these are plain unaligned vector moves, where vstore_row is a call */
typedef row_float __attribute__((aligned(4))) row_float_unaligned;
typedef row_int __attribute__((aligned(4))) row_int_unaligned;

#if defined(__clang__)
#define SQRT_F(x) __builtin_sqrtf(x)   /* llvm.sqrt: correctly rounded, vectorizable */
#else
#define SQRT_F(x) sqrt(x)
#endif

CLR_INLINE float dot3(float3 a, float3 b)
{
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

/* x clamped to [0, 1]; NaN -> 0 (maxnum returns the number).  The llvm.maxnum/minnum
   intrinsics rather than compares and selects: LLVM's SLP vectorizer packs the three
   colour channels' compares into a <2 x i1> vector, and a vector value in the body stops
   the loop vectorizer (see lighting.h). */
CLR_INLINE float clamp01(float x)
{
    return __builtin_fminf(__builtin_fmaxf(x, 0.0f), 1.0f);
}

CLR_INLINE float3 clamp01_3(float3 c)
{
    return (float3)(clamp01(c.x), clamp01(c.y), clamp01(c.z));
}

/* unit vector, or zero for a zero vector (never NaN) */
CLR_INLINE float3 safe_normalize(float3 v)
{
    float len2 = dot3(v, v);
    float inv = len2 > 0.0f ? 1.0f / SQRT_F(len2) : 0.0f;
    return v * inv;
}

#endif
