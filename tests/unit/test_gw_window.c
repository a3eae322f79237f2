/* SPDX-License-Identifier: MIT */
/*
 * The gateway's refusal of a window no sensor can give
 * (gw_window_implausible, gateway/gw_poll.c): a mean or a spread beyond 1.5
 * times the unit's full scale (±2 g when the identity gives none), a count
 * outside 1..65535, a temperature outside −60..150 °C. Each limit tried on
 * both sides, with the reason said.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "gw_poll.h"
#include "smamid/regmap.h"

static struct smamid_reg_window level(void)
{
    struct smamid_reg_window w;

    memset(&w, 0, sizeof(w));
    w.seq = 7;
    w.mean_ug[2] = 1000000;
    w.std_ug_q8[0] = w.std_ug_q8[1] = w.std_ug_q8[2] = 100 * 256;
    w.count = 40;
    w.temp_mdegc = 21500;
    return w;
}

static void test_limits(void **state)
{
    struct smamid_reg_window w;
    char why[128];

    (void)state;
    w = level();
    assert_int_equal(gw_window_implausible(2, &w, why, sizeof(why)), 0);
    /* ±2 g: 1.5 × 2 g = 3 g is still a reading, 3 g and a µg is not */
    w.mean_ug[0] = -3000000;
    assert_int_equal(gw_window_implausible(2, &w, why, sizeof(why)), 0);
    w.mean_ug[0] = -3000001;
    assert_int_equal(gw_window_implausible(2, &w, why, sizeof(why)), 1);
    assert_string_equal(why, "implausible window: x mean -3.000 g, beyond the ±2 g range");
    /* the same on a 16 g part is a reading; no full scale given is ±2 g */
    assert_int_equal(gw_window_implausible(16, &w, why, sizeof(why)), 0);
    assert_int_equal(gw_window_implausible(0, &w, why, sizeof(why)), 1);
    w = level();
    w.std_ug_q8[1] = 3000000u * 256u; /* a spread of 3 g on a 2 g part: still a reading */
    assert_int_equal(gw_window_implausible(2, &w, why, sizeof(why)), 0);
    w.std_ug_q8[1] = 3000001u * 256u;
    assert_int_equal(gw_window_implausible(2, &w, why, sizeof(why)), 1);
    assert_string_equal(why, "implausible window: y spread 3.000 g, beyond the ±2 g range");
    w = level();
    w.count = 0;
    assert_int_equal(gw_window_implausible(2, &w, why, sizeof(why)), 1);
    assert_string_equal(why, "implausible window: 0 samples (1..65535)");
    w.count = 65536;
    assert_int_equal(gw_window_implausible(2, &w, why, sizeof(why)), 1);
    w.count = 65535;
    assert_int_equal(gw_window_implausible(2, &w, why, sizeof(why)), 0);
    w = level();
    w.temp_mdegc = 150001;
    assert_int_equal(gw_window_implausible(2, &w, why, sizeof(why)), 1);
    assert_string_equal(why, "implausible window: 150.0 °C");
    w.temp_mdegc = 150000;
    assert_int_equal(gw_window_implausible(2, &w, why, sizeof(why)), 0);
    w.temp_mdegc = -60001;
    assert_int_equal(gw_window_implausible(2, &w, why, sizeof(why)), 1);
    w.temp_mdegc = -60000;
    assert_int_equal(gw_window_implausible(2, &w, why, sizeof(why)), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_limits),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
