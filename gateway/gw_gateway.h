/* SPDX-License-Identifier: MIT */
/* The running gateway: per-bus poll threads and the per-unit state they own. */
#ifndef GW_GATEWAY_H
#define GW_GATEWAY_H

#include <pthread.h>
#include <signal.h>
#include <stdint.h>

#include "gw_config.h"
#include "gw_store.h"

enum gw_unit_status { GW_UNIT_UNKNOWN, GW_UNIT_ONLINE, GW_UNIT_OFFLINE, GW_UNIT_FAULT };

struct gw_unit_rt {
    const struct gw_config *cfg;
    const struct gw_unit_cfg *ucfg;
    enum gw_unit_status status;
    char reason[96];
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
    uint32_t step_ug_q8[3];     /* one count of each axis (from the identity), for the σ */
    uint16_t full_scale_g;      /* from the identity: what a plausible window stays within */
    int implausible;            /* the last window was one no sensor can give */
    struct gw_unit_persist persist;
    /* windows merged for `average` */
    int avg_n;
    double avg_sum[3], avg_sumsq[3], avg_temp;
    uint32_t avg_count, avg_first_seq;
    double avg_started; /* when the first merged window arrived (gw_mono) */
    uint16_t avg_flags;
    volatile int reset_baseline; /* set by the main thread, read by the poll thread */
    uint32_t next_raw_seq;       /* first raw sample not yet stored */
    int have_raw;
    unsigned long raw_lost;      /* samples that left the ring before a read */
    struct gw_alarm_rt *alarm;   /* NULL when nothing is watched (gw_alarm.c) */
};

struct gw_bus_rt {
    const struct gw_config *cfg;
    const struct gw_bus_cfg *bcfg;
    struct gw_unit_rt *units[GW_MAX_UNITS];
    int nunits;
    pthread_t thread;
    volatile sig_atomic_t *stop;
    struct gw_store *store;
};

/* The poll thread of one bus. */
void *gw_poll_thread(void *arg);

/* Build and store the tilt result of a window (gw_result.c); 0 or -1. */
struct smamid_reg_window;
int gw_result_store(struct gw_bus_rt *bus, struct gw_unit_rt *u, const struct smamid_reg_window *w,
                    int64_t now_ms);
/* Store the raw samples of a ring read not stored before (de-duplicated by
 * sample sequence number). */
struct smamid_reg_ring_header;
int gw_raw_store(struct gw_bus_rt *bus, struct gw_unit_rt *u, const struct smamid_reg_ring_header *h,
                 const int16_t (*samples)[3], int64_t now_ms);
/* Store the unit's retained status message. */
int gw_status_store(struct gw_bus_rt *bus, struct gw_unit_rt *u, int64_t now_ms);

/* "2026-12-12T08:01:15.800Z" */
void gw_iso8601(int64_t ms, char *buf, size_t n);
/* A message's common head: schema, site, gateway, unit, time_ms, time. */
struct cJSON;
struct cJSON *gw_json_head(const char *schema, const struct gw_unit_rt *u, int64_t now_ms);

/* The standard uncertainty of each axis's window mean, µg Q8: the library's
 * one rule (smamid_sem_quantized), one count being the unit's own
 * sensitivity (docs/gateway.md, Processing). */
struct smamid_reg_window;
void gw_window_sigma(const struct smamid_reg_window *w, const uint32_t step_ug_q8[3],
                     uint32_t ret_sigma_ug_q8[3]);
/* A window no sensor of a unit of this range can give (gw_poll.c): 1 with
 * the reason in why, else 0. */
int gw_window_implausible(uint16_t full_scale_g, const struct smamid_reg_window *w, char *why,
                          size_t n);
/* One count of each axis, µg Q8, from the sensitivities a unit reports
 * (once, at its identity read: not per window). */
void gw_steps_of(const uint16_t sens_lsb_per_g[3], uint32_t ret_step_ug_q8[3]);

int64_t gw_now_ms(void);
double gw_mono(void);

#endif
