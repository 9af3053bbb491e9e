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
