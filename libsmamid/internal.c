/* SPDX-License-Identifier: MIT */
#include "internal.h"

struct smamid_u128 smamid__u128_mul64(uint64_t a, uint64_t b)
{
    /* Schoolbook on 32-bit halves: every partial product fits 64 bits. */
    uint64_t a0 = a & 0xFFFFFFFFu, a1 = a >> 32;
    uint64_t b0 = b & 0xFFFFFFFFu, b1 = b >> 32;
    uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    uint64_t mid = (p00 >> 32) + (p01 & 0xFFFFFFFFu) + (p10 & 0xFFFFFFFFu);
    struct smamid_u128 r;

    r.lo = (mid << 32) | (p00 & 0xFFFFFFFFu);
    r.hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
    return r;
}

struct smamid_u128 smamid__u128_add(struct smamid_u128 a, struct smamid_u128 b)
{
    struct smamid_u128 r;

    r.lo = a.lo + b.lo;
    r.hi = a.hi + b.hi + (r.lo < a.lo ? 1u : 0u);
    return r;
}

struct smamid_u128 smamid__u128_sub(struct smamid_u128 a, struct smamid_u128 b)
{
    struct smamid_u128 r;

    r.lo = a.lo - b.lo;
    r.hi = a.hi - b.hi - (a.lo < b.lo ? 1u : 0u);
    return r;
}

int smamid__u128_cmp(struct smamid_u128 a, struct smamid_u128 b)
{
    if (a.hi != b.hi)
        return a.hi < b.hi ? -1 : 1;
    if (a.lo != b.lo)
        return a.lo < b.lo ? -1 : 1;
    return 0;
}

struct smamid_u128 smamid__u128_div64(struct smamid_u128 a, uint64_t d, uint64_t *rem)
{
    /* Restoring division, one bit a step. Used once per window, not per sample. */
    struct smamid_u128 q = {0, 0};
    uint64_t r = 0;
    int i;

    assert(d != 0);
    for (i = 127; i >= 0; i--) {
        uint64_t bit = i >= 64 ? (a.hi >> (i - 64)) & 1u : (a.lo >> i) & 1u;
        bool carry = (r >> 63) != 0;

        r = (r << 1) | bit;
        if (carry || r >= d) {
            r -= d;
            if (i >= 64)
                q.hi |= (uint64_t)1 << (i - 64);
            else
                q.lo |= (uint64_t)1 << i;
        }
    }
    if (rem != NULL)
        *rem = r;
    return q;
}

uint64_t smamid__isqrt64(uint64_t v)
{
    /* Digit-by-digit: floor(sqrt(v)) exactly, no division. */
    uint64_t res = 0;
    uint64_t bit = (uint64_t)1 << 62;

    while (bit > v)
        bit >>= 2;
    while (bit != 0) {
        if (v >= res + bit) {
            v -= res + bit;
            res = (res >> 1) + bit;
        } else {
            res >>= 1;
        }
        bit >>= 2;
    }
    return res;
}

uint64_t smamid__umul32(uint32_t a, uint32_t b)
{
#if !defined(__ARM_ARCH_6M__)
    /* a part with a 32 × 32 → 64 multiply: the same exact product in one */
    return (uint64_t)a * b;
#else
    uint32_t al = a & 0xFFFFu, ah = a >> 16, bl = b & 0xFFFFu, bh = b >> 16;
    uint32_t lo = al * bl, lh = al * bh, hl = ah * bl, hi = ah * bh;
    uint32_t mid = lh + hl, t;

    hi += (uint32_t)(mid < lh) << 16; /* the middle sum's carry */
    hi += mid >> 16;
    t = lo + (mid << 16);
    hi += t < lo;
    return (uint64_t)hi << 32 | t;
#endif
}

int64_t smamid__smul32(int32_t a, int32_t b)
{
#if !defined(__ARM_ARCH_6M__)
    return (int64_t)a * b;
#else
    uint32_t ma = a < 0 ? 0u - (uint32_t)a : (uint32_t)a;
    uint32_t mb = b < 0 ? 0u - (uint32_t)b : (uint32_t)b;
    uint64_t p = smamid__umul32(ma, mb); /* ≤ 2^62 */

    return (a < 0) != (b < 0) ? -(int64_t)p : (int64_t)p;
#endif
}

/* Halving the range five times: a handful of instructions on a part without
 * a count-leading-zeros one (Cortex-M0+), where a bit-by-bit loop on 64 bits
 * cost up to 400. */
unsigned smamid__bitlen32(uint32_t v)
{
    unsigned n = 0;

    if (v >= UINT32_C(1) << 16) {
        v >>= 16;
        n = 16;
    }
    if (v >= 1u << 8) {
        v >>= 8;
        n += 8;
    }
    if (v >= 1u << 4) {
        v >>= 4;
        n += 4;
    }
    if (v >= 1u << 2) {
        v >>= 2;
        n += 2;
    }
    if (v >= 2u) {
        v >>= 1;
        n += 1;
    }
    return n + v;
}

unsigned smamid__bitlen64(uint64_t v)
{
    uint32_t hi = (uint32_t)(v >> 32);

    return hi != 0 ? 32u + smamid__bitlen32(hi) : smamid__bitlen32((uint32_t)v);
}

uint64_t smamid__udiv64(uint64_t n, uint64_t d)
{
#if defined(__ARM_ARCH_6M__)
    /* Shift-subtract: smaller on Cortex-M0+ than libgcc's 64-bit division,
     * and only used outside the per-sample path. */
    uint64_t q = 0, r = 0;
    int i;

    assert(d != 0);
    for (i = 63; i >= 0; i--) {
        bool carry = (r >> 63) != 0;

        r = (r << 1) | ((n >> i) & 1u);
        if (carry || r >= d) {
            r -= d;
            q |= (uint64_t)1 << i;
        }
    }
    return q;
#else
    /* Elsewhere the divider's (one instruction on x86-64 and arm64, libgcc's
     * on armhf): the same exact quotient, without 64 steps of a loop that
     * took 600 host instructions a call (the gateway's calibration and
     * uncertainty, issue 14). */
    assert(d != 0);
    return n / d;
#endif
}

int64_t smamid__div_round(int64_t n, int64_t d)
{
    uint64_t m = n < 0 ? 0u - (uint64_t)n : (uint64_t)n;
    uint64_t q;

    assert(d > 0);
    q = smamid__udiv64(m + (uint64_t)d / 2u, (uint64_t)d);
    return n < 0 ? -(int64_t)q : (int64_t)q;
}

int64_t smamid__round_shift(int64_t v, unsigned s)
{
    /* halves away from zero, like smamid__div_round(v, 2^s) */
    uint64_t m = v < 0 ? 0u - (uint64_t)v : (uint64_t)v;
    uint64_t q = (m + ((uint64_t)1 << (s - 1))) >> s;

    assert(s >= 1 && s < 63);
    return v < 0 ? -(int64_t)q : (int64_t)q;
}

static struct smamid_xf xf_norm64(uint64_t m, int32_t e)
{
    struct smamid_xf r = {0, 0};
    unsigned len;

    if (m == 0)
        return r;
    len = smamid__bitlen64(m);
    if (len > 32) {
        /* Round to nearest so repeated operations do not drift downwards;
         * the half is added after the shift, so m near 2^64 cannot wrap. */
        unsigned sh = len - 32;
        uint64_t rounded = (m >> sh) + ((m >> (sh - 1)) & 1u);

        e += (int32_t)sh;
        if (rounded >> 32) {
            rounded >>= 1;
            e++;
        }
        r.m = (uint32_t)rounded;
    } else {
        r.m = (uint32_t)(m << (32 - len));
        e -= (int32_t)(32 - len);
    }
    r.e = e;
    return r;
}

struct smamid_xf smamid__xf_from_u64(uint64_t v)
{
    return xf_norm64(v, 0);
}

struct smamid_xf smamid__xf_mul(struct smamid_xf a, struct smamid_xf b)
{
    return xf_norm64((uint64_t)a.m * b.m, a.e + b.e);
}

struct smamid_xf smamid__xf_div(struct smamid_xf a, struct smamid_xf b)
{
    assert(b.m != 0);
    /* a.m < 2^32 so a.m << 31 fits; the quotient has at least 31 bits. */
    return xf_norm64(smamid__udiv64((uint64_t)a.m << 31, b.m), a.e - b.e - 31);
}

struct smamid_xf smamid__xf_add(struct smamid_xf a, struct smamid_xf b)
{
    int32_t d;

    if (a.m == 0)
        return b;
    if (b.m == 0)
        return a;
    if (a.e < b.e) {
        struct smamid_xf t = a;
        a = b;
        b = t;
    }
    d = a.e - b.e;
    if (d > 40)
        return a;
    /* Work with 24 extra low bits so the smaller term is not lost. */
    {
        uint64_t ma = (uint64_t)a.m << 24;
        uint64_t mb = d >= 64 ? 0 : ((uint64_t)b.m << 24) >> d;

        /* ma < 2^56, mb ≤ ma: the sum cannot overflow. */
        return xf_norm64(ma + mb, a.e - 24);
    }
}

struct smamid_xf smamid__xf_sub(struct smamid_xf a, struct smamid_xf b)
{
    int32_t d;

    if (b.m == 0)
        return a;
    assert(smamid__xf_cmp(a, b) >= 0);
    d = a.e - b.e;
    if (d > 40)
        return a;
    {
        uint64_t ma = (uint64_t)a.m << 24;
        uint64_t mb = ((uint64_t)b.m << 24) >> d;

        return xf_norm64(ma - mb, a.e - 24);
    }
}

struct smamid_xf smamid__xf_sqrt(struct smamid_xf a)
{
    uint64_t m;
    int32_t e;

    if (a.m == 0)
        return a;
    /* Scale to an even exponent with 62-63 significant bits: a 31-bit root. */
    m = (uint64_t)a.m << 30;
    e = a.e - 30;
    if (e % 2 != 0) {
        m <<= 1;
        e -= 1;
    }
    return xf_norm64(smamid__isqrt64(m), e / 2);
}

struct smamid_xf smamid__xf_shl(struct smamid_xf a, int32_t n)
{
    if (a.m != 0)
        a.e += n;
    return a;
}

bool smamid__xf_is_zero(struct smamid_xf a)
{
    return a.m == 0;
}

uint32_t smamid__xf_to_u32(struct smamid_xf a)
{
    if (a.m == 0)
        return 0;
    if (a.e >= 1)
        return UINT32_MAX;
    if (a.e <= -33)
        return 0;
    {
        unsigned sh = (unsigned)(-a.e);
        uint64_t v = sh == 0 ? a.m : (((uint64_t)a.m >> (sh - 1)) + 1) >> 1;

        return v > UINT32_MAX ? UINT32_MAX : (uint32_t)v;
    }
}

uint64_t smamid__xf_to_u64(struct smamid_xf a)
{
    if (a.m == 0)
        return 0;
    if (a.e > 32)
        return UINT64_MAX;
    if (a.e >= 0)
        return (uint64_t)a.m << a.e;
    if (a.e <= -34)
        return 0;
    return (((uint64_t)a.m >> (-a.e - 1)) + 1u) >> 1;
}

int64_t smamid__muldiv(int64_t a, int64_t b, int64_t d)
{
    uint64_t ma = a < 0 ? 0u - (uint64_t)a : (uint64_t)a;
    uint64_t mb = b < 0 ? 0u - (uint64_t)b : (uint64_t)b;
    struct smamid_u128 p = smamid__u128_mul64(ma, mb);
    struct smamid_u128 half = {0, (uint64_t)d / 2u};
    struct smamid_u128 q;
    bool neg = (a < 0) != (b < 0);

    assert(d > 0);
    q = smamid__u128_div64(smamid__u128_add(p, half), (uint64_t)d, NULL);
    if (q.hi != 0 || q.lo > (uint64_t)INT64_MAX)
        return neg ? INT64_MIN : INT64_MAX;
    return neg ? -(int64_t)q.lo : (int64_t)q.lo;
}

struct smamid_xf smamid__xf_from_u128(struct smamid_u128 v)
{
    unsigned len;
    uint64_t top;

    if (v.hi == 0)
        return xf_norm64(v.lo, 0);
    /* Keep the top 64 bits, folding the rest into a sticky bit. */
    len = smamid__bitlen64(v.hi);
    top = len == 64 ? v.hi : (v.hi << (64 - len)) | (v.lo >> len);
    if (len < 64 && (v.lo << (64 - len)) != 0)
        top |= 1u;
    return xf_norm64(top, (int32_t)len);
}

int smamid__xf_cmp(struct smamid_xf a, struct smamid_xf b)
{
    if (a.m == 0 || b.m == 0) {
        if (a.m == b.m)
            return 0;
        return a.m == 0 ? -1 : 1;
    }
    if (a.e != b.e)
        return a.e < b.e ? -1 : 1;
    if (a.m != b.m)
        return a.m < b.m ? -1 : 1;
    return 0;
}
