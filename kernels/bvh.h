/* Bounding volume hierarchy traversal shared by kernels/mesh/bvh.cl and kernels/bake/bake.cl.
 *
 * Layout (built by heightnorm/mesh/bvh.py):
 *   nodes: two float4 per node. nodes[2i].xyz = box minimum, nodes[2i+1].xyz = box maximum;
 *          as_int(nodes[2i].w) = first child (internal; the second child follows it) or first
 *          triangle (leaf); as_int(nodes[2i+1].w) = triangle count, 0 for an internal node.
 *   tris:  three float4 per triangle in hierarchy order: v0, e1 = v1 - v0, e2 = v2 - v0.
 * Needs BVH_STACK (the deepest path the builder made, plus one) defined by the host.
 */

/* Barycentric slack of the triangle test: a ray through a shared edge or vertex hits at least
 * one of the triangles despite rounding (the meshes are not watertight in float otherwise; the
 * rounding grows with the origin's distance over the triangle's size: ~1e-7 * 4 / 0.003 for a
 * million-triangle mesh seen from the preview's eye). */
#define BVH_EDGE_SLACK 1e-4f

/* PoCL's fmin/fmax/fabs are library calls that honour NaN rules (2-3x slower traversal here);
 * plain selects are what the traversal needs. */
#define BVH_MIN(a, b) ((a) < (b) ? (a) : (b))
#define BVH_MAX(a, b) ((a) > (b) ? (a) : (b))
#define BVH_ABS(a) ((a) < 0.0f ? -(a) : (a))
#define BVH_DOT(a, b) ((a).x * (b).x + (a).y * (b).y + (a).z * (b).z)
#define BVH_CROSS(a, b) ((float3)((a).y * (b).z - (a).z * (b).y, (a).z * (b).x - (a).x * (b).z, \
                                  (a).x * (b).y - (a).y * (b).x))

#ifndef BVH_STACK
#error "BVH_STACK must be defined by the host"
#endif

/* Entry and exit distances of the ray o + t d through a box, as [t0, t1]. */
inline float2 bvh_slab(float3 o, float3 inv_d, float4 lo, float4 hi)
{
    /* o holds origin * inv_d here: one multiply-add per plane */
    float3 a = lo.xyz * inv_d - o;
    float3 b = hi.xyz * inv_d - o;
    float3 near = a < b ? a : b;
    float3 far = a < b ? b : a;
    float t0 = BVH_MAX(BVH_MAX(near.x, near.y), near.z);
    float t1 = BVH_MIN(BVH_MIN(far.x, far.y), far.z);
    /* widen by a few ulps so that rounding never loses a hit on a flat or grazed box */
    t0 -= BVH_ABS(t0) * 4.8e-7f + 1e-30f;
    t1 += BVH_ABS(t1) * 4.8e-7f + 1e-30f;
    return (float2)(t0, t1);
}

/* The smallest |t| of [t0, t1] clipped to [tmin, tmax], or INFINITY when they do not meet. */
inline float bvh_box_distance(float2 span, float tmin, float tmax)
{
    float t0 = BVH_MAX(span.x, tmin);
    float t1 = BVH_MIN(span.y, tmax);
    if (t0 > t1) return INFINITY;
    if (t0 <= 0.0f && t1 >= 0.0f) return 0.0f;
    return BVH_MIN(BVH_ABS(t0), BVH_ABS(t1));
}

/* Nearest hit to the origin, on either side of it, with tmin <= t <= tmax: the ray hits
 * triangle *tri (hierarchy order; -1 for none) at t = *t_out with barycentrics (1-u-v, u, v).
 * Moller-Trumbore, both faces. Returns 1 on a hit. */
inline int bvh_nearest(global const float4 *nodes, global const float4 *tris,
                       float3 o, float3 d, float tmin, float tmax,
                       float *t_out, float *u_out, float *v_out, int *tri_out)
{
    float3 dd = d;
    dd.x = BVH_ABS(dd.x) < 1e-20f ? (dd.x < 0.0f ? -1e-20f : 1e-20f) : dd.x;
    dd.y = BVH_ABS(dd.y) < 1e-20f ? (dd.y < 0.0f ? -1e-20f : 1e-20f) : dd.y;
    dd.z = BVH_ABS(dd.z) < 1e-20f ? (dd.z < 0.0f ? -1e-20f : 1e-20f) : dd.z;
    float3 inv_d = 1.0f / dd;
    float3 oid = o * inv_d;
    float best = INFINITY, best_t = 0.0f, best_u = 0.0f, best_v = 0.0f;
    int best_tri = -1;
    int stack[BVH_STACK];
    float stack_distance[BVH_STACK];
    int top = 0;
    int node = 0;
    if (bvh_box_distance(bvh_slab(oid, inv_d, nodes[0], nodes[1]), tmin, tmax) == INFINITY)
        node = -1;
    while (node >= 0) {
        float4 lo = nodes[2 * node];
        float4 hi = nodes[2 * node + 1];
        int count = as_int(hi.w);
        int first = as_int(lo.w);
        if (count > 0) {
            for (int k = first; k < first + count; ++k) {
                float3 v0 = tris[3 * k].xyz;
                float3 e1 = tris[3 * k + 1].xyz;
                float3 e2 = tris[3 * k + 2].xyz;
                float3 p = BVH_CROSS(d, e2);
                float det = BVH_DOT(e1, p);
                if (det == 0.0f) continue;
                float inv = 1.0f / det;
                float3 s = o - v0;
                float u = BVH_DOT(s, p) * inv;
                if (u < -BVH_EDGE_SLACK || u > 1.0f + BVH_EDGE_SLACK) continue;
                float3 q = BVH_CROSS(s, e1);
                float v = BVH_DOT(d, q) * inv;
                float t = BVH_DOT(e2, q) * inv;
                if (v >= -BVH_EDGE_SLACK && u + v <= 1.0f + BVH_EDGE_SLACK &&
                    t >= tmin && t <= tmax &&
                    BVH_ABS(t) < best) {
                    best = BVH_ABS(t); best_t = t; best_u = u; best_v = v; best_tri = k;
                }
            }
            node = -1;
        } else {
            float da = bvh_box_distance(
                bvh_slab(oid, inv_d, nodes[2 * first], nodes[2 * first + 1]), tmin, tmax);
            float db = bvh_box_distance(
                bvh_slab(oid, inv_d, nodes[2 * first + 2], nodes[2 * first + 3]), tmin, tmax);
            int near_child = first, far_child = first + 1;
            if (db < da) {
                float tmp = da; da = db; db = tmp;
                near_child = first + 1; far_child = first;
            }
            node = -1;
            if (da < best) {
                if (db < best) {
                    stack[top] = far_child;
                    stack_distance[top++] = db;
                }
                node = near_child;
            }
        }
        /* next: a stacked node that is still nearer than the best hit so far */
        while (node < 0 && top > 0) {
            --top;
            if (stack_distance[top] < best) node = stack[top];
        }
    }
    *t_out = best_t; *u_out = best_u; *v_out = best_v; *tri_out = best_tri;
    return best_tri >= 0;
}
