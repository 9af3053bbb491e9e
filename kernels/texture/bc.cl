/* BC4 / BC5 block compression: one work-item per 4x4 block, NCHAN (1: BC4, 2: BC5) channels.
 *
 * A BC4 block is 8 bytes: endpoints e0, e1 and 16 3-bit indices (texel i at bit 16 + 3i).
 * e0 > e1 selects 8 values (e0, e1 and six interpolations in sevenths); e0 <= e1 selects 6
 * values (e0, e1, four interpolations in fifths) plus the range's two extremes. BC5 is two BC4
 * blocks, red then green.
 *
 * Per channel the encoder searches both modes: min/max endpoints, least-squares refits of the
 * endpoints to the chosen indices (which may move them outside [min, max]), then every +-1
 * neighbour of the best pair. The final indices are the nearest entries of the palette exactly
 * as heightnorm's decoder rounds it. Blocks of one or two values come out exact.
 *
 * Build-time defines (from heightnorm/texture/bc.py): SRC_T (uchar, ushort or float), NCHAN,
 * VMIN and VMAX (the value range: 0, 255 for UNORM; -127, 127 for SNORM).
 * Runtime arguments: the source's channel count and first channel, and scale / offset that map
 * a source element onto [VMIN, VMAX].
 */

#pragma OPENCL FP_CONTRACT OFF

#define HN_INLINE inline __attribute__((always_inline))

#define VRANGE_MIN ((float)(VMIN))
#define VRANGE_MAX ((float)(VMAX))

/* PoCL's kernel library is built for another CPU target than the kernels, so its calls
 * (fmin, floor, convert_*) are not inlined; these helpers are plain operators instead. */
#define HN_ROUND_MAGIC 12582912.0f /* 1.5 * 2^23: x + M - M rounds to nearest, |x| < 2^22 */

HN_INLINE float round_near(float x)
{
    return (x + HN_ROUND_MAGIC) - HN_ROUND_MAGIC;
}

HN_INLINE float16 round_near16(float16 x)
{
    return (x + HN_ROUND_MAGIC) - HN_ROUND_MAGIC;
}

#define HN_MIN(a, b) ((a) < (b) ? (a) : (b))
#define HN_MAX(a, b) ((a) > (b) ? (a) : (b))

HN_INLINE float16 min16(float16 a, float16 b)
{
    return a < b ? a : b;
}

HN_INLINE float16 max16(float16 a, float16 b)
{
    return a > b ? a : b;
}

HN_INLINE float min1(float a, float b)
{
    return a < b ? a : b;
}

HN_INLINE float max1(float a, float b)
{
    return a > b ? a : b;
}

HN_INLINE float clampv(float v)
{
    return v < VRANGE_MIN ? VRANGE_MIN : (v > VRANGE_MAX ? VRANGE_MAX : v);
}

/* A block's 16 texels are one float16: every step below is a vector operation over them. */
HN_INLINE float hsum(float16 x)
{
    float8 a = x.lo + x.hi;
    float4 b = a.lo + a.hi;
    float2 c = b.lo + b.hi;
    return c.x + c.y;
}

/* Squared error of the palette lo + q (hi - lo) / steps, q = 0..steps, indices by rounding
 * (hi > lo; with `extremes`, each texel may take VMIN or VMAX instead: the 6-value mode). */
HN_INLINE float palette_error(float16 v, float lo, float hi, float steps, int extremes)
{
    float d = hi - lo;
    float inv = d > 0.0f ? steps / d : 0.0f;
    float step = d / steps;
    float16 t = min16(max16((v - lo) * inv, (float16)(0.0f)), (float16)(steps));
    float16 r = lo + round_near16(t) * step - v;
    float16 e = r * r;
    float16 a = v - VRANGE_MIN;
    float16 b = VRANGE_MAX - v;
    float16 ext = min16(a * a, b * b);
    e = extremes ? min16(e, ext) : e;
    return hsum(e);
}

/* Least-squares endpoints for the indices that (lo, hi) gives (steps intervals; with
 * `extremes`, texels nearer an extreme are left out), rounded and put in range; (lo, hi)
 * unchanged when the system is singular. The result may lie outside [min, max]. */
HN_INLINE float2 refit(float16 v, float lo, float hi, float steps, int extremes)
{
    float d = hi - lo;
    float inv = d > 0.0f ? steps / d : 0.0f;
    float step = d / steps;
    float16 q = round_near16(min16(max16((v - lo) * inv, (float16)(0.0f)), (float16)(steps)));
    float16 r = lo + q * step - v;
    float16 a = v - VRANGE_MIN;
    float16 b = VRANGE_MAX - v;
    float16 ext = min16(a * a, b * b);
    float16 use = (float16)(1.0f);
    use = extremes ? (ext < r * r ? (float16)(0.0f) : use) : use;
    float16 w = q * (1.0f / steps);
    float16 w0 = 1.0f - w;
    float saa = hsum(use * w0 * w0);
    float sab = hsum(use * w0 * w);
    float sbb = hsum(use * w * w);
    float sva = hsum(use * v * w0);
    float svb = hsum(use * v * w);
    float det = saa * sbb - sab * sab;
    int ok = det > 1e-6f || det < -1e-6f;
    float idet = ok ? 1.0f / det : 0.0f;
    float nlo = clampv(round_near((sbb * sva - sab * svb) * idet));
    float nhi = clampv(round_near((saa * svb - sab * sva) * idet));
    return ok ? (float2)(nlo, nhi) : (float2)(lo, hi);
}

/* Keep (lo, hi) if it beats the best so far (8-value mode needs hi > lo). */
#define TRY8(LO, HI)                                                                  \
    {                                                                                 \
        float tlo_ = (LO), thi_ = (HI);                                               \
        float e_ = thi_ > tlo_ ? palette_error(v, tlo_, thi_, 7.0f, 0) : 3.0e38f;     \
        int b_ = e_ < best;                                                           \
        best = b_ ? e_ : best;                                                        \
        blo = b_ ? tlo_ : blo;                                                        \
        bhi = b_ ? thi_ : bhi;                                                        \
    }

/* One channel's block: the best endpoints of both modes, then the 64-bit block. */
HN_INLINE ulong encode_channel(float16 v)
{
    float8 m8 = v.lo < v.hi ? v.lo : v.hi;
    float4 m4 = HN_MIN(m8.lo, m8.hi);
    float2 m2 = HN_MIN(m4.lo, m4.hi);
    float mn = HN_MIN(m2.x, m2.y);
    float8 x8 = HN_MAX(v.lo, v.hi);
    float4 x4 = HN_MAX(x8.lo, x8.hi);
    float2 x2 = HN_MAX(x4.lo, x4.hi);
    float mx = HN_MAX(x2.x, x2.y);
    float lo = clampv(round_near(mn));
    float hi = clampv(round_near(mx));

    /* 8-value mode: starts at min/max (and inset by half a step), least-squares refits,
     * then a climb over neighbours at distances 1, 2, 4, ... */
    float best = 3.0e38f;
    float blo = hi > lo ? lo : (lo >= VRANGE_MAX ? VRANGE_MAX - 1.0f : lo);
    float bhi = hi > lo ? hi : blo + 1.0f;
    TRY8(blo, bhi);
    for (int s = 0; s < BC_STARTS; s++) {
        float inset = (float)s * (mx - mn) * (1.0f / 14.0f);
        float clo = clampv(round_near(mn + inset));
        float chi = clampv(round_near(mx - inset));
        chi = chi > clo ? chi : clo + 1.0f;
        TRY8(clo, chi);
        for (int it = 0; it < BC_REFITS; it++) {
            float2 f = refit(v, clo, chi, 7.0f, 0);
            clo = f.x;
            chi = f.y;
            TRY8(clo, chi);
        }
    }
    for (int round = 0; round < BC_ROUNDS; round++) {
        float slo = blo, shi = bhi;
        for (int dist = 1; dist <= BC_MAX_STEP; dist *= 2) {
            float dd = (float)dist;
            TRY8(clampv(slo - dd), shi);
            TRY8(clampv(slo + dd), shi);
            TRY8(slo, clampv(shi - dd));
            TRY8(slo, clampv(shi + dd));
            TRY8(clampv(slo - dd), clampv(shi - dd));
            TRY8(clampv(slo + dd), clampv(shi + dd));
            TRY8(clampv(slo + dd), clampv(shi - dd));
            TRY8(clampv(slo - dd), clampv(shi + dd));
        }
    }

    /* 6-value mode: endpoints from the texels not near an extreme, one refit */
    float mid = 0.5f * (VRANGE_MIN + VRANGE_MAX);
    float16 toext = v < mid ? v - VRANGE_MIN : VRANGE_MAX - v;
    float margin = 0.1f * (mx - mn);
    float16 inner_lo = toext > margin ? v : (float16)(VRANGE_MAX);
    float16 inner_hi = toext > margin ? v : (float16)(VRANGE_MIN);
    float8 i8 = HN_MIN(inner_lo.lo, inner_lo.hi);
    float4 i4 = HN_MIN(i8.lo, i8.hi);
    float2 i2 = HN_MIN(i4.lo, i4.hi);
    float mn6 = HN_MIN(i2.x, i2.y);
    float8 j8 = HN_MAX(inner_hi.lo, inner_hi.hi);
    float4 j4 = HN_MAX(j8.lo, j8.hi);
    float2 j2 = HN_MAX(j4.lo, j4.hi);
    float mx6 = HN_MAX(j2.x, j2.y);
    int none = mx6 < mn6;
    float lo6 = clampv(round_near((none ? mn : mn6)));
    float hi6 = clampv(round_near((none ? mx : mx6)));
    hi6 = hi6 < lo6 ? lo6 : hi6;
    float best6 = palette_error(v, lo6, hi6, 5.0f, 1);
    {
        float2 f = refit(v, lo6, hi6, 5.0f, 1);
        float e = f.y >= f.x ? palette_error(v, f.x, f.y, 5.0f, 1) : 3.0e38f;
        int better = e < best6;
        best6 = better ? e : best6;
        lo6 = better ? f.x : lo6;
        hi6 = better ? f.y : hi6;
    }
    int six = best6 < best || mn == mx;

    /* endpoints: e0 > e1 for 8 values, e0 <= e1 for 6; the palette as the decoder rounds it */
    float e0 = six ? lo6 : bhi;
    float e1 = six ? hi6 : blo;
    float16 bestd = (v - e0) * (v - e0);
    float16 index = (float16)(0.0f);
    for (int k = 1; k < 8; k++) {
        float p8 = round_near(((float)(8 - k) * e0 + (float)(k - 1) * e1) * (1.0f / 7.0f));
        float p6 = round_near(((float)(6 - k) * e0 + (float)(k - 1) * e1) * (1.0f / 5.0f));
        /* entry 1 is e1; entries 2..7 are the interpolations k - 1 = 1..6 (6-value mode:
         * 1..4, then VMIN and VMAX) */
        float p = k == 1 ? e1 : (six ? (k < 6 ? p6 : (k == 6 ? VRANGE_MIN : VRANGE_MAX)) : p8);
        float16 d = (v - p) * (v - p);
        int16 better = d < bestd;
        bestd = better ? d : bestd;
        index = better ? (float16)((float)k) : index;
    }
    float16 q = index;
    ulong bits = (ulong)(uchar)(char)(int)e0 | ((ulong)(uchar)(char)(int)e1 << 8);
    bits |= (ulong)(uint)q.s0 << 16 | (ulong)(uint)q.s1 << 19 | (ulong)(uint)q.s2 << 22 | (ulong)(uint)q.s3 << 25;
    bits |= (ulong)(uint)q.s4 << 28 | (ulong)(uint)q.s5 << 31 | (ulong)(uint)q.s6 << 34 | (ulong)(uint)q.s7 << 37;
    bits |= (ulong)(uint)q.s8 << 40 | (ulong)(uint)q.s9 << 43 | (ulong)(uint)q.sa << 46 | (ulong)(uint)q.sb << 49;
    bits |= (ulong)(uint)q.sc << 52 | (ulong)(uint)q.sd << 55 | (ulong)(uint)q.se << 58 | (ulong)(uint)q.sf << 61;
    return bits;
}

/* The 16 texels of block (bx, by), channel c, mapped onto [VMIN, VMAX]; the edge texels are
 * repeated past the image. */
HN_INLINE float16 load_block(__global const SRC_T *src, int bx, int by, int c, int width,
                          int height, int channels, float scale, float offset)
{
    float t[16];
    for (int i = 0; i < 16; i++) {
        int x = bx * 4 + (i & 3);
        int y = by * 4 + (i >> 2);
        x = x < width ? x : width - 1;
        y = y < height ? y : height - 1;
        t[i] = (float)src[((size_t)y * width + x) * channels + c];
    }
    float16 v = (float16)(t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7], t[8], t[9], t[10],
                          t[11], t[12], t[13], t[14], t[15]);
    return min16(max16(v * scale + offset, (float16)(VRANGE_MIN)), (float16)(VRANGE_MAX));
}

/* src: (height, width, channels) elements; dst: one ulong per block and channel, blocks in
 * row-major order, a block's channels adjacent (BC5: red then green). */
__kernel void bc_encode(__global const SRC_T *src, __global ulong *dst, int width, int height,
                        int channels, int first, float scale, float offset, int blocks_x,
                        int blocks_y)
{
    int bx = get_global_id(0);
    int by = get_global_id(1);
    int inside = bx < blocks_x && by < blocks_y;
    int bxs = inside ? bx : 0;
    int bys = inside ? by : 0;
    for (int c = 0; c < NCHAN; c++) {
        float16 v = load_block(src, bxs, bys, first + c, width, height, channels, scale, offset);
        ulong block = encode_channel(v);
        if (inside)
            dst[((size_t)bys * blocks_x + bxs) * NCHAN + c] = block;
    }
}

/* The reference: every endpoint pair (e0, e1), both modes, nearest palette entry per texel.
 * dst gets the best block; err the best squared error. For benchmarks and tests on crops. */
__kernel void bc_exhaustive(__global const SRC_T *src, __global ulong *dst, __global float *err,
                            int width, int height, int channels, int first, float scale,
                            float offset, int blocks_x, int blocks_y)
{
    int bx = get_global_id(0);
    int by = get_global_id(1);
    int c = get_global_id(2);
    int inside = bx < blocks_x && by < blocks_y;
    int bxs = inside ? bx : 0;
    int bys = inside ? by : 0;
    float v[16];
    for (int i = 0; i < 16; i++) {
        int x = bxs * 4 + (i & 3);
        int y = bys * 4 + (i >> 2);
        x = x < width ? x : width - 1;
        y = y < height ? y : height - 1;
        float s = (float)src[((size_t)y * width + x) * channels + first + c];
        v[i] = clampv(s * scale + offset);
    }
    float best = 3.0e38f;
    int b0 = 0, b1 = 0;
    for (int e0 = VMIN; e0 <= VMAX; e0++) {
        for (int e1 = VMIN; e1 <= VMAX; e1++) {
            int six = e0 <= e1;
            float pal[8];
            pal[0] = (float)e0;
            pal[1] = (float)e1;
            for (int k = 1; k < 7; k++) {
                float p8 = floor(((float)(7 - k) * e0 + (float)k * e1) * (1.0f / 7.0f) + 0.5f);
                float p6 = k < 5 ? floor(((float)(5 - k) * e0 + (float)k * e1) * (1.0f / 5.0f)
                                         + 0.5f)
                                 : (k == 5 ? VRANGE_MIN : VRANGE_MAX);
                pal[k + 1] = six ? p6 : p8;
            }
            float e = 0.0f;
            for (int i = 0; i < 16; i++) {
                float m = 3.0e38f;
                for (int k = 0; k < 8; k++) {
                    float d = v[i] - pal[k];
                    d = d * d;
                    m = d < m ? d : m;
                }
                e += m;
            }
            int better = e < best;
            best = better ? e : best;
            b0 = better ? e0 : b0;
            b1 = better ? e1 : b1;
        }
    }
    /* indices for the best pair */
    float pal[8];
    int six = b0 <= b1;
    pal[0] = (float)b0;
    pal[1] = (float)b1;
    for (int k = 1; k < 7; k++) {
        float p8 = floor(((float)(7 - k) * b0 + (float)k * b1) * (1.0f / 7.0f) + 0.5f);
        float p6 = k < 5 ? floor(((float)(5 - k) * b0 + (float)k * b1) * (1.0f / 5.0f) + 0.5f)
                         : (k == 5 ? VRANGE_MIN : VRANGE_MAX);
        pal[k + 1] = six ? p6 : p8;
    }
    ulong bits = 0;
    for (int i = 0; i < 16; i++) {
        float m = 3.0e38f;
        uint bi = 0;
        for (int k = 0; k < 8; k++) {
            float d = v[i] - pal[k];
            d = d * d;
            int better = d < m;
            m = better ? d : m;
            bi = better ? (uint)k : bi;
        }
        bits |= ((ulong)bi) << (16 + 3 * i);
    }
    bits |= (ulong)(uchar)(char)b0;
    bits |= ((ulong)(uchar)(char)b1) << 8;
    if (inside) {
        dst[((size_t)bys * blocks_x + bxs) * NCHAN + c] = bits;
        err[((size_t)bys * blocks_x + bxs) * NCHAN + c] = best;
    }
}
