/* Lighting preview: a normal map on a lit, normal-mapped triangle mesh (quad, UV sphere, cube).
 *
 * Texture preparation (once per map, see heightnorm/preview/scene.py), one work-item per texel:
 *   normal_texture_*  packed or float normals -> 4 floats (s*x, sy*y, z, 0) per texel, where
 *                     (x, y, z) = scale * p + bias is 2p - 1 for packed maps (the normal before
 *                     its normalisation), s is the preview strength and sy = s, or -s for DirectX
 *                     maps (green down). Normalising the bilinear blend of these texels is exactly
 *                     "bilinear p, unpack normalize(2p - 1), negate y for DirectX, scale x and y
 *                     by the strength, normalise", since the blend is linear.
 *   albedo_texture_*  colour -> linear (r, g, b, 0) per texel (sRGB-decoded on request).
 *
 * Rendering (kernels preview_quad / preview_cube / preview_sphere): each work-item shades
 * PV_LANES horizontally adjacent pixels, as the lanes of float8 vectors. A perspective camera in
 * world space sits at (0, 0, eye_z) looking down -z; rays go into object space with the inverse
 * world matrix and hit the mesh:
 *   quad, cube  every triangle is tested (Moller-Trumbore, front faces), nearest hit wins;
 *   sphere      the ray's hit on the circumscribed unit sphere gives a first guess of the UV-grid
 *               cell; a few exact steps (ray against the cell's plane, then the cell's y band and
 *               longitude wedge) move to the cell the ray really enters, and the ray is then
 *               intersected with that cell's triangle. The polyhedron is convex, so a front-face
 *               hit inside the triangle is the visible point.
 * The hit triangle's vertex normals, tangents (xyz, w) and UVs are blended with the barycentric
 * weights; N goes to world space with the inverse-transpose matrix, T with the world matrix,
 * N is re-normalised, T = normalize(T - dot(T, N) N), B = w * cross(N, T), and the world normal
 * is normalize(TBN * normalize(sample)). Shading, in linear light, with L the unit direction to
 * the light and V the unit direction to the eye, H = normalize(L + V):
 *   rgb = albedo * ao * (ambient + (1 - ambient) * max(dot(n, L), 0))
 *       + specular * max(dot(n, H), 0)^shininess   (only where dot(n, L) > 0)
 * clamped to [0, 1], sRGB-encoded and rounded to 8 bits; misses get the background colour.
 *
 * Why explicit lanes: PoCL optimises a kernel before it builds the work-item loops, and its SLP
 * vectorizer then packs the x/y/z arithmetic of one work-item into 2- and 4-wide vectors, after
 * which the work-item loop no longer vectorizes (scalar code ran 5-7x slower here). Vector
 * types make the SIMD explicit on CPUs and are plain per-thread arithmetic on GPUs. Lanes that
 * miss (or lie past the image's right edge) compute on clamped, in-range indices and are masked.
 */
#include "common.h"

#if defined(__has_builtin)
#if __has_builtin(__builtin_sqrtf)
#define PV_SQRT(x) __builtin_sqrtf(x) /* an instruction, not a library call */
#endif
#endif
#ifndef PV_SQRT
#define PV_SQRT(x) sqrt(x)
#endif

/* Helpers must inline; plain `inline` is only a hint. */
#if defined(__clang__)
#define PV_INLINE inline __attribute__((always_inline))
#else
#define PV_INLINE inline
#endif

#if !defined(PV_LANES)
#error "PV_LANES: defined by the host (heightnorm/cl/constants.py)"
#endif
#if PV_LANES != 8
#error "PV_LANES: vf and vi are float8 and int8"
#endif
typedef float8 vf;
typedef int8 vi;
#define LANE_INDEX ((vi)(0, 1, 2, 3, 4, 5, 6, 7))
#if defined(__has_builtin)
#if __has_builtin(__builtin_convertvector)
#define VI_FROM_VF(x) __builtin_convertvector((x), vi)
#define VF_FROM_VI(x) __builtin_convertvector((x), vf)
#endif
#endif
#ifndef VI_FROM_VF
#define VI_FROM_VF(x) convert_int8(x)
#define VF_FROM_VI(x) convert_float8(x)
#endif
/* Per-lane loads (gathers) p[i.s0], ..., p[i.s7]. With clang on an AVX2 CPU (PoCL) they are
 * the hardware gather instruction, about twice as fast as eight loads; PoCL's CPU device has one
 * flat address space, so the __global pointer may pass through an integer. Elsewhere (GPUs,
 * other CPUs) they are eight plain loads. */
#define GATHER_AS(T, p, i)                                                                      \
    ((T)((p)[(i).s0], (p)[(i).s1], (p)[(i).s2], (p)[(i).s3], (p)[(i).s4], (p)[(i).s5],         \
         (p)[(i).s6], (p)[(i).s7]))
#if defined(__clang__) && defined(__AVX2__) && defined(__has_builtin)
#if __has_builtin(__builtin_ia32_gatherd_ps256) && __has_builtin(__builtin_ia32_gatherd_d256)
#define GATHER(p, i)                                                                            \
    __builtin_ia32_gatherd_ps256((vf)(0.0f), (const float *)(size_t)(p), (i),                   \
                                 as_float8((vi)(-1)), 4)
#define GATHER_I(p, i)                                                                          \
    as_int8(__builtin_ia32_gatherd_d256((vi)(0), (const int *)(size_t)(p), (i), (vi)(-1), 4))
#endif
#endif
#ifndef GATHER
#define GATHER(p, i) GATHER_AS(vf, p, i)
#define GATHER_I(p, i) GATHER_AS(vi, p, i)
#endif

/* Offsets into the `scene` array (floats): the layout is heightnorm/cl/constants.py's
 * SCENE_LAYOUT, which documents each entry, filled by heightnorm/preview/scene.py. */
#if !defined(SC_OBJECT) || !defined(SC_WORLD) || !defined(SC_NORMAL) || !defined(SC_EYE_OBJ) || \
    !defined(SC_EYE_Z) || !defined(SC_PIXEL) || !defined(SC_LIGHT) || !defined(SC_AMBIENT) || \
    !defined(SC_SPECULAR) || !defined(SC_SHININESS) || !defined(SC_BACKGROUND) || \
    !defined(SC_COUNT)
#error "SC_*: defined by the host (heightnorm/cl/constants.py)"
#endif

/* Slack on barycentric tests, so rays through a shared edge never fall between triangles. */
#define BARY_EPS 1e-5f
/* Most cell-walk steps for the sphere (each moves at most one ring and one segment; one or two
 * are the rule, more only at grazing angles on coarse meshes). */
#define SPHERE_MAX_STEPS 8

/* ---- scalar and lane-wise math ------------------------------------------------------------
 * One definition for float (suffix none) and vf (suffix v). No library calls: floor by
 * truncation, log2/exp2 by exponent bits and short series, so the texture kernels' work-item
 * loops vectorize and results are the same on every device (to the last few ulp). */
#define PV_MATH(SFX, F, I, AS_I, AS_F, TO_F, TO_I)                                              \
    /* floor(x) for |x| < 2^31 */                                                               \
    PV_INLINE F pv_floor##SFX(F x)                                                              \
    {                                                                                           \
        F t = TO_F(TO_I(x));                                                                    \
        return t > x ? t - (F)(1.0f) : t;                                                       \
    }                                                                                           \
    /* log2(x) for finite x > 0 (normal floats): exponent plus 2/ln2 atanh((m-1)/(m+1)) with  \
     * the mantissa m in [sqrt(1/2), sqrt(2)); the series to s^9 is good to ~1e-9. */          \
    PV_INLINE F pv_log2##SFX(F x)                                                               \
    {                                                                                           \
        I bits = AS_I(x);                                                                       \
        I e = ((bits >> 23) & 0xff) - 127;                                                      \
        F m = AS_F((bits & 0x007fffff) | 0x3f800000);                                           \
        I big = m > (F)(1.41421356f);                                                           \
        m = big ? m * 0.5f : m;                                                                 \
        e = big ? e + 1 : e;                                                                    \
        F s = (m - 1.0f) / (m + 1.0f);                                                          \
        F s2 = s * s;                                                                           \
        F series = s * (2.0f + s2 * (0.666666667f + s2 * (0.4f + s2 * (0.285714286f           \
                                                                      + s2 * 0.222222222f)))); \
        return TO_F(e) + series * 1.44269504f;                                                  \
    }                                                                                           \
    /* 2^y for y <= 0 (under 2^-126 flushes to 0): 2^round(y) times a degree-7 series of       \
     * e^(f ln 2), |f| <= 1/2, good to ~3e-9 relative. */                                       \
    PV_INLINE F pv_exp2##SFX(F y)                                                               \
    {                                                                                           \
        I tiny = y < (F)(-126.0f);                                                              \
        y = tiny ? (F)(-126.0f) : y;                                                            \
        F k = pv_floor##SFX(y + 0.5f);                                                          \
        F z = (y - k) * 0.693147181f;                                                           \
        F p = 1.0f + z * (1.0f + z * (0.5f + z * (0.166666667f + z * (0.0416666667f           \
              + z * (0.00833333333f + z * (0.00138888889f + z * 0.000198412698f))))));        \
        F scale = AS_F((TO_I(k) + 127) << 23);                                                  \
        return tiny ? (F)(0.0f) : p * scale;                                                    \
    }                                                                                           \
    /* x^y for x in [0, 1] and y > 0 (0 for x <= 0 and NaN). */                                 \
    PV_INLINE F pv_pow01##SFX(F x, F y)                                                         \
    {                                                                                           \
        I positive = x > (F)(1e-30f);                                                           \
        F r = pv_exp2##SFX(y * pv_log2##SFX(positive ? x : (F)(1.0f)));                         \
        return positive ? r : (F)(0.0f);                                                        \
    }                                                                                           \
    /* Clamp to [0, 1] (NaN to 0). */                                                           \
    PV_INLINE F pv_unit##SFX(F c)                                                               \
    {                                                                                           \
        c = c > (F)(0.0f) ? c : (F)(0.0f);                                                      \
        return c < (F)(1.0f) ? c : (F)(1.0f);                                                   \
    }                                                                                           \
    PV_INLINE F srgb_encode##SFX(F c)                                                           \
    {                                                                                           \
        c = pv_unit##SFX(c);                                                                    \
        F curve = 1.055f * pv_pow01##SFX(c, (F)(1.0f / 2.4f)) - 0.055f;                         \
        return c <= (F)(0.0031308f) ? 12.92f * c : curve;                                       \
    }                                                                                           \
    PV_INLINE F srgb_decode##SFX(F c)                                                           \
    {                                                                                           \
        c = pv_unit##SFX(c);                                                                    \
        F curve = pv_pow01##SFX((c + 0.055f) * (1.0f / 1.055f), (F)(2.4f));                     \
        return c <= (F)(0.04045f) ? c * (1.0f / 12.92f) : curve;                                \
    }

#define PV_SCALAR_TO_F(x) ((float)(x))
#define PV_SCALAR_TO_I(x) ((int)(x))
PV_MATH(, float, int, as_int, as_float, PV_SCALAR_TO_F, PV_SCALAR_TO_I)
PV_MATH(v, vf, vi, as_int8, as_float8, VF_FROM_VI, VI_FROM_VF)

/* ---- texture preparation ----------------------------------------------------------------- */

/* src: `channels` (2, 3 or 4) interleaved values per texel; a 2-channel map's z is rebuilt as
 * sqrt(1 - x^2 - y^2). dst: 4 floats per texel. */
#define NORMAL_TEXTURE_KERNEL(TN, T)                                                            \
    __kernel void normal_texture_##TN(__global const T *src, __global float *dst, int channels, \
                                      float scale, float bias, float sx, float sy)              \
    {                                                                                           \
        size_t i = get_global_id(0);                                                            \
        size_t b = i * (size_t)channels;                                                        \
        float x = (float)src[b] * scale + bias;                                                 \
        float y = (float)src[b + 1] * scale + bias;                                             \
        float z = (float)src[b + (channels > 2 ? 2 : 1)] * scale + bias;                        \
        float zz = 1.0f - x * x - y * y;                                                        \
        z = channels > 2 ? z : PV_SQRT(zz > 0.0f ? zz : 0.0f);                                     \
        dst[4 * i] = sx * x;                                                                    \
        dst[4 * i + 1] = sy * y;                                                                \
        dst[4 * i + 2] = z;                                                                     \
        dst[4 * i + 3] = 0.0f;                                                                  \
    }

/* src: 1 (grey), 2 (grey + alpha), 3 (RGB) or 4 (RGBA) channels; alpha is ignored. One
 * work-item per output float (4 per texel): decoding r, g and b in one work-item would be
 * packed into short vectors by PoCL's SLP pass, and the work-item loop would not vectorize. */
#define ALBEDO_TEXTURE_KERNEL(TN, T)                                                            \
    __kernel void albedo_texture_##TN(__global const T *src, __global float *dst, int channels, \
                                      float scale, int srgb)                                    \
    {                                                                                           \
        size_t o = get_global_id(0);                                                            \
        size_t i = o >> 2;                                                                      \
        int c = (int)(o & 3);                                                                   \
        int k = channels > 2 ? (c < 3 ? c : 0) : 0; /* grey: channel 0 for r, g and b */       \
        float value = (float)src[i * (size_t)channels + (size_t)k] * scale;                     \
        value = srgb ? srgb_decode(value) : value;                                              \
        dst[o] = c < 3 ? value : 0.0f;                                                          \
    }

NORMAL_TEXTURE_KERNEL(u8, uchar)
NORMAL_TEXTURE_KERNEL(u16, ushort)
NORMAL_TEXTURE_KERNEL(f32, float)
ALBEDO_TEXTURE_KERNEL(u8, uchar)
ALBEDO_TEXTURE_KERNEL(u16, ushort)
ALBEDO_TEXTURE_KERNEL(f32, float)

/* ---- lane-wise 3-vectors ------------------------------------------------------------------ */

typedef struct {
    vf x, y, z;
} v3;

PV_INLINE v3 v3_make(vf x, vf y, vf z)
{
    v3 r;
    r.x = x;
    r.y = y;
    r.z = z;
    return r;
}
PV_INLINE v3 v3_splat(float x, float y, float z) { return v3_make((vf)(x), (vf)(y), (vf)(z)); }
PV_INLINE v3 v_add(v3 a, v3 b) { return v3_make(a.x + b.x, a.y + b.y, a.z + b.z); }
PV_INLINE v3 v_sub(v3 a, v3 b) { return v3_make(a.x - b.x, a.y - b.y, a.z - b.z); }
PV_INLINE v3 v_scale(v3 a, vf s) { return v3_make(a.x * s, a.y * s, a.z * s); }
PV_INLINE vf v_dot(v3 a, v3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
PV_INLINE v3 v_cross(v3 a, v3 b)
{
    return v3_make(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
/* Unit vector along a; the zero vector stays zero. */
PV_INLINE v3 v_normalize(v3 a)
{
    vf l2 = v_dot(a, a);
    vi ok = l2 > (vf)(0.0f);
    vf inv = (vf)(1.0f) / sqrt(ok ? l2 : (vf)(1.0f));
    return v_scale(a, ok ? inv : (vf)(0.0f));
}
PV_INLINE v3 v_select(vi c, v3 a, v3 b)
{
    return v3_make(c ? a.x : b.x, c ? a.y : b.y, c ? a.z : b.z);
}
PV_INLINE v3 mat3_mul(__constant const float *m, v3 a)
{
    return v3_make(m[0] * a.x + m[1] * a.y + m[2] * a.z, m[3] * a.x + m[4] * a.y + m[5] * a.z,
                   m[6] * a.x + m[7] * a.y + m[8] * a.z);
}
PV_INLINE v3 load3(__global const float *p, int i)
{
    return v3_splat(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
}
/* All lanes equal: the work-item's pixels share a triangle or cell (the common case), so its
 * data is one load per value instead of a gather. Both paths load the same values. */
PV_INLINE int lanes_equal(vi a)
{
    vi e = a == (vi)(a.s0);
    return (e.s0 & e.s1 & e.s2 & e.s3 & e.s4 & e.s5 & e.s6 & e.s7) != 0;
}
PV_INLINE int any_lane(vi a)
{
    return (a.s0 | a.s1 | a.s2 | a.s3 | a.s4 | a.s5 | a.s6 | a.s7) != 0;
}
PV_INLINE vf fetch(__global const float *p, vi i, int uniform)
{
    vf r;
    if (uniform)
        r = (vf)(p[i.s0]);
    else
        r = GATHER(p, i);
    return r;
}
PV_INLINE vi fetch_i(__global const int *p, vi i, int uniform)
{
    vi r;
    if (uniform)
        r = (vi)(p[i.s0]);
    else
        r = GATHER_I(p, i);
    return r;
}
/* p[3i], p[3i+1], p[3i+2] per lane. */
PV_INLINE v3 fetch3(__global const float *p, vi i, int uniform)
{
    v3 r;
    if (uniform) {
        r = load3(p, i.s0);
    } else {
        vi b = 3 * i;
        r = v3_make(GATHER(p, b), GATHER(p, b + 1), GATHER(p, b + 2));
    }
    return r;
}
/* Lanes made safe to convert to integers: NaN, infinite or huge values become 0. */
PV_INLINE vf v_finite(vf x)
{
    vi ok = (x == x) & (x < (vf)(1e6f)) & (x > (vf)(-1e6f));
    return ok ? x : (vf)(0.0f);
}

/* ---- sampling ----------------------------------------------------------------------------- */

/* Bilinear, wrapping sample of a 4-float-per-texel texture at (u, v): u along the columns, v up
 * the rows (v = 1 is the top edge of row 0). Lerp form, so a constant texture samples exactly. */
PV_INLINE v3 sample_wrap(__global const float *tex, int w, int h, vf u, vf v)
{
    u = v_finite(u);
    v = v_finite(v);
    vf uf = u - pv_floorv(u);
    vf vfr = v - pv_floorv(v);
    vf x = uf * (float)w - 0.5f;
    vf y = (1.0f - vfr) * (float)h - 0.5f;
    vf xf = pv_floorv(x), yf = pv_floorv(y);
    vf fx = x - xf, fy = y - yf;
    vi x0 = VI_FROM_VF(xf), y0 = VI_FROM_VF(yf);
    x0 = x0 < 0 ? x0 + w : (x0 >= w ? x0 - w : x0);
    y0 = y0 < 0 ? y0 + h : (y0 >= h ? y0 - h : y0);
    vi x1 = x0 + 1 >= w ? (vi)(0) : x0 + 1;
    vi y1 = y0 + 1 >= h ? (vi)(0) : y0 + 1;
    vi i00 = 4 * (y0 * w + x0), i01 = 4 * (y0 * w + x1);
    vi i10 = 4 * (y1 * w + x0), i11 = 4 * (y1 * w + x1);
    vf c[3];
#pragma unroll
    for (int k = 0; k < 3; k++) {
        vf a = GATHER(tex, i00 + k), b = GATHER(tex, i01 + k);
        vf top = a + (b - a) * fx;
        a = GATHER(tex, i10 + k);
        b = GATHER(tex, i11 + k);
        vf bottom = a + (b - a) * fx;
        c[k] = top + (bottom - top) * fy;
    }
    return v3_make(c[0], c[1], c[2]);
}

/* ---- ray against triangles ---------------------------------------------------------------- */

/* Moller-Trumbore against the front side of (p0, p1, p2) (counter-clockwise seen from the ray's
 * origin). Returns -1 in lanes that hit at distance *t > 0 with weights (1 - *b1 - *b2, *b1,
 * *b2), 0 elsewhere. */
PV_INLINE vi ray_triangle(v3 o, v3 d, v3 p0, v3 p1, v3 p2, vf *t, vf *b1, vf *b2)
{
    v3 e1 = v_sub(p1, p0), e2 = v_sub(p2, p0);
    v3 pv = v_cross(d, e2);
    vf det = v_dot(e1, pv);
    vi front = det > (vf)(0.0f);
    vf inv = (vf)(1.0f) / (front ? det : (vf)(1.0f));
    v3 tv = v_sub(o, p0);
    vf u = v_dot(tv, pv) * inv;
    v3 qv = v_cross(tv, e1);
    vf v = v_dot(d, qv) * inv;
    *t = v_dot(e2, qv) * inv;
    *b1 = u;
    *b2 = v;
    return front & (u >= (vf)(-BARY_EPS)) & (v >= (vf)(-BARY_EPS))
           & (u + v <= (vf)(1.0f + BARY_EPS)) & (*t > (vf)(0.0f));
}

/* ---- camera, shading and output (shared by every shape) ------------------------------------ */

#define PREVIEW_ARGS                                                                            \
    __global uchar *out, int width, int height, __constant const float *scene,                 \
        __global const float *normal_tex, int normal_w, int normal_h,                           \
        __global const float *albedo_tex, int albedo_w, int albedo_h,                           \
        __global const float *occlusion_tex, int occlusion_w, int occlusion_h,                  \
        __global const float *positions, __global const float *normals,                         \
        __global const float *tangents, __global const float *uvs,                              \
        __global const int *triangles, int rings, int segments

/* Unit world-space ray directions through this work-item's pixels, and the rays in object
 * space. Pixel centres: x = (2 px + 1 - width) * pixel, y = (height - 2 py - 1) * pixel. */
#define CAMERA_RAYS                                                                             \
    int px0 = PV_LANES * (int)get_global_id(0), py = get_global_id(1);                         \
    float pixel = scene[SC_PIXEL];                                                              \
    vf sx = (VF_FROM_VI(2 * (px0 + LANE_INDEX) + 1) - (float)width) * pixel;                   \
    float sy = ((float)height - (float)(2 * py + 1)) * pixel;                                   \
    v3 dir = v_normalize(v3_make(sx, (vf)(sy), (vf)(-1.0f)));                                  \
    v3 ro = v3_splat(scene[SC_EYE_OBJ], scene[SC_EYE_OBJ + 1], scene[SC_EYE_OBJ + 2]);          \
    v3 rd = mat3_mul(scene + SC_OBJECT, dir);

#define STORE_LANE(L, S)                                                                        \
    if (px0 + L < width) {                                                                      \
        size_t o = 3 * (row + (size_t)(px0 + L));                                               \
        out[o] = (uchar)r.S;                                                                    \
        out[o + 1] = (uchar)g.S;                                                                \
        out[o + 2] = (uchar)b.S;                                                                \
    }

/* Shade the hits (triangle `tri`, weights b1, b2 per lane) and write the pixels. */
PV_INLINE void shade_and_store(__global uchar *out, int width, int px0, int py,
                               __constant const float *scene, vi hit, vi tri, vf b1, vf b2,
                               v3 dir, __global const float *normal_tex, int normal_w,
                               int normal_h, __global const float *albedo_tex, int albedo_w,
                               int albedo_h, __global const float *occlusion_tex,
                               int occlusion_w, int occlusion_h, __global const float *normals,
                               __global const float *tangents, __global const float *uvs,
                               __global const int *triangles)
{
    /* Misses take a hit lane's triangle (any valid index does), keeping the lanes uniform. */
    tri = hit ? tri : (vi)(hit.s0 ? tri.s0 : tri.s7);
    tri = tri < 0 ? (vi)(0) : tri;
    b1 = hit ? b1 : (vf)(0.0f);
    b2 = hit ? b2 : (vf)(0.0f);
    int same = lanes_equal(tri);
    vi t3 = 3 * tri;
    vi i0 = fetch_i(triangles, t3, same), i1 = fetch_i(triangles, t3 + 1, same);
    vi i2 = fetch_i(triangles, t3 + 2, same);
    vf b0 = 1.0f - b1 - b2;
    /* Interpolated vertex attributes. */
    v3 n = v_add(v_add(v_scale(fetch3(normals, i0, same), b0),
                       v_scale(fetch3(normals, i1, same), b1)),
                 v_scale(fetch3(normals, i2, same), b2));
    vi j0 = 4 * i0, j1 = 4 * i1, j2 = 4 * i2;
#define BLEND(p, a, b, c, k)                                                                    \
    (b0 * fetch(p, (a) + k, same) + b1 * fetch(p, (b) + k, same) + b2 * fetch(p, (c) + k, same))
    v3 t = v3_make(BLEND(tangents, j0, j1, j2, 0), BLEND(tangents, j0, j1, j2, 1),
                   BLEND(tangents, j0, j1, j2, 2));
    vf w = BLEND(tangents, j0, j1, j2, 3);
    vi k0 = 2 * i0, k1 = 2 * i1, k2 = 2 * i2;
    vf u = BLEND(uvs, k0, k1, k2, 0);
    vf v = BLEND(uvs, k0, k1, k2, 1);
#undef BLEND
    /* Tangent frame in world space. */
    n = v_normalize(mat3_mul(scene + SC_NORMAL, n));
    t = mat3_mul(scene + SC_WORLD, t);
    t = v_normalize(v_sub(t, v_scale(n, v_dot(t, n))));
    v3 bt = v_scale(v_cross(n, t), w < (vf)(0.0f) ? (vf)(-1.0f) : (vf)(1.0f));
    /* Normal map sample (already scaled by the strength) to a unit tangent-space normal. */
    v3 m = sample_wrap(normal_tex, normal_w, normal_h, u, v);
    vf l2 = v_dot(m, m);
    vi some = l2 > (vf)(0.0f);
    m = v_select(some, v_scale(m, (vf)(1.0f) / sqrt(some ? l2 : (vf)(1.0f))),
                 v3_splat(0.0f, 0.0f, 1.0f));
    v3 nw = v_normalize(v_add(v_add(v_scale(t, m.x), v_scale(bt, m.y)), v_scale(n, m.z)));
    /* Lighting. */
    v3 l = v3_splat(scene[SC_LIGHT], scene[SC_LIGHT + 1], scene[SC_LIGHT + 2]);
    v3 hv = v_normalize(v_sub(l, dir));
    vf ndl = v_dot(nw, l);
    vf ndh = v_dot(nw, hv);
    vi lit = ndl > (vf)(0.0f);
    float ambient = scene[SC_AMBIENT];
    vf diffuse = ambient + (1.0f - ambient) * (lit ? ndl : (vf)(0.0f));
    vf spec = scene[SC_SPECULAR] * pv_pow01v(ndh, (vf)(scene[SC_SHININESS]));
    spec = lit ? spec : (vf)(0.0f);
    v3 albedo = sample_wrap(albedo_tex, albedo_w, albedo_h, u, v);
    /* Ambient occlusion (1 = open; a 1x1 texture of 1 when none is given) darkens the
     * ambient and diffuse light. */
    diffuse = diffuse * sample_wrap(occlusion_tex, occlusion_w, occlusion_h, u, v).x;
    vi r = VI_FROM_VF(srgb_encodev(albedo.x * diffuse + spec) * 255.0f + 0.5f);
    vi g = VI_FROM_VF(srgb_encodev(albedo.y * diffuse + spec) * 255.0f + 0.5f);
    vi b = VI_FROM_VF(srgb_encodev(albedo.z * diffuse + spec) * 255.0f + 0.5f);
    r = hit ? r : (vi)((int)scene[SC_BACKGROUND]);
    g = hit ? g : (vi)((int)scene[SC_BACKGROUND + 1]);
    b = hit ? b : (vi)((int)scene[SC_BACKGROUND + 2]);
    size_t row = (size_t)py * (size_t)width;
    STORE_LANE(0, s0)
    STORE_LANE(1, s1)
    STORE_LANE(2, s2)
    STORE_LANE(3, s3)
    STORE_LANE(4, s4)
    STORE_LANE(5, s5)
    STORE_LANE(6, s6)
    STORE_LANE(7, s7)
}

#define SHADE                                                                                   \
    shade_and_store(out, width, px0, py, scene, hit, tri, b1, b2, dir, normal_tex, normal_w,   \
                    normal_h, albedo_tex, albedo_w, albedo_h, occlusion_tex, occlusion_w,      \
                    occlusion_h, normals, tangents, uvs, triangles)

/* ---- shapes ------------------------------------------------------------------------------- */

/* Every triangle tested (the same triangle for every lane, so its vertices are plain loads),
 * except those whose front side faces away from the eye: every ray from the eye sees their
 * back, which ray_triangle rejects anyway. */
#define BRUTE_FORCE_KERNEL(NAME, NTRI)                                                          \
    __kernel void preview_##NAME(PREVIEW_ARGS)                                                  \
    {                                                                                           \
        CAMERA_RAYS                                                                             \
        vi hit = (vi)(0), tri = (vi)(0);                                                        \
        vf best = (vf)(INFINITY), b1 = (vf)(0.0f), b2 = (vf)(0.0f);                             \
        float ex = scene[SC_EYE_OBJ], ey = scene[SC_EYE_OBJ + 1], ez = scene[SC_EYE_OBJ + 2];  \
        for (int k = 0; k < NTRI; k++) {                                                        \
            int a = 3 * triangles[3 * k], b = 3 * triangles[3 * k + 1];                         \
            int c = 3 * triangles[3 * k + 2];                                                   \
            float ux = positions[b] - positions[a], uy = positions[b + 1] - positions[a + 1];   \
            float uz = positions[b + 2] - positions[a + 2];                                     \
            float wx = positions[c] - positions[a], wy = positions[c + 1] - positions[a + 1];   \
            float wz = positions[c + 2] - positions[a + 2];                                     \
            float facing = (uy * wz - uz * wy) * (ex - positions[a])                            \
                           + (uz * wx - ux * wz) * (ey - positions[a + 1])                      \
                           + (ux * wy - uy * wx) * (ez - positions[a + 2]);                     \
            if (facing <= 0.0f)                                                                 \
                continue;                                                                       \
            v3 p0 = load3(positions, triangles[3 * k]);                                         \
            v3 p1 = load3(positions, triangles[3 * k + 1]);                                     \
            v3 p2 = load3(positions, triangles[3 * k + 2]);                                     \
            vf tk, u, v;                                                                        \
            vi ok = ray_triangle(ro, rd, p0, p1, p2, &tk, &u, &v) & (tk < best);                \
            best = ok ? tk : best;                                                              \
            tri = ok ? (vi)(k) : tri;                                                           \
            b1 = ok ? u : b1;                                                                   \
            b2 = ok ? v : b2;                                                                   \
            hit |= ok;                                                                          \
        }                                                                                       \
        SHADE;                                                                                  \
    }

BRUTE_FORCE_KERNEL(quad, 2)
BRUTE_FORCE_KERNEL(cube, 12)

/* atan2(y, x) to ~1e-5 rad and acos(x) to ~7e-5 rad: only first guesses of the sphere cell. */
PV_INLINE vf approx_atan2(vf y, vf x)
{
    vf ax = x < (vf)(0.0f) ? -x : x, ay = y < (vf)(0.0f) ? -y : y;
    vi steep = ay > ax;
    vf hi = steep ? ay : ax, lo = steep ? ax : ay;
    vf a = lo / (hi > (vf)(0.0f) ? hi : (vf)(1.0f));
    vf s = a * a;
    vf r = ((-0.0464964749f * s + 0.15931422f) * s - 0.327622764f) * s * a + a;
    r = steep ? 1.57079633f - r : r;
    r = x < (vf)(0.0f) ? 3.14159265f - r : r;
    return y < (vf)(0.0f) ? -r : r;
}
PV_INLINE vf approx_acos(vf x)
{
    vf ax = x < (vf)(0.0f) ? -x : x;
    ax = ax < (vf)(1.0f) ? ax : (vf)(1.0f);
    vf r = sqrt(1.0f - ax) * (1.5707288f + ax * (-0.2121144f + ax * (0.0742610f
                                                                     - 0.0187293f * ax)));
    return x < (vf)(0.0f) ? 3.14159265f - r : r;
}

/* Index of cell (r, s)'s triangle in heightnorm.mesh.primitives.sphere_mesh's list (see
 * sphere_triangle_index there); `second` picks the second triangle of a two-triangle cell. */
PV_INLINE vi sphere_triangle(vi r, vi s, int second, int rings, int segments)
{
    vi mid = segments + 2 * ((r - 1) * segments + s) + second;
    vi last = segments + 2 * (rings - 2) * segments + s;
    return r == 0 ? s : (r == rings - 1 ? last : mid);
}

__kernel void preview_sphere(PREVIEW_ARGS)
{
    CAMERA_RAYS
    /* Circumscribed unit sphere: the mesh lies inside it, so a miss here misses the mesh. */
    vf qa = v_dot(rd, rd), qb = v_dot(ro, rd), qc = v_dot(ro, ro) - 1.0f;
    vf disc = qb * qb - qa * qc;
    vi hit = disc >= (vf)(0.0f);
    vf ts = (-qb - sqrt(hit ? disc : (vf)(0.0f))) / qa;
    v3 p = v_add(ro, v_scale(rd, ts));
    /* First guess of the cell from the sphere point's angles (longitude phi = -pi at j = 0). */
    vf theta = approx_acos(p.y);
    vf phi = approx_atan2(p.x, p.z);
    vi r = VI_FROM_VF(v_finite(theta * ((float)rings / 3.14159265f)));
    vi s = VI_FROM_VF(v_finite((phi + 3.14159265f) * ((float)segments / 6.28318531f)));
    r = r < 0 ? (vi)(0) : (r >= rings ? (vi)(rings - 1) : r);
    s = s < 0 ? (vi)(0) : (s >= segments ? (vi)(segments - 1) : s);
    int stride = segments + 1; /* vertex (i, j) is i * stride + j */
    /* Walk to the cell holding the ray's hit on the polyhedron. A surface point of cell (r, s)
     * lies between the y of rings r and r + 1 and between the meridian planes through columns
     * s and s + 1; move one cell toward wherever the ray meets the current cell's plane. */
    for (int step = 0; step < SPHERE_MAX_STEPS; step++) {
        vi v00 = r * stride + s;
        int same = lanes_equal(v00);
        v3 c00 = fetch3(positions, v00, same), c01 = fetch3(positions, v00 + 1, same);
        v3 c10 = fetch3(positions, v00 + stride, same);
        v3 c11 = fetch3(positions, v00 + stride + 1, same);
        v3 third = v_select(r == rings - 1, c01, c11); /* the south cap's c11 is the pole */
        v3 pn = v_cross(v_sub(c10, c00), v_sub(third, c00));
        vf den = v_dot(rd, pn);
        vf tp = v_dot(v_sub(c00, ro), pn) / (den != (vf)(0.0f) ? den : (vf)(1.0f));
        v3 q = v_add(ro, v_scale(rd, tp));
        /* Meridians through a vertex off the axis (ring 1 for the north cap). */
        vi cap = r == 0;
        v3 m0 = v_select(cap, c10, c00), m1 = v_select(cap, c11, c01);
        vi west = q.x * m0.z - q.z * m0.x < (vf)(0.0f); /* west of column s */
        vi east = q.x * m1.z - q.z * m1.x > (vf)(0.0f); /* east of column s + 1 */
        vi ns = west ? s - 1 : (east ? s + 1 : s);
        ns = ns < 0 ? (vi)(segments - 1) : (ns >= segments ? (vi)(0) : ns);
        vi nr = q.y > c00.y ? r - 1 : (q.y < c10.y ? r + 1 : r);
        nr = nr < 0 ? (vi)(0) : (nr >= rings ? (vi)(rings - 1) : nr);
        vi moved = (nr != r) | (ns != s);
        r = nr;
        s = ns;
        if (!any_lane(moved & hit))
            break; /* every lane's plane hit lies in its cell */
    }
    /* Intersect the cell's triangles: the first, and for a two-triangle cell the second when
     * the hit lies beyond the diagonal (the first's weight of its second vertex < 0). */
    vi tri_a = sphere_triangle(r, s, 0, rings, segments);
    vi tri_b = sphere_triangle(r, s, 1, rings, segments);
    vi ta = 3 * tri_a, tb = 3 * tri_b;
    int same_a = lanes_equal(ta), same_b = lanes_equal(tb);
    vf t0, u0, v0, t1, u1, v1;
    vi hit_a = ray_triangle(ro, rd, fetch3(positions, fetch_i(triangles, ta, same_a), same_a),
                            fetch3(positions, fetch_i(triangles, ta + 1, same_a), same_a),
                            fetch3(positions, fetch_i(triangles, ta + 2, same_a), same_a),
                            &t0, &u0, &v0);
    vi hit_b = ray_triangle(ro, rd, fetch3(positions, fetch_i(triangles, tb, same_b), same_b),
                            fetch3(positions, fetch_i(triangles, tb + 1, same_b), same_b),
                            fetch3(positions, fetch_i(triangles, tb + 2, same_b), same_b),
                            &t1, &u1, &v1);
    vi two = (r > 0) & (r < rings - 1);
    vi use_b = two & hit_b & (~hit_a | (u0 < (vf)(0.0f)));
    hit = hit & (hit_a | use_b);
    vi tri = use_b ? tri_b : tri_a;
    vf b1 = use_b ? u1 : u0, b2 = use_b ? v1 : v0;
    SHADE;
}
