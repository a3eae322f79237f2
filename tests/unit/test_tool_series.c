/* SPDX-License-Identifier: MIT */
/*
 * The field tool's recording reader (tools/smamid/tool_series.c) on files
 * written here: the header's keys, counts and g converted, the samples lost
 * by seq, the rate from the header or from t_s, the first sample's UTC time,
 * and each error with its file and line. Expected values from the
 * definitions: a count of a 1024 LSb/g part is 1e6/1024 µg (64 counts are
 * 62 500 µg exactly), the seqs missing between two read are lost, and the
 * UTC times from Python's calendar.timegm.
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

#include "tool.h"

static char path[TEXTFILE_PATH_MAX];

static const char *write_file(const char *text)
{
    return textfile_write(path, "/tmp/smamid-series", text);
}

static int read_text(const char *text, struct tool_series *s, char *err, size_t n)
{
    int rc = tool_series_read(write_file(text), s, err, n);

    unlink(path);
    return rc;
}

static void test_counts_header_and_lost_samples(void **state)
{
    struct tool_series s;
    char err[256] = "";

    (void)state;
    assert_int_equal(read_text("# smamid recording\n# serial = 42\n# address = 3\n"
                               "# sample_rate_hz = 40\n# sens_lsb_per_g = 1024\n"
                               "# start_utc = 2026-12-24T10:30:00Z\n"
                               "seq,x,y,z,temp_c\n"
                               "100,64,-512,1024,21.5\n101,64,-512,1024,21.5\n"
                               "104,128,0,1024,21.625\n105,128,0,-1024,-3\n",
                               &s, err, sizeof(err)),
                     0);
    assert_int_equal(s.n, 4);
    assert_string_equal(s.unit_name, "serial-42");
    assert_int_equal(s.address, 3);
    assert_true(s.has_start);
    assert_true(s.start_unix == 1798108200LL); /* calendar.timegm((2026,12,24,10,30,0)) */
    assert_true(s.rate_hz == 40);
    /* 102 and 103 never came: two lost, in one gap */
    assert_int_equal(s.lost, 2);
    assert_int_equal(s.gaps, 1);
    /* the time from seq and the rate: seq 104 is 4 periods after 100 */
    assert_true(s.t_s[2] == 0.1);
    assert_int_equal(s.ug[0][0], 62500);
    assert_int_equal(s.ug[0][1], -500000);
    assert_int_equal(s.ug[0][2], 1000000);
    assert_int_equal(s.ug[3][2], -1000000);
    assert_int_equal(s.temp_mdegc[2], 21625);
    assert_int_equal(s.temp_mdegc[3], -3000);
    assert_int_equal(s.sens[0], 1024);
    assert_true(s.step_ug[1] == 1e6 / 1024);
    tool_series_free(&s);
}

static void test_g_and_rate_from_t(void **state)
{
    struct tool_series s;
    char err[256] = "";

    (void)state;
    /* samples in g, 10 ms apart by their clock: 100 Hz, nothing quantized */
    assert_int_equal(read_text("# unit = g\nt_s,x,y,z,other\n"
                               "0.00,0.5,0,0.866,7\n0.01,0.5,0,0.866,7\n0.02,0.5,0,0.866,7\n"
                               "0.03,0.5,0,0.866,7\n0.04,-0.25,0.001,0.968,7\n",
                               &s, err, sizeof(err)),
                     0);
    assert_int_equal(s.n, 5);
    assert_true(s.rate_hz > 99.999 && s.rate_hz < 100.001);
    assert_int_equal(s.sens[0], 0);
    assert_int_equal(s.ug[0][0], 500000);
    assert_int_equal(s.ug[4][0], -250000);
    assert_int_equal(s.ug[4][1], 1000);
    assert_int_equal(s.ug[0][2], 866000);
    assert_false(s.has_start);
    assert_string_equal(s.unit_name, "");
    tool_series_free(&s);
    /* m/s² over the standard g; an unsigned ADC's zero taken off first */
    assert_int_equal(read_text("# unit = m/s2\n# sample_rate_hz = 10\nx,y,z\n"
                               "9.80665,0,-4.903325\n",
                               &s, err, sizeof(err)),
                     0);
    assert_int_equal(s.ug[0][0], 1000000);
    assert_int_equal(s.ug[0][2], -500000);
    tool_series_free(&s);
    assert_int_equal(read_text("# sens_lsb_per_g = 1024\n# offset_counts = 32768\n"
                               "# sample_rate_hz = 10\nx,y,z\n33792,32768,32704\n",
                               &s, err, sizeof(err)),
                     0);
    assert_int_equal(s.ug[0][0], 1000000);
    assert_int_equal(s.ug[0][1], 0);
    assert_int_equal(s.ug[0][2], -62500);
    tool_series_free(&s);
}

/* each bad file refused with its path, the line and what is wrong */
static void test_errors_name_the_line(void **state)
{
    static const struct {
        const char *text, *want;
    } bad[] = {
        {"# start_utc = 2026-12-24 10:30:00\n# unit = g\n# sample_rate_hz = 1\nx,y,z\n0,0,1\n",
         ":1: start_utc = 2026-12-24 10:30:00: the first sample's time, UTC, as "
         "2026-12-24T10:30:00Z"},
        {"# start_utc = 2026-13-01T00:00:00Z\n", ":1: start_utc = 2026-13-01T00:00:00Z"},
        {"# unit = furlongs\n", ":1: unit = furlongs: counts, g or m/s2"},
        {"# sample_rate_hz = 10\nx,y,z\n1,2,3\n", "samples in counts need # sens_lsb_per_g"},
        {"# sens_lsb_per_g = 1024\n# sample_rate_hz = 10\nseq,x,y,z\n5,0,0,1024\n4,0,0,1024\n",
         ":5: seq does not increase"},
        {"# unit = g\nt_s,x,y,z\n0,0,0,1\n0.1,0,zero,1\n", ":4: \"zero\" is not a number"},
        {"# unit = g\n# sample_rate_hz = 10\nx,y,z\n0,0\n", ":4: fewer values than columns"},
        {"# sens_lsb_per_g = 1024\n# sample_rate_hz = 10\nx,y,z\n0.5,0,1024\n",
         ":4: x: whole counts"},
        {"# serial = 4294967296\n", ":1: serial = 4294967296: 0..4294967295"},
    };
    size_t k;

    (void)state;
    for (k = 0; k < sizeof(bad) / sizeof(bad[0]); k++) {
        struct tool_series s;
        char err[256] = "";

        assert_int_equal(read_text(bad[k].text, &s, err, sizeof(err)), -1);
        if (strstr(err, bad[k].want) == NULL || strncmp(err, "/tmp/smamid-series.", 19) != 0)
            fail_msg("case %zu: \"%s\", want \"%s\"", k, err, bad[k].want);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_counts_header_and_lost_samples),
        cmocka_unit_test(test_g_and_rate_from_t),
        cmocka_unit_test(test_errors_name_the_line),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
