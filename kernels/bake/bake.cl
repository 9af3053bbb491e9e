/* Baking a high-poly mesh into the UV layout of a low-poly one (heightnorm/bake/baker.py).
 *
 * One work item per covered texel; it casts SAMPLES rays (sample offsets inside the texel
 * from the host) from the low-poly surface and sums, over the samples that hit, the high-poly
 * normal expressed in the low poly's MikkTSpace frame, the signed distance along the ray
 * (height), and the ambient occlusion seen from the hit (AO_RAYS > 0). The samples go through
 * the hierarchy four at a time (bvh_nearest4: a texel's rays are nearly the same ray, so one
 * walk serves them; 1.5x faster than four walks at 4 samples, the same hits), the last
 * SAMPLES % 4 one at a time (a packet of fewer is slower than single rays).
 *
 * Host defines: BVH_STACK (kernels/bvh.h), SAMPLES, AO_RAYS, and CAGE when a cage is given.
 */

#include "bvh.h"

/* The point of triangle (a, b, c) nearest p, in 2D, as barycentrics (1 - u - v, u, v). */
inline float3 nearest_barycentrics(float2 p, float2 a, float2 b, float2 c)
{
    float2 e1 = b - a, e2 = c - a, q = p - a;
    float det = e1.x * e2.y - e1.y * e2.x;
    if (det == 0.0f) return (float3)(1.0f / 3.0f, 1.0f / 3.0f, 1.0f / 3.0f);
    float u = (q.x * e2.y - q.y * e2.x) / det;
    float v = (e1.x * q.y - e1.y * q.x) / det;
    if (u >= 0.0f && v >= 0.0f && u + v <= 1.0f) return (float3)(1.0f - u - v, u, v);
    /* outside: the nearest point of the three edges */
    float2 pts[3] = {a, b, c};
    float best = INFINITY;
    float3 out = (float3)(1.0f, 0.0f, 0.0f);
    for (int k = 0; k < 3; ++k) {
        float2 s = pts[k], e = pts[(k + 1) % 3] - pts[k];
        float len2 = dot(e, e);
        float f = len2 > 0.0f ? fmin(fmax(dot(p - s, e) / len2, 0.0f), 1.0f) : 0.0f;
        float2 d = s + f * e - p;
        float dist = dot(d, d);
        if (dist < best) {
            best = dist;
            float w[3] = {0.0f, 0.0f, 0.0f};
            w[k] = 1.0f - f;
            w[(k + 1) % 3] = f;
            out = (float3)(w[0], w[1], w[2]);
        }
    }
    return out;
}

inline uint hash_u32(uint x)
{
    x ^= x >> 16; x *= 0x7feb352dU; x ^= x >> 15; x *= 0x846ca68bU; x ^= x >> 16;
    return x;
}

inline float unit_random(uint *state)
{
    *state = hash_u32(*state + 0x9e3779b9U);
    return (float)(*state >> 8) * (1.0f / 16777216.0f);
}

/* One sample's ray: the low-poly point, smooth normal and tangent at the texel point nearest
 * uv in triangle (a, b, c) of corner rows 3f..3f+2, and the ray from the low surface (or the
 * cage) with its window. Returns 0 where the normal vanishes (no ray). */
struct bake_ray {
    float3 N, T, origin, ray;
    float sign, push, tmin, tmax;
};

inline int sample_ray(float2 uv, float2 a, float2 b, float2 c, int f,
                      global const float4 *low_p, global const float4 *low_n,
                      global const float4 *low_t, global const float4 *cage_p, float extrusion,
                      float max_distance, int forward_only, struct bake_ray *r)
{
    float3 w = nearest_barycentrics(uv, a, b, c);
    float3 P = w.x * low_p[3 * f].xyz + w.y * low_p[3 * f + 1].xyz + w.z * low_p[3 * f + 2].xyz;
    float3 N = w.x * low_n[3 * f].xyz + w.y * low_n[3 * f + 1].xyz + w.z * low_n[3 * f + 2].xyz;
    float3 T = w.x * low_t[3 * f].xyz + w.y * low_t[3 * f + 1].xyz + w.z * low_t[3 * f + 2].xyz;
    r->N = N;
    r->T = T;
    r->sign = low_t[3 * f].w < 0.0f ? -1.0f : 1.0f;
    float n_len = length(N);
    if (!(n_len > 0.0f)) return 0;
    float3 dir = N / n_len;
    float push = extrusion;
#ifdef CAGE
    float3 C = w.x * cage_p[3 * f].xyz + w.y * cage_p[3 * f + 1].xyz + w.z * cage_p[3 * f + 2].xyz;
    float3 out = C - P;
    push = length(out);
    if (push > 0.0f) dir = out / push;
#endif
    r->push = push;
    r->origin = P;
    r->ray = dir;
    r->tmin = push - max_distance;
    r->tmax = push;
    if (forward_only) {
        r->origin = P + push * dir;
        r->ray = -dir;
        r->tmin = 0.0f;
        r->tmax = max_distance;
    }
    return 1;
}

/* Adds a hit (triangle slot k at t, barycentrics u, v) to the texel's sums: the high-poly
 * normal in the low poly's tangent frame, the height, and the AO seen from the hit. */
inline void add_hit(const struct bake_ray *r, int k, float t, float u, float v,
                    global const float4 *nodes, global const float4 *tris,
                    global const float4 *high_n, int forward_only, float ao_distance,
                    float3 *sum_n, float *sum_h, float *sum_ao, float *hits, uint *rng)
{
    float3 h = (1.0f - u - v) * high_n[3 * k].xyz + u * high_n[3 * k + 1].xyz
               + v * high_n[3 * k + 2].xyz;
    float h_len = length(h);
    if (!(h_len > 0.0f)) return;
    h /= h_len;
    /* tangent space: the exact inverse of [T B N] with B = sign * cross(N, T) */
    float3 N = r->N, T = r->T;
    float3 B = r->sign * cross(N, T);
    float3 bn = cross(B, N), nt = cross(N, T), tb = cross(T, B);
    float det = dot(T, bn);
    float3 m = (float3)(dot(h, bn), dot(h, nt), dot(h, tb));
    if (det < 0.0f) m = -m;
    float m_len = length(m);
    if (!(m_len > 0.0f)) return;
    *sum_n += m / m_len;
    *sum_h += forward_only ? r->push - t : t;
    *hits += 1.0f;
#if AO_RAYS > 0
    float3 hit_p = r->origin + t * r->ray;
    float3 axis = fabs(h.x) < 0.9f ? (float3)(1.0f, 0.0f, 0.0f) : (float3)(0.0f, 1.0f, 0.0f);
    float3 tu = normalize(cross(axis, h));
    float3 tv = cross(h, tu);
    float open = 0.0f;
    float eps = 1e-4f * ao_distance;
    for (int i = 0; i < AO_RAYS; ++i) {
        float r1 = unit_random(rng), r2 = unit_random(rng);
        float rad = sqrt(r1), phi = 6.2831853f * r2;
        float3 d = rad * cos(phi) * tu + rad * sin(phi) * tv + sqrt(fmax(0.0f, 1.0f - r1)) * h;
        float t2, u2, v2;
        int k2;
        if (!bvh_nearest(nodes, tris, hit_p + eps * h, d, eps, ao_distance, &t2, &u2, &v2,
                         &k2))
            open += 1.0f;
    }
    *sum_ao += open / (float)AO_RAYS;
#endif
}

/* texel: y * width + x of each covered texel; tri: its low-poly triangle.
 * low_uv: float2 per corner (3 per triangle); low_p, low_n, low_t: float4 per corner
 * (position, normal, MikkTSpace tangent with the sign in w); cage_p: cage corner positions.
 * high_n: the high poly's corner normals in hierarchy order (3 per slot).
 * offsets: SAMPLES (x, y) offsets within the texel, in [0, 1).
 * out_normal: xyz = the renormalised mean of the samples' unit tangent-space normals, w = hits;
 * out_height, out_ao: sums over the hits. */
kernel void bake_texels(global const int *texel, global const int *tri, int width, int height,
                        global const float2 *low_uv, global const float4 *low_p,
                        global const float4 *low_n, global const float4 *low_t,
                        global const float4 *cage_p,
                        global const float4 *nodes, global const float4 *tris,
                        global const float4 *high_n,
                        global const float2 *offsets, float extrusion, float max_distance,
                        int forward_only, float ao_distance,
                        global float4 *out_normal, global float *out_height,
                        global float *out_ao)
{
    size_t i = get_global_id(0);
    int id = texel[i];
    int f = tri[i];
    float x = (float)(id % width), y = (float)(id / width);
    float2 a = low_uv[3 * f], b = low_uv[3 * f + 1], c = low_uv[3 * f + 2];
    float3 sum_n = (float3)(0.0f, 0.0f, 0.0f);
    float hits = 0.0f, sum_h = 0.0f, sum_ao = 0.0f;
    uint rng = hash_u32((uint)id * 747796405U + 2891336453U);
    const int packets = SAMPLES / 4 * 4;
    for (int s0 = 0; s0 < packets; s0 += 4) {
        struct bake_ray r[4];
        float o[3][4], d[3][4], tmin[4], tmax[4];
        for (int l = 0; l < 4; ++l) {
            float2 off = offsets[s0 + l];
            float2 uv = (float2)((x + off.x) / (float)width,
                                 1.0f - (y + off.y) / (float)height);
            int ok = sample_ray(uv, a, b, c, f, low_p, low_n, low_t, cage_p, extrusion,
                                max_distance, forward_only, &r[l]);
            float3 ro = ok ? r[l].origin : (float3)(0.0f), rd = ok ? r[l].ray : (float3)(1.0f);
            o[0][l] = ro.x; o[1][l] = ro.y; o[2][l] = ro.z;
            d[0][l] = rd.x; d[1][l] = rd.y; d[2][l] = rd.z;
            tmin[l] = ok ? r[l].tmin : INFINITY;  /* an empty window: the lane takes no part */
            tmax[l] = ok ? r[l].tmax : -INFINITY;
        }
        float4 t4, u4, v4;
        int4 k4 = bvh_nearest4(nodes, tris, vload4(0, o[0]), vload4(0, o[1]), vload4(0, o[2]),
                               vload4(0, d[0]), vload4(0, d[1]), vload4(0, d[2]),
                               vload4(0, tmin), vload4(0, tmax), &t4, &u4, &v4);
        float tl[4], ul[4], vl[4];
        int kl[4];
        vstore4(t4, 0, tl);
        vstore4(u4, 0, ul);
        vstore4(v4, 0, vl);
        vstore4(k4, 0, kl);
        for (int l = 0; l < 4; ++l)
            if (kl[l] >= 0)
                add_hit(&r[l], kl[l], tl[l], ul[l], vl[l], nodes, tris, high_n, forward_only,
                        ao_distance, &sum_n, &sum_h, &sum_ao, &hits, &rng);
    }
    for (int s = packets; s < SAMPLES; ++s) {
        float2 off = offsets[s];
        float2 uv = (float2)((x + off.x) / (float)width, 1.0f - (y + off.y) / (float)height);
        struct bake_ray r;
        if (!sample_ray(uv, a, b, c, f, low_p, low_n, low_t, cage_p, extrusion, max_distance,
                        forward_only, &r))
            continue;
        float t, u, v;
        int k;
        if (bvh_nearest(nodes, tris, r.origin, r.ray, r.tmin, r.tmax, &t, &u, &v, &k))
            add_hit(&r, k, t, u, v, nodes, tris, high_n, forward_only, ao_distance, &sum_n,
                    &sum_h, &sum_ao, &hits, &rng);
    }
    /* the mean of the unit normals, renormalised ((0, 0, 1) if they cancel) */
    float sum_len = length(sum_n);
    float3 mean_n = sum_len > 0.0f ? sum_n / sum_len : (float3)(0.0f, 0.0f, 1.0f);
    out_normal[i] = (float4)(mean_n, hits);
    out_height[i] = sum_h;
    out_ao[i] = sum_ao;
}
