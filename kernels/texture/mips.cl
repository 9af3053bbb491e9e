/* One mip level of a normal map: the 2x2 box mean of unit vectors, renormalised.
 *
 * src: (height, width, 3) float32 unit normals; dst: (out_height, out_width, 3). Along each
 * axis the size halves exactly (width == 2 * out_width) or is already 1 (width == out_width ==
 * 1); heightnorm/texture/mips.py takes odd sizes and the Kaiser filter itself. The four texels
 * are summed and normalised (equal weights need no division); a sum (0, 0, z > 0) gives exactly
 * (0, 0, 1), so flat stays flat, and a zero sum gives (0, 0, 1) too.
 */
#include "common.h"

#if !defined(MIP_LANES)
#error "MIP_LANES: defined by the host (heightnorm/cl/constants.py)"
#elif MIP_LANES != 8
#error "MIP_LANES: defined by the host (heightnorm/cl/constants.py), written out for 8 lanes"
#endif
typedef float8 mip_lanes;

/* 8 texels' (x, y, z) from lanes to 24 consecutive floats: three 8-float stores (24 scalar
 * stores were a quarter of normalise_normals' time, 8.0 -> 6.1 ms at 2048^2) */
inline __attribute__((always_inline)) void store_interleaved(__global float *o, mip_lanes x,
                                                            mip_lanes y, mip_lanes z)
{
    vstore8((float8)(x.s0, y.s0, z.s0, x.s1, y.s1, z.s1, x.s2, y.s2), 0, o);
    vstore8((float8)(z.s2, x.s3, y.s3, z.s3, x.s4, y.s4, z.s4, x.s5), 1, o);
    vstore8((float8)(y.s5, z.s5, x.s6, y.s6, z.s6, x.s7, y.s7, z.s7), 2, o);
}

/* The four source texels (flat indices) of output texel (x, y), clamped inside. */
inline void box_sources(int x, int y, int width, int height, int out_width, int out_height,
                        size_t *a, size_t *b, size_t *c, size_t *d)
{
    int inside = x < out_width && y < out_height;
    int xs = inside ? x : 0;
    int ys = inside ? y : 0;
    int sx = width == out_width ? 0 : 1;
    int sy = height == out_height ? 0 : 1;
    size_t r0 = (size_t)(ys << sy) * width;
    size_t r1 = (size_t)((ys << sy) + sy) * width;
    size_t c0 = (size_t)(xs << sx);
    size_t c1 = c0 + sx;
    *a = r0 + c0;
    *b = r0 + c1;
    *c = r1 + c0;
    *d = r1 + c1;
}

/* Stores the sum (nx, ny, nz) of four unit normals, renormalised, as output texel (x, y). */
inline void store_box(__global float *dst, int x, int y, int out_width, int out_height,
                      float nx, float ny, float nz)
{
    float l2 = nx * nx + ny * ny + nz * nz;
    float len = HN_SQRT1(l2);
    int flat = nx == 0.0f && ny == 0.0f;
    float inv = len > 0.0f ? 1.0f / len : 0.0f;
    float ox = flat ? 0.0f : nx * inv;
    float oy = flat ? 0.0f : ny * inv;
    float oz = flat ? (nz < 0.0f ? -1.0f : 1.0f) : nz * inv;
    if (x < out_width && y < out_height) {
        size_t o = ((size_t)y * out_width + x) * 3;
        dst[o] = ox;
        dst[o + 1] = oy;
        dst[o + 2] = oz;
    }
}

/* store_box of 8 adjacent output texels at o, one per lane (all inside the level) */
inline __attribute__((always_inline)) void store_box8(__global float *o, mip_lanes nx,
                                                     mip_lanes ny, mip_lanes nz)
{
    mip_lanes l2 = nx * nx + ny * ny + nz * nz;
    mip_lanes len = (mip_lanes)(HN_SQRT1(l2.s0), HN_SQRT1(l2.s1), HN_SQRT1(l2.s2),
                                HN_SQRT1(l2.s3), HN_SQRT1(l2.s4), HN_SQRT1(l2.s5),
                                HN_SQRT1(l2.s6), HN_SQRT1(l2.s7));
    int8 flat = nx == 0.0f && ny == 0.0f;
    mip_lanes inv = len > 0.0f ? 1.0f / len : (mip_lanes)(0.0f);
    mip_lanes ox = flat ? (mip_lanes)(0.0f) : nx * inv;
    mip_lanes oy = flat ? (mip_lanes)(0.0f) : ny * inv;
    mip_lanes oz = flat ? (nz < 0.0f ? (mip_lanes)(-1.0f) : (mip_lanes)(1.0f)) : nz * inv;
    store_interleaved(o, ox, oy, oz);
}

/* Each work-item computes MIP_LANES (8) horizontally adjacent output texels of row y, one per
 * float8 lane: the same operations as texel by texel (the same bits), the square root and
 * division as vector operations and the stores as three 8-float stores (one texel per
 * work-item: 5.0 ms for a 2048^2 map's first level, against 3.4). */
__kernel void mip_box(__global const float *src, __global float *dst, int width, int height,
                      int out_width, int out_height)
{
    int x0 = get_global_id(0) * MIP_LANES;
    int y = get_global_id(1);
    if (x0 + MIP_LANES <= out_width && y < out_height && width == 2 * out_width) {
        int sy = height == out_height ? 0 : 1;
        __global const float *r0 = src + ((size_t)(y << sy) * width + 2 * x0) * 3;
        __global const float *r1 = src + ((size_t)((y << sy) + sy) * width + 2 * x0) * 3;
        mip_lanes n[3];
        for (int ch = 0; ch < 3; ch++) {
            /* lane k: texels 2k and 2k + 1 of both rows, summed as in store_box's caller */
            mip_lanes a = (mip_lanes)(r0[ch], r0[ch + 6], r0[ch + 12], r0[ch + 18], r0[ch + 24],
                                      r0[ch + 30], r0[ch + 36], r0[ch + 42]);
            mip_lanes b = (mip_lanes)(r0[ch + 3], r0[ch + 9], r0[ch + 15], r0[ch + 21],
                                      r0[ch + 27], r0[ch + 33], r0[ch + 39], r0[ch + 45]);
            mip_lanes c = (mip_lanes)(r1[ch], r1[ch + 6], r1[ch + 12], r1[ch + 18], r1[ch + 24],
                                      r1[ch + 30], r1[ch + 36], r1[ch + 42]);
            mip_lanes d = (mip_lanes)(r1[ch + 3], r1[ch + 9], r1[ch + 15], r1[ch + 21],
                                      r1[ch + 27], r1[ch + 33], r1[ch + 39], r1[ch + 45]);
            n[ch] = (a + b) + (c + d);
        }
        store_box8(dst + ((size_t)y * out_width + x0) * 3, n[0], n[1], n[2]);
        return;
    }
    /* the last work-items of a row, and 1-texel-wide levels: texel by texel */
    for (int k = 0; k < MIP_LANES; k++) {
        int x = x0 + k;
        size_t a, b, c, d;
        box_sources(x, y, width, height, out_width, out_height, &a, &b, &c, &d);
        a *= 3; b *= 3; c *= 3; d *= 3;
        float nx = (src[a] + src[b]) + (src[c] + src[d]);
        float ny = (src[a + 1] + src[b + 1]) + (src[c + 1] + src[d + 1]);
        float nz = (src[a + 2] + src[b + 2]) + (src[c + 2] + src[d + 2]);
        store_box(dst, x, y, out_width, out_height, nx, ny, nz);
    }
}

#ifdef SRC_T
/* normalize(p * scale - 1) of the packed texel at src[s]; a zero vector gives (0, 0, 1) */
inline float3 unpacked(__global const SRC_T *src, size_t s, float scale)
{
    float nx = (float)src[s] * scale - 1.0f;
    float ny = (float)src[s + 1] * scale - 1.0f;
    float nz = (float)src[s + 2] * scale - 1.0f;
    float l2 = nx * nx + ny * ny + nz * nz;
    float len = HN_SQRT1(l2);
    int zero = !(len > 0.0f);
    float inv = zero ? 0.0f : 1.0f / len;
    return (float3)(nx * inv, ny * inv, zero ? 1.0f : nz * inv);
}

/* mip_box of the unit normals of a packed map (unpack_normals, then mip_box, in one pass: the
 * same values, without writing and reading back the full-size float level). Each work-item
 * computes MIP_LANES (8) horizontally adjacent output texels of row y, one per float8 lane, so
 * the square roots and divisions of the 32 unpacked texels run as vector operations (a texel
 * per work-item left them scalar: 12.5 ms for a 2048^2 map's first level, 5x this). */
/* the texel at flat index i + k * step of every lane k, as floats */
#define MIP_GATHER(p, i, step)                                                                  \
    ((mip_lanes)((float)(p)[(i)], (float)(p)[(i) + (step)], (float)(p)[(i) + 2 * (step)],       \
                 (float)(p)[(i) + 3 * (step)], (float)(p)[(i) + 4 * (step)],                    \
                 (float)(p)[(i) + 5 * (step)], (float)(p)[(i) + 6 * (step)],                    \
                 (float)(p)[(i) + 7 * (step)]))

/* unpacked() of the texels at s, s + step, ... (8 lanes) */
/* An 8-bit texel's three channels in one unaligned uint load (it may reach past the texel,
 * so the caller keeps it inside the buffer): a third of the loads of gathering each channel,
 * 5.4 -> 4.6 ms for a 2048^2 map's first level. 16-bit texels gather each channel (ulong
 * words measured slower, 6.1 ms). */
typedef struct __attribute__((packed)) { uint v; } hn_word_p;
#define WORD(p) (((__global const hn_word_p *)(p))->v)
#define CHANNEL8(w, c) __builtin_convertvector(((w) >> (8u * (c))) & 0xFFu, mip_lanes)

inline __attribute__((always_inline)) void unpacked8(__global const SRC_T *src, size_t s,
                                                    size_t step, float scale, mip_lanes *ox,
                                                    mip_lanes *oy, mip_lanes *oz)
{
    __global const SRC_T *p = src + s;
    mip_lanes nx, ny, nz;
    if (sizeof(SRC_T) == 1) {
        uint8 w = (uint8)(WORD(p), WORD(p + step), WORD(p + 2 * step), WORD(p + 3 * step),
                          WORD(p + 4 * step), WORD(p + 5 * step), WORD(p + 6 * step),
                          WORD(p + 7 * step));
        nx = CHANNEL8(w, 0) * scale - 1.0f;
        ny = CHANNEL8(w, 1) * scale - 1.0f;
        nz = CHANNEL8(w, 2) * scale - 1.0f;
    } else {
        nx = MIP_GATHER(src, s, step) * scale - 1.0f;
        ny = MIP_GATHER(src, s + 1, step) * scale - 1.0f;
        nz = MIP_GATHER(src, s + 2, step) * scale - 1.0f;
    }
    mip_lanes l2 = nx * nx + ny * ny + nz * nz;
    mip_lanes len = (mip_lanes)(HN_SQRT1(l2.s0), HN_SQRT1(l2.s1), HN_SQRT1(l2.s2),
                                HN_SQRT1(l2.s3), HN_SQRT1(l2.s4), HN_SQRT1(l2.s5),
                                HN_SQRT1(l2.s6), HN_SQRT1(l2.s7));
    int8 zero = !(len > 0.0f);
    mip_lanes inv = zero ? (mip_lanes)(0.0f) : 1.0f / len;
    *ox = nx * inv;
    *oy = ny * inv;
    *oz = zero ? (mip_lanes)(1.0f) : nz * inv;
}

__kernel void mip_box_packed(__global const SRC_T *src, __global float *dst, int width,
                             int height, int channels, float scale, int out_width,
                             int out_height)
{
    int x0 = get_global_id(0) * MIP_LANES;
    int y = get_global_id(1);
    /* the word loads stay inside the buffer: the last texel read starts at least 4 elements
     * before its end */
    size_t last = (((size_t)(height == out_height ? y : 2 * y + 1) * width + 2 * x0 + 15) *
                   channels);
    if (x0 + MIP_LANES <= out_width && y < out_height && width == 2 * out_width
        && last + 4 <= (size_t)width * height * channels) {
        int sy = height == out_height ? 0 : 1;
        size_t r0 = (size_t)(y << sy) * width, r1 = (size_t)((y << sy) + sy) * width;
        size_t step = (size_t)2 * channels;
        mip_lanes ax, ay, az, bx, by, bz, cx, cy, cz, dx, dy, dz;
        unpacked8(src, (r0 + 2 * x0) * channels, step, scale, &ax, &ay, &az);
        unpacked8(src, (r0 + 2 * x0 + 1) * channels, step, scale, &bx, &by, &bz);
        unpacked8(src, (r1 + 2 * x0) * channels, step, scale, &cx, &cy, &cz);
        unpacked8(src, (r1 + 2 * x0 + 1) * channels, step, scale, &dx, &dy, &dz);
        /* store_box, lane by lane, of the sums in mip_box's order */
        store_box8(dst + ((size_t)y * out_width + x0) * 3, (ax + bx) + (cx + dx),
                   (ay + by) + (cy + dy), (az + bz) + (cz + dz));
        return;
    }
    /* the last work-items of a row, and 1-texel-wide levels: texel by texel */
    for (int k = 0; k < MIP_LANES; k++) {
        int x = x0 + k;
        size_t ia, ib, ic, id;
        box_sources(x, y, width, height, out_width, out_height, &ia, &ib, &ic, &id);
        float3 a = unpacked(src, ia * channels, scale);
        float3 b = unpacked(src, ib * channels, scale);
        float3 c = unpacked(src, ic * channels, scale);
        float3 d = unpacked(src, id * channels, scale);
        store_box(dst, x, y, out_width, out_height, (a.x + b.x) + (c.x + d.x),
                  (a.y + b.y) + (c.y + d.y), (a.z + b.z) + (c.z + d.z));
    }
}
#endif

/* Unit normals from a packed integer map (uchar or ushort, CHANNELS >= 3 per texel):
 * normalize(p * scale - 1) with scale = 2 / max, as heightnorm.unpack_normals; a zero vector
 * gives (0, 0, 1). SRC_T is a build-time define (the program without it has mip_box only). */
#ifdef SRC_T
__kernel void unpack_normals(__global const SRC_T *src, __global float *dst, int texels,
                             int channels, float scale)
{
    int i = get_global_id(0);
    int inside = i < texels;
    float3 n = unpacked(src, (size_t)(inside ? i : 0) * channels, scale);
    if (inside) {
        size_t o = (size_t)i * 3;
        dst[o] = n.x;
        dst[o + 1] = n.y;
        dst[o + 2] = n.z;
    }
}
#endif

/* Unit normals from float normals (texels * 3 floats): v / |v| with |v| = sqrt((x x + y y) + z z),
 * each operation rounded once, as heightnorm.texture.mips.as_unit_normals computes it in numpy
 * (the same bits where division and square root are correctly rounded, as on CPUs); a zero
 * vector gives (0, 0, 1). Each work-item normalises MIP_LANES (8) texels in float8 lanes (the
 * square root and the three divisions as vector operations: 3x one texel per work-item).
 * A texel with a NaN or infinite component sets nonfinite[0] to 1 (the host's check, in the
 * same pass: numpy's isfinite over the array cost half as much as this kernel). */
__kernel void normalise_normals(__global const float *src, __global float *dst, int texels,
                                __global int *nonfinite)
{
    int first = get_global_id(0) * MIP_LANES;
    if (first + MIP_LANES <= texels) {
        __global const float *p = src + (size_t)first * 3;
        float8 x = (float8)(p[0], p[3], p[6], p[9], p[12], p[15], p[18], p[21]);
        float8 y = (float8)(p[1], p[4], p[7], p[10], p[13], p[16], p[19], p[22]);
        float8 z = (float8)(p[2], p[5], p[8], p[11], p[14], p[17], p[20], p[23]);
        /* v - v is 0 for finite v, NaN otherwise */
        float8 f = (x - x) + (y - y) + (z - z);
        int8 bad = f != 0.0f;
        if (bad.s0 | bad.s1 | bad.s2 | bad.s3 | bad.s4 | bad.s5 | bad.s6 | bad.s7)
            nonfinite[0] = 1;
        float8 l2 = x * x + y * y + z * z;
        float8 len = (float8)(HN_SQRT1(l2.s0), HN_SQRT1(l2.s1), HN_SQRT1(l2.s2),
                              HN_SQRT1(l2.s3), HN_SQRT1(l2.s4), HN_SQRT1(l2.s5),
                              HN_SQRT1(l2.s6), HN_SQRT1(l2.s7));
        int8 zero = len == 0.0f;
        float8 d = zero ? (float8)(1.0f) : len;
        float8 ox = zero ? (float8)(0.0f) : x / d;
        float8 oy = zero ? (float8)(0.0f) : y / d;
        float8 oz = zero ? (float8)(1.0f) : z / d;
        store_interleaved(dst + (size_t)first * 3, ox, oy, oz);
        return;
    }
    for (int i = first; i < first + MIP_LANES && i < texels; i++) {
        size_t s = (size_t)i * 3;
        float x = src[s], y = src[s + 1], z = src[s + 2];
        if ((x - x) + (y - y) + (z - z) != 0.0f)
            nonfinite[0] = 1;
        float len = HN_SQRT1(x * x + y * y + z * z);
        int zero = len == 0.0f;
        float d = zero ? 1.0f : len;
        dst[s] = zero ? 0.0f : x / d;
        dst[s + 1] = zero ? 0.0f : y / d;
        dst[s + 2] = zero ? 1.0f : z / d;
    }
}
