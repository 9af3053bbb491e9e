/* Height extraction: an image (1 to 4 interleaved channels of uchar, ushort, half or float) to a
 * float height per pixel.
 *
 * Arguments shared by every kernel:
 *   scale   multiplies raw values (1/255, 1/65535 or 1) so integers map to [0, 1]
 *   w0..w3  per-channel weights for mode 0 (the host builds them from `source`); scalars, not a
 *           float4, which would keep PoCL's loop vectorizer away. Weights are >= 0.
 *   mode    0: weighted sum, 1: max of the colour channels, 2: min of the colour channels
 *   srgb    non-zero: decode the colour channels from sRGB to linear first (alpha never)
 *   invert  non-zero: height = 1 - height
 * Colour channels: channel 0 for 1 or 2 channels (grey, grey+alpha), channels 0-2 otherwise.
 */
#include "common.h"

inline float srgb_to_linear(float c)
{
    return c <= 0.04045f ? c * (1.0f / 12.92f) : pow((c + 0.055f) * (1.0f / 1.055f), 2.4f);
}

inline float mix_height(float c0, float c1, float c2, float c3, int ncolor, float w0, float w1,
                        float w2, float w3, int mode, int srgb, int invert)
{
    if (srgb) {
        c0 = srgb_to_linear(c0);
        if (ncolor == 3) {
            c1 = srgb_to_linear(c1);
            c2 = srgb_to_linear(c2);
        }
    }
    float h;
    if (mode == 0) {
        h = w0 * c0 + w1 * c1 + w2 * c2 + w3 * c3;
    } else if (ncolor == 1) {
        h = c0;
    } else if (mode == 1) {
        h = c0 > c1 ? c0 : c1;
        h = h > c2 ? h : c2;
    } else {
        h = c0 < c1 ? c0 : c1;
        h = h < c2 ? h : c2;
    }
    return invert ? 1.0f - h : h;
}

#define LOAD_PLAIN(src, k) ((float)(src)[k])
#define LOAD_HALF(src, k) vload_half((k), (src))

/* Two kernels per (type, channels): `height_<type>_c<n>` decodes sRGB when `srgb` is non-zero,
 * `height_<type>_c<n>_linear` never does (its `srgb` argument is ignored). The second has no
 * call to pow(), so PoCL's loop vectorizer can turn it into vector code. */
#define HEIGHT_KERNEL(TN, T, LOAD, NC, NCOLOR, SUFFIX, SRGB)                                    \
    __kernel void height_##TN##_c##NC##SUFFIX(__global const T *src, __global float *dst,       \
                                              float scale, float w0, float w1, float w2,        \
                                              float w3, int mode, int srgb,                     \
                                              int invert)                                       \
    {                                                                                           \
        size_t i = get_global_id(0);                                                            \
        size_t b = i * NC;                                                                      \
        float v0 = LOAD(src, b);                                                                \
        float v1 = NC > 1 ? LOAD(src, b + (NC > 1 ? 1 : 0)) : 0.0f;                             \
        float v2 = NC > 2 ? LOAD(src, b + (NC > 2 ? 2 : 0)) : 0.0f;                             \
        float v3 = NC > 3 ? LOAD(src, b + (NC > 3 ? 3 : 0)) : 0.0f;                             \
        float h;                                                                                \
        if (mode == 0 && !(SRGB)) {                                                             \
            h = folded_height(v0, v1, v2, v3, NC, w0 * scale, w1 * scale, w2 * scale,           \
                              w3 * scale);                                                      \
            h = invert ? 1.0f - h : h;                                                          \
        } else {                                                                                \
            h = mix_height(v0 * scale, v1 * scale, v2 * scale, v3 * scale, NCOLOR, w0, w1, w2,  \
                           w3, mode, SRGB, invert);                                             \
        }                                                                                       \
        dst[i] = h;                                                                             \
    }

#define HEIGHT_KERNEL_PAIR(TN, T, LOAD, NC, NCOLOR)                                             \
    HEIGHT_KERNEL(TN, T, LOAD, NC, NCOLOR, , srgb)                                              \
    HEIGHT_KERNEL(TN, T, LOAD, NC, NCOLOR, _linear, 0)

/* The host builds one (type, channels) pair at a time with -DHN_TYPE_<type> -DHN_CHANNELS=<n>;
 * without them the program has every kernel. */
#if defined(HN_CHANNELS)
#define HN_WITH(NC) (HN_CHANNELS == NC)
#else
#define HN_WITH(NC) 1
#endif

#if HN_WITH(1)
#define HEIGHT_C1(TN, T, LOAD) HEIGHT_KERNEL_PAIR(TN, T, LOAD, 1, 1)
#else
#define HEIGHT_C1(TN, T, LOAD)
#endif
#if HN_WITH(2)
#define HEIGHT_C2(TN, T, LOAD) HEIGHT_KERNEL_PAIR(TN, T, LOAD, 2, 1)
#else
#define HEIGHT_C2(TN, T, LOAD)
#endif
#if HN_WITH(3)
#define HEIGHT_C3(TN, T, LOAD) HEIGHT_KERNEL_PAIR(TN, T, LOAD, 3, 3)
#else
#define HEIGHT_C3(TN, T, LOAD)
#endif
#if HN_WITH(4)
#define HEIGHT_C4(TN, T, LOAD) HEIGHT_KERNEL_PAIR(TN, T, LOAD, 4, 3)
#else
#define HEIGHT_C4(TN, T, LOAD)
#endif

#define HEIGHT_KERNELS(TN, T, LOAD) \
    HEIGHT_C1(TN, T, LOAD) HEIGHT_C2(TN, T, LOAD) HEIGHT_C3(TN, T, LOAD) HEIGHT_C4(TN, T, LOAD)

#if defined(HN_TYPE_u8) || defined(HN_TYPE_u16) || defined(HN_TYPE_f16) || defined(HN_TYPE_f32)
#define HN_ANY_TYPE 1
#else
#define HN_ANY_TYPE 0
#endif
#if defined(HN_TYPE_u8) || !HN_ANY_TYPE
HEIGHT_KERNELS(u8, uchar, LOAD_PLAIN)
#endif
#if defined(HN_TYPE_u16) || !HN_ANY_TYPE
HEIGHT_KERNELS(u16, ushort, LOAD_PLAIN)
#endif
#if defined(HN_TYPE_f16) || !HN_ANY_TYPE
HEIGHT_KERNELS(f16, half, LOAD_HALF)
#endif
#if defined(HN_TYPE_f32) || !HN_ANY_TYPE
HEIGHT_KERNELS(f32, float, LOAD_PLAIN)
#endif
