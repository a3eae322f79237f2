/* SPDX-License-Identifier: MIT */
/*
 * The gateway's alarm evaluator (gateway/gw_alarm.c) as docs/gateway.md,
 * Alarms, states it, on a real SQLite outbox: a level is raised at its
 * threshold after its raise hold on the unit's clock (the uptime of each
 * window), a jump past two levels is one event, a level clears below its
 * threshold less its hysteresis (a tenth of the threshold by default); each
 * transition is one event with its own seq, stored with the retained state
 * and the levels it reaches in one transaction; after a restart each alarm
 * resumes at its stored level without an event, and a later clear is an
 * event like any other. The values are the configuration's (gon).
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

#include "gw_alarm.h"
#include "gw_config.h"
#include "gw_gateway.h"
#include "gw_store.h"
#include "host_log.h"

static char cfg_path[TEXTFILE_PATH_MAX], dir[64], store_path[128];
static struct gw_config cfg;
static struct gw_unit_rt u;
static struct gw_bus_rt bus;
static struct gw_store *store;
static int64_t after_id; /* the last alarm message read */

/* change_x: 0.5 gon at once, 1.0 gon after 60 s (hysteresis 0.05 each);
 * change_y: 0.5 and 1.0 gon, no hold */
static const char ini[] =
    "[gateway]\nsite = s1\nid = gw1\n[mqtt]\nuri = tcp://127.0.0.1:1883\n"
    "[store]\npath = /tmp/smamid-gwalarm-unused.sqlite\n"
    "[bus b1]\ndevice = /dev/null\n[unit A]\nbus = b1\naddress = 1\n"
    "[alarms]\nchange_x = 0.5 1.0/0.05/60\nchange_y = 0.5 1.0\n";

static void start_unit(void)
{
    memset(&u, 0, sizeof(u));
    u.cfg = &cfg;
    u.ucfg = &cfg.unit[0];
    assert_int_equal(gw_store_unit_load(store, "A", &u.persist), 0); /* as the gateway starts it */
    assert_int_equal(gw_alarm_start(&u), 0);
    assert_non_null(u.alarm);
}

/* One window at uptime_s with these changes (gon, in µgon); the events it
 * stored (1 when any). */
static int window(uint32_t uptime_s, int32_t x_ugon, int32_t y_ugon)
{
    struct gw_alarm_obs obs;
    cJSON *result = cJSON_CreateObject();
    int stored;

    memset(&obs, 0, sizeof(obs));
    obs.have_change = 1;
    obs.change_ugon[0] = x_ugon;
    obs.change_ugon[1] = y_ugon;
    obs.acc_ug[2] = 1000000;
    obs.temp_mdegc = 20000;
    obs.window_seq = uptime_s / 10;
    obs.end_uptime_ms = uptime_s * 1000;
    gw_alarm_window(&u, &obs, result);
    cJSON_Delete(result);
    stored = gw_alarm_commit(&bus, &u, 1700000000000LL + uptime_s * 1000LL);
    return stored;
}

/* The alarm messages stored since the last call: events, then the state. */
static int next_alarms(struct gw_msg *m, int max)
{
    int n = gw_store_fetch_alarms(store, after_id, m, max);

    if (n > 0)
        after_id = m[n - 1].id;
    return n;
}

static void assert_has(const struct gw_msg *m, const char *text)
{
    if (strstr(m->payload, text) == NULL)
        fail_msg("%s has no %s: %s", m->topic, text, m->payload);
}

static void free_all(struct gw_msg *m, int n)
{
    int i;

    for (i = 0; i < n; i++)
        free(m[i].payload);
}

static void test_levels_holds_hysteresis_and_resume(void **state)
{
    struct gw_msg m[8];
    char err[512] = "";
    int n;

    (void)state;
    textfile_write(cfg_path, "/tmp/smamid-gwalarm", ini);
    assert_int_equal(gw_config_load(cfg_path, &cfg, err, sizeof(err)), 0);
    unlink(cfg_path);
    snprintf(dir, sizeof(dir), "/tmp/smamid-gwalarm.XXXXXX");
    assert_non_null(mkdtemp(dir));
    snprintf(store_path, sizeof(store_path), "%s/outbox.sqlite", dir);
    assert_int_equal(gw_store_open(store_path, 10, &store, err, sizeof(err)), 0);
    bus.cfg = &cfg;
    bus.store = store;
    start_unit();

    /* below every threshold: nothing */
    assert_int_equal(window(10, 300000, 0), 0);
    assert_int_equal(next_alarms(m, 8), 0);
    /* x at 0.6 gon: level 1 at once; y jumps to 1.5 gon: 0 -> 2, one event */
    assert_int_equal(window(20, 600000, 1500000), 1);
    n = next_alarms(m, 8);
    assert_int_equal(n, 3); /* two events, then the retained state */
    assert_string_equal(m[0].topic, "smamid/v1/s1/A/alarm/event");
    assert_has(&m[0], "\"seq\":1");
    assert_has(&m[0], "\"quantity\":\"change_x\"");
    assert_has(&m[0], "\"kind\":\"raise\"");
    assert_has(&m[0], "\"from\":{\"level\":0");
    assert_has(&m[0], "\"to\":{\"level\":1");
    assert_has(&m[0], "\"value\":0.6,");
    assert_has(&m[0], "\"threshold\":0.5,");
    assert_has(&m[1], "\"seq\":2");
    assert_has(&m[1], "\"quantity\":\"change_y\"");
    assert_has(&m[1], "\"from\":{\"level\":0");
    assert_has(&m[1], "\"to\":{\"level\":2");
    assert_has(&m[1], "\"threshold\":1,");
    assert_string_equal(m[2].topic, "smamid/v1/s1/A/alarm");
    assert_int_equal(m[2].retain, 1);
    assert_has(&m[2], "\"level\":2"); /* the top level raised */
    free_all(m, n);
    /* x at 1.2 gon from 30 s: level 2 waits for its 60 s hold */
    assert_int_equal(window(30, 1200000, 1500000), 0);
    assert_int_equal(window(60, 1200000, 1500000), 0);
    assert_int_equal(window(80, 1200000, 1500000), 0); /* 50 s: not yet */
    assert_int_equal(window(90, 1200000, 1500000), 1); /* 60 s */
    n = next_alarms(m, 8);
    assert_int_equal(n, 2);
    assert_has(&m[0], "\"seq\":3");
    assert_has(&m[0], "\"from\":{\"level\":1");
    assert_has(&m[0], "\"to\":{\"level\":2");
    free_all(m, n);

    /* a restart: the levels and the event numbers come back from the
     * store, and no event is raised again */
    gw_alarm_stop(&u);
    start_unit();
    assert_int_equal(u.persist.alarm_seq, 3);
    assert_int_equal(window(100, 1200000, 1500000), 0);
    assert_int_equal(next_alarms(m, 8), 0);
    /* x falls to 0.96, above level 2's clear (1.0 - 0.05): held; y to 0.47,
     * below 0.95 but above level 1's 0.45: 2 -> 1 */
    assert_int_equal(window(110, 960000, 470000), 1);
    n = next_alarms(m, 8);
    assert_int_equal(n, 2);
    assert_has(&m[0], "\"seq\":4");
    assert_has(&m[0], "\"quantity\":\"change_y\"");
    assert_has(&m[0], "\"kind\":\"clear\"");
    assert_has(&m[0], "\"from\":{\"level\":2");
    assert_has(&m[0], "\"to\":{\"level\":1");
    free_all(m, n);
    /* both to 0.44, below 0.45: x falls 2 -> 0 in one event, y 1 -> 0 */
    assert_int_equal(window(120, 440000, 440000), 1);
    n = next_alarms(m, 8);
    assert_int_equal(n, 3);
    assert_has(&m[0], "\"quantity\":\"change_x\"");
    assert_has(&m[0], "\"from\":{\"level\":2");
    assert_has(&m[0], "\"to\":{\"level\":0");
    assert_has(&m[1], "\"quantity\":\"change_y\"");
    assert_has(&m[1], "\"to\":{\"level\":0");
    assert_has(&m[2], "\"level\":0");
    free_all(m, n);

    gw_alarm_stop(&u);
    gw_store_close(store);
    {
        char cmd[100];

        snprintf(cmd, sizeof(cmd), "rm -rf %s", dir);
        assert_int_equal(system(cmd), 0);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_levels_holds_hysteresis_and_resume),
    };

    host_log_open("test", 0, LOG_ERR);
    return cmocka_run_group_tests(tests, NULL, NULL);
}
