/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "gw_alarm.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gw_action.h"
#include "gw_gateway.h"
#include "gw_json.h"
#include "gw_store.h"
#include "host_clock.h"
#include "host_log.h"

/* gw_store.h keeps one level per quantity without including libsmamid */
typedef char gw_alarm_quantities_match[GW_ALARM_QUANTITIES == SMAMID_AQ_COUNT ? 1 : -1];

/* the velocity's window: one point per result, at most the library's limit */
#define RATE_POINTS SMAMID_SERIES_MAX_POINTS
/* the forecast's: one point per half velocity window (at most the library's limit too) */
#define INV_POINTS SMAMID_SERIES_MAX_POINTS

struct gw_alarm_rt {
    struct smamid_unit_alarms ua;
    struct smamid_series_point *rate_buf, *inv_buf;
    struct gw_unit_clock clk; /* the alarm clock */
    /* the last evaluation's transitions, until committed */
    struct smamid_alarm_event ev[SMAMID_AQ_COUNT];
    int nev;
    uint32_t window_seq;
    int have_window;
};

static const struct {
    const char *name, *units;
    unsigned decimals; /* the library's value is 10^decimals per unit */
} quantity[SMAMID_AQ_COUNT] = {{"change_x", "gon", 6},     {"change_y", "gon", 6},
                               {"change_total", "gon", 6}, {"rate", "gon/h", 6},
                               {"offline", "", 0},         {"saturation", "", 0},
                               {"norm", "mg", 3},          {"temperature", "degC", 3}};

static int is_quality(int q)
{
    return q >= SMAMID_AQ_OFFLINE;
}

static const char *level_name(const struct gw_config *c, int q, int level)
{
    if (level == 0)
        return c->level_name[0];
    return is_quality(q) ? "fault" : c->level_name[level];
}

int gw_alarm_start(struct gw_unit_rt *u)
{
    const struct gw_unit_cfg *c = u->ucfg;
    struct gw_alarm_rt *a;
    int q, watched_rate = c->alarm.q[SMAMID_AQ_RATE].nlevels > 0 ||
                          c->alarm.forecast_min_rate_ugon_h > 0;

    u->alarm = NULL;
    if (!c->alarms)
        return 0;
    a = calloc(1, sizeof(*a));
    if (a == NULL)
        return -1;
    /* calloc: pages of the rings are touched only as the window fills */
    if (watched_rate && (a->rate_buf = calloc(RATE_POINTS, sizeof(*a->rate_buf))) == NULL) {
        free(a);
        return -1;
    }
    if (c->alarm.forecast_min_rate_ugon_h > 0 &&
        (a->inv_buf = calloc(INV_POINTS, sizeof(*a->inv_buf))) == NULL) {
        free(a->rate_buf);
        free(a);
        return -1;
    }
    if (smamid_unit_alarms_init(&a->ua, &c->alarm, a->rate_buf, a->rate_buf ? RATE_POINTS : 0,
                                a->inv_buf, a->inv_buf ? INV_POINTS : 0) != SMAMID_OK) {
        host_log(LOG_ERR, "unit %s: alarm limits refused by libsmamid", c->name);
        free(a->rate_buf);
        free(a->inv_buf);
        free(a);
        return -1;
    }
    /* resume where the last run left off: no second raise, and a clear
     * later is an event like any other */
    for (q = 0; q < SMAMID_AQ_COUNT; q++) {
        uint8_t lv = u->persist.alarm_level[q];

        if (lv > c->alarm.q[q].nlevels)
            lv = c->alarm.q[q].nlevels; /* fewer levels since the last run */
        smamid_alarm_restore(&c->alarm.q[q], &a->ua.st[q], lv);
        u->persist.alarm_level[q] = lv;
        if (lv > 0)
            host_log(LOG_NOTICE, "unit %s: alarm %s resumes at level %d (%s)", c->name,
                     quantity[q].name, lv, level_name(u->cfg, q, lv));
    }
    gw_unit_clock_start(&a->clk, u->restarts);
    u->alarm = a;
    return 0;
}

void gw_alarm_stop(struct gw_unit_rt *u)
{
    if (u->alarm == NULL)
        return;
    free(u->alarm->rate_buf);
    free(u->alarm->inv_buf);
    free(u->alarm);
    u->alarm = NULL;
}

void gw_unit_clock_start(struct gw_unit_clock *c, unsigned long restarts)
{
    memset(c, 0, sizeof(*c));
    c->last_mono = host_mono();
    c->restarts_seen = restarts;
}

/* The unit's own time: its uptime at the end of each window, so a run
 * faster or slower than the wall (a simulator, a late poll) keeps the
 * physics' time; the gateway's clock bridges restarts and silences. */
int64_t gw_unit_clock_window(struct gw_unit_clock *c, unsigned long restarts, uint32_t uptime)
{
    double now = host_mono();
    int64_t t;

    if (c->have_uptime && restarts == c->restarts_seen &&
        (int32_t)(uptime - c->last_uptime_ms) >= 0)
        t = c->win_clock_ms + (uint32_t)(uptime - c->last_uptime_ms);
    else
        t = c->win_clock_ms + (int64_t)((now - c->last_mono) * 1000);
    if (t < c->clock_ms)
        t = c->clock_ms;
    c->clock_ms = c->win_clock_ms = t;
    c->last_uptime_ms = uptime;
    c->have_uptime = 1;
    c->restarts_seen = restarts;
    c->last_mono = now;
    return t;
}

static int64_t clock_at_window(struct gw_alarm_rt *a, const struct gw_unit_rt *u, uint32_t uptime)
{
    return gw_unit_clock_window(&a->clk, u->restarts, uptime);
}

static int64_t clock_now(struct gw_alarm_rt *a)
{
    int64_t t = a->clk.win_clock_ms + (int64_t)((host_mono() - a->clk.last_mono) * 1000);

    if (t < a->clk.clock_ms)
        t = a->clk.clock_ms;
    a->clk.clock_ms = t;
    return t;
}

uint32_t gw_alarm_rate_sigma(const struct smamid_noise_spread *sp)
{
    uint64_t v;

    if (sp == NULL || smamid_noise_spread_var(sp, &v) != SMAMID_OK)
        return 0;
    v = (uint64_t)llround(sqrt((double)v));
    return v > UINT32_MAX ? UINT32_MAX : (uint32_t)v;
}

int gw_alarm_update(struct smamid_unit_alarms *ua, const struct smamid_unit_alarm_cfg *cfg,
                    const struct smamid_alarm_sigma *times, struct smamid_noise_spread *sp,
                    const struct gw_alarm_obs *obs, const struct smamid_alarm_input *in,
                    struct smamid_alarm_event *ev, unsigned max)
{
    struct smamid_alarm_sigma sg = *times;
    int n, q;

    for (q = 0; q <= SMAMID_AQ_CHANGE_TOTAL; q++)
        sg.sigma[q] = obs != NULL ? obs->sigma_change_ugon[q] : 0;
    /* the velocity's: what it was learned to be, not the fit's residuals
     * (which take flicker and the heat for signal: 20-40 % within 2σ) */
    sg.sigma[SMAMID_AQ_RATE] = gw_alarm_rate_sigma(sp);
    n = smamid_unit_alarms_update_sigma(ua, cfg, &sg, in, ev, max);
    if (n >= 0 && sp != NULL && in->online && in->have_change && ua->have_rate &&
        ua->rate_fit.span_ms >= cfg->rate_window_ms / 4u * 3u)
        (void)smamid_noise_spread_add(sp, in->time_ms, ua->rate_fit.slope_per_h);
    return n;
}

static void evaluate(struct gw_unit_rt *u, const struct gw_alarm_obs *obs,
                     const struct smamid_alarm_input *in)
{
    struct gw_alarm_rt *a = u->alarm;
    int n;

    n = gw_alarm_update(&a->ua, &u->ucfg->alarm, &u->ucfg->alarm_sigma, &u->noise.rate, obs, in,
                        a->ev, SMAMID_AQ_COUNT);
    if (n < 0) {
        host_log(LOG_ERR, "unit %s: alarms not evaluated: %s", u->ucfg->name, smamid_strerror(n));
        n = 0;
    }
    a->nev = n;
}

static int top_level(const struct smamid_unit_alarms *ua)
{
    int q, top = 0;

    for (q = 0; q < SMAMID_AQ_COUNT; q++)
        if (!is_quality(q) && ua->st[q].level > top)
            top = ua->st[q].level;
    return top;
}

static void add_velocity_and_forecast(const struct gw_alarm_rt *a,
                                      const struct smamid_noise_spread *rate_spread, cJSON *o)
{
    if (a->ua.have_rate) {
        cJSON *v = cJSON_AddObjectToObject(o, "velocity");

        gw_json_fixed(v, "gon_h", a->ua.rate_fit.slope_per_h, 6);
        uint32_t learned = gw_alarm_rate_sigma(rate_spread);

        /* the σ learned from the velocity itself once it is, the fit's
         * residuals' before (white noise only) */
        gw_json_fixed(v, "sigma_gon_h", learned ? learned : a->ua.rate_fit.sigma_slope_per_h, 6);
        gw_json_fixed(v, "window_s", a->ua.rate_fit.span_ms, 3);
    } else {
        cJSON_AddNullToObject(o, "velocity");
    }
    if (a->ua.have_forecast) {
        cJSON *f = cJSON_AddObjectToObject(o, "forecast");

        /* on the unit's clock: hours from now is what a reader can use */
        gw_json_real(f, "hours_to_failure",
                     (double)(a->ua.forecast.failure_ms - a->clk.clock_ms) / 3.6e6, 6);
        /* q16: 1 / 65536 is 152587890625e-16 exactly */
        gw_json_fixed(f, "r2", (int64_t)a->ua.forecast.r2_q16 * 152587890625, 16);
        gw_json_int(f, "points", a->ua.forecast.points);
        gw_json_fixed(f, "inverse_velocity_h_per_gon", a->ua.forecast.inv_velocity, 6);
        cJSON_AddStringToObject(f, "method", "inverse velocity (Fukuzono 1985)");
    } else {
        cJSON_AddNullToObject(o, "forecast");
    }
}

void gw_alarm_input(const struct gw_alarm_obs *obs, int64_t time_ms, struct smamid_alarm_input *in)
{
    memset(in, 0, sizeof(*in));
    in->time_ms = time_ms;
    in->online = 1;
    in->have_change = obs->have_change != 0;
    in->new_baseline = obs->new_baseline != 0;
    memcpy(in->change_ugon, obs->change_ugon, sizeof(in->change_ugon));
    memcpy(in->acc_ug, obs->acc_ug, sizeof(in->acc_ug));
    in->temp_mdegc = obs->temp_mdegc;
    in->saturated = obs->saturated != 0;
}

void gw_alarm_window(struct gw_unit_rt *u, const struct gw_alarm_obs *obs, cJSON *result)
{
    struct gw_alarm_rt *a = u->alarm;
    struct smamid_alarm_input in;
    cJSON *al;
    int top;

    if (a == NULL) {
        /* no alarms configured: the keys are there all the same, null, so
         * that a consumer's mapping does not depend on the configuration */
        cJSON_AddNullToObject(result, "alarm");
        cJSON_AddNullToObject(result, "velocity");
        cJSON_AddNullToObject(result, "forecast");
        return;
    }
    gw_alarm_input(obs, clock_at_window(a, u, obs->end_uptime_ms), &in);
    a->window_seq = obs->window_seq;
    a->have_window = 1;
    evaluate(u, obs, &in);
    top = top_level(&a->ua);
    al = cJSON_AddObjectToObject(result, "alarm");
    gw_json_int(al, "level", top);
    cJSON_AddStringToObject(al, "name", u->cfg->level_name[top]);
    add_velocity_and_forecast(a, &u->noise.rate, result);
}

int gw_alarm_no_data(struct gw_bus_rt *bus, struct gw_unit_rt *u, int64_t now_ms)
{
    struct smamid_alarm_input in;

    if (u->alarm == NULL || u->ucfg->alarm.q[SMAMID_AQ_OFFLINE].nlevels == 0)
        return 0;
    memset(&in, 0, sizeof(in));
    in.time_ms = clock_now(u->alarm);
    in.online = 0;
    u->alarm->have_window = 0;
    evaluate(u, NULL, &in);
    return gw_alarm_commit(bus, u, now_ms);
}

static cJSON *level_json(const struct gw_config *c, int q, int level)
{
    cJSON *o = cJSON_CreateObject();

    gw_json_int(o, "level", level);
    cJSON_AddStringToObject(o, "name", level_name(c, q, level));
    return o;
}

static cJSON *event_json(const struct gw_unit_rt *u, const struct smamid_alarm_event *ev,
                         uint64_t seq, int64_t now_ms)
{
    const struct gw_alarm_rt *a = u->alarm;
    int q = ev->quantity;
    cJSON *o = gw_json_head("smamid/v1/alarm-event", u, now_ms);

    gw_json_int(o, "seq", (int64_t)seq);
    if (a->have_window) {
        gw_json_int(o, "unit_window_seq", a->window_seq);
        gw_json_fixed(o, "unit_uptime_s", a->clk.last_uptime_ms, 3);
    } else {
        /* no data: the event is on the gateway's clock only */
        cJSON_AddNullToObject(o, "unit_window_seq");
        cJSON_AddNullToObject(o, "unit_uptime_s");
    }
    cJSON_AddStringToObject(o, "quantity", quantity[q].name);
    cJSON_AddStringToObject(o, "kind", ev->to > ev->from ? "raise" : "clear");
    cJSON_AddItemToObject(o, "from", level_json(u->cfg, q, ev->from));
    cJSON_AddItemToObject(o, "to", level_json(u->cfg, q, ev->to));
    if (quantity[q].units[0] != '\0') {
        gw_json_fixed(o, "value", ev->value, quantity[q].decimals);
        gw_json_fixed(o, "threshold", ev->threshold, quantity[q].decimals);
        cJSON_AddStringToObject(o, "units", quantity[q].units);
    } else {
        cJSON_AddBoolToObject(o, "value", ev->value != 0);
        cJSON_AddNullToObject(o, "threshold");
        cJSON_AddStringToObject(o, "units", "");
    }
    return o;
}

/* What is raised now, for the retained state and the unit's status. */
static void add_summary(const struct gw_unit_rt *u, cJSON *o)
{
    const struct gw_alarm_rt *a = u->alarm;
    cJSON *qs, *faults;
    int q, top = top_level(&a->ua);

    gw_json_int(o, "level", top);
    cJSON_AddStringToObject(o, "name", u->cfg->level_name[top]);
    faults = cJSON_AddArrayToObject(o, "faults");
    qs = cJSON_AddObjectToObject(o, "quantities");
    for (q = 0; q < SMAMID_AQ_COUNT; q++) {
        if (u->ucfg->alarm.q[q].nlevels == 0)
            continue;
        cJSON_AddItemToObject(qs, quantity[q].name, level_json(u->cfg, q, a->ua.st[q].level));
        if (is_quality(q) && a->ua.st[q].level > 0)
            cJSON_AddItemToArray(faults, cJSON_CreateString(quantity[q].name));
    }
}

void gw_alarm_status(const struct gw_unit_rt *u, cJSON *status)
{
    if (u->alarm != NULL)
        add_summary(u, cJSON_AddObjectToObject(status, "alarm"));
}

static char *state_json(const struct gw_unit_rt *u, cJSON *last_event, int64_t now_ms)
{
    cJSON *o = gw_json_head("smamid/v1/alarm-state", u, now_ms);
    char *s;

    add_summary(u, o);
    add_velocity_and_forecast(u->alarm, &u->noise.rate, o);
    cJSON_AddItemToObject(o, "last_event", last_event);
    s = cJSON_PrintUnformatted(o);
    cJSON_Delete(o);
    return s;
}

static int wants_action(const struct gw_config *c, const struct smamid_alarm_event *ev)
{
    int top = ev->to > ev->from ? ev->to : ev->from;

    return c->action[0] != '\0' && top >= c->action_min_level;
}

int gw_alarm_commit(struct gw_bus_rt *bus, struct gw_unit_rt *u, int64_t now_ms)
{
    struct gw_alarm_rt *a = u->alarm;
    struct gw_put puts[SMAMID_AQ_COUNT + 1];
    char *json[SMAMID_AQ_COUNT + 1], ev_topic[256], state_topic[256];
    struct gw_unit_persist next;
    cJSON *last = NULL;
    int i, n, ok = 1, stored;

    if (a == NULL || a->nev == 0)
        return 0;
    n = a->nev;
    a->nev = 0;
    next = u->persist;
    snprintf(ev_topic, sizeof(ev_topic), "smamid/v1/%s/%s/alarm/event", u->cfg->site,
             u->ucfg->name);
    snprintf(state_topic, sizeof(state_topic), "smamid/v1/%s/%s/alarm", u->cfg->site,
             u->ucfg->name);
    for (i = 0; i < n; i++) {
        cJSON *e = event_json(u, &a->ev[i], ++next.alarm_seq, now_ms);

        json[i] = cJSON_PrintUnformatted(e);
        if (i == n - 1)
            last = e;
        else
            cJSON_Delete(e);
        ok = ok && json[i] != NULL;
        next.alarm_level[a->ev[i].quantity] = a->ev[i].to;
    }
    json[n] = ok ? state_json(u, last, now_ms) : (cJSON_Delete(last), NULL);
    ok = ok && json[n] != NULL;
    for (i = 0; i <= n; i++) {
        puts[i].kind = GW_KIND_ALARM;
        puts[i].qos = 1;
        puts[i].retain = i == n;
        puts[i].topic = i == n ? state_topic : ev_topic;
        puts[i].payload = json[i];
        puts[i].len = json[i] != NULL ? strlen(json[i]) : 0;
        puts[i].created_ms = now_ms;
    }
    /* The store refuses an alarm only when nothing else is left to drop
     * (gw_store.c, make_room) or memory runs out. Even then the transition
     * stands and its action runs: the people the action calls are the last
     * ones to leave uninformed, and evaluating it again would run the
     * action again at every window. The event itself is then lost, and
     * said so. */
    stored = ok && gw_store_put_many(bus->store, puts, n + 1, u->ucfg->name, &next) == 0;
    u->persist = next;
    for (i = 0; i < n; i++) {
        const struct smamid_alarm_event *ev = &a->ev[i];
        char value[GW_JSON_NUM_MAX];

        host_log(ev->to > ev->from ? LOG_WARNING : LOG_NOTICE,
                 "unit %s: alarm %s %s: %s -> %s (value %s %s)%s", u->ucfg->name,
                 quantity[ev->quantity].name, ev->to > ev->from ? "raised" : "cleared",
                 level_name(u->cfg, ev->quantity, ev->from),
                 level_name(u->cfg, ev->quantity, ev->to),
                 gw_json_format_fixed(value, ev->value, quantity[ev->quantity].decimals),
                 quantity[ev->quantity].units, stored ? "" : " (NOT STORED: the event is lost)");
        if (wants_action(u->cfg, ev) && json[i] != NULL)
            gw_action_submit(bus->actions, u->cfg->action, u->cfg->action_timeout_s,
                             u->ucfg->name, json[i]);
    }
    for (i = 0; i <= n; i++)
        free(json[i]);
    return stored;
}
