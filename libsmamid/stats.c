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

int smamid_stats_of_window(uint32_t count, int32_t mean_ug, uint32_t std_ug_q8,
                           struct smamid_stats *st)
{
    struct smamid_u128 sq;
    uint64_t rem;

    if (st == NULL)
        return SMAMID_ENULL;
    if (count == 0 || count > SMAMID_STATS_MAX_COUNT)
        return SMAMID_EINVAL;
    /* about its own mean: Σ(x − x̄) = 0 and Σ(x − x̄)² = (n − 1)·s², s² in
     * Q16 (std in Q8): (n − 1)·q < 2^63, times q < 2^95; rounded to µg² */
    sq = smamid__u128_mul64((uint64_t)(count - 1) * std_ug_q8, std_ug_q8);
    sq = smamid__u128_add(sq, smamid__u128_mul64(1, 32768));
    sq = smamid__u128_div64(sq, 65536, &rem);
    st->count = count;
    st->shift_ug = mean_ug;
    st->sum_ug = 0;
    st->sumsq_hi = sq.hi;
    st->sumsq_lo = sq.lo;
    return SMAMID_OK;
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

int smamid_stats_half_diff(const struct smamid_stats *first, const struct smamid_stats *all,
                           int32_t *ret_diff_ug)
{
    int64_t m_all, m_first, d;

    if (first == NULL || all == NULL || ret_diff_ug == NULL)
        return SMAMID_ENULL;
    if (first->count == 0 || first->count >= all->count)
        return SMAMID_ETOOFEW;
    /* the means in µg Q16, exactly but for the last bit: shift·2^16 < 2^47 */
    m_all = (int64_t)all->shift_ug * 65536 + smamid__muldiv(all->sum_ug, 65536, all->count);
    m_first = (int64_t)first->shift_ug * 65536 + smamid__muldiv(first->sum_ug, 65536, first->count);
    /* m₂ − m₁ = (m − m₁) · n / n₂, as m = (n₁m₁ + n₂m₂) / n */
    d = smamid__muldiv(m_all - m_first, all->count, all->count - first->count);
    d = smamid__round_shift(d, 16);
    *ret_diff_ug = d > INT32_MAX ? INT32_MAX : d < INT32_MIN ? INT32_MIN : (int32_t)d;
    return SMAMID_OK;
}
