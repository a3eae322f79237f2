/* SPDX-License-Identifier: MIT */
/* A unit's thermal response learned in place (issue 28, docs/calibration.md,
 * The field fit): over a baseline period, the apparent change of tilt about
 * x and y is fitted as
 *
 *     change(t) = a + k · (T_τ(t) − T̄) + v · (t − t̄)
 *
 * with T_τ the unit's temperature reading through a first-order lag τ (the
 * sensor and its mounting follow the air late; τ from a grid of 0 to 4 h,
 * the one that fits best), k its apparent tilt per °C and v a trend, so that
 * a slope that moves during the period is not taken for heat. The fit is
 * refused, with the reason, when the temperature moved too little to tell
 * its effect, or the unit moved (a trend well beyond its standard error).
 * Once fitted, every later change is given less k · (T_τ − T̄) and less the
 * fit's value at the period's start at T̄ (a − v · t̄): the baseline itself
 * was taken at some temperature, and its thermal part goes too, so the
 * compensated change is the movement since the period began. The fit's own
 * uncertainty enters its σ. While it learns, from the first day on, the
 * period so far compensates provisionally (a week of raw changes on a hot
 * slope is a week of false alarms). O(1) memory a unit: sums, no series.
 * Host code (double), for the gateway and the field tool. */
#ifndef HOST_THERMAL_H
#define HOST_THERMAL_H

#define HOST_THERMAL_TAUS 17 /* 0 to 4 hours a quarter apart */

struct host_thermal_sums {
    double n, st, sT, sc[2], stt, sTT, stT, stc[2], sTc[2], scc[2];
};

struct host_thermal {
    /* the learning period, seconds on the caller's clock */
    double period_s, min_range_c, max_trend_gon_day;
    int learning;
    double start_s, last_s;
    int have_last;
    double lag_c[HOST_THERMAL_TAUS]; /* T through each lag, now */
    double tmin_c[HOST_THERMAL_TAUS], tmax_c[HOST_THERMAL_TAUS];
    struct host_thermal_sums sum[HOST_THERMAL_TAUS];
    /* the fit (valid), kept across restarts by the caller; while learning,
     * from the first day on, the period so far (provisional) */
    int valid, provisional;
    int tau_index;
    double k_gon_per_c[2], sigma_k[2], tmean_c, zero_gon[2];
    double trend_gon_day[2], sigma_trend[2], resid_gon[2];
    double range_c;
    int refusals;
    char why[160]; /* the last refusal, or "" */
};

/* Start learning from the next result: period_s of results (e.g. 7 days),
 * refused below min_range_c of temperature swing or beyond
 * max_trend_gon_day of trend (and three standard errors of it). */
void host_thermal_start(struct host_thermal *th, double period_s, double min_range_c,
                        double max_trend_gon_day);

/* One result at t_s with the unit's temperature reading and the raw change
 * about x and y (gon): the lags move, the learning takes it, and at the
 * period's end the fit is made (th->valid) or refused (th->why, and the
 * learning starts again). comp_gon gets the change less the thermal part
 * (the raw one while there is no fit); sigma_gon, if not NULL, the σ of
 * that part from the fit. Returns 1 when this result ended the period (a fit
 * made or refused), else 0. */
int host_thermal_update(struct host_thermal *th, double t_s, double temp_c,
                        const double change_gon[2], double comp_gon[2], double sigma_gon[2]);

/* The lag of the fit, seconds. */
double host_thermal_tau_s(const struct host_thermal *th);

#endif
