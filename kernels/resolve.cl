/* Resolve stage (antialiasing by supersampling): one work-item per output pixel averages its
   SSAA_FACTOR x SSAA_FACTOR samples, rendered by the other stages at that many times the
   resolution.  Colour: the mean of the samples' bytes, rounded; depth: the nearest sample's;
   triangle id: that of the nearest covered sample (-1 when none is covered). */
#include "common.h"

__kernel void resolve(const int out_width, const int out_height,
                      __global const uchar4* color_in, __global const float* depth_in,
                      __global const int* id_in,            /* (W*F) x (H*F) samples */
                      __global uchar4* color, __global float* depth, __global int* tri_id)
{
    int i = get_global_id(0);
    if (i >= out_width * out_height) return;
    int x = i % out_width, y = i / out_width;
    int in_width = out_width * SSAA_FACTOR;
    uint4 sum = (uint4)(0);
    float best = INFINITY;
    int best_id = -1;
    for (int sy = 0; sy < SSAA_FACTOR; ++sy)
        for (int sx = 0; sx < SSAA_FACTOR; ++sx) {
            int k = (y * SSAA_FACTOR + sy) * in_width + x * SSAA_FACTOR + sx;
            sum += convert_uint4(color_in[k]);
            if (depth_in[k] < best) { best = depth_in[k]; best_id = id_in[k]; }
        }
    uint n = SSAA_FACTOR * SSAA_FACTOR;
    color[i] = convert_uchar4((sum + n / 2) / n);
    depth[i] = best;
    tri_id[i] = best_id;
}
