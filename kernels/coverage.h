/* The coverage and depth key of one setup record on one tile row, shared by raster (opaque
   visibility) and fragments (the transparent lists), so both passes take exactly the same
   pixels.  Variant options read here: DEPTH_FORMAT (the integer formats quantise the key). */
#ifndef CLRASTER_COVERAGE_H
#define CLRASTER_COVERAGE_H
#include "common.h"
#include "fixed_point.h"

/* One tile row as raster and fragments walk it (tiles_x tiles a row of the image): its pixel
   y and first column x0, its lanes' columns and pixel centres, the same in subpixels (the
   grid of fixed_point.h), and the tile's list: tile_tris[list_begin .. list_end), setup indices in
   submission order (the TileLists of clraster/pipeline/coarse.py) */
typedef struct {
    int y, x0;
    row_int lane_x;                 /* the lanes' pixel columns */
    row_int valid;                  /* lanes inside the image */
    row_float center_x;             /* pixel centres, px */
    float center_y;
    row_long lane_subpx;            /* lane k at k * SUBPIXEL_SCALE from lane 0 */
    long x_subpx, y_subpx;          /* lane 0's pixel centre, subpx */
    uint list_begin, list_end;
} TileRow;

/* r moved to image row y (the same tile: its lanes are unchanged) */
CLR_INLINE void tile_row_move(TileRow* r, int y)
{
    r->y = y;
    r->center_y = (float)y + 0.5f;
    r->y_subpx = (long)y * SUBPIXEL_SCALE + SUBPIXEL_HALF;
}

/* row ``row`` (0 .. TILE_PX-1) of tile ``tile`` */
CLR_INLINE TileRow tile_row_of(int tile, int row, int tiles_x, int width,
                               __global const uint2* tile_range)
{
    TileRow r;
    r.x0 = (tile % tiles_x) << TILE_LOG2;
    r.lane_x = r.x0 + ROW_LANES;
    r.valid = r.lane_x < width;
    r.center_x = convert_row_float(r.lane_x) + 0.5f;
    r.lane_subpx = convert_row_long(ROW_LANES) * SUBPIXEL_SCALE;
    r.x_subpx = (long)r.x0 * SUBPIXEL_SCALE + SUBPIXEL_HALF;
    tile_row_move(&r, ((tile / tiles_x) << TILE_LOG2) + row);
    uint2 range = tile_range[tile];
    r.list_begin = range.x;
    r.list_end = range.y;
    return r;
}

/* the row of a work-group per tile, a work-item per row (fragments.cl) */
CLR_INLINE TileRow tile_row(int tiles_x, int width, __global const uint2* tile_range)
{
    return tile_row_of(get_group_id(0), get_local_id(0), tiles_x, width, tile_range);
}

/* The lanes of row r whose pixel centre t covers: all three edge functions >= 0 (the fill rule is
   already in C), within the image (valid) and the record's pixel box (a line's span,
   clraster/layout.py; for a triangle the box holds every pixel its edges cover).  Each edge function is linear in x,
   so its least and greatest over the row lie at the row's ends: a row that one edge leaves
   entirely negative is none, and a row that every edge covers entirely is all of the lanes
   in the image and the box, without the per-lane values. */
CLR_INLINE row_int row_coverage(__global const TriSetup* t, const TileRow* r)
{
    long x_subpx = r->x_subpx, y_subpx = r->y_subpx;
    row_long lane_subpx = r->lane_subpx;
    row_int lane_mask = r->valid & (r->lane_x >= t->bbox_px.x) & (r->lane_x <= t->bbox_px.z);
    const long row_span_subpx = (long)(TILE_PX - 1) * SUBPIXEL_SCALE;   /* lane 0 -> last */
    long a0 = t->edge_a[0], a1 = t->edge_a[1], a2 = t->edge_a[2];
    long s0 = a0 * x_subpx + (long)t->edge_b[0] * y_subpx + t->edge_c[0];
    long s1 = a1 * x_subpx + (long)t->edge_b[1] * y_subpx + t->edge_c[1];
    long s2 = a2 * x_subpx + (long)t->edge_b[2] * y_subpx + t->edge_c[2];
    long f0 = s0 + a0 * row_span_subpx, f1 = s1 + a1 * row_span_subpx;
    long f2 = s2 + a2 * row_span_subpx;
    if ((s0 < 0 && f0 < 0) || (s1 < 0 && f1 < 0) || (s2 < 0 && f2 < 0)) return (row_int)(0);
    if ((s0 | f0 | s1 | f1 | s2 | f2) >= 0) return lane_mask;
    row_long e0 = s0 + a0 * lane_subpx;
    row_long e1 = s1 + a1 * lane_subpx;
    row_long e2 = s2 + a2 * lane_subpx;
    return convert_row_int((e0 | e1 | e2) >= 0) & lane_mask;
}

/* Depth key d (a float or a row_float) in the variant's DEPTH_FORMAT: the integer formats
   quantise it to u->depth_format.y steps (monotone, as coarse.cl's culling relies on) */
#if DEPTH_FORMAT == DEPTH_FORMAT_INT24 || DEPTH_FORMAT == DEPTH_FORMAT_INT16
#define QUANTISED_KEY(d, u) \
    (2.0f - floor((2.0f - (d)) * (u)->depth_format.y + 0.5f) * (1.0f / (u)->depth_format.y))
#else
#define QUANTISED_KEY(d, u) (d)
#endif

/* The depth key of t at the pixel centres of row r, in the variant's
   DEPTH_FORMAT (larger is nearer; see raster.cl) */
CLR_INLINE row_float row_depth_key(__global const TriSetup* t, const TileRow* r,
                                   __constant const FrameUniforms* u)
{
    row_float d = t->plane_c.w + t->plane_dx.w * (r->center_x - t->ref_px.x)
                + t->plane_dy.w * (r->center_y - t->ref_px.y);
    return QUANTISED_KEY(d, u);
}

#endif
