/* SPDX-License-Identifier: MIT */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "smamid/convert.h"
#include "smamid/error.h"

/* The exact value is counts · 10^6 / sens; the result is correctly rounded
 * when |ug · sens − counts · 10^6| ≤ sens / 2, checked in exact integers. */
static void check_rounding(uint32_t sens, int32_t lo, int32_t hi)
{
    struct smamid_conv conv;
    int32_t c, ug;

    assert_int_equal(smamid_conv_init(&conv, sens), SMAMID_OK);
    for (c = lo; c <= hi; c++) {
        int64_t err2;

        assert_int_equal(smamid_counts_to_ug(&conv, c, &ug), SMAMID_OK);
        err2 = 2 * ((int64_t)ug * sens - (int64_t)c * 1000000);
        if (err2 < 0)
            err2 = -err2;
        if (err2 > (int64_t)sens)
            fail_msg("sens %u counts %d: %d ug is more than 1/2 ug off", sens, c, ug);
    }
}

static void test_counts_to_ug_every_12bit_count_every_2g_sensitivity(void **state)
{
    uint32_t sens;

    (void)state;
    /* datasheet range of the paper's part at ±2 g */
    for (sens = 974; sens <= 1074; sens++)
        check_rounding(sens, -2048, 2047);
}

static void test_counts_to_ug_every_12bit_count_6g_range(void **state)
{
    uint32_t sens;

    (void)state;
    /* ±6 g: 4096 counts over 12 g is about 341 LSb/g, ±10 % */
    for (sens = 307; sens <= 375; sens++)
        check_rounding(sens, -2048, 2047);
}

static void test_counts_to_ug_16bit_extremes(void **state)
{
    static const uint32_t sens[] = {SMAMID_SENS_MIN_LSB_PER_G, 1024, 4069, 16384,
                                    SMAMID_SENS_MAX_LSB_PER_G};
    size_t i;

    (void)state;
    for (i = 0; i < sizeof(sens) / sizeof(sens[0]); i++)
        check_rounding(sens[i], -SMAMID_COUNTS_MAX, SMAMID_COUNTS_MAX);
}

static void test_counts_to_ug_exact_values(void **state)
{
    struct smamid_conv conv;
    int32_t ug;

    (void)state;
    assert_int_equal(smamid_conv_init(&conv, 1024), SMAMID_OK);
    /* 1 count = 976.5625 µg; 8 counts = 7812.5 µg exactly, a half: away from zero */
    assert_int_equal(smamid_counts_to_ug(&conv, 1, &ug), 0);
    assert_int_equal(ug, 977);
    assert_int_equal(smamid_counts_to_ug(&conv, 8, &ug), 0);
    assert_int_equal(ug, 7813);
    assert_int_equal(smamid_counts_to_ug(&conv, -8, &ug), 0);
    assert_int_equal(ug, -7813);
    assert_int_equal(smamid_counts_to_ug(&conv, 1024, &ug), 0);
    assert_int_equal(ug, 1000000);
    assert_int_equal(smamid_counts_to_ug(&conv, -2048, &ug), 0);
    assert_int_equal(ug, -2000000);
}

static void test_counts3_to_ug_per_axis(void **state)
{
    struct smamid_conv conv[3];
    const int32_t counts[3] = {974, -1074, 1024};
    int32_t ug[3] = {7, 7, 7};
    const int32_t bad[3] = {0, 40000, 0};

    (void)state;
    assert_int_equal(smamid_conv_init(&conv[0], 974), 0);
    assert_int_equal(smamid_conv_init(&conv[1], 1074), 0);
    assert_int_equal(smamid_conv_init(&conv[2], 1024), 0);
    assert_int_equal(smamid_counts3_to_ug(conv, counts, ug), 0);
    assert_int_equal(ug[0], 1000000);
    assert_int_equal(ug[1], -1000000);
    assert_int_equal(ug[2], 1000000);
    ug[0] = ug[1] = ug[2] = 7;
    assert_int_equal(smamid_counts3_to_ug(conv, bad, ug), SMAMID_EINVAL);
    assert_int_equal(ug[0], 7);
    assert_int_equal(ug[2], 7);
}

struct decode_case {
    uint16_t reg;
    enum smamid_raw_format fmt;
    int32_t counts;
    bool sat;
};

static void test_raw_decode_table(void **state)
{
    static const struct decode_case cases[] = {
        {0x0000, SMAMID_RAW_S12_RIGHT, 0, false},
        {0x0001, SMAMID_RAW_S12_RIGHT, 1, false},
        {0x0FFF, SMAMID_RAW_S12_RIGHT, -1, false},
        {0x07FF, SMAMID_RAW_S12_RIGHT, 2047, true},
        {0x0800, SMAMID_RAW_S12_RIGHT, -2048, true},
        {0xF001, SMAMID_RAW_S12_RIGHT, 1, false}, /* sign-extended copies ignored */
        {0x0010, SMAMID_RAW_S12_LEFT, 1, false},
        {0x001F, SMAMID_RAW_S12_LEFT, 1, false},  /* low nibble ignored */
        {0xFFF0, SMAMID_RAW_S12_LEFT, -1, false},
        {0x7FF0, SMAMID_RAW_S12_LEFT, 2047, true},
        {0x8000, SMAMID_RAW_S12_LEFT, -2048, true},
        {0x8000, SMAMID_RAW_S16, -32768, true},
        {0x7FFF, SMAMID_RAW_S16, 32767, true},
        {0xFFFF, SMAMID_RAW_S16, -1, false},
        {0x8000, SMAMID_RAW_U16_OFFSET, 0, false},
        {0x0000, SMAMID_RAW_U16_OFFSET, -32768, true},
        {0xFFFF, SMAMID_RAW_U16_OFFSET, 32767, true},
        {0x8164, SMAMID_RAW_U16_OFFSET, 356, false},
    };
    size_t i;

    (void)state;
    for (i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        int32_t c = 12345;
        bool sat = !cases[i].sat;

        assert_int_equal(smamid_raw_decode(cases[i].reg, cases[i].fmt, &c, &sat), 0);
        assert_int_equal(c, cases[i].counts);
        assert_int_equal(sat, cases[i].sat);
    }
}

static void test_raw_decode_every_12bit_value_round_trips(void **state)
{
    int32_t v;

    (void)state;
    for (v = -2048; v <= 2047; v++) {
        uint16_t right = (uint16_t)(v & 0x0FFF);
        uint16_t left = (uint16_t)((v & 0x0FFF) << 4);
        int32_t a, b;

        assert_int_equal(smamid_raw_decode(right, SMAMID_RAW_S12_RIGHT, &a, NULL), 0);
        assert_int_equal(smamid_raw_decode(left, SMAMID_RAW_S12_LEFT, &b, NULL), 0);
        assert_int_equal(a, v);
        assert_int_equal(b, v);
    }
}

static void test_errors_leave_outputs_untouched(void **state)
{
    struct smamid_conv conv = {123, 456};
    int32_t ug = 99, c = 99;

    (void)state;
    assert_int_equal(smamid_conv_init(&conv, SMAMID_SENS_MIN_LSB_PER_G - 1), SMAMID_ESENSITIVITY);
    assert_int_equal(smamid_conv_init(&conv, SMAMID_SENS_MAX_LSB_PER_G + 1), SMAMID_ESENSITIVITY);
    assert_int_equal(smamid_conv_init(&conv, 0), SMAMID_ESENSITIVITY);
    assert_true(conv.gain_ug_q32 == 123 && conv.sens_lsb_per_g == 456);
    assert_int_equal(smamid_conv_init(NULL, 1024), SMAMID_ENULL);

    assert_int_equal(smamid_conv_init(&conv, 1024), 0);
    assert_int_equal(smamid_counts_to_ug(&conv, SMAMID_COUNTS_MAX + 1, &ug), SMAMID_EINVAL);
    assert_int_equal(smamid_counts_to_ug(&conv, -SMAMID_COUNTS_MAX - 1, &ug), SMAMID_EINVAL);
    assert_int_equal(ug, 99);
    assert_int_equal(smamid_counts_to_ug(NULL, 1, &ug), SMAMID_ENULL);
    assert_int_equal(smamid_counts_to_ug(&conv, 1, NULL), SMAMID_ENULL);
    assert_int_equal(smamid_counts3_to_ug(NULL, NULL, NULL), SMAMID_ENULL);

    assert_int_equal(smamid_raw_decode(0, (enum smamid_raw_format)9, &c, NULL), SMAMID_EINVAL);
    assert_int_equal(c, 99);
    assert_int_equal(smamid_raw_decode(0, SMAMID_RAW_S16, NULL, NULL), SMAMID_ENULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_counts_to_ug_every_12bit_count_every_2g_sensitivity),
        cmocka_unit_test(test_counts_to_ug_every_12bit_count_6g_range),
        cmocka_unit_test(test_counts_to_ug_16bit_extremes),
        cmocka_unit_test(test_counts_to_ug_exact_values),
        cmocka_unit_test(test_counts3_to_ug_per_axis),
        cmocka_unit_test(test_raw_decode_table),
        cmocka_unit_test(test_raw_decode_every_12bit_value_round_trips),
        cmocka_unit_test(test_errors_leave_outputs_untouched),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
