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
 * read-modify-write. The last RING_SIZE >= radius_steps + 2 samples are kept in a private ring,
 * so the window of a step is at most two contiguous runs of vectors: the horizon is a
 * branch-free loop of subtract, multiply, min over radius_steps vectors: the horizon behind a
 * sample is minus the lowest slope of the segments from the window's samples up to it.
 * O(pixels x directions x radius). With PAIRED (an even number of directions: each has its
 * opposite), the same segments' slopes also raise the horizons ahead of the window's samples,
 * kept in a second ring: one sweep gives both directions of a pair (see ao_sweep).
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
#include "horizon.h"

#ifndef RING_SIZE
#error "RING_SIZE (at least radius_steps + 2) must be defined by the host"
#endif
#ifndef GROUPS
#error "GROUPS (vectors of LANES lines per work-item) must be defined by the host"
#endif
#ifndef LANES
#error "LANES (4, 8 or 16: lines per work-item) must be defined by the host"
#endif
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
#define SHIFT_IN(v, x) ((float4)(x, (v).s0, (v).s1, (v).s2))
#define LAST(v) ((v).s3)
#elif LANES == 8
#define floatN float8
#define intN int8
#define vloadN vload8
#define vstoreN vstore8
#define SHIFT_IN(v, x) ((float8)(x, (v).s0, (v).s1, (v).s2, (v).s3, (v).s4, (v).s5, (v).s6))
#define LAST(v) ((v).s7)
#elif LANES == 16
#define floatN float16
#define intN int16
#define vloadN vload16
#define vstoreN vstore16
#define SHIFT_IN(v, x) ((float16)(x, (v).s0, (v).s1, (v).s2, (v).s3, (v).s4, (v).s5, (v).s6, \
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

/* The half-slice occlusion of a sample whose horizon slope is s (at least g), g the tangent
 * plane's slope toward the horizon's side (see the header). atan_fast(s) is the odd minimax
 * polynomial on [-1, 1] (error below 1e-5 rad) and atan(s) = +-pi/2 - atan(1/s) outside; one
 * division gives both 1 / (1 + s^2) and that 1 / |s|. */
ALWAYS_INLINE floatN slice_occlusion(floatN s, floatN g)
{
    floatN s2 = s * s;
    intN negative = s < (floatN)0.0f;
    floatN as = negative ? -s : s;
    intN big = as > (floatN)1.0f;
    floatN d = big ? as : (floatN)1.0f;
    floatN r = 1.0f / (d * (1.0f + s2));
    floatN q = d * r;                 /* 1 / (1 + s^2) */
    floatN t = big ? (1.0f + s2) * r : as; /* min(|s|, 1 / |s|) */
    floatN t2 = t * t;
    floatN p = HN_ATAN_POLY(t, t2);
    p = big ? (floatN)1.57079633f - p : p;
    floatN atan_s = negative ? -p : p;
    return 0.5f * s2 * q + 0.25f * g * (PI_F - 2.0f * atan_s - 2.0f * s * q);
}

/* Adds occ[g] * (1 - f) to the LANES pixels b0 + LANES g .. of `row` and occ[g] * f to the
 * pixels after them (the two pixels each line's sample lies between), skipping pixels outside
 * [0, nb): one read-modify-write of each group's LANES pixels (the pixel a group's last line
 * shares with the next group's first is added into the next group's vector) and one of the
 * band's last pixel. */
ALWAYS_INLINE void add_occlusion(__global float *row, int b0, float f, const floatN *occ, int nb)
{
    if (b0 >= 0 && b0 + LANES * GROUPS < nb) {
        float carry = 0.0f;
#pragma unroll
        for (int g = 0; g < GROUPS; g++) {
            floatN high = occ[g] * f;
            __global float *p = row + b0 + LANES * g;
            STOREN_GLOBAL(LOADN_GLOBAL(p) + occ[g] * (1.0f - f) + SHIFT_IN(high, carry), p);
            carry = LAST(high);
        }
        row[b0 + LANES * GROUPS] += carry;
    } else {
        float tl[LANES * GROUPS], th[LANES * GROUPS];
#pragma unroll
        for (int g = 0; g < GROUPS; g++) {
            STOREN(occ[g] * (1.0f - f), tl + LANES * g);
            STOREN(occ[g] * f, th + LANES * g);
        }
        for (int i = 0; i < LANES * GROUPS; i++) {
            int b = b0 + i;
            if (b >= 0 && b < nb)
                row[b] += tl[i];
            if (b + 1 >= 0 && b + 1 < nb)
                row[b + 1] += th[i];
        }
    }
}

#ifndef PAIRED
#error "PAIRED (1: each sweep also gives the opposite direction's horizons) must be defined"
#endif

/* The window's samples in ring slots base + t0 .. base + t1 - 1 (contiguous), against sample
 * k (z): sigma = (z - r) / distance is the slope of the segment from each window sample to
 * sample k. The horizon behind k is the highest -sigma (kept as the lowest sigma, `low`); with
 * PAIRED the same sigma raises the running horizon ahead of the window sample (`ahead`), so
 * each segment's slope is computed once for both directions. inv_distance[t] is 1 / the
 * distance of window slot t (sample k - L + t). */
ALWAYS_INLINE void window_part(floatN (*ring)[RING_SIZE], floatN (*ahead)[RING_SIZE],
                               floatN *low, const floatN *z, const floatN *inv_distance,
                               int base, int t0, int t1)
{
    for (int t = t0; t < t1; t++) {
        floatN to_sample = inv_distance[t];
#pragma unroll
        for (int g = 0; g < GROUPS; g++) {
            floatN sigma = (z[g] - ring[g][base + t]) * to_sample;
            low[g] = sigma < low[g] ? sigma : low[g];
#if PAIRED
            floatN up = ahead[g][base + t];
            ahead[g][base + t] = sigma > up ? sigma : up;
#endif
        }
    }
}

/* Work-item gid sweeps BAND = LANES x GROUPS adjacent lines, line0 .. line0 + BAND - 1 with
 * line0 = line_first + BAND * (parity + 2 gid), in GROUPS vectors of LANES lines: one step of
 * a band reads and writes BAND + 1 consecutive floats of one image row, so the row (a new page
 * and new cache lines at every step along the major axis) is paid for once per BAND lines. A
 * line is at minor position line + phase + minor_step * k at step k, major index
 * a_first + a_sign * k (a_first 0 or na - 1). Image element (major a, minor b) is
 * h[a * nb + b]; acc likewise.
 *
 * Step k stores sample k in the ring (RING_SIZE >= L + 2 slots, step i in slot
 * (i - k_start) mod RING_SIZE) and finds the horizon of sample k toward the samples behind it
 * (k - L .. k - 1: the sweep's own direction). With PAIRED, the same segments raise the
 * horizons ahead of those samples (the opposite direction's, on the same lines), and the
 * horizon ahead of sample k - L is complete: the lines are walked L steps further so that the
 * last samples see theirs. */
__kernel void ao_sweep(__global const float *h, __global float *acc, int na, int nb, int edge,
                       float scale, int a_sign, float minor_step, float phase,
                       float step_length, int radius_steps, int line_first, int band_count,
                       int parity)
{
    int band = parity + 2 * (int)get_global_id(0);
    if (band < band_count) {
        int L = radius_steps;
        int line0 = line_first + LANES * GROUPS * band;
        floatN ring[GROUPS][RING_SIZE];
#if PAIRED
        floatN ahead[GROUPS][RING_SIZE];
        for (int i = 0; i < RING_SIZE; i++)
#pragma unroll
            for (int g = 0; g < GROUPS; g++)
                ahead[g][i] = (floatN)(0.0f);
#else
        floatN (*ahead)[RING_SIZE] = 0;
#endif
        floatN z_cur[GROUPS];
        floatN inv_distance[RING_SIZE];
        for (int t = 0; t < L; t++)
            inv_distance[t] = (floatN)(1.0f / ((float)(L - t) * step_length));
        int a_first = a_sign > 0 ? 0 : na - 1;
        int k_lo = 0, k_hi = na - 1;
        if (minor_step != 0.0f) {
            /* Steps where some line's pixels b0, b0 + 1 reach [0, nb). */
            float k0 = (-1.0f - (float)(line0 + LANES * GROUPS - 1) - phase) / minor_step;
            float k1 = ((float)nb - (float)line0 - phase) / minor_step;
            float lo = k0 < k1 ? k0 : k1, hi = k0 < k1 ? k1 : k0;
            lo = lo > -2.0f ? lo : -2.0f;
            hi = hi < (float)na + 1.0f ? hi : (float)na + 1.0f;
            int ilo = (int)FLOOR_F(lo) - 1, ihi = (int)CEIL_F(hi) + 1;
            k_lo = ilo > 0 ? ilo : 0;
            k_hi = ihi < na - 1 ? ihi : na - 1;
        }
        int k_start = k_lo - L;
        int k_end = PAIRED ? k_hi + L : k_hi;
        float pos = minor_step * (float)k_start + phase;
        float fl = FLOOR_F(pos);
        __global const float *row0 = h + edge_fast(a_first + a_sign * k_start, na, edge) * nb;
#pragma unroll
        for (int g = 0; g < GROUPS; g++)
            z_cur[g] = lines_sample(row0, line0 + LANES * g + (int)fl, pos - fl, nb, edge, scale);
        float half_inv_step = 0.5f / step_length;
        /* Ring slots of steps k, k - 1, k - L and k - L - 1. */
        int slot = 0, previous = RING_SIZE - 1, first = RING_SIZE - L;
        int before_first = RING_SIZE - L - 1;
        for (int k = k_start; k <= k_end; k++) {
            float pos_next = minor_step * (float)(k + 1) + phase;
            float fl_next = FLOOR_F(pos_next);
            float f_next = pos_next - fl_next;
            __global const float *row_next = h + edge_fast(a_first + a_sign * (k + 1), na, edge)
                                                 * nb;
            {
                int a_ahead = a_first + a_sign * (k + PREFETCH_STEPS + 1);
                if (a_ahead >= 0 && a_ahead < na) {
                    int b_ahead = line0
                                  + (int)FLOOR_F(minor_step * (float)(k + PREFETCH_STEPS) + phase);
                    for (int o = 0; o <= LANES * GROUPS; o += 16) {
                        HN_PREFETCH(h + a_ahead * nb + b_ahead + o);
                        HN_PREFETCH_W(acc + (a_ahead - a_sign) * nb + b_ahead + o);
                    }
                    HN_PREFETCH(h + a_ahead * nb + b_ahead + LANES * GROUPS);
                    HN_PREFETCH_W(acc + (a_ahead - a_sign) * nb + b_ahead + LANES * GROUPS);
                }
            }
            floatN z_next[GROUPS];
#pragma unroll
            for (int g = 0; g < GROUPS; g++) {
                z_next[g] = lines_sample(row_next, line0 + LANES * g + (int)fl_next, f_next, nb,
                                         edge, scale);
                ring[g][slot] = z_cur[g];
            }
            int behind_out = k >= k_lo && k <= k_hi;
            /* Steps whose segments reach a sample that is output (behind or ahead). */
            if (k >= k_lo && k <= k_end) {
                /* Running minima of sigma, from minus the tangent plane's slope toward the
                 * samples behind (a central difference); the horizon ahead of sample k starts
                 * from that slope's negation, the tangent plane toward the samples ahead. */
                floatN low[GROUPS];
#pragma unroll
                for (int g = 0; g < GROUPS; g++) {
                    low[g] = (z_next[g] - ring[g][previous]) * half_inv_step;
#if PAIRED
                    ahead[g][slot] = low[g];
#endif
                }
                /* The window, slots first .. first + L - 1 modulo RING_SIZE: two runs. */
                int run = RING_SIZE - first < L ? RING_SIZE - first : L;
                window_part(ring, ahead, low, z_cur, inv_distance, first, 0, run);
                window_part(ring, ahead, low, z_cur, inv_distance, first - RING_SIZE, run, L);
                if (behind_out) {
                    pos = minor_step * (float)k + phase;
                    fl = FLOOR_F(pos);
                    floatN occ[GROUPS];
#pragma unroll
                    for (int g = 0; g < GROUPS; g++) {
                        floatN slope = (ring[g][previous] - z_next[g]) * half_inv_step;
                        occ[g] = slice_occlusion(-low[g], slope);
                    }
                    add_occlusion(acc + (a_first + a_sign * k) * nb, line0 + (int)fl, pos - fl,
                                  occ, nb);
                }
#if PAIRED
                if (k - L >= k_lo && k - L <= k_hi) { /* sample k - L's horizon ahead is done */
                    pos = minor_step * (float)(k - L) + phase;
                    fl = FLOOR_F(pos);
                    int after_first = first + 1 == RING_SIZE ? 0 : first + 1;
                    floatN occ[GROUPS];
#pragma unroll
                    for (int g = 0; g < GROUPS; g++) {
                        floatN slope = (ring[g][after_first] - ring[g][before_first])
                                       * half_inv_step;
                        occ[g] = slice_occlusion(ahead[g][first], slope);
                    }
                    add_occlusion(acc + (a_first + a_sign * (k - L)) * nb, line0 + (int)fl,
                                  pos - fl, occ, nb);
                }
#endif
            }
#pragma unroll
            for (int g = 0; g < GROUPS; g++)
                z_cur[g] = z_next[g];
            previous = slot;
            before_first = first;
            slot = slot + 1 == RING_SIZE ? 0 : slot + 1;
            first = first + 1 == RING_SIZE ? 0 : first + 1;
        }
    }
}

/* The 8 x 8 block r[0..7] (rows) transposed in place: three stages of two-vector shuffles
 * (what clang lowers to vunpck / vshufps / vperm2f128 on x86; plain component moves elsewhere). */
ALWAYS_INLINE void transpose8x8(float8 *r)
{
    float8 t[8], u[8];
#pragma unroll
    for (int i = 0; i < 8; i += 2) {
        t[i] = (float8)(r[i].s0, r[i + 1].s0, r[i].s1, r[i + 1].s1,
                        r[i].s4, r[i + 1].s4, r[i].s5, r[i + 1].s5);
        t[i + 1] = (float8)(r[i].s2, r[i + 1].s2, r[i].s3, r[i + 1].s3,
                            r[i].s6, r[i + 1].s6, r[i].s7, r[i + 1].s7);
    }
#pragma unroll
    for (int i = 0; i < 8; i += 4) {
#pragma unroll
        for (int j = 0; j < 2; j++) {
            float8 a = t[i + j], b = t[i + j + 2];
            u[i + 2 * j] = (float8)(a.s0, a.s1, b.s0, b.s1, a.s4, a.s5, b.s4, b.s5);
            u[i + 2 * j + 1] = (float8)(a.s2, a.s3, b.s2, b.s3, a.s6, a.s7, b.s6, b.s7);
        }
    }
#pragma unroll
    for (int j = 0; j < 4; j++) {
        r[j] = (float8)(u[j].lo, u[j + 4].lo);
        r[j + 4] = (float8)(u[j].hi, u[j + 4].hi);
    }
}

/* sqrt of 8 lanes, inline (HN_SQRT1 of common.h per lane) where clang has the builtin. */
#if defined(__clang__) && defined(__has_builtin)
#if __has_builtin(__builtin_sqrtf)
#define SQRT8(v) ((float8)(HN_SQRT1((v).s0), HN_SQRT1((v).s1), HN_SQRT1((v).s2), \
                           HN_SQRT1((v).s3), HN_SQRT1((v).s4), HN_SQRT1((v).s5), \
                           HN_SQRT1((v).s6), HN_SQRT1((v).s7)))
#endif
#endif
#ifndef SQRT8
#define SQRT8(v) sqrt(v)
#endif

#if defined(__clang__)
typedef float8 float8_unaligned __attribute__((aligned(4)));
#define LOAD8_GLOBAL(p) (*(__global const float8_unaligned *)(p))
#define STORE8_GLOBAL(v, p) (*(__global float8_unaligned *)(p) = (v))
#else
#define LOAD8_GLOBAL(p) vload8(0, p)
#define STORE8_GLOBAL(v, p) vstore8(v, 0, p)
#endif

/* Work-items of the transpose and finish kernels take TILE_BLOCKS x TILE_BLOCKS blocks of
 * 8 x 8 (16 x 16 pixels): the transposed side's rows are then read or written a whole cache
 * line (64 bytes) at a time. */
#define TILE_BLOCKS 2

/* dst (cols x rows) = src (rows x cols) transposed, for the 8 x 8 block at column x0, row y0
 * (vector loads, an in-register transpose, vector stores; element by element where the block
 * crosses the border). */
ALWAYS_INLINE void transpose_block(__global const float *src, __global float *dst, int cols,
                                   int rows, int x0, int y0)
{
    if (x0 + 8 <= cols && y0 + 8 <= rows) {
        float8 r[8];
#pragma unroll
        for (int i = 0; i < 8; i++)
            r[i] = LOAD8_GLOBAL(src + (size_t)(y0 + i) * cols + x0);
        transpose8x8(r);
#pragma unroll
        for (int j = 0; j < 8; j++)
            STORE8_GLOBAL(r[j], dst + (size_t)(x0 + j) * rows + y0);
    } else {
        for (int i = 0; i < 8 && y0 + i < rows; i++)
            for (int j = 0; j < 8 && x0 + j < cols; j++)
                dst[(size_t)(x0 + j) * rows + y0 + i] = src[(size_t)(y0 + i) * cols + x0 + j];
    }
}

/* dst (cols x rows) = src (rows x cols) transposed. The sweeps of directions closer to the
 * rows run on the transposed image, whose lines' minor axis is contiguous. */
__kernel void transpose(__global const float *src, __global float *dst, int cols, int rows)
{
    int x0 = 8 * TILE_BLOCKS * (int)get_global_id(0), y0 = 8 * TILE_BLOCKS * (int)get_global_id(1);
#pragma unroll
    for (int bj = 0; bj < TILE_BLOCKS; bj++)
#pragma unroll
        for (int bi = 0; bi < TILE_BLOCKS; bi++)
            if (x0 + 8 * bi < cols && y0 + 8 * bj < rows)
                transpose_block(src, dst, cols, rows, x0 + 8 * bi, y0 + 8 * bj);
}

/* ao_finish for the 8 x 8 block at column x0, row y0: vector loads and an in-register
 * transpose of acc_t inside the image, element by element (edge rule) where the block or its
 * neighbours cross the border. */
ALWAYS_INLINE void finish_block(__global const float *h, __global const float *acc,
                                __global const float *acc_t, __global float *out, int width,
                                int height, int edge, float scale, float weight, int has_acc,
                                int has_t, int x0, int y0)
{
    float half_scale = 0.5f * scale;
    if (x0 >= 1 && x0 + 9 <= width && y0 >= 1 && y0 + 9 <= height) {
        float8 t[8];
        if (has_t) {
#pragma unroll
            for (int j = 0; j < 8; j++)
                t[j] = LOAD8_GLOBAL(acc_t + (size_t)(x0 + j) * height + y0);
            transpose8x8(t);
        } else {
#pragma unroll
            for (int i = 0; i < 8; i++)
                t[i] = (float8)(0.0f);
        }
#pragma unroll
        for (int i = 0; i < 8; i++) {
            size_t row = (size_t)(y0 + i) * width + x0;
            float8 gx = half_scale * (LOAD8_GLOBAL(h + row + 1) - LOAD8_GLOBAL(h + row - 1));
            float8 gy = half_scale * (LOAD8_GLOBAL(h + row + width)
                                      - LOAD8_GLOBAL(h + row - width));
            float8 l2 = 1.0f + gx * gx + gy * gy;
            float8 nz = 1.0f / SQRT8(l2);
            float8 sum = has_acc ? LOAD8_GLOBAL(acc + row) + t[i] : t[i];
            float8 ao = nz * (1.0f - weight * sum);
            ao = ao < (float8)(0.0f) ? (float8)(0.0f) : ao;
            ao = ao > (float8)(1.0f) ? (float8)(1.0f) : ao;
            STORE8_GLOBAL(ao, out + row);
        }
    } else {
        for (int y = y0; y < y0 + 8 && y < height; y++) {
            int yu = edge_index(y - 1, height, edge), yd = edge_index(y + 1, height, edge);
            for (int x = x0; x < x0 + 8 && x < width; x++) {
                int xl = edge_index(x - 1, width, edge), xr = edge_index(x + 1, width, edge);
                float gx = half_scale * (h[(size_t)y * width + xr] - h[(size_t)y * width + xl]);
                float gy = half_scale * (h[(size_t)yd * width + x] - h[(size_t)yu * width + x]);
                float nz = 1.0f / HN_SQRT1(1.0f + gx * gx + gy * gy);
                float sum = (has_acc ? acc[(size_t)y * width + x] : 0.0f)
                            + (has_t ? acc_t[(size_t)x * height + y] : 0.0f);
                float ao = nz * (1.0f - weight * sum);
                out[(size_t)y * width + x] = ao < 0.0f ? 0.0f : (ao > 1.0f ? 1.0f : ao);
            }
        }
    }
}

/* ao = n_z * (1 - weight * (acc + acc_t^T)), n_z of the central-difference gradient, clamped to
 * [0, 1]: acc holds the sweeps of the directions closer to the columns (read when has_acc),
 * acc_t (width x height, transposed; read when has_t) those of the directions closer to the
 * rows. */
__kernel void ao_finish(__global const float *h, __global const float *acc,
                        __global const float *acc_t, __global float *out, int width, int height,
                        int edge, float scale, float weight, int has_acc, int has_t)
{
    int x0 = 8 * TILE_BLOCKS * (int)get_global_id(0), y0 = 8 * TILE_BLOCKS * (int)get_global_id(1);
#pragma unroll
    for (int bj = 0; bj < TILE_BLOCKS; bj++)
#pragma unroll
        for (int bi = 0; bi < TILE_BLOCKS; bi++)
            if (x0 + 8 * bi < width && y0 + 8 * bj < height)
                finish_block(h, acc, acc_t, out, width, height, edge, scale, weight, has_acc,
                             has_t, x0 + 8 * bi, y0 + 8 * bj);
}
