/* Tangent-space normals for CPU devices: the kernels of normals.cl rewritten with explicit
 * 16-wide vectors, and fused with the height extraction of 8/16-bit grey and RGB(A) images.
 *
 * Every kernel here computes, per pixel, the operations of normals.cl (and of height.cl for the
 * fused sources) in the same order, or, where noted (HN_SCALED16), others that round the same
 * way, so the results are the same bits (tests/test_vector_kernels.py checks); they differ only
 * in how work is laid out:
 *
 * `*_x16` kernels: one work-item computes 16 consecutive pixels in each of ITEM_ROWS = 8
 *   consecutive rows with float16 arithmetic; global size ceil(width / 16) x ceil(height / 8),
 *   rounded up to the work-group size (extra work-items do nothing). The 8 rows share their tap
 *   rows and each tap row's horizontal differences (8 rows measured 5-8% faster than 4; and, for
 *   image sources, the height conversions). Rows beyond the image are mapped through
 *   edge_index() once per work-item; the first and last chunks of a row load the 16 columns
 *   they cover and shift in the columns beyond them, mapped once per work-item; all other
 *   chunks load every tap directly. The last chunk of a row is shifted left to end at the
 *   image's edge and stores only its new pixels. Needs width >= 16. On AVX2 CPUs most
 *   work-items take the fast rows instead (rows in groups of two or four, one overflow test per
 *   work-item; see HN_FAST_ROWS below), which give the same bits.
 * `*_edge` kernels: one pixel per work-item with every index mapped through edge_index(), for
 *   images narrower than 16 pixels.
 * Colour sources (u8c3 ...) have only `*_x16` kernels, which go through a local-memory tile
 *   (see "x16 kernels for colour images" below).
 *
 * Why: PoCL's loop vectorizer turns per-pixel kernels into vector code only when nothing in them
 * is a call it cannot inline, and sqrt(), vloadn() and vstoren() are such calls (PoCL's kernel
 * library is built for another CPU target than the kernels). Explicit float16 code needs no
 * vectorizer; loads and stores go through packed structs (plain unaligned vector accesses), the
 * inverse length is hn_inv_length of common.h (a Newton step from vrsqrt14 on AVX-512, else
 * clang's inline square root where there is one), and the 16 pixels' packed bytes are
 * interleaved by one byte shuffle and written with two stores. On PoCL this runs ~10x faster than
 * normals.cl; GPUs get the per-pixel kernels of normals.cl
 * (heightnorm.maps.normals_launch.KERNEL_LAYOUT).
 *
 * Sources (`SRC` in the names): `f32` float heights; `u8`, `u16` a one-channel image whose
 * height is value * scale, or 1 - value * scale when `invert` is non-zero (height.cl's result for
 * grey images without sRGB decoding); `u8c3`, `u8c4`, `u16c3`, `u16c4` an RGB or RGBA image whose
 * height is height.cl's weighted sum without sRGB decoding. Outputs as in normals.cl: `normals`,
 * `u8`, `u16`, `f32`.
 * Packed outputs of filters with a power-of-two normaliser take it folded into kx, ky
 * (FOLD_* below).
 */
#include "common.h"

/* ---- unaligned vector access (alignment 1) --------------------------------------------- */

typedef struct __attribute__((packed)) { float16 v; } hn_float16_p;
typedef struct __attribute__((packed)) { uchar16 v; } hn_uchar16_p;
typedef struct __attribute__((packed)) { ushort16 v; } hn_ushort16_p;
typedef struct __attribute__((packed)) { uint8 v; } hn_uint8_p;
typedef struct __attribute__((packed)) { uint4 v; } hn_uint4_p;

#define LD_PACKED(TYPE, p) (((__global const TYPE *)(p))->v)
#define ST_PACKED(TYPE, p, value) (((__global TYPE *)(p))->v = (value))

/* HN_PREFETCH / HN_PREFETCH_W: common.h. They never fault, so addresses past a row or the image
 * need no check. */

/* HN_SQRT1 (common.h) on 16 lanes: clang's inline builtin where there is one (sqrt() is a call
 * PoCL does not inline, which costs ~10% here). */
#if defined(__clang__) && defined(__has_builtin)
#if __has_builtin(__builtin_sqrtf)
#define HN_SQRT16(v) ((float16)(LANES(__builtin_sqrtf, v)))
#endif
#endif
#ifndef HN_SQRT16
#define HN_SQRT16(v) sqrt(v)
#endif

#define LANES(F, v) F((v).s0), F((v).s1), F((v).s2), F((v).s3), F((v).s4), F((v).s5), F((v).s6), \
    F((v).s7), F((v).s8), F((v).s9), F((v).sa), F((v).sb), F((v).sc), F((v).sd), F((v).se),     \
    F((v).sf)
#define TO_FLOAT(x) ((float)(x))
#define TO_INT(x) ((int)(x))
#define TO_UINT(x) ((uint)(x))
#define TO_UCHAR(x) ((uchar)(x))
#define TO_USHORT(x) ((ushort)(x))
/* v converted lane by lane to the 16-lane type T, as the scalar cast F does: with clang one
 * vector conversion (the same conversion of each lane: same bits); LANES(F, v) spells v out 16
 * times, which compiles to the same code, more slowly (benchmarks/RESULTS.md, round 15). */
#if defined(__clang__)
#define HN_CVT16(T, F, v) __builtin_convertvector((v), T)
#else
#define HN_CVT16(T, F, v) ((T)(LANES(F, v)))
#endif

/* Helpers that take or give 16-lane vectors are macros (statement expressions, which clang
 * and GCC accept), not functions: a float16 passed by value to a function, even one inlined,
 * makes clang warn once per call that it "changes the ABI" without AVX-512 (hundreds of lines
 * per build on AVX2 CPUs). The generated code is the same. */

/* HN_MUL_ADD (common.h) on 16 lanes. On the x86 paths, whole-vector FMA builtins (the same
 * per-lane fused operation, the same bits): written lane by lane, each use is 16 scalar calls
 * that the compiler has to put back together: the AVX2 grey program was 2.7 MB of C after
 * preprocessing and took ~6.4 s to build, now 0.56 MB and ~2 s (benchmarks/RESULTS.md,
 * round 15). */
#if defined(HN_FMA_BUILTIN) && defined(HN_AVX2) /* clang, AVX2 + FMA (common.h) */
#define hn_mul_add16(x, y, z) /* x * y + z */                                                   \
    ({                                                                                          \
        float16 a_ = (x), b_ = (y), c_ = (z);                                                   \
        (float16)(__builtin_ia32_vfmaddps256(a_.lo, b_.lo, c_.lo),                              \
                  __builtin_ia32_vfmaddps256(a_.hi, b_.hi, c_.hi));                             \
    })
#elif defined(HN_FMA_BUILTIN) && defined(HN_AVX512) /* clang, AVX-512 F */
#define hn_mul_add16(x, y, z) /* x * y + z; 4: the current rounding mode */                     \
    ({                                                                                          \
        float16 a_ = (x), b_ = (y), c_ = (z);                                                   \
        __builtin_astype(__builtin_ia32_vfmaddps512_mask(a_, b_, c_, (ushort)0xffff, 4),        \
                         float16);                                                              \
    })
#elif defined(HN_FMA_BUILTIN)
#define HN_FMA_LANE(i) __builtin_fmaf(a_.s##i, b_.s##i, c_.s##i)
#define hn_mul_add16(x, y, z) /* x * y + z; not a, b, c: those are lane names below */      \
    ({                                                                                          \
        float16 a_ = (x), b_ = (y), c_ = (z);                                                   \
        (float16)(HN_FMA_LANE(0), HN_FMA_LANE(1), HN_FMA_LANE(2), HN_FMA_LANE(3),               \
                  HN_FMA_LANE(4), HN_FMA_LANE(5), HN_FMA_LANE(6), HN_FMA_LANE(7),               \
                  HN_FMA_LANE(8), HN_FMA_LANE(9), HN_FMA_LANE(a), HN_FMA_LANE(b),               \
                  HN_FMA_LANE(c), HN_FMA_LANE(d), HN_FMA_LANE(e), HN_FMA_LANE(f));              \
    })
#endif
#ifdef hn_mul_add16
#define HN_MUL_ADD16(a, b, c) hn_mul_add16(a, b, c)
#else
#define HN_MUL_ADD16(a, b, c) HN_MUL_ADD((float16)(a), (float16)(b), (float16)(c))
#endif

/* hn_inv_length (common.h) on 16 lanes: the same operations, lane by lane. */
/* `finite`: a constant, non-zero where every lane's l2 is known to be finite (the fast rows
 * below): the test for l2 = +inf is left out, which changes no value there. */
#ifdef HN_NEWTON_RSQRT
#define hn_inv_length16(l2, scale, finite)                                                      \
    ({                                                                                          \
        float16 l2v_ = (l2), rv_ = HN_RSQRT_EST16(l2v_);                                        \
        float16 sv_ = HN_NEWTON_SCALE(l2v_, rv_, (scale), HN_MUL_ADD16);                        \
        (finite) ? sv_ : l2v_ < INFINITY ? sv_ : (float16)0.0f;                                 \
    })
#else
#define hn_inv_length16(l2, scale, finite) ((1.0f / HN_SQRT16((float16)(l2))) * (scale))
#endif

/* ---- height sources -------------------------------------------------------------------- */

/* 16 heights starting at p. For image sources, the same float operations as height.cl for one
 * channel with weights (1, 0, 0, 0): value * scale, plus zeros that change nothing, then the
 * inversion. */
#define HLOAD16_f32(p) LD_PACKED(hn_float16_p, p)
#define HLOAD16_u8(p)                                                                           \
    hn_height16(HN_CVT16(uint16, TO_UINT, LD_PACKED(hn_uchar16_p, p)), scale, invert)
#define HLOAD16_u16(p)                                                                          \
    hn_height16(HN_CVT16(uint16, TO_UINT, LD_PACKED(hn_ushort16_p, p)), scale, invert)

/* v * s, rounded once, for 16 integers 0 <= v < 2^23: with a fused multiply-add, as
 * (2^23 + v) * s - 2^23 * s, whose first factor is v's bits under the exponent of 2^23 (an
 * integer OR) and whose exact value is v * s: the same bits as converting v to float and
 * multiplying, with one float operation instead of two (the float unit is the bottleneck). */
#define HN_TWO23 8388608.0f
#ifdef HN_FMA_BUILTIN
/* m * s - 2^23 * s for m = 2^23 + v as a float (v's bits under 2^23's exponent) */
#define HN_SCALED16_MAGIC(m, s) hn_mul_add16(m, s, -HN_TWO23 * (s))
#define HN_SCALED16(u, s) HN_SCALED16_MAGIC(as_float16((u) | 0x4B000000u), s)
#else
#define HN_SCALED16(u, s) (HN_CVT16(float16, TO_FLOAT, u) * (s))
#endif

/* One height at p (edge kernels). */
#define HLOAD1_f32(p) (*(p))
#define HLOAD1_u8(p) hn_height1((float)*(p), scale, invert)
#define HLOAD1_u16(p) hn_height1((float)*(p), scale, invert)

/* The vector kernels sum s over their rows (NaN and infinity survive a sum; finite values can
 * overflow it, which only sends the host to confirm), then test the 16 lanes at once. */
#define CHECK16_INIT_f32 float16 sum_s = 0.0f;
#define CHECK16_ROW_f32(s) sum_s += (s);
#define CHECK16_DONE_f32                                                                        \
    {                                                                                           \
        int16 finite = sum_s < INFINITY;                                                        \
        ulong2 bytes = as_ulong2(HN_CVT16(uchar16, TO_UCHAR, finite));                          \
        if ((bytes.s0 & bytes.s1) != ~(ulong)0)                                                 \
            atomic_or(nonfinite, 1);                                                            \
    }
#define CHECK16_INIT_u8
#define CHECK16_ROW_u8(s)
#define CHECK16_DONE_u8
#define CHECK16_INIT_u16
#define CHECK16_ROW_u16(s)
#define CHECK16_DONE_u16
#define CHECK16_ROW_u8c3(s)
#define CHECK16_ROW_u8c4(s)
#define CHECK16_ROW_u16c3(s)
#define CHECK16_ROW_u16c4(s)
#define CHECK1_f32(s)                                                                           \
    if (!((s) < INFINITY))                                                                      \
        atomic_or(nonfinite, 1);
#define CHECK1_u8(s)
#define CHECK1_u16(s)

#define hn_height16(value, scale, invert)                                                       \
    ({                                                                                          \
        uint16 value_ = (value);                                                                \
        float16 h_ = HN_SCALED16(value_, (scale));                                              \
        (invert) ? 1.0f - h_ : h_;                                                              \
    })

inline float hn_height1(float value, float scale, int invert)
{
    float h = value * scale;
    return invert ? 1.0f - h : h;
}

/* Extra kernel arguments of each source. Float heights come with `nonfinite`, set to non-zero
 * when some pixel's nx^2 + ny^2 + 1 is not finite: then the input held NaN or infinity (which
 * the host confirms, since huge finite heights can overflow too). Checking here saves the host
 * a pass over the input. */
#define SRCARGS_f32 , __global int *nonfinite
#define SRCARGS_u8 , float scale, int invert
#define SRCARGS_u16 , float scale, int invert
#define SRCTYPE_f32 float
#define SRCTYPE_u8 uchar
#define SRCTYPE_u16 ushort

/* ---- gradients of 16 pixels: the formulas of normals.cl, tap by tap ---------------------- */

/* GRADV_<filter>(LD, rows..., GX, GY) sets GX, GY (declared by the caller) to the filter's sums
 * before the normaliser NORM_<filter> for one output row whose tap rows are `rows` (indices
 * into p0, p1, ...); LD(r, dx) is the 16 heights of tap row r shifted by dx columns. */
#define GRADV_3x3(LD, a, b, A, B, C, GX, GY)                                                    \
    {                                                                                           \
        float16 l0 = LD(A, -1), r0 = LD(A, 1), l1 = LD(B, -1), r1 = LD(B, 1);                   \
        float16 l2 = LD(C, -1), r2 = LD(C, 1);                                                  \
        VS3(LD, A, C, vm, v0, vp)                                                               \
        GX = a * (r0 - l0) + b * (r1 - l1) + a * (r2 - l2);                                     \
        GY = a * vm + b * v0 + a * vp;                                                          \
    }
#define GRADV_central(LD, A, B, C, GX, GY)                                                      \
    {                                                                                           \
        GX = LD(B, 1) - LD(B, -1);                                                              \
        GY = LD(C, 0) - LD(A, 0);                                                               \
    }
/* Sobel: a = 1, b = 2; 2 * d + e is exact in the product, so fused or not it rounds once. */
#define GRADV_sobel3(LD, A, B, C, GX, GY)                                                       \
    {                                                                                           \
        float16 l0 = LD(A, -1), r0 = LD(A, 1), l1 = LD(B, -1), r1 = LD(B, 1);                   \
        float16 l2 = LD(C, -1), r2 = LD(C, 1);                                                  \
        VS3(LD, A, C, vm, v0, vp)                                                               \
        GX = HN_MUL_ADD16(2.0f, r1 - l1, r0 - l0) + (r2 - l2);                                  \
        GY = HN_MUL_ADD16(2.0f, v0, vm) + vp;                                                   \
    }
#define GRADV_scharr3(LD, A, B, C, GX, GY) GRADV_3x3(LD, 3.0f, 10.0f, A, B, C, GX, GY)
#define GRADV_prewitt3(LD, A, B, C, GX, GY) GRADV_3x3(LD, 1.0f, 1.0f, A, B, C, GX, GY)

/* The vertical differences of one output row at the tap columns: VS3 declares VM, V0, VP =
 * row C - row A at columns x - 1, x, x + 1; VS5 declares W_m2 .. W_p2, the 5x5 derivative
 * along y at columns x - 2 .. x + 2. Each lane is the same arithmetic either way; with loaders
 * whose windows stay inside their rows (LD_DIRECT, LD_TILE) only the outer two are computed
 * and the others are lane shifts of them (hn_between: a shuffle instead of float work). */
#define VS3(LD, ...) VS3_(VSMODE_##LD, LD, __VA_ARGS__)
#define VS3_(M, ...) VS3__(M, __VA_ARGS__)
#define VS3__(M, ...) VS3_##M(__VA_ARGS__)
#define VS3_EACH(LD, A, C, VM, V0, VP)                                                          \
    float16 VM = LD(C, -1) - LD(A, -1), V0 = LD(C, 0) - LD(A, 0), VP = LD(C, 1) - LD(A, 1);
#define VS3_SHARED(LD, A, C, VM, V0, VP)                                                        \
    float16 VM = LD(C, -1) - LD(A, -1), VP = LD(C, 1) - LD(A, 1);                               \
    float16 V0 = hn_between(VM, VP, 1, 0);
#define VS5(LD, ...) VS5_(VSMODE_##LD, LD, __VA_ARGS__)
#define VS5_(M, ...) VS5__(M, __VA_ARGS__)
#define VS5__(M, ...) VS5_##M(__VA_ARGS__)
#define VS5_EACH(LD, A, B, D, E)                                                                \
    float16 W_m2 = D5YV(LD, A, B, D, E, -2), W_m1 = D5YV(LD, A, B, D, E, -1);                   \
    float16 W_0 = D5YV(LD, A, B, D, E, 0), W_p1 = D5YV(LD, A, B, D, E, 1);                      \
    float16 W_p2 = D5YV(LD, A, B, D, E, 2);
#define VS5_SHARED(LD, A, B, D, E)                                                              \
    float16 W_m2 = D5YV(LD, A, B, D, E, -2), W_p2 = D5YV(LD, A, B, D, E, 2);                    \
    float16 W_m1 = hn_between(W_m2, W_p2, 2, -1), W_0 = hn_between(W_m2, W_p2, 2, 0);           \
    float16 W_p1 = hn_between(W_m2, W_p2, 2, 1);
#define VSMODE_LD_EDGE EACH
/* AVX2: a float16 is two ymm registers, and the lane shifts of hn_between cross them (5-7
 * shuffles); loading the middle taps costs two loads and two subtractions. */
#if defined(HN_AVX2)
#define VSMODE_LD_DIRECT EACH
#else
#define VSMODE_LD_DIRECT SHARED
#endif
#if defined(HN_AVX2)
#define VSMODE_LD_TILE EACH /* the same reason */
#else
#define VSMODE_LD_TILE SHARED
#endif

/* 5x5: smoothing (s0, s1, s2, s1, s0) across, derivative (-d2, -d1, 0, d1, d2) along. The
 * weights s0, s1, d1, d2 are 1, 2 or 4, so their products are exact and the multiply-adds
 * round as the separate operations of normals.cl do. */
#define D5XV(LD, r) HN_MUL_ADD16(d1, LD(r, 1) - LD(r, -1), d2 * (LD(r, 2) - LD(r, -2)))
#define D5YV(LD, A, B, D, E, c) HN_MUL_ADD16(d1, LD(D, c) - LD(B, c), d2 * (LD(E, c) - LD(A, c)))
#define GRADV_5x5(LD, S0, S1, S2, D1, D2, A, B, C, D, E, GX, GY)                                \
    {                                                                                           \
        const float s0 = S0, s1 = S1, s2 = S2, d1 = D1, d2 = D2;                                \
        VS5(LD, A, B, D, E)                                                                     \
        GX = HN_MUL_ADD16(s1, D5XV(LD, B) + D5XV(LD, D), s0 * (D5XV(LD, A) + D5XV(LD, E)))      \
             + s2 * D5XV(LD, C);                                                                \
        GY = HN_MUL_ADD16(s1, W_m1 + W_p1, s0 * (W_m2 + W_p2)) + s2 * W_0;                      \
    }
#define GRADV_sobel5(LD, A, B, C, D, E, GX, GY)                                                 \
    GRADV_5x5(LD, 1.0f, 4.0f, 6.0f, 2.0f, 1.0f, A, B, C, D, E, GX, GY)
#define GRADV_prewitt5(LD, A, B, C, D, E, GX, GY)                                               \
    GRADV_5x5(LD, 1.0f, 1.0f, 1.0f, 1.0f, 2.0f, A, B, C, D, E, GX, GY)

/* The ITEM_ROWS output rows of a work-item: tap rows 0..9 (radius 1) or 0..11 (radius 2). */
#if !defined(ITEM_ROWS)
#error "ITEM_ROWS: defined by the host (heightnorm/cl/constants.py)"
#endif
#if ITEM_ROWS != 8
#error "ITEM_ROWS: GRADROWS_R1/R2 below are written out for 8 rows"
#endif
#define GRADROWS_R1(FILT, LD)                                                                   \
    GRADV_##FILT(LD, 0, 1, 2, gx0, gy0) GRADV_##FILT(LD, 1, 2, 3, gx1, gy1)                     \
    GRADV_##FILT(LD, 2, 3, 4, gx2, gy2) GRADV_##FILT(LD, 3, 4, 5, gx3, gy3)                     \
    GRADV_##FILT(LD, 4, 5, 6, gx4, gy4) GRADV_##FILT(LD, 5, 6, 7, gx5, gy5)                     \
    GRADV_##FILT(LD, 6, 7, 8, gx6, gy6) GRADV_##FILT(LD, 7, 8, 9, gx7, gy7)
#define GRADROWS_R2(FILT, LD)                                                                   \
    GRADV_##FILT(LD, 0, 1, 2, 3, 4, gx0, gy0) GRADV_##FILT(LD, 1, 2, 3, 4, 5, gx1, gy1)         \
    GRADV_##FILT(LD, 2, 3, 4, 5, 6, gx2, gy2) GRADV_##FILT(LD, 3, 4, 5, 6, 7, gx3, gy3)         \
    GRADV_##FILT(LD, 4, 5, 6, 7, 8, gx4, gy4) GRADV_##FILT(LD, 5, 6, 7, 8, 9, gx5, gy5)         \
    GRADV_##FILT(LD, 6, 7, 8, 9, 10, gx6, gy6) GRADV_##FILT(LD, 7, 8, 9, 10, 11, gx7, gy7)
#define GRAD_DECLS                                                                              \
    float16 gx0, gy0, gx1, gy1, gx2, gy2, gx3, gy3, gx4, gy4, gx5, gy5, gx6, gy6, gx7, gy7;
/* The outputs of the ITEM_ROWS rows. Work-items whose rows are all in the image and whose chunk
 * stores all 16 pixels (nearly all) take a copy with no per-row test, which LLVM schedules as one
 * block (2-5% faster than testing each row); the others test each row and store only new
 * pixels. */
#define ROW_OUTS(FILT, OUT, T, SRC)                                                             \
    if (HN_MCA_INTERIOR || (y0 + ITEM_ROWS <= height && skip == 0)) {                           \
        ROW_OUTS_(FILT, OUT, T, SRC, 1)                                                         \
    } else {                                                                                    \
        ROW_OUTS_(FILT, OUT, T, SRC, 0)                                                         \
    }
#define ROW_OUTS_(FILT, OUT, T, SRC, FULL)                                                      \
    ROW_OUT(FILT, OUT, T, SRC, 0, FULL) ROW_OUT(FILT, OUT, T, SRC, 1, FULL)                     \
    ROW_OUT(FILT, OUT, T, SRC, 2, FULL) ROW_OUT(FILT, OUT, T, SRC, 3, FULL)                     \
    ROW_OUT(FILT, OUT, T, SRC, 4, FULL) ROW_OUT(FILT, OUT, T, SRC, 5, FULL)                     \
    ROW_OUT(FILT, OUT, T, SRC, 6, FULL) ROW_OUT(FILT, OUT, T, SRC, 7, FULL)

#define NORM_central 0.5f
#define NORM_sobel3 (1.0f / 8.0f)
#define NORM_scharr3 (1.0f / 32.0f)
#define NORM_prewitt3 (1.0f / 6.0f)
#define NORM_sobel5 (1.0f / 128.0f)
#define NORM_prewitt5 (1.0f / 50.0f)

/* Loaders: straight from the tap rows p0.. when every column x - rad .. x + 15 + rad is in the
 * image; for the first and last chunks of a row, the 16 columns x .. x + 15 (always inside)
 * with the columns beyond them (mapped by the edge rule once per work-item: cl1 = x - 1,
 * cl2 = x - 2, cr1 = x + 16, cr2 = x + 17) shifted in. */
#define LD_DIRECT(r, dx) HWINDOW(p##r, dx)

/* HWINDOW(p, dx): the 16 heights of row p at columns x + dx ... Float heights are loaded as
 * they are; image sources convert two vectors per row, at x - rad and x + rad, and take the
 * shifts in between from them: fewer conversions than one per shift. */
#define HWINDOW_LOADS(p, dx) HLOAD16((p) + xs + (dx))
#define HWINDOW_SHARED(p, dx) hn_between(HLOAD16((p) + xs - rad), HLOAD16((p) + xs + rad), rad, dx)

/* An empty asm statement that takes v in a vector register and gives it back: the compiler
 * must treat the result as an unknown value. Without it, LLVM 14's x86 back end pushes the
 * lane shifts of hn_between() into the arithmetic that computed its inputs and rebuilds some
 * lanes with scalar operations, extracts and inserts (for sobel5: ~60 more instructions per
 * work-item and 15% of its time). Radius 1 compiles well as it is and is ~6% slower with the
 * barrier. Only where a float16 fits one register (AVX-512). */
#if defined(HN_AVX512)
#define HN_OPAQUE(v) __asm__("" : "+v"(v))
#else
#define HN_OPAQUE(v) ((void)0)
#endif
/* The same barrier for the float outputs' interleave (INTERLEAVE3F): with AVX2 on each 8-lane
 * half (a float16 is two ymm registers), else LLVM folds the interleaving shuffles into the
 * multiply-adds of the packed-float output and rebuilds lanes with scalar fmas, inserts and
 * extracts (48 scalar vfmadd213ss per work-item; llvm-mca 337 -> 155 cycles per 16 px and
 * row on Zen 1, benchmarks/RESULTS.md round 8). */
#if defined(HN_AVX512)
#define HN_OPAQUE_OUT(v) HN_OPAQUE(v)
#elif defined(HN_AVX2)
#define HN_OPAQUE_OUT(v)                                                                        \
    {                                                                                           \
        float8 lo_ = (v).lo, hi_ = (v).hi;                                                      \
        __asm__("" : "+x"(lo_));                                                                \
        __asm__("" : "+x"(hi_));                                                                \
        (v) = (float16)(lo_, hi_);                                                              \
    }
#else
#define HN_OPAQUE_OUT(v) ((void)0)
#endif

/* Columns x + dx .. x + dx + 15 out of a = columns x - rad .., b = columns x + rad .. */
#define hn_between(a, b, rad, dx)                                                               \
    ({                                                                                          \
        float16 a_ = (a), b_ = (b);                                                             \
        const int rad_ = (rad), k_ = (dx) + (rad);                                              \
        if (rad_ == 2 && k_ > 0 && k_ < 4) { /* a shift of both (constant) */                   \
            HN_OPAQUE(a_);                                                                      \
            HN_OPAQUE(b_);                                                                      \
        }                                                                                       \
        k_ == 0 ? a_                                                                            \
        : k_ == 2 * rad_ ? b_                                                                   \
        : k_ == 1 && rad_ == 1                                                                  \
            ? (float16)(a_.s1, a_.s2, a_.s3, a_.s4, a_.s5, a_.s6, a_.s7, a_.s8, a_.s9, a_.sa,   \
                        a_.sb, a_.sc, a_.sd, a_.se, a_.sf, b_.se)                               \
        : k_ == 1 ? (float16)(a_.s1, a_.s2, a_.s3, a_.s4, a_.s5, a_.s6, a_.s7, a_.s8, a_.s9,    \
                              a_.sa, a_.sb, a_.sc, a_.sd, a_.se, a_.sf, b_.sc)                  \
        : k_ == 2 ? (float16)(a_.s2, a_.s3, a_.s4, a_.s5, a_.s6, a_.s7, a_.s8, a_.s9, a_.sa,    \
                              a_.sb, a_.sc, a_.sd, a_.se, a_.sf, b_.sc, b_.sd)                  \
                  : (float16)(a_.s3, a_.s4, a_.s5, a_.s6, a_.s7, a_.s8, a_.s9, a_.sa, a_.sb,    \
                              a_.sc, a_.sd, a_.se, a_.sf, b_.sc, b_.sd, b_.se);                 \
    })
#define LD_EDGE(r, dx)                                                                          \
    hn_window(HLOAD16(p##r + x), HLOAD1(p##r + cl2), HLOAD1(p##r + cl1), HLOAD1(p##r + cr1),    \
              HLOAD1(p##r + cr2), dx)

/* Columns dx .. dx + 15 of the window l2 l1 | c.s0 .. c.sf | r1 r2 (dx a constant). */
#define hn_window(c, l2, l1, r1, r2, dx)                                                        \
    ({                                                                                          \
        float16 c_ = (c);                                                                       \
        float l2_ = (l2), l1_ = (l1), r1_ = (r1), r2_ = (r2);                                   \
        const int dx_ = (dx);                                                                   \
        dx_ == 0 ? c_                                                                           \
        : dx_ == -1 ? (float16)(l1_, c_.s0, c_.s1, c_.s2, c_.s3, c_.s4, c_.s5, c_.s6, c_.s7,    \
                                c_.s8, c_.s9, c_.sa, c_.sb, c_.sc, c_.sd, c_.se)                \
        : dx_ == 1 ? (float16)(c_.s1, c_.s2, c_.s3, c_.s4, c_.s5, c_.s6, c_.s7, c_.s8, c_.s9,   \
                               c_.sa, c_.sb, c_.sc, c_.sd, c_.se, c_.sf, r1_)                   \
        : dx_ == -2 ? (float16)(l2_, l1_, c_.s0, c_.s1, c_.s2, c_.s3, c_.s4, c_.s5, c_.s6,      \
                                c_.s7, c_.s8, c_.s9, c_.sa, c_.sb, c_.sc, c_.sd)                \
                    : (float16)(c_.s2, c_.s3, c_.s4, c_.s5, c_.s6, c_.s7, c_.s8, c_.s9, c_.sa,  \
                                c_.sb, c_.sc, c_.sd, c_.se, c_.sf, r1_, r2_);                   \
    })

inline int hn_column(int i, int width, int edge)
{
    return i >= 0 && i < width ? i : edge_index(i, width, edge);
}

/* FOLD_<filter>_<output>: 1 where the host folds the filter's normaliser into kx, ky (it is a
 * power of two, so kx * (g * norm) == (kx * norm) * g exactly; the host checks that kx * norm
 * does not underflow). Not for `normals`, whose output would show the difference when g * norm
 * underflows; packed values cannot (such slopes pack like zero). */
#if !defined(FOLD_central) || !defined(FOLD_sobel3) || !defined(FOLD_scharr3) || \
    !defined(FOLD_prewitt3) || !defined(FOLD_sobel5) || !defined(FOLD_prewitt5)
#error "FOLD_*: defined by the host (heightnorm/cl/constants.py)"
#endif
#define PACKED_normals 0
#define PACKED_u8 1
#define PACKED_u16 1
#define PACKED_f32 1
#define FOLDED(FILT, OUT) (FOLD_##FILT && PACKED_##OUT)

/* RADIUS_<filter>: the filter's half-width in pixels (heightnorm.cl.constants.FILTERS). */
#if !defined(RADIUS_central) || !defined(RADIUS_sobel3) || !defined(RADIUS_scharr3) || \
    !defined(RADIUS_prewitt3) || !defined(RADIUS_sobel5) || !defined(RADIUS_prewitt5)
#error "RADIUS_*: defined by the host (heightnorm/cl/constants.py)"
#endif

/* ---- stores of 16 pixels: out[3 * i + c] for lanes skip..15 ----------------------------- */

/* The values of lanes skip..15 out of the 48 interleaved values e (a shifted last chunk). */
#define STORE_NEW(q, e, skip)                                                                   \
    for (int i = 3 * (skip); i < 48; i++)                                                       \
        (q)[i] = (e)[i];

/* 8 bits: the three components converted through int like the per-pixel kernels' (uchar)
 * casts, so that even NaN (from heights so large that their differences overflow) packs to the
 * same bytes, then the low byte of each lane interleaved to 48 bytes r g b r g b ...
 * Each pixel's bytes go into one uint, r | g << 8 | b << 16 (components are 0..255, or
 * 0x80000000 for NaN, whose set bit lands in the unused top byte or is shifted out). With clang's
 * vector extensions the 16 uints are then compacted to 48 bytes by one one-source byte shuffle
 * (vpermb with AVX-512 VBMI): two shifts, one three-way OR and one shuffle, 1-8% faster here
 * (benchmarks/RESULTS.md, round 5) than two two-source shuffles (vpermt2b, two cycles each on
 * the shuffle port). Otherwise each output uint takes the rest of one pixel and the start of
 * the next (the mask keeps a NaN lane's high bits out of its neighbour). */
#if defined(__clang__)
typedef uchar hn_uchar64 __attribute__((ext_vector_type(64)));
#define HN_B3(i) 4 * (i), 4 * (i) + 1, 4 * (i) + 2
#endif
#if defined(__clang__)
#define hn_interleave_bytes(x, y, z)                                                            \
    ({                                                                                          \
        uint16 w_ = as_uint16((int16)(x)) | (as_uint16((int16)(y)) << 8)                        \
                  | (as_uint16((int16)(z)) << 16);                                              \
        hn_uchar64 b_ = __builtin_astype(w_, hn_uchar64);                                       \
        __builtin_astype(__builtin_shufflevector(b_, b_, HN_B3(0), HN_B3(1), HN_B3(2), HN_B3(3), \
                                                 HN_B3(4), HN_B3(5), HN_B3(6), HN_B3(7),        \
                                                 HN_B3(8), HN_B3(9), HN_B3(10), HN_B3(11),      \
                                                 HN_B3(12), HN_B3(13), HN_B3(14), HN_B3(15), 0, \
                                                 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0),  \
                         uint16);                                                               \
    })
#else
inline uint16 hn_interleave_bytes(int16 x, int16 y, int16 z)
{
    uint16 w = (as_uint16(x) & 255u) | (as_uint16(y) << 8) | (as_uint16(z) << 16);
    return (w.s01245689acde0000
            >> (uint16)(0u, 8u, 16u, 0u, 8u, 16u, 0u, 8u, 16u, 0u, 8u, 16u, 0u, 0u, 0u, 0u))
         | (w.s1235679abdef0000
            << (uint16)(24u, 16u, 8u, 24u, 16u, 8u, 24u, 16u, 8u, 24u, 16u, 8u, 0u, 0u, 0u, 0u));
}
#endif
/* AVX2: saturating packs (vpackssdw, vpackuswb) narrow the three components to bytes, in-lane
 * byte shuffles interleave each 128-bit lane's 4 pixels into 12 bytes, and dword shuffles
 * gather the four lanes' 12 bytes into 48 (LLVM made ~25 instructions of hn_interleave_bytes'
 * 64-byte shuffle here; these are ~15). The same bytes: components are 0..255, and a NaN's
 * 0x80000000 saturates to 0, as its low byte 0 packs there. */
#if defined(HN_AVX2) && defined(__clang__)
typedef int hn_v8si __attribute__((vector_size(32)));
typedef short hn_v16hi __attribute__((vector_size(32)));
typedef char hn_v32qi __attribute__((vector_size(32)));
#define HN_PACKS32(a, b) __builtin_ia32_packssdw256((hn_v8si)(a), (hn_v8si)(b))
#define HN_PACKU16(a, b) __builtin_ia32_packuswb256((hn_v16hi)(a), (hn_v16hi)(b))
/* The lane at byte o: its bytes x0-3 (o + 0-3), y0-3 (o + 4-7) and z0-3 (o + z) as
 * x0 y0 z0 x1 ..., then 4 unused. */
#define HN_RGB12(o, z)                                                                          \
    (o), (o) + 4, (o) + (z), (o) + 1, (o) + 5, (o) + (z) + 1, (o) + 2, (o) + 6, (o) + (z) + 2,  \
        (o) + 3, (o) + 7, (o) + (z) + 3, (o), (o), (o), (o)
#define STOREV_u8(q, nx, ny, nz, l2, skip, finite)                                              \
    {                                                                                           \
        float16 s_ = hn_inv_length16(l2, 127.5f, finite);                                       \
        int16 xi_ = HN_CVT16(int16, TO_INT, HN_MUL_ADD16(nx, s_, 128.0f));                      \
        int16 yi_ = HN_CVT16(int16, TO_INT, HN_MUL_ADD16(ny, s_, 128.0f));                      \
        int16 zi_ = HN_CVT16(int16, TO_INT, HN_MUL_ADD16(nz, s_, 128.0f));                      \
        /* lanes of xy0: x0-3 y0-3 | x4-7 y4-7 (words); z: z0-3 z8-11 | z4-7 z12-15 */          \
        hn_v16hi xy0_ = HN_PACKS32(xi_.lo, yi_.lo), xy1_ = HN_PACKS32(xi_.hi, yi_.hi);          \
        hn_v16hi z_ = HN_PACKS32(zi_.lo, zi_.hi);                                               \
        /* bytes of b0: x0-3 y0-3 z0-3 z8-11 | x4-7 y4-7 z4-7 z12-15; b1 the same for 8-15 */   \
        hn_v32qi b0_ = HN_PACKU16(xy0_, z_), b1_ = HN_PACKU16(xy1_, z_);                        \
        hn_v32qi c0_ = __builtin_shufflevector(b0_, b0_, HN_RGB12(0, 8), HN_RGB12(16, 8));      \
        hn_v8si d0_ = (hn_v8si)c0_, d1_ = (hn_v8si)__builtin_shufflevector(                     \
                                            b1_, b1_, HN_RGB12(0, 12), HN_RGB12(16, 12));       \
        uint8 lo_ = __builtin_astype(__builtin_shufflevector(d0_, d1_, 0, 1, 2, 4, 5, 6, 8, 9), \
                                     uint8);                                                    \
        uint4 hi_ = __builtin_astype(__builtin_shufflevector(d1_, d1_, 2, 4, 5, 6), uint4);     \
        if (skip == 0) {                                                                        \
            ST_PACKED(hn_uint8_p, q, lo_);                                                      \
            ST_PACKED(hn_uint4_p, (q) + 32, hi_);                                               \
        } else {                                                                                \
            union { struct { uint8 lo; uint4 hi; } v; uchar b[48]; } tail;                      \
            tail.v.lo = lo_;                                                                    \
            tail.v.hi = hi_;                                                                    \
            STORE_NEW(q, tail.b, skip)                                                          \
        }                                                                                       \
    }
#else
#define STOREV_u8(q, nx, ny, nz, l2, skip, finite)                                              \
    {                                                                                           \
        float16 s_ = hn_inv_length16(l2, 127.5f, finite);                                       \
        uint16 packed = hn_interleave_bytes(                                                    \
            HN_CVT16(int16, TO_INT, HN_MUL_ADD16(nx, s_, 128.0f)),                              \
            HN_CVT16(int16, TO_INT, HN_MUL_ADD16(ny, s_, 128.0f)),                              \
            HN_CVT16(int16, TO_INT, HN_MUL_ADD16(nz, s_, 128.0f)));                             \
        if (skip == 0) {                                                                        \
            ST_PACKED(hn_uint8_p, q, packed.lo);                                                \
            ST_PACKED(hn_uint4_p, (q) + 32, packed.s89ab);                                      \
        } else {                                                                                \
            union { uint16 v; uchar b[64]; } tail; /* little-endian devices only */             \
            tail.v = packed;                                                                    \
            STORE_NEW(q, tail.b, skip)                                                          \
        }                                                                                       \
    }

#endif

/* 16 bits and floats: three interleaved vectors of 16 values. */
#define INTERLEAVE3(T, X, Y, Z)                                                                 \
    T o0 = (T)(X.s0, Y.s0, Z.s0, X.s1, Y.s1, Z.s1, X.s2, Y.s2, Z.s2, X.s3, Y.s3, Z.s3, X.s4,    \
               Y.s4, Z.s4, X.s5);                                                               \
    T o1 = (T)(Y.s5, Z.s5, X.s6, Y.s6, Z.s6, X.s7, Y.s7, Z.s7, X.s8, Y.s8, Z.s8, X.s9, Y.s9,    \
               Z.s9, X.sa, Y.sa);                                                               \
    T o2 = (T)(Z.sa, X.sb, Y.sb, Z.sb, X.sc, Y.sc, Z.sc, X.sd, Y.sd, Z.sd, X.se, Y.se, Z.se,    \
               X.sf, Y.sf, Z.sf);

#define STORE3(PT, VT, ET, q, skip)                                                                \
    if (skip == 0) {                                                                            \
        ST_PACKED(PT, q, o0);                                                                   \
        ST_PACKED(PT, (q) + 16, o1);                                                            \
        ST_PACKED(PT, (q) + 32, o2);                                                            \
    } else {                                                                                    \
        union { VT v[3]; ET e[48]; } tail;                                                      \
        tail.v[0] = o0;                                                                         \
        tail.v[1] = o1;                                                                         \
        tail.v[2] = o2;                                                                         \
        STORE_NEW(q, tail.e, skip)                                                              \
    }

/* PACK_UNORM_SCALED and PACK_FLOAT_SCALED of common.h, 16 lanes; the offsets are
 * half_max + 0.5 (128, 32768) and 0.5.
 * With clang's vector extensions the three vectors are interleaved by two-source shuffles, as
 * the 8-bit case: 16 bits through int like its (ushort) casts, each pixel's x and y words in
 * one uint (x & 0xffff | y << 16, so a NaN lane's 0x80000000 stays out of y) and two word
 * shuffles with the z words; floats two float shuffles per output vector. The element-wise
 * vector literals of INTERLEAVE3 compiled to ~75 shuffles per 16 pixels and made these outputs
 * ~4x slower than 8 bits (benchmarks/RESULTS.md, round 5). */
#if defined(__clang__)
typedef ushort hn_ushort32 __attribute__((ext_vector_type(32)));
typedef struct __attribute__((packed)) { hn_ushort32 v; } hn_ushort32_p;
/* Output word j of x0 y0 z0 x1 ...: x_i and y_i are words 2i and 2i + 1 of the first table,
 * z_i word 2i of the second (index 32 + 2i). */
#define HN_W3_LO 0, 1, 32, 2, 3, 34, 4, 5, 36, 6, 7, 38, 8, 9, 40, 10, 11, 42, 12, 13, 44, 14, 15, \
    46, 16, 17, 48, 18, 19, 50, 20, 21
#define HN_W3_HI 52, 22, 23, 54, 24, 25, 56, 26, 27, 58, 28, 29, 60, 30, 31, 62
/* The 16-bit store of the three components' packed floats FX, FY, FZ. */
#define HN_STORE_U16(q, FX, FY, FZ, skip)                                                       \
    {                                                                                           \
        float16 fx_ = (FX), fy_ = (FY), fz_ = (FZ);                                             \
        int16 xi = HN_CVT16(int16, TO_INT, fx_), yi = HN_CVT16(int16, TO_INT, fy_);             \
        int16 zi = HN_CVT16(int16, TO_INT, fz_);                                                \
        hn_ushort32 xy_ = __builtin_astype((as_uint16(xi) & 0xffffu) | (as_uint16(yi) << 16),   \
                                           hn_ushort32);                                        \
        hn_ushort32 z_ = __builtin_astype(zi, hn_ushort32);                                     \
        union { struct { hn_ushort32 lo; ushort16 hi; } v; ushort e[48]; } o_;                  \
        o_.v.lo = __builtin_shufflevector(xy_, z_, HN_W3_LO);                                   \
        o_.v.hi = __builtin_shufflevector(xy_, z_, HN_W3_HI);                                   \
        if (skip == 0) {                                                                        \
            ST_PACKED(hn_ushort32_p, q, o_.v.lo);                                               \
            ST_PACKED(hn_ushort16_p, (q) + 32, o_.v.hi);                                        \
        } else {                                                                                \
            STORE_NEW(q, o_.e, skip)                                                            \
        }                                                                                       \
    }
/* Output vector m of x0 y0 z0 x1 ...: its x and y elements from (X, Y), then its z elements
 * from Z (index 16 + i); 0 marks a place the second shuffle fills. */
#define HN_F3_XY0 0, 16, 0, 1, 17, 0, 2, 18, 0, 3, 19, 0, 4, 20, 0, 5
#define HN_F3_Z0 0, 1, 16, 3, 4, 17, 6, 7, 18, 9, 10, 19, 12, 13, 20, 15
#define HN_F3_XY1 21, 0, 6, 22, 0, 7, 23, 0, 8, 24, 0, 9, 25, 0, 10, 26
#define HN_F3_Z1 0, 21, 2, 3, 22, 5, 6, 23, 8, 9, 24, 11, 12, 25, 14, 15
#define HN_F3_XY2 0, 11, 27, 0, 12, 28, 0, 13, 29, 0, 14, 30, 0, 15, 31, 0
#define HN_F3_Z2 26, 1, 2, 27, 4, 5, 28, 7, 8, 29, 10, 11, 30, 13, 14, 31
#define INTERLEAVE3F(X, Y, Z)                                                                   \
    HN_OPAQUE_OUT(X); /* else LLVM moves the shuffles into the multiply-adds, splits those */   \
    HN_OPAQUE_OUT(Y);                                                                           \
    HN_OPAQUE_OUT(Z);                                                                           \
    float16 o0 = __builtin_shufflevector(__builtin_shufflevector(X, Y, HN_F3_XY0), Z, HN_F3_Z0); \
    float16 o1 = __builtin_shufflevector(__builtin_shufflevector(X, Y, HN_F3_XY1), Z, HN_F3_Z1); \
    float16 o2 = __builtin_shufflevector(__builtin_shufflevector(X, Y, HN_F3_XY2), Z, HN_F3_Z2);
#else
#define HN_STORE_U16(q, FX, FY, FZ, skip)                                                       \
    {                                                                                           \
        float16 fx_ = (FX), fy_ = (FY), fz_ = (FZ);                                             \
        ushort16 X = HN_CVT16(ushort16, TO_USHORT, fx_);                                        \
        ushort16 Y = HN_CVT16(ushort16, TO_USHORT, fy_);                                        \
        ushort16 Z = HN_CVT16(ushort16, TO_USHORT, fz_);                                        \
        INTERLEAVE3(ushort16, X, Y, Z)                                                          \
        STORE3(hn_ushort16_p, ushort16, ushort, q, skip)                                        \
    }
#define INTERLEAVE3F(X, Y, Z) INTERLEAVE3(float16, X, Y, Z)
#endif
#define STOREV_u16(q, nx, ny, nz, l2, skip, finite)                                             \
    {                                                                                           \
        float16 s_ = hn_inv_length16(l2, 32767.5f, finite);                                     \
        HN_STORE_U16(q, HN_MUL_ADD16(nx, s_, 32768.0f), HN_MUL_ADD16(ny, s_, 32768.0f),         \
                     HN_MUL_ADD16(nz, s_, 32768.0f), skip)                                      \
    }
#define STOREV_f32(q, nx, ny, nz, l2, skip, finite)                                             \
    {                                                                                           \
        float16 s_ = hn_inv_length16(l2, 0.5f, finite);                                         \
        float16 X = HN_MUL_ADD16(nx, s_, 0.5f), Y = HN_MUL_ADD16(ny, s_, 0.5f);                 \
        float16 Z = HN_MUL_ADD16(nz, s_, 0.5f);                                                 \
        INTERLEAVE3F(X, Y, Z)                                                                   \
        STORE3(hn_float16_p, float16, float, q, skip)                                           \
    }
#define STOREV_normals(q, nx, ny, nz, l2, skip, finite)                                         \
    {                                                                                           \
        float16 inv_ = hn_inv_length16(l2, 1.0f, finite);                                       \
        float16 X = (nx) * inv_, Y = (ny) * inv_, Z = (nz) * inv_;                              \
        INTERLEAVE3F(X, Y, Z)                                                                   \
        STORE3(hn_float16_p, float16, float, q, skip)                                           \
    }

/* ---- tap rows ---------------------------------------------------------------------------- */

/* Tap rows of the vector kernels: rows y0 - rad .. y0 + ITEM_ROWS - 1 + rad as p0, p1, ...
 * Inside the image they are row0 (row y0) plus a multiple of the width, which compiles to a few
 * adds instead of a multiply per row. */
#define TAPROWV(k)                                                                              \
    (inside ? row0 + (ptrdiff_t)(k) * width                                                     \
            : src + (size_t)edge_index(y0 + (k), height, edge) * width)
#define TAPROWSV_R1                                                                             \
    __global const SRC_T *restrict p0 = TAPROWV(-1), *restrict p1 = TAPROWV(0),                 \
                         *restrict p2 = TAPROWV(1), *restrict p3 = TAPROWV(2),                  \
                         *restrict p4 = TAPROWV(3), *restrict p5 = TAPROWV(4),                  \
                         *restrict p6 = TAPROWV(5), *restrict p7 = TAPROWV(6),                  \
                         *restrict p8 = TAPROWV(7), *restrict p9 = TAPROWV(8);
#define TAPROWSV_R2                                                                             \
    __global const SRC_T *restrict p0 = TAPROWV(-2), *restrict p1 = TAPROWV(-1),                \
                         *restrict p2 = TAPROWV(0), *restrict p3 = TAPROWV(1),                  \
                         *restrict p4 = TAPROWV(2), *restrict p5 = TAPROWV(3),                  \
                         *restrict p6 = TAPROWV(4), *restrict p7 = TAPROWV(5),                  \
                         *restrict p8 = TAPROWV(6), *restrict p9 = TAPROWV(7),                  \
                         *restrict p10 = TAPROWV(8), *restrict p11 = TAPROWV(9);

/* Row y + k, mapped by the edge rule only near the top and bottom (edge kernels). */
#define TAPROW(k) (src + (size_t)(inside ? y + (k) : edge_index(y + (k), height, edge)) * width)
#define TAPROWS_1                                                                               \
    __global const SRC_T *p0 = TAPROW(-1), *p1 = TAPROW(0), *p2 = TAPROW(1);
#define TAPROWS_2                                                                               \
    __global const SRC_T *p0 = TAPROW(-2), *p1 = TAPROW(-1), *p2 = TAPROW(0),                   \
                         *p3 = TAPROW(1), *p4 = TAPROW(2);

/* ---- x16 kernels --------------------------------------------------------------------------- */

/* HN_MCA_INTERIOR=1 (benchmarks/isa_counts.py only, never at run time): compile a work-item as
 * if it lay wholly inside the image, so that its code is the straight-line common case whose
 * instructions per 16 pixels llvm-mca can count for CPUs this machine is not. */
#ifndef HN_MCA_INTERIOR
#define HN_MCA_INTERIOR 0
#endif

#define X16_KERNEL(FILT, OUT, T, SRC) X16_KERNEL_(FILT, OUT, T, SRC)
#define X16_KERNEL_(FILT, OUT, T, SRC)                                                          \
    __kernel void normals_##FILT##_##OUT##_##SRC##_x16(                                         \
        __global const SRCTYPE_##SRC *restrict src, __global T *restrict out, int width,        \
        int height, float kx, float ky, int edge SRCARGS_##SRC)                                 \
    {                                                                                           \
        const int rad = RADIUS_##FILT;                                                          \
        const float norm = NORM_##FILT;                                                         \
        int y0 = ITEM_ROWS * (int)get_global_id(1);                                             \
        int x = 16 * (int)get_global_id(0);                                                     \
        if (x < width && y0 < height) { /* the global size may be rounded up */                 \
            int skip = x + 16 - width;                                                          \
            skip = skip > 0 ? skip : 0;                                                         \
            x -= skip;                                                                          \
            int inside = HN_MCA_INTERIOR || (y0 >= rad && y0 + ITEM_ROWS - 1 + rad < height);   \
            __global const SRC_T *row0 = src + (size_t)y0 * width;                              \
            TAPROWSV_##FILT                                                                     \
            PREFETCH_INPUT_##SRC                                                                \
            int careful = 1;                                                                    \
            if (HN_FAST_ROWS && (HN_MCA_INTERIOR || (x >= rad && x + 16 + rad <= width          \
                                                     && y0 + ITEM_ROWS <= height && skip == 0))) { \
                FAST_ROWS(FILT, OUT, T, SRC, LD_DIRECT, x)                                      \
            }                                                                                   \
            if (!(HN_FAST_ROWS && HN_MCA_INTERIOR) && careful) {                                \
                int xs = x;                                                                     \
                GRAD_DECLS                                                                      \
                if (HN_MCA_INTERIOR || (x >= rad && x + 16 + rad <= width)) {                   \
                    GRADROWS_##FILT(LD_DIRECT)                                                  \
                } else {                                                                        \
                    int cl1 = hn_column(x - 1, width, edge);                                    \
                    int cr1 = hn_column(x + 16, width, edge);                                   \
                    int cl2 = rad > 1 ? hn_column(x - 2, width, edge) : cl1;                    \
                    int cr2 = rad > 1 ? hn_column(x + 17, width, edge) : cr1;                   \
                    GRADROWS_##FILT(LD_EDGE)                                                    \
                }                                                                               \
                CHECK16_INIT_##SRC                                                              \
                __global T *qrow0 = out + 3 * ((size_t)y0 * width + x);                         \
                ROW_OUTS(FILT, OUT, T, SRC)                                                     \
                CHECK16_DONE_##SRC                                                              \
            }                                                                                   \
        }                                                                                       \
    }

/* Fast rows (the AVX2 path, HN_FAST_ROWS): a work-item whose columns need no edge rule and
 * whose 16 x ITEM_ROWS pixels are all in the image (nearly all) computes and stores its rows
 * with no test of l2 (neither the rescue of overflowing slopes nor hn_inv_length16's l2 = +inf
 * case) and sums their l2; only where that sum is not finite (a slope overflowed, a height is
 * NaN or infinite, or the finite sum overflowed) does it compute them again the careful way,
 * ROW_OUTS, which overwrites all its pixels (and sets `nonfinite`). Where every l2 is finite
 * both give the same bits.
 * Rows go in groups (two for the 3x3 filters, four for the 5x5 ones, which share more taps),
 * each group loading its taps afresh at `xs`, the column index that an empty volatile asm
 * statement (HN_FRESH) hides from the compiler before each group. Otherwise LLVM computes every
 * row's taps and gradients first and keeps them live, which with a float16 in two ymm registers
 * spilled ~25 values per 16 pixels and row to the stack; and two rows at a time give the
 * out-of-order core a second chain of work while one row's (load to store, ~60 cycles) runs.
 * On a Zen 2: 127 -> 104 instructions per 16 pixels and row, 1.1-1.4x faster for every filter,
 * output and grey source, and (with the middle taps loaded, VSMODE_LD_TILE) 1.05-1.06x for the
 * fused colour kernels, whose taps come from the local tile (`xs` is 0 there)
 * (benchmarks/RESULTS.md, round 11). AVX-512 and generic CPUs keep the code they were measured
 * with (there a float16 is one register or the lanes are scalar, and the AVX-512 float kernel
 * reached the memory roofline). */
#if defined(HN_AVX2)
#define HN_FAST_ROWS 1
#else
#define HN_FAST_ROWS 0
#endif
#define HN_FRESH(v) __asm__ __volatile__("" : "+r"(v))
/* The running sum of l2 as it is after each group: else LLVM moves the additions to the end
 * and keeps (spills) every row's l2 until then. AVX2 only (two ymm registers). */
#if defined(HN_AVX2)
#define HN_SUM_NOW(v)                                                                           \
    {                                                                                           \
        float8 lo_ = (v).lo, hi_ = (v).hi;                                                      \
        __asm__ __volatile__("" : "+x"(lo_), "+x"(hi_));                                        \
        (v) = (float16)(lo_, hi_);                                                              \
    }
#else
#define HN_SUM_NOW(v) {}
#endif
#define FAST_ROWS(FILT, OUT, T, SRC, LD, XS)                                                    \
    {                                                                                           \
        long xs = (XS);                                                                         \
        float16 sum_l2 = 0.0f;                                                                  \
        __global T *qrow0 = out + 3 * ((size_t)y0 * width + x);                                 \
        FAST_ROWS_##FILT(FILT, OUT, T, SRC, LD)                                                 \
        careful = HN_ANY16(!(sum_l2 < INFINITY));                                               \
    }
#define FAST_GRAD(FILT, OUT, LD, j, ...)                                                        \
    float16 gx##j, gy##j;                                                                       \
    GRADV_##FILT(LD, __VA_ARGS__, gx##j, gy##j)                                                 \
    if (!FOLDED(FILT, OUT)) {                                                                   \
        gx##j = gx##j * norm;                                                                   \
        gy##j = gy##j * norm;                                                                   \
    }                                                                                           \
    float16 nx##j = kx * gx##j, ny##j = ky * gy##j;                                             \
    float16 s##j = HN_LENGTH2(nx##j, ny##j, HN_MUL_ADD16);                                      \
    sum_l2 += s##j;
#define FAST_STORE(OUT, T, SRC, j)                                                              \
    {                                                                                           \
        __global T *q = qrow0 + (size_t)(j) * 3 * width;                                        \
        PREFETCH_OUT(q, SRC)                                                                    \
        STOREV_##OUT(q, nx##j, ny##j, 1.0f, s##j, 0, 1)                                         \
    }
#define FAST_ROW2_R1(FILT, OUT, T, SRC, LD, j, k, A, B, C, D)                                   \
    {                                                                                           \
        HN_FRESH(xs);                                                                           \
        FAST_GRAD(FILT, OUT, LD, j, A, B, C)                                                    \
        FAST_GRAD(FILT, OUT, LD, k, B, C, D)                                                    \
        HN_SUM_NOW(sum_l2)                                                                      \
        FAST_STORE(OUT, T, SRC, j)                                                              \
        FAST_STORE(OUT, T, SRC, k)                                                              \
    }
#define FAST_ROWS_R1(FILT, OUT, T, SRC, LD)                                                     \
    FAST_ROW2_R1(FILT, OUT, T, SRC, LD, 0, 1, 0, 1, 2, 3)                                       \
    FAST_ROW2_R1(FILT, OUT, T, SRC, LD, 2, 3, 2, 3, 4, 5)                                       \
    FAST_ROW2_R1(FILT, OUT, T, SRC, LD, 4, 5, 4, 5, 6, 7)                                       \
    FAST_ROW2_R1(FILT, OUT, T, SRC, LD, 6, 7, 6, 7, 8, 9)
#define FAST_ROW4_R2(FILT, OUT, T, SRC, LD, j, k, l, m, A, B, C, D, E, F, G, H)                 \
    {                                                                                           \
        HN_FRESH(xs);                                                                           \
        FAST_GRAD(FILT, OUT, LD, j, A, B, C, D, E)                                              \
        FAST_GRAD(FILT, OUT, LD, k, B, C, D, E, F)                                              \
        FAST_GRAD(FILT, OUT, LD, l, C, D, E, F, G)                                              \
        FAST_GRAD(FILT, OUT, LD, m, D, E, F, G, H)                                              \
        HN_SUM_NOW(sum_l2)                                                                      \
        FAST_STORE(OUT, T, SRC, j)                                                              \
        FAST_STORE(OUT, T, SRC, k)                                                              \
        FAST_STORE(OUT, T, SRC, l)                                                              \
        FAST_STORE(OUT, T, SRC, m)                                                              \
    }
#define FAST_ROWS_R2(FILT, OUT, T, SRC, LD)                                                     \
    FAST_ROW4_R2(FILT, OUT, T, SRC, LD, 0, 1, 2, 3, 0, 1, 2, 3, 4, 5, 6, 7)                     \
    FAST_ROW4_R2(FILT, OUT, T, SRC, LD, 4, 5, 6, 7, 4, 5, 6, 7, 8, 9, 10, 11)

/* Grey images (u8, u16): all eight rows in one group. Their taps are loaded and converted
 * (zero-extended, scaled, maybe inverted: six operations per 16 pixels where a float tap is
 * one load), so the rows that two groups share were converted twice; one group converts each
 * tap row once (10 or 12 rows, against 16). Same bits; 1.14-1.18x for every radius-1 filter,
 * 8 and 16 bits, 1024^2 to 8192^2, and sobel5 1.18x, prewitt5 (16-bit) 1.07x
 * (benchmarks/RESULTS.md, round 14b). Float heights keep the groups above, where a shared row
 * is only reloaded. */
#define FAST_STORES8(OUT, T, SRC)                                                               \
    FAST_STORE(OUT, T, SRC, 0) FAST_STORE(OUT, T, SRC, 1) FAST_STORE(OUT, T, SRC, 2)            \
    FAST_STORE(OUT, T, SRC, 3) FAST_STORE(OUT, T, SRC, 4) FAST_STORE(OUT, T, SRC, 5)            \
    FAST_STORE(OUT, T, SRC, 6) FAST_STORE(OUT, T, SRC, 7)
#define FAST_ROWS8_R1(FILT, OUT, T, SRC, LD)                                                    \
    {                                                                                           \
        HN_FRESH(xs);                                                                           \
        FAST_GRAD(FILT, OUT, LD, 0, 0, 1, 2)                                                    \
        FAST_GRAD(FILT, OUT, LD, 1, 1, 2, 3)                                                    \
        FAST_GRAD(FILT, OUT, LD, 2, 2, 3, 4)                                                    \
        FAST_GRAD(FILT, OUT, LD, 3, 3, 4, 5)                                                    \
        FAST_GRAD(FILT, OUT, LD, 4, 4, 5, 6)                                                    \
        FAST_GRAD(FILT, OUT, LD, 5, 5, 6, 7)                                                    \
        FAST_GRAD(FILT, OUT, LD, 6, 6, 7, 8)                                                    \
        FAST_GRAD(FILT, OUT, LD, 7, 7, 8, 9)                                                    \
        HN_SUM_NOW(sum_l2)                                                                      \
        FAST_STORES8(OUT, T, SRC)                                                               \
    }
#define FAST_ROWS8_R2(FILT, OUT, T, SRC, LD)                                                    \
    {                                                                                           \
        HN_FRESH(xs);                                                                           \
        FAST_GRAD(FILT, OUT, LD, 0, 0, 1, 2, 3, 4)                                              \
        FAST_GRAD(FILT, OUT, LD, 1, 1, 2, 3, 4, 5)                                              \
        FAST_GRAD(FILT, OUT, LD, 2, 2, 3, 4, 5, 6)                                              \
        FAST_GRAD(FILT, OUT, LD, 3, 3, 4, 5, 6, 7)                                              \
        FAST_GRAD(FILT, OUT, LD, 4, 4, 5, 6, 7, 8)                                              \
        FAST_GRAD(FILT, OUT, LD, 5, 5, 6, 7, 8, 9)                                              \
        FAST_GRAD(FILT, OUT, LD, 6, 6, 7, 8, 9, 10)                                             \
        FAST_GRAD(FILT, OUT, LD, 7, 7, 8, 9, 10, 11)                                            \
        HN_SUM_NOW(sum_l2)                                                                      \
        FAST_STORES8(OUT, T, SRC)                                                               \
    }
#if defined(HN_SOURCE_u8) || defined(HN_SOURCE_u16)
#undef FAST_ROWS_R1
#undef FAST_ROWS_R2
#define FAST_ROWS_R1 FAST_ROWS8_R1
#define FAST_ROWS_R2 FAST_ROWS8_R2
#endif

/* Before each output row's store, a work-item prefetches for writing the lines of that row
 * which the work-item STORE_AHEAD chunks to its right will store (with the work-group sizes of
 * these kernels, one its thread runs soon after). A store to a line not in the cache waits for
 * it to be read first; prefetched, it mostly does not. 3-14% faster here for every source and
 * output (benchmarks/RESULTS.md, round 6); the distances measured best among 2-6 chunks. */
#define STORE_AHEAD_f32 6
#define STORE_AHEAD_u8 6
#define STORE_AHEAD_u16 6
#define STORE_AHEAD_u8c3 3
#define STORE_AHEAD_u8c4 3
#define STORE_AHEAD_u16c3 3
#define STORE_AHEAD_u16c4 3
#define PREFETCH_OUT(q, SRC)                                                                    \
    for (int b_ = 0; b_ < 48 * (int)sizeof(*(q)); b_ += 64) /* each line of a chunk's row */    \
        HN_PREFETCH_W((__global const uchar *)((q) + 48 * STORE_AHEAD_##SRC) + b_);

/* Float heights, radius-1 filters: each work-item first prefetches, in each of its ten tap rows,
 * the line that the work-item INPUT_AHEAD chunks to its right will load (sobel3 4-5% faster,
 * central 5-12%, 16-bit output 2-5%). The 5x5 filters, whose work is more arithmetic than
 * memory, measured the same or up to 5% slower with their twelve, and grey images (a quarter of
 * the bytes per chunk) slower, so they go without. The AVX2 fast rows (HN_FAST_ROWS) go without
 * too: there the ten prefetches cost more than they saved (4-8% faster without on a Zen 2,
 * benchmarks/RESULTS.md, round 11). */
#define INPUT_AHEAD 8
#define PREFETCH_TAP(k) HN_PREFETCH(p##k + x + 16 * INPUT_AHEAD);
#define PREFETCH_INPUT_f32                                                                      \
    if (rad == 1 && !HN_FAST_ROWS) {                                                            \
        PREFETCH_TAP(0) PREFETCH_TAP(1) PREFETCH_TAP(2) PREFETCH_TAP(3) PREFETCH_TAP(4)         \
        PREFETCH_TAP(5) PREFETCH_TAP(6) PREFETCH_TAP(7) PREFETCH_TAP(8) PREFETCH_TAP(9)         \
    }
#define PREFETCH_INPUT_u8
#define PREFETCH_INPUT_u16

/* Normal, check and store of output row y0 + j (skipped below the image unless FULL); qrow0
 * points at the work-item's first output pixel (row y0). */
#define ROW_OUT(FILT, OUT, T, SRC, j, FULL)                                                     \
    if (FULL || y0 + j < height) {                                                              \
        float16 gx = gx##j, gy = gy##j;                                                         \
        if (!FOLDED(FILT, OUT)) {                                                               \
            gx = gx * norm;                                                                     \
            gy = gy * norm;                                                                     \
        }                                                                                       \
        float16 nx = kx * gx, ny = ky * gy;                                                     \
        float16 s = HN_LENGTH2(nx, ny, HN_MUL_ADD16);                                           \
        CHECK16_ROW_##SRC(s)                                                                    \
        __global T *q = qrow0 + (size_t)(j) * 3 * width;                                        \
        PREFETCH_OUT(q, SRC)                                                                    \
        if (HN_ANY16(!(s < INFINITY))) { /* HN_RESCALE1 of common.h, lane by lane */            \
            int16 huge_ = !(s < INFINITY) & (nx == nx) & (ny == ny);                            \
            nx = huge_ ? HN_FINITE(nx) * HN_HUGE_SCALE : nx;                                    \
            ny = huge_ ? HN_FINITE(ny) * HN_HUGE_SCALE : ny;                                    \
            float16 nz = huge_ ? (float16)HN_HUGE_SCALE : (float16)1.0f;                        \
            s = huge_ ? HN_MUL_ADD16(nx, nx, HN_MUL_ADD16(ny, ny, nz * nz)) : s;                \
            STOREV_##OUT(q, nx, ny, nz, s, (FULL ? 0 : skip), 0)                                \
        } else {                                                                                \
            STOREV_##OUT(q, nx, ny, 1.0f, s, (FULL ? 0 : skip), 0)                              \
        }                                                                                       \
    }
/* Whether any lane of an int16 comparison is true (never, for benchmarks/isa_counts.py's
 * HN_MCA_INTERIOR builds: the rescue of overflowing slopes is a cold path). */
#if defined(HN_MCA_INTERIOR) && HN_MCA_INTERIOR
#define HN_ANY16(c) 0
#elif defined(__clang__) && defined(__has_builtin)
#if __has_builtin(__builtin_reduce_or)
#define HN_ANY16(c) (__builtin_reduce_or(c) != 0)
#endif
#endif
#ifndef HN_ANY16
#define HN_ANY16(c) any(c)
#endif

/* ---- x16 kernels for colour images: heights through a local-memory tile ------------------ */

/* RGB(A) images of 8 or 16 bits (sources u8c3, u8c4, u16c3, u16c4): height.cl's weighted sum
 * without sRGB decoding (folded_height of common.h; the same bits, channel 0 through HN_SCALED16)
 * fused with the normals. Converting a colour pixel costs several float operations, so each
 * height is computed once: a work-group of TILE_CHUNKS x TILE_BLOCKS work-items (16 * TILE_CHUNKS
 * columns, ITEM_ROWS * TILE_BLOCKS rows) first converts the tap rows of all its rows, with rad
 * columns on either side (edge-mapped), into local memory; after a barrier each work-item
 * computes its 16 x ITEM_ROWS normals from the tile as the float kernels do from a float image.
 * Global size: ceil(width / 16) x ceil(height / ITEM_ROWS), each rounded up to the work-group
 * size (extra
 * work-items help convert and store nothing). Needs width >= 16. */
#if !defined(TILE_CHUNKS) || !defined(TILE_BLOCKS)
#error "TILE_CHUNKS, TILE_BLOCKS: defined by the host (heightnorm/cl/constants.py)"
#endif
/* Tile column of image column c: the group's first chunk starts at tile column 16, so chunk
 * stores are 64-byte aligned; the rad <= 2 columns on either side fit the 16 of padding. */
#define TILE_WIDTH (16 * TILE_CHUNKS + 32)
/* The normals phase runs on data already in the tile while the memory bus would idle until
 * the next group's conversion, which then waits for its pixels; so each work-item prefetches
 * its share of the pixels of the group TILE_AHEAD columns (one group) to the right, the next
 * one its thread converts (PoCL's pthread device hands each thread a run of consecutive
 * groups). One group ahead measured fastest against two, three and none (benchmarks/
 * RESULTS.md, round 5; two was faster with round 3's slower normals). Prefetches never fault,
 * so addresses past a row or the image need no check (HN_PREFETCH, above). */
#define TILE_AHEAD (16 * TILE_CHUNKS)
/* Each line of one chunk's row of pixels (16-bit pixels span two or more: prefetching them all
 * made 16-bit RGB 7% and RGBA 11% faster than the first line alone). */
#define PREFETCH_PIXELS(pf)                                                                     \
    for (int b_ = 0; b_ < 16 * TILE_NC * (int)sizeof(TILE_T); b_ += 64)                         \
        HN_PREFETCH((__global const uchar *)(pf) + b_);
#define TCOL(c) ((c) - xt - rad + 16)

typedef struct __attribute__((packed)) { float16 v; } hn_float16_lp;
#define LD_TILE(r, dx) (((__local const hn_float16_lp *)(t##r + xs + (dx)))->v)

#define TILE_KERNEL(FILT, OUT, T, SRC) TILE_KERNEL_(FILT, OUT, T, SRC)
#define TILE_KERNEL_(FILT, OUT, T, SRC)                                                         \
    __kernel __attribute__((reqd_work_group_size(TILE_CHUNKS, TILE_BLOCKS, 1)))                \
    void normals_##FILT##_##OUT##_##SRC##_x16(                                                  \
        __global const TILE_T *restrict src, __global T *restrict out, int width, int height,   \
        float kx, float ky, int edge, float scale, float w0, float w1, float w2, float w3,      \
        int invert)                                                                             \
    {                                                                                           \
        __local float tile[ITEM_ROWS * TILE_BLOCKS + 2 * RADIUS_##FILT][TILE_WIDTH]             \
            __attribute__((aligned(64)));                                                       \
        const int rad = RADIUS_##FILT;                                                          \
        const int rows = ITEM_ROWS * TILE_BLOCKS + 2 * rad; /* tile rows */                     \
        const float norm = NORM_##FILT;                                                         \
        const float W0 = w0 * scale, W1 = w1 * scale, W2 = w2 * scale, W3 = w3 * scale;         \
        HN_MAGIC_MASK_DECL                                                                      \
        int ly = HN_MCA_INTERIOR ? 0 : (int)get_local_id(1);                                    \
        int y0 = ITEM_ROWS * (int)get_global_id(1);                                             \
        int x = 16 * (int)get_global_id(0);                                                     \
        int x0 = 16 * TILE_CHUNKS * (int)get_group_id(0);                                       \
        int yt = ITEM_ROWS * TILE_BLOCKS * (int)get_group_id(1) - rad; /* tile row 0's row */  \
        /* image column of tile column 0; the first chunk may be shifted left (below) */        \
        int xt = (x0 < width - 16 ? x0 : width - 16) - rad;                                     \
        int end = x0 + 16 * TILE_CHUNKS < width ? x0 + 16 * TILE_CHUNKS : width;                \
        int active = x < width;                                                                 \
        int skip = x + 16 - width;                                                              \
        skip = skip > 0 ? skip : 0;                                                             \
        x -= skip; /* the last chunk of a row ends at the image's edge */                       \
        int inside = HN_MCA_INTERIOR || (yt >= 0 && yt + rows <= height);                       \
        if (active) {                                                                           \
            if (HN_MCA_INTERIOR || (inside && yt + rows < height)) { /* no row edge-mapped */   \
                __global const TILE_T *p = src + ((size_t)(yt + ly) * width + x) * TILE_NC;     \
                for (int k = ly; k < rows; k += TILE_BLOCKS, p += TILE_BLOCKS * TILE_NC * width) \
                    ((__local hn_float16_lp *)(&tile[k][TCOL(x)]))->v =                         \
                        hn_colour16(p, 0, W0, W1, W2, W3, invert, magic_mask);                  \
            } else {                                                                            \
                for (int k = ly; k < rows; k += TILE_BLOCKS) {                                  \
                    int row = inside ? yt + k : edge_index(yt + k, height, edge);               \
                    __global const TILE_T *p = src + ((size_t)row * width + x) * TILE_NC;       \
                    ((__local hn_float16_lp *)(&tile[k][TCOL(x)]))->v = hn_colour16(            \
                        p, row == height - 1 && TILE_NC * x + 64 > TILE_NC * width, W0, W1, W2, \
                        W3, invert, magic_mask);                                                \
                }                                                                               \
            }                                                                                   \
            if (!HN_MCA_INTERIOR && (x == xt + rad || x + 16 == end)) /* first or last chunk */ \
                for (int k = ly; k < rows; k += TILE_BLOCKS) {                                  \
                    int row = inside ? yt + k : edge_index(yt + k, height, edge);               \
                    __global const TILE_T *p = src + (size_t)row * width * TILE_NC;             \
                    for (int c = 0; c < rad; c++) { /* the columns before / after the group */  \
                        if (x == xt + rad)                                                      \
                            tile[k][TCOL(xt + c)] = hn_folded1(                                 \
                                p + hn_column(xt + c, width, edge) * TILE_NC, TILE_NC, W0, W1,  \
                                W2, W3, invert);                                                \
                        if (x + 16 == end)                                                      \
                            tile[k][TCOL(end + c)] = hn_folded1(                                \
                                p + hn_column(end + c, width, edge) * TILE_NC, TILE_NC, W0, W1, \
                                W2, W3, invert);                                                \
                    }                                                                           \
                }                                                                               \
        }                                                                                       \
        barrier(CLK_LOCAL_MEM_FENCE);                                                           \
        if (active && y0 < height) {                                                            \
            __local const float *trow0 = &tile[ITEM_ROWS * ly][TCOL(x)];                        \
            __local const float TILEROWS_##FILT;                                                \
            /* while computing, fetch this work-item's share of a later group's pixels */       \
            __global const TILE_T *pf =                                                         \
                src + ((size_t)(yt + ITEM_ROWS * ly) * width + x + TILE_AHEAD) * TILE_NC;       \
            for (int r = 0; r < (ly == TILE_BLOCKS - 1 ? ITEM_ROWS + 2 * rad : ITEM_ROWS);      \
                 r++, pf += (size_t)width * TILE_NC)                                            \
                PREFETCH_PIXELS(pf)                                                             \
            int careful = 1;                                                                    \
            if (HN_FAST_ROWS && (HN_MCA_INTERIOR || (y0 + ITEM_ROWS <= height && skip == 0))) { \
                FAST_ROWS(FILT, OUT, T, SRC, LD_TILE, 0)                                        \
            }                                                                                   \
            if (!(HN_FAST_ROWS && HN_MCA_INTERIOR) && careful) {                                \
                const int xs = 0;                                                               \
                GRAD_DECLS                                                                      \
                GRADROWS_##FILT(LD_TILE)                                                        \
                __global T *qrow0 = out + 3 * ((size_t)y0 * width + x);                         \
                ROW_OUTS(FILT, OUT, T, SRC)                                                     \
            }                                                                                   \
        }                                                                                       \
    }
/* The tap rows of this work-item's ITEM_ROWS output rows in the tile. */
#define TILEROW(k) *t##k = trow0 + (k) * TILE_WIDTH
#define TILEROWS_R1                                                                             \
    TILEROW(0), TILEROW(1), TILEROW(2), TILEROW(3), TILEROW(4), TILEROW(5), TILEROW(6),         \
        TILEROW(7), TILEROW(8), TILEROW(9)
#define TILEROWS_R2 TILEROWS_R1, TILEROW(10), TILEROW(11)

/* ---- per-pixel edge kernels ------------------------------------------------------------------ */

/* H(r, c): the height at tap row pointer r and column index c (both already mapped). */
#define H(r, c) HLOAD1(r + (c))

#define GRAD1_3x3(a, b)                                                                         \
    float gx = a * (H(p0, c2) - H(p0, c0)) + b * (H(p1, c2) - H(p1, c0))                        \
               + a * (H(p2, c2) - H(p2, c0));                                                   \
    float gy = a * (H(p2, c0) - H(p0, c0)) + b * (H(p2, c1) - H(p0, c1))                        \
               + a * (H(p2, c2) - H(p0, c2));
#define GRAD1_central                                                                           \
    float gx = H(p1, c2) - H(p1, c0);                                                           \
    float gy = H(p2, c1) - H(p0, c1);
#define GRAD1_sobel3                                                                            \
    float gx = HN_MUL_ADD(2.0f, H(p1, c2) - H(p1, c0), H(p0, c2) - H(p0, c0))             \
               + (H(p2, c2) - H(p2, c0));                                                       \
    float gy = HN_MUL_ADD(2.0f, H(p2, c1) - H(p0, c1), H(p2, c0) - H(p0, c0))             \
               + (H(p2, c2) - H(p0, c2));
#define GRAD1_scharr3 GRAD1_3x3(3.0f, 10.0f)
#define GRAD1_prewitt3 GRAD1_3x3(1.0f, 1.0f)
#define D5X1(r) (d1 * (H(r, c3) - H(r, c1)) + d2 * (H(r, c4) - H(r, c0)))
#define D5Y1(c) (d1 * (H(p3, c) - H(p1, c)) + d2 * (H(p4, c) - H(p0, c)))
#define GRAD1_5x5(S0, S1, S2, D1, D2)                                                           \
    const float s0 = S0, s1 = S1, s2 = S2, d1 = D1, d2 = D2;                                   \
    float gx = s0 * (D5X1(p0) + D5X1(p4)) + s1 * (D5X1(p1) + D5X1(p3)) + s2 * D5X1(p2);         \
    float gy = s0 * (D5Y1(c0) + D5Y1(c4)) + s1 * (D5Y1(c1) + D5Y1(c3)) + s2 * D5Y1(c2);
#define GRAD1_sobel5 GRAD1_5x5(1.0f, 4.0f, 6.0f, 2.0f, 1.0f)
#define GRAD1_prewitt5 GRAD1_5x5(1.0f, 1.0f, 1.0f, 1.0f, 2.0f)

#define TAPCOLS_1                                                                               \
    int c0 = edge_index(x - 1, width, edge), c1 = x, c2 = edge_index(x + 1, width, edge);
#define TAPCOLS_2                                                                               \
    int c0 = edge_index(x - 2, width, edge), c1 = edge_index(x - 1, width, edge), c2 = x,       \
        c3 = edge_index(x + 1, width, edge), c4 = edge_index(x + 2, width, edge);

#define EDGE_KERNEL(FILT, OUT, T, SRC) EDGE_KERNEL_(FILT, OUT, T, SRC)
#define EDGE_KERNEL_(FILT, OUT, T, SRC)                                                         \
    __kernel void normals_##FILT##_##OUT##_##SRC##_edge(                                        \
        __global const SRCTYPE_##SRC *src, __global T *out, int width, int height, float kx,    \
        float ky, int edge SRCARGS_##SRC)                                                       \
    {                                                                                           \
        const int rad = RADIUS_##FILT;                                                          \
        const float norm = NORM_##FILT;                                                         \
        int x = get_global_id(0), y = get_global_id(1);                                         \
        int inside = y >= rad && y < height - rad;                                              \
        TAPROWS_##FILT                                                                          \
        TAPCOLS_##FILT                                                                          \
        GRAD1_##FILT                                                                            \
        if (!FOLDED(FILT, OUT)) {                                                               \
            gx = gx * norm;                                                                     \
            gy = gy * norm;                                                                     \
        }                                                                                       \
        float nx = kx * gx, ny = ky * gy;                                                       \
        float s = HN_LENGTH2(nx, ny, HN_MUL_ADD), nz;                                           \
        CHECK1_##SRC(s)                                                                         \
        HN_RESCALE1(nx, ny, nz, s)                                                              \
        size_t o = 3 * ((size_t)y * width + x);                                                 \
        STORE_NORMAL_##OUT(out, o, nx, ny, nz, s)                                               \
    }

/* ---- instantiation ------------------------------------------------------------------------ */

#define TAPROWS_central TAPROWS_1
#define TAPROWS_sobel3 TAPROWS_1
#define TAPROWS_scharr3 TAPROWS_1
#define TAPROWS_prewitt3 TAPROWS_1
#define TAPROWS_sobel5 TAPROWS_2
#define TAPROWS_prewitt5 TAPROWS_2
#define TAPCOLS_central TAPCOLS_1
#define TAPROWSV_central TAPROWSV_R1
#define TILEROWS_central TILEROWS_R1
#define GRADROWS_central(LD) GRADROWS_R1(central, LD)
#define FAST_ROWS_central FAST_ROWS_R1
#define TAPCOLS_sobel3 TAPCOLS_1
#define TAPROWSV_sobel3 TAPROWSV_R1
#define TILEROWS_sobel3 TILEROWS_R1
#define GRADROWS_sobel3(LD) GRADROWS_R1(sobel3, LD)
#define FAST_ROWS_sobel3 FAST_ROWS_R1
#define TAPCOLS_scharr3 TAPCOLS_1
#define TAPROWSV_scharr3 TAPROWSV_R1
#define TILEROWS_scharr3 TILEROWS_R1
#define GRADROWS_scharr3(LD) GRADROWS_R1(scharr3, LD)
#define FAST_ROWS_scharr3 FAST_ROWS_R1
#define TAPCOLS_prewitt3 TAPCOLS_1
#define TAPROWSV_prewitt3 TAPROWSV_R1
#define TILEROWS_prewitt3 TILEROWS_R1
#define GRADROWS_prewitt3(LD) GRADROWS_R1(prewitt3, LD)
#define FAST_ROWS_prewitt3 FAST_ROWS_R1
#define TAPCOLS_sobel5 TAPCOLS_2
#define TAPROWSV_sobel5 TAPROWSV_R2
#define TILEROWS_sobel5 TILEROWS_R2
#define GRADROWS_sobel5(LD) GRADROWS_R2(sobel5, LD)
#define FAST_ROWS_sobel5 FAST_ROWS_R2
#define TAPCOLS_prewitt5 TAPCOLS_2
#define TAPROWSV_prewitt5 TAPROWSV_R2
#define TILEROWS_prewitt5 TILEROWS_R2
#define GRADROWS_prewitt5(LD) GRADROWS_R2(prewitt5, LD)
#define FAST_ROWS_prewitt5 FAST_ROWS_R2

#define KERNELS_FOR_OUTPUT(FILT, OUT, T)                                                        \
    X16_KERNEL(FILT, OUT, T, SOURCE)                                                            \
    EDGE_KERNEL(FILT, OUT, T, SOURCE)

#define KERNELS_FOR_FILTER(FILT)                                                                \
    KERNELS_FOR_OUTPUT(FILT, normals, float)                                                    \
    KERNELS_FOR_OUTPUT(FILT, u8, uchar)                                                         \
    KERNELS_FOR_OUTPUT(FILT, u16, ushort)                                                       \
    KERNELS_FOR_OUTPUT(FILT, f32, float)

/* One small program per (filter, output, source), chosen by the host with -D options:
 * HN_FILTER=<filter>, HN_OUTPUT=<output> (all four when not given) and HN_SOURCE_<source> for
 * image sources (u8, u16, u8c3, u8c4, u16c3, u16c4; float heights when none). A build then
 * compiles the kernels a call needs rather than all of them (seconds on PoCL without its kernel
 * cache). */
#ifndef HN_FILTER
#define HN_FILTER sobel3
#endif
#define OUTTYPE_normals float
#define OUTTYPE_u8 uchar
#define OUTTYPE_u16 ushort
#define OUTTYPE_f32 float
#define OUTTYPE(o) OUTTYPE_(o)
#define OUTTYPE_(o) OUTTYPE_##o

#if defined(HN_SOURCE_u8)
#define SOURCE u8
#define SRC_T uchar
#define HLOAD16 HLOAD16_u8
#define HLOAD1 HLOAD1_u8
#define HWINDOW HWINDOW_SHARED
#elif defined(HN_SOURCE_u16)
#define SOURCE u16
#define SRC_T ushort
#define HLOAD16 HLOAD16_u16
#define HLOAD1 HLOAD1_u16
#define HWINDOW HWINDOW_SHARED
#elif defined(HN_SOURCE_u8c3) || defined(HN_SOURCE_u8c4) || defined(HN_SOURCE_u16c3) \
    || defined(HN_SOURCE_u16c4)
#define TILE_SOURCE 1
#if defined(HN_SOURCE_u8c3) || defined(HN_SOURCE_u8c4)
#define TILE_T uchar
#define TILE_T16 uchar16
#define TILE_P16 hn_uchar16_p
#else
#define TILE_T ushort
#define TILE_T16 ushort16
#define TILE_P16 hn_ushort16_p
#endif
#if defined(HN_SOURCE_u8c3)
#define SOURCE u8c3
#define TILE_NC 3
#elif defined(HN_SOURCE_u8c4)
#define SOURCE u8c4
#define TILE_NC 4
#elif defined(HN_SOURCE_u16c3)
#define SOURCE u16c3
#define TILE_NC 3
#else
#define SOURCE u16c4
#define TILE_NC 4
#endif
#else
#define SOURCE f32
#define SRC_T float
#define HLOAD16 HLOAD16_f32
#define HLOAD1 HLOAD1_f32
#define HWINDOW HWINDOW_LOADS
#endif

#ifdef TILE_SOURCE
/* Helpers of the colour kernels, which depend on the source type. */
/* Raw channel c of 16 pixels whose NC * 16 values start at p (uchar or ushort). */
#define CH16_3(A_, B_, C_, k)                                                                      \
    (k == 0 ? (float16)(TO_FLOAT(A_.s0), TO_FLOAT(A_.s3), TO_FLOAT(A_.s6), TO_FLOAT(A_.s9),        \
                        TO_FLOAT(A_.sc), TO_FLOAT(A_.sf), TO_FLOAT(B_.s2), TO_FLOAT(B_.s5),        \
                        TO_FLOAT(B_.s8), TO_FLOAT(B_.sb), TO_FLOAT(B_.se), TO_FLOAT(C_.s1),        \
                        TO_FLOAT(C_.s4), TO_FLOAT(C_.s7), TO_FLOAT(C_.sa), TO_FLOAT(C_.sd))        \
   : k == 1 ? (float16)(TO_FLOAT(A_.s1), TO_FLOAT(A_.s4), TO_FLOAT(A_.s7), TO_FLOAT(A_.sa),        \
                        TO_FLOAT(A_.sd), TO_FLOAT(B_.s0), TO_FLOAT(B_.s3), TO_FLOAT(B_.s6),        \
                        TO_FLOAT(B_.s9), TO_FLOAT(B_.sc), TO_FLOAT(B_.sf), TO_FLOAT(C_.s2),        \
                        TO_FLOAT(C_.s5), TO_FLOAT(C_.s8), TO_FLOAT(C_.sb), TO_FLOAT(C_.se))        \
            : (float16)(TO_FLOAT(A_.s2), TO_FLOAT(A_.s5), TO_FLOAT(A_.s8), TO_FLOAT(A_.sb),        \
                        TO_FLOAT(A_.se), TO_FLOAT(B_.s1), TO_FLOAT(B_.s4), TO_FLOAT(B_.s7),        \
                        TO_FLOAT(B_.sa), TO_FLOAT(B_.sd), TO_FLOAT(C_.s0), TO_FLOAT(C_.s3),        \
                        TO_FLOAT(C_.s6), TO_FLOAT(C_.s9), TO_FLOAT(C_.sc), TO_FLOAT(C_.sf)))
#define HN_Q4(V, i0, i1, i2, i3)                                                                \
    TO_FLOAT(V.s##i0), TO_FLOAT(V.s##i1), TO_FLOAT(V.s##i2), TO_FLOAT(V.s##i3)
#define CH16_4(A_, B_, C_, D_, i0, i1, i2, i3)                                                  \
    (float16)(HN_Q4(A_, i0, i1, i2, i3), HN_Q4(B_, i0, i1, i2, i3), HN_Q4(C_, i0, i1, i2, i3),  \
              HN_Q4(D_, i0, i1, i2, i3))

/* folded_height() of common.h for 16 pixels (v0..v3 raw channel values, W = w * scale). */
#define HEIGHT_FOLDED16(v0, v1, v2, v3, NC)                                                     \
    hn_folded16(W0 * (v0), v1, v2, v3, NC, W1, W2, W3, invert)
/* The same, channel 0 given as 16 integers (a fused multiply-add saves converting it). */
#define HEIGHT_FOLDED16_U(u0, v1, v2, v3, NC)                                                   \
    hn_folded16(HN_SCALED16(u0, W0), v1, v2, v3, NC, W1, W2, W3, invert)
/* h0 = W0 * v0. Alpha's weight is 0 unless the source is alpha; adding 0 * v3 would not change
 * h (>= 0, so never -0), so the alpha channel is not converted then. */
#define hn_folded16(h0, v1, v2, v3, nc, W1, W2, W3, invert)                                     \
    ({                                                                                          \
        float16 h_ = (h0);                                                                      \
        h_ = HN_MUL_ADD16((W1), (v1), h_);                                                      \
        h_ = HN_MUL_ADD16((W2), (v2), h_);                                                      \
        if ((nc) > 3 && (W3) != 0.0f)                                                           \
            h_ = HN_MUL_ADD16((W3), (v3), h_);                                                  \
        (invert) ? 1.0f - h_ : h_;                                                              \
    })
/* The height of the one pixel at p. */
inline float hn_folded1(__global const TILE_T *p, int nc, float W0, float W1, float W2,
                        float W3, int invert)
{
    float h = folded_height((float)p[0], (float)p[1], (float)p[2], nc > 3 ? (float)p[3] : 0.0f,
                            nc, W0, W1, W2, W3);
    return invert ? 1.0f - h : h;
}

/* With clang's vector extensions: the 16 pixels' 64 values in one vector (48 or 64 bytes of
 * 8-bit pixels, 96 or 128 of 16-bit ones), and each channel as 16 zero-extended 32-bit lanes
 * by one shuffle with zeros (what LLVM makes of it: below). A 64-value load
 * of RGB pixels reads 16 values beyond them (the AVX2 paths below: 4 or 2), so the chunks of the
 * image's last row whose load would pass its end take the 16-value loads (`last`). */
#if defined(__clang__)
typedef TILE_T hn_wide64 __attribute__((ext_vector_type(64)));
typedef struct __attribute__((packed)) { hn_wide64 v; } hn_wide64_p;
/* Shuffle indices: element nc * i + k of B into the low element of lane i, zeros (index 64:
 * the zero vector's first element) above it. */
#if defined(HN_SOURCE_u8c3) || defined(HN_SOURCE_u8c4)
#define HN_LANE(i, nc, k) (nc) * (i) + (k), 64, 64, 64
#else
#define HN_LANE(i, nc, k) (nc) * (i) + (k), 64
#endif
#define HN_LANES(nc, k)                                                                         \
    HN_LANE(0, nc, k), HN_LANE(1, nc, k), HN_LANE(2, nc, k), HN_LANE(3, nc, k),                 \
    HN_LANE(4, nc, k), HN_LANE(5, nc, k), HN_LANE(6, nc, k), HN_LANE(7, nc, k),                 \
    HN_LANE(8, nc, k), HN_LANE(9, nc, k), HN_LANE(10, nc, k), HN_LANE(11, nc, k),               \
    HN_LANE(12, nc, k), HN_LANE(13, nc, k), HN_LANE(14, nc, k), HN_LANE(15, nc, k)
#define HN_CHANNEL16_U(B, nc, k)                                                                \
    __builtin_astype(__builtin_shufflevector(B, (hn_wide64)0, HN_LANES(nc, k)), uint16)
#define HN_CHANNEL16(B, nc, k) (HN_CVT16(float16, TO_FLOAT, HN_CHANNEL16_U(B, nc, k)))
/* RGB with AVX-512 (VBMI for 8 bits): each channel is shuffled straight into the low bits of the
 * float 2^23 (0x4B000000) by one masked shuffle whose other bytes keep 2^23's, which gives
 * 2^23 + value exactly. Channel 0 goes into HN_SCALED16_MAGIC's multiply-add as it is;
 * channels 1 and 2 become floats by subtracting 2^23 (exact). That is one shuffle and at most one
 * float operation per channel, where the shuffle with zeros above (a two-source vpermt2b or
 * vpermt2w, two cycles on the shuffle port), a mask and a conversion took three. Same bits;
 * 8-bit RGB 4-6% and 16-bit RGB ~6% faster here (benchmarks/RESULTS.md, round 6). 16-bit RGBA
 * measured slower this way; 8-bit RGBA takes its channels with byte shuffles that zero the
 * rest, so it gains nothing.
 * Inline asm, because LLVM folds a shuffle followed by a blend back into the two-source shuffle.
 *   8 bits: vpermb of B under the mask of each lane's byte 0, into a copy of 2^23.
 *   16 bits: vpermi2w of B's two halves under the mask of each lane's low word; its index vector
 *   is also its destination, so the index vector's high words are 2^23's (0x4B00).
 * The mask comes from the kernel (HN_MAGIC_MASK_DECL), held in a mask register by an empty asm:
 * as a constant, LLVM loads it into the mask register at every call, inside the conversion loop
 * (2-3% slower). */
#if defined(HN_SOURCE_u8c3) && defined(HN_AVX512) && defined(__AVX512VBMI__) \
    && defined(HN_FMA_BUILTIN)
typedef char hn_char64v __attribute__((vector_size(64)));
#define HN_MAGIC_MASK 0x1111111111111111ul
__attribute__((always_inline)) inline float16 hn_magic16(hn_wide64 B, hn_char64v index,
                                                         ulong mask)
{
    uint16 m = (uint16)0x4B000000u;
    __asm__("vpermb %[tab], %[idx], %[dst] %{%[k]%}"
            : [dst] "+v"(m)
            : [tab] "v"(B), [idx] "v"(index), [k] "Yk"(mask));
    return as_float16(m);
}
#define HN_MAGIC16(B, nc, k, mask) hn_magic16(B, (hn_char64v){HN_LANES(nc, k)}, mask)
#elif defined(HN_SOURCE_u16c3) && defined(HN_AVX512) && defined(HN_FMA_BUILTIN)
typedef ushort hn_ushort32i __attribute__((ext_vector_type(32)));
#define HN_MAGIC_MASK 0x55555555ul
#define HN_WLANE(i, nc, k) (nc) * (i) + (k), 0x4B00
#define HN_WLANES(nc, k)                                                                        \
    HN_WLANE(0, nc, k), HN_WLANE(1, nc, k), HN_WLANE(2, nc, k), HN_WLANE(3, nc, k),             \
    HN_WLANE(4, nc, k), HN_WLANE(5, nc, k), HN_WLANE(6, nc, k), HN_WLANE(7, nc, k),             \
    HN_WLANE(8, nc, k), HN_WLANE(9, nc, k), HN_WLANE(10, nc, k), HN_WLANE(11, nc, k),           \
    HN_WLANE(12, nc, k), HN_WLANE(13, nc, k), HN_WLANE(14, nc, k), HN_WLANE(15, nc, k)
__attribute__((always_inline)) inline float16 hn_magic16(hn_wide64 B, hn_ushort32i index,
                                                         ulong mask)
{
    __asm__("vpermi2w %[b], %[a], %[idx] %{%[k]%}"
            : [idx] "+v"(index)
            : [a] "v"(B.lo), [b] "v"(B.hi), [k] "Yk"(mask));
    return __builtin_astype(index, float16);
}
#define HN_MAGIC16(B, nc, k, mask) hn_magic16(B, (hn_ushort32i){HN_WLANES(nc, k)}, mask)
#endif
typedef uchar hn_uchar32v __attribute__((ext_vector_type(32)));
typedef struct __attribute__((packed)) { ushort8 v; } hn_ushort8_p;
/* 8-bit RGB on AVX2 CPUs (every path but the AVX-512 one, which keeps its code): 8 pixels
 * (24 bytes) as two 16-byte loads 12 bytes apart, one per 128-bit half of a 32-byte vector, so
 * that each channel of the 8 pixels is one in-lane byte shuffle with zeros (`vpshufb`). Same
 * values, same bits. The 64-byte shuffle above makes LLVM pick SSE4a's `insertq` for a part of
 * it on AMD CPUs: a legacy (non-VEX) SSE instruction, which with the upper halves of the ymm
 * registers in use costs ~80 ns each on an AMD EPYC (Zen 2) guest, where the whole conversion
 * otherwise takes a few ns (8-bit RGB ran 5x slower than RGBA; benchmarks/RESULTS.md, round 9;
 * benchmarks/legacy_sse_scan.py finds such instructions in the compiled kernels). */
#if defined(HN_SOURCE_u8c3) && defined(__AVX2__) && !defined(HN_AVX512)
#define HN_C3_PAIRS 1
#define HN_PAIR12(q)                                                                            \
    __builtin_shufflevector(LD_PACKED(hn_uchar16_p, q), LD_PACKED(hn_uchar16_p, (q) + 12), 0, 1, \
                            2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20,  \
                            21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31)
/* Byte 3 * i + k of each half into lane i's low byte, zeros (index 32) above it. */
#define HN_C3B(i, k) 3 * (i) + (k), 32, 32, 32
#define HN_C3LANES(k)                                                                           \
    HN_C3B(0, k), HN_C3B(1, k), HN_C3B(2, k), HN_C3B(3, k), HN_C3B(0, (k) + 16),                \
        HN_C3B(1, (k) + 16), HN_C3B(2, (k) + 16), HN_C3B(3, (k) + 16)
#define HN_C3_CHANNEL8(P, k)                                                                    \
    __builtin_astype(__builtin_shufflevector(P, (hn_uchar32v)0, HN_C3LANES(k)), int8)
#define HN_C3_CHANNEL16_I(P0, P1, k) ((int16)(HN_C3_CHANNEL8(P0, k), HN_C3_CHANNEL8(P1, k)))
#endif
/* 16-bit RGB and RGBA on AVX2 CPUs, the same idea: 2 pixels (12 or 16 bytes) per 16-byte load,
 * paired so that one 32-byte vector holds pixels 0-1 and 4-5 and another pixels 2-3 and 6-7;
 * each channel is then two in-lane byte shuffles with zeros (into 32-bit lanes 0-1 of each
 * half, and into lanes 2-3) and an OR, in pixel order. Same values, same bits; instructions per
 * 16 pixels and row on Zen 2 (clang 14): 16-bit RGB 178 -> 140, RGBA 211 -> 145, where the
 * 64-value shuffle with zeros above took many word shuffles and blends (RESULTS.md, round 9). */
#if (defined(HN_SOURCE_u16c3) || defined(HN_SOURCE_u16c4)) && defined(__AVX2__) \
    && !defined(HN_AVX512)
#define HN_WORD_PAIRS 1
#define HN_LD8W(q) LD_PACKED(hn_ushort8_p, q)
/* The 16-byte loads at values a and b of q as one 32-byte vector. */
#define HN_W16(q, a, b)                                                                          \
    __builtin_astype(__builtin_shufflevector(HN_LD8W((q) + (a)), HN_LD8W((q) + (b)), 0, 1, 2, 3, \
                                             4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),          \
                     hn_uchar32v)
/* Value w of a half (16-bit) into one 32-bit lane; zeros (index 32) elsewhere. */
#define HN_WB(w) 2 * (w), 2 * (w) + 1, 32, 32
#define HN_WZ 32, 32, 32, 32
#define HN_W_LO(nc, k)                                                                          \
    HN_WB(k), HN_WB((nc) + (k)), HN_WZ, HN_WZ, HN_WB(8 + (k)), HN_WB(8 + (nc) + (k)), HN_WZ, HN_WZ
#define HN_W_HI(nc, k)                                                                          \
    HN_WZ, HN_WZ, HN_WB(k), HN_WB((nc) + (k)), HN_WZ, HN_WZ, HN_WB(8 + (k)), HN_WB(8 + (nc) + (k))
/* Channel k of 8 pixels from the pairs PAC (pixels 0-1 | 4-5) and PBD (2-3 | 6-7). */
#define HN_W_CHANNEL8(PAC, PBD, nc, k)                                                          \
    (__builtin_astype(__builtin_shufflevector(PAC, (hn_uchar32v)0, HN_W_LO(nc, k)), int8)       \
     | __builtin_astype(__builtin_shufflevector(PBD, (hn_uchar32v)0, HN_W_HI(nc, k)), int8))
#define HN_W_CHANNEL16_I(nc, k)                                                                 \
    ((int16)(HN_W_CHANNEL8(A0, B0, nc, k), HN_W_CHANNEL8(A1, B1, nc, k)))
/* The four pairs of 16 pixels at p with nc channels: pixels 0-1 | 4-5, 2-3 | 6-7, 8-9 | 12-13,
 * 10-11 | 14-15. */
#define HN_W_PAIRS(nc)                                                                          \
    hn_uchar32v A0 = HN_W16(p, 0, 4 * (nc)), B0 = HN_W16(p, 2 * (nc), 6 * (nc));                \
    hn_uchar32v A1 = HN_W16(p, 8 * (nc), 12 * (nc)), B1 = HN_W16(p, 10 * (nc), 14 * (nc));
#endif
#ifdef HN_MAGIC_MASK
#define HN_MAGIC_MASK_DECL                                                                      \
    ulong magic_mask = HN_MAGIC_MASK;                                                           \
    __asm__("" : "+Yk"(magic_mask));
#endif
#define HN_WIDE64 1
#endif
#ifndef HN_MAGIC_MASK_DECL
#define HN_MAGIC_MASK_DECL ulong magic_mask = 0; /* unused */
#endif

/* The heights of the 16 pixels at p (TILE_NC interleaved channels); magic_mask from
 * HN_MAGIC_MASK_DECL. */
__attribute__((always_inline)) inline float16
hn_colour16(__global const TILE_T *p, int last, float W0, float W1, float W2, float W3, int invert,
            ulong magic_mask)
{
#if defined(HN_WORD_PAIRS) && TILE_NC == 4
    HN_W_PAIRS(4)
    return HEIGHT_FOLDED16_U(as_uint16(HN_W_CHANNEL16_I(4, 0)),
                             convert_float16(HN_W_CHANNEL16_I(4, 1)),
                             convert_float16(HN_W_CHANNEL16_I(4, 2)),
                             convert_float16(HN_W_CHANNEL16_I(4, 3)), 4);
#elif defined(HN_WIDE64) && TILE_NC == 4
    hn_wide64 B = LD_PACKED(hn_wide64_p, p);
    return HEIGHT_FOLDED16_U(HN_CHANNEL16_U(B, 4, 0), HN_CHANNEL16(B, 4, 1),
                             HN_CHANNEL16(B, 4, 2), HN_CHANNEL16(B, 4, 3), 4);
#else
#if defined(HN_WIDE64)
    if (!last) {
#if defined(HN_WORD_PAIRS)
        HN_W_PAIRS(3)
        return HEIGHT_FOLDED16_U(as_uint16(HN_W_CHANNEL16_I(3, 0)),
                                 convert_float16(HN_W_CHANNEL16_I(3, 1)),
                                 convert_float16(HN_W_CHANNEL16_I(3, 2)), 0.0f, 3);
#elif defined(HN_C3_PAIRS)
        hn_uchar32v P0 = HN_PAIR12(p), P1 = HN_PAIR12(p + 24);
        return HEIGHT_FOLDED16_U(as_uint16(HN_C3_CHANNEL16_I(P0, P1, 0)),
                                 convert_float16(HN_C3_CHANNEL16_I(P0, P1, 1)),
                                 convert_float16(HN_C3_CHANNEL16_I(P0, P1, 2)), 0.0f, 3);
#else
        hn_wide64 B = LD_PACKED(hn_wide64_p, p);
#ifdef HN_MAGIC_MASK
        return hn_folded16(HN_SCALED16_MAGIC(HN_MAGIC16(B, 3, 0, magic_mask), W0),
                           HN_MAGIC16(B, 3, 1, magic_mask) - HN_TWO23,
                           HN_MAGIC16(B, 3, 2, magic_mask) - HN_TWO23, 0.0f, 3, W1, W2, W3,
                           invert);
#else
        return HEIGHT_FOLDED16_U(HN_CHANNEL16_U(B, 3, 0), HN_CHANNEL16(B, 3, 1),
                                 HN_CHANNEL16(B, 3, 2), 0.0f, 3);
#endif
#endif
    }
#endif
#if TILE_NC == 3
    TILE_T16 a = LD_PACKED(TILE_P16, p), b = LD_PACKED(TILE_P16, p + 16);
    TILE_T16 c = LD_PACKED(TILE_P16, p + 32);
    return HEIGHT_FOLDED16(CH16_3(a, b, c, 0), CH16_3(a, b, c, 1), CH16_3(a, b, c, 2), 0.0f, 3);
#else
    TILE_T16 a = LD_PACKED(TILE_P16, p), b = LD_PACKED(TILE_P16, p + 16);
    TILE_T16 c = LD_PACKED(TILE_P16, p + 32), d = LD_PACKED(TILE_P16, p + 48);
    float16 v0 = CH16_4(a, b, c, d, 0, 4, 8, c), v1 = CH16_4(a, b, c, d, 1, 5, 9, d);
    float16 v2 = CH16_4(a, b, c, d, 2, 6, a, e), v3 = CH16_4(a, b, c, d, 3, 7, b, f);
    return HEIGHT_FOLDED16(v0, v1, v2, v3, 4);
#endif
#endif
}

#undef KERNELS_FOR_OUTPUT
#define KERNELS_FOR_OUTPUT(FILT, OUT, T) TILE_KERNEL(FILT, OUT, T, SOURCE)
#endif

#ifdef HN_OUTPUT
KERNELS_FOR_OUTPUT(HN_FILTER, HN_OUTPUT, OUTTYPE(HN_OUTPUT))
#else
KERNELS_FOR_FILTER(HN_FILTER)
#endif
