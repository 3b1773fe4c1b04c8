/* Coarse stage: hierarchical depth culling per tile.  A triangle of a tile's bin that lies
   wholly behind an opaque triangle covering the whole tile can take no pixel of it, so it is
   dropped before raster and fragments walk the tile: 64 screen-filling layers leave one or two
   entries a tile instead of 128.  The tiles' lists (tile_tris, tile_range) are what raster and
   fragments walk, in submission order; the host runs the trivial `tile_lists` kernel instead
   (the bins as they are) when its cost model expects nothing to cull
   (clraster/pipeline/coarse.py).

   key_ranges runs first, one work-item per setup record: its depth key range over its pixel
   box, so that most entries behind an occluder are dropped on one 8-byte load.  Then
   coarse, one work-item per tile; no local memory, no barriers, no atomics.
     1. back to front through the tile's bin (the last submitted first): an entry whose
        greatest depth key over its box, or else over the tile, is below the occluder key
        is dropped (its pixels in the tile lie in both), the others are
        written from the end of the tile's range downwards (so in submission order); an
        opaque triangle (not blended, not alpha-tested) that covers every pixel centre of the
        tile inside the image raises the occluder key to its least key over the tile.
     2. when the occluder key rose after entries were kept, those entries are filtered again
        by its final value (a bin submitted front to back).
   The depth keys are larger nearer (raster.cl).  The key ranges come from the plane at the
   tile's corner pixel centres, widened by KEY_SLACK of the plane's magnitude, since raster
   evaluates the same plane per pixel with other roundings; the integer depth formats
   quantise the widened ends (the quantisation is monotone).  So a dropped entry's key is
   below the occluder's at every pixel centre of the tile, and of equal keys none is
   dropped: raster's result is the same with the culled lists as with the bins. */
#include "coverage.h"

/* relative bound on the difference between two float32 evaluations of a depth plane at one
   point (a few roundings of terms of at most the plane's magnitude), with a wide margin */
#define KEY_SLACK 1e-6f

/* The tile's pixel centres: columns x0..x1 and rows y0..y1 inside the image */
typedef struct {
    int x0, x1, y0, y1;
    float cx0, cx1, cy0, cy1;       /* px */
    long sx0, sx1, sy0, sy1;        /* subpx */
} TileRect;

/* (least, greatest) depth key of t over the pixel centres [cx0, cx1] x [cy0, cy1] (px),
   widened (see above) */
CLR_INLINE float2 key_range(__global const TriSetup* t, float cx0, float cx1, float cy0,
                            float cy1, __constant const FrameUniforms* u)
{
    float c = t->plane_c.w;
    float u0 = t->plane_dx.w * (cx0 - t->ref_px.x), u1 = t->plane_dx.w * (cx1 - t->ref_px.x);
    float v0 = t->plane_dy.w * (cy0 - t->ref_px.y), v1 = t->plane_dy.w * (cy1 - t->ref_px.y);
    float slack = KEY_SLACK * (__builtin_fabsf(c)
                               + __builtin_fmaxf(__builtin_fabsf(u0), __builtin_fabsf(u1))
                               + __builtin_fmaxf(__builtin_fabsf(v0), __builtin_fabsf(v1)));
    float lo = c + __builtin_fminf(u0, u1) + __builtin_fminf(v0, v1) - slack;
    float hi = c + __builtin_fmaxf(u0, u1) + __builtin_fmaxf(v0, v1) + slack;
    return (float2)(QUANTISED_KEY(lo, u), QUANTISED_KEY(hi, u));
}

CLR_INLINE float2 tile_key_range(__global const TriSetup* t, const TileRect* r,
                                 __constant const FrameUniforms* u)
{
    return key_range(t, r->cx0, r->cx1, r->cy0, r->cy1, u);
}

/* Each record's key range over its pixel box (coarse's first test) */
__kernel void key_ranges(__global const TriSetup* tris, const uint n_setup,
                         __constant const FrameUniforms* u,
                         __global float2* box_keys)            /* n_setup */
{
    uint i = get_global_id(0);
    if (i >= n_setup) return;
    int4 b = tris[i].bbox_px;
    box_keys[i] = key_range(&tris[i], (float)b.x + 0.5f, (float)b.z + 0.5f, (float)b.y + 0.5f,
                            (float)b.w + 0.5f, u);
}

/* t is opaque and covers every pixel centre of the tile: the rect lies in its pixel box and
   each edge function is >= 0 at the rect's corner where it is least (exact, subpixels) */
CLR_INLINE bool covers_tile(__global const TriSetup* t, const TileRect* r)
{
    if (t->flags & (TRI_FLAG_BLEND | TRI_FLAG_ALPHA_TEST)) return false;
    int4 b = t->bbox_px;
    if (b.x > r->x0 || b.z < r->x1 || b.y > r->y0 || b.w < r->y1) return false;
    long c[3] = {t->edge_c[0], t->edge_c[1], t->edge_c[2]};
    for (int k = 0; k < 3; ++k) {
        long a = t->edge_a[k], e = t->edge_b[k];
        if (a * (a >= 0 ? r->sx0 : r->sx1) + e * (e >= 0 ? r->sy0 : r->sy1) + c[k] < 0)
            return false;
    }
    return true;
}

__kernel void coarse(__global const TriSetup* tris,
                     __global const uint* bin_offsets,   /* n_tiles * n_batches + 1 */
                     const uint n_batches,
                     __global const uint* bin_tris,
                     const int tiles_x, const int n_tiles,
                     __constant const FrameUniforms* u,
                     __global const float2* box_keys,    /* n_setup, from key_ranges */
                     __global uint* tile_tris,           /* n_entries: the kept, per tile */
                     __global uint2* tile_range)         /* n_tiles: [begin, end) */
{
    int tile = get_global_id(0);
    if (tile >= n_tiles) return;
    uint begin = bin_offsets[tile * n_batches], end = bin_offsets[(tile + 1) * n_batches];
    int width = (int)u->viewport.x, height = (int)u->viewport.y;
    TileRect r;
    r.x0 = (tile % tiles_x) << TILE_LOG2;
    r.y0 = (tile / tiles_x) << TILE_LOG2;
    r.x1 = min_int(r.x0 + TILE_PX, width) - 1;
    r.y1 = min_int(r.y0 + TILE_PX, height) - 1;
    r.cx0 = (float)r.x0 + 0.5f; r.cx1 = (float)r.x1 + 0.5f;
    r.cy0 = (float)r.y0 + 0.5f; r.cy1 = (float)r.y1 + 0.5f;
    r.sx0 = (long)r.x0 * SUBPIXEL_SCALE + SUBPIXEL_HALF;
    r.sx1 = (long)r.x1 * SUBPIXEL_SCALE + SUBPIXEL_HALF;
    r.sy0 = (long)r.y0 * SUBPIXEL_SCALE + SUBPIXEL_HALF;
    r.sy1 = (long)r.y1 * SUBPIXEL_SCALE + SUBPIXEL_HALF;

    float occluder = -INFINITY;
    bool refilter = false;
    uint out = end;
    for (uint k = end; k > begin; --k) {                 /* 1. back to front */
        uint idx = bin_tris[k - 1];
        if (box_keys[idx].y < occluder) continue;
        __global const TriSetup* t = &tris[idx];
        float2 key = tile_key_range(t, &r, u);
        if (key.y < occluder) continue;
        tile_tris[--out] = idx;
        if (key.x > occluder && covers_tile(t, &r)) {
            refilter |= out + 1 < end;
            occluder = key.x;
        }
    }
    uint last = end;
    if (refilter) {                                      /* 2. the final occluder key */
        last = out;
        for (uint k = out; k < end; ++k) {
            uint idx = tile_tris[k];
            if (!(box_keys[idx].y < occluder)
                && !(tile_key_range(&tris[idx], &r, u).y < occluder))
                tile_tris[last++] = idx;
        }
    }
    tile_range[tile] = (uint2)(out, last);
}

/* Without culling: the tiles' lists are their bins (one work-item per tile) */
__kernel void tile_lists(__global const uint* bin_offsets, const uint n_batches,
                         const int n_tiles, __global uint2* tile_range)
{
    int tile = get_global_id(0);
    if (tile >= n_tiles) return;
    tile_range[tile] = (uint2)(bin_offsets[tile * n_batches],
                               bin_offsets[(tile + 1) * n_batches]);
}
