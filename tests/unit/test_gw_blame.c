/* SPDX-License-Identifier: MIT */
/*
 * Whom a bus's lost line time is put down to (gateway/gw_poll.c, gw_blame;
 * docs/gateway.md, Polling): bytes that trail another unit's reply are that
 * unit's (held off past 50 ms of them), a whole reply from a unit that had
 * just timed out is its late one (not the asked unit's failure), and
 * nothing is put down to a unit the bus does not have, to the asked unit
 * itself, or to one that had not timed out. The host_io_info is what
 * host_modbus.c reports of an exchange; here it is written by hand.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "gw_gateway.h"
#include "gw_poll.h"
#include "host_modbus.h"

static struct gw_unit_cfg ucfg[3];
static struct gw_unit_rt unit[3];
static struct gw_bus_rt bus;

static int setup(void **state)
{
    int i;

    (void)state;
    memset(&bus, 0, sizeof(bus));
    for (i = 0; i < 3; i++) {
        memset(&unit[i], 0, sizeof(unit[i]));
        ucfg[i].address = 10 + i; /* units at 10, 11, 12 */
        unit[i].ucfg = &ucfg[i];
        bus.units[i] = &unit[i];
    }
    bus.nunits = 3;
    return 0;
}

/* an exchange nobody else took part in */
static struct host_io_info clean(void)
{
    struct host_io_info in;

    memset(&in, 0, sizeof(in));
    in.other = -1;
    in.stray_after = -1;
    in.talker = -1;
    in.line_s = 0.02;
    in.allowed_s = 0.3;
    return in;
}

static void test_nothing_to_blame(void **state)
{
    struct host_io_info in = clean();
    struct gw_blame b;

    (void)state;
    assert_int_equal(gw_blame(&bus, &unit[0], &in, &b), 0);
    assert_null(b.stray_unit);
    assert_null(b.late_unit);
}

/* bytes before the request trail unit 11's reply: its, with their time;
 * held off only past 50 ms; "drips" when it had stopped that reply short */
static void test_stray_bytes_are_the_trailing_units(void **state)
{
    struct host_io_info in = clean();
    struct gw_blame b;

    (void)state;
    in.stray = 3;
    in.stray_after = 11;
    in.stray_s = 0.004;
    assert_int_equal(gw_blame(&bus, &unit[0], &in, &b), 0);
    assert_ptr_equal(b.stray_unit, &unit[1]);
    assert_int_equal(b.stray, 3);
    assert_true(b.stray_s == 0.004);
    assert_false(b.hold_stray);
    assert_false(b.drips);
    in.stray_s = 0.051; /* past 50 ms: held off */
    in.talker = 11;
    gw_blame(&bus, &unit[0], &in, &b);
    assert_true(b.hold_stray);
    assert_true(b.drips);
    in.stray_s = 0.05; /* at 50 ms: not yet */
    gw_blame(&bus, &unit[0], &in, &b);
    assert_false(b.hold_stray);
    /* after an address the bus does not have: nobody's */
    in.stray_after = 99;
    gw_blame(&bus, &unit[0], &in, &b);
    assert_null(b.stray_unit);
    /* no byte, whatever else: nothing */
    in.stray = 0;
    in.stray_after = 11;
    gw_blame(&bus, &unit[0], &in, &b);
    assert_null(b.stray_unit);
}

/* a whole frame from unit 12, which had timed out just before: its late
 * reply, the exchange's line time against it, and the asked unit excused */
static void test_late_reply_of_a_unit_that_timed_out(void **state)
{
    struct host_io_info in = clean();
    struct gw_blame b;

    (void)state;
    in.other = 12;
    in.line_s = 0.41;
    unit[2].timed_out = 1;
    assert_int_equal(gw_blame(&bus, &unit[0], &in, &b), 1);
    assert_ptr_equal(b.late_unit, &unit[2]);
    assert_true(b.late_s == 0.41);
    /* the same frame from a unit that had not timed out: not a late reply
     * (the asked unit's protocol error stands) */
    unit[2].timed_out = 0;
    assert_int_equal(gw_blame(&bus, &unit[0], &in, &b), 0);
    assert_null(b.late_unit);
    /* a frame from the asked unit's own address is never "another's" */
    unit[0].timed_out = 1;
    in.other = 10;
    assert_int_equal(gw_blame(&bus, &unit[0], &in, &b), 0);
    assert_null(b.late_unit);
    unit[0].timed_out = 0;
    /* from an address the bus does not have */
    in.other = 77;
    assert_int_equal(gw_blame(&bus, &unit[0], &in, &b), 0);
    assert_null(b.late_unit);
}

/* both at once: the trailing bytes of one and the late reply of another */
static void test_both(void **state)
{
    struct host_io_info in = clean();
    struct gw_blame b;

    (void)state;
    in.stray = 20;
    in.stray_after = 10;
    in.stray_s = 0.2;
    in.other = 12;
    unit[2].timed_out = 1;
    assert_int_equal(gw_blame(&bus, &unit[1], &in, &b), 1);
    assert_ptr_equal(b.stray_unit, &unit[0]);
    assert_true(b.hold_stray);
    assert_ptr_equal(b.late_unit, &unit[2]);
    unit[2].timed_out = 0;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_nothing_to_blame),
        cmocka_unit_test(test_stray_bytes_are_the_trailing_units),
        cmocka_unit_test(test_late_reply_of_a_unit_that_timed_out),
        cmocka_unit_test(test_both),
    };

    return cmocka_run_group_tests(tests, setup, NULL);
}
