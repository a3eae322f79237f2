/* SPDX-License-Identifier: MIT */
/*
 * The gateway's configuration (gateway/gw_config.c): a small file loaded with
 * its defaults, the whole-file checks that name the line (two units at one
 * address, a bus with no device, a unit with no address, nothing to poll),
 * and what a reload may not change while the gateway runs
 * (gw_config_fixed_change: the connection's, the topics' and the store's
 * keys; a poll interval may change).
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

#include "gw_config.h"

static char path[TEXTFILE_PATH_MAX];
static struct gw_config run, next;

static int load(const char *text, struct gw_config *cfg, char *err, size_t n)
{
    int rc;

    textfile_write(path, "/tmp/smamid-gwcfg", text);
    rc = gw_config_load(path, cfg, err, n);
    unlink(path);
    return rc;
}

#define HEAD                                                                                      \
    "[gateway]\nsite = s1\nid = gw1\n[mqtt]\nuri = tcp://127.0.0.1:1883\n"                        \
    "[store]\npath = /tmp/smamid-gwcfg-outbox.sqlite\n"

static const char good[] = HEAD "[bus b1]\ndevice = /dev/null\n"
                                "[unit A]\nbus = b1\naddress = 1\n[unit B]\nbus = b1\naddress = 2\n";

static void test_load_and_fixed_keys(void **state)
{
    char err[512] = "";

    (void)state;
    assert_int_equal(load(good, &run, err, sizeof(err)), 0);
    assert_string_equal(run.site, "s1");
    assert_string_equal(run.client_id, "smamid-s1-gw1"); /* the default: site and id */
    assert_int_equal(run.nunits, 2);
    assert_int_equal(run.nbus, 1);
    next = run;
    assert_null(gw_config_fixed_change(&run, &next));
    next.poll_interval_s = run.poll_interval_s * 2; /* taken by a reload */
    assert_null(gw_config_fixed_change(&run, &next));
    snprintf(next.site, sizeof(next.site), "s2");
    assert_string_equal(gw_config_fixed_change(&run, &next), "[gateway] site");
    next = run;
    snprintf(next.auth.username, sizeof(next.auth.username), "other");
    assert_string_equal(gw_config_fixed_change(&run, &next), "[mqtt] username");
    next = run;
    next.keepalive_s++;
    assert_string_equal(gw_config_fixed_change(&run, &next), "[mqtt] keepalive_s");
    next = run;
    next.store_max_mb++;
    assert_string_equal(gw_config_fixed_change(&run, &next), "[store] max_mb");
}

static void test_whole_file_checks(void **state)
{
    static const struct {
        const char *text, *want;
    } bad[] = {
        {HEAD "[bus b1]\ndevice = /dev/null\n[unit A]\nbus = b1\naddress = 1\n"
              "[unit B]\nbus = b1\naddress = 1\n",
         ":15: [unit B]: address 1 on bus b1 is unit A's"},
        {HEAD "[bus b1]\ndevice = /dev/null\n", ": no [unit NAME] section: nothing to poll"},
        {HEAD "[bus b1]\nbaud = 19200\n[unit A]\nbus = b1\naddress = 1\n",
         ":9: [bus b1]: device is required"},
        {HEAD "[bus b1]\ndevice = /dev/null\n[unit A]\nbus = b1\n",
         ":11: [unit A]: bus and address are required"},
    };
    size_t k;

    (void)state;
    for (k = 0; k < sizeof(bad) / sizeof(bad[0]); k++) {
        char err[512] = "";

        if (load(bad[k].text, &next, err, sizeof(err)) != -1)
            fail_msg("case %zu: taken, want \"%s\"", k, bad[k].want);
        if (strncmp(err, "/tmp/smamid-gwcfg.", 18) != 0 || strstr(err, bad[k].want) == NULL)
            fail_msg("case %zu: \"%s\", want \"%s\"", k, err, bad[k].want);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_load_and_fixed_keys),
        cmocka_unit_test(test_whole_file_checks),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
