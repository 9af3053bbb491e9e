/* Ray queries against a bounding volume hierarchy (see kernels/bvh.h for the layout). */

#include "bvh.h"

/* One ray per work item: origins and directions as float4 (w unused), a window [tmin, tmax]
 * per ray (float2). Out: t, barycentrics (u, v) and the original triangle index (-1: miss). */
kernel void bvh_trace(global const float4 *nodes, global const float4 *tris,
                      global const int *tri_index,
                      global const float4 *origins, global const float4 *directions,
                      global const float2 *windows,
                      global float *t_out, global float2 *uv_out, global int *tri_out)
{
    size_t i = get_global_id(0);
    float t, u, v;
    int k;
    float2 w = windows[i];
    int hit = bvh_nearest(nodes, tris, origins[i].xyz, directions[i].xyz, w.x, w.y,
                          &t, &u, &v, &k);
    t_out[i] = t;
    uv_out[i] = (float2)(u, v);
    tri_out[i] = hit ? tri_index[k] : -1;
}
