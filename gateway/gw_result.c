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

#include "gw_alarm.h"
#include "gw_gateway.h"
#include "gw_log.h"

/* A window whose axes move more than this is not a still plateau. */
#define STILL_STD_UG 2000.0

int64_t gw_now_ms(void)
{
    struct timespec ts;

    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

double gw_mono(void)
{
    struct timespec ts;

    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec / 1e9;
}

void gw_iso8601(int64_t ms, char *buf, size_t n)
{
    time_t s = (time_t)(ms / 1000);
    struct tm tm;
    char t[32];

    gmtime_r(&s, &tm);
    strftime(t, sizeof(t), "%Y-%m-%dT%H:%M:%S", &tm);
    snprintf(buf, n, "%s.%03dZ", t, (int)(ms % 1000));
}

cJSON *gw_json_head(const char *schema, const struct gw_unit_rt *u, int64_t now_ms)
{
    cJSON *o = cJSON_CreateObject();
    char when[40];

    gw_iso8601(now_ms, when, sizeof(when));
    cJSON_AddStringToObject(o, "schema", schema);
    cJSON_AddStringToObject(o, "site", u->cfg->site);
    cJSON_AddStringToObject(o, "gateway", u->cfg->id);
    cJSON_AddStringToObject(o, "unit", u->ucfg->name);
    cJSON_AddNumberToObject(o, "time_ms", (double)now_ms);
    cJSON_AddStringToObject(o, "time", when);
    return o;
}

static const char *const method_names[] = {"x", "y", "z", "biaxial", "biaxial", "triaxial",
                                           "triaxial", "inclination"};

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

void gw_steps_of(const uint16_t sens_lsb_per_g[3], uint32_t ret_step_ug_q8[3])
{
    int i;

    for (i = 0; i < 3; i++) {
        struct smamid_conv conv;

        /* a unit that reports an impossible sensitivity: its nominal 12-bit one */
        if (smamid_conv_init(&conv, sens_lsb_per_g[i]) != SMAMID_OK)
            smamid_conv_init(&conv, 1024u);
        ret_step_ug_q8[i] = smamid_conv_step_ug_q8(&conv);
    }
}

void gw_window_sigma(const struct smamid_reg_window *w, const uint32_t step_ug_q8[3],
                     uint32_t ret_sigma_ug_q8[3])
{
    int i;

    for (i = 0; i < 3; i++)
        smamid_sem_quantized(w->std_ug_q8[i], w->count ? w->count : 1u, step_ug_q8[i],
                             &ret_sigma_ug_q8[i]);
}

static int add_vec(cJSON *o, const char *name, const double v[3])
{
    cJSON *a = cJSON_AddObjectToObject(o, name);

    return a != NULL && cJSON_AddNumberToObject(a, "x", v[0]) &&
           cJSON_AddNumberToObject(a, "y", v[1]) && cJSON_AddNumberToObject(a, "z", v[2]);
}

static int add_angle(cJSON *o, const char *name, int32_t ugon, uint32_t sigma_ugon)
{
    cJSON *a = cJSON_AddObjectToObject(o, name);

    return a != NULL && cJSON_AddNumberToObject(a, "gon", ugon / 1e6) &&
           cJSON_AddNumberToObject(a, "deg", smamid_ugon_to_udeg(ugon) / 1e6) &&
           cJSON_AddNumberToObject(a, "sigma_gon", sigma_ugon / 1e6);
}

static void topic(const struct gw_config *c, const char *unit, const char *leaf, char *buf,
                  size_t n)
{
    snprintf(buf, n, "smamid/v1/%s/%s/%s", c->site, unit, leaf);
}

/* The changes the alarms watch: about x (h1) and y (h2), each by the unit's
 * method when it is the unit's axis and tri-axially otherwise, and the
 * total (the angle between the baseline's and today's gravity). A baseline
 * given in the config is an angle only: then only the unit's axis is known. */
static void alarm_obs(const struct gw_unit_rt *u, const struct smamid_acc3 *acc, int have_change,
                      int32_t change, const struct smamid_reg_window *w, struct gw_alarm_obs *obs)
{
    const struct gw_unit_cfg *c = u->ucfg;
    static const enum smamid_tilt_method other[2] = {SMAMID_TILT_PITCH, SMAMID_TILT_TRI_H2};
    int k;

    memset(obs, 0, sizeof(*obs));
    obs->have_change = have_change;
    for (k = 0; k < 2 && obs->have_change; k++) {
        struct smamid_acc3 base;

        if (k == c->axis) {
            obs->change_ugon[k] = change;
            continue;
        }
        if (!u->persist.have_baseline)
            continue;
        memcpy(base.ug, u->persist.base_ug, sizeof(base.ug));
        memset(base.sigma_ug_q8, 0, sizeof(base.sigma_ug_q8));
        if (smamid_tilt_change(&c->mount, other[k], SMAMID_REF_ANGLE, &base, acc,
                               &obs->change_ugon[k], NULL) != SMAMID_OK)
            obs->change_ugon[k] = 0;
    }
    if (u->persist.have_baseline && !c->baseline_set &&
        smamid_tilt_between(u->persist.base_ug, acc->ug, &obs->change_ugon[2]) != SMAMID_OK)
        obs->change_ugon[2] = 0;
    memcpy(obs->acc_ug, acc->ug, sizeof(obs->acc_ug));
    obs->temp_mdegc = w->temp_mdegc;
    obs->saturated = (w->flags & SMAMID_WIN_SATURATED) != 0;
    obs->window_seq = w->seq;
    obs->end_uptime_ms = w->end_uptime_ms;
}

int gw_result_store(struct gw_bus_rt *bus, struct gw_unit_rt *u, const struct smamid_reg_window *w,
                    int64_t now_ms)
{
    const struct gw_unit_cfg *c = u->ucfg;
    struct smamid_cal_prep prep;
    struct smamid_acc3 acc;
    enum smamid_tilt_method m;
    int32_t raw[3], cal[3], angle, change;
    uint32_t sigma, sigma_change;
    uint64_t seq;
    double mean_g[3], std_g[3], max_std = 0;
    char when[40], tp[256], *json;
    struct gw_alarm_obs obs;
    cJSON *o, *q;
    int i, rc, still, have_change, new_baseline;

    for (i = 0; i < 3; i++)
        raw[i] = w->mean_ug[i];
    /* the unit's own calibration file, at the window's temperature */
    if (smamid_cal_prepare(&c->cal, w->temp_mdegc, &prep) != SMAMID_OK ||
        smamid_cal_apply(&prep, raw, cal) != SMAMID_OK) {
        gw_log(LOG_ERR, "unit %s: calibration cannot be applied", c->name);
        return -1;
    }
    gw_window_sigma(w, u->step_ug_q8, acc.sigma_ug_q8);
    for (i = 0; i < 3; i++) {
        double std = w->std_ug_q8[i] / 256.0;

        acc.ug[i] = cal[i];
        mean_g[i] = cal[i] / 1e6;
        std_g[i] = std / 1e6;
        if (std > max_std)
            max_std = std;
    }
    still = max_std < STILL_STD_UG;

    if (c->method == GW_METHOD_AUTO)
        rc = smamid_tilt_auto(&c->mount, c->axis ? SMAMID_TILT_ABOUT_H2 : SMAMID_TILT_ABOUT_H1,
                              &acc, &m, &angle, &sigma);
    else {
        m = fixed_method(c);
        rc = smamid_tilt(&c->mount, m, &acc, &angle, &sigma);
    }
    if (rc != SMAMID_OK) {
        cJSON *none = cJSON_CreateObject();

        gw_log(LOG_WARNING, "unit %s: no angle from window %u: %s", c->name, w->seq,
               smamid_strerror(rc));
        /* no result, but the data-quality alarms still see the window (a
         * saturated one is often why there is no angle) */
        alarm_obs(u, &acc, 0, 0, w, &obs);
        if (none != NULL)
            gw_alarm_window(u, &obs, none);
        cJSON_Delete(none);
        gw_alarm_commit(bus, u, now_ms);
        return -1;
    }

    /* the baseline: the config's, or the first still window (kept in the store) */
    if (u->reset_baseline) {
        u->persist.have_baseline = 0;
        u->reset_baseline = 0;
        gw_log(LOG_NOTICE, "unit %s: baseline reset on command", c->name);
    }
    new_baseline = !c->baseline_set && !u->persist.have_baseline && still;
    if (new_baseline) {
        memcpy(u->persist.base_ug, acc.ug, sizeof(acc.ug));
        memcpy(u->persist.base_sigma_ug_q8, acc.sigma_ug_q8, sizeof(acc.sigma_ug_q8));
        u->persist.have_baseline = 1;
        gw_log(LOG_INFO, "unit %s: baseline from window %u", c->name, w->seq);
    }
    have_change = c->baseline_set || u->persist.have_baseline;
    if (c->baseline_set) {
        change = smamid_ugon_wrap((int64_t)angle - llround(c->baseline_gon * 1e6));
        sigma_change = sigma;
    } else if (u->persist.have_baseline) {
        struct smamid_acc3 base;

        memcpy(base.ug, u->persist.base_ug, sizeof(base.ug));
        memcpy(base.sigma_ug_q8, u->persist.base_sigma_ug_q8, sizeof(base.sigma_ug_q8));
        if (smamid_tilt_change(&c->mount, m, SMAMID_REF_ANGLE, &base, &acc, &change,
                               &sigma_change) != SMAMID_OK) {
            change = 0;
            sigma_change = UINT32_MAX;
            have_change = 0; /* not a change of 0: none known */
        }
    } else {
        change = 0;
        sigma_change = UINT32_MAX;
    }
    alarm_obs(u, &acc, have_change, change, w, &obs);
    obs.new_baseline = new_baseline;

    /* the next sequence number is taken only if the message is stored */
    seq = u->persist.seq + 1;
    o = cJSON_CreateObject();
    gw_iso8601(now_ms, when, sizeof(when));
    if (o == NULL || !cJSON_AddStringToObject(o, "schema", "smamid/v1/tilt") ||
        !cJSON_AddStringToObject(o, "site", u->cfg->site) ||
        !cJSON_AddStringToObject(o, "gateway", u->cfg->id) ||
        !cJSON_AddStringToObject(o, "unit", c->name) ||
        !cJSON_AddNumberToObject(o, "seq", (double)seq) ||
        !cJSON_AddNumberToObject(o, "unit_window_seq", w->seq) ||
        !cJSON_AddNumberToObject(o, "time_ms", (double)now_ms) ||
        !cJSON_AddStringToObject(o, "time", when) || !add_vec(o, "acc_g", mean_g) ||
        !add_vec(o, "std_g", std_g) || !cJSON_AddNumberToObject(o, "samples", w->count) ||
        !cJSON_AddNumberToObject(o, "temperature_c", w->temp_mdegc / 1000.0) ||
        !cJSON_AddStringToObject(o, "method", method_names[m]) ||
        !add_angle(o, "angle", angle, sigma) ||
        (u->persist.have_baseline || c->baseline_set
             ? !add_angle(o, "change", change, sigma_change)
             : !cJSON_AddNullToObject(o, "change"))) {
        cJSON_Delete(o);
        return -1;
    }
    q = cJSON_AddObjectToObject(o, "quality");
    cJSON_AddBoolToObject(q, "still", still);
    cJSON_AddBoolToObject(q, "saturated", (w->flags & SMAMID_WIN_SATURATED) != 0);
    cJSON_AddBoolToObject(q, "calibrated", u->ucfg->has_cal || (w->flags & SMAMID_WIN_CALIBRATED));
    cJSON_AddBoolToObject(q, "temp_clamped", (prep.flags & SMAMID_CAL_PREP_CLAMPED) != 0);
    cJSON_AddNumberToObject(q, "missed_windows", (double)u->missed_windows);
    cJSON_AddNumberToObject(o, "unit_uptime_s", w->end_uptime_ms / 1000.0);
    gw_alarm_window(u, &obs, o);
    json = cJSON_PrintUnformatted(o);
    cJSON_Delete(o);
    if (json == NULL)
        return -1;
    topic(u->cfg, c->name, "tilt", tp, sizeof(tp));
    u->persist.seq = seq;
    rc = gw_store_put(bus->store, GW_KIND_RESULT, tp, json, strlen(json), u->cfg->qos, 0, now_ms,
                      c->name, &u->persist);
    if (rc != 0)
        u->persist.seq = seq - 1; /* not stored: the number is used again */
    free(json);
    gw_alarm_commit(bus, u, now_ms);
    return rc;
}

int gw_raw_store(struct gw_bus_rt *bus, struct gw_unit_rt *u, const struct smamid_reg_ring_header *h,
                 const int16_t (*samples)[3], int64_t now_ms)
{
    uint32_t first = h->first_seq, skip = 0, i;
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
                u->raw_lost += first - u->next_raw_seq; /* gone before we asked */
        }
    }
    o = cJSON_CreateObject();
    if (o == NULL)
        return -1;
    cJSON_AddStringToObject(o, "schema", "smamid/v1/raw");
    cJSON_AddStringToObject(o, "unit", u->ucfg->name);
    cJSON_AddNumberToObject(o, "first_seq", first + skip);
    cJSON_AddNumberToObject(o, "count", h->count - skip);
    cJSON_AddNumberToObject(o, "time_ms", (double)now_ms);
    cJSON_AddNumberToObject(o, "temperature_c", h->temp_mdegc / 1000.0);
    cJSON_AddNumberToObject(o, "lost_samples", (double)u->raw_lost);
    arr = cJSON_AddArrayToObject(o, "counts");
    for (i = skip; i < h->count; i++) {
        const int v[3] = {samples[i][0], samples[i][1], samples[i][2]};

        cJSON_AddItemToArray(arr, cJSON_CreateIntArray(v, 3));
    }
    json = cJSON_PrintUnformatted(o);
    cJSON_Delete(o);
    if (json == NULL)
        return -1;
    topic(u->cfg, u->ucfg->name, "raw", tp, sizeof(tp));
    rc = gw_store_put(bus->store, GW_KIND_RAW, tp, json, strlen(json), u->cfg->qos, 0, now_ms,
                      NULL, NULL);
    free(json);
    if (rc == 0) {
        u->next_raw_seq = first + h->count;
        u->have_raw = 1;
    }
    return rc;
}

int gw_status_store(struct gw_bus_rt *bus, struct gw_unit_rt *u, int64_t now_ms)
{
    static const char *const st[] = {"unknown", "online", "offline", "fault"};
    char tp[256], when[40], *json;
    cJSON *o = cJSON_CreateObject(), *cnt;
    int rc;

    if (o == NULL)
        return -1;
    gw_iso8601(now_ms, when, sizeof(when));
    cJSON_AddStringToObject(o, "schema", "smamid/v1/unit-status");
    cJSON_AddStringToObject(o, "unit", u->ucfg->name);
    cJSON_AddStringToObject(o, "gateway", u->cfg->id);
    cJSON_AddStringToObject(o, "bus", bus->bcfg->name);
    cJSON_AddNumberToObject(o, "address", u->ucfg->address);
    cJSON_AddStringToObject(o, "status", st[u->status]);
    cJSON_AddStringToObject(o, "reason", u->reason);
    cJSON_AddNumberToObject(o, "time_ms", (double)now_ms);
    cJSON_AddStringToObject(o, "time", when);
    cnt = cJSON_AddObjectToObject(o, "counters");
    cJSON_AddNumberToObject(cnt, "requests", (double)u->requests);
    cJSON_AddNumberToObject(cnt, "timeouts", (double)u->timeouts);
    cJSON_AddNumberToObject(cnt, "crc_errors", (double)u->crc_errors);
    cJSON_AddNumberToObject(cnt, "exceptions", (double)u->exceptions);
    cJSON_AddNumberToObject(cnt, "other_errors", (double)u->other_errors);
    cJSON_AddNumberToObject(cnt, "windows", (double)u->windows);
    cJSON_AddNumberToObject(cnt, "missed_windows", (double)u->missed_windows);
    cJSON_AddNumberToObject(cnt, "unit_restarts", (double)u->restarts);
    cJSON_AddNumberToObject(cnt, "stray_bytes", (double)u->stray_bytes);
    cJSON_AddNumberToObject(cnt, "line_busy_ms", (double)(int64_t)(u->line_busy_s * 1000));
    gw_alarm_status(u, o);
    json = cJSON_PrintUnformatted(o);
    cJSON_Delete(o);
    if (json == NULL)
        return -1;
    topic(u->cfg, u->ucfg->name, "status", tp, sizeof(tp));
    rc = gw_store_put(bus->store, GW_KIND_STATUS, tp, json, strlen(json), 1, 1, now_ms, NULL, NULL);
    free(json);
    return rc;
}
