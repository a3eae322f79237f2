/* SPDX-License-Identifier: MIT */
/*
 * What waits in memory for the outbox (gateway/gw_pending.c), without
 * SQLite: the cap's priority of docs/gateway.md, Durability. Room is made
 * raw first, then status, then the oldest results, never from what is worth
 * more than the newcomer (raw never pushes out a result); alarms are never
 * dropped; a call dropped for room leaves its unit state in its place; the
 * order of what stays is the order it came in, and what comes after a drop
 * goes at the end.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <cmocka.h>

#include "gw_pending.h"
#include "host_log.h"

static char payload[1000];

/* One message of this kind, its topic naming it (e.g. "r3"). */
static int add(struct gw_pending *q, int kind, const char *name, const char *unit,
               const struct gw_unit_persist *st)
{
    struct gw_put m = {kind, 1, 0, name, payload, sizeof(payload), 0};

    return gw_pending_add(q, &m, 1, unit, st);
}

static size_t one_size(void)
{
    struct gw_put m = {GW_KIND_RESULT, 1, 0, "r1", payload, sizeof(payload), 0};

    return gw_pending_size(&m, 1, NULL, NULL);
}

/* The calls as "name name ...", a state-only call as "(UNIT)". */
static const char *order(const struct gw_pending *q)
{
    static char buf[512];
    const struct gw_pending_call *p;
    size_t len = 0;

    buf[0] = '\0';
    for (p = q->head; p != NULL; p = p->next)
        len += (size_t)snprintf(buf + len, sizeof(buf) - len, "%s%s%s%s", len ? " " : "",
                                p->n > 0 ? p->msgs[0].topic : "(",
                                p->n > 0 ? "" : p->unit, p->n > 0 ? "" : ")");
    return buf;
}

static void test_priority_of_the_cap(void **state)
{
    struct gw_pending q;
    size_t one = one_size();

    (void)state;
    memset(payload, 'p', sizeof(payload));
    gw_pending_init(&q, 6 * one); /* room for six calls of one message */
    assert_int_equal(add(&q, GW_KIND_RESULT, "r1", NULL, NULL), 0);
    assert_int_equal(add(&q, GW_KIND_RAW, "w1", NULL, NULL), 0);
    assert_int_equal(add(&q, GW_KIND_STATUS, "s1", NULL, NULL), 0);
    assert_int_equal(add(&q, GW_KIND_RAW, "w2", NULL, NULL), 0);
    assert_int_equal(add(&q, GW_KIND_ALARM, "a1", NULL, NULL), 0);
    assert_int_equal(add(&q, GW_KIND_RESULT, "r2", NULL, NULL), 0);
    assert_int_equal(q.bytes, 6 * one);
    /* full: a result drops the oldest raw, then the next */
    assert_int_equal(add(&q, GW_KIND_RESULT, "r3", NULL, NULL), 0);
    assert_string_equal(order(&q), "r1 s1 w2 a1 r2 r3");
    assert_int_equal(add(&q, GW_KIND_RESULT, "r4", NULL, NULL), 0);
    assert_string_equal(order(&q), "r1 s1 a1 r2 r3 r4");
    assert_int_equal(q.dropped[GW_KIND_RAW], 2);
    /* no raw left: a raw pushes out nothing worth more; status goes for a result */
    assert_int_equal(add(&q, GW_KIND_RAW, "w3", NULL, NULL), -1);
    assert_int_equal(add(&q, GW_KIND_RESULT, "r5", NULL, NULL), 0);
    assert_string_equal(order(&q), "r1 a1 r2 r3 r4 r5");
    assert_int_equal(q.dropped[GW_KIND_STATUS], 1);
    /* a status cannot push out a result; an alarm takes the oldest result */
    assert_int_equal(add(&q, GW_KIND_STATUS, "s2", NULL, NULL), -1);
    assert_int_equal(add(&q, GW_KIND_ALARM, "a2", NULL, NULL), 0);
    assert_string_equal(order(&q), "a1 r2 r3 r4 r5 a2");
    assert_int_equal(q.dropped[GW_KIND_RESULT], 1);
    /* alarms push out the oldest results, one each, until only alarms are left */
    assert_int_equal(add(&q, GW_KIND_ALARM, "a3", NULL, NULL), 0);
    assert_string_equal(order(&q), "a1 r3 r4 r5 a2 a3");
    assert_int_equal(add(&q, GW_KIND_ALARM, "a4", NULL, NULL), 0);
    assert_int_equal(add(&q, GW_KIND_ALARM, "a5", NULL, NULL), 0);
    assert_int_equal(add(&q, GW_KIND_ALARM, "a6", NULL, NULL), 0);
    assert_string_equal(order(&q), "a1 a2 a3 a4 a5 a6");
    assert_int_equal(q.dropped[GW_KIND_RESULT], 5);
    /* then nothing is dropped for another alarm: it is refused */
    assert_int_equal(add(&q, GW_KIND_ALARM, "a7", NULL, NULL), -1);
    assert_string_equal(order(&q), "a1 a2 a3 a4 a5 a6");
    assert_true(q.bytes <= q.max);
    gw_pending_take(&q, NULL);
    assert_null(q.head);
    assert_int_equal(q.bytes, 0);
    /* the queue takes calls again after it is emptied */
    assert_int_equal(add(&q, GW_KIND_RESULT, "r9", NULL, NULL), 0);
    assert_string_equal(order(&q), "r9");
    gw_pending_take(&q, NULL);
}

/* A dropped call's unit state stays in its place: the unit's sequence
 * number and baseline must reach the file with the calls after it. */
static void test_dropped_call_leaves_its_unit_state(void **state)
{
    struct gw_pending q;
    struct gw_unit_persist st;
    size_t one = one_size();
    const struct gw_pending_call *p;

    (void)state;
    memset(&st, 0, sizeof(st));
    st.seq = 41;
    /* three calls and a unit state alone */
    gw_pending_init(&q, 3 * one + sizeof(struct gw_pending_call) + 16);
    assert_int_equal(add(&q, GW_KIND_RAW, "w1", "U", &st), 0);
    assert_int_equal(add(&q, GW_KIND_RESULT, "r1", NULL, NULL), 0);
    assert_int_equal(add(&q, GW_KIND_RESULT, "r2", NULL, NULL), 0);
    assert_int_equal(add(&q, GW_KIND_RESULT, "r3", NULL, NULL), 0);
    assert_string_equal(order(&q), "(U) r1 r2 r3");
    p = q.head;
    assert_int_equal(p->n, 0);
    assert_int_equal(p->state.seq, 41);
    assert_int_equal(q.dropped[GW_KIND_RAW], 1);
    /* the state alone is kept like an alarm: results do not push it out */
    assert_int_equal(add(&q, GW_KIND_RESULT, "r4", NULL, NULL), 0);
    assert_string_equal(order(&q), "(U) r2 r3 r4");
    gw_pending_take(&q, q.head->next); /* the state written: it leaves */
    assert_string_equal(order(&q), "r2 r3 r4");
    gw_pending_take(&q, NULL);
    assert_int_equal(q.bytes, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_priority_of_the_cap),
        cmocka_unit_test(test_dropped_call_leaves_its_unit_state),
    };

    host_log_open("test", 0, LOG_ERR);
    return cmocka_run_group_tests(tests, NULL, NULL);
}
