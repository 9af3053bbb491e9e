/* Blending a detail normal map over a base map (Barre-Brisebois and Hill, "Blending in Detail",
 * 2012), one pixel per work-item. Inputs are stored maps as they are: HN_BASE_T / HN_DETAIL_T
 * (uchar, ushort or float) with 2 to 4 interleaved channels, decoded as v * scale + offset
 * (2 / max and -1 for packed maps, 1 and 0 for unit floats; two-channel maps get
 * z = sqrt(max(0, 1 - x^2 - y^2))). The output is unit xyz floats. The method is a build-time
 * choice: one of HN_BLEND_rnm, HN_BLEND_whiteout, HN_BLEND_udn, HN_BLEND_pd, HN_BLEND_linear.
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

#define DECODE(src, c, o, scale, offset, x, y, z)                                            \
    {                                                                                           \
        x = (float)(src)[o] * (scale) + (offset);                                               \
        y = (float)(src)[(o) + 1] * (scale) + (offset);                                         \
        float rest_ = (1.0f - x * x) - y * y;                                                   \
        float rebuilt_ = HN_SQRT1(rest_ > 0.0f ? rest_ : 0.0f);                                 \
        z = (c) > 2 ? (float)(src)[(o) + ((c) > 2 ? 2 : 0)] * (scale) + (offset) : rebuilt_;    \
    }

__kernel void blend_normals(__global const HN_BASE_T *base, __global const HN_DETAIL_T *detail,
                            __global float *out, int count, int base_channels,
                            float base_scale, float base_offset, int detail_channels,
                            float detail_scale, float detail_offset, float detail_strength)
{
    int i = get_global_id(0);
    size_t o = 3 * (size_t)i;
    float bx, by, bz, dx, dy, dz;
    DECODE(base, base_channels, (size_t)i * base_channels, base_scale, base_offset, bx, by, bz)
    DECODE(detail, detail_channels, (size_t)i * detail_channels, detail_scale, detail_offset,
           dx, dy, dz)
    dx *= detail_strength;
    dy *= detail_strength;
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
    int ok = ir > 0.0f;
    if (i < count) {
        out[o] = ok ? rx * ir : 0.0f;
        out[o + 1] = ok ? ry * ir : 0.0f;
        out[o + 2] = ok ? rz * ir : 1.0f;
    }
}
