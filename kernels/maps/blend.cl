/* Blending a detail normal map over a base map (Barre-Brisebois and Hill, "Blending in Detail",
 * 2012), one pixel per work-item. Inputs are interleaved xyz floats (decoded 2p - 1, not
 * necessarily unit length), the output unit xyz floats. The method is a build-time choice:
 * one of HN_BLEND_rnm, HN_BLEND_whiteout, HN_BLEND_udn, HN_BLEND_pd, HN_BLEND_linear.
 *
 * detail_strength scales the detail's slopes (x / z, y / z): the detail becomes
 * normalize(t * x, t * y, z) before blending (t = 1: as stored, 0: flat).
 *
 * Written without normalize() and early returns (PoCL's vectorizer, kernels/common.h).
 */
#include "common.h"

inline float inv_len3(float x, float y, float z)
{
    float l2 = HN_MUL_ADD(x, x, HN_MUL_ADD(y, y, z * z));
    return l2 > 0.0f ? 1.0f / HN_SQRT1(l2) : 0.0f;
}

__kernel void blend_normals(__global const float *base, __global const float *detail,
                            __global float *out, int count, float detail_strength)
{
    int i = get_global_id(0);
    size_t o = 3 * (size_t)i;
    float bx = base[o], by = base[o + 1], bz = base[o + 2];
    float dx = detail[o] * detail_strength, dy = detail[o + 1] * detail_strength;
    float dz = detail[o + 2];
    /* unit inputs; a zero vector counts as flat */
    float ib = inv_len3(bx, by, bz);
    bz = ib > 0.0f ? bz * ib : 1.0f;
    bx *= ib;
    by *= ib;
    float id = inv_len3(dx, dy, dz);
    dz = id > 0.0f ? dz * id : 1.0f;
    dx *= id;
    dy *= id;
    float rx, ry, rz;
#if defined(HN_BLEND_rnm)
    /* t = base + (0, 0, 1), u = detail * (-1, -1, 1), r = t dot(t, u) / t.z - u */
    float tz = bz + 1.0f;
    float k = HN_MUL_ADD(bx, -dx, HN_MUL_ADD(by, -dy, tz * dz)) / tz;
    rx = HN_MUL_ADD(bx, k, dx);
    ry = HN_MUL_ADD(by, k, dy);
    rz = HN_MUL_ADD(tz, k, -dz);
#elif defined(HN_BLEND_whiteout)
    rx = bx + dx;
    ry = by + dy;
    rz = bz * dz;
#elif defined(HN_BLEND_udn)
    rx = bx + dx;
    ry = by + dy;
    rz = bz;
#elif defined(HN_BLEND_pd)
    rx = HN_MUL_ADD(bx, dz, dx * bz);
    ry = HN_MUL_ADD(by, dz, dy * bz);
    rz = bz * dz;
#elif defined(HN_BLEND_linear)
    rx = bx + dx;
    ry = by + dy;
    rz = bz + dz;
#else
#error "define one of HN_BLEND_rnm, HN_BLEND_whiteout, HN_BLEND_udn, HN_BLEND_pd, HN_BLEND_linear"
#endif
    float ir = inv_len3(rx, ry, rz);
    int ok = ir > 0.0f && i < count;
    out[o] = ok ? rx * ir : 0.0f;
    out[o + 1] = ok ? ry * ir : 0.0f;
    out[o + 2] = ok ? rz * ir : 1.0f;
}
