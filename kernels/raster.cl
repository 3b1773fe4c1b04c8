/* Tile rasterization stage: visibility only (depth key and setup-triangle index per pixel);
   shading runs once per visible pixel afterwards (shade.cl), so overdraw costs depth tests.

   One work-item per tile, walking the tile's list once; each entry rasterizes only the rows
   of the tile its pixel box meets, a row as one row_float / row_int vector of TILE_PX lanes:

        tile (tx, ty) = global id
            +----------------+
     row 0  |................|  <- the tile's depth keys and triangles: TILE_PX rows of
     row 1  |................|     vectors in private memory (2 x TILE_PX^2 x 4 bytes: 2 KB
       ...  |................|     at 16 px, L1-resident), written back once at the end
            +----------------+

   So a triangle of one or two rows (a fine mesh) costs one or two row tests, not one test
   per row of the tile.  No local memory, no barriers.  The tile's list (its bin, less what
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

__kernel void raster(__global const TriSetup* tris,
                     __global const uint2* tile_range,   /* n_tiles: [begin, end) */
                     __global const uint* tile_tris,
                     const int tiles_x, const int n_tiles,
                     __constant const FrameUniforms* u,
                     __global float* depth_key,          /* W*H, 0 where empty */
                     __global int* vis_tri,              /* W*H, -1 where empty */
                     __global const TriIn* tri_in,       /* n_triangles (alpha test) */
                     __global const float2* vert_uv,     /* n_vertices (alpha test) */
                     __global const TextureInfo* texture_info,
                     __global const uchar4* texels)
{
    int tile = get_global_id(0);
    if (tile >= n_tiles) return;
    int width = (int)u->viewport.x, height = (int)u->viewport.y;
    TileRow r = tile_row_of(tile, 0, tiles_x, width, tile_range);
    int y0 = r.y, x0 = r.x0;
    int last_row = min(TILE_PX, height - y0) - 1;
    float far_key = u->depth_format.x;

    float depth_l[TILE_PX * TILE_PX];
    int tri_l[TILE_PX * TILE_PX];
    for (int row = 0; row < TILE_PX; ++row) {
        vstore_row((row_float)(0.0f), row, depth_l);
        vstore_row((row_int)(-1), row, tri_l);
    }
    for (uint k = r.list_begin; k < r.list_end; ++k) {
        uint idx = tile_tris[k];
        __global const TriSetup* t = &tris[idx];
#if TRANSPARENCY
        if (t->flags & TRI_FLAG_BLEND) continue;
#endif
        int row0 = max(t->bbox_px.y - y0, 0), row1 = min(t->bbox_px.w - y0, last_row);
        for (int row = row0; row <= row1; ++row) {
            tile_row_move(&r, y0 + row);
            row_int covered = row_coverage(t, &r);
            if (!any(covered)) continue;
            row_float d = row_depth_key(t, &r, u);
            row_float depth = vload_row(row, depth_l);
            row_int pass = covered & (d > depth) & (d >= far_key);
#if ALPHA_TEST
            if ((t->flags & TRI_FLAG_ALPHA_TEST) && any(pass))
                pass = alpha_test_row(t, pass, x0, y0 + row, tri_in, vert_uv, texture_info,
                                      texels);
#endif
            vstore_row(select(depth, d, pass), row, depth_l);
            vstore_row(select(vload_row(row, tri_l), (row_int)((int)idx), pass), row, tri_l);
        }
    }
    int n_lanes = min(TILE_PX, width - x0);
    for (int row = 0; row <= last_row; ++row) {
        int base = (y0 + row) * width + x0;
        if (n_lanes == TILE_PX) {
            vstore_row(vload_row(row, depth_l), 0, depth_key + base);
            vstore_row(vload_row(row, tri_l), 0, vis_tri + base);
        } else {
            for (int i = 0; i < n_lanes; ++i) {
                depth_key[base + i] = depth_l[row * TILE_PX + i];
                vis_tri[base + i] = tri_l[row * TILE_PX + i];
            }
        }
    }
}
