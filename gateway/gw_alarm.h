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
