/* BC4 / BC5 block compression.
 *
 * A BC4 block is 8 bytes: endpoints e0, e1 and 16 3-bit indices (texel i at bit 16 + 3i).
 * e0 > e1 selects 8 values (e0, e1 and six interpolations in sevenths); e0 <= e1 selects 6
 * values (e0, e1, four interpolations in fifths) plus the range's two extremes. BC5 is two BC4
 * blocks, red then green.
 *
 * Layout: one work-item encodes BC_LANES (8) horizontally adjacent blocks of one channel at
 * once, one block per vector lane (float8), so every step is a plain vector operation with no
 * horizontal reductions; on a GPU the lanes are simply scalarised.
 *
 * Search, per block and channel, in both modes: min/max endpoints (and, with BC_STARTS = 2,
 * inset by half a step), BC_REFITS least-squares refits of the endpoints to the indices they
 * give (which may move them outside [min, max]; with BC_FLOOR_CEIL = 1 the four integer pairs
 * around each unrounded solution are tried, the best is refitted next), then either BC_ROUNDS
 * rounds of a climb over the eight neighbours of the best pair at distances 1, 2, 4, ...
 * BC_MAX_STEP (BC_COMPASS = 0), or BC_ROUNDS rounds of a compass search (BC_COMPASS = 1: the
 * eight neighbours at a step per lane that starts at BC_MAX_STEP and halves, down to 1,
 * whenever none is better; 2: the four axis neighbours only). The climbs evaluate two
 * candidates per pass over the texels (BC_PAIRS, default 1). The 6-value mode gets the texels
 * not near an extreme and one refit. The final indices are the nearest entries of the palette
 * exactly as heightnorm's decoder rounds it, so blocks of one or two values are exact.
 *
 * Build-time defines (heightnorm/texture/bc.py): SRC_T (uchar, ushort or float), NCHAN, VMIN and
 * VMAX (0, 255 for UNORM; -127, 127 for SNORM), BC_STARTS, BC_REFITS, BC_ROUNDS, BC_MAX_STEP,
 * BC_COMPASS, BC_FLOOR_CEIL, BC_PAIRS (optional), BC_FIX (how the 8-value candidates are
 * measured: 0 in floats, 1 in integer texels, 4 in quarter levels; below) and BC_LANES, which
 * must be 8 (the width of `lanes`).
 * Runtime arguments: the source's channel count and first channel, and scale / offset that map
 * a source element onto [VMIN, VMAX].
 *
 * PoCL's kernel library is built for another CPU target than the kernels, so its calls (fmin,
 * floor, convert_*) are not inlined; only operators are used here. Rounding to nearest is
 * x + 1.5 * 2^23 - 1.5 * 2^23 (ties to even; no tie can occur where it matters).
 */

#pragma OPENCL FP_CONTRACT OFF

#define HN_INLINE inline __attribute__((always_inline))
#define VRANGE_MIN ((float)(VMIN))
#define VRANGE_MAX ((float)(VMAX))
#define HN_ROUND_MAGIC 12582912.0f
#define HUGE_ERR 3.0e38f

#if BC_LANES != 8
#error BC_LANES must be 8
#endif
typedef float8 lanes;
typedef int8 ilanes;

HN_INLINE float clampv(float v)
{
    return v < VRANGE_MIN ? VRANGE_MIN : (v > VRANGE_MAX ? VRANGE_MAX : v);
}

HN_INLINE lanes clamp_range(lanes v)
{
    v = v < VRANGE_MIN ? (lanes)(VRANGE_MIN) : v;
    return v > VRANGE_MAX ? (lanes)(VRANGE_MAX) : v;
}

HN_INLINE lanes round_lanes(lanes x)
{
    return (x + HN_ROUND_MAGIC) - HN_ROUND_MAGIC;
}

/* Squared error of the palette lo + q (hi - lo) / steps (q = 0..steps, indices by rounding) for
 * each lane's block; with `extremes` (the 6-value mode) a texel may take VMIN or VMAX instead.
 * Lanes whose pair is not valid for the mode (8 values need hi > lo, 6 need hi >= lo) get
 * HUGE_ERR. */
HN_INLINE lanes palette_error(const lanes *t, lanes lo, lanes hi, float steps, int extremes)
{
    lanes d = hi - lo;
    ilanes valid = extremes ? (d >= 0.0f) : (d > 0.0f);
    lanes inv = d > 0.0f ? steps / d : (lanes)(0.0f);
    lanes step = d * (1.0f / steps);
    lanes e0 = (lanes)(0.0f), e1 = (lanes)(0.0f);
    for (int i = 0; i < 16; i += 2) {
        lanes u0 = t[i] - lo, u1 = t[i + 1] - lo;
        lanes x0 = u0 * inv;
        lanes x1 = u1 * inv;
        x0 = x0 < 0.0f ? (lanes)(0.0f) : x0;
        x1 = x1 < 0.0f ? (lanes)(0.0f) : x1;
        x0 = x0 > steps ? (lanes)(steps) : x0;
        x1 = x1 > steps ? (lanes)(steps) : x1;
        /* the palette entry as the decoder rounds it: lo + round(q (hi - lo) / steps) */
        lanes r0 = round_lanes(round_lanes(x0) * step) - u0;
        lanes r1 = round_lanes(round_lanes(x1) * step) - u1;
        r0 = r0 * r0;
        r1 = r1 * r1;
        if (extremes) {
            lanes a0 = t[i] - VRANGE_MIN, b0 = VRANGE_MAX - t[i];
            lanes a1 = t[i + 1] - VRANGE_MIN, b1 = VRANGE_MAX - t[i + 1];
            lanes x0e = a0 * a0 < b0 * b0 ? a0 * a0 : b0 * b0;
            lanes x1e = a1 * a1 < b1 * b1 ? a1 * a1 : b1 * b1;
            r0 = x0e < r0 ? x0e : r0;
            r1 = x1e < r1 ? x1e : r1;
        }
        e0 += r0;
        e1 += r1;
    }
    lanes e = e0 + e1;
    return valid ? e : (lanes)(HUGE_ERR);
}

/* palette_error (8 values) of two candidate pairs in one pass over the texels: twice the
 * independent work per texel load (more instruction-level parallelism; 5-9% faster searches in
 * A/B runs). Its sums run in another order than palette_error's, so float inputs may break a
 * tie differently. */
HN_INLINE void palette_error8x2(const lanes *t, lanes lo_a, lanes hi_a, lanes lo_b, lanes hi_b,
                                lanes *err_a, lanes *err_b)
{
    lanes d_a = hi_a - lo_a, d_b = hi_b - lo_b;
    lanes inv_a = d_a > 0.0f ? 7.0f / d_a : (lanes)(0.0f);
    lanes inv_b = d_b > 0.0f ? 7.0f / d_b : (lanes)(0.0f);
    lanes step_a = d_a * (1.0f / 7.0f), step_b = d_b * (1.0f / 7.0f);
    lanes ea = (lanes)(0.0f), eb = (lanes)(0.0f);
    for (int i = 0; i < 16; i++) {
        lanes ua = t[i] - lo_a, ub = t[i] - lo_b;
        lanes xa = ua * inv_a, xb = ub * inv_b;
        xa = xa < 0.0f ? (lanes)(0.0f) : xa;
        xb = xb < 0.0f ? (lanes)(0.0f) : xb;
        xa = xa > 7.0f ? (lanes)(7.0f) : xa;
        xb = xb > 7.0f ? (lanes)(7.0f) : xb;
        lanes ra = round_lanes(round_lanes(xa) * step_a) - ua;
        lanes rb = round_lanes(round_lanes(xb) * step_b) - ub;
        ea += ra * ra;
        eb += rb * rb;
    }
    *err_a = d_a > 0.0f ? ea : (lanes)(HUGE_ERR);
    *err_b = d_b > 0.0f ? eb : (lanes)(HUGE_ERR);
}

/* The 8-value palette errors of two candidate pairs in 16-bit integer lanes (BC_FIX = 1 or 4):
 * one short16 holds both pairs (lanes 0-7 the first pair's eight blocks, 8-15 the second's),
 * twice the lanes of a float8 per instruction, and the decoder's rounding is exact integer
 * arithmetic instead of the float rounding tricks. Texels are fixed point, F = BC_FIX units per
 * level: 8-bit UNORM texels are integers (F = 1, exact); other sources (floats, 16 bits, SNORM)
 * are rounded to quarter levels (F = 4) for measuring candidates only (their final indices
 * and the 6-value mode use the texels as they are).
 * With u the texel's distance above lo (in units) and c = u clamped to [0, F d] (d = hi - lo),
 * the index is q = (c * m + 4096) >> 13 with m = round(7 * 8192 / (F d)), i.e. round(7 c / (F d))
 * up to ties (c * m + 4096 <= 61,567 + F d / 2 fits 16 bits). The decoder's entry is
 * lo + round(q d / 7) = lo + floor((q d + 3) / 7) = lo + ((q a + 128) >> 8) with
 * a = round(256 d / 7) (q a + 128 <= 65,411; the rounding of a moves q a / 256 by at most
 * 7 / 512, less than the 1 / 14 margin of the floor; checked for every d and q). F = 1 sums the
 * squared errors (<= 255^2) with unsigned saturation: exact below 65,535, far above any pair
 * the search keeps. F = 4 sums the squares in quarter levels^2 ((r * r) >> 2); |r| <= 255 units
 * (so r * r fits 16 bits) because a candidate counts only if lo <= min + 63 and hi >= max - 63
 * levels (lo_max, hi_min; others get HUGE_ERR): a texel outside [lo, hi] is then at most 63
 * levels and a rounding from its end, one inside at most half a step (<= 19 levels) from its
 * entry. A pair so far inside the block costs one texel 63^2 levels^2 or more, beyond what the
 * search could keep (this rule replaced a clamp of r per texel: the same blocks, 1.12x the
 * float encoder; RESULTS "Round 14"). 12 operations per texel for 16 lanes (F = 1; 14 for
 * F = 4) against the float search's 12 for 8: 1.4x the whole encoder's speed on 8-bit input
 * (benchmarks/RESULTS.md, "Round 13"). */
#if !defined(BC_FIX)
#error "BC_FIX: defined by the host (heightnorm/texture/bc.py): 0, 1 or 4"
#endif
#if BC_FIX
#if BC_FIX != 1 && BC_FIX != 4
#error "BC_FIX must be 0, 1 or 4"
#endif
typedef short16 wlanes;
typedef ushort16 uwlanes;
#if defined(__AVX2__) && defined(__clang__)
typedef short hn_v16hi __attribute__((vector_size(32)));
#define ADDS_U16(a, b)                                                                       \
    as_ushort16(__builtin_ia32_paddusw256((hn_v16hi)as_short16(a), (hn_v16hi)as_short16(b)))
#else
#define ADDS_U16(a, b) add_sat((a), (b))
#endif
#if defined(__clang__)
#define TO_SHORT8(v) __builtin_convertvector((v), short8)
#define TO_FLOAT8(v) __builtin_convertvector((v), float8)
#define TO_INT8(v) __builtin_convertvector((v), int8)
#else
#define TO_SHORT8(v) convert_short8(v)
#define TO_FLOAT8(v) convert_float8(v)
#define TO_INT8(v) convert_int8(v)
#endif
#define FIX_INDEX_ONE 8192
#define FIX_INDEX_HALF 4096
#define FIX_INDEX_SHIFT 13
#define FIX_STEP_SHIFT 8
#define FIX_STEP_HALF 128
/* levels^2 per unit of the summed errors */
#define FIX_ERR_UNIT (BC_FIX == 1 ? 1.0f : 0.25f)

/* m = round(7 * 8192 / (F d)) for d > 0 (0 where d <= 0) */
HN_INLINE lanes index_multiplier(lanes d)
{
    return d > 0.0f ? round_lanes((7.0f * FIX_INDEX_ONE) / (d * (float)BC_FIX)) : (lanes)(0.0f);
}

/* a texel in units */
HN_INLINE lanes fix_units(lanes t)
{
    return BC_FIX == 1 ? t : round_lanes(t * (float)BC_FIX);
}

/* the texels in units as short16, each block's texel in lanes l and l + 8 */
HN_INLINE void fix_texels(const lanes *t, wlanes *t2)
{
    for (int i = 0; i < 16; i++) {
        short8 v = TO_SHORT8(fix_units(t[i]));
        t2[i] = (wlanes)(v, v);
    }
}

HN_INLINE void palette_error8x2_fix(const wlanes *t2, lanes lo_a, lanes hi_a, lanes lo_b,
                                    lanes hi_b, lanes lo_max, lanes hi_min, lanes *err_a,
                                    lanes *err_b)
{
    lanes d_a = hi_a - lo_a, d_b = hi_b - lo_b;
    short8 m_a = TO_SHORT8(index_multiplier(d_a)), m_b = TO_SHORT8(index_multiplier(d_b));
    short8 a_a = TO_SHORT8(round_lanes(d_a * (256.0f / 7.0f)));
    short8 a_b = TO_SHORT8(round_lanes(d_b * (256.0f / 7.0f)));
    wlanes lo = (wlanes)(TO_SHORT8(lo_a), TO_SHORT8(lo_b)) * (short)BC_FIX;
    wlanes d = (wlanes)(TO_SHORT8(d_a), TO_SHORT8(d_b)) * (short)BC_FIX;
    uwlanes m = as_ushort16((wlanes)(m_a, m_b));
    uwlanes a = as_ushort16((wlanes)(a_a, a_b));
    uwlanes e = (uwlanes)(0);
    for (int i = 0; i < 16; i++) {
        wlanes u = t2[i] - lo;
        wlanes c = u < (short)0 ? (wlanes)(0) : u;
        c = c > d ? d : c;
        uwlanes q = (as_ushort16(c) * m + (ushort)FIX_INDEX_HALF) >> (ushort)FIX_INDEX_SHIFT;
        uwlanes off = (q * a + (ushort)FIX_STEP_HALF) >> (ushort)FIX_STEP_SHIFT;
        wlanes r = u - as_short16(off) * (short)BC_FIX;

        /* r * r as unsigned 16-bit (<= 65,025; wrapping unsigned arithmetic is defined) */
        uwlanes r2 = as_ushort16(r) * as_ushort16(r);
        e = ADDS_U16(e, BC_FIX == 1 ? r2 : r2 >> (ushort)2);
    }
#if BC_FIX == 1
    ilanes ok_a = d_a > 0.0f, ok_b = d_b > 0.0f;
#else
    ilanes ok_a = d_a > 0.0f && lo_a <= lo_max && hi_a >= hi_min;
    ilanes ok_b = d_b > 0.0f && lo_b <= lo_max && hi_b >= hi_min;
#endif
    *err_a = ok_a ? TO_FLOAT8(e.lo) * FIX_ERR_UNIT : (lanes)(HUGE_ERR);
    *err_b = ok_b ? TO_FLOAT8(e.hi) * FIX_ERR_UNIT : (lanes)(HUGE_ERR);
}
#endif

/* Least-squares endpoints for the indices (lo, hi) gives (with `extremes`, texels nearer an
 * extreme are left out), rounded and put in range; (lo, hi) where the system is singular. */
HN_INLINE void refit(const lanes *t, lanes *plo, lanes *phi, float steps, int extremes)
{
    lanes lo = *plo, hi = *phi;
    lanes d = hi - lo;
    lanes inv = d > 0.0f ? steps / d : (lanes)(0.0f);
    lanes step = d * (1.0f / steps);
    lanes saa = (lanes)(0.0f), sab = (lanes)(0.0f), sbb = (lanes)(0.0f);
    lanes sva = (lanes)(0.0f), svb = (lanes)(0.0f);
    for (int i = 0; i < 16; i++) {
        lanes x = (t[i] - lo) * inv;
        x = x < 0.0f ? (lanes)(0.0f) : x;
        x = x > steps ? (lanes)(steps) : x;
        lanes q = round_lanes(x);
        lanes w = q * (1.0f / steps);
        lanes w0 = 1.0f - w;
        if (extremes) {
            lanes r = lo + q * step - t[i];
            lanes a = t[i] - VRANGE_MIN, b = VRANGE_MAX - t[i];
            lanes ext = a * a < b * b ? a * a : b * b;
            ilanes out = ext < r * r;
            w = out ? (lanes)(0.0f) : w;
            w0 = out ? (lanes)(0.0f) : w0;
        }
        saa += w0 * w0;
        sab += w0 * w;
        sbb += w * w;
        sva += t[i] * w0;
        svb += t[i] * w;
    }
    lanes det = saa * sbb - sab * sab;
    ilanes ok = det > 1e-6f;
    lanes idet = ok ? 1.0f / det : (lanes)(0.0f);
#if BC_FLOOR_CEIL
    /* the unrounded solution, for trying its four integer neighbours */
    lanes nlo = (sbb * sva - sab * svb) * idet;
    lanes nhi = (saa * svb - sab * sva) * idet;
    nlo = nlo < VRANGE_MIN ? (lanes)(VRANGE_MIN) : (nlo > VRANGE_MAX ? (lanes)(VRANGE_MAX) : nlo);
    nhi = nhi < VRANGE_MIN ? (lanes)(VRANGE_MIN) : (nhi > VRANGE_MAX ? (lanes)(VRANGE_MAX) : nhi);
#else
    lanes nlo = clamp_range(round_lanes((sbb * sva - sab * svb) * idet));
    lanes nhi = clamp_range(round_lanes((saa * svb - sab * sva) * idet));
#endif
    *plo = ok ? nlo : lo;
    *phi = ok ? nhi : hi;
}

#if BC_FIX
#define PALETTE_ERROR8(LO, HI)                                                        \
    ({                                                                                \
        lanes ea_, eb_;                                                               \
        palette_error8x2_fix(t2, (LO), (HI), (LO), (HI), fix_lo_max, fix_hi_min, &ea_, &eb_); \
        ea_;                                                                          \
    })
#define PALETTE_ERROR8X2(LA, HA, LB, HB, EA, EB)                                      \
    palette_error8x2_fix(t2, LA, HA, LB, HB, fix_lo_max, fix_hi_min, EA, EB)
#else
#define PALETTE_ERROR8(LO, HI) palette_error(t, (LO), (HI), 7.0f, 0)
#define PALETTE_ERROR8X2(LA, HA, LB, HB, EA, EB) palette_error8x2(t, LA, HA, LB, HB, EA, EB)
#endif
#define TRY8(LO, HI)                                                                  \
    {                                                                                 \
        lanes tlo_ = (LO), thi_ = (HI);                                               \
        lanes e_ = PALETTE_ERROR8(tlo_, thi_);                                        \
        ilanes b_ = e_ < best;                                                        \
        best = b_ ? e_ : best;                                                        \
        blo = b_ ? tlo_ : blo;                                                        \
        bhi = b_ ? thi_ : bhi;                                                        \
    }

/* two TRY8 in one pass over the texels, compared in the same order (same result) */
#ifndef BC_PAIRS
#define BC_PAIRS 1 /* 0: one candidate per pass, for A/B timing */
#endif
#if !BC_PAIRS
#define TRY8X2(LO_A, HI_A, LO_B, HI_B) TRY8(LO_A, HI_A) TRY8(LO_B, HI_B)
#else
#define TRY8X2(LO_A, HI_A, LO_B, HI_B)                                                \
    {                                                                                 \
        lanes la_ = (LO_A), ha_ = (HI_A), lb_ = (LO_B), hb_ = (HI_B);                 \
        lanes ea_, eb_;                                                               \
        PALETTE_ERROR8X2(la_, ha_, lb_, hb_, &ea_, &eb_);                             \
        ilanes ba_ = ea_ < best;                                                      \
        best = ba_ ? ea_ : best;                                                      \
        blo = ba_ ? la_ : blo;                                                        \
        bhi = ba_ ? ha_ : bhi;                                                        \
        ilanes bb_ = eb_ < best;                                                      \
        best = bb_ ? eb_ : best;                                                      \
        blo = bb_ ? lb_ : blo;                                                        \
        bhi = bb_ ? hb_ : bhi;                                                        \
    }
#endif

/* Encode one channel of BC_LANES blocks: t[i] holds texel i of every lane's block. */
HN_INLINE void encode_lanes(const lanes *t, ulong *out)
{
#if BC_FIX
    wlanes t2[16];
    fix_texels(t, t2);
#endif
    lanes mn = t[0], mx = t[0];
    for (int i = 1; i < 16; i++) {
        mn = t[i] < mn ? t[i] : mn;
        mx = t[i] > mx ? t[i] : mx;
    }
    lanes lo = clamp_range(round_lanes(mn));
    lanes hi = clamp_range(round_lanes(mx));
#if BC_FIX
    lanes fix_lo_max = mn + 63.0f, fix_hi_min = mx - 63.0f;
#endif

    /* 8-value mode */
    lanes best = (lanes)(HUGE_ERR);
    lanes blo = hi > lo ? lo : (lo >= VRANGE_MAX ? (lanes)(VRANGE_MAX - 1.0f) : lo);
    lanes bhi = hi > lo ? hi : blo + 1.0f;
    /* the start pair is measured with its first refit, in one pass (the same comparisons in
     * the same order), where there is one */
#define BC_MERGE_START (!BC_FLOOR_CEIL && BC_REFITS > 0)
#if !BC_MERGE_START
    TRY8(blo, bhi);
#endif
    for (int s = 0; s < BC_STARTS; s++) {
        lanes inset = (float)s * (mx - mn) * (1.0f / 14.0f);
        lanes clo = clamp_range(round_lanes(mn + inset));
        lanes chi = clamp_range(round_lanes(mx - inset));
        chi = chi > clo ? chi : clo + 1.0f;
        if (s > 0)
            TRY8(clo, chi);
        for (int it = 0; it < BC_REFITS; it++) {
            refit(t, &clo, &chi, 7.0f, 0);
#if BC_FLOOR_CEIL
            /* floor: round(x - 0.5) (ties go down, which is fine here) */
            lanes flo = round_lanes(clo - 0.5f), fhi = round_lanes(chi - 0.5f);
            lanes clo1 = clamp_range(flo + 1.0f), chi1 = clamp_range(fhi + 1.0f);
            TRY8X2(flo, fhi, clo1, fhi);
            TRY8X2(flo, chi1, clo1, chi1);
            clo = blo;
            chi = bhi;
#else
#if BC_MERGE_START
            if (s == 0 && it == 0) {
                lanes slo = blo, shi = bhi;
                TRY8X2(slo, shi, clo, chi);
            } else
#endif
                TRY8(clo, chi);
#endif
        }
    }
#if BC_COMPASS
    /* compass search with a step per lane: the eight neighbours of the best pair at the lane's
     * step; a lane whose best pair did not move halves its step, down to 1, then stops (step
     * 0: its candidates are its best pair, which never wins a strict comparison); a lane whose
     * best pair is already exact (no error: flat and narrow blocks, common in real maps) starts
     * done, and the work-item stops when all its lanes are */
    lanes step = best > 0.0f ? (lanes)((float)BC_MAX_STEP) : (lanes)(0.0f);
    for (int round = 0; round < BC_ROUNDS; round++) {
        ilanes live = step > 0.0f;
        int any_live = live.s0 | live.s1 | live.s2 | live.s3 | live.s4 | live.s5 | live.s6 |
                       live.s7;
        if (!any_live)
            break;
        lanes slo = blo, shi = bhi;
        lanes dn_lo = clamp_range(slo - step), up_lo = clamp_range(slo + step);
        lanes dn_hi = clamp_range(shi - step), up_hi = clamp_range(shi + step);
        TRY8X2(dn_lo, shi, up_lo, shi);
        TRY8X2(slo, dn_hi, slo, up_hi);
#if BC_COMPASS == 1
        TRY8X2(dn_lo, dn_hi, up_lo, up_hi);
        TRY8X2(up_lo, dn_hi, dn_lo, up_hi);
#endif
        ilanes moved = blo != slo || bhi != shi;
        lanes halved = step > 1.0f ? step * 0.5f : (lanes)(0.0f);
        step = moved ? step : halved;
    }
#else
    for (int round = 0; round < BC_ROUNDS; round++) {
        lanes slo = blo, shi = bhi;
        for (int dist = 1; dist <= BC_MAX_STEP; dist *= 2) {
            float dd = (float)dist;
            lanes dn_lo = clamp_range(slo - dd), up_lo = clamp_range(slo + dd);
            lanes dn_hi = clamp_range(shi - dd), up_hi = clamp_range(shi + dd);
            TRY8X2(dn_lo, shi, up_lo, shi);
            TRY8X2(slo, dn_hi, slo, up_hi);
            TRY8X2(dn_lo, dn_hi, up_lo, up_hi);
            TRY8X2(up_lo, dn_hi, dn_lo, up_hi);
        }
        /* another round only if some lane's best pair moved (uniform per work-item) */
        ilanes moved = blo != slo || bhi != shi;
        int any_moved = moved.s0 | moved.s1 | moved.s2 | moved.s3 | moved.s4 | moved.s5 |
                        moved.s6 | moved.s7;
        if (!any_moved)
            break;
    }
#endif

    /* 6-value mode: endpoints from the texels not near an extreme, one refit. Its palette only
     * beats the 8-value one where an extreme is within about a range of the block, so it is
     * searched only when some lane's block is that close (a uniform branch per work-item);
     * otherwise lo6 = hi6 = lo, which one-value blocks use. */
    lanes lo6 = lo, hi6 = lo, best6 = (lanes)(HUGE_ERR);
    ilanes near = (mn - VRANGE_MIN) < (mx - mn) || (VRANGE_MAX - mx) < (mx - mn);
    int any_near = near.s0 | near.s1 | near.s2 | near.s3 | near.s4 | near.s5 | near.s6 | near.s7;
    if (any_near) {
        lanes margin = 0.1f * (mx - mn);
        lanes mn6 = (lanes)(VRANGE_MAX), mx6 = (lanes)(VRANGE_MIN);
        float mid = 0.5f * (VRANGE_MIN + VRANGE_MAX);
        for (int i = 0; i < 16; i++) {
            lanes toext = t[i] < mid ? t[i] - VRANGE_MIN : VRANGE_MAX - t[i];
            ilanes inner = toext > margin;
            mn6 = (inner && t[i] < mn6) ? t[i] : mn6;
            mx6 = (inner && t[i] > mx6) ? t[i] : mx6;
        }
        ilanes none = mx6 < mn6;
        lo6 = clamp_range(round_lanes(none ? mn : mn6));
        hi6 = clamp_range(round_lanes(none ? mx : mx6));
        hi6 = hi6 < lo6 ? lo6 : hi6;
        best6 = palette_error(t, lo6, hi6, 5.0f, 1);
        lanes flo = lo6, fhi = hi6;
        refit(t, &flo, &fhi, 5.0f, 1);
        lanes e = palette_error(t, flo, fhi, 5.0f, 1);
        ilanes better = e < best6;
        best6 = better ? e : best6;
        lo6 = better ? flo : lo6;
        hi6 = better ? fhi : hi6;
        /* a one-value block: e0 = e1 = its value */
        ilanes one = mn == mx;
        lo6 = one ? lo : lo6;
        hi6 = one ? lo : hi6;
    }
    ilanes six = best6 < best || mn == mx;

    /* endpoints: e0 > e1 for 8 values, e0 <= e1 for 6; indices to the palette as the decoder
     * rounds it: entry 0 = e0, 1 = e1, 2..7 the interpolations j = 1..6 (6-value mode: 1..4,
     * then VMIN and VMAX) */
    lanes e0 = six ? lo6 : bhi;
    lanes e1 = six ? hi6 : blo;
    lanes pal[8];
    pal[0] = e0;
    pal[1] = e1;
    for (int k = 2; k < 8; k++) {
        lanes p8 = round_lanes(((float)(8 - k) * e0 + (float)(k - 1) * e1) * (1.0f / 7.0f));
        lanes p6 = round_lanes(((float)(6 - k) * e0 + (float)(k - 1) * e1) * (1.0f / 5.0f));
        p6 = k < 6 ? p6 : (lanes)(k == 6 ? VRANGE_MIN : VRANGE_MAX);
        pal[k] = six ? p6 : p8;
    }
    /* the 64-bit blocks, built as two 32-bit halves in vector lanes: texel i's index goes to
     * bits 16 + 3i (texel 5 straddles the halves) */
    int8 ie0 = convert_int8(e0);
    int8 ie1 = convert_int8(e1);
    uint8 low = (as_uint8(ie0) & 0xFFu) | ((as_uint8(ie1) & 0xFFu) << 8);
    uint8 high = (uint8)(0u);
    /* Where every lane is in the 8-value mode (the rule for normal maps), indices by rounding,
     * as the search measured them; otherwise the nearest palette entry. */
    int any_six = six.s0 | six.s1 | six.s2 | six.s3 | six.s4 | six.s5 | six.s6 | six.s7;
    lanes d8 = bhi - blo;
#if BC_FIX == 1
    int8 id8 = TO_INT8(d8), im8 = TO_INT8(index_multiplier(d8)), ilo8 = TO_INT8(blo);
#else
    lanes inv8 = d8 > 0.0f ? 7.0f / d8 : (lanes)(0.0f);
#endif
    for (int i = 0; i < 16; i++) {
        int8 index;
        if (!any_six) {
#if BC_FIX == 1
            /* the index palette_error8x2_fix measured */
            int8 c = TO_INT8(t[i]) - ilo8;
            c = c < 0 ? (int8)(0) : c;
            c = c > id8 ? id8 : c;
            int8 r = (c * im8 + FIX_INDEX_HALF) >> FIX_INDEX_SHIFT;
#else
            lanes x = (t[i] - blo) * inv8;
            x = x < 0.0f ? (lanes)(0.0f) : x;
            x = x > 7.0f ? (lanes)(7.0f) : x;
            /* round(x) as an integer without a call: x + 2^23 holds it in its low mantissa
             * bits (0 <= x <= 7); these are the steps above e1 = lo */
            int8 r = as_int8(x + 8388608.0f) - (int8)(0x4B000000);
#endif
            index = r == 0 ? (int8)(1) : (r == 7 ? (int8)(0) : (int8)(8) - r);
        } else {
            lanes bestd = (t[i] - pal[0]) * (t[i] - pal[0]);
            index = (int8)(0);
            for (int k = 1; k < 8; k++) {
                lanes d = (t[i] - pal[k]) * (t[i] - pal[k]);
                ilanes better = d < bestd;
                bestd = better ? d : bestd;
                index = better ? (int8)(k) : index;
            }
        }
        uint8 q = as_uint8(index);
        if (i <= 5)
            low |= q << (uint)(16 + 3 * i);
        if (i == 5)
            high |= q >> 1u;
        if (i >= 6)
            high |= q << (uint)(3 * i - 16);
    }
    out[0] = (ulong)high.s0 << 32 | (ulong)low.s0;
    out[1] = (ulong)high.s1 << 32 | (ulong)low.s1;
    out[2] = (ulong)high.s2 << 32 | (ulong)low.s2;
    out[3] = (ulong)high.s3 << 32 | (ulong)low.s3;
    out[4] = (ulong)high.s4 << 32 | (ulong)low.s4;
    out[5] = (ulong)high.s5 << 32 | (ulong)low.s5;
    out[6] = (ulong)high.s6 << 32 | (ulong)low.s6;
    out[7] = (ulong)high.s7 << 32 | (ulong)low.s7;
}

/* src: (height, width, channels) elements; dst: one ulong per block and channel, blocks in
 * row-major order, a block's channels adjacent (BC5: red then green). Work-item (gx, by)
 * encodes blocks BC_LANES * gx .. + BC_LANES - 1 of block row by; texels past the image repeat
 * the edge, lanes past the last block are computed on a copy of it and not stored. */
__kernel void bc_encode(__global const SRC_T *src, __global ulong *dst, int width, int height,
                        int channels, int first, float scale, float offset, int blocks_x,
                        int blocks_y)
{
    int gx = get_global_id(0);
    int by = get_global_id(1);
    int row_ok = by < blocks_y;
    int bys = row_ok ? by : blocks_y - 1;
    /* work-items wholly inside the image load without the edge clamps */
    int interior = (gx + 1) * BC_LANES * 4 <= width && bys * 4 + 4 <= height;
    for (int c = 0; c < NCHAN; c++) {
        lanes t[16];
        if (interior) {
            for (int i = 0; i < 16; i++) {
                __global const SRC_T *p = src + ((size_t)(bys * 4 + (i >> 2)) * width +
                                                 (size_t)gx * BC_LANES * 4 + (i & 3)) *
                                                    channels + first + c;
                size_t s4 = (size_t)4 * channels;
                lanes v = (lanes)((float)p[0], (float)p[s4], (float)p[2 * s4], (float)p[3 * s4],
                                  (float)p[4 * s4], (float)p[5 * s4], (float)p[6 * s4],
                                  (float)p[7 * s4]);
                t[i] = clamp_range(v * scale + offset);
            }
        } else
        for (int i = 0; i < 16; i++) {
            int y = bys * 4 + (i >> 2);
            y = y < height ? y : height - 1;
            __global const SRC_T *row = src + (size_t)y * width * channels + first + c;
            float g[BC_LANES];
            for (int l = 0; l < BC_LANES; l++) {
                int bx = gx * BC_LANES + l;
                bx = bx < blocks_x ? bx : blocks_x - 1;
                int x = bx * 4 + (i & 3);
                x = x < width ? x : width - 1;
                g[l] = (float)row[(size_t)x * channels];
            }
            lanes v = (lanes)(g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7]);
            t[i] = clamp_range(v * scale + offset);
        }
        ulong out[BC_LANES];
        encode_lanes(t, out);
        for (int l = 0; l < BC_LANES; l++) {
            int bx = gx * BC_LANES + l;
            if (row_ok && bx < blocks_x)
                dst[((size_t)bys * blocks_x + bx) * NCHAN + c] = out[l];
        }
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
