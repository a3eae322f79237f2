/* SPDX-License-Identifier: MIT */
#include "smamid/angle.h"

#include "angle_core.h"
#include "internal.h"
#include "smamid/error.h"

/*
 * atan2 in 32-bit integer arithmetic, for a part without a divider or a
 * 64-bit multiplier (Cortex-M0+): the octant's ratio t = n/d in Q31 from a
 * 16-bit reciprocal and one correction from the remainder (div_q31), then
 * atan(t) from 16 degree-4 polynomial pieces. Most products are 16 × 16-bit
 * ones (one instruction there); four-product high words only where the
 * error budget needs them.
 *
 * Error budget (µgon, before the final rounding to the µgon; the exhaustive
 * tests of tests/unit/test_angle.c measure the whole, 0.556 after it):
 *   legs of over 32 bits cut to 32 (a root leg)  ≤ 0.03  (2^-31 relative each)
 *   the quotient (div_q31, ≤ 1.85 units of 2^-31,
 *   measured; bounded by 4)                      ≤ 0.06
 *   the pieces (Chebyshev-node interpolation,
 *   coefficients rounded to µgon Q6)             ≤ 0.032
 *   Horner's products (the first within 0.7 of a
 *   Q6 unit, the three others half a unit)       ≤ 0.034
 * and for asin, acos and the tri-axial methods the root (sqrt_norm, ≤ 2^-29.8
 * relative, measured) ≤ 0.033 more: under 0.19 µgon in all, so the result
 * is the rounded true angle or its neighbour, and exactly the rounded true
 * angle where that is more than 0.19 µgon from a half µgon (an axis, 50 gon,
 * asin(1/2) = 33 333 333.33 µgon).
 */

/* ⌊(a·b + 2^31) / 2^32⌋, exactly: a·b rounded to its high word, from four
 * 16 × 16-bit products (the M0+ multiplies 32 × 32 → 32 in one cycle; a
 * 64-bit product is a libgcc call). */
static inline uint32_t mulhi(uint32_t a, uint32_t b)
{
    uint32_t al = a & 0xFFFFu, ah = a >> 16, bl = b & 0xFFFFu, bh = b >> 16;
    uint32_t lh = al * bh, hl = ah * bl;
    uint32_t mid = ((al * bl) >> 16) + (lh & 0xFFFFu) + (hl & 0xFFFFu) + 0x8000u;

    return ah * bh + (lh >> 16) + (hl >> 16) + (mid >> 16);
}

/* uint32 to int32 by value modulo 2^32 without C's implementation-defined
 * conversion (gcc makes it no instruction) */
static int32_t to_s32(uint32_t v)
{
    return v <= INT32_MAX ? (int32_t)v : -(int32_t)~v - 1;
}

/* The same for a signed a: (a + 2^32)·b has the same low word and b more in
 * the high one. */
static inline int32_t mulhi_s(int32_t a, uint32_t b)
{
    uint32_t h = mulhi((uint32_t)a, b);

    return to_s32(a < 0 ? h - b : h);
}

/* a·b / 2^16 rounded (halves up), exactly, for b < 2^16: two products under
 * 2^32 each (two one-cycle multiplies on the M0+ where mulhi takes four). */
static inline uint32_t mul_hi16(uint32_t a, uint32_t b)
{
    return (a >> 16) * b + (((a & 0xFFFFu) * b + 0x8000u) >> 16);
}

/* ⌊v / 2^k⌋ for a signed v, without C's implementation-defined shift of a
 * negative value (gcc makes it one arithmetic shift). */
static inline int32_t sar32(int32_t v, unsigned k)
{
    return v >= 0 ? v >> k : ~(~v >> k);
}

/* n/d in Q31 for n < d, d in (2^31, 2^32): no divider, no 64-bit arithmetic.
 * A reciprocal r = 1/d' (d' = d/2^32) to 16 bits in one-cycle products,
 * then one correction of the quotient from its remainder:
 *   r0 = 48/17 − 32/17·d' on 16 bits of d, relative error ≤ 1/17;
 *   a Newton step r·(2 − d'r) on 16 bits of d (→ 2^-8.2), a second on 17
 *   (→ 2^-16.4), and r rounded to Q15: ε(r) ≤ 2^-14.8 with d's cut;
 *   q0 = n·r, then q = q0 + (n·2^31 − d·q0)·r: the remainder's bits 18 and
 *   up from four products modulo 2^32 (it is under 2^48.2, so its value
 *   over 2^18 is a 32-bit number that wraps back), and what the correction
 *   leaves is ε(r)² of q (≤ 2.6 units of 2^-31) and the roundings.
 * Measured over 5·10^7 pairs (n small and large): within 1.85 units of
 * 2^-31 of n/d, so ≤ 0.06 µgon of atan. */
static uint32_t div_q31(uint32_t n, uint32_t d)
{
    uint32_t d16 = d >> 16, dl = d & 0xFFFFu, r, p, q, qh, ql, m;
    int32_t e, rho;

    r = 92521u - ((d16 * 61681u) >> 16);  /* Q15 of 1/d' */
    p = d16 * r;                          /* d'r in Q31, near 2^31 */
    r = (r * ((0u - p) >> 16)) >> 16;     /* r·(2 − d'r): Q15·Q15 → Q30 → Q14 */
    p = (d >> 15) * r;                    /* d'r in Q31 again, d' on 17 bits */
    e = to_s32(UINT32_C(0x80000000) - p); /* 1 − d'r in Q31, within ±2^24 */
    /* r + r·(1 − d'r) in Q30, then rounded to Q15 */
    r = (r << 16) + (uint32_t)sar32((int32_t)r * sar32(e, 9), 6);
    r = (r + (1u << 14)) >> 15;
    if (r > 0xFFFFu)
        r = 0xFFFFu; /* d' just above 1/2: 1/d' can round to 2 */
    /* n·(1/d')/2 = n/d in Q31, within 2^-14 */
    q = mul_hi16(n, r);
    qh = q >> 16;
    ql = q & 0xFFFFu;
    /* (n·2^31 − d·q) / 2^18 modulo 2^32, the floors within 3 units of it */
    rho = to_s32((n << 13) - ((d16 * qh) << 14) - ((d16 * ql) >> 2) - ((dl * qh) >> 2) -
                 ((dl * ql) >> 18));
    /* the remainder over d, ρ·2^18 · r/2^47, rounded */
    m = rho < 0 ? 0u - (uint32_t)rho : (uint32_t)rho;
    m = (mul_hi16(m, r) + (1u << 12)) >> 13;
    return rho < 0 ? q - m : q + m;
}

/* atan on [0, 1]: piece i of 16 covers [i/16, (i+1)/16) as
 * c0 + c1·u + c2·u² + c3·u³ + c4·u⁴ in µgon Q6, u the position within it. */
struct atan_piece {
    uint32_t c0;
    int32_t c1, c2, c3;
    int16_t c4;
};
/* clang-format off */
/* generated by scripts/gen-angle-tables: do not edit */
static const struct atan_piece atan_pieces[16] = {
    {2u, 254647834, 601, -333258, 1931},
    {254317112u, 253656994, -986453, -325397, 5572},
    {506667830u, 250730196, -1928272, -302865, 8596},
    {755175487u, 245999456, -2784627, -268177, 10730},
    {998132869u, 239668606, -3524423, -224943, 11865},
    {1234063974u, 231992404, -4128004, -177206, 12047},
    {1461763215u, 223252978, -4587525, -128804, 11441},
    {1680311305u, 213737288, -4905654, -82902, 10270},
    {1889070305u, 203718358, -5093205, -41752, 8769},
    {2087662474u, 193441767, -5166355, -6665, 7142},
    {2275938361u, 183117628, -5143996, 21874, 5546},
    {2453939412u, 172917440, -5045553, 44005, 4085},
    {2621859388u, 162974685, -4889425, 60280, 2816},
    {2780007743u, 153387936, -4692017, 71478, 1762},
    {2928776900u, 144225379, -4467277, 78462, 917},
    {3068614381u, 135529876, -4226594, 82074, 264},
};
static const uint16_t rsqrt_seed_q15[24] = {
    63579, 60140, 57205, 54661, 52429, 50450, 48679, 47082,
    45633, 44310, 43096, 41977, 40940, 39977, 39078, 38238,
    37449, 36708, 36008, 35347, 34722, 34128, 33564, 33027
};
/* end of generated tables */
/* clang-format on */

/* atan(t) in µgon for t in [0, 1) in Q31. */
static int32_t atan_unit(uint32_t t)
{
    const struct atan_piece *p = &atan_pieces[t >> 27];
    uint32_t u = t << 5; /* Q32 */
    int32_t acc;

    /* c4 ≤ 12 047 (positive in every piece): its product on u's high 16
     * bits, rounded, is within 0.7 of a Q6 unit, one product */
    acc = p->c3 + (int32_t)(((uint32_t)p->c4 * (u >> 16) + 0x8000u) >> 16);
    acc = p->c2 + mulhi_s(acc, u);
    acc = p->c1 + mulhi_s(acc, u);
    /* c1·u dominates the rest: the sum is positive */
    return (int32_t)((p->c0 + (uint32_t)mulhi_s(acc, u) + 32u) >> 6);
}

/* atan(n / d) in µgon for 0 < n < d: both cut to the same 32 significant
 * bits, d' in [1/2, 1). */
static int32_t atan_octant(uint64_t n, uint64_t d)
{
    uint32_t n32, d32, t;

    if (d >> 32 != 0) {
        /* legs of a root or a sum (the tri-axial methods) */
        unsigned sh = smamid__bitlen32((uint32_t)(d >> 32));

        n32 = (uint32_t)(n >> sh);
        d32 = (uint32_t)(d >> sh);
    } else {
        /* two µg values: 32-bit shifts, no libgcc call */
        unsigned sh = 32u - smamid__bitlen32((uint32_t)d);

        n32 = (uint32_t)n << sh;
        d32 = (uint32_t)d << sh;
    }
    /* d' = 1/2 exactly (div_q31 takes d above it): n/d in Q31 is n */
    t = d32 == UINT32_C(0x80000000) ? n32 : div_q31(n32, d32);
    if (t > INT32_MAX)
        t = INT32_MAX; /* n just below d: rounded up to 1 */
    return atan_unit(t);
}

int32_t smamid__atan2_quadrant(uint64_t y, uint64_t x)
{
    assert(x != 0 || y != 0);
    if (y == 0)
        return 0;
    if (x == 0)
        return SMAMID_UGON_RIGHT;
    if (y == x)
        return SMAMID_UGON_RIGHT / 2;
    if (y < x)
        return atan_octant(y, x);
    return SMAMID_UGON_RIGHT - atan_octant(x, y);
}

static uint64_t mag32(int32_t v)
{
    return v < 0 ? (uint64_t)(-(int64_t)v) : (uint64_t)v;
}

int smamid_atan2_ugon(int32_t y, int32_t x, int32_t *ret_ugon)
{
    int32_t a;

    if (ret_ugon == NULL)
        return SMAMID_ENULL;
    if (x == 0 && y == 0)
        return SMAMID_EDOMAIN;
    a = smamid__atan2_quadrant(mag32(y), mag32(x));
    if (x < 0)
        a = SMAMID_UGON_HALF - a;
    /* y < 0 just below the negative x axis rounds to the half turn: that is
     * +200 gon in the documented (−200, 200] */
    if (y < 0 && a != SMAMID_UGON_HALF)
        a = -a;
    *ret_ugon = a;
    return SMAMID_OK;
}

/* √v for v in [2^62, 2^64), to 2^-29.8 relative: the high word v' = v / 2^64
 * in [1/4, 1) is enough (its cut is at most 2^-31 of the root). y ≈ 1/√v'
 * (Q15) from the seed table (≤ 3.1 %); a Newton step y·(3 − v'y²)/2 in
 * one-cycle 16-bit products (→ 1.4e-3 and the Q15 cut), a second with v'y²
 * to a unit of 2^-30 (→ 2^-18.4); then s = v'y on y rounded to Q15 (2^-16),
 * and one step on s itself, s + y(v' − s²)/2 with v' − s² exact to a unit:
 * what it leaves, about ε(y)·ε(s) + ε(s)²/2, is 2^-33, and the roundings a
 * unit or two of 2^-32 (measured over 5·10^7 values: 1.04e-9 at most).
 * Newton's steps approach 1/√v' from below, so y stays under 2 and s
 * under 1 but for a rounding, which is clamped. */
static uint32_t sqrt_norm(uint64_t v)
{
    uint32_t hi = (uint32_t)(v >> 32), y, g, s, m;
    int32_t r;

    y = rsqrt_seed_q15[(hi >> 27) - 8];
    /* v'y² in Q31, ≤ 1.07 · 2^31 after the seed; g = (3 − v'y²)/2 in Q31 */
    g = UINT32_C(0xC0000000) - (((hi >> 16) * ((y * y) >> 15)) >> 1);
    y = (y * (g >> 16)) >> 15; /* Q15·Q15 → Q30 → Q15 */
    /* y² exact in Q30 (y < 2^16), v'y² in Q30 to a unit */
    g = UINT32_C(0xC0000000) - mulhi(hi, y * y);
    y = mul_hi16(g, y);         /* Q31·Q15 → Q30, below 2^31 */
    y = (y + (1u << 14)) >> 15; /* Q15, rounded: at most 2^16 */
    if (y > 0xFFFFu)
        y = 0xFFFFu;
    s = mul_hi16(hi, y);                                 /* v'y: Q32·Q15 → Q31 */
    s = s >= UINT32_C(0x80000000) ? UINT32_MAX : s << 1; /* Q32; v' near 1 */
    /* v' − s² in Q32: small, of either sign; y(v' − s²)/2, rounded:
     * Q15·Q32 → Q31 → Q32 */
    r = to_s32(hi - mulhi(s, s));
    m = mul_hi16(r < 0 ? 0u - (uint32_t)r : (uint32_t)r, y);
    if (r < 0)
        return s - m;
    return s + m < s ? UINT32_MAX : s + m; /* √v' just below 1 */
}

void smamid__root_leg(uint64_t u, uint64_t n, uint64_t *ret_n, uint64_t *ret_root)
{
    unsigned m;

    assert(n <= UINT32_MAX);
    if (u == 0) {
        *ret_n = n;
        *ret_root = 0;
        return;
    }
    /* Scale by 2^m so the root keeps 31 or more significant bits: an
     * unscaled root would be off by up to 1 µg, 64 µgon at 1 g. */
    m = (64u - smamid__bitlen64(u)) / 2u;
    *ret_n = n << m;
    *ret_root = sqrt_norm(u << (2u * m));
}

/* asin (want_acos = 0) or acos of num/den: both are an atan2 of the legs
 * (num, √(den² − num²)), taken one way round or the other. */
static int asin_acos(int32_t num, int32_t den, int want_acos, int32_t *ret_ugon)
{
    uint64_t n = mag32(num), opp, adj;
    int32_t a;

    if (ret_ugon == NULL)
        return SMAMID_ENULL;
    if (den <= 0 || n > (uint64_t)den)
        return SMAMID_EDOMAIN;
    /* den < 2^31 so den + n < 2^32 and (den − n)(den + n) < 2^62, exact */
    smamid__root_leg(smamid__umul32((uint32_t)((uint64_t)den - n), (uint32_t)((uint64_t)den + n)),
                     n, &opp, &adj);
    if (want_acos) {
        /* acos(c) = atan2(√(1 − c²), c) */
        a = smamid__atan2_quadrant(adj, opp);
        *ret_ugon = num < 0 ? SMAMID_UGON_HALF - a : a;
    } else {
        a = smamid__atan2_quadrant(opp, adj);
        *ret_ugon = num < 0 ? -a : a;
    }
    return SMAMID_OK;
}

int smamid_asin_ugon(int32_t num, int32_t den, int32_t *ret_ugon)
{
    return asin_acos(num, den, 0, ret_ugon);
}

int smamid_acos_ugon(int32_t num, int32_t den, int32_t *ret_ugon)
{
    return asin_acos(num, den, 1, ret_ugon);
}

int32_t smamid_ugon_to_udeg(int32_t ugon)
{
    return (int32_t)smamid__div_round((int64_t)ugon * 9, 10);
}

int32_t smamid_udeg_to_ugon(int32_t udeg)
{
    int64_t v = smamid__div_round((int64_t)udeg * 10, 9);

    if (v > INT32_MAX)
        return INT32_MAX;
    if (v < INT32_MIN)
        return INT32_MIN;
    return (int32_t)v;
}

int32_t smamid_ugon_wrap(int64_t ugon)
{
    int64_t v = ugon % SMAMID_UGON_TURN;

    if (v > SMAMID_UGON_HALF)
        v -= SMAMID_UGON_TURN;
    else if (v <= -SMAMID_UGON_HALF)
        v += SMAMID_UGON_TURN;
    return (int32_t)v;
}
