/* SPDX-License-Identifier: MIT */
/* The unit firmware of examples/unit-firmware alone, as a vendor would run it
 * on a part: counts in, windows, the ring, the calibration written through
 * its registers, the commands, and what a restart keeps. Expected values are
 * the register map's (docs/register-map.md) and the conversion's: one count
 * of a 1024 LSb/g axis is 976.5625 µg. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "firmware.h"

static struct fw_unit unit;

static void boot(void)
{
    static const struct fw_identity id = {
        .serial = 0x534D0001u, .firmware_version = 0x0100u, .sens_2g = {1024, 1024, 1024},
        .address = 7, .sample_rate_hz = 40, .full_scale_g = 2, .window_samples = 4};

    fw_init(&unit, &id);
}

static int write1(unsigned addr, uint16_t v, int *restart)
{
    return fw_write(&unit, addr, &v, 1, restart);
}

/* Four samples close a window: its mean and deviation in µg, its sequence
 * number and end time; the ring holds the counts in order. */
static void windows_and_ring(void **state)
{
    static const int16_t level[4][3] = {{0, 0, 1024}, {1, 0, 1024}, {0, -1, 1023}, {1, 1, 1025}};
    uint16_t ireg[FW_IREG_SIZE];
    struct smamid_reg_window w;
    struct smamid_reg_identity id;
    struct smamid_reg_ring_header h;
    int16_t ring[SMAMID_RING_SAMPLES][3];
    int i;

    (void)state;
    boot();
    assert_int_equal(fw_address(&unit), 7);
    for (i = 0; i < 4; i++)
        assert_int_equal(fw_sample(&unit, level[i], 21000, 1000u + 25u * (uint32_t)i), i == 3);
    fw_inputs(&unit, 1100, ireg);
    assert_int_equal(smamid_reg_identity_decode(ireg + SMAMID_IREG_IDENTITY,
                                                SMAMID_IREG_IDENTITY_COUNT, &id),
                     0);
    assert_int_equal(id.serial, 0x534D0001u);
    assert_int_equal(id.uptime_s, 1);
    assert_int_equal(id.sens_lsb_per_g[2], 1024);
    assert_false(id.status & SMAMID_STATUS_NO_WINDOW);
    assert_int_equal(smamid_reg_window_decode(ireg + SMAMID_IREG_WINDOW, SMAMID_IREG_WINDOW_COUNT,
                                              &w),
                     0);
    assert_int_equal(w.seq, 1);
    assert_int_equal(w.count, 4);
    assert_int_equal(w.end_uptime_ms, 1075);
    assert_int_equal(w.temp_mdegc, 21000);
    /* x: counts 0, 1, 0, 1 → mean 0.5 count = 488 µg (each sample rounded to
     * a µg first: 977 / 2 = 488.5, rounded to nearest) */
    assert_true(w.mean_ug[0] == 488 || w.mean_ug[0] == 489);
    assert_int_equal(w.mean_ug[2], 1000000); /* 1024, 1024, 1023, 1025 counts */
    /* the halves (samples 0-1 and 2-3): x 0.5 and 0.5 count → 0; y 0 and 0 →
     * 0; z 1024 and 1024 → 0; every axis's difference valid */
    assert_true(w.flags & SMAMID_WIN_HALVES);
    assert_int_equal(w.half_diff_ug[0], 0);
    assert_int_equal(w.half_diff_ug[1], 0);
    assert_int_equal(w.half_diff_ug[2], 0);
    assert_int_equal(smamid_reg_ring_decode(ireg + SMAMID_IREG_RING, SMAMID_IREG_RING_COUNT, &h,
                                            ring),
                     0);
    assert_int_equal(h.count, 4);
    assert_int_equal(h.first_seq, 0);
    assert_memory_equal(ring, level, sizeof(level));
}

/* A window of 5 samples whose x climbs one count a sample: its first ⌊5/2⌋
 * = 2 (counts 0, 1) against the last 3 (2, 3, 4): 3 − 0.5 = 2.5 counts =
 * 2441.40625 µg; the samples are each rounded to a µg first (0, 977, 1953,
 * 2930, 3906: 2929.67 − 488.5 = 2441.17), and the difference to a µg. */
static void halves_of_a_ramp(void **state)
{
    uint16_t ireg[FW_IREG_SIZE];
    struct smamid_reg_window w;
    int i, restart = 0;

    (void)state;
    boot();
    assert_int_equal(write1(SMAMID_HREG_CONFIG + 5, 5, &restart), 0);
    for (i = 0; i < 5; i++) {
        const int16_t c[3] = {(int16_t)i, 0, 1024};

        assert_int_equal(fw_sample(&unit, c, 21000, 25u * (uint32_t)i), i == 4);
    }
    fw_inputs(&unit, 200, ireg);
    assert_int_equal(smamid_reg_window_decode(ireg + SMAMID_IREG_WINDOW, SMAMID_IREG_WINDOW_COUNT,
                                              &w),
                     0);
    assert_int_equal(w.count, 5);
    assert_true(w.flags & SMAMID_WIN_HALVES);
    assert_int_equal(w.half_diff_ug[0], 2441);
    assert_int_equal(w.half_diff_ug[1], 0);
}

/* A calibration written as a blob into the holding registers and applied:
 * the next window is calibrated (bias off) and says so; clearing it takes it
 * off; a blob with a bad CRC is refused with exception 3. */
static void calibration_through_registers(void **state)
{
    static const int16_t s[3] = {0, 0, 1024};
    uint8_t blob[SMAMID_CAL_BLOB_SIZE];
    uint16_t regs[SMAMID_HREG_CAL_COUNT];
    struct smamid_cal cal;
    int restart, i;

    (void)state;
    boot();
    smamid_cal_identity(&cal);
    cal.axis[2].bias_ug = 20000; /* reads 20 mg high */
    assert_int_equal(smamid_cal_pack(&cal, blob, sizeof(blob)), 0);
    assert_int_equal(smamid_reg_cal_from_blob(blob, sizeof(blob), regs, SMAMID_HREG_CAL_COUNT), 0);
    assert_int_equal(fw_write(&unit, SMAMID_HREG_CAL, regs, SMAMID_HREG_CAL_COUNT, &restart), 0);
    assert_int_equal(write1(SMAMID_HREG_COMMAND, SMAMID_CMD_APPLY_CAL, &restart), 0);
    for (i = 0; i < 4; i++)
        fw_sample(&unit, s, 20000, 100);
    assert_int_equal(unit.window.mean_ug[2], 1000000 - 20000);
    assert_true(unit.window.flags & SMAMID_WIN_CALIBRATED);
    assert_int_equal(write1(SMAMID_HREG_COMMAND, SMAMID_CMD_CLEAR_CAL, &restart), 0);
    for (i = 0; i < 4; i++)
        fw_sample(&unit, s, 20000, 200);
    assert_int_equal(unit.window.mean_ug[2], 1000000);
    assert_false(unit.window.flags & SMAMID_WIN_CALIBRATED);
    regs[SMAMID_HREG_CAL_COUNT - 1] ^= 1u; /* the CRC no longer holds */
    assert_int_equal(fw_write(&unit, SMAMID_HREG_CAL, regs, SMAMID_HREG_CAL_COUNT, &restart), 0);
    assert_int_equal(write1(SMAMID_HREG_COMMAND, SMAMID_CMD_APPLY_CAL, &restart), 3);
}

/* A new address takes effect at a restart, and only if saved; a restart
 * starts the sequence numbers again. */
static void save_and_restart(void **state)
{
    static const int16_t s[3] = {0, 0, 1024};
    int restart, i;

    (void)state;
    boot();
    assert_int_equal(write1(SMAMID_HREG_CONFIG + 0, 9, &restart), 0); /* address */
    assert_int_equal(fw_address(&unit), 7);
    assert_int_equal(write1(SMAMID_HREG_COMMAND, SMAMID_CMD_RESTART, &restart), 0);
    assert_true(restart);
    fw_restart(&unit);
    assert_int_equal(fw_address(&unit), 7); /* not saved: lost */
    assert_int_equal(write1(SMAMID_HREG_CONFIG + 0, 9, &restart), 0);
    assert_int_equal(write1(SMAMID_HREG_COMMAND, SMAMID_CMD_SAVE, &restart), 0);
    for (i = 0; i < 4; i++)
        fw_sample(&unit, s, 20000, 100);
    assert_int_equal(unit.window.seq, 1);
    fw_restart(&unit);
    assert_int_equal(fw_address(&unit), 9);
    assert_int_equal(unit.window.seq, 0);
    assert_int_equal(unit.sample_seq, 0);
    assert_int_equal(write1(SMAMID_HREG_COMMAND, 0x7777, &restart), 3); /* no such command */
    assert_int_equal(write1(900, 1, &restart), 2);                      /* no such register */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(windows_and_ring),
        cmocka_unit_test(halves_of_a_ramp),
        cmocka_unit_test(calibration_through_registers),
        cmocka_unit_test(save_and_restart),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
