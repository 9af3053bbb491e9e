/* Bounding volume hierarchy traversal shared by kernels/mesh/bvh.cl and kernels/bake/bake.cl.
 *
 * Layout (built by heightnorm/mesh/bvh.py):
 *   nodes: 4-wide nodes of BVH_NODE_ROWS (8) float4 each, one child per lane: rows 0-2 the
 *          children's box minima x, y, z, rows 3-5 their maxima; as_int4(row 6) = child,
 *          as_int4(row 7) = count: count > 0 a leaf of `count` triangles from `child`,
 *          count == 0 the 4-wide node `child`, count < 0 no child (its box is empty).
 *          The root is node 0.
 *   tris:  three float4 per triangle in hierarchy order: v0, e1 = v1 - v0, e2 = v2 - v0.
 * Needs BVH_STACK (three times the deepest level, plus one) defined by the host.
 *
 * The four children's boxes are tested at once (float4 lanes); leaves are tested when met,
 * inner children are visited nearest first, the others wait on the stack with their distance
 * and are skipped when a nearer hit has been found by then.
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
#if !defined(BVH_NODE_ROWS)
#error "BVH_NODE_ROWS: defined by the host (heightnorm/cl/constants.py)"
#endif

/* Moller-Trumbore, both faces, of triangles first .. first + count - 1 against o + t d: the
 * hit of smallest |t| within [tmin, tmax] that is nearer than *best replaces it. */
inline void bvh_leaf(global const float4 *tris, int first, int count, float3 o, float3 d,
                     float tmin, float tmax, float *best, float *best_t, float *best_u,
                     float *best_v, int *best_tri)
{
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
        if (v >= -BVH_EDGE_SLACK && u + v <= 1.0f + BVH_EDGE_SLACK && t >= tmin && t <= tmax &&
            BVH_ABS(t) < *best) {
            *best = BVH_ABS(t); *best_t = t; *best_u = u; *best_v = v; *best_tri = k;
        }
    }
}

#define BVH_MIN4(a, b) ((a) < (b) ? (a) : (b))
#define BVH_MAX4(a, b) ((a) > (b) ? (a) : (b))
#define BVH_ABS4(a) ((a) < 0.0f ? -(a) : (a))

/* bvh_leaf for four rays (float4 lanes) against each triangle in turn. */
inline void bvh_leaf4(global const float4 *tris, int first, int count, float4 ox, float4 oy,
                      float4 oz, float4 dx, float4 dy, float4 dz, float4 tmin, float4 tmax,
                      float4 *best, float4 *best_t, float4 *best_u, float4 *best_v,
                      int4 *best_tri)
{
    for (int k = first; k < first + count; ++k) {
        float4 v0 = tris[3 * k], e1 = tris[3 * k + 1], e2 = tris[3 * k + 2];
        float4 px = dy * e2.z - dz * e2.y, py = dz * e2.x - dx * e2.z;
        float4 pz = dx * e2.y - dy * e2.x;
        float4 det = e1.x * px + e1.y * py + e1.z * pz;
        float4 inv = 1.0f / det;
        float4 sx = ox - v0.x, sy = oy - v0.y, sz = oz - v0.z;
        float4 u = (sx * px + sy * py + sz * pz) * inv;
        float4 qx = sy * e1.z - sz * e1.y, qy = sz * e1.x - sx * e1.z;
        float4 qz = sx * e1.y - sy * e1.x;
        float4 v = (dx * qx + dy * qy + dz * qz) * inv;
        float4 t = (e2.x * qx + e2.y * qy + e2.z * qz) * inv;
        int4 hit = det != 0.0f && u >= -BVH_EDGE_SLACK && u <= 1.0f + BVH_EDGE_SLACK &&
                   v >= -BVH_EDGE_SLACK && u + v <= 1.0f + BVH_EDGE_SLACK && t >= tmin &&
                   t <= tmax && BVH_ABS4(t) < *best;
        *best = hit ? BVH_ABS4(t) : *best;
        *best_t = hit ? t : *best_t;
        *best_u = hit ? u : *best_u;
        *best_v = hit ? v : *best_v;
        *best_tri = hit ? (int4)(k) : *best_tri;
    }
}

/* Nearest hit to the origin, on either side of it, with tmin <= t <= tmax: the ray hits
 * triangle *tri (hierarchy order; -1 for none) at t = *t_out with barycentrics (1-u-v, u, v).
 * Returns 1 on a hit. */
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
    while (node >= 0) {
        global const float4 *q = nodes + BVH_NODE_ROWS * node;
        /* the four slabs at once: o holds origin * inv_d, one multiply-add per plane */
        float4 ax = q[0] * inv_d.x - oid.x, bx = q[3] * inv_d.x - oid.x;
        float4 ay = q[1] * inv_d.y - oid.y, by = q[4] * inv_d.y - oid.y;
        float4 az = q[2] * inv_d.z - oid.z, bz = q[5] * inv_d.z - oid.z;
        int4 child = as_int4(q[6]), count = as_int4(q[7]);
        float4 t0 = BVH_MAX4(BVH_MAX4(BVH_MIN4(ax, bx), BVH_MIN4(ay, by)), BVH_MIN4(az, bz));
        float4 t1 = BVH_MIN4(BVH_MIN4(BVH_MAX4(ax, bx), BVH_MAX4(ay, by)), BVH_MAX4(az, bz));
        /* widen by a few ulps so that rounding never loses a hit on a flat or grazed box */
        t0 -= BVH_ABS4(t0) * 4.8e-7f + 1e-30f;
        t1 += BVH_ABS4(t1) * 4.8e-7f + 1e-30f;
        t0 = BVH_MAX4(t0, (float4)(tmin));
        t1 = BVH_MIN4(t1, (float4)(tmax));
        /* the smallest |t| of the clipped span: 0 when it holds the origin */
        float4 dist = BVH_MIN4(BVH_ABS4(t0), BVH_ABS4(t1));
        dist = (t0 <= 0.0f && t1 >= 0.0f) ? (float4)(0.0f) : dist;
        dist = (t0 <= t1 && count >= 0) ? dist : (float4)(INFINITY);
        /* leaves first (they may bring best nearer), then the inner children by distance */
#define BVH_LEAF_LANE(L)                                                                  \
        if (count.L > 0 && dist.L < best)                                                 \
            bvh_leaf(tris, child.L, count.L, o, d, tmin, tmax, &best, &best_t, &best_u,   \
                     &best_v, &best_tri);
        BVH_LEAF_LANE(s0) BVH_LEAF_LANE(s1) BVH_LEAF_LANE(s2) BVH_LEAF_LANE(s3)
#undef BVH_LEAF_LANE
        /* inner children nearer than the best hit, sorted by distance (insertion, <= 4) */
        float nd[4];
        int nc[4];
        int m = 0;
#define BVH_TAKE(L)                                                                       \
        if (count.L == 0 && dist.L < best) {                                              \
            int j = m++;                                                                  \
            while (j > 0 && nd[j - 1] < dist.L) {                                         \
                nd[j] = nd[j - 1]; nc[j] = nc[j - 1]; --j;                                \
            }                                                                             \
            nd[j] = dist.L; nc[j] = child.L;                                              \
        }
        BVH_TAKE(s0) BVH_TAKE(s1) BVH_TAKE(s2) BVH_TAKE(s3)
#undef BVH_TAKE
        /* nd is farthest first: all but the last wait, the last (nearest) is next */
        node = -1;
        if (m > 0) {
            for (int j = 0; j < m - 1; ++j) {
                stack[top] = nc[j];
                stack_distance[top++] = nd[j];
            }
            node = nc[m - 1];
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

/* Four rays at once, one per float4 lane (a texel's samples: nearly the same ray), in one walk
 * of the tree: each lane gets what bvh_nearest gives it (a tie between two triangles may go
 * the other way). A node is entered when any lane's box distance is below that lane's best hit;
 * leaves test all four rays per triangle. Lanes with tmin > tmax take no part (-1 back).
 * Returns the lanes' triangles (hierarchy slots, -1 for none). */
inline int4 bvh_nearest4(global const float4 *nodes, global const float4 *tris,
                         float4 ox, float4 oy, float4 oz, float4 dx, float4 dy, float4 dz,
                         float4 tmin, float4 tmax, float4 *t_out, float4 *u_out, float4 *v_out)
{
    float4 sdx = BVH_ABS4(dx) < 1e-20f ? (dx < 0.0f ? (float4)(-1e-20f) : (float4)(1e-20f)) : dx;
    float4 sdy = BVH_ABS4(dy) < 1e-20f ? (dy < 0.0f ? (float4)(-1e-20f) : (float4)(1e-20f)) : dy;
    float4 sdz = BVH_ABS4(dz) < 1e-20f ? (dz < 0.0f ? (float4)(-1e-20f) : (float4)(1e-20f)) : dz;
    float4 ix = 1.0f / sdx, iy = 1.0f / sdy, iz = 1.0f / sdz;
    float4 oix = ox * ix, oiy = oy * iy, oiz = oz * iz;
    float4 best = (float4)(INFINITY), best_t = (float4)(0.0f), best_u = (float4)(0.0f);
    float4 best_v = (float4)(0.0f);
    int4 best_tri = (int4)(-1);
    int stack[BVH_STACK];
    float4 stack_distance[BVH_STACK];
    int top = 0;
    int node = 0;
    while (node >= 0) {
        global const float4 *q = nodes + BVH_NODE_ROWS * node;
        float4 lox = q[0], loy = q[1], loz = q[2], hix = q[3], hiy = q[4], hiz = q[5];
        int4 child = as_int4(q[6]), count = as_int4(q[7]);
        float4 nd[4];
        int nc[4];
        float key[4];
        int m = 0;
#define BVH_CHILD4(L)                                                                     \
        if (count.L >= 0) {                                                               \
            float4 ax = lox.L * ix - oix, bx = hix.L * ix - oix;                          \
            float4 ay = loy.L * iy - oiy, by = hiy.L * iy - oiy;                          \
            float4 az = loz.L * iz - oiz, bz = hiz.L * iz - oiz;                          \
            float4 t0 = BVH_MAX4(BVH_MAX4(BVH_MIN4(ax, bx), BVH_MIN4(ay, by)),            \
                                 BVH_MIN4(az, bz));                                       \
            float4 t1 = BVH_MIN4(BVH_MIN4(BVH_MAX4(ax, bx), BVH_MAX4(ay, by)),            \
                                 BVH_MAX4(az, bz));                                       \
            t0 -= BVH_ABS4(t0) * 4.8e-7f + 1e-30f;                                        \
            t1 += BVH_ABS4(t1) * 4.8e-7f + 1e-30f;                                        \
            t0 = BVH_MAX4(t0, tmin);                                                      \
            t1 = BVH_MIN4(t1, tmax);                                                      \
            float4 dist = BVH_MIN4(BVH_ABS4(t0), BVH_ABS4(t1));                           \
            dist = (t0 <= 0.0f && t1 >= 0.0f) ? (float4)(0.0f) : dist;                    \
            dist = t0 <= t1 ? dist : (float4)(INFINITY);                                  \
            int4 need = dist < best;                                                      \
            if (need.x | need.y | need.z | need.w) {                                      \
                if (count.L > 0) {                                                        \
                    bvh_leaf4(tris, child.L, count.L, ox, oy, oz, dx, dy, dz, tmin, tmax, \
                              &best, &best_t, &best_u, &best_v, &best_tri);               \
                } else {                                                                  \
                    nd[m] = dist;                                                         \
                    nc[m] = child.L;                                                      \
                    float4 kd = need ? dist : (float4)(INFINITY);                         \
                    key[m++] = BVH_MIN(BVH_MIN(kd.x, kd.y), BVH_MIN(kd.z, kd.w));         \
                }                                                                         \
            }                                                                             \
        }
        BVH_CHILD4(s0) BVH_CHILD4(s1) BVH_CHILD4(s2) BVH_CHILD4(s3)
#undef BVH_CHILD4
        /* the inner children still needed by some lane, nearest (by the smallest lane
         * distance) last; all but it wait on the stack */
        int order[4] = {0, 1, 2, 3};
        for (int a = 1; a < m; ++a) {
            int j = a, o = order[a];
            while (j > 0 && key[order[j - 1]] < key[o]) {
                order[j] = order[j - 1];
                --j;
            }
            order[j] = o;
        }
        int prev = -1;
        for (int j = 0; j < m; ++j) {
            int o = order[j];
            int4 still = nd[o] < best;
            if (!(still.x | still.y | still.z | still.w)) continue;
            if (prev >= 0) {
                stack[top] = nc[prev];
                stack_distance[top++] = nd[prev];
            }
            prev = o;
        }
        node = prev >= 0 ? nc[prev] : -1;
        while (node < 0 && top > 0) {
            --top;
            int4 still = stack_distance[top] < best;
            if (still.x | still.y | still.z | still.w) node = stack[top];
        }
    }
    *t_out = best_t; *u_out = best_u; *v_out = best_v;
    return best_tri;
}
