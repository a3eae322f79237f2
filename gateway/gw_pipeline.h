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
    uint32_t sigma_ugon;
    int new_baseline;               /* take acc as the baseline (gw_baseline_take) */
    int have_change;                /* a baseline is known: change is one */
    int32_t change_ugon;
    uint32_t sigma_change_ugon;     /* UINT32_MAX when no change is known */
    /* before the in-place thermal fit (gw_pipeline_thermal): the change as
     * measured; change_ugon is then the change less the thermal part */
    int32_t raw_change_ugon;
    uint32_t raw_sigma_change_ugon;
    struct gw_alarm_obs obs;        /* what the alarms see of this window */
};

/* One window of unit c, read through conv (the unit's own sensitivities:
 * one count is its quantization step), against its baseline. Returns SMAMID_OK; a negative
 * smamid_error when the calibration cannot be applied (have_acc 0, nothing
 * else filled) or no angle comes from the window (then acc, still and obs
 * are filled, have_change 0: the data-quality alarms still see it). */
int gw_pipeline_window(const struct gw_unit_cfg *c, const struct gw_baseline *base,
                       const struct smamid_conv conv[3], const struct smamid_reg_window *w,
                       struct gw_tilt *ret);

/* The unit's thermal response learned in place (host_thermal.h) on one
 * result with a change, at t_s on the unit's clock: the raw changes about x
 * and y go to the fit; once it is made, the unit's change, its σ (with the
 * fit's) and what the alarms see are the changes less the thermal part, the
 * raw change kept beside. Returns host_thermal_update's: 1 when this result
 * ended a learning period (a fit made, or refused: th->why). */
int gw_pipeline_thermal(const struct gw_unit_cfg *c, struct host_thermal *th, double t_s,
                        const struct smamid_reg_window *w, struct gw_tilt *t);

/* The baseline this result asks for (new_baseline): its acceleration, σ and flat parts. */
void gw_baseline_take(const struct gw_tilt *t, struct gw_baseline *base);

#endif
