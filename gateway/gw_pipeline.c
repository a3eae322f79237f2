/* SPDX-License-Identifier: MIT */
#include "gw_pipeline.h"

#include <math.h>
#include <string.h>

#include "host_window.h"

static enum smamid_tilt_method fixed_method(const struct gw_unit_cfg *c)
{
    int h2 = c->axis == 1;

    switch (c->method) {
    case GW_METHOD_X:
        return h2 ? SMAMID_TILT_UNI_H2 : SMAMID_TILT_UNI_H1;
    case GW_METHOD_Y:
        return SMAMID_TILT_UNI_H2;
    case GW_METHOD_Z:
        return SMAMID_TILT_UNI_V;
    case GW_METHOD_BIAXIAL:
        return h2 ? SMAMID_TILT_BI_H2 : SMAMID_TILT_BI_H1;
    default:
        return h2 ? SMAMID_TILT_TRI_H2 : SMAMID_TILT_PITCH;
    }
}

/* The changes the alarms watch: about x (h1) and y (h2), each by the unit's
 * method when it is the unit's axis and tri-axially otherwise, and the
 * total (the angle between the baseline's and today's gravity). A baseline
 * given in the config is an angle only: then only the unit's axis is known. */
static void alarm_obs(const struct gw_unit_cfg *c, const struct gw_baseline *base,
                      const struct smamid_reg_window *w, struct gw_tilt *t)
{
    static const enum smamid_tilt_method other[2] = {SMAMID_TILT_PITCH, SMAMID_TILT_TRI_H2};
    struct gw_alarm_obs *obs = &t->obs;
    int k;

    memset(obs, 0, sizeof(*obs));
    obs->have_change = t->have_change;
    obs->new_baseline = t->new_baseline;
    for (k = 0; k < 2 && obs->have_change; k++) {
        if (k == c->axis) {
            obs->change_ugon[k] = t->change_ugon;
            obs->sigma_change_ugon[k] =
                t->sigma_change_ugon == UINT32_MAX ? 0 : t->sigma_change_ugon;
            continue;
        }
        if (!base->have)
            continue;
        /* the baseline's σ too: the other axis's levels may be stated in σ */
        if (smamid_tilt_change(&c->mount, other[k], SMAMID_REF_ANGLE, &base->acc, &t->acc,
                               &obs->change_ugon[k], &obs->sigma_change_ugon[k]) != SMAMID_OK) {
            obs->change_ugon[k] = 0;
            obs->sigma_change_ugon[k] = 0;
        }
    }
    if (base->have && !c->baseline_set &&
        smamid_tilt_between(base->acc.ug, t->acc.ug, &obs->change_ugon[2]) != SMAMID_OK)
        obs->change_ugon[2] = 0;
    memcpy(obs->acc_ug, t->acc.ug, sizeof(obs->acc_ug));
    obs->temp_mdegc = w->temp_mdegc;
    obs->saturated = (w->flags & SMAMID_WIN_SATURATED) != 0;
    obs->window_seq = w->seq;
    obs->end_uptime_ms = w->end_uptime_ms;
}

void gw_noise_check_start(struct gw_noise_check *k, const uint32_t declared_ug_q8[3])
{
    int i;

    memset(k, 0, sizeof(*k));
    for (i = 0; i < 3; i++)
        k->verdict[i] = smamid_noise_choose(&k->seen[i], declared_ug_q8[i], &k->used_ug_q8[i],
                                            &k->seen_ug_q8[i]);
}

int gw_noise_check_update(struct gw_noise_check *k, const uint32_t declared_ug_q8[3],
                          const struct smamid_conv conv[3], const struct smamid_reg_window *w)
{
    int i, changed = 0;

    for (i = 0; i < 3; i++) {
        enum smamid_noise_verdict v;
        double step_ug = smamid_conv_step_ug_q8(&conv[i]) / 256.0, d = w->mean_ug[i] - k->prev_ug[i];
        uint32_t x;

        /* Only a window whose mean is where the last one's was (within a
         * count and a half and 6σ of two means): a part far below a count
         * shows its noise in no window, and then the only windows that can
         * tell are those with a turn or a knock in them, still by their
         * spread (a gon in 3 s: 1.5 mg) but not by their neighbours. */
        if (k->have_prev && fabs(d) <= 1.5 * step_ug + 6 * k->used_ug_q8[i] / 256.0 *
                                                        sqrt(2.0 / (w->count ? w->count : 1)) &&
            smamid_window_noise(&conv[i], w->mean_ug[i], w->std_ug_q8[i], w->count, &x) ==
                SMAMID_OK)
            smamid_noise_seen_add(&k->seen[i], x);
        k->prev_ug[i] = w->mean_ug[i];
        v = smamid_noise_choose(&k->seen[i], declared_ug_q8[i], &k->used_ug_q8[i],
                                &k->seen_ug_q8[i]);
        changed |= v != k->verdict[i];
        k->verdict[i] = v;
    }
    k->have_prev = 1;
    return changed;
}

const char *gw_noise_verdict_name(enum smamid_noise_verdict v)
{
    static const char *const name[] = {"unseen", "agrees", "more", "less", "undeclared"};

    return (unsigned)v < sizeof(name) / sizeof(name[0]) ? name[v] : "unseen";
}

int gw_pipeline_window(const struct gw_unit_cfg *c, const uint32_t noise_ug_q8[3],
                       const struct gw_baseline *base_in, const struct smamid_conv conv[3],
                       const struct smamid_reg_window *w, struct gw_tilt *t)
{
    struct smamid_cal_prep prep;
    struct smamid_acc3 raw;
    struct gw_baseline base = *base_in;
    uint32_t max_std = 0;
    int i, rc;

    memset(t, 0, sizeof(*t));
    /* on the unit's own code grid: each mean de-quantized with the part's
     * noise, with its σ and flat part; then the unit's calibration file, at
     * the window's temperature */
    host_window_acc(w, conv, noise_ug_q8, &raw);
    rc = smamid_cal_prepare(&c->cal, w->temp_mdegc, &prep);
    if (rc == SMAMID_OK)
        rc = smamid_cal_apply(&prep, raw.ug, t->acc.ug);
    if (rc != SMAMID_OK)
        return rc;
    t->have_acc = 1;
    t->temp_clamped = (prep.flags & SMAMID_CAL_PREP_CLAMPED) != 0;
    memcpy(t->acc.sigma_ug_q8, raw.sigma_ug_q8, sizeof(raw.sigma_ug_q8));
    memcpy(t->acc.flat_ug_q8, raw.flat_ug_q8, sizeof(raw.flat_ug_q8));
    for (i = 0; i < 3; i++)
        if (w->std_ug_q8[i] > max_std)
            max_std = w->std_ug_q8[i];
    /* still: no more spread than the part's own noise gives (a cheap part
     * has 6 mg of it), and never less than GW_STILL_STD_UG */
    {
        double lim = GW_STILL_STD_UG;

        for (i = 0; i < 3; i++)
            if (GW_STILL_NOISE_TIMES * noise_ug_q8[i] / 256.0 > lim)
                lim = GW_STILL_NOISE_TIMES * noise_ug_q8[i] / 256.0;
        t->still = max_std / 256.0 < lim;
    }
    t->sigma_change_ugon = UINT32_MAX;

    if (c->method == GW_METHOD_AUTO && base.have && !c->baseline_set) {
        /* the method the baseline's own window gives, for as long as it is
         * the baseline: a change is measured by one method. Chosen window
         * by window, a noisy unit with some roll flipped between methods
         * whose angles differ by gon, and each flip was a spike of change */
        int32_t ignored;
        uint32_t ignored_sigma;

        rc = smamid_tilt_auto(&c->mount, c->axis ? SMAMID_TILT_ABOUT_H2 : SMAMID_TILT_ABOUT_H1,
                              &base.acc, &t->method, &ignored, &ignored_sigma);
        if (rc == SMAMID_OK)
            rc = smamid_tilt(&c->mount, t->method, &t->acc, &t->angle_ugon, &t->sigma_ugon);
    } else if (c->method == GW_METHOD_AUTO) {
        rc = smamid_tilt_auto(&c->mount, c->axis ? SMAMID_TILT_ABOUT_H2 : SMAMID_TILT_ABOUT_H1,
                              &t->acc, &t->method, &t->angle_ugon, &t->sigma_ugon);
    } else {
        t->method = fixed_method(c);
        rc = smamid_tilt(&c->mount, t->method, &t->acc, &t->angle_ugon, &t->sigma_ugon);
    }
    if (rc != SMAMID_OK) {
        alarm_obs(c, &base, w, t); /* no change: only the data-quality alarms */
        return rc;
    }
    t->sigma_shown_ugon = t->sigma_ugon;

    /* the baseline: the config's angle, or the first still window */
    t->new_baseline = !c->baseline_set && !base.have && t->still;
    if (t->new_baseline)
        gw_baseline_take(t, &base);
    if (c->baseline_set) {
        t->have_change = 1;
        t->change_ugon = smamid_ugon_wrap((int64_t)t->angle_ugon - llround(c->baseline_gon * 1e6));
        t->sigma_change_ugon = t->sigma_ugon;
    } else if (base.have) {
        t->have_change =
            smamid_tilt_change(&c->mount, t->method, SMAMID_REF_ANGLE, &base.acc, &t->acc,
                               &t->change_ugon, &t->sigma_change_ugon) == SMAMID_OK;
        if (!t->have_change) { /* not a change of 0: none known */
            t->change_ugon = 0;
            t->sigma_change_ugon = UINT32_MAX;
        }
    }
    alarm_obs(c, &base, w, t);
    t->raw_change_ugon = t->change_ugon;
    t->raw_sigma_change_ugon = t->sigma_change_ugon;
    return SMAMID_OK;
}

static int32_t ugon_of(double gon)
{
    double u = gon * 1e6;

    return u >= INT32_MAX ? INT32_MAX : (u <= -INT32_MAX ? -INT32_MAX : (int32_t)llround(u));
}

int gw_pipeline_thermal(const struct gw_unit_cfg *c, struct host_thermal *th, double t_s,
                        const struct smamid_reg_window *w, struct gw_tilt *t)
{
    double raw[2], comp[2], sig[2], r, k;
    int ended, a;

    t->raw_change_ugon = t->change_ugon;
    t->raw_sigma_change_ugon = t->sigma_change_ugon;
    if (!t->have_change || !t->obs.have_change)
        return 0;
    for (a = 0; a < 2; a++)
        raw[a] = t->obs.change_ugon[a] / 1e6;
    ended = host_thermal_update(th, t_s, w->temp_mdegc / 1000.0, raw, comp, sig);
    if (!th->valid && !th->provisional)
        return ended;
    for (a = 0; a < 2; a++)
        t->obs.change_ugon[a] = ugon_of(comp[a]);
    /* the total, an angle between two gravity vectors: about x and y together
     * for the small changes it alarms on, scaled as they are */
    r = hypot(raw[0], raw[1]);
    k = r > 0 ? hypot(comp[0], comp[1]) / r : 1;
    t->obs.change_ugon[2] = ugon_of(t->obs.change_ugon[2] / 1e6 * k);
    t->change_ugon = t->obs.change_ugon[c->axis ? 1 : 0];
    if (t->sigma_change_ugon != UINT32_MAX) {
        double s = hypot(t->sigma_change_ugon / 1e6, sig[c->axis ? 1 : 0]) * 1e6;

        t->sigma_change_ugon = s >= UINT32_MAX - 1.0 ? UINT32_MAX - 1 : (uint32_t)llround(s);
    }
    return ended;
}

const double gw_noise_span_s[GW_NOISE_SPANS] = {3600, 86400, 7 * 86400};

/* The slow noise is used once it has been learned over at least this lag
 * (GW_NOISE_MIN_LAG_S, SMAMID_NOISE_MIN_PAIRS pairs of it: 12 hours of still
 * results): a lab's staircase of plateaus a few seconds long, or a unit's
 * first hours, teach it nothing to trust. */
static int learned(const struct smamid_noise *nz)
{
    unsigned j;

    for (j = 0; j < SMAMID_NOISE_LEVELS; j++)
        if (smamid_noise_lag_ms(nz, j) >= GW_NOISE_MIN_LAG_S * 1000 &&
            smamid_noise_pairs(nz, j) >= SMAMID_NOISE_MIN_PAIRS)
            return 1;
    return 0;
}

void gw_noise_start(struct gw_noise *n, int axis, uint32_t period_ms, uint32_t rate_window_ms)
{
    int a;

    memset(n, 0, sizeof(*n));
    n->axis = axis ? 1 : 0;
    for (a = 0; a < 2; a++)
        if (smamid_noise_init(&n->nz[a], period_ms ? period_ms : 1) != SMAMID_OK)
            smamid_noise_init(&n->nz[a], (uint32_t)SMAMID_NOISE_DAY_MS);
    smamid_noise_spread_init(&n->rate, rate_window_ms ? rate_window_ms : 1);
}

#define GW_NOISE_MAGIC 0x5A4E4D53u /* "SMNZ" */

void gw_noise_pack(const struct gw_noise *n, int64_t wall_ms, struct gw_noise_saved *out)
{
    memset(out, 0, sizeof(*out));
    out->magic = GW_NOISE_MAGIC;
    out->version = 1;
    out->size = (uint32_t)sizeof(*n);
    out->wall_ms = wall_ms;
    out->n = *n;
}

int gw_noise_unpack(struct gw_noise *n, const struct gw_noise_saved *saved, long len)
{
    if (len != (long)sizeof(*saved) || saved->magic != GW_NOISE_MAGIC || saved->version != 1 ||
        saved->size != sizeof(*n) || saved->n.axis != n->axis ||
        saved->n.nz[0].period_ms != n->nz[0].period_ms ||
        saved->n.rate.every_ms != n->rate.every_ms)
        return 0;
    *n = saved->n;
    return 1;
}

void gw_pipeline_noise(struct gw_noise *n, int64_t t_ms, int relearn, struct gw_tilt *t)
{
    struct gw_alarm_obs *obs = &t->obs;
    int64_t age;
    int a;

    t->white_sigma_change_ugon = t->sigma_change_ugon;
    t->sigma_shown_ugon = t->sigma_ugon;
    if (relearn)
        gw_noise_start(n, n->axis, n->nz[0].period_ms, n->rate.every_ms);
    if (t->new_baseline) {
        /* the changes start again from another origin: no pair across it */
        smamid_noise_break(&n->nz[0]);
        smamid_noise_break(&n->nz[1]);
        n->base_ms = t_ms;
        n->have_base = 1;
    }
    if (t_ms > n->last_ms)
        n->last_ms = t_ms;
    if (!t->have_change || t->sigma_change_ugon == UINT32_MAX)
        return;
    if (!n->have_first) {
        n->first_ms = t_ms;
        n->have_first = 1;
    }
    /* the baseline's age: from the store after a restart it is not known,
     * and at least the time this run has learned */
    age = t_ms - (n->have_base ? n->base_ms : n->first_ms);
    obs->sigma_change_ugon[n->axis] = t->sigma_change_ugon; /* with the thermal fit's own */
    for (a = 0; a < 2; a++) {
        uint32_t white = obs->sigma_change_ugon[a];
        uint64_t slow;
        double s;

        if (white == 0)
            continue; /* no change about this axis (a baseline given as an angle) */
        /* each result's own σ is its window's (the baseline's error is
         * common to every change, so no difference between two results
         * holds it; about the other axis, half the change's variance). A
         * window that is not still is motion, not noise: no pair spans it
         * (a slope that slips, a unit turned on a table, would otherwise
         * teach the model that the unit is noisy and hide its next move) */
        if (t->still) {
            uint32_t own = a == n->axis ? t->sigma_ugon : (uint32_t)(white / 1.41421356);

            /* a clock set back: no pair spans it either */
            if (smamid_noise_add(&n->nz[a], t_ms, obs->change_ugon[a], own) == SMAMID_EINVAL) {
                smamid_noise_break(&n->nz[a]);
                smamid_noise_add(&n->nz[a], t_ms, obs->change_ugon[a], own);
            }
        } else {
            smamid_noise_break(&n->nz[a]);
        }
        if (!learned(&n->nz[a]) ||
            smamid_noise_change_var(&n->nz[a], age > 0 ? (uint64_t)age : 0, &slow) != SMAMID_OK) {
            /* not known yet: a level stated in σ holds until it is (the
             * white part alone would let the heat of a unit's first day
             * through) */
            obs->sigma_change_ugon[a] = 0;
            continue;
        }
        s = sqrt((double)white * white + (double)slow);
        obs->sigma_change_ugon[a] = s >= UINT32_MAX - 1.0 ? UINT32_MAX - 1 : (uint32_t)llround(s);
    }
    if (obs->sigma_change_ugon[n->axis] != 0)
        t->sigma_change_ugon = obs->sigma_change_ugon[n->axis];
    {
        uint64_t level;

        if (learned(&n->nz[n->axis]) &&
            smamid_noise_mean_var(&n->nz[n->axis], &level) == SMAMID_OK) {
            double s = sqrt((double)t->sigma_ugon * t->sigma_ugon + (double)level);

            t->sigma_shown_ugon = s >= UINT32_MAX - 1.0 ? UINT32_MAX - 1 : (uint32_t)llround(s);
        }
    }
}

double gw_noise_slow_ugon(const struct gw_noise *n, double span_s)
{
    uint64_t v;

    if (!learned(&n->nz[n->axis]) ||
        smamid_noise_change_var(&n->nz[n->axis], (uint64_t)llround(span_s * 1000), &v) !=
            SMAMID_OK)
        return -1;
    return sqrt((double)v);
}

void gw_baseline_take(const struct gw_tilt *t, struct gw_baseline *base)
{
    base->have = 1;
    base->acc = t->acc;
}
