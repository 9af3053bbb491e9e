/* Shared helpers for heightnorm's kernels: edge indexing and normal packing.
 *
 * Written for PoCL's loop vectorizer as much as for GPUs: helpers are inline, use arithmetic and
 * ternaries instead of clamp()/min()/max()/normalize() calls, and kernels avoid early returns.
 */
#ifndef HEIGHTNORM_COMMON_H
#define HEIGHTNORM_COMMON_H

/* No fused multiply-add contraction: results are the same bits on every device, and the packed
 * output equals packing the float normals on the host. */
#pragma OPENCL FP_CONTRACT OFF

/* Edge modes; the values are the ones heightnorm.normals passes as the `edge` argument. */
#define EDGE_WRAP 0   /* tileable: index -1 is n - 1 */
#define EDGE_CLAMP 1  /* border pixel repeated */
#define EDGE_MIRROR 2 /* reflected about the border pixel, which is not repeated: -1 -> 1 */

/* Map any index i onto [0, n) by the edge rule. */
inline int edge_index(int i, int n, int edge)
{
    int r;
    if (edge == EDGE_WRAP) {
        r = i % n;
        r = r < 0 ? r + n : r;
    } else if (edge == EDGE_CLAMP) {
        r = i < 0 ? 0 : (i >= n ? n - 1 : i);
    } else {
        int p = 2 * (n - 1);
        if (p == 0) {
            r = 0;
        } else {
            r = i % p;
            r = r < 0 ? r + p : r;
            r = r >= n ? p - r : r;
        }
    }
    return r;
}

/* a * b + c, fused (one rounding) where the device has a fused multiply-add instruction, as two
 * operations otherwise. Every kernel evaluates its formulas through this one macro, so the
 * kernel layouts agree bit for bit on one device (the tests compare them). Off x86 and for
 * compilers other than clang (GPU drivers) it is OpenCL's fma(); on x86 CPUs without FMA3
 * that would be a slow software call, so there it is the separate form. */
#if defined(__clang__) && defined(__has_builtin)
#if __has_builtin(__builtin_fmaf) \
    && (defined(__FMA__) || !(defined(__x86_64__) || defined(__i386__)))
#define HN_MUL_ADD(a, b, c) __builtin_fmaf(a, b, c)
#define HN_FMA_BUILTIN 1
#endif
#endif
#ifndef HN_MUL_ADD
#if defined(__clang__) && (defined(__x86_64__) || defined(__i386__))
#define HN_MUL_ADD(a, b, c) ((a) * (b) + (c))
#else
#define HN_MUL_ADD(a, b, c) fma(a, b, c)
#endif
#endif

/* nx^2 + ny^2 + 1, the squared length of (nx, ny, 1), with the multiply-add MUL_ADD (HN_MUL_ADD
 * or its vector form): every kernel normalises through this one expression. */
#define HN_LENGTH2(nx, ny, MUL_ADD) MUL_ADD(nx, nx, MUL_ADD(ny, ny, 1.0f))

/* The normal is (nx * inv, ny * inv, inv) with inv = 1 / sqrt(nx^2 + ny^2 + 1). Packed outputs
 * store c * inv * half_max + half_max for each component c in (nx, ny, 1), scaled once
 * (s = inv * half_max) and offset with one multiply-add: round-to-nearest of (n + 1) / 2 * max
 * for 8 and 16 bits (max = 2 * half_max; the offset half_max + 0.5 = 128 or 32768 is exact,
 * and the sum is >= 0, so the conversion truncates like floor()), (n + 1) / 2 for float.
 * Fewer roundings than packing the rounded normal: the result can differ from
 * heightnorm.pack_normals of the float normals by one level where a value lies within float32
 * rounding of a tie. */
#define PACK_SCALE(inv, half_max) ((inv) * (half_max))
#define PACK_UNORM_SCALED(c, s, half_max) HN_MUL_ADD(c, s, (half_max) + 0.5f)
#define PACK_FLOAT_SCALED(c, s) HN_MUL_ADD(c, s, 0.5f)

/* One pixel's output at out[o], out[o + 1], out[o + 2], for each output of the normals kernels:
 * `normals` float xyz, `u8` / `u16` packed integers, `f32` packed floats. */
#define STORE_NORMAL_normals(out, o, nx, ny, inv)                                               \
    {                                                                                           \
        (out)[o] = (nx) * (inv);                                                                \
        (out)[(o) + 1] = (ny) * (inv);                                                          \
        (out)[(o) + 2] = (inv);                                                                 \
    }
#define STORE_NORMAL_UNORM(T, out, o, nx, ny, inv, half_max)                                    \
    {                                                                                           \
        float s_ = PACK_SCALE(inv, half_max);                                                   \
        (out)[o] = (T)PACK_UNORM_SCALED(nx, s_, half_max);                                      \
        (out)[(o) + 1] = (T)PACK_UNORM_SCALED(ny, s_, half_max);                                \
        (out)[(o) + 2] = (T)PACK_UNORM_SCALED(1.0f, s_, half_max);                              \
    }
#define STORE_NORMAL_u8(out, o, nx, ny, inv) STORE_NORMAL_UNORM(uchar, out, o, nx, ny, inv, 127.5f)
#define STORE_NORMAL_u16(out, o, nx, ny, inv)                                                   \
    STORE_NORMAL_UNORM(ushort, out, o, nx, ny, inv, 32767.5f)
#define STORE_NORMAL_f32(out, o, nx, ny, inv)                                                   \
    {                                                                                           \
        float s_ = PACK_SCALE(inv, 0.5f);                                                       \
        (out)[o] = PACK_FLOAT_SCALED(nx, s_);                                                   \
        (out)[(o) + 1] = PACK_FLOAT_SCALED(ny, s_);                                             \
        (out)[(o) + 2] = PACK_FLOAT_SCALED(1.0f, s_);                                           \
    }

#endif
