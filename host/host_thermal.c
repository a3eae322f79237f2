/* SPDX-License-Identifier: MIT */
#include "host_thermal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define DAY_S 86400.0

double host_thermal_tau_s(const struct host_thermal *th)
{
    return th->tau_index * 900.0;
}

static void restart_learning(struct host_thermal *th)
{
    int j;

    th->learning = 1;
    th->start_s = th->last_s;
    memset(th->sum, 0, sizeof(th->sum));
    for (j = 0; j < HOST_THERMAL_TAUS; j++) {
        th->tmin_c[j] = INFINITY;
        th->tmax_c[j] = -INFINITY;
    }
}

void host_thermal_start(struct host_thermal *th, double period_s, double min_range_c,
                        double max_trend_gon_day)
{
    memset(th, 0, sizeof(*th));
    th->period_s = period_s;
    th->min_range_c = min_range_c;
    th->max_trend_gon_day = max_trend_gon_day;
    restart_learning(th);
    th->start_s = NAN; /* from the first result */
}

/* One lag's least squares, both axes: k, v, their σ and the residuals'
 * sum of squares; 0, or -1 when the temperature and time do not separate. */
struct solved {
    double k[2], v[2], sk[2], sv[2], sse, rms[2], tmean, zero[2];
};

static int solve(const struct host_thermal_sums *s, struct solved *o)
{
    double n = s->n, ctt, cTT, ctT, det;
    int a;

    if (n < 10)
        return -1;
    ctt = s->stt - s->st * s->st / n;
    cTT = s->sTT - s->sT * s->sT / n;
    ctT = s->stT - s->st * s->sT / n;
    det = cTT * ctt - ctT * ctT;
    if (!(det > 1e-12 * cTT * ctt) || cTT <= 0 || ctt <= 0)
        return -1;
    o->sse = 0;
    o->tmean = s->sT / n;
    for (a = 0; a < 2; a++) {
        double ctc = s->stc[a] - s->st * s->sc[a] / n, cTc = s->sTc[a] - s->sT * s->sc[a] / n;
        double ccc = s->scc[a] - s->sc[a] * s->sc[a] / n, sse, s2;

        o->k[a] = (ctt * cTc - ctT * ctc) / det;
        o->v[a] = (cTT * ctc - ctT * cTc) / det;
        sse = ccc - o->k[a] * cTc - o->v[a] * ctc;
        sse = sse > 0 ? sse : 0;
        s2 = sse / (n - 3);
        o->sk[a] = sqrt(s2 * ctt / det);
        o->sv[a] = sqrt(s2 * cTT / det);
        o->rms[a] = sqrt(sse / n);
        /* the line at the period's start (t = 0) and the mean temperature */
        o->zero[a] = s->sc[a] / n - o->v[a] * s->st / n;
        o->sse += sse;
    }
    return 0;
}

/* The lag that fits best: its index, or -1 */
static int best_lag(const struct host_thermal *th, struct solved *best)
{
    struct solved o;
    int j, jb = -1;

    memset(best, 0, sizeof(*best));
    for (j = 0; j < HOST_THERMAL_TAUS; j++)
        if (solve(&th->sum[j], &o) == 0 && (jb < 0 || o.sse < best->sse)) {
            *best = o;
            jb = j;
        }
    return jb;
}

static void take(struct host_thermal *th, const struct solved *best, int jb)
{
    int a;

    th->tau_index = jb;
    th->tmean_c = best->tmean;
    for (a = 0; a < 2; a++) {
        th->k_gon_per_c[a] = best->k[a];
        th->sigma_k[a] = best->sk[a];
        th->trend_gon_day[a] = best->v[a];
        th->sigma_trend[a] = best->sv[a];
        th->resid_gon[a] = best->rms[a];
        th->zero_gon[a] = best->zero[a];
    }
}

/* The period is over: the lag that fits best, then the checks. */
static void fit(struct host_thermal *th)
{
    struct solved best;
    int jb = best_lag(th, &best), a;

    th->provisional = 0;
    th->refusals++;
    if (jb < 0) {
        snprintf(th->why, sizeof(th->why), "too few results, or the temperature did not move");
        return;
    }
    th->range_c = th->tmax_c[jb] - th->tmin_c[jb];
    if (th->range_c < th->min_range_c) {
        snprintf(th->why, sizeof(th->why),
                 "the temperature moved %.1f degC over the period: %.1f needed to tell its effect",
                 th->range_c, th->min_range_c);
        return;
    }
    for (a = 0; a < 2; a++) {
        /* trend per day: the sums' time is in days */
        if (fabs(best.v[a]) > th->max_trend_gon_day && fabs(best.v[a]) > 3 * best.sv[a]) {
            snprintf(th->why, sizeof(th->why),
                     "the unit moved: %+.4f gon/day about %c (+- %.4f) over the period",
                     best.v[a], "xy"[a], best.sv[a]);
            return;
        }
    }
    th->refusals--;
    th->valid = 1;
    th->why[0] = '\0';
    take(th, &best, jb);
}

/* While learning, from a day on: the period so far, when its temperature
 * moved enough (no trend check: a day says little of one). */
static void provisional(struct host_thermal *th, double elapsed_s)
{
    struct solved best;
    int jb;

    th->provisional = 0;
    if (elapsed_s < 86400 || (jb = best_lag(th, &best)) < 0 ||
        th->tmax_c[jb] - th->tmin_c[jb] < th->min_range_c)
        return;
    take(th, &best, jb);
    th->provisional = 1;
}

int host_thermal_update(struct host_thermal *th, double t_s, double temp_c,
                        const double change_gon[2], double comp_gon[2], double sigma_gon[2])
{
    int j, a, ended = 0;

    for (j = 0; j < HOST_THERMAL_TAUS; j++) {
        double tau = j * 900.0;

        if (!th->have_last || tau <= 0 || t_s <= th->last_s)
            th->lag_c[j] = !th->have_last || tau <= 0 ? temp_c : th->lag_c[j];
        else
            th->lag_c[j] = temp_c + (th->lag_c[j] - temp_c) * exp(-(t_s - th->last_s) / tau);
    }
    th->have_last = 1;
    th->last_s = t_s;
    if (th->learning) {
        double t = (t_s - (isnan(th->start_s) ? (th->start_s = t_s) : th->start_s)) / DAY_S;

        for (j = 0; j < HOST_THERMAL_TAUS; j++) {
            struct host_thermal_sums *s = &th->sum[j];
            double T = th->lag_c[j];

            s->n += 1;
            s->st += t;
            s->sT += T;
            s->stt += t * t;
            s->sTT += T * T;
            s->stT += t * T;
            for (a = 0; a < 2; a++) {
                s->sc[a] += change_gon[a];
                s->stc[a] += t * change_gon[a];
                s->sTc[a] += T * change_gon[a];
                s->scc[a] += change_gon[a] * change_gon[a];
            }
            th->tmin_c[j] = T < th->tmin_c[j] ? T : th->tmin_c[j];
            th->tmax_c[j] = T > th->tmax_c[j] ? T : th->tmax_c[j];
        }
        if (t_s - th->start_s >= th->period_s) {
            fit(th);
            if (th->valid)
                th->learning = 0;
            else
                restart_learning(th);
            ended = 1;
        } else if (!th->valid) {
            provisional(th, t_s - th->start_s);
        }
    }
    for (a = 0; a < 2; a++) {
        int on = th->valid || th->provisional;
        double d = on ? th->lag_c[th->tau_index] - th->tmean_c : 0;

        comp_gon[a] = change_gon[a] - (on ? th->k_gon_per_c[a] * d + th->zero_gon[a] : 0);
        if (sigma_gon != NULL)
            sigma_gon[a] = on ? th->sigma_k[a] * fabs(d) : 0;
    }
    return ended;
}
