/* Exclusive prefix sum of n uints (out may alias in), run by setup (output offsets) and bin
   (bin offsets).  Three launches, no barriers, no local memory, no atomics:
     scan_chunk_sums     one work-item per chunk of SCAN_CHUNK elements: its sum (64-bit)
     scan_chunk_offsets  one work-item: exclusive scan of the chunk sums, total at [n_chunks]
     scan_apply          one work-item per chunk: the chunk's exclusive scan, out[n] = total
   The host reads the 64-bit total and refuses totals that do not fit the 32-bit offsets. */
#include "common.h"

__kernel void scan_chunk_sums(__global const uint* in, const uint n, __global ulong* chunk_sums)
{
    uint c = get_global_id(0);
    uint begin = c * SCAN_CHUNK;
    if (begin >= n) return;
    uint end = min(n, begin + SCAN_CHUNK);
    ulong sum = 0;
    for (uint i = begin; i < end; ++i) sum += in[i];
    chunk_sums[c] = sum;
}

__kernel void scan_chunk_offsets(__global ulong* chunk_sums, const uint n_chunks)
{
    ulong running = 0;
    for (uint c = 0; c < n_chunks; ++c) {
        ulong v = chunk_sums[c];
        chunk_sums[c] = running;
        running += v;
    }
    chunk_sums[n_chunks] = running;
}

__kernel void scan_apply(__global const uint* in, const uint n, __global const ulong* chunk_sums,
                         const uint n_chunks, __global uint* out)
{
    uint c = get_global_id(0);
    uint begin = c * SCAN_CHUNK;
    if (begin >= n) return;
    uint end = min(n, begin + SCAN_CHUNK);
    uint running = (uint)chunk_sums[c];
    for (uint i = begin; i < end; ++i) {
        uint v = in[i];
        out[i] = running;
        running += v;
    }
    if (c == n_chunks - 1) out[n] = (uint)chunk_sums[n_chunks];
}
