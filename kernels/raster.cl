/* Tile rasterization stage: visibility only (depth key and setup-triangle index per pixel);
   shading runs once per visible pixel afterwards (shade.cl), so overdraw costs depth tests.

   Two kernels walk a tile's list the same way and run the same per-row code (raster_row), so
   they give the same pixels; the host picks one by the bins' shape (clraster/pipeline/
   raster.py):

     raster_rows   one work-group per tile, one work-item per row: the row's depth keys and
                   triangles stay in two vector registers for the whole walk (large
                   triangles: every entry meets most rows)
     raster_tiles  one work-item per tile walking its list once; each entry rasterizes only
                   the rows of the tile its pixel box meets, the tile's TILE_PX rows of
                   vectors in private memory (2 x TILE_PX^2 x 4 bytes: 2 KB at 16 px,
                   L1-resident), written back once at the end

        tile (tx, ty)
            +----------------+
     row 0  |................|  a row = one row_float / row_int vector of TILE_PX lanes
     row 1  |................|
       ...  |................|
            +----------------+

   In raster_tiles a triangle of one or two rows (a fine mesh) costs one or two row tests,
   not one per row of the tile.  No local memory, no barriers.  The tile's list (its bin, less what
   coarse.cl culled) is walked in submission order; a pixel is taken when
   it is covered (all three edge functions >= 0: the fill rule is already in C) and its depth
   key is strictly greater (reversed depth: near/w or the parallel map, larger is nearer), so
   of equal depths the first submitted triangle wins.  Keys below the far key are clipped.

   DEPTH_FORMAT (the key, larger is nearer, always interpolated affinely in screen space):
     reversed  float32 reversed-Z, near / w: exact interpolation, relative precision everywhere
     zw     float32 2 - z01, z01 the standard [0,1] depth z/w (stored so that it keeps z01's
        absolute precision, as a float32 z/w buffer does): precision crowds at the near plane
     int24, int16  as zw, quantised to 24- or 16-bit integers (hardware Z-buffers of the course text)
     view_z  1 - distance / far interpolated affinely: the course text's naive view-space Z-buffer,
        wrong under perspective                                                           */
#include "coverage.h"

/* Transparent and cut-out triangles (variant options TRANSPARENCY, ALPHA_TEST; the classes
   come from setup in TriSetup.flags):
     TRI_FLAG_BLEND       skipped here: fragments.cl lists them in front of this pass's depth
     TRI_FLAG_ALPHA_TEST  a covered lane is kept only where the texel alpha is at least
                          ALPHA_TEST_THRESHOLD, sampled as shade samples it (texture.h, the
                          variant's TEXTURE_FILTER, perspective-correct coordinates)      */
#if ALPHA_TEST
#include "texture.h"

/* lanes of ``pass`` (row y, from x0) whose texel of cut-out triangle t is opaque enough */
CLR_INLINE row_int alpha_test_row(__global const TriSetup* t, row_int pass, int x0, int y,
                                  __global const TriIn* tri_in, __global const float2* vert_uv,
                                  __global const TextureInfo* texture_info,
                                  __global const uchar4* texels)
{
    int lanes[TILE_PX];
    vstore_row(pass, 0, lanes);
    TriIn src = tri_in[t->src_tri];
    float dy = (float)y + 0.5f - t->ref_px.y;
    for (int k = 0; k < TILE_PX; ++k) {
        if (!lanes[k]) continue;
        float dx = (float)(x0 + k) + 0.5f - t->ref_px.x;   /* as shade.cl interpolates */
        float4 q = t->plane_c + t->plane_dx * dx + t->plane_dy * dy;
        float inv_sum = 1.0f / (q.x + q.y + q.z);
        float4 texel = triangle_texel(t, src, vert_uv, texture_info, texels, q.x * inv_sum,
                                      q.y * inv_sum, q.z * inv_sum, inv_sum);
        if (!(texel.w >= ALPHA_TEST_THRESHOLD)) lanes[k] = 0;
    }
    return vload_row(0, lanes);
}
#endif

#define RASTER_ARGS __global const TriSetup* tris, \
        __global const uint2* tile_range,   /* n_tiles: [begin, end) */ \
        __global const uint* tile_tris, \
        const int tiles_x, const int n_tiles, \
        __constant const FrameUniforms* u, \
        __global float* depth_key,          /* W*H, 0 where empty */ \
        __global int* vis_tri,              /* W*H, -1 where empty */ \
        __global const TriIn* tri_in,       /* n_triangles (alpha test) */ \
        __global const float2* vert_uv,     /* n_vertices (alpha test) */ \
        __global const TextureInfo* texture_info, \
        __global const uchar4* texels

/* Entry idx (record t) on row r: the lanes it covers, nearer than *depth and not clipped
   (and, for a cut-out, opaque there) take its key and index */
CLR_INLINE void raster_row(__global const TriSetup* t, uint idx, const TileRow* r,
                           __constant const FrameUniforms* u, row_float* depth, row_int* tri,
                           __global const TriIn* tri_in, __global const float2* vert_uv,
                           __global const TextureInfo* texture_info,
                           __global const uchar4* texels)
{
    row_int covered = row_coverage(t, r);
    if (!any_row(covered)) return;
    row_float d = row_depth_key(t, r, u);
    row_int pass = covered & (d > *depth) & (d >= u->depth_format.x);
#if ALPHA_TEST
    if ((t->flags & TRI_FLAG_ALPHA_TEST) && any_row(pass))
        pass = alpha_test_row(t, pass, r->x0, r->y, tri_in, vert_uv, texture_info, texels);
#endif
    *depth = pass ? d : *depth;             /* the vector ?: picks by each lane's sign bit */
    *tri = pass ? (row_int)((int)idx) : *tri;
}

/* row r's depth keys and triangles to the image (lanes inside it) */
CLR_INLINE void store_row(const TileRow* r, int width, row_float depth, row_int tri,
                          __global float* depth_key, __global int* vis_tri)
{
    int base = r->y * width + r->x0;
    if (r->x0 + TILE_PX <= width) {
        *(__global row_float_unaligned*)(depth_key + base) = depth;
        *(__global row_int_unaligned*)(vis_tri + base) = tri;
    } else {
        float dl[TILE_PX]; int tl[TILE_PX];
        vstore_row(depth, 0, dl);
        vstore_row(tri, 0, tl);
        for (int i = 0; i < width - r->x0; ++i) {
            depth_key[base + i] = dl[i];
            vis_tri[base + i] = tl[i];
        }
    }
}

__kernel void raster_rows(RASTER_ARGS)
{
    int width = (int)u->viewport.x, height = (int)u->viewport.y;
    TileRow r = tile_row(tiles_x, width, tile_range);
    int y = r.y;
    if (y >= height) return;
    row_float depth = (row_float)(0.0f);
    row_int tri = (row_int)(-1);
    for (uint k = r.list_begin; k < r.list_end; ++k) {
        uint idx = tile_tris[k];
        __global const TriSetup* t = &tris[idx];
        if (y < t->bbox_px.y || y > t->bbox_px.w) continue;
#if TRANSPARENCY
        if (t->flags & TRI_FLAG_BLEND) continue;
#endif
        raster_row(t, idx, &r, u, &depth, &tri, tri_in, vert_uv, texture_info, texels);
    }
    store_row(&r, width, depth, tri, depth_key, vis_tri);
}

#define PREFETCH_ENTRIES 8   /* entries ahead whose setup records raster_tiles prefetches */

__kernel void raster_tiles(RASTER_ARGS)
{
    int tile = get_global_id(0);
    if (tile >= n_tiles) return;
    int width = (int)u->viewport.x, height = (int)u->viewport.y;
    TileRow r = tile_row_of(tile, 0, tiles_x, width, tile_range);
    int y0 = r.y;
    int last_row = min_int(TILE_PX, height - y0) - 1;

    row_float depth_rows[TILE_PX];
    row_int tri_rows[TILE_PX];
    for (int row = 0; row < TILE_PX; ++row) {
        depth_rows[row] = (row_float)(0.0f);
        tri_rows[row] = (row_int)(-1);
    }
    for (uint k = r.list_begin; k < r.list_end; ++k) {
        uint idx = tile_tris[k];
        __global const TriSetup* t = &tris[idx];
        /* the record of the entry PREFETCH_ENTRIES ahead asked for now (both of its cache
           lines that raster reads), so that its loads overlap this entry's rows: the
           entries of a fine mesh's tile are records far apart in memory */
        if (k + PREFETCH_ENTRIES < r.list_end) {
            __global const char* ahead =
                (__global const char*)&tris[tile_tris[k + PREFETCH_ENTRIES]];
            PREFETCH_LINE(ahead);
            PREFETCH_LINE(ahead + 64);
        }
#if TRANSPARENCY
        if (t->flags & TRI_FLAG_BLEND) continue;
#endif
        int row0 = max_int(t->bbox_px.y - y0, 0), row1 = min_int(t->bbox_px.w - y0, last_row);
        for (int row = row0; row <= row1; ++row) {
            tile_row_move(&r, y0 + row);
            raster_row(t, idx, &r, u, &depth_rows[row], &tri_rows[row], tri_in, vert_uv,
                       texture_info, texels);
        }
    }
    for (int row = 0; row <= last_row; ++row) {
        tile_row_move(&r, y0 + row);
        store_row(&r, width, depth_rows[row], tri_rows[row], depth_key, vis_tri);
    }
}
