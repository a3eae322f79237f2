/* SPDX-License-Identifier: MIT */
/* The two kernels under libsmamid/angle.c's atan2, asin and acos, against
 * long double: the quotient n/d in Q31 (div_q31) and the normalized square
 * root (sqrt_norm), at the bounds their comments give. They are static, so
 * this test compiles angle.c itself (as test_alarm_limits compiles the
 * library's sources). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "angle.c"

/* xorshift64: the inputs, spread over every bit length of n */
static uint64_t next(uint64_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return *s;
}

static long double quotient_err(uint32_t n, uint32_t d)
{
    return fabsl((long double)div_q31(n, d) - (long double)n * 2147483648.0L / d);
}

static void test_quotient_within_4_units(void **state)
{
    static const uint32_t edge_d[] = {UINT32_C(0x80000001), UINT32_C(0x80008000),
                                      UINT32_C(0xC0000000), UINT32_MAX};
    long double worst = 0;
    uint64_t s = 88172645463325252u;
    int i, k;

    (void)state;
    for (k = 0; k < 4; k++) {
        uint32_t d = edge_d[k];
        uint32_t n[] = {0, 1, d / 3, d / 2, d - 1};
        size_t j;

        for (j = 0; j < sizeof(n) / sizeof(n[0]); j++)
            if (quotient_err(n[j], d) > worst)
                worst = quotient_err(n[j], d);
    }
    for (i = 0; i < 5000000; i++) {
        uint64_t v = next(&s);
        uint32_t d = (uint32_t)(v >> 32) | UINT32_C(0x80000001);
        uint32_t n = ((uint32_t)v % d) >> (i % 32);

        if (quotient_err(n, d) > worst)
            worst = quotient_err(n, d);
    }
    print_message("quotient max error %.3Lf units of 2^-31\n", worst);
    assert_true(worst <= 4.0L);
}

static long double root_err(uint64_t v)
{
    long double want = sqrtl((long double)v);

    return fabsl((long double)sqrt_norm(v) - want) / want;
}

static void test_root_within_2_pow_minus_29_5(void **state)
{
    static const uint64_t edge[] = {UINT64_C(1) << 62, (UINT64_C(1) << 62) + 1,
                                    UINT64_C(0x5555555555555555), UINT64_MAX - 1, UINT64_MAX};
    const long double bound = 1.3e-9L; /* 2^-29.5 */
    long double worst = 0;
    uint64_t s = 2463534242u;
    size_t k;
    int i;

    (void)state;
    for (k = 0; k < sizeof(edge) / sizeof(edge[0]); k++)
        if (root_err(edge[k]) > worst)
            worst = root_err(edge[k]);
    for (i = 0; i < 5000000; i++) {
        uint64_t v = next(&s);

        /* [2^62, 2^63) and [2^63, 2^64) alike */
        v = (i & 1) ? (v >> 2) | (UINT64_C(1) << 62) : v | (UINT64_C(1) << 63);
        if (root_err(v) > worst)
            worst = root_err(v);
    }
    print_message("root max relative error %.3Le\n", worst);
    assert_true(worst <= bound);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_quotient_within_4_units),
        cmocka_unit_test(test_root_within_2_pow_minus_29_5),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
