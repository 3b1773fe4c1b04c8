/* Read-back stage: the final colour image (RGBA8, from shade or resolve) packed to RGB8, so
   that the host copies the image a Frame hands out as it is, 3 bytes a pixel, instead of
   dropping the alpha byte with a strided copy on the host (15 ms at 1920x1080).

   One work-item per 4 pixels: 16 bytes in, 12 out, as 32-bit words with shifts on a
   little-endian device (the byte order makes a pixel's R the low byte of its word), else as
   byte vectors; the last work-item takes the 1-3 pixels left over byte by byte.  No loops
   and no local memory, so PoCL vectorizes it across work-items. */
#include "common.h"

__kernel void pack_rgb(const int n_px, __global const uchar* rgba, __global uchar* rgb)
{
    int g = get_global_id(0);
    int p = g * 4;
    if (p + 4 <= n_px) {
#ifdef __ENDIAN_LITTLE__
        uint4 w = ((__global const uint4*)rgba)[g];     /* 16-byte aligned: no vload call */
        __global uint* out = (__global uint*)rgb + 3 * g;
        out[0] = (w.x & 0xFFFFFFu) | (w.y << 24);
        out[1] = ((w.y >> 8) & 0xFFFFu) | (w.z << 16);
        out[2] = ((w.z >> 16) & 0xFFu) | (w.w << 8);
#else
        uchar16 q = vload16(g, rgba);
        vstore8(q.s01245689, 0, rgb + 12 * g);
        vstore4(q.sacde, 0, rgb + 12 * g + 8);
#endif
    } else if (p < n_px) {
        for (int k = p; k < n_px; ++k) {
            rgb[3 * k] = rgba[4 * k];
            rgb[3 * k + 1] = rgba[4 * k + 1];
            rgb[3 * k + 2] = rgba[4 * k + 2];
        }
    }
}
