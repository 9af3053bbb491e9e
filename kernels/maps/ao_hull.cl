/* Horizon-based ambient occlusion by line sweeps (after Timonen, "Line-Sweep Ambient Obscurance",
 * 2013), see heightnorm/maps/ao.py for the definition and the host side.
 *
 * Geometry: pixel (x, y) has height z = scale * h[y, x] in pixels. For one direction u (a unit
 * vector in the image plane), the image is covered by parallel lines along u, one pixel apart
 * across it. A line advances one pixel per step along its major axis (the axis where |u| is
 * largest) and `minor_step` pixels along the other; its samples are heights interpolated
 * linearly between the two nearest pixels of the minor axis. Along a line, the points already
 * visited lie in the direction d = -u. Each work-item walks one line and finds every sample's
 * horizon (the highest slope toward d over the samples within `radius_steps` steps) exactly,
 * from upper convex hulls of blocks of the line (see ao_sweep); HULL_SIZE > radius_steps
 * bounds the per-line arrays. Directions closer to the columns run on a transposed copy, so
 * that every line walks along contiguous memory.
 *
 * Per sample, with s = tan(horizon elevation) clamped below by the tangent plane's slope g
 * toward d (central difference along the line), the half-slice occlusion is
 *     occ = s^2 / (2 (1 + s^2)) + g (pi - 2 atan_fast(s) - 2 s / (1 + s^2)) / 4,
 * the exact cosine-weighted integral over the half slice divided by n_z (0 for a flat horizon on
 * a flat surface). It is split between the two pixels the sample lies between (weights 1 - f and
 * f, which add to 1 for every pixel); lines of one parity touch disjoint pixel rows, so each
 * launch runs one parity and the adds never race. ao_finish then gives
 *     ao = n_z * (1 - weight * sum(occ)),   weight = 2 / directions,
 * with n_z from central differences, clamped to [0, 1].
 */
#include "common.h"
#include "horizon.h"

#ifndef HULL_SIZE
#error "HULL_SIZE (a power of two > radius + 1) must be defined by the host"
#endif
#define HULL_MASK (HULL_SIZE - 1)
#define PI_F 3.14159265358979f

/* edge_index with a fast path for indices inside [0, n). */
inline int edge_fast(int i, int n, int edge)
{
    return (i >= 0 && i < n) ? i : edge_index(i, n, edge);
}

/* atan(x) for any x: the odd minimax polynomial on [-1, 1] (error below 1e-5 rad) and
 * atan(x) = +-pi/2 - atan(1/x) outside. PoCL's atan() is a slow library call. */
inline float atan_fast(float x)
{
    float ax = fabs(x);
    int big = ax > 1.0f;
    float t = big ? 1.0f / ax : ax;
    float t2 = t * t;
    float p = HN_ATAN_POLY(t, t2);
    p = big ? 1.57079633f - p : p;
    return x < 0.0f ? -p : p;
}

/* Height at major index a, minor position b0 + f (b0 integer), scaled to pixels. */
inline float line_sample(__global const float *h, int a, int b0, float f, int na, int nb,
                         int major_stride, int minor_stride, int edge, float scale)
{
    int ia = edge_fast(a, na, edge);
    int i0 = edge_fast(b0, nb, edge), i1 = edge_fast(b0 + 1, nb, edge);
    float z0 = h[ia * major_stride + i0 * minor_stride];
    float z1 = h[ia * major_stride + i1 * minor_stride];
    return scale * (z0 + f * (z1 - z0));
}

/* One line per work-item: line index line_first + 2 * gid; the line passes minor position
 * `line` at major index a_first (0 or na - 1) and moves `a_sign` per step. Every horizon is
 * the exact maximum over the samples within the radius. The line is cut into blocks of L = radius_steps steps; the window of step k (the L steps before it) is a
 * prefix of k's block and a suffix of the block before. The prefix's hull is the incremental
 * hull restarted at each block (exact: nothing leaves it). For the previous block, a
 * right-to-left hull build records what each insertion overwrote, so undoing insertions in
 * reverse gives the hull of each shrinking suffix in O(1); the tangent from k to it is found by
 * binary search. O(log L) per step. */
__kernel void ao_sweep(__global const float *h, __global float *acc, int na, int nb,
                       int major_stride, int minor_stride, int edge, float scale, int a_sign,
                       float minor_step, float phase, float step_length, int radius_steps,
                       int line_first, int line_count)
{
    int gid = (int)get_global_id(0);
    int line = line_first + 2 * gid;
    if (2 * gid < line_count) {
        int L = radius_steps;
        float block_z[2][HULL_SIZE];        /* raw samples of the current and previous block */
        float pre_z[HULL_SIZE];             /* prefix hull of the current block */
        int pre_k[HULL_SIZE];
        int suf[HULL_SIZE];                 /* suffix hull of the previous block: offsets */
        int undo_pos[HULL_SIZE], undo_val[HULL_SIZE], undo_top[HULL_SIZE];
        int pre_top = 0, suf_top = 0, have_prev = 0, cur = 0;
        int a_first = a_sign > 0 ? 0 : na - 1;
        int k_lo = 0, k_hi = na - 1;
        if (minor_step != 0.0f) {
            float k0 = (-1.0f - (float)line - phase) / minor_step;
            float k1 = ((float)nb - (float)line - phase) / minor_step;
            float lo = k0 < k1 ? k0 : k1, hi = k0 < k1 ? k1 : k0;
            lo = lo > -2.0f ? lo : -2.0f;
            hi = hi < (float)na + 1.0f ? hi : (float)na + 1.0f;
            int ilo = (int)floor(lo) - 1, ihi = (int)ceil(hi) + 1;
            k_lo = ilo > 0 ? ilo : 0;
            k_hi = ihi < na - 1 ? ihi : na - 1;
        }
        int k_start = k_lo - radius_steps;
        float pos = minor_step * (float)(k_start - 1) + phase;
        float fl = floor(pos);
        float z_prev = line_sample(h, a_first + a_sign * (k_start - 1), line + (int)fl, pos - fl,
                                   na, nb, major_stride, minor_stride, edge, scale);
        pos = minor_step * (float)k_start + phase;
        fl = floor(pos);
        float z_cur = line_sample(h, a_first + a_sign * k_start, line + (int)fl, pos - fl, na,
                                  nb, major_stride, minor_stride, edge, scale);
        float inv_step = 1.0f / step_length;
        int offset = 0; /* k - (start of k's block) */
        for (int k = k_start; k <= k_hi; k++) {
            float pos_next = minor_step * (float)(k + 1) + phase;
            float fl_next = floor(pos_next);
            float z_next = line_sample(h, a_first + a_sign * (k + 1), line + (int)fl_next,
                                       pos_next - fl_next, na, nb, major_stride, minor_stride,
                                       edge, scale);
            if (offset == L) { /* a new block: the finished one becomes the previous block */
                cur = 1 - cur;
                have_prev = 1;
                offset = 0;
                pre_top = 0;
                suf_top = 0;
                for (int o = L - 1; o >= 0; o--) { /* right-to-left upper hull, with undo */
                    float zo = block_z[1 - cur][o];
                    int t = suf_top;
                    while (t >= 2) {
                        int it = suf[t - 1], is = suf[t - 2];
                        float lhs = (block_z[1 - cur][it] - zo) * (float)(is - o);
                        float rhs = (block_z[1 - cur][is] - zo) * (float)(it - o);
                        if (lhs <= rhs)
                            t--;
                        else
                            break;
                    }
                    undo_pos[o] = t;
                    undo_val[o] = suf[t];
                    undo_top[o] = suf_top;
                    suf[t] = o;
                    suf_top = t + 1;
                }
            }
            /* Window: previous-block offsets >= offset, and this block's samples before k. */
            if (have_prev && offset > 0) { /* drop previous-block offset offset - 1 */
                int o = offset - 1;
                suf[undo_pos[o]] = undo_val[o];
                suf_top = undo_top[o];
            }
            while (pre_top >= 2) {
                int t = pre_top - 1, s = pre_top - 2;
                float lhs = (pre_z[t] - pre_z[s]) * (float)(k - pre_k[s]);
                float rhs = (z_cur - pre_z[s]) * (float)(pre_k[t] - pre_k[s]);
                if (lhs <= rhs)
                    pre_top--;
                else
                    break;
            }
            if (k >= k_lo) {
                float g = (z_prev - z_next) * (0.5f * inv_step);
                float s = g;
                if (pre_top > 0) {
                    int t = pre_top - 1;
                    float horizon = (pre_z[t] - z_cur) / ((float)(k - pre_k[t]) * step_length);
                    s = horizon > s ? horizon : s;
                }
                if (have_prev && suf_top > 0) {
                    /* suf[0] is the rightmost point; slopes from k rise then fall leftwards. */
                    int base = k - offset - L; /* step of previous-block offset 0 */
                    int lo = 0, hi = suf_top - 1;
                    while (lo < hi) {
                        int mid = (lo + hi) / 2;
                        int ja = suf[mid], jb = suf[mid + 1];
                        float da = (float)(k - base - ja), db = (float)(k - base - jb);
                        float fa = (block_z[1 - cur][ja] - z_cur) * db;
                        float fb = (block_z[1 - cur][jb] - z_cur) * da;
                        if (fb >= fa)
                            lo = mid + 1;
                        else
                            hi = mid;
                    }
                    int j = suf[lo];
                    float horizon = (block_z[1 - cur][j] - z_cur)
                                    / ((float)(k - base - j) * step_length);
                    s = horizon > s ? horizon : s;
                }
                float q = 1.0f / (1.0f + s * s);
                float occ = 0.5f * s * s * q;
                if (g != 0.0f)
                    occ += 0.25f * g * (PI_F - 2.0f * atan_fast(s) - 2.0f * s * q);
                pos = minor_step * (float)k + phase;
                fl = floor(pos);
                float f = pos - fl;
                int b0 = line + (int)fl;
                int a = a_first + a_sign * k;
                if (b0 >= 0 && b0 < nb)
                    acc[a * major_stride + b0 * minor_stride] += occ * (1.0f - f);
                if (b0 + 1 >= 0 && b0 + 1 < nb)
                    acc[a * major_stride + (b0 + 1) * minor_stride] += occ * f;
            }
            block_z[cur][offset] = z_cur;
            pre_z[pre_top] = z_cur;
            pre_k[pre_top] = k;
            pre_top++;
            offset++;
            z_prev = z_cur;
            z_cur = z_next;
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
