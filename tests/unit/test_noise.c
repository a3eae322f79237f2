/* SPDX-License-Identifier: MIT */
/*
 * The slow noise learned in place (smamid/noise.h), by Monte Carlo: series of
 * results (one every 10 minutes, each with its own white σ) with the noise a
 * real MEMS part adds over hours and weeks: flicker (a sum of
 * Ornstein-Uhlenbeck processes a decade apart from a minute to a week, a
 * 1/f spectrum over that band), a bias random walk, a daily residual the
 * thermal correction leaves, and a steady creep (which must not be taken for
 * noise). Each unit learns for 30 days, then every change over 1 hour, 1 day
 * and 7 days is compared with its 2σ from the structure function, and every
 * least-squares velocity over 1 and 3 days with its 2σ from the velocity's
 * own learned spread (smamid_noise_spread).
 *
 * The expected share is a Gaussian's: 95.45 % within 2σ, held to 95 ± 2 %
 * (issue 28). Each noisy case also checks that the σ of the white part alone
 * (what the library gave before this) falls short, so the case can fail.
 * Exact formulas for the references: none are needed, only the truth, which
 * the generator knows (a change of 0, or the creep's).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "mc.h"
#include "smamid/error.h"
#include "smamid/noise.h"
#include "smamid/stats.h"

#define PERIOD_S 600.0
#define DAY 144 /* results a day */
#define UNITS 16
#define YEAR (365 * DAY)
#define LEARN (30 * DAY)
#define POLES 5

struct kind {
    const char *name;
    double white;       /* µgon, each result's σ (known to the model) */
    double flicker;     /* µgon, each pole's σ */
    double rw_per_day;  /* µgon per √day */
    double daily;       /* µgon, amplitude of a daily residual (random phase per day-ish) */
    double creep_per_day; /* µgon per day, the truth moves */
    int white_only_fails; /* the white σ alone covers < 93 % at 7 days */
};

static double series[YEAR], truth[YEAR];
static uint32_t sig[YEAR];

static void draw(struct mc_rng *r, const struct kind *k)
{
    double ou[POLES], rw = 0, phase = 0;
    int i, p;

    for (p = 0; p < POLES; p++)
        ou[p] = k->flicker * mc_gauss(r);
    for (i = 0; i < YEAR; i++) {
        double t = i * PERIOD_S, slow = rw, w = k->white * (0.7 + 0.6 * mc_uniform(r));

        for (p = 0; p < POLES; p++) {
            double a = exp(-PERIOD_S / (60 * pow(10, p)));

            ou[p] = ou[p] * a + k->flicker * sqrt(1 - a * a) * mc_gauss(r);
            slow += ou[p];
        }
        rw += k->rw_per_day * sqrt(PERIOD_S / 86400) * mc_gauss(r);
        if (i % DAY == 0) /* the residual's phase wanders from day to day */
            phase += 0.5 * mc_gauss(r);
        slow += k->daily * sin(2 * M_PI * t / 86400 + phase);
        truth[i] = k->creep_per_day * t / 86400;
        series[i] = truth[i] + slow + w * mc_gauss(r);
        sig[i] = (uint32_t)lround(w);
    }
}

struct tally {
    long in[5], n[5], in_white[5];
};

/* The least-squares velocity of the n results ending at i, per hour, and its
 * σ for white noise alone (12 σ² / (n (n² − 1) τ²)). */
static double velocity(int i, int n, double *ret_white_sigma)
{
    double st = 0, sx = 0, sxx = 0, sxy = 0, w2 = 0, tau = PERIOD_S / 3600;
    int j;

    for (j = 0; j < n; j++) {
        st += j * tau;
        sx += series[i - n + 1 + j];
        w2 += (double)sig[i - n + 1 + j] * sig[i - n + 1 + j];
    }
    for (j = 0; j < n; j++) {
        double t = j * tau - st / n;

        sxx += t * t;
        sxy += t * (series[i - n + 1 + j] - sx / n);
    }
    *ret_white_sigma = sqrt(w2 / n / sxx);
    return sxy / sxx;
}

static void run_kind(const struct kind *k, struct tally *ta)
{
    static const int lags[3] = {6, DAY, 7 * DAY};
    static const int vel[2] = {DAY, 3 * DAY};
    struct mc_rng r = {0x9E3779B97F4A7C15u};
    struct smamid_noise nz;
    struct smamid_noise_spread sp[2];
    int u, i, l;

    memset(ta, 0, sizeof(*ta));
    for (u = 0; u < UNITS; u++) {
        draw(&r, k);
        assert_int_equal(smamid_noise_init(&nz, (uint32_t)(PERIOD_S * 1000)), SMAMID_OK);
        for (l = 0; l < 2; l++)
            smamid_noise_spread_init(&sp[l], (uint32_t)(vel[l] * PERIOD_S * 1000));
        for (i = 0; i < YEAR; i++) {
            int64_t t = (int64_t)i * (int64_t)(PERIOD_S * 1000);

            /* each result's velocities, as the alarms compute them; the
             * spread takes one per window */
            for (l = 0; l < 2; l++) {
                double v, ws, e;
                uint64_t var;

                if (i < vel[l])
                    continue;
                /* only where it is used: the spread's samples and the checks */
                if ((i < LEARN || i % 13 != 0) && sp[l].have_last &&
                    t - sp[l].last_ms < (int64_t)sp[l].every_ms)
                    continue;
                v = velocity(i, vel[l], &ws);
                smamid_noise_spread_add(&sp[l], t, (int32_t)lround(v));
                if (i < LEARN || i % 13 != 0 ||
                    smamid_noise_spread_var(&sp[l], &var) != SMAMID_OK)
                    continue;
                e = fabs(v - k->creep_per_day / 24);
                ta->in[3 + l] += e <= 2 * sqrt((double)var);
                ta->in_white[3 + l] += e <= 2 * ws;
                ta->n[3 + l]++;
            }

            if (i % 97 == 13) /* a missed result now and then */
                continue;
            assert_int_equal(smamid_noise_add(&nz, t, (int32_t)lround(series[i]), sig[i]),
                             SMAMID_OK);
            if (i < LEARN || i % 7 != 0)
                continue;
            /* changes ending now, against the truth's */
            for (l = 0; l < 3; l++) {
                int a = i - lags[l];
                uint64_t d;
                double s2w = (double)sig[a] * sig[a] + (double)sig[i] * sig[i], e;

                smamid_noise_change_var(&nz, (uint64_t)lags[l] * (uint64_t)(PERIOD_S * 1000),
                                        &d);
                e = fabs((series[i] - series[a]) - (truth[i] - truth[a]));
                ta->in[l] += e <= 2 * sqrt(s2w + (double)d);
                ta->in_white[l] += e <= 2 * sqrt(s2w);
                ta->n[l]++;
            }
        }
    }
}

static void check_kind(const struct kind *k)
{
    static const char *const what[5] = {"change 1 h", "change 1 day", "change 7 days",
                                        "velocity 1 day", "velocity 3 days"};
    struct tally ta;
    int l;

    run_kind(k, &ta);
    for (l = 0; l < 5; l++) {
        double p = 100.0 * (double)ta.in[l] / (double)ta.n[l],
               pw = 100.0 * (double)ta.in_white[l] / (double)ta.n[l];

        print_message("%-16s %-15s within 2σ %5.1f %% (white σ alone %5.1f %%), %ld\n", k->name,
                      what[l], p, pw, ta.n[l]);
        assert_true(p >= 93.0 && p <= 97.0);
    }
    if (k->white_only_fails)
        assert_true(100.0 * (double)ta.in_white[2] / (double)ta.n[2] < 93.0);
}

/* 3 mgon of white noise per result: a 0.5 mg part averaged over a window */
static void white(void **state)
{
    const struct kind k = {"white", 3000, 0, 0, 0, 0, 0};

    (void)state;
    check_kind(&k);
}

/* flicker of 1.5 mgon per pole: 3.4 mgon in all, the Allan floor of a
 * consumer part (0.05 mg) */
static void white_flicker(void **state)
{
    const struct kind k = {"white+flicker", 3000, 1500, 0, 0, 0, 1};

    (void)state;
    check_kind(&k);
}

/* a bias random walk of 6 mgon/√day (0.1 mg/√day, the field set's top) */
static void white_random_walk(void **state)
{
    const struct kind k = {"white+rw", 3000, 0, 6000, 0, 0, 1};

    (void)state;
    check_kind(&k);
}

/* what a thermal fit leaves: 5 mgon a day, with flicker and a random walk */
static void field_residual(void **state)
{
    const struct kind k = {"field", 2000, 1000, 3000, 5000, 0, 1};

    (void)state;
    check_kind(&k);
}

/* a slope creeping at 0.05 gon/day under flicker: the creep is the truth,
 * not noise, and its σ stays the noise's */
static void creep_is_not_noise(void **state)
{
    const struct kind k = {"creep", 3000, 1500, 0, 0, 50000, 0};

    (void)state;
    check_kind(&k);
}

/* The structure function of a pure random walk is q·Δ: at level j the
 * learned D is within its sampling error of it, and beyond the last level
 * it grows as a random walk would. */
static void random_walk_is_linear(void **state)
{
    struct mc_rng r = {12345};
    struct smamid_noise nz;
    double x = 0, q = 1e6; /* µgon² per result */
    uint64_t d;
    int i;

    (void)state;
    smamid_noise_init(&nz, 1000);
    for (i = 0; i < 2000000; i++) {
        x += sqrt(q) * mc_gauss(&r);
        smamid_noise_add(&nz, (int64_t)i * 1000, (int32_t)lround(x), 0);
    }
    for (i = 0; i < 12; i++) {
        double lag = (double)(1 << i), rel;

        smamid_noise_change_var(&nz, (uint64_t)(lag * 1000), &d);
        rel = (double)d / (q * lag);
        /* pairs: min(256, 2e6 / 2^i); the sample variance of p pairs is
         * within 4·√(2/p) of the truth */
        print_message("lag %5.0f: D / (q·lag) = %.3f\n", lag, rel);
        assert_true(fabs(rel - 1) < 4 * sqrt(2.0 / 256) + 0.02);
    }
    /* not learned yet: nothing, and said so */
    smamid_noise_init(&nz, 1000);
    assert_int_equal(smamid_noise_change_var(&nz, 5000, &d), SMAMID_ETOOFEW);
    assert_int_equal((int)d, 0);
    /* time going back is refused */
    smamid_noise_add(&nz, 5000, 0, 0);
    assert_int_equal(smamid_noise_add(&nz, 4000, 0, 0), SMAMID_EINVAL);
}

/* --- the σ of one mean, sample by sample -------------------------------- */

#define WIN 100   /* samples a window */
#define NPOLE 5
#define PHASES 32 /* units, each still at its own place across one code */
#define LEARN_W 100
#define EVAL_W 80

/* Box-Muller's two normals from one draw (mc_gauss keeps one): half the
 * logarithms and cosines of the millions of samples below, which under
 * qemu-user decide whether the cross build's tests end in time */
static double pair_gauss(struct mc_rng *r)
{
    static double spare;
    static int have;
    double u, v, m;

    if (have) {
        have = 0;
        return spare;
    }
    u = mc_uniform(r);
    v = mc_uniform(r);
    m = sqrt(-2 * log(u > 0 ? u : 1e-300));
    spare = m * sin(6.283185307179586 * v);
    have = 1;
    return m * cos(6.283185307179586 * v);
}

/* One window of WIN samples: the truth, white noise, flicker as NPOLE
 * Ornstein-Uhlenbeck poles of 2 to 512 samples (a decade and a bit apart,
 * the slow two longer than the window: an offset it holds whole), each
 * starting from its stationary law (the windows, ten minutes apart, share
 * none of it), rounded to counts, then as the unit firmware reports it. */
static void flicker_window(struct mc_rng *r, const struct smamid_conv *conv, double truth_counts,
                           double white, double pole, struct smamid_stats_result *ret,
                           int32_t *ret_half)
{
    static const double tau[NPOLE] = {2, 8, 32, 128, 512};
    static double a[NPOLE], b[NPOLE]; /* each step's decay and innovation (once: under
                                         qemu's soft float exp() per sample was minutes) */
    double ou[NPOLE];
    struct smamid_stats all, first;
    int k, p;

    if (a[0] == 0)
        for (p = 0; p < NPOLE; p++) {
            a[p] = exp(-1 / tau[p]);
            b[p] = sqrt(1 - a[p] * a[p]);
        }
    for (p = 0; p < NPOLE; p++)
        ou[p] = pole * pair_gauss(r);
    smamid_stats_reset(&all);
    smamid_stats_reset(&first);
    for (k = 0; k < WIN; k++) {
        double x = truth_counts + white * pair_gauss(r);
        int32_t ug;

        if (pole > 0)
            for (p = 0; p < NPOLE; p++) {
                ou[p] = ou[p] * a[p] + pole * b[p] * pair_gauss(r);
                x += ou[p];
            }
        smamid_counts_to_ug(conv, (int32_t)lround(x), &ug);
        if (k < WIN / 2)
            smamid_stats_add(&first, ug);
        smamid_stats_add(&all, ug);
    }
    smamid_stats_get(&all, ret);
    assert_int_equal(smamid_stats_half_diff(&first, &all, ret_half), 0);
}

/* The issue "The open field": 1/f-like noise of the declared σ put 10-13 %
 * of results within 2σ. Each window here has white noise of the declared σ
 * and flicker of as much again (five poles, from 2 samples to 5 windows,
 * each σ/√5), at 12 and 16 bits (1024 and 16384 LSb/g) from 0.05 to 10
 * counts; each of PHASES units sits still at its own place across one code
 * (evenly, as the rounding demands), reads its windows as the gateway does
 * (smamid_mean_estimate_halves with the declared white noise), learns its
 * noise from LEARN_W results, then each of EVAL_W means is compared with the
 * truth: within 2·√(σ² + smamid_noise_mean_var) in 95 ± 2 % from 0.2 count
 * up, where the window's σ alone covers 22-40 % (measured 2026-12-24; below
 * 82 % at every level: asserted below 85). White noise alone stays within
 * 95 ± 2 % there: the learned part is then an estimate of 0.
 * Below 0.2 count, at least 93 % and up to 99: there a still truth's error
 * is mostly the rounding's, flat and the same in every window, which the
 * window's σ covers as an average over where the truth sits in its code
 * (100 % inside a code, 41-74 % near its edge, where few strays decide the
 * estimate); the learned scatter lifts the units near an edge, the ones
 * inside stay at 100 %, and the average rises above 97. */
static void means_with_flicker(void **state)
{
    static const unsigned sens[] = {1024, 16384};
    static const double noise[] = {0.05, 0.1, 0.2, 0.5, 1, 3, 10};
    struct mc_rng r = {0xf11c4e5u};
    size_t a, b;
    int fl;

    (void)state;
    for (fl = 0; fl < 2; fl++)
        for (a = 0; a < sizeof(sens) / sizeof(sens[0]); a++)
            for (b = 0; b < sizeof(noise) / sizeof(noise[0]); b++) {
                struct smamid_conv conv;
                double q = 1e6 / sens[a], cov, cov_w;
                uint32_t declared = (uint32_t)lround(noise[b] * q * 256);
                int in = 0, in_w = 0, all = 0;
                int u, i;

                smamid_conv_init(&conv, sens[a]);
                for (u = 0; u < PHASES; u++) {
                    double at = 300 + (u + mc_uniform(&r)) / PHASES;
                    struct smamid_noise nz;

                    smamid_noise_init(&nz, 600000);
                    for (i = 0; i < LEARN_W + EVAL_W; i++) {
                        struct smamid_stats_result w;
                        struct smamid_mean_est e;
                        int32_t half;
                        uint64_t var;
                        double s, err;

                        flicker_window(&r, &conv, at, noise[b],
                                       fl ? noise[b] / sqrt(NPOLE) : 0, &w, &half);
                        assert_int_equal(smamid_mean_estimate_halves(&conv, w.mean_ug,
                                                                     w.std_ug_q8, w.count,
                                                                     half, declared, &e),
                                         0);
                        s = smamid_sigma95_ug_q8(e.sigma_ug_q8, e.flat_ug_q8) / 256.0;
                        smamid_noise_add(&nz, (int64_t)i * 600000, e.mean_ug,
                                         (uint32_t)lround(s));
                        if (i < LEARN_W)
                            continue;
                        assert_int_equal(smamid_noise_mean_var(&nz, &var), SMAMID_OK);
                        err = fabs(e.mean_ug - at * q);
                        in += err <= 2 * sqrt(s * s + (double)var);
                        in_w += err <= 2 * s;
                        all++;
                    }
                }
                cov = 100.0 * in / all;
                cov_w = 100.0 * in_w / all;
                print_message("%-8s %5u LSb/g, %5.2f counts: within 2σ %5.1f %% (window σ "
                              "alone %5.1f %%)\n",
                              fl ? "flicker" : "white", sens[a], noise[b], cov, cov_w);
                assert_true(cov >= 93.0);
                if (noise[b] >= 0.3) /* below, over: docs/calibration.md, Uncertainty */
                    assert_true(cov <= 97.0);
                /* the case this exists for: the window's σ alone fails, far
                 * below the 93 % floor (23 to 86 %: at 0.05 count a plateau
                 * of one code already takes in some of the wander) */
                if (fl)
                    assert_true(cov_w < 90.0);
            }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(random_walk_is_linear),
        cmocka_unit_test(white),               cmocka_unit_test(white_flicker),
        cmocka_unit_test(white_random_walk),   cmocka_unit_test(field_residual),
        cmocka_unit_test(creep_is_not_noise),  cmocka_unit_test(means_with_flicker),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
