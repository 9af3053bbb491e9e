/* Baking a high-poly mesh into the UV layout of a low-poly one (heightnorm/bake/baker.py).
 *
 * One work item per covered texel; it casts SAMPLES rays (sample offsets inside the texel
 * from the host) from the low-poly surface and sums, over the samples that hit, the high-poly
 * normal expressed in the low poly's MikkTSpace frame, the signed distance along the ray
 * (height), and the ambient occlusion seen from the hit (AO_RAYS > 0).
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
    for (int s = 0; s < SAMPLES; ++s) {
        float2 o = offsets[s];
        float2 uv = (float2)((x + o.x) / (float)width, 1.0f - (y + o.y) / (float)height);
        float3 w = nearest_barycentrics(uv, a, b, c);
        float3 P = w.x * low_p[3 * f].xyz + w.y * low_p[3 * f + 1].xyz + w.z * low_p[3 * f + 2].xyz;
        float3 N = w.x * low_n[3 * f].xyz + w.y * low_n[3 * f + 1].xyz + w.z * low_n[3 * f + 2].xyz;
        float3 T = w.x * low_t[3 * f].xyz + w.y * low_t[3 * f + 1].xyz + w.z * low_t[3 * f + 2].xyz;
        float sign = low_t[3 * f].w < 0.0f ? -1.0f : 1.0f;
        float n_len = length(N);
        if (!(n_len > 0.0f)) continue;
        float3 dir = N / n_len;
        float push = extrusion;
#ifdef CAGE
        float3 C = w.x * cage_p[3 * f].xyz + w.y * cage_p[3 * f + 1].xyz + w.z * cage_p[3 * f + 2].xyz;
        float3 out = C - P;
        push = length(out);
        if (push > 0.0f) dir = out / push;
#endif
        float3 origin = P;
        float3 ray = dir;
        float tmin = push - max_distance, tmax = push;
        if (forward_only) {
            origin = P + push * dir;
            ray = -dir;
            tmin = 0.0f;
            tmax = max_distance;
        }
        float t, u, v;
        int k;
        if (!bvh_nearest(nodes, tris, origin, ray, tmin, tmax, &t, &u, &v, &k)) continue;
        float3 h = (1.0f - u - v) * high_n[3 * k].xyz + u * high_n[3 * k + 1].xyz
                   + v * high_n[3 * k + 2].xyz;
        float h_len = length(h);
        if (!(h_len > 0.0f)) continue;
        h /= h_len;
        /* tangent space: the exact inverse of [T B N] with B = sign * cross(N, T) */
        float3 B = sign * cross(N, T);
        float3 bn = cross(B, N), nt = cross(N, T), tb = cross(T, B);
        float det = dot(T, bn);
        float3 m = (float3)(dot(h, bn), dot(h, nt), dot(h, tb));
        if (det < 0.0f) m = -m;
        float m_len = length(m);
        if (!(m_len > 0.0f)) continue;
        sum_n += m / m_len;
        sum_h += forward_only ? push - t : t;
        hits += 1.0f;
#if AO_RAYS > 0
        {
            float3 hit_p = origin + t * ray;
            float3 axis = fabs(h.x) < 0.9f ? (float3)(1.0f, 0.0f, 0.0f) : (float3)(0.0f, 1.0f, 0.0f);
            float3 tu = normalize(cross(axis, h));
            float3 tv = cross(h, tu);
            float open = 0.0f;
            float eps = 1e-4f * ao_distance;
            for (int r = 0; r < AO_RAYS; ++r) {
                float r1 = unit_random(&rng), r2 = unit_random(&rng);
                float rad = sqrt(r1), phi = 6.2831853f * r2;
                float3 d = rad * cos(phi) * tu + rad * sin(phi) * tv + sqrt(fmax(0.0f, 1.0f - r1)) * h;
                float t2, u2, v2;
                int k2;
                if (!bvh_nearest(nodes, tris, hit_p + eps * h, d, eps, ao_distance,
                                 &t2, &u2, &v2, &k2))
                    open += 1.0f;
            }
            sum_ao += open / (float)AO_RAYS;
        }
#endif
    }
    /* the mean of the unit normals, renormalised ((0, 0, 1) if they cancel) */
    float sum_len = length(sum_n);
    float3 mean_n = sum_len > 0.0f ? sum_n / sum_len : (float3)(0.0f, 0.0f, 1.0f);
    out_normal[i] = (float4)(mean_n, hits);
    out_height[i] = sum_h;
    out_ao[i] = sum_ao;
}
