/* SPDX-License-Identifier: MIT */
/* The kernels counted on the Cortex-M0+ (scripts/bench): each does one call's
 * work on input i of M0_CALLS, with libsmamid or with float and newlib's libm,
 * and returns an integer of its result. The same source is built into the
 * M0+ firmware and into the host counter, which checks that the M0+ gives the
 * host's result for every smamid kernel. */
#ifndef M0_KERNELS_H
#define M0_KERNELS_H

#include <stdint.h>

#include "smamid/alarm.h"
#include "smamid/calib.h"

#define M0_CALLS 200
/* golden_smamid's parts: convert, atan2, asin and acos, calibration
 * prepared, applied, tilts */
#define M0_GOLDEN_PARTS 6

struct m0_kernel {
    const char *name; /* "atan2_smamid", "atan2_float", ... */
    int32_t (*fn)(int32_t i);
    int exact; /* 1: the M0+ must give the host's result; 2: that only, no figure */
};

/* The calibration every benchmark applies (bench/ and bench/m0plus/): bias,
 * unit scale and cross-axis terms like a real part's. */
void bench_calibration(struct smamid_cal *cal);

/* The alarms every benchmark runs: a change level and the velocity over
 * points − 1 steps of step_ms, both raised at 0.3 gon (or gon/h). */
void bench_alarm_cfg(struct smamid_unit_alarm_cfg *cfg, uint32_t points, uint32_t step_ms);

/* The velocity of the alarms' float twin, as a firmware without libsmamid
 * refits it: least squares over the n points of ring (time s, value),
 * residuals included; 1 when it or the newest value (ring[newest]) passes
 * 0.3 gon(/h), plus the slope's σ. */
int32_t bench_refit_f(float (*ring)[2], int n, int newest);

/* The inputs, the calibration and the alarm history: once, before any kernel. */
void m0_setup(void);

extern const struct m0_kernel m0_kernels[];
extern const int m0_nkernels;

#endif
