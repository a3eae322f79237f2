/* SPDX-License-Identifier: MIT */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "smamid/error.h"
#include "smamid/static.h"
#include "xsens.h"

static uint32_t lcg(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return *s;
}

/* Approximately Gaussian noise of σ µg: the sum of 12 uniforms. */
static int32_t noise(uint32_t *s, double sigma)
{
    double v = 0;
    int i;

    for (i = 0; i < 12; i++)
        v += lcg(s) / 4294967296.0;
    return (int32_t)lround((v - 6.0) * sigma);
}

#define PLATEAU 600
#define MOVE 120
#define LEVELS 4

/* Four plateaus joined by 120-sample ramps with a wobble, σ = 100 µg. */
static size_t make_series(int32_t (*x)[3], int32_t levels[LEVELS][3])
{
    uint32_t s = 99;
    size_t n = 0;
    int p, i, a;

    for (p = 0; p < LEVELS; p++) {
        levels[p][0] = 15000 * p;
        levels[p][1] = -7000 * p;
        levels[p][2] = 1000000 - 300 * p * p;
        for (i = 0; i < PLATEAU; i++, n++)
            for (a = 0; a < 3; a++)
                x[n][a] = levels[p][a] + noise(&s, 100);
        if (p == LEVELS - 1)
            break;
        for (i = 0; i < MOVE; i++, n++)
            for (a = 0; a < 3; a++)
                x[n][a] = levels[p][a] + (int32_t)((15000.0 * i) / MOVE) +
                          (int32_t)(20000 * sin(i * 0.3)) + noise(&s, 100);
    }
    return n;
}

static void test_static_synthetic_plateaus(void **state)
{
    static int32_t x[LEVELS * (PLATEAU + MOVE)][3];
    static int32_t ring[51][3];
    int32_t levels[LEVELS][3];
    struct smamid_static_interval iv[8];
    struct smamid_static_cfg cfg = {51, 0, 300, 10};
    size_t n = make_series(x, levels), count, k;
    int a;

    (void)state;
    /* Threshold: 4 × the variance norm of pure 100 µg noise, √3 · 10^4 µg². */
    cfg.threshold_q16 = (uint64_t)(4 * sqrt(3.0) * 1e4 * 65536);
    assert_int_equal(smamid_static_find((const int32_t(*)[3])x, n, &cfg, ring, 51, iv, 8, &count),
                     0);
    assert_int_equal(count, LEVELS);
    for (k = 0; k < count; k++) {
        size_t p0 = k * (PLATEAU + MOVE);

        /* Inside the plateau, within the half window + trim of its edges. */
        assert_true(iv[k].start >= p0 && iv[k].start <= p0 + 25 + 10 + 5);
        assert_true(iv[k].end <= p0 + PLATEAU && iv[k].end + 25 + 10 + 5 >= p0 + PLATEAU);
        for (a = 0; a < 3; a++) {
            /* the mean within 5 standard errors of the plateau's level */
            double se = iv[k].axis[a].sem_ug_q8 / 256.0;

            assert_true(fabs((double)iv[k].axis[a].mean_ug - levels[k][a]) < 5 * se + 1);
            assert_true(fabs(iv[k].axis[a].std_ug_q8 / 256.0 - 100) < 15);
            assert_int_equal(iv[k].axis[a].count, iv[k].end - iv[k].start);
        }
    }
}

static void test_static_streaming_equals_batch_and_reports_late(void **state)
{
    static int32_t x[LEVELS * (PLATEAU + MOVE)][3];
    static int32_t ring[51][3], ring2[64][3];
    int32_t levels[LEVELS][3];
    struct smamid_static_interval batch[8], iv;
    struct smamid_static_cfg cfg = {51, 0, 300, 10};
    struct smamid_static det;
    size_t n = make_series(x, levels), count, k, got = 0;

    (void)state;
    cfg.threshold_q16 = (uint64_t)(4 * sqrt(3.0) * 1e4 * 65536);
    smamid_static_find((const int32_t(*)[3])x, n, &cfg, ring, 51, batch, 8, &count);
    /* a longer ring than needed changes nothing */
    assert_int_equal(smamid_static_init(&det, &cfg, ring2, 64), 0);
    for (k = 0; k < n; k++) {
        int rc = smamid_static_push(&det, x[k], &iv);

        assert_true(rc == 0 || rc == 1);
        if (rc == 1) {
            assert_memory_equal(&iv, &batch[got], sizeof(iv));
            /* decided window/2 samples after the first moving sample */
            assert_int_equal(k, iv.end + cfg.trim + cfg.window / 2);
            got++;
        }
    }
    if (smamid_static_flush(&det, &iv) == 1)
        assert_memory_equal(&iv, &batch[got++], sizeof(iv));
    assert_int_equal(got, count);
}

static void test_static_errors(void **state)
{
    static int32_t ring[11][3];
    struct smamid_static det;
    struct smamid_static_cfg ok = {11, 1000, 5, 2}, bad;
    struct smamid_static_interval iv[1];
    struct smamid_stats ref[3];
    int32_t x[3] = {0, 0, 0};
    uint64_t thr = 77;
    size_t count = 55;
    int i;

    (void)state;
    bad = ok;
    bad.window = 10;
    assert_int_equal(smamid_static_init(&det, &bad, ring, 11), SMAMID_EINVAL);
    bad = ok;
    bad.trim = 6;
    assert_int_equal(smamid_static_init(&det, &bad, ring, 11), SMAMID_EINVAL);
    bad = ok;
    bad.threshold_q16 = 0;
    assert_int_equal(smamid_static_init(&det, &bad, ring, 11), SMAMID_EINVAL);
    assert_int_equal(smamid_static_init(&det, &ok, ring, 10), SMAMID_ENOSPACE);
    assert_int_equal(smamid_static_init(NULL, &ok, ring, 11), SMAMID_ENULL);
    assert_int_equal(smamid_static_init(&det, &ok, ring, 11), 0);
    assert_int_equal(smamid_static_push(&det, NULL, iv), SMAMID_ENULL);
    det.n = UINT32_MAX;
    assert_int_equal(smamid_static_push(&det, x, iv), SMAMID_EOVERFLOW);

    for (i = 0; i < 3; i++)
        smamid_stats_reset(&ref[i]);
    assert_int_equal(smamid_static_threshold(ref, 1536, &thr), SMAMID_ETOOFEW);
    assert_int_equal(smamid_static_threshold(ref, 0, &thr), SMAMID_EINVAL);
    assert_int_equal(thr, 77);

    /* a series of two still intervals into room for one */
    {
        static int32_t xs[400][3];
        size_t k;

        for (k = 0; k < 400; k++)
            xs[k][0] = (k >= 180 && k < 220) ? (int32_t)(k * 100000 % 700000) : 0;
        assert_int_equal(smamid_static_find((const int32_t(*)[3])xs, 400, &ok, ring, 11, iv, 1,
                                            &count),
                         SMAMID_ENOSPACE);
        assert_int_equal(count, 1);
    }
}

static void test_static_xsens_interval_counts_match_imu_tk(void **state)
{
    /* IMU-TK's published counts on this recording for k = 2..10 (README of
     * shared/data/imu_tk_xsens): window 101, threshold k × the variance norm
     * of the first 50 s, intervals of ≥ 100 samples. */
    static const size_t published[9] = {42, 40, 39, 38, 38, 38, 38, 38, 38};
    static int32_t ring[101][3];
    static struct smamid_static_interval iv[200];
    struct xsens *x = xsens_load();
    int32_t(*q8)[3];
    struct smamid_stats ref[3];
    size_t count;
    uint32_t k;

    (void)state;
    /* the shared recording is part of the test setup: missing is a failure */
    if (x == NULL)
        fail_msg("%s not found (the shared data beside the repository)", XSENS_CSV);
    q8 = xsens_q8(x, ref);
    assert_non_null(q8);
    for (k = 2; k <= 10; k++) {
        struct smamid_static_cfg cfg = {101, 0, 100, 0};

        assert_int_equal(smamid_static_threshold(ref, k * 256, &cfg.threshold_q16), 0);
        assert_int_equal(smamid_static_find((const int32_t(*)[3])q8, x->n, &cfg, ring, 101, iv,
                                            200, &count),
                         0);
        print_message("k = %u: %zu intervals (IMU-TK: %zu)\n", k, count, published[k - 2]);
        assert_int_equal(count, published[k - 2]);
    }
    free(q8);
    free(x);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_static_synthetic_plateaus),
        cmocka_unit_test(test_static_streaming_equals_batch_and_reports_late),
        cmocka_unit_test(test_static_errors),
        cmocka_unit_test(test_static_xsens_interval_counts_match_imu_tk),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
