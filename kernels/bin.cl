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

   With few triangles there are few batches, and so few work-items each walking many tiles.
   The tile mode fills the same matrix from the other side: work-item (g, b) of a 2-D range
   tests TILE_PX tiles (one vector lane each) against every triangle of batch b, in order (bin_count_tiles, bin_fill_tiles);
   the counts, offsets and lists are the same as the batch walk's, bit for bit.  The host
   (clraster/pipeline/bin.py) picks the mode by a cost model.

   A triangle touches a tile when its pixel-centre box meets the tile and no edge function is
   negative at the tile corner (clamped to the box) where that edge is largest: exact integers,
   conservative (never misses a covered pixel).  A box within one tile is listed there
   without the edge test: most triangles of a fine mesh, whose records are then read for
   their box alone (the box and the edges share the record's second cache line, see
   layout.TRI_SETUP). */
#include "common.h"
#include "fixed_point.h"

inline bool tile_overlaps(__global const TriSetup* t, int tx, int ty)
{
    int x0 = max_int(tx << TILE_LOG2, t->bbox_px.x);
    int x1 = min_int((tx << TILE_LOG2) + TILE_PX - 1, t->bbox_px.z);
    int y0 = max_int(ty << TILE_LOG2, t->bbox_px.y);
    int y1 = min_int((ty << TILE_LOG2) + TILE_PX - 1, t->bbox_px.w);
    if (x0 > x1 || y0 > y1) return false;
    long ec[3] = {t->edge_c[0], t->edge_c[1], t->edge_c[2]};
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
    uint end = min_uint(n_tris, (b + 1) * batch_size);
    for (uint i = b * batch_size; i < end; ++i) {
        __global const TriSetup* t = &tris[i];
        int4 box = t->bbox_px;
        int tx0 = box.x >> TILE_LOG2, tx1 = box.z >> TILE_LOG2;
        int ty0 = box.y >> TILE_LOG2, ty1 = box.w >> TILE_LOG2;
        bool one_tile = tx0 == tx1 && ty0 == ty1;
        for (int ty = ty0; ty <= ty1; ++ty)
            for (int tx = tx0; tx <= tx1; ++tx)
                if (one_tile || tile_overlaps(t, tx, ty)) {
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

/* The tile mode's test, TILE_PX tiles at once (one row_int lane per tile, tile_overlaps'
   arithmetic in vectors so that it runs as SIMD): -1 where triangle t touches the tile. */
inline row_int tile_overlaps_row(__global const TriSetup* t, row_int tx, row_int ty)
{
    row_int x0 = max_row(tx << TILE_LOG2, (row_int)t->bbox_px.x);
    row_int x1 = min_row((tx << TILE_LOG2) + (TILE_PX - 1), (row_int)t->bbox_px.z);
    row_int y0 = max_row(ty << TILE_LOG2, (row_int)t->bbox_px.y);
    row_int y1 = min_row((ty << TILE_LOG2) + (TILE_PX - 1), (row_int)t->bbox_px.w);
    row_int hit = (x0 <= x1) & (y0 <= y1);
    int4 box = t->bbox_px;
    if ((box.x >> TILE_LOG2) == (box.z >> TILE_LOG2)
        && (box.y >> TILE_LOG2) == (box.w >> TILE_LOG2))
        return hit;                   /* a box within one tile: listed there, as bin_walk does */
    long ec[3] = {t->edge_c[0], t->edge_c[1], t->edge_c[2]};
    for (int k = 0; k < 3; ++k) {
        int a = t->edge_a[k], b = t->edge_b[k];
        row_long x = convert_row_long(a > 0 ? x1 : x0) * SUBPIXEL_SCALE + SUBPIXEL_HALF;
        row_long y = convert_row_long(b > 0 ? y1 : y0) * SUBPIXEL_SCALE + SUBPIXEL_HALF;
        hit &= convert_row_int((long)a * x + (long)b * y + ec[k] >= 0);
    }
    return hit;
}

/* The tile mode's walk: work-item (g, b) tests tiles g * TILE_PX + lane (row-major tile
   index) against batch b's triangles in submission order, counting per lane; with offsets
   given it writes each lane's triangles from offsets[slot] on (the fill pass).  The counts
   go to counts[slot] (the count pass) or nowhere. */
inline void bin_tile_walk(__global const TriSetup* tris, uint n_tris, uint batch_size,
                          uint n_batches, int tiles_x, uint n_tiles, __global uint* counts,
                          __global const uint* offsets, __global uint* bin_tris)
{
    uint g = get_global_id(0), b = get_global_id(1);
    uint t0 = g * TILE_PX;
    if (t0 >= n_tiles || b >= n_batches) return;
    row_int tile = (int)t0 + ROW_LANES;
    row_int valid = tile < (int)n_tiles;
    row_int tx = tile % tiles_x, ty = tile / tiles_x;
    int base[TILE_PX];                /* per lane: where its next triangle goes (fill) */
    for (int k = 0; k < TILE_PX; ++k)
        base[k] = (offsets != 0 && t0 + k < n_tiles) ? (int)offsets[(t0 + k) * n_batches + b] : 0;
    /* the pixel box of the work-item's tiles (one row, or the ends of two), to skip the
       triangles whose box misses all of them with one scalar test */
    int t_last = (int)min(t0 + TILE_PX, n_tiles) - 1;
    int ty0 = (int)t0 / tiles_x, ty1 = t_last / tiles_x;
    int px0 = ty0 == ty1 ? ((int)t0 % tiles_x) << TILE_LOG2 : 0;
    int px1 = ty0 == ty1 ? ((t_last % tiles_x) << TILE_LOG2) + TILE_PX - 1 : (tiles_x << TILE_LOG2) - 1;
    int py0 = ty0 << TILE_LOG2, py1 = (ty1 << TILE_LOG2) + TILE_PX - 1;
    row_int n = (row_int)(0);
    uint end = min(n_tris, (b + 1) * batch_size);
    for (uint i = b * batch_size; i < end; ++i) {
        int4 box = tris[i].bbox_px;
        if (box.x > px1 || box.z < px0 || box.y > py1 || box.w < py0) continue;
        row_int hit = tile_overlaps_row(&tris[i], tx, ty) & valid;
        if (offsets != 0 && any_row(hit)) {
            int lane_hit[TILE_PX], lane_n[TILE_PX];
            vstore_row(hit, 0, lane_hit);
            vstore_row(n, 0, lane_n);
            for (int k = 0; k < TILE_PX; ++k)
                if (lane_hit[k]) bin_tris[base[k] + lane_n[k]] = i;
        }
        n -= hit;                     /* hit is -1 in the lanes that count */
    }
    if (counts != 0) {
        int lane_n[TILE_PX];
        vstore_row(n, 0, lane_n);
        for (int k = 0; k < TILE_PX && t0 + k < n_tiles; ++k)
            counts[(t0 + k) * n_batches + b] = (uint)lane_n[k];
    }
}

__kernel void bin_count_tiles(__global const TriSetup* tris, const uint n_tris,
                              const uint batch_size, const uint n_batches, const int tiles_x,
                              const uint n_tiles,
                              __global uint* counts)      /* n_tiles * n_batches */
{
    bin_tile_walk(tris, n_tris, batch_size, n_batches, tiles_x, n_tiles, counts, 0, 0);
}

__kernel void bin_fill_tiles(__global const TriSetup* tris, const uint n_tris,
                             const uint batch_size, const uint n_batches, const int tiles_x,
                             const uint n_tiles,
                             __global const uint* offsets,  /* n_tiles * n_batches + 1 */
                             __global uint* bin_tris)       /* offsets[n_tiles * n_batches] */
{
    bin_tile_walk(tris, n_tris, batch_size, n_batches, tiles_x, n_tiles, 0, offsets, bin_tris);
}
