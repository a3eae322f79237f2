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
    return SMAMID_OK;
}

void smamid_series_clear(struct smamid_series *s)
{
    if (s != NULL)
        s->head = s->n = 0;
}

/* Ring index of the i-th oldest point, without a division. */
static unsigned at(const struct smamid_series *s, unsigned i)
{
    unsigned j = s->head + i;

    return j >= s->cap ? j - s->cap : j;
}

int smamid_series_add(struct smamid_series *s, int64_t t_ms, int32_t value)
{
    if (s == NULL || s->buf == NULL)
        return SMAMID_ENULL;
    if (s->n > 0 && t_ms < s->buf[at(s, s->n - 1u)].t_ms)
        return SMAMID_EINVAL;
    while (s->n > 0 && (s->n == s->cap || t_ms - s->buf[s->head].t_ms > (int64_t)s->window_ms)) {
        s->head = (uint16_t)at(s, 1);
        s->n--;
    }
    s->buf[at(s, s->n)].t_ms = t_ms;
    s->buf[at(s, s->n)].value = value;
    s->n++;
    return SMAMID_OK;
}

static uint64_t mag(int64_t v)
{
    return v < 0 ? 0u - (uint64_t)v : (uint64_t)v;
}

/* Shift that brings m below 2^24. */
static unsigned shift_for(uint64_t m)
{
    unsigned b = smamid__bitlen64(m);

    return b > 24 ? b - 24 : 0;
}

static int64_t shr_round(int64_t v, unsigned s)
{
    return s == 0 ? v : smamid__round_shift(v, s);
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

int smamid_series_fit(const struct smamid_series *s, uint32_t min_span_ms,
                      struct smamid_series_fit *ret)
{
    const struct smamid_series_point *newest;
    int64_t st = 0, sv = 0, mt, mv, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0, span, c;
    uint64_t maxx = 0, maxy = 0, q;
    unsigned i, n, shx, shy;
    struct smamid_u128 p;
    xf scale, b, a0;

    if (s == NULL || s->buf == NULL || ret == NULL)
        return SMAMID_ENULL;
    n = s->n;
    if (n < 3)
        return SMAMID_ETOOFEW;
    newest = &s->buf[at(s, n - 1u)];
    span = newest->t_ms - s->buf[s->head].t_ms;
    if (span < (int64_t)min_span_ms)
        return SMAMID_ETOOFEW;
    if (span == 0)
        return SMAMID_EDEGENERATE;

    /* centre on the means (rounded, exact sums) so that the products stay small */
    for (i = 0; i < n; i++) {
        const struct smamid_series_point *pt = &s->buf[at(s, i)];

        st += pt->t_ms - newest->t_ms;
        sv += (int64_t)pt->value - newest->value;
    }
    mt = smamid__div_round(st, (int64_t)n);
    mv = smamid__div_round(sv, (int64_t)n);
    for (i = 0; i < n; i++) {
        const struct smamid_series_point *pt = &s->buf[at(s, i)];
        uint64_t x = mag(pt->t_ms - newest->t_ms - mt), y = mag((int64_t)pt->value - newest->value - mv);

        maxx = x > maxx ? x : maxx;
        maxy = y > maxy ? y : maxy;
    }
    /* below 2^24 each, so n ≤ 2^12 products sum below 2^60 */
    shx = shift_for(maxx);
    shy = shift_for(maxy);
    for (i = 0; i < n; i++) {
        const struct smamid_series_point *pt = &s->buf[at(s, i)];
        int64_t x = shr_round(pt->t_ms - newest->t_ms - mt, shx);
        int64_t y = shr_round((int64_t)pt->value - newest->value - mv, shy);

        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
    }
    /* what the rounding of the means left over */
    sxx -= smamid__div_round(sx * sx, (int64_t)n);
    sxy -= smamid__div_round(sx * sy, (int64_t)n);
    syy -= smamid__div_round(sy * sy, (int64_t)n);
    mt += smamid__div_round(sx * ((int64_t)1 << shx), (int64_t)n);
    mv += smamid__div_round(sy * ((int64_t)1 << shy), (int64_t)n);
    if (sxx <= 0)
        return SMAMID_EDEGENERATE;
    if (syy < 0)
        syy = 0;

    /* slope = sxy / sxx · 2^(shy − shx) per ms */
    scale = smamid__xf_shl(smamid__xf_from_u64(MS_PER_H), (int32_t)shy - (int32_t)shx);
    b = smamid__xf_div(smamid__xf_from_u64(mag(sxy)), smamid__xf_from_u64((uint64_t)sxx));
    ret->slope_per_h = signed_u32(smamid__xf_to_u32(smamid__xf_mul(b, scale)), sxy < 0);

    /* residual sum of squares syy − sxy²/sxx, then σ_b² = RSS / ((n − 2) sxx) */
    p = smamid__u128_mul64(mag(sxy), mag(sxy));
    p = smamid__u128_div64(p, (uint64_t)sxx, NULL);
    q = p.hi != 0 ? UINT64_MAX : p.lo;
    {
        uint64_t rss = q >= (uint64_t)syy ? 0 : (uint64_t)syy - q;
        xf var = smamid__xf_div(smamid__xf_from_u64(rss),
                                smamid__xf_mul(smamid__xf_from_u64((uint64_t)sxx),
                                               smamid__xf_from_u64(n - 2u)));

        ret->sigma_slope_per_h = smamid__xf_to_u32(smamid__xf_mul(smamid__xf_sqrt(var), scale));
    }
    if (syy == 0) {
        ret->r2_q16 = 0; /* a constant: no line to speak of */
    } else {
        xf r2 = smamid__xf_div(smamid__xf_from_u128(smamid__u128_mul64(mag(sxy), mag(sxy))),
                               smamid__xf_mul(smamid__xf_from_u64((uint64_t)sxx),
                                              smamid__xf_from_u64((uint64_t)syy)));
        uint32_t r = smamid__xf_to_u32(smamid__xf_shl(r2, 16));

        ret->r2_q16 = r > 65536u ? 65536u : r;
    }

    /* the line is v_newest + mv + slope · (t − t_newest − mt): zero at
     * t − t_newest = mt − (v_newest + mv) / slope */
    c = (int64_t)newest->value + mv;
    if (sxy == 0) {
        ret->t_zero_ms = INT64_MIN;
    } else {
        a0 = smamid__xf_div(smamid__xf_mul(smamid__xf_from_u64(mag(c)),
                                           smamid__xf_from_u64((uint64_t)sxx)),
                            smamid__xf_from_u64(mag(sxy)));
        a0 = smamid__xf_shl(a0, (int32_t)shx - (int32_t)shy);
        {
            int64_t d = xf_to_i64(a0);

            ret->t_zero_ms = newest->t_ms + mt + (((c < 0) != (sxy < 0)) ? d : -d);
        }
    }
    ret->t_mid_ms = newest->t_ms + mt;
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
        sum = smamid__u128_add(sum, smamid__u128_mul64(mag(ug[i]), mag(ug[i])));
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
    uint64_t v = mag(ua->rate_fit.slope_per_h), inv;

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
