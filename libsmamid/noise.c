/* SPDX-License-Identifier: MIT */
#include "smamid/noise.h"

#include <stddef.h>

#include "internal.h"
#include "smamid/error.h"

typedef struct smamid_xf xf;

/* The lags and slow variances learned, as a table rising in lag: a level
 * below SMAMID_NOISE_MIN_PAIRS is skipped. D is not forced to rise with the
 * lag: what a thermal correction leaves is daily, and a change over a whole
 * day is surer than one over half of it. */
struct table {
    int n;
    uint64_t lag[SMAMID_NOISE_LEVELS];
    int64_t d[SMAMID_NOISE_LEVELS];
};

/* Level j's lag: the period's octaves up to a quarter of a day, then half a
 * day and whole days' octaves (a daily residual's dips fall on them). */
uint64_t smamid_noise_lag_ms(const struct smamid_noise *nz, unsigned j)
{
    uint64_t p, lag;
    unsigned k;

    if (nz == NULL || j >= SMAMID_NOISE_LEVELS)
        return 0;
    p = nz->period_ms;
    for (k = 0; k < j && (p << (k + 1)) <= SMAMID_NOISE_DAY_MS / 4; k++)
        ;
    if (k == j)
        return p << j;
    /* levels 0..k are octaves; then 12 h, 1 day, 2 days, ... */
    lag = SMAMID_NOISE_DAY_MS / 2;
    if (lag <= p << k)
        lag = p << (k + 1);
    return lag << (j - k - 1);
}

static uint64_t mag(int64_t v)
{
    return v < 0 ? 0u - (uint64_t)v : (uint64_t)v;
}

int smamid_noise_init(struct smamid_noise *nz, uint32_t period_ms)
{
    unsigned j;

    if (nz == NULL)
        return SMAMID_ENULL;
    if (period_ms == 0 || period_ms > SMAMID_NOISE_DAY_MS)
        return SMAMID_EINVAL;
    nz->period_ms = period_ms;
    for (j = 0; j < SMAMID_NOISE_LEVELS; j++) {
        struct smamid_noise_level *l = &nz->l[j];

        l->held_ms = 0;
        l->held = 0;
        l->held_sigma = 0;
        l->have_held = 0;
        l->pairs = 0;
        l->sum_d = 0;
        l->sum_d2 = l->sum_s2 = l->sum_lag_ms = 0;
    }
    return SMAMID_OK;
}

void smamid_noise_break(struct smamid_noise *nz)
{
    unsigned j;

    if (nz == NULL)
        return;
    for (j = 0; j < SMAMID_NOISE_LEVELS; j++)
        nz->l[j].have_held = 0;
}

/* Pairs a level averages over: SMAMID_NOISE_MEMORY, or more where its lag
 * is short, so that every level remembers at least SMAMID_NOISE_MEMORY_MS:
 * the mean removed from the short lags' differences then spans weeks, and
 * a flicker's wander over days stays noise instead of passing for a trend. */
static uint64_t memory(const struct smamid_noise *nz, unsigned j)
{
    uint64_t lag = smamid_noise_lag_ms(nz, j), m = smamid__udiv64(SMAMID_NOISE_MEMORY_MS, lag);

    return m < SMAMID_NOISE_MEMORY ? SMAMID_NOISE_MEMORY : (m > (1u << 22) ? 1u << 22 : m);
}

static int64_t sdiv(int64_t a, uint64_t d)
{
    return a < 0 ? -(int64_t)smamid__udiv64(mag(a), d) : (int64_t)smamid__udiv64((uint64_t)a, d);
}

/* The variance about their mean (n − 1) of n values whose sum and sum of
 * squares are given (n ≥ 2). */
static uint64_t centred(int64_t sum, uint64_t sum2, uint64_t n)
{
    struct smamid_u128 m2 = smamid__u128_mul64(mag(sum), mag(sum));
    uint64_t c;

    m2 = smamid__u128_div64(m2, n, NULL); /* (Σd)²/n ≤ Σd² */
    c = m2.hi != 0 || m2.lo > sum2 ? 0 : sum2 - m2.lo;
    return smamid__udiv64(c, n - 1u);
}

/* A level's differences' variance about their mean, with the results' own σ² in it. */
static uint64_t centred_var(const struct smamid_noise_level *l)
{
    return centred(l->sum_d, l->sum_d2, l->pairs);
}

static void pair(struct smamid_noise_level *l, uint64_t mem, int64_t t_ms, int32_t value,
                 uint32_t s)
{
    int64_t d = (int64_t)value - l->held;
    uint64_t sa = l->held_sigma, sb = s;

    /* A difference far outside what the level has learned (4 of its σ about
     * its mean) counts as 4σ: a creep's first days, a knock, do not teach it
     * that the unit is noisy (a Gaussian's variance loses 0.1 % to this),
     * while a noise that really grows is followed, by up to 6 % a pair. */
    if (l->pairs >= SMAMID_NOISE_MIN_PAIRS) {
        int64_t mean = sdiv(l->sum_d, l->pairs);
        uint64_t lim = 4 * smamid__xf_to_u64(smamid__xf_sqrt(smamid__xf_from_u64(centred_var(l))));

        if (lim > 0 && mag(d - mean) > lim)
            d = d > mean ? mean + (int64_t)lim : mean - (int64_t)lim;
    }
    if (d > SMAMID_NOISE_MAX_STEP)
        d = SMAMID_NOISE_MAX_STEP;
    if (d < -SMAMID_NOISE_MAX_STEP)
        d = -SMAMID_NOISE_MAX_STEP;
    if (l->pairs >= mem) {
        /* fade: each sum keeps (1 − 1/mem) of itself, so the level is a mean
         * over about its last mem pairs */
        l->sum_d -= sdiv(l->sum_d, mem);
        l->sum_d2 -= smamid__udiv64(l->sum_d2, mem);
        l->sum_s2 -= smamid__udiv64(l->sum_s2, mem);
        l->sum_lag_ms -= smamid__udiv64(l->sum_lag_ms, mem);
    } else {
        l->pairs++;
    }
    l->sum_d += d;
    l->sum_d2 += mag(d) * mag(d);
    l->sum_s2 += sa * sa + sb * sb;
    l->sum_lag_ms += (uint64_t)(t_ms - l->held_ms);
}

int smamid_noise_add(struct smamid_noise *nz, int64_t t_ms, int32_t value, uint32_t sigma)
{
    unsigned j;

    if (nz == NULL)
        return SMAMID_ENULL;
    if (sigma > (uint32_t)SMAMID_NOISE_MAX_STEP)
        sigma = (uint32_t)SMAMID_NOISE_MAX_STEP;
    for (j = 0; j < SMAMID_NOISE_LEVELS; j++)
        if (nz->l[j].have_held && t_ms < nz->l[j].held_ms)
            return SMAMID_EINVAL;
    for (j = 0; j < SMAMID_NOISE_LEVELS; j++) {
        struct smamid_noise_level *l = &nz->l[j];
        uint64_t lag = smamid_noise_lag_ms(nz, j), dt;

        if (l->have_held) {
            if (t_ms == l->held_ms)
                continue;
            dt = (uint64_t)(t_ms - l->held_ms);
            /* a lag later, within half a period early and half a lag late;
             * a longer gap gives no pair, only a new point to wait from */
            if (dt + nz->period_ms / 2 < lag)
                continue;
            if (dt <= lag + lag / 2)
                pair(l, memory(nz, j), t_ms, value, sigma);
        }
        l->held_ms = t_ms;
        l->held = value;
        l->held_sigma = sigma;
        l->have_held = 1;
    }
    return SMAMID_OK;
}

uint32_t smamid_noise_pairs(const struct smamid_noise *nz, unsigned j)
{
    return nz == NULL || j >= SMAMID_NOISE_LEVELS ? 0 : nz->l[j].pairs;
}

/* Level j's D: the differences' variance about their mean less the
 * results' own σ², signed (an estimate of 0 is as often below as above:
 * clamping each level would bias every sum of them upwards). */
static int64_t level_d(const struct smamid_noise_level *l)
{
    return (int64_t)centred_var(l) - (int64_t)smamid__udiv64(l->sum_s2, l->pairs);
}

static void learned(const struct smamid_noise *nz, struct table *t)
{
    unsigned j;

    t->n = 0;
    for (j = 0; j < SMAMID_NOISE_LEVELS; j++) {
        const struct smamid_noise_level *l = &nz->l[j];
        int64_t d;

        if (l->pairs < SMAMID_NOISE_MIN_PAIRS)
            continue;
        d = level_d(l);
        t->lag[t->n] = smamid__udiv64(l->sum_lag_ms, l->pairs);
        if (t->lag[t->n] == 0)
            t->lag[t->n] = 1;
        t->d[t->n] = d;
        t->n++;
    }
}

/* D at lag from the table: linear between levels, to 0 below the first,
 * a random walk's linear rise beyond the last. */
static int64_t d_at(const struct table *t, uint64_t lag)
{
    int i;

    if (t->n == 0)
        return 0;
    if (lag >= t->lag[t->n - 1])
        return smamid__muldiv(t->d[t->n - 1], (int64_t)lag, (int64_t)t->lag[t->n - 1]);
    if (lag <= t->lag[0])
        return smamid__muldiv(t->d[0], (int64_t)lag, (int64_t)t->lag[0]);
    for (i = 1; i < t->n && t->lag[i] < lag; i++)
        ;
    /* lag[i−1] < lag ≤ lag[i] */
    if (t->lag[i] <= t->lag[i - 1])
        return t->d[i];
    return t->d[i - 1] + smamid__muldiv(t->d[i] - t->d[i - 1], (int64_t)(lag - t->lag[i - 1]),
                                        (int64_t)(t->lag[i] - t->lag[i - 1]));
}

int smamid_noise_change_var(const struct smamid_noise *nz, uint64_t lag_ms, uint64_t *ret_var)
{
    struct table t;
    int64_t d;

    if (nz == NULL || ret_var == NULL)
        return SMAMID_ENULL;
    learned(nz, &t);
    d = d_at(&t, lag_ms > (UINT64_C(1) << 50) ? UINT64_C(1) << 50 : lag_ms);
    *ret_var = d > 0 ? (uint64_t)d : 0;
    return t.n == 0 ? SMAMID_ETOOFEW : SMAMID_OK;
}

int smamid_noise_mean_var(const struct smamid_noise *nz, uint64_t *ret_var)
{
    int64_t d;

    if (nz == NULL || ret_var == NULL)
        return SMAMID_ENULL;
    *ret_var = 0;
    if (nz->l[0].pairs < SMAMID_NOISE_MIN_PAIRS)
        return SMAMID_ETOOFEW;
    d = level_d(&nz->l[0]);
    *ret_var = d > 0 ? (uint64_t)d / 2 : 0;
    return SMAMID_OK;
}

int smamid_noise_spread_init(struct smamid_noise_spread *sp, uint32_t every_ms)
{
    if (sp == NULL)
        return SMAMID_ENULL;
    if (every_ms == 0)
        return SMAMID_EINVAL;
    sp->every_ms = every_ms;
    sp->last_ms = 0;
    sp->have_last = 0;
    sp->n = 0;
    sp->ref = 0;
    sp->sum = 0;
    sp->sum2 = 0;
    return SMAMID_OK;
}

static uint64_t spread_centred(const struct smamid_noise_spread *sp)
{
    return centred(sp->sum, sp->sum2, sp->n);
}

int smamid_noise_spread_add(struct smamid_noise_spread *sp, int64_t t_ms, int32_t value)
{
    int64_t v, mean;

    if (sp == NULL)
        return SMAMID_ENULL;
    if (sp->have_last && t_ms - sp->last_ms < (int64_t)sp->every_ms)
        return 0;
    sp->last_ms = t_ms;
    sp->have_last = 1;
    if (value > SMAMID_NOISE_SPREAD_MAX)
        value = SMAMID_NOISE_SPREAD_MAX;
    if (value < -SMAMID_NOISE_SPREAD_MAX)
        value = -SMAMID_NOISE_SPREAD_MAX;
    if (sp->n == 0)
        sp->ref = value;
    v = (int64_t)value - sp->ref;
    if (sp->n >= SMAMID_NOISE_SPREAD_MIN) {
        /* beyond 4σ of the mean counts as 4σ: a creep's onset, a slip */
        uint64_t lim = 4 * smamid__xf_to_u64(smamid__xf_sqrt(smamid__xf_from_u64(spread_centred(sp))));

        mean = sdiv(sp->sum, sp->n);
        if (lim > 0 && mag(v - mean) > lim)
            v = v > mean ? mean + (int64_t)lim : mean - (int64_t)lim;
    }
    if (sp->n >= SMAMID_NOISE_SPREAD_MEMORY) {
        sp->sum -= sdiv(sp->sum, SMAMID_NOISE_SPREAD_MEMORY);
        sp->sum2 -= sp->sum2 / SMAMID_NOISE_SPREAD_MEMORY;
    } else {
        sp->n++;
    }
    sp->sum += v;
    sp->sum2 += mag(v) * mag(v);
    /* the origin to the mean: Σ(d − δ)² = Σd² − 2δΣd + nδ², exact */
    mean = sdiv(sp->sum, sp->n);
    if (mean != 0) {
        int64_t s2 = (int64_t)sp->sum2 - 2 * mean * sp->sum + (int64_t)sp->n * mean * mean;

        sp->ref = (int32_t)(sp->ref + mean);
        sp->sum -= (int64_t)sp->n * mean;
        sp->sum2 = s2 > 0 ? (uint64_t)s2 : 0;
    }
    return 1;
}

int smamid_noise_spread_var(const struct smamid_noise_spread *sp, uint64_t *ret_var)
{
    if (sp == NULL || ret_var == NULL)
        return SMAMID_ENULL;
    if (sp->n < SMAMID_NOISE_SPREAD_MIN) {
        *ret_var = 0;
        return SMAMID_ETOOFEW;
    }
    *ret_var = spread_centred(sp);
    return SMAMID_OK;
}
