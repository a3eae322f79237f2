/* SPDX-License-Identifier: MIT */
/* The running gateway's state: per bus, and per unit (owned by its bus's
 * poll thread). Types only: each module declares its functions itself.
 *
 * One rule for failures in the gateway: a function returns 0 when done and
 * -1 when not (a count or a pointer where it gives one, NULL or -1 for
 * none), and the words of a failure are said once, by whoever knows why:
 * - the function that meets it logs it, and its caller only decides what
 *   happens next (gw_result_store, gw_status_store, gw_raw_store, ...);
 * - where the caller decides where the words go, it passes err, errlen:
 *   a file's check or an open (stderr for --check-config, the log on a
 *   reload: gw_config_load, gw_store_open);
 * - a store handle keeps SQLite's words of its last failure
 *   (gw_store_error) for the caller that adds what it was doing. */
#ifndef GW_GATEWAY_H
#define GW_GATEWAY_H

#include <pthread.h>
#include <stdatomic.h>
#include <stdint.h>

#include "gw_alarm.h"
#include "gw_average.h"
#include "gw_config.h"
#include "gw_pipeline.h"
#include "gw_store.h"
#include "host_thermal.h"

struct gw_actions;

enum gw_unit_status { GW_UNIT_UNKNOWN, GW_UNIT_ONLINE, GW_UNIT_OFFLINE, GW_UNIT_FAULT };

struct gw_unit_rt {
    const struct gw_config *cfg;
    const struct gw_unit_cfg *ucfg;
    enum gw_unit_status status;
    char reason[96];
    int status_unsaved;       /* its last status could not be stored: tried again */
    double status_retry_at;   /* not before this (host_mono): a failing store logs each try */
    unsigned long requests, timeouts, crc_errors, exceptions, other_errors;
    unsigned long windows, missed_windows, restarts;
    int failures;
    double backoff_s, next_try;
    /* line accounting (gw_poll.c): bytes this unit sent beyond its replies,
     * the line time its misbehaviour cost the others, and whether its last
     * request timed out (then a reply of it during another's is its late one) */
    unsigned long stray_bytes;
    double line_busy_s;
    int timed_out, stray_told;
    uint32_t last_window_seq;
    int have_last, identity_ok;
    unsigned window_regs; /* the averaged block's length in the unit's map version */
    int other_unit; /* the identity's serial is not the kept state's: start afresh */
    struct smamid_conv conv[3]; /* each axis's counts (from the identity): the code grid */
    uint16_t full_scale_g;      /* from the identity: what a plausible window stays within */
    int implausible;            /* the last window was one no sensor can give */
    struct gw_unit_persist persist;
    /* windows merged for `average` */
    struct gw_average avg;
    double avg_started; /* when the first merged window arrived (host_mono) */
    atomic_int reset_baseline;   /* set by the main thread, taken by the poll thread */
    uint32_t next_raw_seq;       /* first raw sample not yet stored */
    int have_raw;
    unsigned long raw_lost;      /* samples that left the ring before a read */
    struct gw_alarm_rt *alarm;   /* NULL when nothing is watched (gw_alarm.c) */
    struct host_thermal thermal; /* the in-place thermal fit (gw_result.c) */
    struct gw_unit_clock thermal_clock;
    struct gw_noise noise;       /* the slow noise learned in place (gw_result.c) */
    struct gw_noise_saved noise_pack; /* what the store was last given of it */
    int64_t noise_saved_ms;
    /* its clock: the unit's time (a simulated unit's physics too), going on
     * after a restart from the saved state's by the wall time missed */
    struct gw_unit_clock noise_clock;
    /* the part's noise as its windows show it, beside the declared (relearnt
     * after a restart: 8 still windows tell it) */
    struct gw_noise_check noise_check;
};

/* How the main thread stops the poll threads: they sleep on cond until their
 * next deadline, and wake at once when flag is set (gw_poll.h). */
struct gw_stop {
    atomic_int flag;
    pthread_mutex_t lock;
    pthread_cond_t cond; /* on CLOCK_MONOTONIC */
};

struct gw_bus_rt {
    const struct gw_config *cfg;
    const struct host_bus_cfg *bcfg;
    struct gw_unit_rt *units[GW_MAX_UNITS];
    int nunits;
    pthread_t thread;
    struct gw_stop *stop; /* set by the main thread: the poll thread ends */
    struct gw_store *store;
    struct gw_actions *actions; /* the alarm actions' runner (gw_action.h): the daemon's */
    /* for systemd's watchdog (smamid_gateway.c): the host_mono time, in ms,
     * by which the poll thread promises to be back at the top of its loop
     * (its next wake, plus the longest a cycle of its units may take); and
     * whether it has tried to open its port once (readiness) */
    atomic_llong back_by_ms;
    atomic_int tried_open;
};

/* The longest a poll cycle of n units may take before its thread is taken
 * for hung: a minute, and 3 s a unit (timeouts and retries) */
#define GW_CYCLE_MAX_MS(n) (60000LL + 3000LL * (n))

#endif
