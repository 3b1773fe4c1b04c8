/* Fragment-list stage: per pixel, the transparent fragments (setup triangles flagged
   TRI_FLAG_BLEND) in front of the opaque surface raster left, sized by a count pass, in
   submission order; shade sorts each pixel's list by depth and blends it.

   One work-group per tile, one work-item per row of the tile, walking the tile's list in
   submission order exactly as raster.cl does (same list, coverage and depth key):

     fragment_count  counts[p] = blend fragments of pixel p nearer than depth_key[p]
     (scan)          offsets = exclusive scan of counts, offsets[W*H] = the total
     fragment_fill   the same walk, writing (depth key, setup index) at offsets[p] + k for
                     the k-th fragment of pixel p; the row's k live in a vector register

   No local memory, no barriers, no atomics: a pixel's list is written by the one
   work-item that owns its row, in bin order, so it is the same every run.  A fragment is
   kept when its pixel centre is covered and its key is strictly greater (nearer) than the
   opaque key and not below the far key, the test by which raster would have drawn it. */
#include "coverage.h"

/* The walk both passes share; with frags given (the fill pass) it writes the fragments at
   offsets[p] + k, else it writes each pixel's count to offsets[p]. */
CLR_INLINE void fragment_walk(__global const TriSetup* tris, __global const uint2* tile_range,
                              __global const uint* tile_tris, int tiles_x,
                              __constant const FrameUniforms* u, __global const float* depth_key,
                              __global uint* offsets, __global Fragment* frags)
{
    int width = (int)u->viewport.x, height = (int)u->viewport.y;
    TileRow r = tile_row(tiles_x, width, tile_range);
    int y = r.y, x0 = r.x0;
    if (y >= height) return;
    float far_key = u->depth_format.x;
    int base = y * width + x0, n_lanes = min(TILE_PX, width - x0);

    float opaque_l[TILE_PX];
    uint start_l[TILE_PX];
    for (int k = 0; k < TILE_PX; ++k) {
        opaque_l[k] = k < n_lanes ? depth_key[base + k] : 0.0f;
        start_l[k] = (frags != 0 && k < n_lanes) ? offsets[base + k] : 0u;
    }
    row_float opaque = vload_row(0, opaque_l);
    row_int count = (row_int)(0);
    for (uint k = r.list_begin; k < r.list_end; ++k) {
        uint idx = tile_tris[k];
        __global const TriSetup* t = &tris[idx];
        if (!(t->flags & TRI_FLAG_BLEND)) continue;
        if (y < t->bbox_px.y || y > t->bbox_px.w) continue;
        row_int covered = row_coverage(t, &r);
        if (!any_row(covered)) continue;
        row_float d = row_depth_key(t, &r, u);
        row_int pass = covered & (d > opaque) & (d >= far_key);
        if (!any_row(pass)) continue;
        if (frags != 0) {
            int pass_l[TILE_PX], count_l[TILE_PX];
            float d_l[TILE_PX];
            vstore_row(pass, 0, pass_l);
            vstore_row(count, 0, count_l);
            vstore_row(d, 0, d_l);
            for (int j = 0; j < TILE_PX; ++j)
                if (pass_l[j]) {
                    Fragment f;
                    f.depth_key = d_l[j];
                    f.setup = (int)idx;
                    frags[start_l[j] + (uint)count_l[j]] = f;
                }
        }
        count -= pass;                      /* pass lanes are -1 */
    }
    if (frags == 0) {
        int count_l[TILE_PX];
        vstore_row(count, 0, count_l);
        for (int k = 0; k < n_lanes; ++k) offsets[base + k] = (uint)count_l[k];
    }
}

__kernel void fragment_count(__global const TriSetup* tris,
                             __global const uint2* tile_range,  /* n_tiles: [begin, end) */
                             __global const uint* tile_tris,
                             const int tiles_x,
                             __constant const FrameUniforms* u,
                             __global const float* depth_key,   /* W*H, raster's opaque key */
                             __global uint* counts)             /* W*H (+1 for the scan) */
{
    fragment_walk(tris, tile_range, tile_tris, tiles_x, u, depth_key, counts, 0);
}

__kernel void fragment_fill(__global const TriSetup* tris,
                            __global const uint2* tile_range,
                            __global const uint* tile_tris,
                            const int tiles_x,
                            __constant const FrameUniforms* u,
                            __global const float* depth_key,
                            __global uint* offsets,             /* W*H + 1, scanned counts */
                            __global Fragment* frags)           /* offsets[W*H] */
{
    fragment_walk(tris, tile_range, tile_tris, tiles_x, u, depth_key, offsets, frags);
}
