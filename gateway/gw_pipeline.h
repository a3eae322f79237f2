/* SPDX-License-Identifier: MIT */
/* The gateway's computation, as data flows and nothing else: a unit's window
 * → calibrated acceleration with its σ → tilt and σ → change since the
 * baseline → what the alarms observe. No JSON, no store, no clock, no log:
 * gw_result.c formats and stores what this gives, and tests/unit/test_gw_pipeline.c
 * checks it against long double like the library. */
#ifndef GW_PIPELINE_H
#define GW_PIPELINE_H

#include <stdint.h>

#include "gw_alarm.h"
#include "gw_baseline.h"
#include "gw_config.h"
#include "host_thermal.h"
#include "smamid/smamid.h"

/* A window whose axes move more than this (standard deviation, µg), or more
 * than GW_STILL_NOISE_TIMES the part's declared noise when that is larger,
 * is not a still plateau: no baseline is taken from it, and its result says
 * so. (A fixed 2 mg alone left every part noisier than that without a
 * baseline, and so without change alarms: docs/benchmarks.md, The open field.) */
#define GW_STILL_STD_UG 2000.0
#define GW_STILL_NOISE_TIMES 3


struct gw_tilt {
    int have_acc;                   /* 0: the calibration could not be applied */
    struct smamid_acc3 acc;         /* calibrated, µg, with the σ of each axis */
    int still, temp_clamped;
    enum smamid_tilt_method method;
    int32_t angle_ugon;
    uint32_t sigma_ugon;            /* the window's own (its samples' scatter) */
    /* the σ published beside the angle: the window's with what the unit's
     * results scatter by beyond it once that is learned (gw_pipeline_noise,
     * smamid_noise_mean_var: flicker a window holds whole), else sigma_ugon */
    uint32_t sigma_shown_ugon;
    int new_baseline;               /* take acc as the baseline (gw_baseline_take) */
    int have_change;                /* a baseline is known: change is one */
    int32_t change_ugon;
    uint32_t sigma_change_ugon;     /* UINT32_MAX when no change is known */
    /* before the in-place thermal fit (gw_pipeline_thermal): the change as
     * measured; change_ugon is then the change less the thermal part */
    int32_t raw_change_ugon;
    uint32_t raw_sigma_change_ugon;
    /* the change's σ before the slow noise is added (gw_pipeline_noise) */
    uint32_t white_sigma_change_ugon;
    struct gw_alarm_obs obs;        /* what the alarms see of this window */
};

/* One window of unit c, read through conv (the unit's own sensitivities:
 * one count is its quantization step) with the part's noise noise_ug_q8 (the
 * declared, or what gw_noise_check found larger), against its baseline. Returns SMAMID_OK; a negative
 * smamid_error when the calibration cannot be applied (have_acc 0, nothing
 * else filled) or no angle comes from the window (then acc, still and obs
 * are filled, have_change 0: the data-quality alarms still see it). */
int gw_pipeline_window(const struct gw_unit_cfg *c, const uint32_t noise_ug_q8[3],
                       const struct gw_baseline *base, const struct smamid_conv conv[3],
                       const struct smamid_reg_window *w, struct gw_tilt *ret);

/* The part's noise as its still windows show it (smamid_noise_seen), beside
 * the declared noise_mg: the noise the next window is read with is the
 * larger (smamid_noise_choose). */
struct gw_noise_check {
    struct smamid_noise_seen seen[3];
    uint32_t used_ug_q8[3], seen_ug_q8[3];
    enum smamid_noise_verdict verdict[3];
    int32_t prev_ug[3]; /* the last window's means: a window that moved teaches nothing */
    int have_prev;
};
/* Start from the declared noise (nothing seen yet). */
void gw_noise_check_start(struct gw_noise_check *k, const uint32_t declared_ug_q8[3]);
/* Learn from one window on the unit's code grid (conv), still by its spread
 * (gw_tilt.still) and by its neighbour (its mean where the last one's was);
 * 1 when an axis's verdict changed (the unit's status says it), else 0. */
int gw_noise_check_update(struct gw_noise_check *k, const uint32_t declared_ug_q8[3],
                          const struct smamid_conv conv[3], const struct smamid_reg_window *w);
/* The verdict's name in the unit's status: "unseen", "agrees", "more", "less", "undeclared" */
const char *gw_noise_verdict_name(enum smamid_noise_verdict v);

/* The unit's thermal response learned in place (host_thermal.h) on one
 * result with a change, at t_s on the unit's clock: the raw changes about x
 * and y go to the fit; once it is made, the unit's change, its σ (with the
 * fit's) and what the alarms see are the changes less the thermal part, the
 * raw change kept beside. Returns host_thermal_update's: 1 when this result
 * ended a learning period (a fit made, or refused: th->why). */
int gw_pipeline_thermal(const struct gw_unit_cfg *c, struct host_thermal *th, double t_s,
                        const struct smamid_reg_window *w, struct gw_tilt *t);

/* A unit's slow noise (smamid/noise.h), learned from the change the alarms
 * see (after the thermal fit): flicker, a bias random walk and what the fit
 * leaves, which a window's own σ cannot show. */
struct gw_noise {
    struct smamid_noise nz[2]; /* about x (h1) and about y (h2) */
    struct smamid_noise_spread rate; /* the velocity's, sampled by gw_alarm_update */
    int axis;                  /* the unit's: its result's σ and noise */
    int64_t base_ms; /* when the baseline was taken, on the unit's clock */
    int64_t first_ms; /* the first result learned from (the baseline's age when not known) */
    int64_t last_ms;  /* the last result's time: where the clock goes on after a restart */
    int have_base, have_first;
};
#define GW_NOISE_SPANS 3
#define GW_NOISE_MIN_LAG_S 3600
#define GW_NOISE_SAVE_MS 3600000 /* the store keeps the learned noise once an hour */
extern const double gw_noise_span_s[GW_NOISE_SPANS]; /* 1 h, 1 day, 7 days */

/* Start learning a unit's noise, one result every period_ms, its velocity
 * over rate_window_ms; axis the unit's (0 x, 1 y). */
void gw_noise_start(struct gw_noise *n, int axis, uint32_t period_ms, uint32_t rate_window_ms);

/* What the store keeps of it (gw_unit_persist.noise): a header and the
 * state as it is in memory, so a file is read back only by the build that
 * wrote it; another, or another unit's configuration, learns again. */
struct gw_noise_saved {
    uint32_t magic, version, size;
    int64_t wall_ms; /* when it was packed (host_now_ms): the time a restart missed */
    struct gw_noise n;
};
void gw_noise_pack(const struct gw_noise *n, int64_t wall_ms, struct gw_noise_saved *out);
/* 1 when saved (len bytes) is a state of n's configuration, now in n; 0 when not. */
int gw_noise_unpack(struct gw_noise *n, const struct gw_noise_saved *saved, long len);

/* One result with a change at t_ms on the unit's clock: learns from the
 * changes about x and y the alarms see and adds each one's slow variance
 * over the baseline's age to its σ (obs.sigma_change_ugon, and the unit's
 * sigma_change_ugon). relearn: the change's meaning moved (a thermal fit
 * made): what was learned goes. */
void gw_pipeline_noise(struct gw_noise *n, int64_t t_ms, int relearn, struct gw_tilt *t);

/* The slow σ of a change over span_s, µgon; -1 while nothing is learned. */
double gw_noise_slow_ugon(const struct gw_noise *n, double span_s);

/* The baseline this result asks for (new_baseline): its acceleration, σ and flat parts. */
void gw_baseline_take(const struct gw_tilt *t, struct gw_baseline *base);

#endif
