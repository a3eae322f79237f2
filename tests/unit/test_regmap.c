/* SPDX-License-Identifier: MIT */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "smamid/calib.h"
#include "smamid/error.h"
#include "smamid/regmap.h"

/* The window and ring header have padding (a uint16_t before a 32-bit field):
 * its bytes are unspecified, so these structs are compared field by field,
 * never with assert_memory_equal. */
static void assert_window_equal(const struct smamid_reg_window *a, const struct smamid_reg_window *b)
{
    assert_int_equal(a->seq, b->seq);
    assert_memory_equal(a->mean_ug, b->mean_ug, sizeof(a->mean_ug));
    assert_memory_equal(a->std_ug_q8, b->std_ug_q8, sizeof(a->std_ug_q8));
    assert_int_equal(a->count, b->count);
    assert_int_equal(a->temp_mdegc, b->temp_mdegc);
    assert_int_equal(a->flags, b->flags);
    assert_int_equal(a->end_uptime_ms, b->end_uptime_ms);
    assert_memory_equal(a->half_diff_ug, b->half_diff_ug, sizeof(a->half_diff_ug));
}

static void assert_ring_header_equal(const struct smamid_reg_ring_header *a,
                                     const struct smamid_reg_ring_header *b)
{
    assert_int_equal(a->first_seq, b->first_seq);
    assert_int_equal(a->count, b->count);
    assert_int_equal(a->temp_mdegc, b->temp_mdegc);
}

static void test_identity_round_trip_and_layout(void **state)
{
    const struct smamid_reg_identity id = {1, 0x0102, SMAMID_STATUS_SAMPLING | SMAMID_STATUS_CAL_VALID,
                                           40, 2, {1024, 1010, 1040}, 0x00012345u, 40, 400,
                                           0xCAFEBABEu};
    struct smamid_reg_identity back;
    uint16_t r[SMAMID_IREG_IDENTITY_COUNT];

    (void)state;
    assert_int_equal(smamid_reg_identity_encode(&id, r, SMAMID_IREG_IDENTITY_COUNT), 0);
    /* the documented layout (docs/register-map.md), word by word */
    assert_int_equal(r[0], 0x534D);
    assert_int_equal(r[1], 1);
    assert_int_equal(r[2], 0x0102);
    assert_int_equal(r[3], 3);
    assert_int_equal(r[4], 40);
    assert_int_equal(r[5], 2);
    assert_int_equal(r[7], 1010);
    assert_int_equal(r[9], 0x0001); /* uptime, high word first */
    assert_int_equal(r[10], 0x2345);
    assert_int_equal(r[11], 40);
    assert_int_equal(r[13], 0xCAFE);
    assert_int_equal(r[15], 0);
    assert_int_equal(smamid_reg_identity_decode(r, SMAMID_IREG_IDENTITY_COUNT, &back), 0);
    assert_memory_equal(&id, &back, sizeof(id));
}

static void test_identity_distinct_errors(void **state)
{
    const struct smamid_reg_identity id = {1, 1, 0, 40, 2, {1024, 1024, 1024}, 5, 40, 40, 7};
    struct smamid_reg_identity out, untouched;
    uint16_t r[SMAMID_IREG_IDENTITY_COUNT];

    (void)state;
    memset(&out, 0x5A, sizeof(out));
    untouched = out;
    smamid_reg_identity_encode(&id, r, SMAMID_IREG_IDENTITY_COUNT);
    assert_int_equal(smamid_reg_identity_decode(r, SMAMID_IREG_IDENTITY_COUNT - 1, &out),
                     SMAMID_ENOSPACE);
    r[0] = 0x4D53; /* byte-swapped magic: a master with the wrong byte order */
    assert_int_equal(smamid_reg_identity_decode(r, SMAMID_IREG_IDENTITY_COUNT, &out), SMAMID_EMAGIC);
    r[0] = SMAMID_REG_MAGIC;
    r[1] = SMAMID_REG_MAP_VERSION + 1u;
    assert_int_equal(smamid_reg_identity_decode(r, SMAMID_IREG_IDENTITY_COUNT, &out),
                     SMAMID_EMAPVERSION);
    r[1] = 0;
    assert_int_equal(smamid_reg_identity_decode(r, SMAMID_IREG_IDENTITY_COUNT, &out),
                     SMAMID_EMAPVERSION);
    assert_memory_equal(&out, &untouched, sizeof(out));
    assert_int_equal(smamid_reg_identity_encode(&id, r, 3), SMAMID_ENOSPACE);
    assert_int_equal(smamid_reg_identity_encode(NULL, r, 16), SMAMID_ENULL);
    assert_int_equal(smamid_reg_identity_decode(NULL, 16, &out), SMAMID_ENULL);
}

static void test_window_round_trip_signed_values(void **state)
{
    const struct smamid_reg_window w = {0xFFFFFFFEu,
                                        {-1000000, 15620, INT32_MIN},
                                        {25600, 1, UINT32_MAX},
                                        400,
                                        -12345,
                                        SMAMID_WIN_CALIBRATED | SMAMID_WIN_HALVES,
                                        86400000u,
                                        {-2, 977, INT32_MAX}};
    struct smamid_reg_window back, untouched;
    uint16_t r[SMAMID_IREG_WINDOW_COUNT];

    (void)state;
    assert_int_equal(smamid_reg_window_encode(&w, r, SMAMID_IREG_WINDOW_COUNT), 0);
    /* −1 000 000 µg = 0xFFF0BDC0, high word first */
    assert_int_equal(r[2], 0xFFF0);
    assert_int_equal(r[3], 0xBDC0);
    /* every value 32-bit aligned, so a master reading 11 32-bit integers gets them all */
    assert_int_equal(r[18], 0);
    assert_int_equal(r[19], SMAMID_WIN_CALIBRATED | SMAMID_WIN_HALVES);
    assert_int_equal(r[20], 86400000u >> 16);
    assert_int_equal(r[21], 86400000u & 0xFFFF);
    /* the halves' difference after everything version 1 had: −2 = 0xFFFFFFFE */
    assert_int_equal(r[22], 0xFFFF);
    assert_int_equal(r[23], 0xFFFE);
    assert_int_equal(smamid_reg_window_decode(r, SMAMID_IREG_WINDOW_COUNT, &back), 0);
    assert_window_equal(&w, &back);
    {
        /* a version 1 unit's 22 registers: everything but the halves */
        struct smamid_reg_window v1 = w;

        memset(v1.half_diff_ug, 0, sizeof(v1.half_diff_ug));
        v1.flags = SMAMID_WIN_CALIBRATED;
        assert_int_equal(smamid_reg_window_decode(r, SMAMID_IREG_WINDOW_COUNT_V1, &back), 0);
        assert_window_equal(&v1, &back);
    }
    memset(&back, 1, sizeof(back));
    memcpy(&untouched, &back, sizeof(back)); /* padding included: an assignment may skip it */
    assert_int_equal(smamid_reg_window_decode(r, 21, &back), SMAMID_ENOSPACE);
    assert_memory_equal(&back, &untouched, sizeof(back));
    assert_int_equal(smamid_reg_window_encode(&w, r, 21), SMAMID_ENOSPACE);
}

static void test_ring_round_trip_and_limits(void **state)
{
    int16_t s[SMAMID_RING_SAMPLES][3], back[SMAMID_RING_SAMPLES][3];
    struct smamid_reg_ring_header h = {1000, SMAMID_RING_SAMPLES, 21500}, hb;
    uint16_t r[SMAMID_IREG_RING_COUNT];
    unsigned i, a;

    (void)state;
    assert_int_equal(SMAMID_IREG_RING_COUNT, 125); /* one Modbus read */
    for (i = 0; i < SMAMID_RING_SAMPLES; i++)
        for (a = 0; a < 3; a++)
            s[i][a] = (int16_t)((int)(i * 100 + a) - 2048);
    assert_int_equal(smamid_reg_ring_encode(&h, (const int16_t(*)[3])s, r, 125), 0);
    assert_int_equal(r[0], 0);
    assert_int_equal(r[1], 1000);
    assert_int_equal(r[2], SMAMID_RING_SAMPLES);
    assert_int_equal(r[5], (uint16_t)-2048);
    assert_int_equal(smamid_reg_ring_decode(r, 125, &hb, back), 0);
    assert_ring_header_equal(&h, &hb);
    assert_memory_equal(s, back, sizeof(s));

    h.count = 3; /* a ring not yet full: the rest reads 0 */
    assert_int_equal(smamid_reg_ring_encode(&h, (const int16_t(*)[3])s, r, 125), 0);
    assert_int_equal(r[SMAMID_IREG_RING_HEADER + 9], 0);
    h.count = SMAMID_RING_SAMPLES + 1;
    assert_int_equal(smamid_reg_ring_encode(&h, (const int16_t(*)[3])s, r, 125), SMAMID_EINVAL);
    r[2] = SMAMID_RING_SAMPLES + 1;
    assert_int_equal(smamid_reg_ring_decode(r, 125, &hb, back), SMAMID_EINVAL);
    assert_int_equal(smamid_reg_ring_decode(r, 124, &hb, back), SMAMID_ENOSPACE);
}

static void test_config_checks_every_field(void **state)
{
    struct smamid_reg_config c, d, bad;
    uint16_t r[SMAMID_HREG_CONFIG_COUNT];

    (void)state;
    assert_int_equal(smamid_reg_config_default(&c), 0);
    /* the documented defaults: address 1, 19200 baud 8E1, 40 Hz, ±2 g */
    assert_int_equal(c.address, 1);
    assert_int_equal(c.baud_div100, 192);
    assert_int_equal(c.parity, 2);
    assert_int_equal(smamid_reg_config_encode(&c, r, SMAMID_HREG_CONFIG_COUNT), 0);
    assert_int_equal(smamid_reg_config_decode(r, SMAMID_HREG_CONFIG_COUNT, &d), 0);
    assert_memory_equal(&c, &d, sizeof(c));

#define EXPECT_BAD(field, value)                                                                 \
    do {                                                                                         \
        bad = c;                                                                                 \
        bad.field = value;                                                                       \
        assert_int_equal(smamid_reg_config_check(&bad), SMAMID_EINVAL);                          \
    } while (0)
    EXPECT_BAD(address, 0);
    EXPECT_BAD(address, 248);
    EXPECT_BAD(baud_div100, 100);
    EXPECT_BAD(parity, 3);
    EXPECT_BAD(sample_rate_hz, 100);
    EXPECT_BAD(full_scale_g, 4);
    EXPECT_BAD(window_samples, 1);
    EXPECT_BAD(trigger_mode, 2);
    EXPECT_BAD(trigger_threshold_mg, 0);
    EXPECT_BAD(trigger_threshold_mg, 6001);
    EXPECT_BAD(reserved, 1);
    r[3] = 100;
    memset(&d, 0x77, sizeof(d));
    bad = d;
    assert_int_equal(smamid_reg_config_decode(r, SMAMID_HREG_CONFIG_COUNT, &d), SMAMID_EINVAL);
    assert_memory_equal(&d, &bad, sizeof(d));
}

static void test_cal_registers_carry_the_blob_bytes_in_order(void **state)
{
    struct smamid_cal cal, back;
    uint8_t blob[SMAMID_CAL_BLOB_SIZE], blob2[SMAMID_CAL_BLOB_SIZE];
    uint16_t r[SMAMID_HREG_CAL_COUNT];

    (void)state;
    assert_int_equal(SMAMID_HREG_CAL_COUNT * 2, SMAMID_CAL_BLOB_SIZE);
    smamid_cal_identity(&cal);
    cal.axis[2].bias_ug = -1234;
    smamid_cal_pack(&cal, blob, sizeof(blob));
    assert_int_equal(smamid_reg_cal_from_blob(blob, sizeof(blob), r, SMAMID_HREG_CAL_COUNT), 0);
    assert_int_equal(r[0], (blob[0] << 8) | blob[1]);
    assert_int_equal(smamid_reg_cal_to_blob(r, SMAMID_HREG_CAL_COUNT, blob2, sizeof(blob2)), 0);
    assert_memory_equal(blob, blob2, sizeof(blob));
    assert_int_equal(smamid_cal_unpack(blob2, sizeof(blob2), &back), 0);
    assert_int_equal(back.axis[2].bias_ug, -1234);
    assert_int_equal(smamid_reg_cal_from_blob(blob, 10, r, SMAMID_HREG_CAL_COUNT), SMAMID_ENOSPACE);
    assert_int_equal(smamid_reg_cal_to_blob(r, 53, blob2, sizeof(blob2)), SMAMID_ENOSPACE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_identity_round_trip_and_layout),
        cmocka_unit_test(test_identity_distinct_errors),
        cmocka_unit_test(test_window_round_trip_signed_values),
        cmocka_unit_test(test_ring_round_trip_and_limits),
        cmocka_unit_test(test_config_checks_every_field),
        cmocka_unit_test(test_cal_registers_carry_the_blob_bytes_in_order),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
