/* Shared helpers for heightnorm's kernels: edge indexing and normal packing.
 *
 * Written for PoCL's loop vectorizer as much as for GPUs: helpers are inline, use arithmetic and
 * ternaries instead of clamp()/min()/max()/normalize() calls, and kernels avoid early returns.
 */
#ifndef HEIGHTNORM_COMMON_H
#define HEIGHTNORM_COMMON_H

/* No fused multiply-add contraction: the kernels spell out each multiply-add (HN_MUL_ADD), so
 * that every kernel layout gives the same bits on one device, and the packed output equals
 * packing the float normals on the host up to float32 rounding of a tie. */
#pragma OPENCL FP_CONTRACT OFF

/* The CPU code path (heightnorm/cl/cpu.py passes one of these to every CPU build):
 * HN_PATH_AVX512 (AVX-512 F + BW, VBMI used where present), HN_PATH_AVX2 (AVX2 + FMA),
 * HN_PATH_GENERIC (anything). Without one (GPUs), AVX-512 code is used where the compiler
 * targets it. HN_AVX512 marks the AVX-512 code below and in normals_vec.cl. A path the
 * compiler's target cannot execute is refused here rather than miscompiled. */
#if defined(HN_PATH_AVX512)
#if !(defined(__clang__) && defined(__AVX512F__) && defined(__AVX512BW__))
#error "HN_PATH_AVX512: the compiler does not target AVX-512 F and BW on this device"
#endif
#define HN_AVX512 1
#elif defined(HN_PATH_AVX2)
#if !(defined(__clang__) && defined(__AVX2__) && defined(__FMA__))
#error "HN_PATH_AVX2: the compiler does not target AVX2 and FMA on this device"
#endif
#define HN_AVX2 1
#elif !defined(HN_PATH_GENERIC) && defined(__clang__) && defined(__AVX512F__)
#define HN_AVX512 1
#endif

/* Edge modes, the values of the `edge` argument: EDGE_WRAP tileable (index -1 is n - 1),
 * EDGE_CLAMP the border pixel repeated, EDGE_MIRROR reflected about the border pixel, which is
 * not repeated (-1 -> 1). */
#if !defined(EDGE_WRAP) || !defined(EDGE_CLAMP) || !defined(EDGE_MIRROR)
#error "EDGE_WRAP, EDGE_CLAMP, EDGE_MIRROR: defined by the host (heightnorm/cl/constants.py)"
#endif

/* Prefetches for reading and for writing (prefetchw where the CPU has it): hints only, nothing
 * where the compiler has no prefetch builtin. */
#if defined(__clang__) && defined(__has_builtin)
#if __has_builtin(__builtin_prefetch)
#define HN_PREFETCH(a) __builtin_prefetch(a, 0, 3)
#define HN_PREFETCH_W(a) __builtin_prefetch(a, 1, 3)
#endif
#endif
#ifndef HN_PREFETCH
#define HN_PREFETCH(a) ((void)0)
#define HN_PREFETCH_W(a) ((void)0)
#endif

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

/* The weighted sum of an image's raw channel values v0.. without sRGB decoding (height.cl's
 * mode 0), with the scale folded into the weights (Wi = wi * scale) and the channels added with
 * multiply-adds: h = W0 v0 (+ W1 v1 (+ W2 v2 (+ W3 v3))) over the first nc channels. height.cl
 * and the colour kernels of normals_vec.cl (HEIGHT_FOLDED16 there for 16 pixels) compute it. */
inline float folded_height(float v0, float v1, float v2, float v3, int nc, float W0, float W1,
                           float W2, float W3)
{
    float h = W0 * v0;
    if (nc > 1)
        h = HN_MUL_ADD(W1, v1, h);
    if (nc > 2)
        h = HN_MUL_ADD(W2, v2, h);
    if (nc > 3)
        h = HN_MUL_ADD(W3, v3, h);
    return h;
}

/* nx^2 + ny^2 + 1, the squared length of (nx, ny, 1), with the multiply-add MUL_ADD (HN_MUL_ADD
 * or its vector form): every kernel normalises through this one expression. */
#define HN_LENGTH2(nx, ny, MUL_ADD) MUL_ADD(nx, nx, MUL_ADD(ny, ny, 1.0f))

/* Slopes whose squares overflow (heights near the float range, e.g. a ridge of +-3e38, give
 * differences of 1e38 or infinity): there the normal is (nx, ny, 1) scaled by 2^-66 before
 * squaring, with infinite slopes taken as +-FLT_MAX, so that finite heights give finite,
 * correctly signed normals ((+-1, 0, 0) for an infinite x slope) instead of inf * 0 = NaN.
 * 2^-66 keeps 2 * (FLT_MAX 2^-66)^2 finite and, where l2 overflowed, nx^2 or ny^2 above 0.03.
 * Every other pixel keeps nz = 1 and its l2 (NaN slopes stay NaN). HN_RESCALE1 on scalars,
 * ROW_OUT of normals_vec.cl the same lane by lane. */
#define HN_HUGE_SCALE 0x1p-66f
#define HN_FINITE(v) ((v) > FLT_MAX ? FLT_MAX : ((v) < -FLT_MAX ? -FLT_MAX : (v)))
#define HN_RESCALE1(nx, ny, nz, l2)                                                             \
    {                                                                                           \
        int huge_ = !((l2) < INFINITY) && (nx) == (nx) && (ny) == (ny);                         \
        nx = huge_ ? HN_FINITE(nx) * HN_HUGE_SCALE : (nx);                                      \
        ny = huge_ ? HN_FINITE(ny) * HN_HUGE_SCALE : (ny);                                      \
        nz = huge_ ? HN_HUGE_SCALE : 1.0f;                                                      \
        l2 = huge_ ? HN_MUL_ADD(nx, nx, HN_MUL_ADD(ny, ny, (nz) * (nz))) : (l2);                \
    }

/* sqrt() is a call PoCL does not inline (its library is built for another CPU target); clang's
 * builtin is the same correctly rounded llvm.sqrt, inline. Other compilers get sqrt(). */
#if defined(__clang__) && defined(__has_builtin)
#if __has_builtin(__builtin_sqrtf)
#define HN_SQRT1(x) __builtin_sqrtf(x)
#endif
#endif
#ifndef HN_SQRT1
#define HN_SQRT1(x) sqrt(x)
#endif

/* scale / sqrt(l2), for l2 = nx^2 + ny^2 + 1 (HN_LENGTH2): the normal is (nx, ny, 1) times
 * this with scale 1, and the packed outputs scale it once by half their range (below).
 *
 * Where clang compiles for AVX-512 (PoCL on such CPUs), one Newton step from the 14-bit
 * estimate vrsqrt14: with r ~ 1/sqrt(l2), e = 1 - l2 * r * r (small) and scale * r * (1 + e/2),
 * in three multiplies and two multiply-adds. Over 8 million l2 from 1 to 1e36 its relative
 * error is at most 7.5e-8 for scale 1 and 0.5, 1.34e-7 for 127.5 and 32767.5, against 8.9e-8
 * and 1.48e-7 for the square root, division and multiply it replaces, so normal maps are as
 * exact; the two differ in the last bit now and then, which moves a packed level only within
 * float32 rounding of a tie. Why: a square root and a division of 16 lanes keep the divider
 * busy ~20 cycles, the largest single cost of the CPU kernels (8-20% of their time; measured
 * in benchmarks/RESULTS.md). VRSQRT14's result is defined bit for bit and its scalar and
 * vector forms agree, so every kernel layout on one CPU gives the same bits. l2 = +inf (slopes
 * whose squares overflow) gives 0, like 1 / sqrt(inf). Other devices: the square root and
 * division. */
#if defined(HN_AVX512) && defined(__has_builtin)
#if __has_builtin(__builtin_ia32_rsqrt14ss_mask) && __has_builtin(__builtin_ia32_rsqrt14ps512_mask)
#define HN_NEWTON_RSQRT 1
#define HN_RSQRT_EST1(x)                                                                        \
    (__builtin_ia32_rsqrt14ss_mask((float4)(x), (float4)(x), (float4)(0.0f), (uchar)1)[0])
#define HN_RSQRT_EST16(v) __builtin_ia32_rsqrt14ps512_mask(v, (float16)0.0f, (ushort)0xffff)
#endif
#endif
/* AVX2 (HN_PATH_AVX2): the same Newton step from the 12-bit estimate vrsqrtps / vrsqrtss
 * (8 lanes, two per 16). Its result lies within 2.4e-7 of 1 / sqrt(l2) relative for scale 1
 * (one ulp or two more than the square root and division), for 8-bit outputs well inside
 * the half level a packed value may move only within float32 rounding of a tie. Why: on Zen 1
 * a 256-bit square root and division take ~29 and ~15 cycles for 8 lanes, more than all the
 * other work of 8 pixels together (benchmarks/RESULTS.md, round 8). The estimate's bits are
 * the CPU's own (AMD and Intel differ) but its scalar and vector forms agree on one CPU. */
#if defined(HN_AVX2) && defined(__has_builtin)
#if __has_builtin(__builtin_ia32_rsqrtss) && __has_builtin(__builtin_ia32_rsqrtps256)
#define HN_NEWTON_RSQRT 1
#define HN_RSQRT_EST1(x) (__builtin_ia32_rsqrtss((float4)(x))[0])
#define HN_RSQRT_EST16(v)                                                                       \
    ((float16)(__builtin_ia32_rsqrtps256((v).lo), __builtin_ia32_rsqrtps256((v).hi)))
#endif
#endif
#define HN_NEWTON_SCALE(l2, r, scale, MUL_ADD)                                                  \
    MUL_ADD((r) * (0.5f * (scale)), MUL_ADD(-((l2) * (r)), r, 1.0f), (r) * (scale))

inline float hn_inv_length(float l2, float scale)
{
#ifdef HN_NEWTON_RSQRT
    float s = HN_NEWTON_SCALE(l2, HN_RSQRT_EST1(l2), scale, HN_MUL_ADD);
    return l2 < INFINITY ? s : 0.0f;
#else
    return (1.0f / HN_SQRT1(l2)) * scale;
#endif
}

/* Packed outputs store c * s + half_max for each component c in (nx, ny, 1), with
 * s = half_max / sqrt(l2) (hn_inv_length) and one multiply-add: round-to-nearest of
 * (n + 1) / 2 * max for 8 and 16 bits (max = 2 * half_max; the offset half_max + 0.5 = 128 or
 * 32768 is exact, and the sum is >= 0, so the conversion truncates like floor()), (n + 1) / 2
 * for float. Fewer roundings than packing the rounded normal: the result can differ from
 * heightnorm.pack_normals of the float normals by one level where a value lies within float32
 * rounding of a tie. */
#define PACK_UNORM_SCALED(c, s, half_max) HN_MUL_ADD(c, s, (half_max) + 0.5f)
#define PACK_FLOAT_SCALED(c, s) HN_MUL_ADD(c, s, 0.5f)

/* One pixel's output at out[o], out[o + 1], out[o + 2] from the normal's direction
 * (nx, ny, nz) and l2 = its squared length (HN_LENGTH2, nz = 1, or HN_RESCALE1), for each
 * output of the normals kernels: `normals` float xyz, `u8` / `u16` packed integers, `f32`
 * packed floats. With nz = 1, nz * s is s exactly. */
#define STORE_NORMAL_normals(out, o, nx, ny, nz, l2)                                            \
    {                                                                                           \
        float inv_ = hn_inv_length(l2, 1.0f);                                                   \
        (out)[o] = (nx) * inv_;                                                                 \
        (out)[(o) + 1] = (ny) * inv_;                                                           \
        (out)[(o) + 2] = (nz) * inv_;                                                           \
    }
#define STORE_NORMAL_UNORM(T, out, o, nx, ny, nz, l2, half_max)                                 \
    {                                                                                           \
        float s_ = hn_inv_length(l2, half_max);                                                 \
        (out)[o] = (T)PACK_UNORM_SCALED(nx, s_, half_max);                                      \
        (out)[(o) + 1] = (T)PACK_UNORM_SCALED(ny, s_, half_max);                                \
        (out)[(o) + 2] = (T)PACK_UNORM_SCALED(nz, s_, half_max);                                \
    }
#define STORE_NORMAL_u8(out, o, nx, ny, nz, l2)                                                 \
    STORE_NORMAL_UNORM(uchar, out, o, nx, ny, nz, l2, 127.5f)
#define STORE_NORMAL_u16(out, o, nx, ny, nz, l2)                                                \
    STORE_NORMAL_UNORM(ushort, out, o, nx, ny, nz, l2, 32767.5f)
#define STORE_NORMAL_f32(out, o, nx, ny, nz, l2)                                                \
    {                                                                                           \
        float s_ = hn_inv_length(l2, 0.5f);                                                     \
        (out)[o] = PACK_FLOAT_SCALED(nx, s_);                                                   \
        (out)[(o) + 1] = PACK_FLOAT_SCALED(ny, s_);                                             \
        (out)[(o) + 2] = PACK_FLOAT_SCALED(nz, s_);                                             \
    }

#endif
