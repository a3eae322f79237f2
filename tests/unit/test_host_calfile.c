/* SPDX-License-Identifier: MIT */
/*
 * The calibration file the field tool writes and the gateway reads
 * (host/host_calfile.c, docs/calibration-file.md): every key into its field
 * (°C into m°C, the cross-axis matrix into Q2.30: round(x · 2^30)), a file
 * written and read back unchanged, and each bad file refused with its line.
 */
#define _POSIX_C_SOURCE 200809L
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <cmocka.h>

#include "textfile.h"

#include "host_calfile.h"

static char path[TEXTFILE_PATH_MAX];

static const char *write_file(const char *text)
{
    return textfile_write(path, "/tmp/smamid-cal", text);
}

static const char multi[] =
    "[calibration]\nformat = 1\nunit = FU28\nref_temp_c = 20.000\n"
    "temp_range_c = 10.000 30.5\nbias_ug = 87633 124911 -99384\n"
    "scale_ppb = 2104368 -3666453 2588571\n"
    "cross = 1.0 -0.1875 0.0 0.0 1.0 -0.125 0.0 0.0 0.75\n"
    "bias_tc_ng_per_c = 100 -200 300\nscale_tc_ppb_per_c = -450000 -450000 -450000\n";

static void check_multi(const struct smamid_cal *c)
{
    assert_int_equal(c->axis[0].bias_ug, 87633);
    assert_int_equal(c->axis[2].bias_ug, -99384);
    assert_int_equal(c->axis[1].scale_ppb, -3666453);
    assert_int_equal(c->axis[2].bias_tc_ng_per_degc, 300);
    assert_int_equal(c->axis[0].scale_tc_ppb_per_degc, -450000);
    assert_int_equal(c->ref_temp_mdegc, 20000);
    assert_int_equal(c->temp_min_mdegc, 10000);
    assert_int_equal(c->temp_max_mdegc, 30500);
    /* Q2.30 of exact binary fractions: 1 = 2^30, −0.1875 = −3·2^26, 0.75 = 3·2^28 */
    assert_int_equal(c->cross_q30[0][0], 1 << 30);
    assert_int_equal(c->cross_q30[0][1], -(3 << 26));
    assert_int_equal(c->cross_q30[1][2], -(1 << 27));
    assert_int_equal(c->cross_q30[2][2], 3 << 28);
    assert_int_equal(c->cross_q30[2][0], 0);
    assert_int_equal(c->flags, SMAMID_CAL_HAS_CROSS | SMAMID_CAL_HAS_THERMAL);
}

static void test_load_and_back(void **state)
{
    struct smamid_cal c, again;
    char err[512] = "", out[80];

    (void)state;
    assert_int_equal(host_calfile_load(write_file(multi), &c, err, sizeof(err)), 0);
    unlink(path);
    check_multi(&c);
    /* written (aside, then renamed into place) and read back: the same */
    snprintf(out, sizeof(out), "/tmp/smamid-cal-out.%ld.cal", (long)getpid());
    assert_int_equal(host_calfile_write(out, &c, "FU28", "multi-position", err, sizeof(err)), 0);
    assert_int_equal(host_calfile_load(out, &again, err, sizeof(err)), 0);
    unlink(out);
    check_multi(&again);
    assert_memory_equal(&c, &again, sizeof(c));
}

/* without cross or thermal terms: the identity's, and no flag says otherwise */
static void test_six_position_file(void **state)
{
    struct smamid_cal c;
    char err[512] = "";

    (void)state;
    assert_int_equal(host_calfile_load(write_file("[calibration]\nformat = 1\n"
                                                  "bias_ug = 1 2 3\nscale_ppb = 4 5 6\n"),
                                       &c, err, sizeof(err)),
                     0);
    unlink(path);
    assert_int_equal(c.axis[1].bias_ug, 2);
    assert_int_equal(c.axis[2].scale_ppb, 6);
    assert_int_equal(c.axis[0].bias_tc_ng_per_degc, 0);
    assert_int_equal(c.cross_q30[1][1], 1 << 30);
    assert_int_equal(c.cross_q30[0][1], 0);
    assert_int_equal(c.flags, 0);
}

static void test_bad_files(void **state)
{
    static const struct {
        const char *text, *want;
    } bad[] = {
        {"[calibration]\nformat = 2\n", ":2: format = 2: this gateway reads format 1"},
        {"[gateway]\nformat = 1\n", ":2: [gateway]: expected [calibration]"},
        {"[calibration]\nformat = 1\nbias_ug = 1 2\n", ":3: bias_ug = 1 2: three numbers"},
        {"[calibration]\nformat = 1\nbias_ug = 1 2 3e10\n", ":3: bias_ug = 1 2 3e10: three "
                                                             "integers within ±2e9"},
        {"[calibration]\nformat = 1\nref_temp_c = 300\n", ":3: ref_temp_c = 300: °C, −200..200"},
        {"[calibration]\nformat = 1\ntemp_range_c = 30 10\n", ":3: temp_range_c = 30 10: MIN MAX"},
        {"[calibration]\nformat = 1\ncross = 1 0 0 0 1 0 0 0\n", ":3: cross = 1 0 0 0 1 0 0 0: "
                                                                 "nine numbers, row-major"},
        {"[calibration]\nformat = 1\ngain = 1\n", ":3: unknown key \"gain\""},
        {"[calibration]\nformat = 1\nbias_ug = 0 0 0\n", ": format, bias_ug and scale_ppb are "
                                                          "required"},
        /* a cross diagonal of 0.4 is read, then the library's checks refuse it */
        {"[calibration]\nformat = 1\nbias_ug = 0 0 0\nscale_ppb = 0 0 0\n"
         "cross = 0.4 0 0 0 1 0 0 0 1\n",
         "cross diagonal 0.5..1.5"},
        {"[calibration]\nformat = 1\nbias_ug = 0 0 0\nscale_ppb = 0 0 0\n"
         "cross = 1 0.3 0 0 1 0 0 0 1\n",
         "off-diagonal within ±0.25"},
        {"[calibration]\nformat = 1\nbias_ug = 0 0 0\nscale_ppb = 0 -600000000 0\n",
         "scale above −5e8 and below 1e9 ppb"},
    };
    size_t k;

    (void)state;
    for (k = 0; k < sizeof(bad) / sizeof(bad[0]); k++) {
        struct smamid_cal c;
        char err[512] = "";

        if (host_calfile_load(write_file(bad[k].text), &c, err, sizeof(err)) != -1)
            fail_msg("case %zu: taken, want \"%s\"", k, bad[k].want);
        unlink(path);
        if (strncmp(err, "/tmp/smamid-cal.", 16) != 0 || strstr(err, bad[k].want) == NULL)
            fail_msg("case %zu: \"%s\", want \"%s\"", k, err, bad[k].want);
    }
}

/* a calibration the library refuses is never written */
static void test_write_refuses_a_bad_one(void **state)
{
    struct smamid_cal c;
    char err[512] = "", out[80];

    (void)state;
    assert_int_equal(smamid_cal_identity(&c), 0);
    c.cross_q30[0][0] = 0; /* a diagonal of 0 */
    snprintf(out, sizeof(out), "/tmp/smamid-cal-bad.%ld.cal", (long)getpid());
    assert_int_equal(host_calfile_write(out, &c, NULL, NULL, err, sizeof(err)), -1);
    assert_non_null(strstr(err, "fails its checks"));
    assert_int_equal(access(out, F_OK), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_load_and_back),
        cmocka_unit_test(test_six_position_file),
        cmocka_unit_test(test_bad_files),
        cmocka_unit_test(test_write_refuses_a_bad_one),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
