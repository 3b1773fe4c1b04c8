/* The fixed-point grid of snapped vertices (setup, bin, raster): SUBPIXEL_BITS (4 or 8)
   comes from the variant; the range proof in clraster/layout.py holds for 8 and so
   for fewer bits. */
#ifndef CLRASTER_FIXED_POINT_H
#define CLRASTER_FIXED_POINT_H

#define SUBPIXEL_SCALE (1 << SUBPIXEL_BITS)
#define SUBPIXEL_HALF (SUBPIXEL_SCALE >> 1)

#endif
