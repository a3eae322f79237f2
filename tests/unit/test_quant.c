/* SPDX-License-Identifier: MIT */
/* smamid_mean_estimate: a window's mean de-quantized with the part's noise,
 * against long double on windows built code by code, and by Monte Carlo:
 * 95 ± 2 % of results within 2σ from 0.05 to 10 counts of noise. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "mc.h"
#include "smamid/smamid.h"

/* Q(z) = P(N(0,1) > z) and its inverse, in long double */
static long double tail(long double z)
{
    return 0.5L * erfcl(z / sqrtl(2.0L));
}

static long double tail_inv(long double p)
{
    long double lo = -40, hi = 40;
    int i;

    for (i = 0; i < 200; i++) {
        long double m = (lo + hi) / 2;

        if (tail(m) > p)
            lo = m;
        else
            hi = m;
    }
    return (lo + hi) / 2;
}

static long double pdf(long double z)
{
    return expl(-z * z / 2) / sqrtl(2 * 3.14159265358979323846L);
}

/* A window of n samples, k of them on code c + 1 and the rest on c, through
 * conv and the library's accumulator, as a unit would report it. */
static void two_code_window(const struct smamid_conv *conv, int32_t c, uint32_t k, uint32_t n,
                            struct smamid_stats_result *r)
{
    struct smamid_stats st;
    int32_t lo, hi;
    uint32_t i;

    smamid_counts_to_ug(conv, c, &lo);
    smamid_counts_to_ug(conv, c + 1, &hi);
    smamid_stats_reset(&st);
    for (i = 0; i < n; i++)
        smamid_stats_add(&st, i < k ? hi : lo);
    smamid_stats_get(&st, r);
}

/* Two codes: the truth sits u·Φ⁻¹(p) from the boundary c + ½. Its σ² (in
 * counts², the delta method on the minority's share m = min(p, 1 − p) of k
 * = n·m samples) is u² m²(1 − m)/(φ² (k − ½)), k − ½ for k (at least ¼:
 * Poisson's interval for one or two samples across is wider than 1/k says,
 * issue 30), + (u/φ)² δ²/3 for δ = 1 µg (the mean's rounding and its codes',
 * ½ µg each, move the share) + (½ µg)²/3 (the estimate sent in whole µg).
 * What the library sees of p is the mean, rounded to 1 µg from codes each
 * rounded to ½ µg: p is known to within δp = 1 µg / q, and the reference
 * is taken at p ± δp. */
static void ref_two(long double p, uint32_t n, long double u, long double q, long double *x,
                    long double *sg)
{
    long double z = -tail_inv(p), dc = 1.0L / q, g = u / pdf(z);
    long double m = fminl(p, 1 - p), k = fmaxl(n * m - 0.5L, 0.25L);

    *x = (-713 + 0.5L + u * z) * q; /* the truth, µg */
    *sg = q * sqrtl(u * u * m * m * (1 - m) / (pdf(z) * pdf(z) * k) + g * g * dc * dc / 3 +
                    0.25L / (q * q) / 3);
}

static void test_two_codes_against_long_double(void **state)
{
    static const uint32_t sens[] = {1024, 1000, 4069, 16384};
    static const double noise[] = {0.05, 0.1, 0.2, 0.4};
    static const uint32_t sizes[] = {20, 100, 400, 3000};
    size_t a, b, c;

    (void)state;
    for (a = 0; a < sizeof(sens) / sizeof(sens[0]); a++)
        for (b = 0; b < sizeof(noise) / sizeof(noise[0]); b++)
            for (c = 0; c < sizeof(sizes) / sizeof(sizes[0]); c++) {
                struct smamid_conv conv;
                uint32_t n = sizes[c], k;
                long double q = 1e6L / sens[a], u = noise[b];

                smamid_conv_init(&conv, sens[a]);
                for (k = 2; k < n - 1; k += n / 17 + 1) {
                    struct smamid_stats_result r;
                    struct smamid_mean_est e;
                    long double p = (long double)k / n, dp = 1 / q, x0, x1, s0, s1, sg;

                    if (p <= 2 * dp || p >= 1 - 2 * dp)
                        continue; /* the rounding hides k: the plateau's case (Monte Carlo) */
                    ref_two(p - dp, n, u, q, &x0, &s0);
                    ref_two(p + dp, n, u, q, &x1, &s1);
                    two_code_window(&conv, -713, k, n, &r);
                    assert_int_equal(smamid_mean_estimate(&conv, r.mean_ug, r.std_ug_q8, r.count,
                                                          (uint32_t)lroundl(u * q * 256), &e),
                                     0);
                    sg = e.sigma_ug_q8 / 256.0L;
                    /* and the tables: z within 2e-4, G within 0.3 % near P = ½ */
                    if (e.mean_ug < x0 - 1 - 2e-4L * u * q || e.mean_ug > x1 + 1 + 2e-4L * u * q ||
                        sg < fminl(s0, s1) * 0.995L - 0.01L || sg > fmaxl(s0, s1) * 1.005L + 0.01L)
                        fail_msg("sens %u noise %.2f n %u k %u: mean %d sigma %.3Lf, want "
                                 "%.3Lf..%.3Lf %.3Lf..%.3Lf",
                                 sens[a], noise[b], n, k, e.mean_ug, sg, x0, x1, s0, s1);
                    assert_int_equal(e.flat_ug_q8, 0);
                }
            }
}

/* One code: flat to within u·Q⁻¹(ln 20 / n) of either edge (where a window
 * with no sample across still has a chance of 5 %; with the samples the
 * mean's rounding could hide), reported as the flat error whose 95 % point
 * that is (over 0.95); soft by π/√6 · u/t0, t0 = Q⁻¹(1/n); and the estimate's
 * rounding to 1 µg, (½ µg)²/3. */
static void test_one_code_is_a_plateau(void **state)
{
    static const double noise[] = {0.02, 0.05, 0.1};
    static const uint32_t sizes[] = {10, 40, 400};
    size_t b, c;

    (void)state;
    for (b = 0; b < sizeof(noise) / sizeof(noise[0]); b++)
        for (c = 0; c < sizeof(sizes) / sizeof(sizes[0]); c++) {
            struct smamid_conv conv;
            struct smamid_stats_result r;
            struct smamid_mean_est e;
            uint32_t n = sizes[c];
            long double q = 1e6L / 1024, u = noise[b];
            long double t0 = tail_inv((1 + n * 0.5L / q) / n);
            long double t20 = tail_inv((logl(20) + n * 0.5L / q) / n);
            long double h = (0.5L - u * t20) / 0.95L, soft = 1.2825498301L * u / t0;

            smamid_conv_init(&conv, 1024);
            two_code_window(&conv, 1000, 0, n, &r);
            assert_int_equal(r.std_ug_q8, 0);
            assert_int_equal(
                smamid_mean_estimate(&conv, r.mean_ug, 0, n, (uint32_t)lroundl(u * q * 256), &e),
                0);
            assert_int_equal(e.mean_ug, r.mean_ug); /* the code itself */
            assert_true(fabsl(e.flat_ug_q8 / 256.0L - h * q) < 0.003L * h * q + 0.05L);
            assert_true(fabsl(e.sigma_ug_q8 / 256.0L -
                              q * sqrtl(h * h / 3 + soft * soft + 0.25L / (q * q) / 3)) <
                        0.003L * q * h + 0.05L);
        }
}

/* Without the noise, the mean stands with smamid_sem_quantized's σ, and a
 * constant window is flat over ±½ count. */
static void test_unknown_noise_keeps_the_mean(void **state)
{
    struct smamid_conv conv;
    struct smamid_mean_est e;
    uint32_t sg;

    (void)state;
    smamid_conv_init(&conv, 1024);
    assert_int_equal(smamid_mean_estimate(&conv, 12345, 100000, 40, 0, &e), 0);
    assert_int_equal(smamid_sem_quantized(100000, 40, smamid_conv_step_ug_q8(&conv), &sg), 0);
    assert_int_equal(e.mean_ug, 12345);
    assert_int_equal(e.sigma_ug_q8, sg);
    assert_int_equal(e.flat_ug_q8, 0);
    assert_int_equal(smamid_mean_estimate(&conv, 976563, 0, 40, 0, &e), 0);
    assert_int_equal(e.flat_ug_q8, 125000); /* 976.5625 / 2 µg */
}

/* The 95 % factor: none for a Gaussian, k95/1.96 = 0.95·√3/1.96 for a
 * flat error alone (σ = h/√3: 95 % lie within 0.95 h), 1.9174/1.96 with
 * half the variance flat (scripts/gen-quant-tables integrates these). */
static void test_sigma95_factor(void **state)
{
    (void)state;
    assert_int_equal(smamid_sigma95_ug_q8(256000, 0), 256000);
    assert_true(fabs(smamid_sigma95_ug_q8(256000, (uint32_t)lround(256000 * sqrt(3.0))) -
                     256000 * 0.95 * sqrt(3.0) / 1.959964) < 30);
    assert_true(fabs(smamid_sigma95_ug_q8(256000, (uint32_t)lround(256000 * sqrt(1.5))) -
                     256000 * 1.9174 / 1.959964) < 200);
}

static void test_errors(void **state)
{
    struct smamid_conv conv, blank = {0, 0};
    struct smamid_mean_est e = {7, 8, 9};

    (void)state;
    smamid_conv_init(&conv, 1024);
    assert_int_equal(smamid_mean_estimate(NULL, 0, 0, 10, 100, &e), SMAMID_ENULL);
    assert_int_equal(smamid_mean_estimate(&conv, 0, 0, 10, 100, NULL), SMAMID_ENULL);
    assert_int_equal(smamid_mean_estimate(&conv, 0, 0, 0, 100, &e), SMAMID_ETOOFEW);
    assert_int_equal(smamid_mean_estimate(&blank, 0, 0, 10, 100, &e), SMAMID_EINVAL);
    assert_int_equal(e.mean_ug, 7);
    assert_int_equal(e.sigma_ug_q8, 8);
    assert_int_equal(e.flat_ug_q8, 9);
    /* with halves: the same errors; a still window (halves within their
     * noise) is read exactly as without them */
    assert_int_equal(smamid_mean_estimate_halves(NULL, 0, 0, 10, 5, 100, &e), SMAMID_ENULL);
    assert_int_equal(smamid_mean_estimate_halves(&conv, 0, 0, 0, 5, 100, &e), SMAMID_ETOOFEW);
    assert_int_equal(smamid_mean_estimate_halves(&blank, 0, 0, 10, 5, 100, &e), SMAMID_EINVAL);
    {
        struct smamid_mean_est a, b;

        /* s = 1 mg over 400: the halves' σ is 100 µg; 250 µg is within 3σ */
        assert_int_equal(smamid_mean_estimate(&conv, 12345, 256000, 400, 256000, &a), 0);
        assert_int_equal(smamid_mean_estimate_halves(&conv, 12345, 256000, 400, 250, 256000, &b),
                         0);
        assert_memory_equal(&a, &b, sizeof(a));
        /* 400 µg is past it: read as a sweep, the mean as it is */
        assert_int_equal(smamid_mean_estimate_halves(&conv, 12345, 256000, 400, 400, 256000, &b),
                         0);
        assert_int_equal(b.mean_ug, 12345);
    }
    /* the extremes saturate, they do not wrap */
    assert_int_equal(smamid_mean_estimate(&conv, INT32_MAX, UINT32_MAX, UINT32_MAX, UINT32_MAX, &e),
                     0);
    assert_int_equal(smamid_mean_estimate(&conv, INT32_MIN, 0, 1, 1, &e), 0);
    assert_true(e.mean_ug <= INT32_MIN + 1000);
    assert_int_equal(smamid_mean_estimate_halves(&conv, INT32_MAX, UINT32_MAX, UINT32_MAX,
                                                 INT32_MIN, UINT32_MAX, &e),
                     0);
    assert_int_equal(smamid_mean_estimate_halves(&conv, INT32_MIN, 0, 4, INT32_MAX, 1, &e), 0);
}

/* Monte Carlo: windows of a 12-bit part (1024 LSb/g), the truth anywhere in
 * 100 codes, noise of 0.05 to 10 counts known to the rule: the share of
 * estimates within 2σ (σ as smamid_sigma95_ug_q8 reports it) of the truth.
 * Without the noise the old rule covered 96 to 100 % from 0.05 to 0.4 count
 * (tests/unit/test_stats.c); with it, 95 ± 2 % everywhere. */
static void test_covers_the_truth(void **state)
{
    static const double noise[] = {0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.7, 1, 2, 5, 10};
    static const uint32_t sizes[] = {40, 400, 4000};
    struct mc_rng rng = {0x5eedu};
    struct smamid_conv conv;
    size_t a, b;

    (void)state;
    smamid_conv_init(&conv, 1024);
    for (b = 0; b < sizeof(sizes) / sizeof(sizes[0]); b++)
        for (a = 0; a < sizeof(noise) / sizeof(noise[0]); a++) {
            const int trials = sizes[b] > 1000 ? 1500 : 6000;
            int t, inside = 0;
            double cov, err2 = 0, err2_raw = 0;
            uint32_t noise_q8 = (uint32_t)lround(noise[a] * 1e6 / 1024 * 256);

            for (t = 0; t < trials; t++) {
                double truth = 1e6 * (0.2 + 0.1 * mc_uniform(&rng));
                struct smamid_stats st;
                struct smamid_stats_result r;
                struct smamid_mean_est e;

                mc_window(&rng, &conv, truth, noise[a], sizes[b], &st);
                smamid_stats_get(&st, &r);
                assert_int_equal(
                    smamid_mean_estimate(&conv, r.mean_ug, r.std_ug_q8, r.count, noise_q8, &e), 0);
                inside += fabs(e.mean_ug - truth) <=
                          2 * smamid_sigma95_ug_q8(e.sigma_ug_q8, e.flat_ug_q8) / 256.0;
                err2 += (e.mean_ug - truth) * (e.mean_ug - truth);
                err2_raw += (r.mean_ug - truth) * (r.mean_ug - truth);
            }
            cov = (double)inside / trials;
            print_message("noise %5.2f counts, n %4u: %5.1f %% within 2 sigma; RMS error %.1f "
                          "ug (the mean as it is: %.1f)\n",
                          noise[a], sizes[b], 100 * cov, sqrt(err2 / trials),
                          sqrt(err2_raw / trials));
            /* below 0.3 count, over: test_covers_the_truth_at_every_phase */
            assert_true(cov >= 0.93 && cov <= (noise[a] < 0.2 ? 1.0 : 0.97));
        }
}

/* The same, with the truth placed across its code, not at random (issue 30):
 * at each of 11 places from a code to the boundary with the next (0 to ½
 * count; the other half mirrors it), 12- and 16-bit parts, windows of 40 and
 * 400, 0.05 to 10 counts. Each place at least 90 % within 2σ (the rule aims
 * at 93; 400 windows a place: 1.1 % of spread at 95 %), and on average over
 * the places 93 to 97 % from 0.3 count up, and at least 93 % below, where
 * windows of one code cannot tell the truths of a plateau apart: an interval
 * that covers the one at its edge covers those inside too. Before this
 * rule, one place was covered in 40 % of windows (12 bits, 0.05 count, 400
 * samples, 0.35 count from a code) and the boundary in 74 % (16 bits). The
 * table is printed: docs/calibration.md, Uncertainty, has it. */
static void test_covers_the_truth_at_every_phase(void **state)
{
    static const double noise[] = {0.05, 0.1, 0.15, 0.2, 0.3, 0.45, 0.7, 1, 2, 10};
    static const uint32_t parts[] = {1024, 16384}, sizes[] = {40, 400};
    const int places = 11, trials = 400;
    struct mc_rng rng = {0x9a5eu};
    size_t l, b, a;

    (void)state;
    for (l = 0; l < 2; l++)
        for (b = 0; b < 2; b++) {
            struct smamid_conv conv;
            double ug_per_count = 1e6 / parts[l];

            smamid_conv_init(&conv, parts[l]);
            print_message("%5u LSb/g, n %3u: within 2 sigma (%%) with the truth at 0, 0.05, "
                          "... 0.5 count from a code, and their mean\n", parts[l], sizes[b]);
            for (a = 0; a < sizeof(noise) / sizeof(noise[0]); a++) {
                uint32_t noise_q8 = (uint32_t)lround(noise[a] * ug_per_count * 256);
                char line[160];
                int p, len = 0;
                double sum = 0, least = 1;

                for (p = 0; p < places; p++) {
                    int t, inside = 0;

                    for (t = 0; t < trials; t++) {
                        /* 50 codes: each its own rounding of µg */
                        double truth = (200 + t % 50 + 0.05 * p) * ug_per_count;
                        struct smamid_stats st;
                        struct smamid_stats_result r;
                        struct smamid_mean_est e;

                        mc_window(&rng, &conv, truth, noise[a], sizes[b], &st);
                        smamid_stats_get(&st, &r);
                        assert_int_equal(smamid_mean_estimate(&conv, r.mean_ug, r.std_ug_q8,
                                                              r.count, noise_q8, &e),
                                         0);
                        inside += fabs(e.mean_ug - truth) <=
                                  2 * smamid_sigma95_ug_q8(e.sigma_ug_q8, e.flat_ug_q8) / 256.0;
                    }
                    sum += (double)inside / trials;
                    if ((double)inside / trials < least)
                        least = (double)inside / trials;
                    len += snprintf(line + len, sizeof(line) - (size_t)len, " %5.1f",
                                    100.0 * inside / trials);
                }
                print_message("  noise %5.2f:%s  mean %5.1f\n", noise[a], line,
                              100 * sum / places);
                assert_true(least >= 0.90);
                assert_true(sum / places >= 0.93 && (noise[a] < 0.25 || sum / places <= 0.97));
            }
        }
}

/* A window whose truth drifts by D counts from its first sample to its last
 * (a unit turning, or heating inside a long window), as the unit firmware
 * reports it: the mean and s of all samples, and the halves' difference
 * (smamid_stats_half_diff, the first ⌊n/2⌋ accumulated on their own). The
 * truth's mean over the window is what the result stands for. */
static void drift_window(struct mc_rng *r, const struct smamid_conv *conv, double start_counts,
                         double sweep, double noise_counts, uint32_t n,
                         struct smamid_stats_result *ret, int32_t *ret_half_diff,
                         double *ret_truth_ug)
{
    struct smamid_stats all, first;
    double sum = 0;
    uint32_t k;

    smamid_stats_reset(&all);
    smamid_stats_reset(&first);
    for (k = 0; k < n; k++) {
        double x = start_counts + sweep * k / (n - 1);
        int32_t ug;

        sum += x;
        smamid_counts_to_ug(conv, (int32_t)lround(x + noise_counts * mc_gauss(r)), &ug);
        if (k < n / 2)
            smamid_stats_add(&first, ug);
        smamid_stats_add(&all, ug);
    }
    smamid_stats_get(&all, ret);
    assert_int_equal(smamid_stats_half_diff(&first, &all, ret_half_diff), 0);
    *ret_truth_ug = sum / n * 1e6 / conv->sens_lsb_per_g;
}

/* The issue "The open field": a drift of one count inside a 400-sample
 * window at 0.1 count of noise put 0-29 % of the de-quantized means within
 * 2σ (the histogram read as one truth's shares in Gaussian noise). Here, with
 * the halves' difference, at 12 and 16 bits (1024 and 16384 LSb/g), from
 * 0.05 to 10 counts of noise and sweeps of 0.3 to 8.7 counts, the sweep's
 * start placed evenly across a whole code (not at random: where a sweep
 * starts decides what the rounding leaves):
 *   - from 0.5 count of noise up (the noise dithers the codes: every real
 *     16-bit part, and 12-bit ones from 0.5 mg), 95 ± 2 % within 2σ;
 *   - below it, at least 93 %: where a few codes' runs cannot tell how fast
 *     the truth swept (one boundary crossed: any sweep up to a code gives
 *     the same runs), σ spans every sweep they allow, and up to 100 % of
 *     results lie within 2σ;
 *   - the limit, printed and not held to 93 %: a sweep of less than a code
 *     under 0.2 count of noise that ends near a boundary leaves a few
 *     strays on the next code, as a still truth near it would; no window
 *     statistic tells the two apart (78-93 % here). Still it beats reading
 *     the window as still, which this test requires: below 0.5 count of
 *     noise the still reading covers 2-60 % of drifting windows. */
static void test_drift_inside_a_window(void **state)
{
    static const uint16_t sens[] = {1024, 16384};
    static const double noise[] = {0.05, 0.1, 0.2, 0.35, 0.5, 1, 3, 10};
    static const double sweeps[] = {0.3, 0.6, 1, 1.5, 2.5, 4.3, 8.7};
    const uint32_t n = 400;
    const int phases = 40, per_phase = 40;
    struct mc_rng rng = {0xd71f7u};
    size_t a, b, c;
    double worst_still = 1;

    (void)state;
    for (a = 0; a < sizeof(sens) / sizeof(sens[0]); a++) {
        struct smamid_conv conv;
        double q = 1e6 / sens[a];

        smamid_conv_init(&conv, sens[a]);
        for (b = 0; b < sizeof(noise) / sizeof(noise[0]); b++)
            for (c = 0; c < sizeof(sweeps) / sizeof(sweeps[0]); c++) {
                uint32_t noise_q8 = (uint32_t)lround(noise[b] * q * 256);
                int p, t, inside = 0, inside_still = 0, all = phases * per_phase;
                double cov, cov_still;

                for (p = 0; p < phases; p++)
                    for (t = 0; t < per_phase; t++) {
                        /* the sweep's start across one code, 300 codes up */
                        double start = 300 + (p + mc_uniform(&rng)) / phases, truth;
                        struct smamid_stats_result r;
                        struct smamid_mean_est e, es;
                        int32_t hd;

                        drift_window(&rng, &conv, start, sweeps[c], noise[b], n, &r, &hd,
                                     &truth);
                        assert_int_equal(smamid_mean_estimate_halves(&conv, r.mean_ug,
                                                                     r.std_ug_q8, r.count, hd,
                                                                     noise_q8, &e),
                                         0);
                        assert_int_equal(smamid_mean_estimate(&conv, r.mean_ug, r.std_ug_q8,
                                                              r.count, noise_q8, &es),
                                         0);
                        inside += fabs(e.mean_ug - truth) <=
                                  2 * smamid_sigma95_ug_q8(e.sigma_ug_q8, e.flat_ug_q8) / 256.0;
                        inside_still +=
                            fabs(es.mean_ug - truth) <=
                            2 * smamid_sigma95_ug_q8(es.sigma_ug_q8, es.flat_ug_q8) / 256.0;
                    }
                cov = (double)inside / all;
                cov_still = (double)inside_still / all;
                if (cov_still < worst_still)
                    worst_still = cov_still;
                print_message("%5u LSb/g, noise %5.2f counts, sweep %4.1f counts: %5.1f %% within "
                              "2 sigma (read as still: %5.1f %%)\n",
                              sens[a], noise[b], sweeps[c], 100 * cov, 100 * cov_still);
                if (noise[b] >= 0.5)
                    assert_true(cov >= 0.93 && cov <= 0.97);
                else if (noise[b] >= 0.2 || sweeps[c] >= 1)
                    assert_true(cov >= 0.93);
                else
                    assert_true(cov > cov_still + 0.2);
            }
    }
    /* the case this test exists for: read as still, it fails */
    assert_true(worst_still < 0.1);
}

/* A part declared three times quieter than it is (the issue "The open field":
 * noise_mg = 0.1 for a part with 0.3 mg put 0.1-28 % of a 12-bit unit's means
 * within 2σ): a unit's windows, its truth anywhere in 100 codes each time (a
 * slope's heat moves it across many), learned as they come. Once
 * SMAMID_NOISE_SEEN_MIN windows showed the noise, the larger one is used and
 * 95 ± 2 % lie within 2σ again; the declared one alone covers far fewer. From
 * 0.25 count up (below it, no window of 400 has a sample two codes out: no
 * window can tell, the limit docs/calibration.md states). The declared
 * alone (with only what each window shows by itself): 36 % at 0.3 count,
 * 61 % at 0.35, 85 % at 0.4 (printed). */
static void test_under_declared_noise_is_seen(void **state)
{
    /* 12 and 16 bits at ±2 g; at 16 bits the mean in whole µg hides 3
     * samples of 400, and from 0.25 to 0.4 count even the exact noise covers
     * only 93-94 %: from 0.5 count there (measured, docs/calibration.md) */
    static const double noise12[] = {0.3, 0.35, 0.4, 0.5, 1, 3, 10, 0};
    static const double noise16[] = {0.5, 1, 3, 10, 0};
    static const double *const noises[] = {noise12, noise16};
    static const unsigned lsb[] = {1024, 16384};
    struct mc_rng rng = {0xdec1a2edu};
    size_t a, b;

    (void)state;
    for (b = 0; b < 2; b++)
        for (a = 0; noises[b][a] != 0; a++) {
            const double *noise = noises[b];
            const int warm = 40, trials = 3000;
            struct smamid_conv conv;
            struct smamid_noise_seen seen = {0, 0};
            int t, inside = 0, inside_declared = 0;
            double count_ug, cov, cov_d;
            uint32_t declared_q8, used = 0, seen_q8 = 0;
            enum smamid_noise_verdict v = SMAMID_NOISE_UNSEEN;

            smamid_conv_init(&conv, lsb[b]);
            count_ug = 1e6 / lsb[b];
            declared_q8 = (uint32_t)lround(noise[a] / 3 * count_ug * 256);
            for (t = 0; t < warm + trials; t++) {
                double truth = 1e6 * (0.2 + 100 * mc_uniform(&rng) / lsb[b]);
                struct smamid_stats st;
                struct smamid_stats_result r;
                struct smamid_mean_est e, ed;
                uint32_t w;

                mc_window(&rng, &conv, truth, noise[a], 400, &st);
                smamid_stats_get(&st, &r);
                v = smamid_noise_choose(&seen, declared_q8, &used, &seen_q8);
                if (smamid_window_noise(&conv, r.mean_ug, r.std_ug_q8, r.count, &w) == SMAMID_OK)
                    smamid_noise_seen_add(&seen, w);
                if (t < warm)
                    continue;
                assert_int_equal(
                    smamid_mean_estimate(&conv, r.mean_ug, r.std_ug_q8, r.count, used, &e), 0);
                assert_int_equal(smamid_mean_estimate(&conv, r.mean_ug, r.std_ug_q8, r.count,
                                                      declared_q8, &ed),
                                 0);
                inside += fabs(e.mean_ug - truth) <=
                          2 * smamid_sigma95_ug_q8(e.sigma_ug_q8, e.flat_ug_q8) / 256.0;
                inside_declared += fabs(ed.mean_ug - truth) <=
                                   2 * smamid_sigma95_ug_q8(ed.sigma_ug_q8, ed.flat_ug_q8) / 256.0;
            }
            cov = (double)inside / trials;
            cov_d = (double)inside_declared / trials;
            print_message("%5u LSb/g, noise %5.2f counts declared %5.3f: seen %.3f counts, "
                          "%5.1f %% within 2 sigma (the declared alone %5.1f %%)\n",
                          lsb[b], noise[a], noise[a] / 3, seen_q8 / 256.0 / count_ug, 100 * cov,
                          100 * cov_d);
            assert_int_equal(v, SMAMID_NOISE_MORE);
            /* the seen noise within 10 % of the part's */
            assert_true(fabs(seen_q8 / 256.0 / count_ug / noise[a] - 1) < 0.10);
            assert_true(cov >= 0.93 && cov <= 0.97);
        }
}


/* A part as declared: its windows agree, and what they show changes nothing. */
static void test_declared_noise_agrees(void **state)
{
    static const double noise[] = {0.3, 0.5, 2};
    struct mc_rng rng = {0xa9ee5u};
    struct smamid_conv conv;
    size_t a;

    (void)state;
    smamid_conv_init(&conv, 1024);
    for (a = 0; a < sizeof(noise) / sizeof(noise[0]); a++) {
        struct smamid_noise_seen seen = {0, 0};
        uint32_t declared_q8 = (uint32_t)lround(noise[a] * 1e6 / 1024 * 256), used, s, w;
        int t;

        for (t = 0; t < 200; t++) {
            struct smamid_stats st;
            struct smamid_stats_result r;

            mc_window(&rng, &conv, 1e6 * (0.2 + 0.1 * mc_uniform(&rng)), noise[a], 400, &st);
            smamid_stats_get(&st, &r);
            if (smamid_window_noise(&conv, r.mean_ug, r.std_ug_q8, r.count, &w) == SMAMID_OK)
                smamid_noise_seen_add(&seen, w);
        }
        assert_int_equal(smamid_noise_choose(&seen, declared_q8, &used, &s), SMAMID_NOISE_AGREES);
        assert_int_equal(used, declared_q8);
        /* four times the part's noise declared: kept (the larger), and said */
        assert_int_equal(smamid_noise_choose(&seen, 4 * declared_q8, &used, &s), SMAMID_NOISE_LESS);
        assert_int_equal(used, 4 * declared_q8);
        /* nothing declared stays unknown */
        assert_int_equal(smamid_noise_choose(&seen, 0, &used, &s), SMAMID_NOISE_UNDECLARED);
        assert_int_equal(used, 0);
    }
}

/* One code, or two, tell nothing of the noise; a turn or a knock is not the part. */
static void test_window_noise_limits(void **state)
{
    struct smamid_conv conv;
    struct smamid_noise_seen seen = {0, 0};
    uint32_t w, used;
    int i;

    (void)state;
    smamid_conv_init(&conv, 1024);
    /* all 400 samples on one code */
    assert_int_equal(smamid_window_noise(&conv, 976562, 0, 400, &w), SMAMID_ETOOFEW);
    /* two codes, half and half: s = ½ count exactly (n/(n−1) aside) */
    assert_int_equal(smamid_window_noise(&conv, 976562 + 488, 125, 400, &w), SMAMID_ETOOFEW);
    assert_int_equal(smamid_window_noise(NULL, 0, 0, 400, &w), SMAMID_ENULL);
    /* a wide spread: Sheppard, u² = s² − 1/12 (10 counts: 9.996 counts) */
    assert_int_equal(smamid_window_noise(&conv, 976562, (uint32_t)lround(10 * 976.5625 * 256),
                                         400, &w), 0);
    assert_true(fabs(w / 256.0 / 976.5625 - sqrt(100 - 1.0 / 12)) < 1e-3);
    /* a unit turned now and then (a window in five shows 15 times the noise):
     * the median stays with the quiet ones */
    for (i = 0; i < 200; i++)
        smamid_noise_seen_add(&seen, i % 5 == 1 ? 15 * 256000 : 256000 + (i % 3) * 2560);
    smamid_noise_choose(&seen, 256000, &used, &w);
    assert_true(w >= 256000 && w <= 256000 * 1.03);
    /* and a knock at the very start (the unit being fixed) is forgotten by
     * the 8 windows that first tell a noise */
    memset(&seen, 0, sizeof(seen));
    smamid_noise_seen_add(&seen, 256000000); /* 1 g */
    for (i = 0; i < 7; i++)
        smamid_noise_seen_add(&seen, 256000 + i * 2560);
    assert_int_equal(smamid_noise_choose(&seen, 256000, &used, &w), SMAMID_NOISE_AGREES);
    assert_int_equal(w, 256000);
    assert_int_equal(used, 256000);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_two_codes_against_long_double),
        cmocka_unit_test(test_one_code_is_a_plateau),
        cmocka_unit_test(test_unknown_noise_keeps_the_mean),
        cmocka_unit_test(test_sigma95_factor),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_covers_the_truth),
        cmocka_unit_test(test_covers_the_truth_at_every_phase),
        cmocka_unit_test(test_drift_inside_a_window),
        cmocka_unit_test(test_under_declared_noise_is_seen),
        cmocka_unit_test(test_declared_noise_agrees),
        cmocka_unit_test(test_window_noise_limits),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
