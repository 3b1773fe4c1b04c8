/* Layout check, run once per context: the size and field offsets of every shared struct as
   the device compiler sees them, compared by the host with the numpy dtypes. */
#include "common.h"

#define OFF(T, f) ((uint)(size_t)&(((T*)0)->f))

__kernel void layout_check(__global uint* out)
{
    uint k = 0;
    LAYOUT_CHECK_BODY
}
