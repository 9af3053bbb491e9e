/* Horizon-based ambient occlusion by line sweeps, SIMD across lines; see heightnorm/maps/ao.py
 * for the definition and the host side.
 *
 * Geometry: pixel (x, y) has height z = scale * h[y, x] in pixels. For one direction u (a unit
 * vector in the image plane), the image is covered by parallel lines along u, one pixel apart
 * across it. A line advances one pixel per step along its major axis (the axis where |u| is
 * largest) and `minor_step` pixels along the other; its samples are heights interpolated
 * linearly between the two nearest pixels of the minor axis. Along a line, the points already
 * visited lie in the direction d = -u. A sample's horizon is the highest slope toward d over the
 * samples within `radius_steps` steps behind it, taken exactly (every sample of the window).
 *
 * SIMD: one work-item sweeps a band of GROUPS x LANES adjacent lines in lockstep, one lane
 * each (GROUPS floatN vectors). At a step all lanes share the fractional minor position f, and
 * their pixels are consecutive pixels of the minor axis; the host passes an image whose minor
 * axis is the contiguous one (the transposed copy for directions closer to the rows), so a
 * step's samples are two contiguous vector loads per vector and its occlusion one contiguous
 * read-modify-write. The last
 * RING_SIZE > radius_steps samples are kept in a doubled ring (each written twice, RING_SIZE
 * apart), so the window of a step is one contiguous run of vectors: the horizon is a branch-free
 * loop of subtract, multiply, max over radius_steps vectors. O(pixels x directions x radius).
 *
 * Per sample, with s = tan(horizon elevation) clamped below by the tangent plane's slope g
 * toward d (central difference along the line), the half-slice occlusion is
 *     occ = s^2 / (2 (1 + s^2)) + g (pi - 2 atan_fast(s) - 2 s / (1 + s^2)) / 4,
 * the exact cosine-weighted integral over the half slice divided by n_z (0 for a flat horizon on
 * a flat surface). It is split between the two pixels the sample lies between (weights 1 - f and
 * f). A band's writes at a step cover GROUPS x LANES + 1 consecutive pixels, the next band's
 * start GROUPS x LANES later: each launch runs the bands of one parity, so the adds never
 * race. ao_finish then gives
 *     ao = n_z * (1 - weight * sum(occ)),   weight = 2 / directions,
 * with n_z from central differences, clamped to [0, 1].
 */
#include "common.h"

#ifndef RING_SIZE
#error "RING_SIZE (a power of two > radius_steps) must be defined by the host"
#endif
#ifndef GROUPS
#error "GROUPS (vectors of LANES lines per work-item) must be defined by the host"
#endif
#ifndef LANES
#error "LANES (4, 8 or 16: lines per work-item) must be defined by the host"
#endif
#define RING_MASK (RING_SIZE - 1)
#define PI_F 3.14159265358979f

/* Vector loads and stores of LANES floats at any float alignment. PoCL compiles the vloadN /
 * vstoreN builtins as out-of-line calls (the vectors go through the stack, which made a sweep
 * step several times slower); with clang a vector type of float alignment is a plain unaligned
 * load or store. Other compilers (GPU drivers) use the builtins. */
#if defined(__clang__)
#define LOADN(p) (*(const floatN_unaligned *)(p))
#define STOREN(v, p) (*(floatN_unaligned *)(p) = (v))
#define LOADN_GLOBAL(p) (*(__global const floatN_unaligned *)(p))
#define STOREN_GLOBAL(v, p) (*(__global floatN_unaligned *)(p) = (v))
#define FLOOR_F(x) __builtin_floorf(x)
#define CEIL_F(x) __builtin_ceilf(x)
#else
#define LOADN(p) vloadN(0, p)
#define STOREN(v, p) vstoreN(v, 0, p)
#define LOADN_GLOBAL(p) vloadN(0, p)
#define STOREN_GLOBAL(v, p) vstoreN(v, 0, p)
#define FLOOR_F(x) floor(x)
#define CEIL_F(x) ceil(x)
#endif

#if LANES == 4
#define floatN float4
#define intN int4
#define vloadN vload4
#define vstoreN vstore4
#define SHIFT_IN(v) ((float4)(0.0f, (v).s0, (v).s1, (v).s2))
#define LAST(v) ((v).s3)
#elif LANES == 8
#define floatN float8
#define intN int8
#define vloadN vload8
#define vstoreN vstore8
#define SHIFT_IN(v) ((float8)(0.0f, (v).s0, (v).s1, (v).s2, (v).s3, (v).s4, (v).s5, (v).s6))
#define LAST(v) ((v).s7)
#elif LANES == 16
#define floatN float16
#define intN int16
#define vloadN vload16
#define vstoreN vstore16
#define SHIFT_IN(v) ((float16)(0.0f, (v).s0, (v).s1, (v).s2, (v).s3, (v).s4, (v).s5, (v).s6, \
                               (v).s7, (v).s8, (v).s9, (v).sa, (v).sb, (v).sc, (v).sd, (v).se))
#define LAST(v) ((v).sf)
#else
#error "LANES must be 4, 8 or 16"
#endif
#if defined(__clang__)
typedef floatN floatN_unaligned __attribute__((aligned(4)));
#endif
#define ALWAYS_INLINE inline __attribute__((always_inline))

/* Prefetch hints (HN_PREFETCH, common.h). Each sweep step moves to another image row, a page
 * away, where the hardware prefetchers stop: without them half of a sweep's time here was
 * waiting for the rows' loads. */
#ifndef PREFETCH_STEPS
#define PREFETCH_STEPS 8 /* steps ahead */
#endif

/* edge_index with a fast path for indices inside [0, n). */
ALWAYS_INLINE int edge_fast(int i, int n, int edge)
{
    return (i >= 0 && i < n) ? i : edge_index(i, n, edge);
}

/* atan(x) for any x, per lane: the odd minimax polynomial on [-1, 1] (error below 1e-5 rad)
 * and atan(x) = +-pi/2 - atan(1/x) outside. */
ALWAYS_INLINE floatN atan_fast(floatN x)
{
    intN negative = x < (floatN)0.0f;
    floatN ax = negative ? -x : x;
    intN big = ax > (floatN)1.0f;
    floatN t = big ? (floatN)1.0f / ax : ax;
    floatN t2 = t * t;
    floatN p = (floatN)-0.01172120f;
    p = p * t2 + 0.05265332f;
    p = p * t2 - 0.11643287f;
    p = p * t2 + 0.19354346f;
    p = p * t2 - 0.33262347f;
    p = p * t2 + 0.99997726f;
    p = p * t;
    p = big ? (floatN)1.57079633f - p : p;
    return negative ? -p : p;
}

/* The LANES samples of lines b0 - line0 + i at major index a, fractional minor position f, in
 * pixels. `row` is the image row of major index a (minor axis contiguous). */
ALWAYS_INLINE floatN lines_sample(__global const float *row, int b0, float f, int nb, int edge,
                           float scale)
{
    floatN z0, z1;
    if (b0 >= 0 && b0 + LANES < nb) {
        z0 = LOADN_GLOBAL(row + b0);
        z1 = LOADN_GLOBAL(row + b0 + 1);
    } else {
        float t0[LANES], t1[LANES];
        for (int i = 0; i < LANES; i++) {
            t0[i] = row[edge_fast(b0 + i, nb, edge)];
            t1[i] = row[edge_fast(b0 + i + 1, nb, edge)];
        }
        z0 = LOADN(t0);
        z1 = LOADN(t1);
    }
    return scale * (z0 + f * (z1 - z0));
}

/* Work-item gid sweeps BAND = LANES x GROUPS adjacent lines, line0 .. line0 + BAND - 1 with
 * line0 = line_first + BAND * (parity + 2 gid), in GROUPS vectors of LANES lines: one step of
 * a band reads and writes BAND + 1 consecutive floats of one image row, so the row (a new page
 * and new cache lines at every step along the major axis) is paid for once per BAND lines. A
 * line passes minor position `line` at major index a_first (0 or na - 1) and moves `a_sign`
 * per step. Image element (major a, minor b) is h[a * nb + b]; acc likewise. */
__kernel void ao_sweep(__global const float *h, __global float *acc, int na, int nb, int edge,
                       float scale, int a_sign, float minor_step, float step_length,
                       int radius_steps, int line_first, int band_count, int parity)
{
    int band = parity + 2 * (int)get_global_id(0);
    if (band < band_count) {
        int L = radius_steps;
        int line0 = line_first + LANES * GROUPS * band;
        floatN ring[GROUPS][2 * RING_SIZE];
        floatN z_cur[GROUPS];
        /* [t]: 1 / ((L - t) step_length) in every lane, for window slot t (as vectors, so that
         * the loop's multiply takes them straight from memory). */
        floatN inv_distance[RING_SIZE];
        for (int t = 0; t < L; t++)
            inv_distance[t] = (floatN)(1.0f / ((float)(L - t) * step_length));
        int a_first = a_sign > 0 ? 0 : na - 1;
        int k_lo = 0, k_hi = na - 1;
        if (minor_step != 0.0f) {
            /* Steps where some line's pixels b0, b0 + 1 reach [0, nb). */
            float k0 = (-1.0f - (float)(line0 + LANES * GROUPS - 1)) / minor_step;
            float k1 = ((float)nb - (float)line0) / minor_step;
            float lo = k0 < k1 ? k0 : k1, hi = k0 < k1 ? k1 : k0;
            lo = lo > -2.0f ? lo : -2.0f;
            hi = hi < (float)na + 1.0f ? hi : (float)na + 1.0f;
            int ilo = (int)FLOOR_F(lo) - 1, ihi = (int)CEIL_F(hi) + 1;
            k_lo = ilo > 0 ? ilo : 0;
            k_hi = ihi < na - 1 ? ihi : na - 1;
        }
        int k_start = k_lo - L;
        float pos = minor_step * (float)k_start;
        float fl = FLOOR_F(pos);
        __global const float *row0 = h + edge_fast(a_first + a_sign * k_start, na, edge) * nb;
        for (int g = 0; g < GROUPS; g++)
            z_cur[g] = lines_sample(row0, line0 + LANES * g + (int)fl, pos - fl, nb, edge, scale);
        float half_inv_step = 0.5f / step_length;
        for (int k = k_start; k <= k_hi; k++) {
            float pos_next = minor_step * (float)(k + 1);
            float fl_next = FLOOR_F(pos_next);
            float f_next = pos_next - fl_next;
            __global const float *row_next = h + edge_fast(a_first + a_sign * (k + 1), na, edge)
                                                 * nb;
            pos = minor_step * (float)k;
            fl = FLOOR_F(pos);
            float f = pos - fl;
            int slot = k & RING_MASK;
            int first = (k - L) & RING_MASK; /* the window: steps k - L .. k - 1 */
            int previous = (k - 1) & RING_MASK;
            __global float *out_row = acc + (a_first + a_sign * k) * nb;
            {
                int a_ahead = a_first + a_sign * (k + PREFETCH_STEPS + 1);
                if (a_ahead >= 0 && a_ahead < na) {
                    int b_ahead = line0 + (int)FLOOR_F(minor_step * (float)(k + PREFETCH_STEPS));
                    for (int o = 0; o <= LANES * GROUPS + 1; o += 16) {
                        HN_PREFETCH(h + a_ahead * nb + b_ahead + o);
                        HN_PREFETCH_W(acc + (a_ahead - a_sign) * nb + b_ahead + o);
                    }
                    HN_PREFETCH(h + a_ahead * nb + b_ahead + LANES * GROUPS + 1);
                    HN_PREFETCH_W(acc + (a_ahead - a_sign) * nb + b_ahead + LANES * GROUPS + 1);
                }
            }
            for (int g = 0; g < GROUPS; g++) {
                floatN z = z_cur[g];
                floatN z_next = lines_sample(row_next, line0 + LANES * g + (int)fl_next, f_next,
                                             nb, edge, scale);
                if (k >= k_lo) {
                    floatN slope_g = (ring[g][previous] - z_next) * half_inv_step;
                    /* Four running maxima, so that the max chain does not bound the loop. */
                    floatN s = slope_g, s1 = slope_g, s2 = slope_g, s3 = slope_g;
                    int t = 0;
                    for (; t + 4 <= L; t += 4) {
                        floatN c0 = (ring[g][first + t] - z) * inv_distance[t];
                        floatN c1 = (ring[g][first + t + 1] - z) * inv_distance[t + 1];
                        floatN c2 = (ring[g][first + t + 2] - z) * inv_distance[t + 2];
                        floatN c3 = (ring[g][first + t + 3] - z) * inv_distance[t + 3];
                        s = c0 > s ? c0 : s;
                        s1 = c1 > s1 ? c1 : s1;
                        s2 = c2 > s2 ? c2 : s2;
                        s3 = c3 > s3 ? c3 : s3;
                    }
                    for (; t < L; t++) {
                        floatN c0 = (ring[g][first + t] - z) * inv_distance[t];
                        s = c0 > s ? c0 : s;
                    }
                    s1 = s1 > s3 ? s1 : s3;
                    s = s > s2 ? s : s2;
                    s = s > s1 ? s : s1;
                    floatN q = 1.0f / (1.0f + s * s);
                    floatN occ = 0.5f * s * s * q
                                 + 0.25f * slope_g * (PI_F - 2.0f * atan_fast(s) - 2.0f * s * q);
                    int b0 = line0 + LANES * g + (int)fl;
                    floatN low = occ * (1.0f - f), high = occ * f;
                    if (b0 >= 0 && b0 + LANES < nb) {
                        STOREN_GLOBAL(LOADN_GLOBAL(out_row + b0) + low + SHIFT_IN(high), out_row + b0);
                        out_row[b0 + LANES] += LAST(high);
                    } else {
                        float tl[LANES], th[LANES];
                        STOREN(low, tl);
                        STOREN(high, th);
                        for (int i = 0; i < LANES; i++) {
                            int b = b0 + i;
                            if (b >= 0 && b < nb)
                                out_row[b] += tl[i];
                            if (b + 1 >= 0 && b + 1 < nb)
                                out_row[b + 1] += th[i];
                        }
                    }
                }
                ring[g][slot] = z;
                ring[g][slot + RING_SIZE] = z;
                z_cur[g] = z_next;
            }
        }
    }
}

/* dst (cols x rows) = src (rows x cols) transposed, through TILE x TILE tiles of local memory
 * (work-groups of TILE x TILE); with `add`, dst += transposed src instead. The sweeps along
 * the image's columns run on the transposed image, whose lines are contiguous rows: walking a
 * column of a wide image touches a new page at every step. */
__kernel void transpose(__global const float *src, __global float *dst, int cols, int rows,
                        int add)
{
    __local float tile[TILE][TILE + 1];
    int lx = (int)get_local_id(0), ly = (int)get_local_id(1);
    int x = (int)get_group_id(0) * TILE + lx, y = (int)get_group_id(1) * TILE + ly;
    tile[ly][lx] = (x < cols && y < rows) ? src[y * cols + x] : 0.0f;
    barrier(CLK_LOCAL_MEM_FENCE);
    int tx = (int)get_group_id(1) * TILE + lx, ty = (int)get_group_id(0) * TILE + ly;
    if (tx < rows && ty < cols) {
        float v = tile[lx][ly];
        dst[ty * rows + tx] = add ? dst[ty * rows + tx] + v : v;
    }
}

/* ao = n_z * (1 - weight * acc), n_z of the central-difference gradient, clamped to [0, 1]. */
__kernel void ao_finish(__global const float *h, __global const float *acc, __global float *out,
                        int width, int height, int edge, float scale, float weight)
{
    int x = (int)get_global_id(0), y = (int)get_global_id(1);
    if (x < width && y < height) {
        int xl = edge_index(x - 1, width, edge), xr = edge_index(x + 1, width, edge);
        int yu = edge_index(y - 1, height, edge), yd = edge_index(y + 1, height, edge);
        float gx = 0.5f * scale * (h[y * width + xr] - h[y * width + xl]);
        float gy = 0.5f * scale * (h[yd * width + x] - h[yu * width + x]);
        float nz = 1.0f / sqrt(1.0f + gx * gx + gy * gy);
        float ao = nz * (1.0f - weight * acc[y * width + x]);
        out[y * width + x] = ao < 0.0f ? 0.0f : (ao > 1.0f ? 1.0f : ao);
    }
}
