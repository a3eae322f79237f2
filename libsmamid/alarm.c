/* SPDX-License-Identifier: MIT */
#include "smamid/alarm.h"

#include "internal.h"
#include "smamid/error.h"
#include "smamid/tilt.h"

typedef struct smamid_xf xf;

#define MS_PER_H 3600000u

/* --- level alarms ----------------------------------------------------------- */

int smamid_alarm_check(const struct smamid_alarm_cfg *cfg)
{
    unsigned k;

    if (cfg == NULL)
        return SMAMID_ENULL;
    if (cfg->nlevels > SMAMID_ALARM_MAX_LEVELS || (cfg->flags & ~SMAMID_ALARM_ABS) != 0)
        return SMAMID_EINVAL;
    for (k = 0; k < cfg->nlevels; k++) {
        const struct smamid_alarm_level *l = &cfg->level[k];

        if (l->clear > l->raise)
            return SMAMID_EINVAL;
        /* a clear at or below the level below's raise would let the two
         * levels fight over the same values */
        if (k > 0 && (l->raise <= cfg->level[k - 1].raise || l->clear <= cfg->level[k - 1].raise))
            return SMAMID_EINVAL;
    }
    return SMAMID_OK;
}

int smamid_alarm_init(struct smamid_alarm *st)
{
    unsigned k;

    if (st == NULL)
        return SMAMID_ENULL;
    for (k = 0; k < SMAMID_ALARM_MAX_LEVELS; k++)
        st->since_ms[k] = 0;
    st->last_ms = 0;
    st->level = 0;
    st->pending = 0;
    st->started = 0;
    return SMAMID_OK;
}

int smamid_alarm_restore(const struct smamid_alarm_cfg *cfg, struct smamid_alarm *st,
                         uint8_t level)
{
    int rc = smamid_alarm_init(st);

    if (rc != SMAMID_OK)
        return rc;
    if (cfg == NULL)
        return SMAMID_ENULL;
    if (level > cfg->nlevels)
        return SMAMID_EINVAL;
    st->level = level;
    return SMAMID_OK;
}

/* Run level k's hold timer on this value: returns 1 when its condition has
 * held for the hold time. */
static int held(struct smamid_alarm *st, unsigned k, int cond, int64_t now, uint32_t hold)
{
    uint8_t bit = (uint8_t)(1u << k);

    if (!cond) {
        st->pending &= (uint8_t)~bit;
        return 0;
    }
    if ((st->pending & bit) == 0) {
        st->pending |= bit;
        st->since_ms[k] = now;
    }
    return now - st->since_ms[k] >= (int64_t)hold;
}

int smamid_alarm_update(const struct smamid_alarm_cfg *cfg, struct smamid_alarm *st,
                        int64_t now_ms, int32_t value, struct smamid_alarm_event *ret_ev)
{
    unsigned k, from, to;
    int32_t v = value;

    if (cfg == NULL || st == NULL)
        return SMAMID_ENULL;
    if (st->started && now_ms < st->last_ms)
        return SMAMID_EINVAL;
    if ((cfg->flags & SMAMID_ALARM_ABS) != 0 && v < 0)
        v = v == INT32_MIN ? INT32_MAX : -v;
    st->last_ms = now_ms;
    st->started = 1;
    from = to = st->level > cfg->nlevels ? cfg->nlevels : st->level;
    st->level = (uint8_t)from; /* a configuration with fewer levels than the state */

    /* every timer runs on every value, so a hold counts from when the
     * condition began, whatever the levels did meanwhile */
    for (k = 0; k < cfg->nlevels; k++) {
        const struct smamid_alarm_level *l = &cfg->level[k];

        if (k >= from) {
            if (held(st, k, v >= l->raise, now_ms, l->raise_hold_ms))
                to = k + 1;
        } else {
            (void)held(st, k, v < l->clear, now_ms, l->clear_hold_ms);
        }
    }
    if (to == from) {
        /* de-escalate through every level whose clear has held, top down */
        while (to > 0 && (st->pending & (1u << (to - 1))) != 0 &&
               now_ms - st->since_ms[to - 1] >= (int64_t)cfg->level[to - 1].clear_hold_ms)
            to--;
    }
    if (to == from)
        return 0;
    /* the levels that changed side start their other timer afresh */
    for (k = (to < from ? to : from); k < (to > from ? to : from); k++)
        st->pending &= (uint8_t)~(1u << k);
    st->level = (uint8_t)to;
    if (ret_ev != NULL) {
        ret_ev->time_ms = now_ms;
        ret_ev->value = v;
        ret_ev->threshold = to > from ? cfg->level[to - 1].raise : cfg->level[to].clear;
        ret_ev->quantity = 0;
        ret_ev->from = (uint8_t)from;
        ret_ev->to = (uint8_t)to;
    }
    return 1;
}

/* --- time series ------------------------------------------------------------ */

static uint64_t mag64(int64_t v)
{
    return v < 0 ? 0u - (uint64_t)v : (uint64_t)v;
}

/* 128-bit two's complement helpers for the running sums (hi, lo pairs). */
typedef struct smamid_u128 u128;

static u128 u128_of(const uint64_t v[2])
{
    u128 r;

    r.hi = v[0];
    r.lo = v[1];
    return r;
}

static void u128_store(uint64_t v[2], u128 a)
{
    v[0] = a.hi;
    v[1] = a.lo;
}

static u128 u128_neg(u128 a)
{
    u128 z = {0, 0};

    return smamid__u128_sub(z, a);
}

/* |a|·|b| with the sign of a·b, two's complement */
static u128 s128_mul64(int64_t a, int64_t b)
{
    u128 p = smamid__u128_mul64(mag64(a), mag64(b));

    return (a < 0) != (b < 0) ? u128_neg(p) : p;
}

/* a · k for k < 2^32, modulo 2^128 (so for two's complement too) */
static u128 u128_mul_small(u128 a, uint32_t k)
{
    u128 r = smamid__u128_mul64(a.lo, k);

    r.hi += a.hi * k;
    return r;
}

/* 256 bits, for one exact difference of products (smamid_series_fit). */
typedef struct {
    u128 hi, lo;
} u256;

static u256 u128_mul_u128(u128 a, u128 b)
{
    u128 ll = smamid__u128_mul64(a.lo, b.lo), lh = smamid__u128_mul64(a.lo, b.hi),
         hl = smamid__u128_mul64(a.hi, b.lo), hh = smamid__u128_mul64(a.hi, b.hi), mid, t;
    u256 r;
    uint64_t carry = 0;

    /* mid = lh + hl (129 bits: the carry goes to hh) */
    mid = smamid__u128_add(lh, hl);
    if (smamid__u128_cmp(mid, lh) < 0)
        carry = 1;
    r.lo.lo = ll.lo;
    t.hi = 0;
    t.lo = ll.hi;
    t = smamid__u128_add(t, (u128){0, mid.lo});
    r.lo.hi = t.lo;
    /* what is left of mid's low word's sum, mid's high word and the carry go up */
    r.hi = smamid__u128_add(hh, (u128){carry, mid.hi});
    r.hi = smamid__u128_add(r.hi, (u128){0, t.hi});
    return r;
}

static int u256_cmp(u256 a, u256 b)
{
    int c = smamid__u128_cmp(a.hi, b.hi);

    return c != 0 ? c : smamid__u128_cmp(a.lo, b.lo);
}

/* a − b, a ≥ b */
static u256 u256_sub(u256 a, u256 b)
{
    u256 r;

    r.lo = smamid__u128_sub(a.lo, b.lo);
    r.hi = smamid__u128_sub(a.hi, b.hi);
    if (smamid__u128_cmp(a.lo, b.lo) < 0)
        r.hi = smamid__u128_sub(r.hi, (u128){0, 1});
    return r;
}

static xf xf_from_u256(u256 a)
{
    if (a.hi.hi == 0 && a.hi.lo == 0)
        return smamid__xf_from_u128(a.lo);
    /* the high half's 128 bits hold the value to far more than a float's 32 */
    return smamid__xf_shl(smamid__xf_from_u128(a.hi), 128);
}

static int s128_neg(u128 a)
{
    return (a.hi >> 63) != 0;
}

/* One point into (sign > 0) or out of (sign < 0) the sums: exact. */
static void sums_step(struct smamid_series *s, const struct smamid_series_point *p, int sign)
{
    int64_t x = p->t_ms - s->t0, y = (int64_t)p->value - s->v0;
    u128 xx = smamid__u128_mul64((uint64_t)x, (uint64_t)x), yy = s128_mul64(y, y);
    u128 xy = s128_mul64(x, y);

    if (sign > 0) {
        s->sx += x;
        s->sy += y;
        u128_store(s->sxx, smamid__u128_add(u128_of(s->sxx), xx));
        u128_store(s->syy, smamid__u128_add(u128_of(s->syy), yy));
        u128_store(s->sxy, smamid__u128_add(u128_of(s->sxy), xy));
    } else {
        s->sx -= x;
        s->sy -= y;
        u128_store(s->sxx, smamid__u128_sub(u128_of(s->sxx), xx));
        u128_store(s->syy, smamid__u128_sub(u128_of(s->syy), yy));
        u128_store(s->sxy, smamid__u128_sub(u128_of(s->sxy), xy));
    }
}

static void sums_clear(struct smamid_series *s)
{
    s->sx = s->sy = 0;
    s->sxx[0] = s->sxx[1] = s->sxy[0] = s->sxy[1] = s->syy[0] = s->syy[1] = 0;
}

int smamid_series_init(struct smamid_series *s, struct smamid_series_point *buf, uint16_t cap,
                       uint32_t window_ms)
{
    if (s == NULL || buf == NULL)
        return SMAMID_ENULL;
    if (cap < 3 || cap > SMAMID_SERIES_MAX_POINTS || window_ms == 0 ||
        window_ms > SMAMID_SERIES_MAX_WINDOW_MS)
        return SMAMID_EINVAL;
    s->buf = buf;
    s->cap = cap;
    s->window_ms = window_ms;
    s->head = 0;
    s->n = 0;
    s->t0 = 0;
    s->v0 = 0;
    sums_clear(s);
    return SMAMID_OK;
}

void smamid_series_clear(struct smamid_series *s)
{
    if (s != NULL) {
        s->head = s->n = 0;
        sums_clear(s);
    }
}

/* Ring index of the i-th oldest point, without a division. */
static unsigned at(const struct smamid_series *s, unsigned i)
{
    unsigned j = s->head + i;

    return j >= s->cap ? j - s->cap : j;
}

int smamid_series_add(struct smamid_series *s, int64_t t_ms, int32_t value)
{
    struct smamid_series_point *p;
    unsigned i;

    if (s == NULL || s->buf == NULL)
        return SMAMID_ENULL;
    if (s->n > 0 && t_ms < s->buf[at(s, s->n - 1u)].t_ms)
        return SMAMID_EINVAL;
    while (s->n > 0 && (s->n == s->cap || t_ms - s->buf[s->head].t_ms > (int64_t)s->window_ms)) {
        sums_step(s, &s->buf[s->head], -1);
        s->head = (uint16_t)at(s, 1);
        s->n--;
    }
    if (s->n == 0) {
        s->t0 = t_ms;
        s->v0 = value;
        sums_clear(s);
    } else if (t_ms - s->t0 >= (INT64_C(1) << 32)) {
        /* x must stay below 2^32 (x² in 64 bits): the origin moves to the
         * oldest point, within window_ms < 2^31 of the newest, and the sums
         * are made again: once in 2^31 ms at most */
        s->t0 = s->buf[s->head].t_ms;
        sums_clear(s);
        for (i = 0; i < s->n; i++)
            sums_step(s, &s->buf[at(s, i)], 1);
    }
    p = &s->buf[at(s, s->n)];
    p->t_ms = t_ms;
    p->value = value;
    sums_step(s, p, 1);
    s->n++;
    return SMAMID_OK;
}

/* round(a), saturated to INT64_MAX. */
static int64_t xf_to_i64(xf a)
{
    if (a.m == 0 || a.e <= -33)
        return 0;
    if (a.e >= 31)
        return INT64_MAX;
    if (a.e >= 0)
        return (int64_t)((uint64_t)a.m << a.e);
    return (int64_t)(((((uint64_t)a.m) >> (-a.e - 1)) + 1u) >> 1);
}

static int32_t signed_u32(uint32_t m, int neg)
{
    if (m > (uint32_t)INT32_MAX)
        m = (uint32_t)INT32_MAX;
    return neg ? -(int32_t)m : (int32_t)m;
}

/*
 * The least-squares line from the running sums, in O(1): with n points,
 *   D = n Σx² − (Σx)²,  N_xy = n Σxy − Σx Σy,  N_yy = n Σy² − (Σy)²
 * exactly (128-bit integers: x < 2^32, |y| < 2^32, n < 2^16), then
 *   slope = N_xy / D,  σ² = (N_yy − N_xy²/D) / ((n − 2) D),  r² = N_xy² / (D N_yy)
 * in the library's float (32-bit mantissa). N_xy²/D is exact when both are
 * below 2^64 (a short series, an exact line: σ = 0); beyond, the residual
 * N_yy − N_xy²/D carries a relative error of about 2^-30 / (1 − r²), under
 * 0.1 % of σ unless the points lie on a line to 1 part in 10^6, where σ is
 * then within 2^-15 of the slope (tests/unit/test_alarm.c checks both
 * against long double).
 */
int smamid_series_fit(const struct smamid_series *s, uint32_t min_span_ms,
                      struct smamid_series_fit *ret)
{
    u128 d, nxy, nyy, nxy_mag;
    int64_t span, mt, c;
    unsigned n;
    int neg;
    xf scale = smamid__xf_from_u64(MS_PER_H), b, xd, xnxy, rss;

    if (s == NULL || s->buf == NULL || ret == NULL)
        return SMAMID_ENULL;
    n = s->n;
    if (n < 3)
        return SMAMID_ETOOFEW;
    span = s->buf[at(s, n - 1u)].t_ms - s->buf[s->head].t_ms;
    if (span < (int64_t)min_span_ms)
        return SMAMID_ETOOFEW;
    if (span == 0)
        return SMAMID_EDEGENERATE;

    d = smamid__u128_sub(u128_mul_small(u128_of(s->sxx), n), s128_mul64(s->sx, s->sx));
    nxy = smamid__u128_sub(u128_mul_small(u128_of(s->sxy), n), s128_mul64(s->sx, s->sy));
    nyy = smamid__u128_sub(u128_mul_small(u128_of(s->syy), n), s128_mul64(s->sy, s->sy));
    if (d.hi == 0 && d.lo == 0)
        return SMAMID_EDEGENERATE;
    neg = s128_neg(nxy);
    nxy_mag = neg ? u128_neg(nxy) : nxy;
    xd = smamid__xf_from_u128(d);
    xnxy = smamid__xf_from_u128(nxy_mag);

    b = smamid__xf_div(xnxy, xd); /* per ms */
    ret->slope_per_h = signed_u32(smamid__xf_to_u32(smamid__xf_mul(b, scale)), neg);

    if (nxy_mag.hi == 0 && d.hi == 0) {
        u128 q = smamid__u128_div64(smamid__u128_mul64(nxy_mag.lo, nxy_mag.lo), d.lo, NULL);

        rss = smamid__u128_cmp(q, nyy) >= 0 ? smamid__xf_from_u64(0)
                                            : smamid__xf_from_u128(smamid__u128_sub(nyy, q));
    } else {
        /* n·RSS·D = nyy·D − nxy², exactly in 256 bits: in a float's 32 bits
         * a clean long line's residuals were lost in the difference of two
         * nearly equal terms, and its σ came out 0 (issue 30) */
        u256 a = u128_mul_u128(nyy, d), q = u128_mul_u128(nxy_mag, nxy_mag);

        rss = u256_cmp(q, a) >= 0 ? smamid__xf_from_u64(0)
                                  : smamid__xf_div(xf_from_u256(u256_sub(a, q)), xd);
    }
    {
        xf var = smamid__xf_div(rss, smamid__xf_mul(xd, smamid__xf_from_u64(n - 2u)));

        ret->sigma_slope_per_h = smamid__xf_to_u32(smamid__xf_mul(smamid__xf_sqrt(var), scale));
    }
    if (nyy.hi == 0 && nyy.lo == 0) {
        ret->r2_q16 = 0; /* a constant: no line to speak of */
    } else {
        xf r2 = smamid__xf_div(smamid__xf_mul(xnxy, xnxy),
                               smamid__xf_mul(xd, smamid__xf_from_u128(nyy)));
        uint32_t r = smamid__xf_to_u32(smamid__xf_shl(r2, 16));

        ret->r2_q16 = r > 65536u ? 65536u : r;
    }

    /* the line passes through the means: x̄ = Σx/n, and the value there is
     * c = v0 + Σy/n; it is zero at x̄ − c / slope = x̄ − (n v0 + Σy) D / (n N_xy) */
    mt = smamid__div_round(s->sx, (int64_t)n);
    c = (int64_t)n * s->v0 + s->sy;
    if (nxy_mag.hi == 0 && nxy_mag.lo == 0) {
        ret->t_zero_ms = INT64_MIN;
    } else {
        xf a0 = smamid__xf_div(smamid__xf_mul(smamid__xf_from_u64(mag64(c)), xd),
                               smamid__xf_mul(smamid__xf_from_u64(n), xnxy));
        int64_t dz = xf_to_i64(a0);

        ret->t_zero_ms = s->t0 + mt + (((c < 0) != neg) ? dz : -dz);
    }
    ret->t_mid_ms = s->t0 + mt;
    ret->points = (uint16_t)n;
    ret->span_ms = (uint32_t)span;
    return SMAMID_OK;
}

/* --- data quality ------------------------------------------------------------ */

int smamid_norm_departure_ug(const int32_t ug[3], int32_t *ret_ug)
{
    struct smamid_u128 sum = {0, 0};
    uint64_t norm, g = SMAMID_G_UG, d;
    unsigned i;

    if (ug == NULL || ret_ug == NULL)
        return SMAMID_ENULL;
    for (i = 0; i < 3; i++)
        sum = smamid__u128_add(sum, smamid__u128_mul64(mag64(ug[i]), mag64(ug[i])));
    norm = sum.hi != 0 ? UINT32_MAX : smamid__isqrt64(sum.lo); /* floor: within 1 µg */
    d = norm > g ? norm - g : g - norm;
    *ret_ug = d > (uint64_t)INT32_MAX ? INT32_MAX : (int32_t)d;
    return SMAMID_OK;
}

int smamid_temp_excursion_mdegc(int32_t temp_mdegc, int32_t min_mdegc, int32_t max_mdegc,
                                int32_t *ret_mdegc)
{
    int64_t d = 0;

    if (ret_mdegc == NULL)
        return SMAMID_ENULL;
    if (min_mdegc > max_mdegc)
        return SMAMID_EINVAL;
    if (temp_mdegc < min_mdegc)
        d = (int64_t)min_mdegc - temp_mdegc;
    else if (temp_mdegc > max_mdegc)
        d = (int64_t)temp_mdegc - max_mdegc;
    *ret_mdegc = d > INT32_MAX ? INT32_MAX : (int32_t)d;
    return SMAMID_OK;
}

/* --- one unit ---------------------------------------------------------------- */

int smamid_unit_alarm_check(const struct smamid_unit_alarm_cfg *cfg)
{
    unsigned q;
    int rc;

    if (cfg == NULL)
        return SMAMID_ENULL;
    for (q = 0; q < SMAMID_AQ_COUNT; q++)
        if ((rc = smamid_alarm_check(&cfg->q[q])) != SMAMID_OK)
            return rc;
    if (cfg->rate_of > SMAMID_AQ_CHANGE_TOTAL || cfg->temp_min_mdegc > cfg->temp_max_mdegc ||
        cfg->forecast_min_rate_ugon_h < 0)
        return SMAMID_EINVAL;
    if (cfg->q[SMAMID_AQ_RATE].nlevels > 0 || cfg->forecast_min_rate_ugon_h > 0) {
        if (cfg->rate_window_ms == 0 || cfg->rate_window_ms > SMAMID_SERIES_MAX_WINDOW_MS ||
            cfg->rate_min_span_ms > cfg->rate_window_ms)
            return SMAMID_EINVAL;
    }
    if (cfg->forecast_min_rate_ugon_h > 0 &&
        (cfg->forecast_min_points < 3 || cfg->forecast_window_ms == 0 ||
         cfg->forecast_window_ms > SMAMID_SERIES_MAX_WINDOW_MS))
        return SMAMID_EINVAL;
    return SMAMID_OK;
}

int smamid_unit_alarms_init(struct smamid_unit_alarms *ua, const struct smamid_unit_alarm_cfg *cfg,
                            struct smamid_series_point *rate_buf, uint16_t rate_cap,
                            struct smamid_series_point *inv_buf, uint16_t inv_cap)
{
    unsigned q;
    int rc;

    if (ua == NULL || cfg == NULL)
        return SMAMID_ENULL;
    if ((rc = smamid_unit_alarm_check(cfg)) != SMAMID_OK)
        return rc;
    for (q = 0; q < SMAMID_AQ_COUNT; q++)
        (void)smamid_alarm_init(&ua->st[q]);
    ua->rate.buf = ua->inv.buf = NULL;
    ua->rate.n = ua->inv.n = 0;
    ua->have_rate = ua->have_forecast = 0;
    if (cfg->q[SMAMID_AQ_RATE].nlevels > 0 || cfg->forecast_min_rate_ugon_h > 0) {
        if ((rc = smamid_series_init(&ua->rate, rate_buf, rate_cap, cfg->rate_window_ms)) != 0)
            return rc;
    }
    if (cfg->forecast_min_rate_ugon_h > 0) {
        if ((rc = smamid_series_init(&ua->inv, inv_buf, inv_cap, cfg->forecast_window_ms)) != 0)
            return rc;
    }
    return SMAMID_OK;
}

static int feed(struct smamid_unit_alarms *ua, const struct smamid_unit_alarm_cfg *cfg, unsigned q,
                int64_t t, int32_t value, struct smamid_alarm_event *events, unsigned *nev)
{
    struct smamid_alarm_event ev;
    int rc;

    if (cfg->q[q].nlevels == 0)
        return 0;
    rc = smamid_alarm_update(&cfg->q[q], &ua->st[q], t, value, &ev);
    if (rc != 1)
        return rc;
    ev.quantity = (uint8_t)q; /* feed runs once per quantity: the room was checked */
    events[(*nev)++] = ev;
    return 0;
}

/* The forecast's series: 1/v while the velocity stays above the onset. */
static void forecast_step(struct smamid_unit_alarms *ua, const struct smamid_unit_alarm_cfg *cfg)
{
    struct smamid_series_fit fit;
    uint64_t v = mag64(ua->rate_fit.slope_per_h), inv;

    ua->have_forecast = 0;
    if (!ua->have_rate || v < (uint64_t)cfg->forecast_min_rate_ugon_h) {
        smamid_series_clear(&ua->inv); /* not accelerating from here: start again */
        return;
    }
    /* a velocity from a window not yet full mixes the time before the onset in */
    if (ua->rate_fit.span_ms < cfg->rate_window_ms / 4u * 3u)
        return;
    /* µh/gon = 10^12 / (µgon/h) */
    inv = smamid__udiv64(UINT64_C(1000000000000), v);
    if (inv > (uint64_t)INT32_MAX)
        inv = INT32_MAX;
    /* Velocities of windows that overlap by more than half share most of
     * their noise: one point per half window keeps the fit's errors honest. */
    if (ua->inv.n == 0 || ua->rate_fit.t_mid_ms - ua->inv.buf[at(&ua->inv, ua->inv.n - 1u)].t_ms >=
                              (int64_t)(cfg->rate_window_ms / 2)) {
        if (smamid_series_add(&ua->inv, ua->rate_fit.t_mid_ms, (int32_t)inv) != SMAMID_OK)
            return;
    }
    if (ua->inv.n < cfg->forecast_min_points || smamid_series_fit(&ua->inv, 0, &fit) != SMAMID_OK)
        return;
    if ((int64_t)fit.slope_per_h + 2 * (int64_t)fit.sigma_slope_per_h >= 0)
        return; /* 1/v not clearly falling: no failure in view */
    ua->forecast.failure_ms = fit.t_zero_ms;
    ua->forecast.r2_q16 = fit.r2_q16;
    ua->forecast.points = fit.points;
    ua->forecast.inv_velocity = (int32_t)inv;
    ua->have_forecast = 1;
}

int smamid_unit_alarms_update(struct smamid_unit_alarms *ua,
                              const struct smamid_unit_alarm_cfg *cfg,
                              const struct smamid_alarm_input *in,
                              struct smamid_alarm_event *events, unsigned max)
{
    unsigned q, nev = 0;
    int64_t t;
    int32_t v;
    int rc = 0;

    if (ua == NULL || cfg == NULL || in == NULL || (events == NULL && max > 0))
        return SMAMID_ENULL;
    /* Room first: a transition cannot be undone (the series move with it),
     * so an update that might not have room for its events does not start. */
    if (max < smamid_unit_alarms_room(cfg))
        return SMAMID_ENOSPACE;
    t = in->time_ms;
    for (q = 0; q < SMAMID_AQ_COUNT; q++)
        if (ua->st[q].started && t < ua->st[q].last_ms)
            return SMAMID_EINVAL;
    if (ua->rate.n > 0 && t < ua->rate.buf[at(&ua->rate, ua->rate.n - 1u)].t_ms)
        return SMAMID_EINVAL;

    rc |= feed(ua, cfg, SMAMID_AQ_OFFLINE, t, in->online ? 0 : 1, events, &nev);
    if (!in->online)
        return rc != 0 ? rc : (int)nev;
    if (in->new_baseline) {
        smamid_series_clear(&ua->rate);
        smamid_series_clear(&ua->inv);
        ua->have_rate = ua->have_forecast = 0;
    }
    if (in->have_change) {
        for (q = SMAMID_AQ_CHANGE_H1; q <= SMAMID_AQ_CHANGE_TOTAL; q++)
            rc |= feed(ua, cfg, q, t, in->change_ugon[q], events, &nev);
        if (ua->rate.buf != NULL) {
            (void)smamid_series_add(&ua->rate, t, in->change_ugon[cfg->rate_of]);
            ua->have_rate =
                smamid_series_fit(&ua->rate, cfg->rate_min_span_ms, &ua->rate_fit) == SMAMID_OK;
            if (ua->have_rate)
                rc |= feed(ua, cfg, SMAMID_AQ_RATE, t, ua->rate_fit.slope_per_h, events, &nev);
            if (ua->inv.buf != NULL)
                forecast_step(ua, cfg);
        }
    }
    rc |= feed(ua, cfg, SMAMID_AQ_SATURATION, t, in->saturated ? 1 : 0, events, &nev);
    /* the square root only when someone watches it */
    if (cfg->q[SMAMID_AQ_NORM].nlevels > 0 && smamid_norm_departure_ug(in->acc_ug, &v) == 0)
        rc |= feed(ua, cfg, SMAMID_AQ_NORM, t, v, events, &nev);
    if (smamid_temp_excursion_mdegc(in->temp_mdegc, cfg->temp_min_mdegc, cfg->temp_max_mdegc,
                                    &v) == SMAMID_OK)
        rc |= feed(ua, cfg, SMAMID_AQ_TEMPERATURE, t, v, events, &nev);
    if (rc != 0)
        return SMAMID_EINVAL;
    return (int)nev;
}

int smamid_unit_alarms_update_sigma(struct smamid_unit_alarms *ua,
                                    const struct smamid_unit_alarm_cfg *cfg,
                                    const struct smamid_alarm_sigma *sg,
                                    const struct smamid_alarm_input *in,
                                    struct smamid_alarm_event *events, unsigned max)
{
    struct smamid_unit_alarm_cfg eff;
    unsigned q, k;

    if (ua == NULL || cfg == NULL || sg == NULL)
        return SMAMID_ENULL;
    eff = *cfg;
    for (q = SMAMID_AQ_CHANGE_H1; q <= SMAMID_AQ_RATE; q++) {
        struct smamid_alarm_cfg *a = &eff.q[q];
        int in_sigma = 0;

        for (k = 0; k < a->nlevels; k++)
            in_sigma |= sg->times_q4[q][k] != 0;
        if (in_sigma && sg->sigma[q] == 0) {
            /* stated in σ, and σ not known (still being learned): the
             * level holds, neither raised nor cleared, and its hold timers
             * start afresh when σ is known */
            a->nlevels = 0;
            if (ua != NULL)
                ua->st[q].pending = 0;
            continue;
        }
        for (k = 0; k < a->nlevels; k++) {
            struct smamid_alarm_level *l = &a->level[k];
            uint64_t thr = ((uint64_t)sg->times_q4[q][k] * sg->sigma[q] + 8u) >> 4;

            /* room for every level above to rise by one */
            if (thr > (uint64_t)INT32_MAX - SMAMID_ALARM_MAX_LEVELS)
                thr = (uint64_t)INT32_MAX - SMAMID_ALARM_MAX_LEVELS;
            if (thr > 0 && (int64_t)thr > l->raise) {
                int64_t up = (int64_t)thr - l->raise;

                l->raise = (int32_t)thr;
                l->clear = (int32_t)((int64_t)l->clear + up);
            }
            /* each level above the one below it, and clearing above its raise */
            if (k > 0 && l->raise <= a->level[k - 1].raise) {
                int64_t up = (int64_t)a->level[k - 1].raise + 1 - l->raise;

                l->raise = (int32_t)((int64_t)l->raise + up);
                l->clear = (int32_t)((int64_t)l->clear + up);
            }
            if (k > 0 && l->clear <= a->level[k - 1].raise)
                l->clear = a->level[k - 1].raise + 1;
            if (l->clear > l->raise)
                l->clear = l->raise;
        }
    }
    return smamid_unit_alarms_update(ua, &eff, in, events, max);
}

unsigned smamid_unit_alarms_room(const struct smamid_unit_alarm_cfg *cfg)
{
    unsigned q, n = 0;

    if (cfg == NULL)
        return 0;
    for (q = 0; q < SMAMID_AQ_COUNT; q++)
        n += cfg->q[q].nlevels > 0;
    return n;
}

uint8_t smamid_unit_alarms_level(const struct smamid_unit_alarms *ua)
{
    uint8_t top = 0;
    unsigned q;

    if (ua == NULL)
        return 0;
    for (q = 0; q < SMAMID_AQ_COUNT; q++)
        if (ua->st[q].level > top)
            top = ua->st[q].level;
    return top;
}
