/* Filters on the float height before the normals: separable Gaussian blur, the detail-band mix
 * and the dequantize (8-bit staircase) smoothing. heightnorm/detail.py launches them.
 *
 * Blur: one pass along rows, one along columns, each a correlation with 2 * radius + 1 symmetric
 * weights w[0..2r] (the host computes and normalises them: w[k] ~ exp(-(k - r)^2 / (2 sigma^2)),
 * radius = int(4 * sigma + 0.5), as scipy.ndimage.gaussian_filter with truncate=4). Weights and
 * radius are kernel arguments, so any sigma runs without a rebuild.
 *
 * `*_interior` kernels run where the whole footprint lies inside the image and index directly;
 * each work-item computes LANES (8) consecutive pixels of a row as one float8, starting at column
 * x = x_begin + LANES * get_global_id(0) (row get_global_id(1), launched with a global row
 * offset); work-items with x >= x_end do nothing, so the host can round the global size up to a
 * multiple of its work-group size (PoCL's own choice of work-group for odd global sizes is several
 * times slower).
 * Explicit vectors, because PoCL's SLP pass pairs the scalar taps into 2-vectors before its
 * work-group vectoriser runs, which then gives up; loads are composed from scalars (no vload8, no
 * alignment needed) and LLVM merges them into vector loads. `*_border` kernels do one pixel per
 * work-item and map every index through edge_index(), so any radius works on any image size; they
 * also take the columns left over when the interior width is not a multiple of LANES. Both do the
 * same operations in the same order per pixel, so they give the same bits.
 */
#include "common.h"

#if !defined(LANES)
#error "LANES: defined by the host (heightnorm/cl/constants.py)"
#endif
#if LANES != 8
#error "LANES: the interior kernels hold their pixels in one float8"
#endif
#define LOAD8(q) ((float8)((q)[0], (q)[1], (q)[2], (q)[3], (q)[4], (q)[5], (q)[6], (q)[7]))
#define STORE8(q, v)                                                                            \
    (q)[0] = (v).s0; (q)[1] = (v).s1; (q)[2] = (v).s2; (q)[3] = (v).s3;                         \
    (q)[4] = (v).s4; (q)[5] = (v).s5; (q)[6] = (v).s6; (q)[7] = (v).s7;

/* edge_index() with a shortcut for indices inside the image (most taps of a border pixel). */
inline int tap_index(int i, int n, int edge)
{
    return (i >= 0 && i < n) ? i : edge_index(i, n, edge);
}

/* -- separable blur -------------------------------------------------------------------------- */

/* Symmetric taps: w[r] * centre + sum over k of w[r + k] * (left k + right k). */
#define BLUR_SUM(T, LOAD)                                                                       \
    T acc = w[radius] * LOAD(0);                                                                \
    for (int k = 1; k <= radius; ++k) {                                                         \
        acc += w[radius + k] * (LOAD(-k) + LOAD(k));                                            \
    }

__kernel void blur_rows_interior(__global const float *src, __global float *dst, int width,
                                 int height, __constant float *w, int radius, int x_begin,
                                 int x_end)
{
    int x = x_begin + LANES * get_global_id(0), y = get_global_id(1);
    if (x >= x_end)
        return;
    size_t i = (size_t)y * width + x;
    __global const float *p = src + i;
#define LOAD_ROW_DIRECT(k) LOAD8(p + (k))
    BLUR_SUM(float8, LOAD_ROW_DIRECT)
    STORE8(dst + i, acc)
}

__kernel void blur_rows_border(__global const float *src, __global float *dst, int width,
                               int height, __constant float *w, int radius, int edge)
{
    int x = get_global_id(0), y = get_global_id(1);
    __global const float *row = src + (size_t)y * width;
#define LOAD_ROW_EDGE(k) row[tap_index(x + (k), width, edge)]
    BLUR_SUM(float, LOAD_ROW_EDGE)
    dst[(size_t)y * width + x] = acc;
}

__kernel void blur_cols_interior(__global const float *src, __global float *dst, int width,
                                 int height, __constant float *w, int radius, int x_begin,
                                 int x_end)
{
    int x = x_begin + LANES * get_global_id(0), y = get_global_id(1);
    if (x >= x_end)
        return;
    size_t i = (size_t)y * width + x;
    __global const float *p = src + i;
#define LOAD_COL_DIRECT(k) LOAD8(p + (ptrdiff_t)(k) * width)
    BLUR_SUM(float8, LOAD_COL_DIRECT)
    STORE8(dst + i, acc)
}

__kernel void blur_cols_border(__global const float *src, __global float *dst, int width,
                               int height, __constant float *w, int radius, int edge)
{
    int x = get_global_id(0), y = get_global_id(1);
#define LOAD_COL_EDGE(k) src[(size_t)tap_index(y + (k), height, edge) * width + x]
    BLUR_SUM(float, LOAD_COL_EDGE)
    dst[(size_t)y * width + x] = acc;
}

/* -- element-wise steps ---------------------------------------------------------------------- */

/* dst = a * x + b * y (flatten: 1, -1; detail bands: running sums). */
__kernel void axpby(__global const float *x, __global const float *y, __global float *dst,
                    float a, float b)
{
    size_t i = get_global_id(0);
    dst[i] = a * x[i] + b * y[i];
}

/* -- dequantize ------------------------------------------------------------------------------ */

inline float dq_srgb_decode(float c)
{
    return c <= 0.04045f ? c * (1.0f / 12.92f) : pow((c + 0.055f) * (1.0f / 1.055f), 2.4f);
}

inline float dq_srgb_encode(float v)
{
    return v <= 0.0031308f ? v * 12.92f : 1.055f * pow(v, 1.0f / 2.4f) - 0.055f;
}

/* The heights consistent with the quantised input: lo, hi = the height of the stored level
 * minus / plus half a level (`step`, in input units). With `srgb` the level is in the encoded
 * domain and decoded (exact for grey pixels); `invert` heights are 1 - value. */
__kernel void dequantize_bounds(__global const float *h, __global float *lo, __global float *hi,
                                float step, int srgb, int invert)
{
    size_t i = get_global_id(0);
    float v = invert ? 1.0f - h[i] : h[i];
    float a = v - 0.5f * step, b = v + 0.5f * step;
    if (srgb) {
        float e = dq_srgb_encode(v);
        a = dq_srgb_decode(e - 0.5f * step);
        b = dq_srgb_decode(e + 0.5f * step);
    }
    lo[i] = invert ? 1.0f - b : a;
    hi[i] = invert ? 1.0f - a : b;
}

/* One iteration of the dequantize smoothing at dilation `dil` (taps dil pixels apart):
 *   v = 2 * B3(h) - B5(h), clamped to [lo, hi] of the pixel,
 * B3 the 3x3 binomial (1 2 1)^2 / 16, B5 the 5x5 binomial (1 4 6 4 1)^2 / 256. 2 B3 - B5 keeps
 * planes and quadrics unchanged, so slopes and curvature survive and only the staircase goes.
 * Edge stop: a tap at Chebyshev distance d pixels joins only if its original height h0 differs
 * from the centre's by at most (1.5 + 2 d) levels of the centre (lo..hi is one level), i.e. it is
 * consistent with a surface of slope <= 2 levels per pixel; B3 and B5 are renormalised over the
 * taps that join. The 25 taps are written out; T is float or float8, MASK(cond, W) is W where
 * the tap joins and 0 where it does not. */

/* Tap (a, b) with B5 weight W5, B3 weight W3 (0 outside the 3x3) and threshold TH. */
#define DQ_TAP(a, b, W5, W3, TH)                                                                \
    {                                                                                           \
        size_t j = INDEX(a, b);                                                                 \
        T d = LOAD(h0, j) - c0;                                                                 \
        T v = LOAD(src, j);                                                                     \
        T w5 = MASK((d <= (TH)) & (d >= -(TH)), W5);                                            \
        rs5 += w5 * v;                                                                          \
        rn5 += w5;                                                                              \
        if ((W3) != 0.0f) {                                                                     \
            T w3 = MASK((d <= (TH)) & (d >= -(TH)), W3);                                        \
            rs3 += w3 * v;                                                                      \
            rn3 += w3;                                                                          \
        }                                                                                       \
    }

/* Row a of taps: B5 row weight R5, B3 row weight R3, thresholds for |b| = 0, 1, 2. Sums per row
 * first, then over rows: five short dependency chains instead of one of 25 additions. */
#define DQ_ROW(a, R5, R3, T0, T1, T2)                                                           \
    {                                                                                           \
        T rs5 = 0.0f, rn5 = 0.0f, rs3 = 0.0f, rn3 = 0.0f;                                       \
        DQ_TAP(a, -2, (R5) * 1.0f, 0.0f, T2)                                                    \
        DQ_TAP(a, -1, (R5) * 4.0f, (R3) * 1.0f, T1)                                             \
        DQ_TAP(a, 0, (R5) * 6.0f, (R3) * 2.0f, T0)                                              \
        DQ_TAP(a, 1, (R5) * 4.0f, (R3) * 1.0f, T1)                                              \
        DQ_TAP(a, 2, (R5) * 1.0f, 0.0f, T2)                                                     \
        s5 += rs5;                                                                              \
        n5 += rn5;                                                                              \
        s3 += rs3;                                                                              \
        n3 += rn3;                                                                              \
    }

#define DQ_BODY                                                                                 \
    T c0 = LOAD(h0, i), l = LOAD(lo, i), u = LOAD(hi, i);                                       \
    T level = u - l;                                                                            \
    T t0 = 1.5f * level;                                                                        \
    T t1 = (1.5f + 2.0f * (float)dil) * level;                                                  \
    T t2 = (1.5f + 4.0f * (float)dil) * level;                                                  \
    T s3 = 0.0f, n3 = 0.0f, s5 = 0.0f, n5 = 0.0f;                                               \
    DQ_ROW(-2, 1.0f, 0.0f, t2, t2, t2)                                                          \
    DQ_ROW(-1, 4.0f, 1.0f, t1, t1, t2)                                                          \
    DQ_ROW(0, 6.0f, 2.0f, t0, t1, t2)                                                           \
    DQ_ROW(1, 4.0f, 1.0f, t1, t1, t2)                                                           \
    DQ_ROW(2, 1.0f, 0.0f, t2, t2, t2)                                                           \
    T r = 2.0f * (s3 / n3) - s5 / n5;                                                           \
    r = r < l ? l : r;                                                                          \
    r = r > u ? u : r;

__kernel void dequantize_interior(__global const float *h0, __global const float *lo,
                                  __global const float *hi, __global const float *src,
                                  __global float *dst, int width, int height, int dil,
                                  int x_begin, int x_end)
{
    int x = x_begin + LANES * get_global_id(0), y = get_global_id(1);
    if (x >= x_end)
        return;
    size_t i = (size_t)y * width + x;
#define T float8
#define LOAD(p, k) LOAD8((p) + (k))
#define INDEX(a, b) ((size_t)((ptrdiff_t)i + (ptrdiff_t)((a) * dil) * width + (b) * dil))
/* Vector comparisons give -1 (all bits set) or 0 per lane: AND them with the weight's bits. */
#define MASK(cond, W) as_float8(as_int8((float8)(W)) & (cond))
    DQ_BODY
    STORE8(dst + i, r)
#undef T
#undef LOAD
#undef INDEX
#undef MASK
}

__kernel void dequantize_border(__global const float *h0, __global const float *lo,
                                __global const float *hi, __global const float *src,
                                __global float *dst, int width, int height, int dil, int edge)
{
    int x = get_global_id(0), y = get_global_id(1);
    size_t i = (size_t)y * width + x;
    size_t rows[5];
    int cols[5];
    for (int k = 0; k < 5; ++k) { /* 10 edge_index calls, not 50 */
        rows[k] = (size_t)edge_index(y + (k - 2) * dil, height, edge) * width;
        cols[k] = edge_index(x + (k - 2) * dil, width, edge);
    }
#define T float
#define LOAD(p, k) (p)[k]
#define INDEX(a, b) (rows[(a) + 2] + cols[(b) + 2])
#define MASK(cond, W) ((cond) ? (W) : 0.0f)
    DQ_BODY
    dst[i] = r;
#undef T
#undef LOAD
#undef INDEX
#undef MASK
}
