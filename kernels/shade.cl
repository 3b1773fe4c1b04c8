/* Shading stage: one work-item per pixel, run after raster resolved visibility, so each pixel
   is shaded exactly once.  Writes the three outputs of a frame:
     color      RGBA8, byte = floor(255 c + 0.5) of the clamped colour; black where empty
     depth_view distance along the view axis; +inf where empty
     tri_id     the scene's (source) triangle index; -1 where empty
   Interpolation is perspective-correct: q_i = l_i/w are affine in screen space (planes from
   setup), l_i = q_i / (q0 + q1 + q2).  Straight-line code: PoCL vectorizes across pixels. */
#include "common.h"

__kernel void shade(__global const TriSetup* tris, __global const TriIn* tri_in,
                    __global const VertexOut* verts, __global const Material* materials,
                    __constant const FrameUniforms* u, __constant const Light* lights,
                    __global const float* depth_key, __global const int* vis_tri,
                    __global uchar4* color, __global float* depth_view, __global int* tri_id)
{
    int i = get_global_id(0);
    int width = (int)u->viewport.x, height = (int)u->viewport.y;
    if (i >= width * height) return;
    int s = vis_tri[i];
    if (s < 0) {
        color[i] = (uchar4)(0, 0, 0, 255);
        depth_view[i] = INFINITY;
        tri_id[i] = -1;
        return;
    }
    __global const TriSetup* t = &tris[s];
    float key = depth_key[i];
    float near = u->depth.x, far = u->depth.y;
#if PROJECTION == PROJECTION_PERSPECTIVE
    depth_view[i] = near / key;
#else
    depth_view[i] = near + (1.0f - key) * (far - near);
#endif
    tri_id[i] = t->src_tri;
    bool back = (t->flags & SETUP_FLAG_BACKFACING) != 0;
#if SHADING == SHADING_FLAT
    float3 c = t->flat_color.xyz;
#else
    float dx = (float)(i % width) + 0.5f - t->ref_px.x;
    float dy = (float)(i / width) + 0.5f - t->ref_px.y;
    float4 q = t->plane_c + t->plane_dx * dx + t->plane_dy * dy;
    float inv_sum = 1.0f / (q.x + q.y + q.z);
    float l0 = q.x * inv_sum, l1 = q.y * inv_sum, l2 = q.z * inv_sum;
    TriIn src = tri_in[t->src_tri];
    __global const VertexOut* v0 = &verts[src.v[0]];
    __global const VertexOut* v1 = &verts[src.v[1]];
    __global const VertexOut* v2 = &verts[src.v[2]];
#if SHADING == SHADING_GOURAUD
    float4 c4 = back ? l0 * v0->color_back + l1 * v1->color_back + l2 * v2->color_back
                     : l0 * v0->color_front + l1 * v1->color_front + l2 * v2->color_front;
    float3 c = clamp(c4.xyz, 0.0f, 1.0f);
#else
    float3 pos = l0 * v0->view_pos.xyz + l1 * v1->view_pos.xyz + l2 * v2->view_pos.xyz;
    float3 n = safe_normalize(l0 * v0->view_normal.xyz + l1 * v1->view_normal.xyz
                              + l2 * v2->view_normal.xyz);
    if (back) n = -n;
    float3 c = shade_point(pos, n, materials[src.material], lights, u->depth.w);
#endif
#endif
    uchar4 out;
    out.xyz = convert_uchar3_sat(floor(c * 255.0f + 0.5f));
    out.w = 255;
    color[i] = out;
}
