/* Vertex transform stage (course text eq. 1-8, composed on the host in float64).
   One work-item per vertex: local (scene-origin-relative) position -> clip and camera space;
   normal -> camera space; Gouraud: the vertex is lit here (front and, two-sided, back). */
#include "lighting.h"

__kernel void transform(__global const float4* pos_local,      /* n_vertices */
                        __global const float4* normal_local,   /* n_vertices, any length */
                        __global const int* vert_material,     /* n_vertices */
                        __global const uint* vert_light_mask,  /* n_vertices */
                        const int n_vertices,
                        __constant const FrameUniforms* u,
                        __constant const Light* lights,
                        __global const Material* materials,
                        __global VertexOut* out)               /* n_vertices */
{
    int i = get_global_id(0);
    if (i >= n_vertices) return;
    float4 p = (float4)(pos_local[i].xyz, 1.0f);
    float4 nl = normal_local[i];
    VertexOut v;
    v.clip_pos = mat_rows_mul(u->clip_from_local, p);
    v.view_pos = mat_rows_mul(u->view_from_local, p);
    /* local -> camera is a rigid rotation plus translation: normals take the rotation alone */
    float4 n4 = mat_rows_mul(u->view_from_local, (float4)(nl.xyz, 0.0f));
    float3 n = safe_normalize(n4.xyz);
    v.view_normal = (float4)(n, 0.0f);
#if SHADING == SHADING_GOURAUD
    Material mat = materials[vert_material[i]];
    uint mask = vert_light_mask[i];
    v.color_front = (float4)(shade_point(v.view_pos.xyz, n, mat.diffuse.xyz, mat, lights,
                                         u->depth.w, mask), 1.0f);
#if TWO_SIDED
    v.color_back = (float4)(shade_point(v.view_pos.xyz, -n, mat.diffuse.xyz, mat, lights,
                                        u->depth.w, mask), 1.0f);
#else
    v.color_back = v.color_front;
#endif
#else
    v.color_front = (float4)(0.0f);
    v.color_back = (float4)(0.0f);
#endif
    out[i] = v;
}
