/* SPDX-License-Identifier: MIT */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "smamid/convert.h"
#include "smamid/error.h"
#include "smamid/stats.h"
#include "mc.h"

#ifndef SEED
#define SEED 0x5EEDu
#endif
#ifndef TRIALS
#define TRIALS 2000
#endif

static uint32_t lcg(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u; /* Numerical Recipes' LCG */
    return *s;
}

/* Reference mean and sample variance by two passes in long double. */
static void reference(const int32_t *x, size_t n, long double *mean, long double *var)
{
    long double m = 0, v = 0;
    size_t i;

    for (i = 0; i < n; i++)
        m += x[i];
    m /= (long double)n;
    for (i = 0; i < n; i++)
        v += (x[i] - m) * (x[i] - m);
    *mean = m;
    *var = n > 1 ? v / (long double)(n - 1) : 0;
}

static void check_against_reference(const int32_t *x, size_t n)
{
    struct smamid_stats st;
    struct smamid_stats_result r;
    long double mean, var;
    size_t i;

    reference(x, n, &mean, &var);
    assert_int_equal(smamid_stats_reset(&st), 0);
    for (i = 0; i < n; i++)
        assert_int_equal(smamid_stats_add(&st, x[i]), 0);
    assert_int_equal(smamid_stats_get(&st, &r), 0);
    assert_int_equal(r.count, n);
    assert_true(fabsl(r.mean_ug - mean) <= 0.5L);
    assert_true(fabsl((long double)r.var_ug2 - var) <= 1.0L + var * 1e-15L);
    assert_true(fabsl(r.std_ug_q8 / 256.0L - sqrtl(var)) <= 1.0L / 256 + sqrtl(var) * 1e-12L);
    assert_true(fabsl(r.sem_ug_q8 / 256.0L - sqrtl(var / n)) <= 1.0L / 256 + 1e-12L);
}

static void test_stats_small_worked_example(void **state)
{
    /* 1, 2, 3, 4: mean 2.5 (half: rounds away from zero to 3), var 5/3 */
    static const int32_t x[] = {1, 2, 3, 4};
    struct smamid_stats st;
    struct smamid_stats_result r;
    size_t i;

    (void)state;
    smamid_stats_reset(&st);
    for (i = 0; i < 4; i++)
        smamid_stats_add(&st, x[i]);
    assert_int_equal(smamid_stats_get(&st, &r), 0);
    assert_int_equal(r.mean_ug, 3);
    assert_int_equal(r.var_ug2, 1);
    /* floor(√(5/3 · 2^16) ) = floor(330.49) */
    assert_int_equal(r.std_ug_q8, 330);
    check_against_reference(x, 4);
}

static void test_stats_2pow24_noisy_samples_near_1g(void **state)
{
    const size_t n = (size_t)1 << 24;
    int32_t *x = test_malloc(n * sizeof(*x));
    uint32_t s = 1;
    size_t i;

    (void)state;
    for (i = 0; i < n; i++)
        x[i] = 1000000 + (int32_t)(lcg(&s) % 200001u) - 100000;
    check_against_reference(x, n);
    test_free(x);
}

static void test_stats_2pow24_samples_at_int32_extremes(void **state)
{
    const size_t n = (size_t)1 << 24;
    int32_t *x = test_malloc(n * sizeof(*x));
    struct smamid_stats st;
    struct smamid_stats_result r;
    size_t i;

    (void)state;
    for (i = 0; i < n; i++)
        x[i] = (i & 1) ? INT32_MIN : INT32_MAX;
    smamid_stats_reset(&st);
    for (i = 0; i < n; i++)
        assert_int_equal(smamid_stats_add(&st, x[i]), 0);
    assert_int_equal(smamid_stats_get(&st, &r), 0);
    /* mean −0.5: half, away from zero */
    assert_int_equal(r.mean_ug, -1);
    /* var = (2^32 − 1)² / 4 · n / (n − 1), exactly representable in long double */
    {
        long double v = (4294967295.0L * 4294967295.0L / 4) * n / (n - 1);

        assert_true(fabsl((long double)r.var_ug2 - v) <= 1.0L);
    }
    /* std ≈ 2^31 µg: saturates the Q24.8 field */
    assert_int_equal(r.std_ug_q8, UINT32_MAX);
    test_free(x);
}

static void test_stats_mean_keeps_sub_lsb_precision(void **state)
{
    /* A constant 0.3 LSb signal plus uniform dither of ±1 LSb, quantized to
     * 12-bit counts: the mean of the quantized µg recovers 0.3 LSb (293 µg)
     * to within a few µg, far below the 977 µg of one LSb. */
    struct smamid_conv conv;
    struct smamid_stats st;
    struct smamid_stats_result r;
    uint32_t s = 7;
    long double truth = 0.3L * 1e6L / 1024;
    int i;

    (void)state;
    smamid_conv_init(&conv, 1024);
    smamid_stats_reset(&st);
    for (i = 0; i < 200000; i++) {
        long double u = (lcg(&s) / 4294967296.0L) * 2 - 1; /* ±1 LSb */
        int32_t c = (int32_t)floorl(0.3L + u + 0.5L), ug;

        smamid_counts_to_ug(&conv, c, &ug);
        smamid_stats_add(&st, ug);
    }
    smamid_stats_get(&st, &r);
    /* σ of the mean: ~0.6 LSb / √200000 ≈ 1.3 µg; allow 5σ */
    assert_true(fabsl(r.mean_ug - truth) < 7);
}

static void test_stats_merge_equals_single_pass(void **state)
{
    struct smamid_stats all, a, b, empty;
    struct smamid_stats_result ra, rb;
    uint32_t s = 42;
    int i;

    (void)state;
    smamid_stats_reset(&all);
    smamid_stats_reset(&a);
    smamid_stats_reset(&b);
    smamid_stats_reset(&empty);
    for (i = 0; i < 100000; i++) {
        /* the two halves sit at different levels, so the shifts differ */
        int32_t v = (i < 30000 ? -900000 : 1000000) + (int32_t)(lcg(&s) % 2001u) - 1000;

        smamid_stats_add(&all, v);
        smamid_stats_add(i < 30000 ? &a : &b, v);
    }
    assert_int_equal(smamid_stats_merge(&a, &b), 0);
    assert_int_equal(smamid_stats_merge(&a, &empty), 0);
    smamid_stats_get(&all, &ra);
    smamid_stats_get(&a, &rb);
    assert_int_equal(ra.count, rb.count);
    assert_int_equal(ra.mean_ug, rb.mean_ug);
    assert_true(ra.var_ug2 == rb.var_ug2);
    assert_int_equal(ra.std_ug_q8, rb.std_ug_q8);
    assert_int_equal(ra.sem_ug_q8, rb.sem_ug_q8);

    /* merging into an empty accumulator copies */
    assert_int_equal(smamid_stats_merge(&empty, &all), 0);
    smamid_stats_get(&empty, &rb);
    assert_int_equal(ra.mean_ug, rb.mean_ug);
}

/* A window known by its report (count, mean, std) stands for its samples:
 * the report read back is the report (std to its Q8 unit), and windows so
 * pooled give the pooled mean and spread of all their samples, against a
 * two-pass long-double reference of the samples themselves: the mean within
 * half a µg (each report rounds its mean) and the result's own half. The
 * spread within what the reports' rounding can move it, bounded from the
 * samples: a mean off by δ ≤ ½ µg moves n(m − M)² by at most
 * n(2|m − M|δ + δ²), an s cut to its 1/256 µg below moves (n − 1)s² by at
 * most (n − 1)(2s/256 + 1/256²); a pooled sum of squares off by ΔSS moves s
 * by ΔSS / (N − 1) / 2s, and the result is cut to 1/256 µg. Windows of 40
 * near 1 g and -1 g: the means' term dominates (about 0.5 µg). */
static void test_stats_of_window_pools_the_samples(void **state)
{
    static int32_t x[40 * 500];
    struct smamid_stats pool, one, w;
    struct smamid_stats_result r, back;
    long double mean, var, wmean[500], wsd[500], dss = 0, bound;
    uint32_t s = 7;
    int k, i;

    (void)state;
    smamid_stats_reset(&pool);
    for (k = 0; k < 500; k++) {
        int32_t level = (k % 3 ? 1000000 : -1000000) + (int32_t)(lcg(&s) % 4001u) - 2000;

        smamid_stats_reset(&w);
        for (i = 0; i < 40; i++) {
            x[k * 40 + i] = level + (int32_t)(lcg(&s) % 301u) - 150;
            smamid_stats_add(&w, x[k * 40 + i]);
        }
        assert_int_equal(smamid_stats_get(&w, &r), 0);
        reference(x + k * 40, 40, &wmean[k], &wsd[k]);
        wsd[k] = sqrtl(wsd[k]);
        assert_int_equal(smamid_stats_of_window(r.count, r.mean_ug, r.std_ug_q8, &one), 0);
        assert_int_equal(smamid_stats_get(&one, &back), 0);
        assert_int_equal(back.count, r.count);
        assert_int_equal(back.mean_ug, r.mean_ug);
        assert_true(back.std_ug_q8 + 1 >= r.std_ug_q8 && back.std_ug_q8 <= r.std_ug_q8 + 1);
        assert_int_equal(smamid_stats_merge(&pool, &one), 0);
    }
    reference(x, 40 * 500, &mean, &var);
    assert_int_equal(smamid_stats_get(&pool, &r), 0);
    assert_int_equal(r.count, 40 * 500);
    assert_true(fabsl(r.mean_ug - mean) <= 0.5L + 0.5L); /* the reports' and the result's */
    for (k = 0; k < 500; k++)
        dss += 40 * (2 * fabsl(wmean[k] - mean) * 0.5L + 0.25L) +
               39 * (2 * wsd[k] / 256 + 1.0L / 65536);
    bound = dss / (40 * 500 - 1) / (2 * sqrtl(var)) + 1.0L / 256;
    assert_true(bound < 1); /* the layout keeps it small against the spread of 1 g */
    assert_true(fabsl(r.std_ug_q8 / 256.0L - sqrtl(var)) <= bound);
    /* a window of one sample has no spread; none, or too many, is refused */
    assert_int_equal(smamid_stats_of_window(1, -5, 0, &one), 0);
    assert_int_equal(smamid_stats_get(&one, &back), 0);
    assert_int_equal(back.mean_ug, -5);
    assert_int_equal(back.std_ug_q8, 0);
    assert_int_equal(smamid_stats_of_window(0, 0, 0, &one), SMAMID_EINVAL);
    assert_int_equal(smamid_stats_of_window(SMAMID_STATS_MAX_COUNT + 1u, 0, 0, &one),
                     SMAMID_EINVAL);
    assert_int_equal(smamid_stats_of_window(1, 0, 0, NULL), SMAMID_ENULL);
    /* the largest window and spread the registers can say: no overflow */
    assert_int_equal(smamid_stats_of_window(65535, 0, UINT32_MAX, &one), 0);
    assert_int_equal(smamid_stats_get(&one, &back), 0);
    assert_int_equal(back.std_ug_q8, UINT32_MAX);
}

/* The quantization-aware σ of a mean, by its limits: no step is s/√n; a
 * constant window is q/√12 whatever n; noise far above a count is s/√n. */
static void test_sem_quantized_limits(void **state)
{
    uint32_t sg;

    (void)state;
    assert_int_equal(smamid_sem_quantized(256000, 100, 0, &sg), 0);
    assert_int_equal(sg, 25600); /* 1000 µg / √100 */
    assert_int_equal(smamid_sem_quantized(0, 1000, 250000, &sg), 0);
    /* 976.5625 µg / √12 = 281.909 µg */
    assert_true(fabs(sg / 256.0 - 976.5625 / sqrt(12.0)) < 0.01);
    assert_int_equal(smamid_sem_quantized(0, 1, 250000, &sg), 0);
    assert_true(fabs(sg / 256.0 - 976.5625 / sqrt(12.0)) < 0.01);
    /* 5 counts of noise: the rounding is in s and averages out */
    assert_int_equal(smamid_sem_quantized(5 * 250000, 400, 250000, &sg), 0);
    assert_true(fabs(sg / 256.0 - 5 * 976.5625 / 20) < 0.01);
    assert_int_equal(smamid_sem_quantized(UINT32_MAX, 1, 250000, &sg), 0);
    assert_true(sg >= UINT32_MAX - 256u);
    assert_int_equal(smamid_sem_quantized(100, 0, 250000, &sg), SMAMID_ETOOFEW);
    assert_int_equal(smamid_sem_quantized(100, 10, 250000, NULL), SMAMID_ENULL);
}

/* Monte Carlo: means of 40 and 400 samples of a 12-bit part (1024 LSb/g), the
 * truth anywhere between two codes, with 0.05 to 10 counts of noise. From
 * 0.7 count of noise up the error is Gaussian and 95 ± 2 % of means fall
 * within 2σ; below, the error is bounded by half a count and σ is its RMS:
 * at least 93 %, and up to all of them (97 % at half a count, where the
 * estimate's margin still shows; 20 000 trials of another seed agree). The old rule, s/√n, covered 1 to 10 %
 * at 0.05 to 0.1 count (issue 10: error/σ from 8 to 6000). */
static void test_sem_quantized_covers_the_truth(void **state)
{
    static const double noise[] = {0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.7, 1, 2, 5, 10};
    static const uint32_t sizes[] = {40, 400};
    struct mc_rng rng = {SEED};
    struct smamid_conv conv;
    size_t a, b;

    (void)state;
    smamid_conv_init(&conv, 1024);
    for (b = 0; b < 2; b++)
        for (a = 0; a < sizeof(noise) / sizeof(noise[0]); a++) {
            const int trials = TRIALS;
            int t, inside = 0, inside_old = 0;
            double cov;

            for (t = 0; t < trials; t++) {
                double truth = 1e6 * (0.2 + 0.1 * mc_uniform(&rng)); /* anywhere in 100 codes */
                struct smamid_stats st;
                struct smamid_stats_result r;
                uint32_t sg;

                mc_window(&rng, &conv, truth, noise[a], sizes[b], &st);
                smamid_stats_get(&st, &r);
                assert_int_equal(smamid_sem_quantized(r.std_ug_q8, r.count, mc_step_q8(&conv),
                                                      &sg), 0);
                inside += fabs(r.mean_ug - truth) <= 2 * sg / 256.0;
                inside_old += fabs(r.mean_ug - truth) <= 2 * r.sem_ug_q8 / 256.0;
            }
            cov = (double)inside / trials;
            print_message("noise %5.2f counts, n %3u: %5.1f %% within 2 sigma (s/sqrt(n): "
                          "%5.1f %%)\n", noise[a], sizes[b], 100 * cov,
                          100.0 * inside_old / trials);
            if (noise[a] >= 0.7)
                assert_true(cov >= 0.93 && cov <= 0.97);
            else
                assert_true(cov >= 0.93);
        }
}

/* The halves' difference, against exact rationals: samples 10, 20 | 40, 50,
 * 60 µg → 50 − 15 = 35; with the first half at the int32 extremes, the sums
 * rebased on the first sample do not overflow; a first part as large as the
 * whole, or empty, is refused. */
static void test_stats_half_diff(void **state)
{
    static const int32_t x[] = {10, 20, 40, 50, 60};
    struct smamid_stats all, first;
    int32_t d = 7;
    int i;

    (void)state;
    smamid_stats_reset(&all);
    smamid_stats_reset(&first);
    assert_int_equal(smamid_stats_half_diff(&first, &all, &d), SMAMID_ETOOFEW);
    for (i = 0; i < 5; i++) {
        if (i < 2)
            smamid_stats_add(&first, x[i]);
        smamid_stats_add(&all, x[i]);
    }
    assert_int_equal(smamid_stats_half_diff(&first, &all, &d), 0);
    assert_int_equal(d, 35);
    assert_int_equal(smamid_stats_half_diff(&all, &all, &d), SMAMID_ETOOFEW);
    assert_int_equal(smamid_stats_half_diff(NULL, &all, &d), SMAMID_ENULL);
    /* −2^31 twice, then 2^31 − 1 twice: (2^31 − 1) − (−2^31) saturates */
    smamid_stats_reset(&all);
    smamid_stats_reset(&first);
    for (i = 0; i < 4; i++) {
        int32_t v = i < 2 ? INT32_MIN : INT32_MAX;

        if (i < 2)
            smamid_stats_add(&first, v);
        smamid_stats_add(&all, v);
    }
    assert_int_equal(smamid_stats_half_diff(&first, &all, &d), 0);
    assert_int_equal(d, INT32_MAX);
    /* 1 µg a sample over 400: halves 200 apart, exactly */
    smamid_stats_reset(&all);
    smamid_stats_reset(&first);
    for (i = 0; i < 400; i++) {
        if (i < 200)
            smamid_stats_add(&first, 1000000 + i);
        smamid_stats_add(&all, 1000000 + i);
    }
    assert_int_equal(smamid_stats_half_diff(&first, &all, &d), 0);
    assert_int_equal(d, 200);
}

static void test_stats_errors(void **state)
{
    struct smamid_stats st, full;
    struct smamid_stats_result r = {.count = 77};

    (void)state;
    smamid_stats_reset(&st);
    assert_int_equal(smamid_stats_get(&st, &r), SMAMID_ETOOFEW);
    assert_int_equal(r.count, 77);
    assert_int_equal(smamid_stats_reset(NULL), SMAMID_ENULL);
    assert_int_equal(smamid_stats_add(NULL, 1), SMAMID_ENULL);
    assert_int_equal(smamid_stats_get(NULL, &r), SMAMID_ENULL);
    assert_int_equal(smamid_stats_get(&st, NULL), SMAMID_ENULL);
    assert_int_equal(smamid_stats_merge(NULL, &st), SMAMID_ENULL);

    smamid_stats_reset(&full);
    smamid_stats_add(&full, 5);
    full.count = SMAMID_STATS_MAX_COUNT;
    assert_int_equal(smamid_stats_add(&full, 5), SMAMID_EOVERFLOW);
    assert_int_equal(full.count, SMAMID_STATS_MAX_COUNT);
    smamid_stats_add(&st, 1);
    assert_int_equal(smamid_stats_merge(&full, &st), SMAMID_EOVERFLOW);
    assert_int_equal(full.count, SMAMID_STATS_MAX_COUNT);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_stats_small_worked_example),
        cmocka_unit_test(test_stats_2pow24_noisy_samples_near_1g),
        cmocka_unit_test(test_stats_2pow24_samples_at_int32_extremes),
        cmocka_unit_test(test_stats_mean_keeps_sub_lsb_precision),
        cmocka_unit_test(test_stats_merge_equals_single_pass),
        cmocka_unit_test(test_stats_of_window_pools_the_samples),
        cmocka_unit_test(test_sem_quantized_limits),
        cmocka_unit_test(test_sem_quantized_covers_the_truth),
        cmocka_unit_test(test_stats_half_diff),
        cmocka_unit_test(test_stats_errors),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
