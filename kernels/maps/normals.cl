/* Tangent-space normals from a float height map, one kernel pair per (filter, output).
 *
 * Slopes dx = dh/dcolumn and dy = dh/drow (height units per pixel) come from separable filters,
 * each normalised so that a ramp a*column + b*row gives exactly (a, b). The normal is
 * normalize(kx * dx, ky * dy, 1); the host folds strength, convention and inversions into kx, ky.
 *
 * `*_interior` kernels run on pixels whose whole footprint lies inside the image (launched with a
 * global offset of the filter radius) and index directly, so loads stay contiguous.
 * `*_border` kernels run on the rest (launched per border rectangle) and map indices through
 * edge_index() with the `edge` argument.
 *
 * Outputs: `normals` float xyz; `u8`, `u16` round-to-nearest of (n + 1) / 2 * (2^bits - 1);
 * `f32` float (n + 1) / 2 (see hn_inv_length and PACK_UNORM_SCALED in common.h). All
 * interleaved, 3 values per pixel.
 */
#include "common.h"

/* 3x3: smoothing (a, b, a) across, derivative (-1, 0, 1) along. */
inline float2 grad3(__global const float *h, int r0, int r1, int r2, int c0, int c1, int c2,
                    float a, float b, float norm)
{
    float dx = a * (h[r0 + c2] - h[r0 + c0]) + b * (h[r1 + c2] - h[r1 + c0])
             + a * (h[r2 + c2] - h[r2 + c0]);
    float dy = a * (h[r2 + c0] - h[r0 + c0]) + b * (h[r2 + c1] - h[r0 + c1])
             + a * (h[r2 + c2] - h[r0 + c2]);
    return (float2)(dx * norm, dy * norm);
}

/* Sobel 3x3: grad3's sums with a = 1, b = 2; 2 * d is exact, so 2 * d + e rounds once whether
 * fused or not. */
inline float2 grad_sobel3(__global const float *h, int r0, int r1, int r2, int c0, int c1, int c2)
{
    float dx = HN_MUL_ADD(2.0f, h[r1 + c2] - h[r1 + c0], h[r0 + c2] - h[r0 + c0])
             + (h[r2 + c2] - h[r2 + c0]);
    float dy = HN_MUL_ADD(2.0f, h[r2 + c1] - h[r0 + c1], h[r2 + c0] - h[r0 + c0])
             + (h[r2 + c2] - h[r0 + c2]);
    return (float2)(dx * (1.0f / 8.0f), dy * (1.0f / 8.0f));
}

inline float2 grad_central(__global const float *h, int r0, int r1, int r2, int c0, int c1,
                           int c2)
{
    return (float2)(0.5f * (h[r1 + c2] - h[r1 + c0]), 0.5f * (h[r2 + c1] - h[r0 + c1]));
}

/* 5x5: smoothing (s0, s1, s2, s1, s0) across, derivative (-d2, -d1, 0, d1, d2) along. */
#define D5X(r) (d1 * (h[(r) + c3] - h[(r) + c1]) + d2 * (h[(r) + c4] - h[(r) + c0]))
#define D5Y(c) (d1 * (h[r3 + (c)] - h[r1 + (c)]) + d2 * (h[r4 + (c)] - h[r0 + (c)]))
inline float2 grad5(__global const float *h, int r0, int r1, int r2, int r3, int r4, int c0,
                    int c1, int c2, int c3, int c4, float s0, float s1, float s2, float d1,
                    float d2, float norm)
{
    float dx = s0 * (D5X(r0) + D5X(r4)) + s1 * (D5X(r1) + D5X(r3)) + s2 * D5X(r2);
    float dy = s0 * (D5Y(c0) + D5Y(c4)) + s1 * (D5Y(c1) + D5Y(c3)) + s2 * D5Y(c2);
    return (float2)(dx * norm, dy * norm);
}

#define IDX_DIRECT(i, n) (i)
#define IDX_EDGE(i, n) edge_index((i), (n), edge)

#define TAPS1(IDX)                                                                              \
    int r0 = IDX(y - 1, height) * width, r1 = IDX(y, height) * width,                          \
        r2 = IDX(y + 1, height) * width;                                                       \
    int c0 = IDX(x - 1, width), c1 = IDX(x, width), c2 = IDX(x + 1, width);
#define TAPS2(IDX)                                                                              \
    int r0 = IDX(y - 2, height) * width, r1 = IDX(y - 1, height) * width,                      \
        r2 = IDX(y, height) * width, r3 = IDX(y + 1, height) * width,                          \
        r4 = IDX(y + 2, height) * width;                                                       \
    int c0 = IDX(x - 2, width), c1 = IDX(x - 1, width), c2 = IDX(x, width),                    \
        c3 = IDX(x + 1, width), c4 = IDX(x + 2, width);

#define GRAD_central grad_central(h, r0, r1, r2, c0, c1, c2)
#define GRAD_sobel3 grad_sobel3(h, r0, r1, r2, c0, c1, c2)
#define GRAD_scharr3 grad3(h, r0, r1, r2, c0, c1, c2, 3.0f, 10.0f, 1.0f / 32.0f)
#define GRAD_prewitt3 grad3(h, r0, r1, r2, c0, c1, c2, 1.0f, 1.0f, 1.0f / 6.0f)
#define GRAD_sobel5                                                                             \
    grad5(h, r0, r1, r2, r3, r4, c0, c1, c2, c3, c4, 1.0f, 4.0f, 6.0f, 2.0f, 1.0f, 1.0f / 128.0f)
#define GRAD_prewitt5                                                                           \
    grad5(h, r0, r1, r2, r3, r4, c0, c1, c2, c3, c4, 1.0f, 1.0f, 1.0f, 1.0f, 2.0f, 1.0f / 50.0f)

#define NORMAL_BODY(TAPS, IDX, FILT, OUT)                                                       \
    int x = get_global_id(0), y = get_global_id(1);                                            \
    TAPS(IDX)                                                                                   \
    float2 g = GRAD_##FILT;                                                                     \
    float nx = kx * g.x, ny = ky * g.y;                                                         \
    float l2 = HN_LENGTH2(nx, ny, HN_MUL_ADD), nz;                                              \
    HN_RESCALE1(nx, ny, nz, l2)                                                                 \
    size_t o = 3 * ((size_t)y * width + x);                                                     \
    STORE_NORMAL_##OUT(out, o, nx, ny, nz, l2)

#define NORMAL_KERNELS(FILT, TAPS, OUT, T)                                                      \
    __kernel void normals_##FILT##_##OUT##_interior(__global const float *h, __global T *out,  \
                                                    int width, int height, float kx, float ky) \
    {                                                                                           \
        NORMAL_BODY(TAPS, IDX_DIRECT, FILT, OUT)                                                \
    }                                                                                           \
    __kernel void normals_##FILT##_##OUT##_border(__global const float *h, __global T *out,    \
                                                  int width, int height, float kx, float ky,   \
                                                  int edge)                                     \
    {                                                                                           \
        NORMAL_BODY(TAPS, IDX_EDGE, FILT, OUT)                                                  \
    }

#define NORMAL_FILTER(FILT, TAPS)                  \
    NORMAL_KERNELS(FILT, TAPS, normals, float)     \
    NORMAL_KERNELS(FILT, TAPS, u8, uchar)          \
    NORMAL_KERNELS(FILT, TAPS, u16, ushort)        \
    NORMAL_KERNELS(FILT, TAPS, f32, float)

NORMAL_FILTER(central, TAPS1)
NORMAL_FILTER(sobel3, TAPS1)
NORMAL_FILTER(scharr3, TAPS1)
NORMAL_FILTER(prewitt3, TAPS1)
NORMAL_FILTER(sobel5, TAPS2)
NORMAL_FILTER(prewitt5, TAPS2)
