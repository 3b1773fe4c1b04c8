/* Binning stage: list every setup triangle in the bin of each tile it can touch, in
   submission order, with no atomics.

   Triangles are split into n_batches contiguous batches; work-item b owns batch b and one
   counter per tile in column b of a (tile x batch) matrix:

                  batch 0   batch 1  ...  batch B-1
       tile 0   [  c00       c01           c0B  ]     scanned row-major, so tile t's list is
       tile 1   [  c10       c11           c1B  ]     batch 0's triangles, then batch 1's, ...
       ...                                            = submission order

     bin_count  counts[t * B + b] = triangles of batch b touching tile t
     (scan)     offsets = exclusive scan of counts; bin of tile t: [offsets[t*B], offsets[(t+1)*B])
     bin_fill   the same walk, writing triangle indices (counts zeroed again, used as cursors)

   A triangle touches a tile when its pixel-centre box meets the tile and no edge function is
   negative at the tile corner (clamped to the box) where that edge is largest: exact integers,
   conservative (never misses a covered pixel). */
#include "common.h"
#include "fixed_point.h"

inline bool tile_overlaps(__global const TriSetup* t, int tx, int ty)
{
    int x0 = max(tx << TILE_LOG2, t->bbox_px.x), x1 = min((tx << TILE_LOG2) + TILE_PX - 1, t->bbox_px.z);
    int y0 = max(ty << TILE_LOG2, t->bbox_px.y), y1 = min((ty << TILE_LOG2) + TILE_PX - 1, t->bbox_px.w);
    if (x0 > x1 || y0 > y1) return false;
    long ec[3] = {t->edge_c.x, t->edge_c.y, t->edge_c.z};
    for (int k = 0; k < 3; ++k) {
        int a = t->edge_a[k], b = t->edge_b[k];
        long x = (long)(a > 0 ? x1 : x0) * SUBPIXEL_SCALE + SUBPIXEL_HALF;
        long y = (long)(b > 0 ? y1 : y0) * SUBPIXEL_SCALE + SUBPIXEL_HALF;
        if ((long)a * x + (long)b * y + ec[k] < 0) return false;
    }
    return true;
}

/* The walk both passes share: work-item b visits batch b's triangles and the tiles each
   touches, bumping its own (tile, b) counter; with bin_tris given it also writes the
   triangle at offsets[slot] + counter (the fill pass). */
inline void bin_walk(__global const TriSetup* tris, uint n_tris, uint batch_size,
                     uint n_batches, int tiles_x, __global uint* counters,
                     __global const uint* offsets, __global uint* bin_tris)
{
    uint b = get_global_id(0);
    if (b >= n_batches) return;
    uint end = min(n_tris, (b + 1) * batch_size);
    for (uint i = b * batch_size; i < end; ++i) {
        __global const TriSetup* t = &tris[i];
        for (int ty = t->bbox_px.y >> TILE_LOG2; ty <= (t->bbox_px.w >> TILE_LOG2); ++ty)
            for (int tx = t->bbox_px.x >> TILE_LOG2; tx <= (t->bbox_px.z >> TILE_LOG2); ++tx)
                if (tile_overlaps(t, tx, ty)) {
                    uint slot = (ty * tiles_x + tx) * n_batches + b;
                    if (bin_tris != 0) bin_tris[offsets[slot] + counters[slot]] = i;
                    counters[slot] += 1;
                }
    }
}

__kernel void bin_count(__global const TriSetup* tris, const uint n_tris, const uint batch_size,
                        const uint n_batches, const int tiles_x,
                        __global uint* counts)            /* n_tiles * n_batches, zeroed */
{
    bin_walk(tris, n_tris, batch_size, n_batches, tiles_x, counts, 0, 0);
}

__kernel void bin_fill(__global const TriSetup* tris, const uint n_tris, const uint batch_size,
                       const uint n_batches, const int tiles_x,
                       __global const uint* offsets,      /* n_tiles * n_batches + 1 */
                       __global uint* cursors,            /* n_tiles * n_batches, zeroed */
                       __global uint* bin_tris)           /* offsets[n_tiles * n_batches] */
{
    bin_walk(tris, n_tris, batch_size, n_batches, tiles_x, cursors, offsets, bin_tris);
}
