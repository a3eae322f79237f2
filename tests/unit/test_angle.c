/* SPDX-License-Identifier: MIT */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "smamid/angle.h"
#include "smamid/error.h"

/* µgon per radian, from long double π */
#define UGON_PER_RAD (2e8L / 3.141592653589793238462643383279502884L)
/* the rounding to a µgon and under 0.1 µgon of arithmetic (libsmamid/angle.c) */
#define MAX_ERR_UGON 1.0L

static void test_atan2_every_pair_of_12bit_counts(void **state)
{
    long double worst = 0;
    int32_t y, x;

    (void)state;
    for (x = -2048; x <= 2047; x++) {
        int32_t prev = INT32_MIN;

        for (y = -2048; y <= 2047; y++) {
            int32_t a;
            long double e;

            if (x == 0 && y == 0)
                continue;
            assert_int_equal(smamid_atan2_ugon(y, x, &a), SMAMID_OK);
            e = fabsl(a - atan2l(y, x) * UGON_PER_RAD);
            /* atan2(±0, x<0) is ±200 gon in libm; ours is +200 gon: same angle */
            if (y == 0 && x < 0)
                e = fabsl(a - 2e8L);
            if (e > worst)
                worst = e;
            /* for x > 0 the angle grows with y, strictly (adjacent inputs differ
             * by more than 15 µgon) */
            if (x > 0) {
                if (!(a > prev))
                    fail_msg("not monotonic at y=%d x=%d", y, x);
                prev = a;
            }
        }
    }
    print_message("atan2 max error %.3Lf ugon\n", worst);
    assert_true(worst <= MAX_ERR_UGON);
}

static void test_asin_acos_every_ug_in_1g(void **state)
{
    long double worst = 0;
    int32_t n, pa = INT32_MIN, pc = INT32_MAX;

    (void)state;
    for (n = -1000000; n <= 1000000; n++) {
        int32_t a, c;
        long double r = (long double)n / 1000000;

        assert_int_equal(smamid_asin_ugon(n, 1000000, &a), SMAMID_OK);
        assert_int_equal(smamid_acos_ugon(n, 1000000, &c), SMAMID_OK);
        if (fabsl(a - asinl(r) * UGON_PER_RAD) > worst)
            worst = fabsl(a - asinl(r) * UGON_PER_RAD);
        if (fabsl(c - acosl(r) * UGON_PER_RAD) > worst)
            worst = fabsl(c - acosl(r) * UGON_PER_RAD);
        if (!(a > pa) || !(c < pc))
            fail_msg("not monotonic at %d", n);
        pa = a;
        pc = c;
    }
    print_message("asin/acos max error %.3Lf ugon\n", worst);
    assert_true(worst <= MAX_ERR_UGON);
}

static void test_asin_large_denominators(void **state)
{
    /* Ratios of full-range int32 values: the scaling inside must keep precision. */
    static const int32_t den[] = {INT32_MAX, 1 << 30, 999999937, 3};
    uint32_t s = 3;
    size_t d;
    int i;

    (void)state;
    for (d = 0; d < sizeof(den) / sizeof(den[0]); d++) {
        for (i = 0; i < 20000; i++) {
            int32_t a, c, n;
            long double r;

            s = s * 1664525u + 1013904223u;
            n = (int32_t)((long double)s / 4294967296.0L * 2 * den[d] - den[d]);
            if (n > den[d])
                n = den[d];
            r = (long double)n / den[d];
            assert_int_equal(smamid_asin_ugon(n, den[d], &a), 0);
            assert_int_equal(smamid_acos_ugon(n, den[d], &c), 0);
            assert_true(fabsl(a - asinl(r) * UGON_PER_RAD) <= MAX_ERR_UGON);
            assert_true(fabsl(c - acosl(r) * UGON_PER_RAD) <= MAX_ERR_UGON);
        }
    }
}

static void test_atan2_full_range_int32(void **state)
{
    uint32_t s = 11;
    int i;

    (void)state;
    for (i = 0; i < 200000; i++) {
        int32_t y, x, a;

        s = s * 1664525u + 1013904223u;
        y = (int32_t)((int64_t)s - 2147483648LL);
        s = s * 1664525u + 1013904223u;
        /* magnitudes spread over every bit length */
        x = (int32_t)(((int64_t)s - 2147483648LL) / ((int64_t)1 << (i % 31)));
        if (x == 0 && y == 0)
            continue;
        assert_int_equal(smamid_atan2_ugon(y, x, &a), 0);
        /* always in the documented (−200, 200] gon */
        assert_true(a > -200000000 && a <= 200000000);
        if (y == 0 && x < 0)
            assert_int_equal(a, 200000000);
        else /* the same angle: a turn apart only just below −200 gon */
            assert_true(fabsl(remainderl(a - atan2l(y, x) * UGON_PER_RAD, 4e8L)) <=
                        MAX_ERR_UGON);
    }
}

static void test_exact_values(void **state)
{
    int32_t a;

    (void)state;
    assert_int_equal(smamid_atan2_ugon(0, 5, &a), 0);
    assert_int_equal(a, 0);
    assert_int_equal(smamid_atan2_ugon(0, -5, &a), 0);
    assert_int_equal(a, 200000000);
    assert_int_equal(smamid_atan2_ugon(7, 0, &a), 0);
    assert_int_equal(a, 100000000);
    assert_int_equal(smamid_atan2_ugon(-7, 0, &a), 0);
    assert_int_equal(a, -100000000);
    assert_int_equal(smamid_atan2_ugon(INT32_MIN, INT32_MIN, &a), 0);
    assert_int_equal(a, -150000000);
    assert_int_equal(smamid_atan2_ugon(1000, 1000, &a), 0);
    assert_int_equal(a, 50000000);
    /* just below the negative x axis: −199.9999997 gon rounds to the half
     * turn, which is +200 gon in (−200, 200], never −200 */
    assert_int_equal(smamid_atan2_ugon(-1, -INT32_MAX, &a), 0);
    assert_int_equal(a, 200000000);
    assert_int_equal(smamid_atan2_ugon(-1, INT32_MIN, &a), 0);
    assert_int_equal(a, 200000000);
    assert_int_equal(smamid_atan2_ugon(-100, -INT32_MAX, &a), 0);
    assert_int_equal(a, -199999997); /* −200 gon + 100/(2^31 − 1) rad: not the half turn */
    assert_int_equal(smamid_asin_ugon(0, 1000000, &a), 0);
    assert_int_equal(a, 0);
    assert_int_equal(smamid_asin_ugon(1000000, 1000000, &a), 0);
    assert_int_equal(a, 100000000);
    assert_int_equal(smamid_asin_ugon(-1000000, 1000000, &a), 0);
    assert_int_equal(a, -100000000);
    assert_int_equal(smamid_acos_ugon(1000000, 1000000, &a), 0);
    assert_int_equal(a, 0);
    assert_int_equal(smamid_acos_ugon(0, 1000000, &a), 0);
    assert_int_equal(a, 100000000);
    assert_int_equal(smamid_acos_ugon(-1000000, 1000000, &a), 0);
    assert_int_equal(a, 200000000);
    /* asin(1/2) = 33.3333... gon */
    assert_int_equal(smamid_asin_ugon(500000, 1000000, &a), 0);
    assert_int_equal(a, 33333333);
    {
        /* a power of two as the denominator makes the root's input a power of
         * four, the end of the root's seed table: still exact */
        int k;

        for (k = 1; k <= 30; k++) {
            int32_t d = INT32_C(1) << k;

            assert_int_equal(smamid_asin_ugon(0, d, &a), 0);
            assert_int_equal(a, 0);
            assert_int_equal(smamid_acos_ugon(0, d, &a), 0);
            assert_int_equal(a, 100000000);
            assert_int_equal(smamid_asin_ugon(d / 2, d, &a), 0);
            assert_int_equal(a, 33333333);
            assert_int_equal(smamid_acos_ugon(-d, d, &a), 0);
            assert_int_equal(a, 200000000);
        }
    }
}

static void test_paper_first_step(void **state)
{
    /* Paper section 3.2: the averaged x acceleration at 299 gon less the one at
     * 300 gon gave 0.895°, "approximately 0.994 gon": sin(0.895°) = 0.0156203 g. */
    int32_t a;

    (void)state;
    assert_int_equal(smamid_asin_ugon(15620, 1000000, &a), 0);
    assert_true(994000 <= a && a <= 995000);
    assert_true(894500 <= smamid_ugon_to_udeg(a) && smamid_ugon_to_udeg(a) <= 895500);
}

static void test_conversions(void **state)
{
    (void)state;
    assert_int_equal(smamid_ugon_to_udeg(100000000), 90000000);
    assert_int_equal(smamid_ugon_to_udeg(-400000000), -360000000);
    assert_int_equal(smamid_ugon_to_udeg(5), 5);   /* 4.5 → 5, away from zero */
    assert_int_equal(smamid_ugon_to_udeg(-5), -5);
    assert_int_equal(smamid_udeg_to_ugon(90000000), 100000000);
    assert_int_equal(smamid_udeg_to_ugon(INT32_MAX), INT32_MAX);
    assert_int_equal(smamid_udeg_to_ugon(INT32_MIN), INT32_MIN);
    assert_int_equal(smamid_ugon_wrap(300000000), -100000000);
    assert_int_equal(smamid_ugon_wrap(-200000000), 200000000);
    assert_int_equal(smamid_ugon_wrap(200000000), 200000000);
    assert_int_equal(smamid_ugon_wrap(INT64_C(1) << 40), smamid_ugon_wrap((INT64_C(1) << 40) % 400000000));
}

static void test_errors_leave_outputs_untouched(void **state)
{
    int32_t a = 42;

    (void)state;
    assert_int_equal(smamid_atan2_ugon(0, 0, &a), SMAMID_EDOMAIN);
    assert_int_equal(smamid_asin_ugon(1000001, 1000000, &a), SMAMID_EDOMAIN);
    assert_int_equal(smamid_asin_ugon(1, 0, &a), SMAMID_EDOMAIN);
    assert_int_equal(smamid_acos_ugon(-3, 2, &a), SMAMID_EDOMAIN);
    assert_int_equal(smamid_acos_ugon(0, -1, &a), SMAMID_EDOMAIN);
    assert_int_equal(a, 42);
    assert_int_equal(smamid_atan2_ugon(1, 1, NULL), SMAMID_ENULL);
    assert_int_equal(smamid_asin_ugon(1, 1, NULL), SMAMID_ENULL);
    assert_int_equal(smamid_acos_ugon(1, 1, NULL), SMAMID_ENULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_atan2_every_pair_of_12bit_counts),
        cmocka_unit_test(test_asin_acos_every_ug_in_1g),
        cmocka_unit_test(test_asin_large_denominators),
        cmocka_unit_test(test_atan2_full_range_int32),
        cmocka_unit_test(test_exact_values),
        cmocka_unit_test(test_paper_first_step),
        cmocka_unit_test(test_conversions),
        cmocka_unit_test(test_errors_leave_outputs_untouched),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
