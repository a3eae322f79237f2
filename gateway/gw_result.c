/* SPDX-License-Identifier: MIT */
/* From an averaged window to the JSON a monitoring centre receives:
 * calibration, tilt with its predicted uncertainty, change since the
 * baseline, quality flags (docs/gateway.md, docs/schemas/). */
#define _POSIX_C_SOURCE 200809L
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "gw_result.h"

#include "gw_alarm.h"
#include "gw_gateway.h"
#include "gw_json.h"
#include "gw_pipeline.h"
#include "host_clock.h"
#include "host_log.h"
#include "host_window.h"

/* x, y, z: v / 10^decimals each */
static int add_vec(cJSON *o, const char *name, const int64_t v[3], unsigned decimals)
{
    cJSON *a = cJSON_AddObjectToObject(o, name);

    return a != NULL && gw_json_fixed(a, "x", v[0], decimals) &&
           gw_json_fixed(a, "y", v[1], decimals) && gw_json_fixed(a, "z", v[2], decimals);
}

static int add_angle(cJSON *o, const char *name, int32_t ugon, uint32_t sigma_ugon)
{
    cJSON *a = cJSON_AddObjectToObject(o, name);

    /* σ in both units: a consumer in degrees should not convert it. From
     * the unsigned µgon (up to UINT32_MAX near a singular point, where an
     * int32 would turn it negative), 0.9 ° a gon, rounded half up. */
    return a != NULL && gw_json_fixed(a, "gon", ugon, 6) &&
           gw_json_fixed(a, "deg", smamid_ugon_to_udeg(ugon), 6) &&
           gw_json_fixed(a, "sigma_gon", sigma_ugon, 6) &&
           gw_json_fixed(a, "sigma_deg", ((int64_t)sigma_ugon * 9 + 5) / 10, 6);
}

static void topic(const struct gw_config *c, const char *unit, const char *leaf, char *buf,
                  size_t n)
{
    snprintf(buf, n, "smamid/v1/%s/%s/%s", c->site, unit, leaf);
}

/* The fit's numbers between the runtime's and the saved state's. */
static void fit_copy(struct host_thermal *th, struct gw_thermal_fit *f, int to_saved)
{
    int a;

    if (to_saved) {
        f->valid = 1;
        f->tau_index = th->tau_index;
        f->tmean_c = th->tmean_c;
    } else {
        th->valid = 1;
        th->learning = 0;
        th->tau_index = f->tau_index;
        th->tmean_c = f->tmean_c;
    }
    for (a = 0; a < 2; a++) {
        double *src[3] = {&th->k_gon_per_c[a], &th->sigma_k[a], &th->zero_gon[a]};
        double *dst[3] = {&f->k_gon_per_c[a], &f->sigma_k[a], &f->zero_gon[a]};
        int i;

        for (i = 0; i < 3; i++) {
            if (to_saved)
                *dst[i] = *src[i];
            else
                *src[i] = *dst[i];
        }
    }
}

void gw_thermal_start(struct gw_unit_rt *u, struct gw_store *store, int forget)
{
    const struct gw_unit_cfg *c = u->ucfg;
    struct gw_thermal_fit *f = &u->persist.thermal;
    struct host_thermal *th = &u->thermal;

    if (forget)
        memset(&u->persist.thermal, 0, sizeof(u->persist.thermal));
    host_thermal_start(th, c->thermal_fit_days * 86400, c->thermal_min_range_c,
                       c->thermal_max_trend);
    gw_unit_clock_start(&u->thermal_clock, u->restarts);
    /* the noise learned so far, kept in the store (learnt again with a new
     * fit: a change less another heat is another series) */
    {
        double p = c->publish_interval_s > u->cfg->poll_interval_s ? c->publish_interval_s
                                                                    : u->cfg->poll_interval_s;
        static struct gw_noise_saved saved; /* the poll threads start one by one */

        gw_noise_start(&u->noise, c->axis,
                       (uint32_t)llround(p * (c->average > 1 ? c->average : 1) * 1000),
                       c->alarm.rate_window_ms);
        gw_unit_clock_start(&u->noise_clock, u->restarts);
        if (!forget && store != NULL &&
            gw_noise_unpack(&u->noise, &saved,
                            gw_store_noise_load(store, c->name, &saved, sizeof(saved)))) {
            int64_t missed = host_now_ms() - saved.wall_ms;

            u->noise_clock.clock_ms = u->noise_clock.win_clock_ms =
                u->noise.last_ms + (missed > 0 ? missed : 0);
            host_log(LOG_INFO, "unit %s: its noise as learned before", c->name);
        }
        u->noise_saved_ms = 0;
    }
    if (c->thermal_fit_days > 0 && f->valid && f->tau_index < HOST_THERMAL_TAUS)
        fit_copy(th, f, 0);
}

/* The fit learns from this result and gives the change less the heat (the
 * raw one beside it); a fit made or refused is said once, and a fit made is
 * kept with the unit's state from this result on. */
static int thermal(struct gw_unit_rt *u, const struct smamid_reg_window *w, struct gw_tilt *t)
{
    const struct gw_unit_cfg *c = u->ucfg;
    struct host_thermal *th = &u->thermal;
    double t_s;

    if (c->thermal_fit_days <= 0 || c->baseline_set)
        return 0;
    t_s = (double)gw_unit_clock_window(&u->thermal_clock, u->restarts, w->end_uptime_ms) / 1000.0;
    if (!gw_pipeline_thermal(c, th, t_s, w, t))
        return 0;
    if (!th->valid) {
        host_log(LOG_WARNING, "unit %s: thermal fit refused: %s (learning again for %g days)",
                 c->name, th->why, c->thermal_fit_days);
        return 0;
    }
    host_log(LOG_NOTICE,
             "unit %s: thermal fit over %g days: %+.5f gon/degC about x, %+.5f about y, lag "
             "%.2f h, trend %+.4f gon/day, residual %.4f gon",
             c->name, c->thermal_fit_days, th->k_gon_per_c[0], th->k_gon_per_c[1],
             host_thermal_tau_s(th) / 3600, th->trend_gon_day[c->axis ? 1 : 0],
             th->resid_gon[c->axis ? 1 : 0]);
    fit_copy(th, &u->persist.thermal, 1);
    return 1;
}

/* What the result says of the slow noise: the σ of a change over 1 hour, 1
 * day and 7 days beyond the two results' own (docs/schemas/tilt.schema.json,
 * noise), null while too little is learned. */
static int add_noise(cJSON *o, const struct gw_unit_rt *u)
{
    static const char *const name[GW_NOISE_SPANS] = {"slow_gon_1h", "slow_gon_1d",
                                                      "slow_gon_7d"};
    cJSON *j = cJSON_AddObjectToObject(o, "noise");
    int i;

    if (j == NULL)
        return 0;
    for (i = 0; i < GW_NOISE_SPANS; i++) {
        double v = gw_noise_slow_ugon(&u->noise, gw_noise_span_s[i]);

        if (v < 0 ? cJSON_AddNullToObject(j, name[i]) == NULL
                  : !gw_json_real(j, name[i], v / 1e6, 6))
            return 0;
    }
    return 1;
}

/* What the result says of the fit: its state, the change before it, and
 * what it found (docs/schemas/tilt.schema.json, thermal). */
static int add_thermal(cJSON *o, const struct gw_unit_rt *u, const struct gw_tilt *t)
{
    const struct host_thermal *th = &u->thermal;
    const char *state;
    cJSON *j;

    if (u->ucfg->thermal_fit_days <= 0 || u->ucfg->baseline_set)
        return cJSON_AddNullToObject(o, "thermal") != NULL;
    state = th->valid ? "fitted" : (th->provisional ? "provisional" : "learning");
    j = cJSON_AddObjectToObject(o, "thermal");
    if (j == NULL || !cJSON_AddStringToObject(j, "state", state))
        return 0;
    if (t->have_change ? !add_angle(j, "change_raw", t->raw_change_ugon, t->raw_sigma_change_ugon)
                       : !cJSON_AddNullToObject(j, "change_raw"))
        return 0;
    if (th->valid || th->provisional) {
        gw_json_real(j, "gon_per_degc_x", th->k_gon_per_c[0], 6);
        gw_json_real(j, "gon_per_degc_y", th->k_gon_per_c[1], 6);
        gw_json_real(j, "lag_h", host_thermal_tau_s(th) / 3600, 2);
    }
    if (th->why[0] != '\0')
        cJSON_AddStringToObject(j, "refused", th->why);
    return 1;
}

/* A baseline reset asked by a command, or another physical unit under the
 * name (gw_poll.c, said there): either way a new reference, whose heat is
 * learnt again from it. */
static void take_resets(struct gw_bus_rt *bus, struct gw_unit_rt *u)
{
    if (atomic_exchange(&u->reset_baseline, 0)) { /* a second command meanwhile is not lost */
        u->persist.base.have = 0;
        gw_thermal_start(u, bus->store, 1);
        host_log(LOG_NOTICE, "unit %s: baseline reset on command (thermal fit learnt again)",
                 u->ucfg->name);
    }
    if (u->other_unit) {
        u->other_unit = 0;
        u->persist.base.have = 0;
        gw_thermal_start(u, bus->store, 1);
    }
}

/* The declared noise against what the still windows show: a verdict that
 * changes is said and published in the unit's status. */
static void check_noise(struct gw_bus_rt *bus, struct gw_unit_rt *u,
                        const struct smamid_reg_window *w, const struct gw_tilt *t, int64_t now_ms)
{
    const struct gw_unit_cfg *c = u->ucfg;
    const struct gw_noise_check *k = &u->noise_check;
    int i;

    if (!t->still) {
        u->noise_check.have_prev = 0; /* the next window's neighbour moved */
        return;
    }
    if (!gw_noise_check_update(&u->noise_check, c->noise_ug_q8, u->conv, w))
        return;
    for (i = 0; i < 3; i++)
        if (k->verdict[i] == SMAMID_NOISE_MORE || k->verdict[i] == SMAMID_NOISE_LESS)
            host_log(LOG_WARNING,
                     "unit %s: %c noise declared %.3f mg, its windows show %.3f mg: "
                     "%s is used (noise_mg in its [unit] section)",
                     c->name, 'x' + i, c->noise_ug_q8[i] / 256e3, k->seen_ug_q8[i] / 256e3,
                     k->verdict[i] == SMAMID_NOISE_MORE ? "the larger, what they show,"
                                                         : "the larger, the declared,");
    (void)gw_status_store(bus, u, now_ms);
}

/* The tilt message of docs/schemas/tilt.schema.json (its alarm part from the
 * unit's alarms, which see the window here): NULL when out of memory. */
static char *tilt_json(struct gw_unit_rt *u, const struct smamid_reg_window *w,
                       const struct gw_tilt *t, uint64_t seq, int64_t now_ms)
{
    int64_t mean_ug[3], std_g_e14[3];
    cJSON *o, *q;
    char *json;
    int i;

    for (i = 0; i < 3; i++) {
        mean_ug[i] = t->acc.ug[i];
        /* µg / 256 in g: 1 / 256 is 390625e-8 exactly, so 14 places hold it */
        std_g_e14[i] = (int64_t)w->std_ug_q8[i] * 390625;
    }
    o = gw_json_head("smamid/v1/tilt", u, now_ms);
    if (o == NULL || !gw_json_int(o, "seq", (int64_t)seq) ||
        !gw_json_int(o, "unit_window_seq", w->seq) || !add_vec(o, "acc_g", mean_ug, 6) ||
        !add_vec(o, "std_g", std_g_e14, 14) || !gw_json_int(o, "samples", w->count) ||
        !gw_json_fixed(o, "temperature_c", w->temp_mdegc, 3) ||
        !cJSON_AddStringToObject(o, "method", host_method_name(t->method)) ||
        !add_angle(o, "angle", t->angle_ugon, t->sigma_shown_ugon) ||
        (t->have_change ? !add_angle(o, "change", t->change_ugon, t->sigma_change_ugon)
                        : !cJSON_AddNullToObject(o, "change")) ||
        !add_thermal(o, u, t) || !add_noise(o, u)) {
        cJSON_Delete(o);
        return NULL;
    }
    q = cJSON_AddObjectToObject(o, "quality");
    cJSON_AddBoolToObject(q, "still", t->still);
    cJSON_AddBoolToObject(q, "saturated", (w->flags & SMAMID_WIN_SATURATED) != 0);
    cJSON_AddBoolToObject(q, "calibrated", u->ucfg->has_cal || (w->flags & SMAMID_WIN_CALIBRATED));
    cJSON_AddBoolToObject(q, "temp_clamped", t->temp_clamped);
    gw_json_int(q, "missed_windows", (int64_t)u->missed_windows);
    gw_json_fixed(o, "unit_uptime_s", w->end_uptime_ms, 3);
    gw_alarm_window(u, &t->obs, o);
    json = cJSON_PrintUnformatted(o);
    cJSON_Delete(o);
    return json;
}

int gw_result_store(struct gw_bus_rt *bus, struct gw_unit_rt *u, const struct smamid_reg_window *w,
                    int64_t now_ms)
{
    const struct gw_unit_cfg *c = u->ucfg;
    struct gw_tilt t;
    struct gw_baseline base_before;
    uint64_t seq;
    char tp[256], *json;
    int rc;

    take_resets(bus, u);
    rc = gw_pipeline_window(c, u->noise_check.used_ug_q8, &u->persist.base, u->conv, w, &t);
    if (!t.have_acc) {
        host_log(LOG_ERR, "unit %s: calibration cannot be applied", c->name);
        return -1;
    }
    if (rc != SMAMID_OK) {
        cJSON *none = cJSON_CreateObject();

        host_log(LOG_WARNING, "unit %s: no angle from window %u: %s", c->name, w->seq,
                 smamid_strerror(rc));
        /* no result, but the data-quality alarms still see the window (a
         * saturated one is often why there is no angle) */
        if (none != NULL)
            gw_alarm_window(u, &t.obs, none);
        cJSON_Delete(none);
        if (gw_alarm_commit(bus, u, now_ms))
            (void)gw_status_store(bus, u, now_ms);
        return -1;
    }
    check_noise(bus, u, w, &t, now_ms);
    /* a baseline is the first still window whose result was stored: taken
     * back below when the put fails */
    base_before = u->persist.base;
    if (t.new_baseline)
        gw_baseline_take(&t, &u->persist.base);
    {
        int refit = thermal(u, w, &t);
        int64_t t_ms = gw_unit_clock_window(&u->noise_clock, u->restarts, w->end_uptime_ms);

        gw_pipeline_noise(&u->noise, t_ms, refit, &t);
    }
    /* the next sequence number is taken only if the message is stored */
    seq = u->persist.seq + 1;
    json = tilt_json(u, w, &t, seq, now_ms);
    if (json == NULL) {
        host_log(LOG_ERR, "unit %s: window %u: out of memory for its result", c->name, w->seq);
        u->persist.base = base_before;
        return -1;
    }
    topic(u->cfg, c->name, "tilt", tp, sizeof(tp));
    u->persist.seq = seq;
    /* the learned noise with the unit's state once an hour: kilobytes */
    if (now_ms - u->noise_saved_ms >= GW_NOISE_SAVE_MS || now_ms < u->noise_saved_ms) {
        gw_noise_pack(&u->noise, host_now_ms(), &u->noise_pack);
        u->persist.noise = &u->noise_pack;
        u->persist.noise_len = sizeof(u->noise_pack);
    }
    rc = gw_store_put(bus->store, GW_KIND_RESULT, tp, json, strlen(json), u->cfg->qos, 0, now_ms,
                      c->name, &u->persist);
    if (rc == 0 && u->persist.noise != NULL)
        u->noise_saved_ms = now_ms;
    u->persist.noise = NULL;
    if (rc != 0) {
        /* not stored: the number is used again, the baseline not taken */
        u->persist.seq = seq - 1;
        u->persist.base = base_before;
        host_log(LOG_ERR, "unit %s: the result of window %u is lost (the store said why)%s",
                 c->name, w->seq, t.new_baseline ? ": its baseline is taken again" : "");
    }
    free(json);
    if (gw_alarm_commit(bus, u, now_ms))
        (void)gw_status_store(bus, u, now_ms);
    return rc;
}

int gw_raw_store(struct gw_bus_rt *bus, struct gw_unit_rt *u, const struct smamid_reg_ring_header *h,
                 const int16_t (*samples)[3], int64_t now_ms)
{
    uint32_t first = h->first_seq, skip = 0, i;
    unsigned long lost = 0;
    char tp[256], *json;
    cJSON *o, *arr;
    int rc;

    if (h->count == 0)
        return 0;
    if (u->have_raw) {
        uint32_t end = first + h->count;

        /* the ring only moves forward; an end behind ours means the unit restarted
         * (its sample numbers start again at 0): take the whole ring */
        if (end == u->next_raw_seq)
            return 0; /* nothing new */
        if (end > u->next_raw_seq) {
            if (first <= u->next_raw_seq)
                skip = u->next_raw_seq - first; /* already stored */
            else
                lost = first - u->next_raw_seq; /* gone before we asked */
        }
    }
    o = gw_json_head("smamid/v1/raw", u, now_ms);
    if (o == NULL)
        goto no_memory;
    gw_json_int(o, "first_seq", first + skip);
    gw_json_int(o, "count", h->count - skip);
    gw_json_fixed(o, "temperature_c", h->temp_mdegc, 3);
    gw_json_int(o, "lost_samples", (int64_t)(u->raw_lost + lost));
    arr = cJSON_AddArrayToObject(o, "counts");
    for (i = skip; i < h->count; i++) {
        const int v[3] = {samples[i][0], samples[i][1], samples[i][2]};

        cJSON_AddItemToArray(arr, cJSON_CreateIntArray(v, 3));
    }
    json = cJSON_PrintUnformatted(o);
    cJSON_Delete(o);
    if (json == NULL)
        goto no_memory;
    topic(u->cfg, u->ucfg->name, "raw", tp, sizeof(tp));
    /* the store says why it fails; nothing is taken then, and the ring,
     * read again next cycle, gives the same samples */
    rc = gw_store_put(bus->store, GW_KIND_RAW, tp, json, strlen(json), u->cfg->qos, 0, now_ms,
                      NULL, NULL);
    free(json);
    if (rc == 0) {
        u->next_raw_seq = first + h->count;
        u->have_raw = 1;
        u->raw_lost += lost;
    }
    return rc;
no_memory:
    host_log(LOG_ERR, "unit %s: out of memory for its raw samples (asked again next cycle)",
             u->ucfg->name);
    return -1;
}

/* The part's noise per axis, mg, as declared (null: unknown), as its still
 * windows show it (null: none could tell yet) and as used, with the verdict */
static void add_noise_check(cJSON *o, const struct gw_unit_rt *u)
{
    const struct gw_noise_check *k = &u->noise_check;
    cJSON *n = cJSON_AddObjectToObject(o, "noise"), *d, *s, *us, *v;
    int i;

    if (n == NULL)
        return;
    d = cJSON_AddArrayToObject(n, "declared_mg");
    s = cJSON_AddArrayToObject(n, "seen_mg");
    us = cJSON_AddArrayToObject(n, "used_mg");
    v = cJSON_AddArrayToObject(n, "verdict");
    if (d == NULL || s == NULL || us == NULL || v == NULL)
        return;
    for (i = 0; i < 3; i++) {
        uint32_t dq = u->ucfg->noise_ug_q8[i];

        cJSON_AddItemToArray(d, dq ? cJSON_CreateNumber(round(dq / 256.0) / 1000)
                                   : cJSON_CreateNull());
        cJSON_AddItemToArray(s, k->verdict[i] != SMAMID_NOISE_UNSEEN
                                    ? cJSON_CreateNumber(round(k->seen_ug_q8[i] / 256.0) / 1000)
                                    : cJSON_CreateNull());
        cJSON_AddItemToArray(us, k->used_ug_q8[i]
                                     ? cJSON_CreateNumber(round(k->used_ug_q8[i] / 256.0) / 1000)
                                     : cJSON_CreateNull());
        cJSON_AddItemToArray(v, cJSON_CreateString(gw_noise_verdict_name(k->verdict[i])));
    }
}

int gw_status_store(struct gw_bus_rt *bus, struct gw_unit_rt *u, int64_t now_ms)
{
    static const char *const st[] = {"unknown", "online", "offline", "fault"};
    char tp[256], *json;
    cJSON *o = gw_json_head("smamid/v1/unit-status", u, now_ms), *cnt;
    int rc;

    u->status_unsaved = 1; /* until it is stored; tried again in 10 s at the soonest */
    u->status_retry_at = host_mono() + 10;
    if (o == NULL) {
        host_log(LOG_ERR, "unit %s: out of memory for its status (tried again next cycle)",
                 u->ucfg->name);
        return -1;
    }
    cJSON_AddStringToObject(o, "bus", bus->bcfg->name);
    gw_json_int(o, "address", u->ucfg->address);
    cJSON_AddStringToObject(o, "status", st[u->status]);
    cJSON_AddStringToObject(o, "reason", u->reason);
    cnt = cJSON_AddObjectToObject(o, "counters");
    gw_json_int(cnt, "requests", (int64_t)u->requests);
    gw_json_int(cnt, "timeouts", (int64_t)u->timeouts);
    gw_json_int(cnt, "crc_errors", (int64_t)u->crc_errors);
    gw_json_int(cnt, "exceptions", (int64_t)u->exceptions);
    gw_json_int(cnt, "other_errors", (int64_t)u->other_errors);
    gw_json_int(cnt, "windows", (int64_t)u->windows);
    gw_json_int(cnt, "missed_windows", (int64_t)u->missed_windows);
    gw_json_int(cnt, "unit_restarts", (int64_t)u->restarts);
    gw_json_int(cnt, "stray_bytes", (int64_t)u->stray_bytes);
    gw_json_int(cnt, "line_busy_ms", (int64_t)(u->line_busy_s * 1000));
    add_noise_check(o, u);
    gw_alarm_status(u, o);
    json = cJSON_PrintUnformatted(o);
    cJSON_Delete(o);
    if (json == NULL) {
        host_log(LOG_ERR, "unit %s: out of memory for its status (tried again next cycle)",
                 u->ucfg->name);
        return -1;
    }
    topic(u->cfg, u->ucfg->name, "status", tp, sizeof(tp));
    /* the store says why it fails */
    rc = gw_store_put(bus->store, GW_KIND_STATUS, tp, json, strlen(json), 1, 1, now_ms, NULL, NULL);
    free(json);
    if (rc == 0)
        u->status_unsaved = 0;
    return rc;
}
