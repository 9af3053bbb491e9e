/* Normal map -> height slopes for heightnorm.maps.integrate, one pixel per work-item.
 *
 * Each pixel's first channels v are decoded as v * scale + offset (2 / max and -1 for packed
 * maps, 1 and 0 for unit floats); two-channel maps get z = sqrt(max(0, 1 - x^2 - y^2)); z is
 * clamped below at min_nz. Outputs, contiguous float: p = x / z * gx, q = y / z * gy, with
 * gx = 1 / kx, gy = 1 / ky the inverse gains of height_to_normal. The source type is a
 * build-time choice: HN_SOURCE_T = uchar, ushort or float.
 */
#include "common.h"

#ifndef HN_SOURCE_T
#error "define HN_SOURCE_T (uchar, ushort or float)"
#endif

__kernel void normal_slopes(__global const HN_SOURCE_T *src, __global float *p,
                            __global float *q, int count, int channels, float scale,
                            float offset, float gx, float gy, float min_nz)
{
    int i = get_global_id(0);
    size_t o = (size_t)i * channels;
    float x = (float)src[o] * scale + offset;
    float y = (float)src[o + 1] * scale + offset;
    float rest = (1.0f - x * x) - y * y;
    float rebuilt = HN_SQRT1(rest > 0.0f ? rest : 0.0f);
    float z = channels > 2 ? (float)src[o + (channels > 2 ? 2 : 0)] * scale + offset : rebuilt;
    z = z > min_nz ? z : min_nz;
    float inv = 1.0f / z;
    if (i < count) {
        p[i] = (x * inv) * gx;
        q[i] = (y * inv) * gy;
    }
}

/* The right-hand side of the normal equations of the fast solvers: div = Dx^T p + Dy^T q on
 * the symmetric extension the edge mode's transform diagonalises, which for the antisymmetric
 * derivative filters is -(Dx p^ + Dy q^), with Dx = norm * (s along rows, d along columns) as in
 * kernels/maps/normals.cl, Dy its transpose, and p^, q^ the slopes extended beyond the image:
 *   HN_DIV_EDGE == EDGE_WRAP: periodically (the DFT);
 *   HN_DIV_EDGE == EDGE_MIRROR: whole-sample symmetric across the slope (p^ even in rows, as
 *     h's DCT-I) and antisymmetric along it (odd, with p^ = 0 on the first and last column: the
 *     DST-I of the inner columns);
 *   HN_DIV_EDGE == EDGE_CLAMP (radius-1 filters only): half-sample symmetric (DCT-II) across and
 *     antisymmetric (DST-II) along.
 * The solve is then one transform of div and one inverse instead of three transforms. One pixel
 * per work-item, launched over the interior (no extension, so the loops vectorise; for mirror it
 * also avoids the zeroed first and last slopes) and the border rectangles (heightnorm/cl/
 * launch.py's split_rects, with the global offset). HN_SMOOTH_R (0..2) and HN_DERIV_R (1..2),
 * the filter's radii, are build-time constants; the taps are arguments (s0 the centre, s1, s2;
 * d1, d2). The border kernel needs width, height > both radii and >= 3 (each mapped index is
 * at most one period away). */
#if defined(HN_SMOOTH_R) && defined(HN_DERIV_R) && defined(HN_DIV_EDGE)
#define HN_SMOOTH_TAP(j) ((j) == 0 ? s0 : ((j) == 1 || (j) == -1 ? s1 : s2))
#define HN_DERIV_TAP(k) ((k) == 1 ? d1 : d2)
/* Tap (j, k) of div at one pixel, given the p and q values P(row, column offset) and
 * Q(row, column offset); taps beyond the filter's radii are 0 and read nothing (the conditions
 * are constants), so the kernels are straight-line code that PoCL vectorises across pixels. */
#define HN_DIV_TAP(j, k)                                                                        \
    ((k) <= HN_DERIV_R ? HN_DERIV_TAP(k) * ((P(j, k) - P(j, -(k))) + (Q(k, j) - Q(-(k), j)))    \
                       : 0.0f)
#define HN_DIV_ROW(j)                                                                           \
    ((j) <= HN_SMOOTH_R && (j) >= -HN_SMOOTH_R                                                  \
         ? HN_SMOOTH_TAP(j) * (HN_DIV_TAP(j, 1) + HN_DIV_TAP(j, 2))                             \
         : 0.0f)
#define HN_DIV_SUM                                                                              \
    (((HN_DIV_ROW(-2) + HN_DIV_ROW(-1)) + HN_DIV_ROW(0)) + (HN_DIV_ROW(1) + HN_DIV_ROW(2)))

__kernel void slopes_divergence_interior(__global const float *p, __global const float *q,
                                         __global float *out, int width, int height, float s0,
                                         float s1, float s2, float d1, float d2, float norm)
{
    int x = get_global_id(0), y = get_global_id(1);
    size_t i = (size_t)y * width + x;
    __global const float *pc = p + i, *qc = q + i;
#define P(r, c) pc[(r) * width + (c)]
#define Q(r, c) qc[(r) * width + (c)]
    out[i] = -norm * HN_DIV_SUM;
#undef P
#undef Q
}

/* Index i of the extension across a slope (even) and along it (odd: the index, and the sign
 * through *sign, 0 where the extension is 0), for an image of n samples; |i - n/2| < 3n/2. */
inline int hn_even_index(int i, int n)
{
#if HN_DIV_EDGE == EDGE_WRAP
    return i < 0 ? i + n : (i >= n ? i - n : i);
#elif HN_DIV_EDGE == EDGE_MIRROR
    return i < 0 ? -i : (i >= n ? 2 * (n - 1) - i : i);
#else
    return i < 0 ? -1 - i : (i >= n ? 2 * n - 1 - i : i);
#endif
}
inline int hn_odd_index(int i, int n, float *sign)
{
    int c = hn_even_index(i, n);
#if HN_DIV_EDGE == EDGE_WRAP
    *sign = 1.0f;
#elif HN_DIV_EDGE == EDGE_MIRROR
    /* odd about samples 0 and n - 1, so 0 wherever the reflected index is one of them (also
     * for reflections from beyond: i = -2 is sample 2, the last one of an image of 3) */
    *sign = (c == 0 || c == n - 1) ? 0.0f : ((i < 0 || i >= n) ? -1.0f : 1.0f);
#else
    *sign = (i < 0 || i >= n) ? -1.0f : 1.0f;
#endif
    return c;
}
inline float hn_p_at(__global const float *p, int row, int col, int width, int height)
{
    float sign;
    int c = hn_odd_index(col, width, &sign);
    return sign * p[(size_t)hn_even_index(row, height) * width + c];
}
inline float hn_q_at(__global const float *q, int row, int col, int width, int height)
{
    float sign;
    int r = hn_odd_index(row, height, &sign);
    return sign * q[(size_t)r * width + hn_even_index(col, width)];
}

__kernel void slopes_divergence_border(__global const float *p, __global const float *q,
                                       __global float *out, int width, int height, float s0,
                                       float s1, float s2, float d1, float d2, float norm)
{
    int x = get_global_id(0), y = get_global_id(1);
#define P(r, c) hn_p_at(p, y + (r), x + (c), width, height)
#define Q(r, c) hn_q_at(q, y + (r), x + (c), width, height)
    out[(size_t)y * width + x] = -norm * HN_DIV_SUM;
#undef P
#undef Q
}
#endif
