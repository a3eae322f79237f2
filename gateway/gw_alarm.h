/* SPDX-License-Identifier: MIT */
/*
 * A unit's alarms in the gateway: libsmamid evaluates them; this keeps the
 * unit's clock, restores the levels saved in the store, turns transitions
 * into messages (an event stream and a retained state, kind ALARM: sent
 * first, never dropped) and hands each event to the configured action
 * (gw_action.h).
 */
#ifndef GW_ALARM_H
#define GW_ALARM_H

#include <cjson/cJSON.h>
#include <stdint.h>

struct gw_bus_rt;
struct gw_unit_rt;
struct gw_config;

/* What one result says, for the alarms. */
struct gw_alarm_obs {
    int have_change;  /* 0: hold the change and velocity alarms */
    int new_baseline; /* the baseline was taken from this window */
    int32_t change_ugon[3]; /* about x (h1), about y (h2), total */
    /* their σ for the levels stated in σ, with the slow noise once learned
     * (gw_pipeline_noise); 0 while it is not, and for the total: such a
     * level then holds */
    uint32_t sigma_change_ugon[3];
    int32_t acc_ug[3];
    int32_t temp_mdegc;
    int saturated;
    uint32_t window_seq, end_uptime_ms;
};

/* A unit's own clock, ms: its uptime from window to window, the gateway's
 * monotonic clock across its restarts and silences; never goes back. */
struct gw_unit_clock {
    int64_t clock_ms;     /* last time given */
    int64_t win_clock_ms; /* its value at the last window */
    uint32_t last_uptime_ms;
    int have_uptime;
    unsigned long restarts_seen;
    double last_mono; /* host_mono() at the last window */
};
void gw_unit_clock_start(struct gw_unit_clock *c, unsigned long restarts);
/* The time of a window that ended at the unit's uptime_ms (restarts: the
 * unit's restart count, a new one breaks the uptime's thread). */
int64_t gw_unit_clock_window(struct gw_unit_clock *c, unsigned long restarts, uint32_t uptime_ms);

/* What the library's alarms take of one result at time_ms on the alarm
 * clock: the gateway's mapping, which scripts/bench-field runs too. */
struct smamid_alarm_input;
void gw_alarm_input(const struct gw_alarm_obs *obs, int64_t time_ms,
                    struct smamid_alarm_input *in);

/* The library's update with the σ of gw_alarm_obs (levels stated in σ,
 * smamid_unit_alarms_update_sigma) and the velocity's σ learned from the
 * velocity itself (sp: sampled once per velocity window after the update;
 * NULL: not learned). The gateway's and scripts/bench-field's. */
struct smamid_unit_alarms;
struct smamid_unit_alarm_cfg;
struct smamid_alarm_sigma;
struct smamid_alarm_event;
struct smamid_noise_spread;
int gw_alarm_update(struct smamid_unit_alarms *ua, const struct smamid_unit_alarm_cfg *cfg,
                    const struct smamid_alarm_sigma *times, struct smamid_noise_spread *sp,
                    const struct gw_alarm_obs *obs, const struct smamid_alarm_input *in,
                    struct smamid_alarm_event *ev, unsigned max);
/* The velocity's σ (µgon/h) learned in sp, or 0 while it is not. */
uint32_t gw_alarm_rate_sigma(const struct smamid_noise_spread *sp);

/* Set up (or not, when nothing is watched) and resume the saved levels. */
int gw_alarm_start(struct gw_unit_rt *u);
void gw_alarm_stop(struct gw_unit_rt *u);

/* Evaluate one result; the transitions wait for gw_alarm_commit(). Adds the
 * alarm level, the velocity and the forecast to the result's JSON. */
void gw_alarm_window(struct gw_unit_rt *u, const struct gw_alarm_obs *obs, cJSON *result);
/* Store the pending transitions (with the levels, in one transaction) and
 * start their actions. 1 when transitions were stored: the unit's status
 * (which carries its alarm summary) is then due again (gw_status_store). */
int gw_alarm_commit(struct gw_bus_rt *bus, struct gw_unit_rt *u, int64_t now_ms);
/* A poll cycle in which the unit gave no data; returns as gw_alarm_commit. */
int gw_alarm_no_data(struct gw_bus_rt *bus, struct gw_unit_rt *u, int64_t now_ms);
/* The unit's alarm summary, for its status message. */
void gw_alarm_status(const struct gw_unit_rt *u, cJSON *status);

#endif
