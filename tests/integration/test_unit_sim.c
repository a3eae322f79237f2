/* SPDX-License-Identifier: MIT */
/*
 * The simulated unit on a real pseudo-terminal line (socat), read through
 * libmodbus as any master would: every block, the values against the
 * scenario, every fault as the master sees it, and the scenario checks.
 */
#include "bus_harness.h"

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "smamid/smamid.h"

#define PI 3.14159265358979323846

/* Time runs 2x: one 40-sample window at 40 Hz is half a second of real
 * time, and a 125-register ring read (0.15 s at 19200 baud) sees 12 new
 * samples of 40, so consecutive reads overlap. */
static const char scenario[] =
    "[unit 1]\n"
    "name = clean\n"
    "bias_mg = 0 0 0\nscale_ppm = 0 0 0\nnoise_mg = 2\n"
    "start = 10 0\n"
    "\n[unit 10]\n"
    "name = biased\n"
    "bias_mg = 5 -3 2\nscale_ppm = 2000 -1500 1000\nnoise_mg = 2\n"
    "start = 10 0\n"
    "\n[unit 2]\nfault = dead 0 -\n"
    "\n[unit 3]\nfault = late 0 - 200\n"
    "\n[unit 4]\nfault = crc 0 -\n"
    "\n[unit 5]\nfault = wrong_address 0 -\n"
    "\n[unit 6]\nfault = exception 0 -\n"
    "\n[unit 7]\nnoise_mg = 2\nfault = stuck 3 -\n"
    "\n[unit 8]\nfault = saturation 0 -\n"
    "\n[unit 9]\nfault = restart 16\n"
    "\n[unit 11]\nname = warming\nnoise_mg = 2\ntemperature = 0:10 100:30\n";

static struct bus_harness bus;
/* The master of the running test; freed by its teardown even when it fails,
 * so the next test finds the line free. */
static modbus_t *ctx;

static int free_master(void **state)
{
    (void)state;
    harness_master_free(ctx);
    ctx = NULL;
    return 0;
}

static int group_setup(void **state)
{
    (void)state;
    return harness_start(&bus, SMAMID_UNIT_SIM, scenario, "2", 1);
}

static int group_teardown(void **state)
{
    (void)state;
    harness_stop(&bus);
    return 0;
}

static void read_window(modbus_t *m, struct smamid_reg_window *w)
{
    uint16_t r[SMAMID_IREG_WINDOW_COUNT];

    assert_int_equal(modbus_read_input_registers(m, SMAMID_IREG_WINDOW, SMAMID_IREG_WINDOW_COUNT, r),
                     SMAMID_IREG_WINDOW_COUNT);
    assert_int_equal(smamid_reg_window_decode(r, SMAMID_IREG_WINDOW_COUNT, w), 0);
}

static void read_identity(modbus_t *m, struct smamid_reg_identity *id)
{
    uint16_t r[SMAMID_IREG_IDENTITY_COUNT];

    assert_int_equal(modbus_read_input_registers(m, 0, SMAMID_IREG_IDENTITY_COUNT, r),
                     SMAMID_IREG_IDENTITY_COUNT);
    assert_int_equal(smamid_reg_identity_decode(r, SMAMID_IREG_IDENTITY_COUNT, id), 0);
}

/* A fresh window: wait until the sequence number moves past `after`. */
static void next_window(modbus_t *m, uint32_t after, struct smamid_reg_window *w)
{
    double t0 = harness_now();

    do {
        read_window(m, w);
        if (w->seq > after)
            return;
        harness_sleep(0.05);
    } while (harness_now() - t0 < 5);
    fail_msg("no new window after seq %u", after);
}

/* Pitch of a window with its predicted uncertainty, from the window's own
 * standard deviations (σ of the mean = std / √n). */
static void window_pitch(const struct smamid_reg_window *w, double *gon, double *sigma_gon)
{
    const struct smamid_mount mount = {SMAMID_AXIS_Z, 1};
    struct smamid_acc3 acc = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    int32_t a;
    uint32_t s;
    int i;

    for (i = 0; i < 3; i++) {
        acc.ug[i] = w->mean_ug[i];
        acc.sigma_ug_q8[i] = (uint32_t)lround(w->std_ug_q8[i] / sqrt((double)w->count));
    }
    assert_int_equal(smamid_tilt(&mount, SMAMID_TILT_PITCH, &acc, &a, &s), 0);
    *gon = a / 1e6;
    *sigma_gon = s / 1e6;
}

static void test_identity_block(void **state)
{
    struct smamid_reg_identity id;

    (void)state;
    ctx = harness_master(&bus, 1, 1.0);
    assert_non_null(ctx);
    read_identity(ctx, &id);
    assert_int_equal(id.map_version, SMAMID_REG_MAP_VERSION);
    assert_int_equal(id.firmware_version, 0x0100);
    assert_int_equal(id.sample_rate_hz, 40);
    assert_int_equal(id.full_scale_g, 2);
    assert_int_equal(id.sens_lsb_per_g[0], 1024);
    assert_int_equal(id.ring_samples, SMAMID_RING_SAMPLES);
    assert_int_equal(id.window_samples, 40);
    assert_true(id.status & SMAMID_STATUS_SAMPLING);
    assert_false(id.status & SMAMID_STATUS_CAL_VALID);
}

static void test_window_tilt_matches_scenario(void **state)
{
    /* Unit 1 has no bias or scale error and holds pitch 10 gon: the tilt of
     * its averaged block is 10 gon within 4 predicted standard deviations. */
    struct smamid_reg_window w;
    double gon, sigma;

    (void)state;
    ctx = harness_master(&bus, 1, 1.0);
    assert_non_null(ctx);
    next_window(ctx, 0, &w);
    next_window(ctx, w.seq, &w);
    assert_int_equal(w.count, 40);
    assert_int_equal(w.temp_mdegc, 20000);
    window_pitch(&w, &gon, &sigma);
    print_message("unit 1: pitch %.4f gon ± %.4f (imposed 10)\n", gon, sigma);
    assert_true(sigma > 0 && sigma < 0.05);
    assert_true(fabs(gon - 10) <= 4 * sigma);
}

static void test_on_unit_calibration_through_holding_registers(void **state)
{
    /* Unit 10 has bias (5, −3, 2) mg and scale (2000, −1500, 1000) ppm: its raw
     * pitch is off by far more than its noise. Written its calibration and
     * told to apply it, it reports calibrated windows with the right pitch. */
    struct smamid_reg_window w;
    struct smamid_reg_identity id;
    struct smamid_cal cal;
    uint8_t blob[SMAMID_CAL_BLOB_SIZE];
    uint16_t regs[SMAMID_HREG_CAL_COUNT], back[SMAMID_HREG_CAL_COUNT];
    static const int32_t bias[3] = {5000, -3000, 2000}, scale[3] = {2000000, -1500000, 1000000};
    double gon, sigma;
    int i;

    (void)state;
    ctx = harness_master(&bus, 10, 1.0);
    assert_non_null(ctx);
    next_window(ctx, 0, &w);
    window_pitch(&w, &gon, &sigma);
    print_message("unit 10 raw: pitch %.4f gon ± %.4f\n", gon, sigma);
    assert_true(fabs(gon - 10) > 10 * sigma);
    assert_false(w.flags & SMAMID_WIN_CALIBRATED);

    smamid_cal_identity(&cal);
    for (i = 0; i < 3; i++) {
        cal.axis[i].bias_ug = bias[i];
        cal.axis[i].scale_ppb = scale[i];
    }
    assert_int_equal(smamid_cal_pack(&cal, blob, sizeof(blob)), 0);
    smamid_reg_cal_from_blob(blob, sizeof(blob), regs, SMAMID_HREG_CAL_COUNT);
    assert_int_equal(modbus_write_registers(ctx, SMAMID_HREG_CAL, SMAMID_HREG_CAL_COUNT, regs),
                     SMAMID_HREG_CAL_COUNT);
    assert_int_equal(modbus_read_registers(ctx, SMAMID_HREG_CAL, SMAMID_HREG_CAL_COUNT, back),
                     SMAMID_HREG_CAL_COUNT);
    assert_memory_equal(regs, back, sizeof(regs));
    assert_int_equal(modbus_write_register(ctx, SMAMID_HREG_COMMAND, SMAMID_CMD_APPLY_CAL), 1);

    read_identity(ctx, &id);
    assert_true(id.status & SMAMID_STATUS_CAL_VALID);
    assert_true(id.status & SMAMID_STATUS_UNSAVED);
    next_window(ctx, w.seq, &w);
    next_window(ctx, w.seq, &w);
    assert_true(w.flags & SMAMID_WIN_CALIBRATED);
    window_pitch(&w, &gon, &sigma);
    print_message("unit 10 calibrated: pitch %.4f gon ± %.4f\n", gon, sigma);
    assert_true(fabs(gon - 10) <= 4 * sigma);

    /* a corrupted blob is refused with "illegal data value", and the old one stays */
    regs[5] ^= 0x0100;
    assert_int_equal(modbus_write_registers(ctx, SMAMID_HREG_CAL, SMAMID_HREG_CAL_COUNT, regs),
                     SMAMID_HREG_CAL_COUNT);
    assert_int_equal(modbus_write_register(ctx, SMAMID_HREG_COMMAND, SMAMID_CMD_APPLY_CAL), -1);
    assert_int_equal(errno, EMBXILVAL);
    read_identity(ctx, &id);
    assert_true(id.status & SMAMID_STATUS_CAL_VALID);
}

static void test_raw_ring_is_idempotent(void **state)
{
    /* Two reads of the ring agree on every sample they share, by sequence
     * number: a lost reply costs nothing, the master asks again. */
    uint16_t r[SMAMID_IREG_RING_COUNT];
    int16_t a[SMAMID_RING_SAMPLES][3], b[SMAMID_RING_SAMPLES][3];
    struct smamid_reg_ring_header ha, hb;
    double mean_x = 0;
    unsigned i, shared = 0;

    (void)state;
    ctx = harness_master(&bus, 1, 1.0);
    assert_non_null(ctx);
    assert_int_equal(modbus_read_input_registers(ctx, SMAMID_IREG_RING, SMAMID_IREG_RING_COUNT, r),
                     SMAMID_IREG_RING_COUNT);
    assert_int_equal(smamid_reg_ring_decode(r, SMAMID_IREG_RING_COUNT, &ha, a), 0);
    assert_int_equal(modbus_read_input_registers(ctx, SMAMID_IREG_RING, SMAMID_IREG_RING_COUNT, r),
                     SMAMID_IREG_RING_COUNT);
    assert_int_equal(smamid_reg_ring_decode(r, SMAMID_IREG_RING_COUNT, &hb, b), 0);
    assert_int_equal(ha.count, SMAMID_RING_SAMPLES);
    assert_true(hb.first_seq >= ha.first_seq);
    for (i = 0; i < ha.count; i++) {
        uint32_t seq = ha.first_seq + i;

        mean_x += a[i][0];
        if (seq >= hb.first_seq && seq < hb.first_seq + hb.count) {
            assert_memory_equal(a[i], b[seq - hb.first_seq], sizeof(a[i]));
            shared++;
        }
    }
    assert_true(shared > 0);
    /* x sees sin(10 gon) = 0.156 g: 160 counts at 1024 LSb/g, noise 2 counts */
    mean_x /= ha.count;
    assert_true(fabs(mean_x - 1024 * sin(10 * PI / 200)) < 3);
}

static void test_bad_requests_get_exceptions(void **state)
{
    uint16_t r[40], v;

    (void)state;
    ctx = harness_master(&bus, 1, 1.0);
    assert_non_null(ctx);
    /* a read across two blocks: illegal data address */
    assert_int_equal(modbus_read_input_registers(ctx, 10, 30, r), -1);
    assert_int_equal(errno, EMBXILADD);
    assert_int_equal(modbus_read_input_registers(ctx, 200, 2, r), -1);
    assert_int_equal(errno, EMBXILADD);
    /* a sample rate the part does not have: illegal data value, nothing changes */
    assert_int_equal(modbus_write_register(ctx, 3, 100), -1);
    assert_int_equal(errno, EMBXILVAL);
    assert_int_equal(modbus_read_registers(ctx, 3, 1, &v), 1);
    assert_int_equal(v, 40);
    /* an unknown command */
    assert_int_equal(modbus_write_register(ctx, SMAMID_HREG_COMMAND, 0x1234), -1);
    assert_int_equal(errno, EMBXILVAL);
    /* a function the unit does not implement (read coils): illegal function */
    {
        uint8_t bits[8];

        assert_int_equal(modbus_read_bits(ctx, 0, 8, bits), -1);
        assert_int_equal(errno, EMBXILFUN);
    }
}

static void test_fault_dead_unit_costs_one_timeout(void **state)
{
    uint16_t r[1];
    double t0;

    (void)state;
    ctx = harness_master(&bus, 2, 0.3);
    assert_non_null(ctx);
    t0 = harness_now();
    assert_int_equal(modbus_read_input_registers(ctx, 0, 1, r), -1);
    assert_int_equal(errno, ETIMEDOUT);
    assert_true(harness_now() - t0 < 1.0);
    /* and the next unit on the line answers at once */
    modbus_set_slave(ctx, 1);
    assert_int_equal(modbus_read_input_registers(ctx, 0, 1, r), 1);
    assert_int_equal(r[0], SMAMID_REG_MAGIC);
}

static void test_fault_late_reply(void **state)
{
    uint16_t r[1];
    double t0;

    (void)state;
    ctx = harness_master(&bus, 3, 1.0);
    assert_non_null(ctx);
    t0 = harness_now();
    assert_int_equal(modbus_read_input_registers(ctx, 0, 1, r), 1);
    assert_true(harness_now() - t0 >= 0.2);
    /* with a shorter timeout the master gives up; the late bytes must be flushed */
    modbus_set_response_timeout(ctx, 0, 100000);
    assert_int_equal(modbus_read_input_registers(ctx, 0, 1, r), -1);
    assert_int_equal(errno, ETIMEDOUT);
    harness_sleep(0.4);
    modbus_flush(ctx);
    modbus_set_slave(ctx, 1);
    assert_int_equal(modbus_read_input_registers(ctx, 0, 1, r), 1);
}

/* What a master sees from a faulty unit: a read that fails with this errno. */
static void expect_read_fails(int address, int want_errno)
{
    uint16_t r[16];

    ctx = harness_master(&bus, address, 1.0);
    assert_non_null(ctx);
    assert_int_equal(modbus_read_input_registers(ctx, 0, 16, r), -1);
    assert_int_equal(errno, want_errno);
}

static void test_fault_corrupted_crc(void **state)
{
    (void)state;
    expect_read_fails(4, EMBBADCRC);
}

static void test_fault_reply_from_wrong_address(void **state)
{
    (void)state;
    expect_read_fails(5, EMBBADSLAVE);
}

static void test_fault_exception_busy(void **state)
{
    (void)state;
    expect_read_fails(6, EMBXSBUSY);
}

static void test_fault_stuck_values(void **state)
{
    /* From 3 s of simulated time the unit answers, but nothing moves. */
    struct smamid_reg_window a, b;
    struct smamid_reg_identity ia, ib;

    (void)state;
    ctx = harness_master(&bus, 7, 1.0);
    assert_non_null(ctx);
    harness_sleep(1.6); /* past 3 s simulated, whatever ran before */
    read_window(ctx, &a);
    read_identity(ctx, &ia);
    harness_sleep(1.6); /* three windows' worth */
    read_window(ctx, &b);
    read_identity(ctx, &ib);
    assert_true(a.seq > 0);
    assert_int_equal(a.seq, b.seq);
    assert_int_equal(ia.uptime_s, ib.uptime_s);
    assert_memory_equal(a.mean_ug, b.mean_ug, sizeof(a.mean_ug));
}

static void test_fault_saturation(void **state)
{
    struct smamid_reg_window w;
    struct smamid_reg_identity id;
    uint16_t r[SMAMID_IREG_RING_COUNT];
    int16_t s[SMAMID_RING_SAMPLES][3];
    struct smamid_reg_ring_header h;
    unsigned i;

    (void)state;
    ctx = harness_master(&bus, 8, 1.0);
    assert_non_null(ctx);
    next_window(ctx, 0, &w);
    assert_true(w.flags & SMAMID_WIN_SATURATED);
    read_identity(ctx, &id);
    assert_true(id.status & SMAMID_STATUS_SATURATED);
    assert_int_equal(modbus_read_input_registers(ctx, SMAMID_IREG_RING, SMAMID_IREG_RING_COUNT, r),
                     SMAMID_IREG_RING_COUNT);
    smamid_reg_ring_decode(r, SMAMID_IREG_RING_COUNT, &h, s);
    for (i = 0; i < h.count; i++)
        assert_true(s[i][2] == 2047 && (s[i][0] == 2047 || s[i][0] == -2048));
}

static void test_fault_restart(void **state)
{
    /* Unit 9 restarts at 16 s simulated: from then on its uptime counts from
     * the restart, not from the start of the simulator, and its window
     * sequence numbers started again. The clock runs 2x. */
    struct smamid_reg_identity id;
    struct smamid_reg_window w;
    double sim_now;

    (void)state;
    ctx = harness_master(&bus, 9, 1.0);
    assert_non_null(ctx);
    while ((harness_now() - bus.started) * 2 < 20)
        harness_sleep(0.1);
    read_identity(ctx, &id);
    read_window(ctx, &w);
    sim_now = (harness_now() - bus.started) * 2;
    print_message("unit 9: uptime %u s and window %u at %.1f s simulated\n", id.uptime_s, w.seq,
                  sim_now);
    assert_true(fabs(id.uptime_s - (sim_now - 16)) < 2.5);
    assert_true(w.seq <= id.uptime_s + 1);
    assert_true(w.seq + 10 < sim_now);
}

static void test_trigger_mode_acquires_only_on_threshold(void **state)
{
    /* A still unit in triggered mode (|a| − 1 g beyond 50 mg) acquires nothing. */
    struct smamid_reg_window w, later;
    struct smamid_reg_identity id;

    (void)state;
    ctx = harness_master(&bus, 1, 1.0);
    assert_non_null(ctx);
    assert_int_equal(modbus_write_register(ctx, 6, 1), 1);
    read_window(ctx, &w);
    harness_sleep(1.5); /* three windows' worth of samples */
    read_window(ctx, &later);
    read_identity(ctx, &id);
    assert_int_equal(later.seq, w.seq);
    assert_false(id.status & SMAMID_STATUS_TRIGGERED);
    /* back to continuous: windows come again */
    assert_int_equal(modbus_write_register(ctx, 6, 0), 1);
    next_window(ctx, w.seq, &later);
}

static void test_temperature_follows_the_profile(void **state)
{
    /* Unit 11 warms from 10 to 30 °C over 100 s: each window's mean
     * temperature is the profile at the window, so it rises from one to the next. */
    struct smamid_reg_window a, b;
    double tmid;

    (void)state;
    ctx = harness_master(&bus, 11, 1.0);
    assert_non_null(ctx);
    next_window(ctx, 0, &a);
    next_window(ctx, a.seq + 1, &b);
    assert_true(b.temp_mdegc > a.temp_mdegc);
    /* the window's middle is half a second before its end: 10 °C + 0.2 °C/s · t */
    tmid = b.end_uptime_ms / 1000.0 - 0.5;
    assert_true(fabs(b.temp_mdegc - (10000 + 200 * tmid)) < 30);
}

static void test_mbpoll_reads_identity_and_window(void **state)
{
    /* A master not written here, as in docs/register-map.md. */
    char cmd[512], out[8192];
    FILE *p;
    size_t n;

    (void)state;
    snprintf(cmd, sizeof(cmd),
             "mbpoll -m rtu -b 19200 -P even -a 1 -t 3 -0 -r 0 -c 16 -1 -o 1 %s 2>&1; "
             "mbpoll -m rtu -b 19200 -P even -a 1 -t 3:int -B -0 -r 32 -c 14 -1 -o 1 %s 2>&1",
             bus.master_dev, bus.master_dev);
    p = popen(cmd, "r");
    assert_non_null(p);
    n = fread(out, 1, sizeof(out) - 1, p);
    out[n] = '\0';
    pclose(p);
    /* magic 0x534D, map version 2, 40 Hz, ±2 g; window of 40 samples at 20 °C,
     * its flags bit 3 alone (the halves, registers 54-59: mbpoll's 14th value) */
    assert_non_null(strstr(out, "[0]: \t21325"));
    assert_non_null(strstr(out, "[1]: \t2\n"));
    assert_non_null(strstr(out, "[4]: \t40\n"));
    assert_non_null(strstr(out, "[5]: \t2\n"));
    assert_non_null(strstr(out, "[46]: \t40\n"));
    assert_non_null(strstr(out, "[48]: \t20000\n"));
    assert_non_null(strstr(out, "[50]: \t8\n"));
    assert_non_null(strstr(out, "[58]: \t"));
}

static int run_check(const char *text, char *out, size_t outlen)
{
    char path[] = "/tmp/smamid-scn.XXXXXX", cmd[256];
    int fd = mkstemp(path), status;
    FILE *p;
    size_t n;

    if (fd < 0 || write(fd, text, strlen(text)) != (ssize_t)strlen(text))
        return -1;
    close(fd);
    snprintf(cmd, sizeof(cmd), "%s --check %s 2>&1", SMAMID_UNIT_SIM, path);
    p = popen(cmd, "r");
    n = fread(out, 1, outlen - 1, p);
    out[n] = '\0';
    status = pclose(p);
    unlink(path);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

static void test_bad_scenarios_name_file_and_line(void **state)
{
    static const struct {
        const char *text, *line, *what;
    } cases[] = {
        {"[unit 1]\nnoise_mg = 1\nwibble = 3\n", ":3:", "unknown key"},
        {"[unit 1]\n\nstart = 150 0\n", ":3:", "not an orientation"},
        {"[unit 1]\nnoise_mg = -1\n", ":2:", "noise_mg"},
        {"[unit 300]\nnoise_mg = 1\n", ":2:", "1..247"},
        {"[unit 1]\nturn = 3 1\n", ":2:", "turn"},
        {"[unit 1]\nfault = melt 0 -\n", ":2:", "unknown kind"},
        {"[unit 1]\ntemperature = 0:20 10:30 5:25\n", ":2:", "increase"},
        {"[unit 1]\nsample_rate_hz = 100\n", ":2:", "40, 160 or 640"},
        /* the open field's temperature or the points, not both, either way round */
        {"[unit 1]\ntemperature = 0:20 10:30\ndaily_swing_c = 10\n", ":3:", "not both"},
        {"[unit 1]\nsun_c = 5\ntemperature = 0:20 10:30\n", ":3:", "not both"},
        {"[unit 1]\nthermal_lag_h = 13\n", ":2:", "0..12 hours"},
        {"[unit 1]\nflicker_mg = -0.1\n", ":2:", "0..10 mg"},
    };
    char out[1024];
    size_t i;

    (void)state;
    for (i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        assert_int_equal(run_check(cases[i].text, out, sizeof(out)), 2);
        if (strstr(out, cases[i].line) == NULL || strstr(out, cases[i].what) == NULL)
            fail_msg("case %zu: %s", i, out);
    }
    assert_int_equal(run_check("[unit 1]\nnoise_mg = 1\n", out, sizeof(out)), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_teardown(test_identity_block, free_master),
        cmocka_unit_test_teardown(test_window_tilt_matches_scenario, free_master),
        cmocka_unit_test_teardown(test_on_unit_calibration_through_holding_registers, free_master),
        cmocka_unit_test_teardown(test_raw_ring_is_idempotent, free_master),
        cmocka_unit_test_teardown(test_bad_requests_get_exceptions, free_master),
        cmocka_unit_test_teardown(test_fault_dead_unit_costs_one_timeout, free_master),
        cmocka_unit_test_teardown(test_fault_late_reply, free_master),
        cmocka_unit_test_teardown(test_fault_corrupted_crc, free_master),
        cmocka_unit_test_teardown(test_fault_reply_from_wrong_address, free_master),
        cmocka_unit_test_teardown(test_fault_exception_busy, free_master),
        cmocka_unit_test_teardown(test_fault_stuck_values, free_master),
        cmocka_unit_test_teardown(test_fault_saturation, free_master),
        cmocka_unit_test_teardown(test_trigger_mode_acquires_only_on_threshold, free_master),
        cmocka_unit_test_teardown(test_temperature_follows_the_profile, free_master),
        cmocka_unit_test(test_mbpoll_reads_identity_and_window),
        cmocka_unit_test_teardown(test_fault_restart, free_master),
        cmocka_unit_test(test_bad_scenarios_name_file_and_line),
    };

    return cmocka_run_group_tests(tests, group_setup, group_teardown);
}
