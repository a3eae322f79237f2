/* SPDX-License-Identifier: MIT */
#include "smamid/stats.h"

#include "internal.h"
#include "smamid/error.h"

int smamid_stats_reset(struct smamid_stats *st)
{
    if (st == NULL)
        return SMAMID_ENULL;
    st->count = 0;
    st->shift_ug = 0;
    st->sum_ug = 0;
    st->sumsq_hi = 0;
    st->sumsq_lo = 0;
    return SMAMID_OK;
}

static uint64_t mag64(int64_t v)
{
    return v < 0 ? 0u - (uint64_t)v : (uint64_t)v;
}

int smamid_stats_add(struct smamid_stats *st, int32_t x_ug)
{
    int64_t d;
    uint64_t sq;

    if (st == NULL)
        return SMAMID_ENULL;
    if (st->count >= SMAMID_STATS_MAX_COUNT)
        return SMAMID_EOVERFLOW;
    if (st->count == 0)
        st->shift_ug = x_ug;
    d = (int64_t)x_ug - st->shift_ug;
    sq = mag64(d) * mag64(d); /* |d| < 2^32 */
    st->sum_ug += d;
    st->sumsq_lo += sq;
    if (st->sumsq_lo < sq)
        st->sumsq_hi++;
    st->count++;
    return SMAMID_OK;
}

int smamid_stats_merge(struct smamid_stats *a, const struct smamid_stats *b)
{
    struct smamid_u128 sq, cross, nn;
    int64_t delta, sum;

    if (a == NULL || b == NULL)
        return SMAMID_ENULL;
    if (b->count == 0)
        return SMAMID_OK;
    if (a->count == 0) {
        *a = *b;
        return SMAMID_OK;
    }
    if ((uint64_t)a->count + b->count > SMAMID_STATS_MAX_COUNT)
        return SMAMID_EOVERFLOW;

    /* Re-base b's sums on a's shift: with δ = x₀b − x₀a,
     * Σ(x − x₀a) = Σ(x − x₀b) + nδ and
     * Σ(x − x₀a)² = Σ(x − x₀b)² + 2δΣ(x − x₀b) + nδ². */
    delta = (int64_t)b->shift_ug - a->shift_ug;
    sum = b->sum_ug + (int64_t)b->count * delta;
    sq.hi = b->sumsq_hi;
    sq.lo = b->sumsq_lo;
    nn = smamid__u128_mul64((uint64_t)b->count * mag64(delta), mag64(delta));
    sq = smamid__u128_add(sq, nn);
    cross = smamid__u128_mul64(2u * mag64(delta), mag64(b->sum_ug));
    if ((delta < 0) != (b->sum_ug < 0))
        sq = smamid__u128_sub(sq, cross);
    else
        sq = smamid__u128_add(sq, cross);

    {
        struct smamid_u128 acc = {a->sumsq_hi, a->sumsq_lo};

        acc = smamid__u128_add(acc, sq);
        a->sumsq_hi = acc.hi;
        a->sumsq_lo = acc.lo;
    }
    a->sum_ug += sum;
    a->count += b->count;
    return SMAMID_OK;
}

void smamid__stats_moments(const struct smamid_stats *st, int64_t *ret_mean_q16,
                           uint64_t *ret_var_q16)
{
    uint64_t var;

    smamid__stats_moments3(st, ret_mean_q16, ret_var_q16, &var);
}

void smamid__stats_moments3(const struct smamid_stats *st, int64_t *ret_mean_q16,
                            uint64_t *ret_var_q16, uint64_t *ret_var)
{
    struct smamid_u128 s2, s1sq, num, q, qq;
    uint64_t n = st->count, den, rem;
    uint64_t m = mag64(st->sum_ug);

    assert(n >= 1);
    /* mean − x₀ = Σd / n, in Q16 with 128-bit headroom (|Σd| < 2^63). */
    qq.hi = m >> 48;
    qq.lo = (m << 16) + n / 2u;
    if (qq.lo < n / 2u)
        qq.hi++;
    qq = smamid__u128_div64(qq, n, NULL);
    *ret_mean_q16 = (int64_t)st->shift_ug * 65536 +
                    (st->sum_ug < 0 ? -(int64_t)qq.lo : (int64_t)qq.lo);

    *ret_var_q16 = 0;
    *ret_var = 0;
    if (n < 2)
        return;
    /* var = (n·Σd² − (Σd)²) / (n(n − 1)), exactly, in 128 bits. */
    s2.hi = st->sumsq_hi;
    s2.lo = st->sumsq_lo;
    num = smamid__u128_mul64(s2.lo, n);
    num.hi += s2.hi * n; /* Σd² < 2^95, n < 2^31: the product < 2^126 */
    s1sq = smamid__u128_mul64(m, m);
    num = smamid__u128_sub(num, s1sq);
    den = n * (n - 1u);
    q = smamid__u128_div64(num, den, &rem);
    *ret_var = q.hi != 0 ? UINT64_MAX : q.lo;
    if (q.hi != 0 || (q.lo >> 48) != 0) {
        *ret_var_q16 = UINT64_MAX;
        return;
    }
    /* integer part << 16 plus 16 bits of the remainder */
    qq.hi = rem >> 48;
    qq.lo = rem << 16;
    qq = smamid__u128_div64(qq, den, NULL);
    *ret_var_q16 = (q.lo << 16) + qq.lo;
}

int smamid_stats_get(const struct smamid_stats *st, struct smamid_stats_result *ret)
{
    struct smamid_stats_result r;
    int64_t mean_q16;
    uint64_t var_q16, var, sd, se;

    if (st == NULL || ret == NULL)
        return SMAMID_ENULL;
    if (st->count == 0)
        return SMAMID_ETOOFEW;

    smamid__stats_moments3(st, &mean_q16, &var_q16, &var);
    r.count = st->count;
    /* From the exact sums, not from mean_q16: one rounding, not two. */
    r.mean_ug = (int32_t)(st->shift_ug + smamid__div_round(st->sum_ug, (int64_t)st->count));
    r.var_ug2 = var;
    sd = smamid__isqrt64(var_q16); /* √(var·2^16) = std·2^8 */
    se = smamid__isqrt64(smamid__udiv64(var_q16, st->count));
    r.std_ug_q8 = sd > UINT32_MAX ? UINT32_MAX : (uint32_t)sd;
    r.sem_ug_q8 = se > UINT32_MAX ? UINT32_MAX : (uint32_t)se;
    *ret = r;
    return SMAMID_OK;
}

/* E[(mean − truth)²] that averaging leaves, in units of q², for a Gaussian
 * noise of u counts read through a rounding converter, averaged over where
 * the truth sits between two codes: the Fourier series of the rounding error
 * (Widrow & Kollár, Quantization Noise, 2008, ch. 5),
 *     B(u) = Σ_k exp(−4π²k²u²) / (2π²k²),   B(0) = 1/12,
 * at u = i/64, i = 0..40, in Q32 (from a 200-term double sum; B(0) exact).
 * From u = 0.625 on it is under 1e-8 q²: no term. */
static const uint32_t quant_bias_q32[41] = {
    357913941, 321100395, 286384001, 253764759, 223242669, 194817731, 168489945, 144259311,
    122125827, 102089421, 84149158,  68299351,  54519618,  42760177,  32928951,  24887150,
    18455153,  13425911,  9581260,   6707179,   4605634,   3102192,   2049636,   1328352,
    844458,    526588,    322101,    193260,    113742,    65664,     37184,     20655,
    11254,     6015,      3153,      1622,      818,       405,       196,       94,
    44};

/* The noise estimate is lowered by this share of a count before B is taken
 * (Q16, 0.11): Sheppard's √(s² − q²/12) overstates the noise of a window
 * that holds only two or three codes, and B falls steeply with it. 0.11 is
 * the margin for which a Monte Carlo of 0.05 to 10 counts of noise, windows
 * of 40 and 400 samples, covers 95 ± 2 % of means within 2σ from 0.7 count
 * of noise up, 97 % at half a count and at least 95 % below
 * (tests/test_stats.c; 0.05 covers only 83 % at 0.1 count). */
#define NOISE_MARGIN_Q16 7209u

int smamid_sem_quantized(uint32_t std_ug_q8, uint32_t n, uint32_t step_ug_q8,
                         uint32_t *ret_sigma_ug_q8)
{
    struct smamid_xf s, var, q, b;
    uint32_t u_q16 = 0, i, f;
    uint64_t bq32;

    if (ret_sigma_ug_q8 == NULL)
        return SMAMID_ENULL;
    if (n == 0)
        return SMAMID_ETOOFEW;
    s = smamid__xf_from_u64(std_ug_q8);
    var = smamid__xf_div(smamid__xf_mul(s, s), smamid__xf_from_u64(n));
    if (step_ug_q8 != 0) {
        struct smamid_u128 s2 = smamid__u128_mul64(std_ug_q8, std_ug_q8);
        struct smamid_u128 q2_12 = smamid__u128_mul64(step_ug_q8, step_ug_q8);

        q = smamid__xf_from_u64(step_ug_q8);
        /* q²/12 by an exact 128-bit divide, then the noise in counts, u */
        q2_12 = smamid__u128_div64(q2_12, 12u, NULL);
        if (s2.hi > q2_12.hi || (s2.hi == q2_12.hi && s2.lo > q2_12.lo)) {
            struct smamid_xf r = smamid__xf_sqrt(smamid__xf_from_u128(smamid__u128_sub(s2, q2_12)));
            uint32_t r_q16 = smamid__xf_to_u32(smamid__xf_shl(smamid__xf_div(r, q), 16));

            u_q16 = r_q16 > NOISE_MARGIN_Q16 ? r_q16 - NOISE_MARGIN_Q16 : 0u;
        }
        i = u_q16 >> 10; /* 64ths of a count */
        f = u_q16 & 1023u;
        if (i < 40u) {
            bq32 = quant_bias_q32[i] -
                   (((uint64_t)(quant_bias_q32[i] - quant_bias_q32[i + 1u]) * f) >> 10);
            b = smamid__xf_shl(smamid__xf_mul(smamid__xf_mul(q, q), smamid__xf_from_u64(bq32)),
                               -32);
            var = smamid__xf_add(var, b);
        }
    }
    *ret_sigma_ug_q8 = smamid__xf_to_u32(smamid__xf_sqrt(var));
    return SMAMID_OK;
}
