/* SPDX-License-Identifier: MIT */
/*
 * The command topic's parser (gateway/gw_command.c, docs/gateway.md,
 * Commands): which units a reset names, the event told to the centre for
 * every accepted command (its keys as docs/schemas/command-event.schema.json
 * gives them), and what is no command: nothing reset, no event.
 */
#define _POSIX_C_SOURCE 200809L
#include <setjmp.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <cmocka.h>
#include <cjson/cJSON.h>

#include "textfile.h"

#include "gw_command.h"
#include "gw_config.h"
#include "host_log.h"

static struct gw_config cfg;
static struct gw_unit_rt units[GW_MAX_UNITS];

static int setup(void **state)
{
    char path[TEXTFILE_PATH_MAX], err[512];
    int rc;

    (void)state;
    host_log_open("test", 0, LOG_EMERG); /* the parser's own lines are not under test */
    textfile_write(path, "/tmp/smamid-gwcmd",
                   "[gateway]\nsite = s1\nid = gw1\n[mqtt]\nuri = tcp://127.0.0.1:1883\n"
                   "[store]\npath = /tmp/smamid-gwcmd-outbox.sqlite\n"
                   "[bus b1]\ndevice = /dev/null\n"
                   "[unit A]\nbus = b1\naddress = 1\n[unit B]\nbus = b1\naddress = 2\n"
                   "[unit C]\nbus = b1\naddress = 3\n");
    rc = gw_config_load(path, &cfg, err, sizeof(err));
    unlink(path);
    return rc;
}

static void clear(void)
{
    int i;

    for (i = 0; i < GW_MAX_UNITS; i++)
        atomic_store(&units[i].reset_baseline, 0);
}

static int resets(int i)
{
    return atomic_load(&units[i].reset_baseline);
}

/* The event's keys, and its list of units as one string "A,B" */
static cJSON *event_of(const char *json, char *names, size_t n)
{
    cJSON *o = cJSON_Parse(json), *u, *e;
    size_t at = 0;

    assert_non_null(o);
    assert_string_equal(cJSON_GetObjectItem(o, "schema")->valuestring, "smamid/v1/command-event");
    assert_string_equal(cJSON_GetObjectItem(o, "site")->valuestring, "s1");
    assert_string_equal(cJSON_GetObjectItem(o, "gateway")->valuestring, "gw1");
    assert_string_equal(cJSON_GetObjectItem(o, "action")->valuestring, "reset_baseline");
    assert_true(cJSON_IsString(cJSON_GetObjectItem(o, "time")));
    u = cJSON_GetObjectItem(o, "units");
    assert_true(cJSON_IsArray(u));
    names[0] = '\0';
    cJSON_ArrayForEach(e, u) {
        at += (size_t)snprintf(names + at, n - at, "%s%s", at ? "," : "", e->valuestring);
    }
    return o;
}

static void test_one_unit_reset_and_told(void **state)
{
    char *ev = NULL, names[64];
    cJSON *o;

    (void)state;
    clear();
    assert_int_equal(gw_command_apply(&cfg, units,
                                      "{\"unit\": \"B\", \"action\": \"reset_baseline\", "
                                      "\"by\": \"centre-1\"}",
                                      1766534400123, &ev),
                     1);
    assert_int_equal(resets(0), 0);
    assert_int_equal(resets(1), 1);
    assert_int_equal(resets(2), 0);
    assert_non_null(ev);
    o = event_of(ev, names, sizeof(names));
    assert_string_equal(names, "B");
    assert_string_equal(cJSON_GetObjectItem(o, "unit")->valuestring, "B");
    assert_string_equal(cJSON_GetObjectItem(o, "by")->valuestring, "centre-1");
    assert_true(cJSON_GetObjectItem(o, "time_ms")->valuedouble == 1766534400123.0);
    /* 1766534400123 ms is 2025-12-24T00:00:00.123Z */
    assert_non_null(strstr(cJSON_GetObjectItem(o, "time")->valuestring, "2025-12-24T00:00:00"));
    cJSON_Delete(o);
    cJSON_free(ev);
}

/* "*" names every unit, in the configuration's order; a name no unit has
 * resets nothing but is told all the same (the centre sees it was asked) */
static void test_every_unit_and_none(void **state)
{
    char *ev = NULL, names[64];
    cJSON *o;

    (void)state;
    clear();
    assert_int_equal(gw_command_apply(&cfg, units, "{\"unit\":\"*\",\"action\":\"reset_baseline\"}",
                                      1, &ev),
                     3);
    assert_true(resets(0) && resets(1) && resets(2));
    o = event_of(ev, names, sizeof(names));
    assert_string_equal(names, "A,B,C");
    assert_true(cJSON_IsNull(cJSON_GetObjectItem(o, "by")));
    cJSON_Delete(o);
    cJSON_free(ev);

    clear();
    assert_int_equal(gw_command_apply(&cfg, units, "{\"unit\":\"Z\",\"action\":\"reset_baseline\"}",
                                      1, &ev),
                     0);
    assert_true(!resets(0) && !resets(1) && !resets(2));
    o = event_of(ev, names, sizeof(names));
    assert_string_equal(names, "");
    assert_string_equal(cJSON_GetObjectItem(o, "unit")->valuestring, "Z");
    cJSON_Delete(o);
    cJSON_free(ev);
}

/* a sender's name longer than 64 characters, or not a string, is not
 * repeated: by is null */
static void test_by_kept_only_when_short(void **state)
{
    char text[256], by[66], *ev = NULL, names[64];
    cJSON *o;

    (void)state;
    memset(by, 'x', 65);
    by[65] = '\0';
    snprintf(text, sizeof(text), "{\"unit\":\"A\",\"action\":\"reset_baseline\",\"by\":\"%s\"}", by);
    assert_int_equal(gw_command_apply(&cfg, units, text, 1, &ev), 1);
    o = event_of(ev, names, sizeof(names));
    assert_true(cJSON_IsNull(cJSON_GetObjectItem(o, "by")));
    cJSON_Delete(o);
    cJSON_free(ev);
    by[64] = '\0'; /* 64: kept */
    snprintf(text, sizeof(text), "{\"unit\":\"A\",\"action\":\"reset_baseline\",\"by\":\"%s\"}", by);
    assert_int_equal(gw_command_apply(&cfg, units, text, 1, &ev), 1);
    o = event_of(ev, names, sizeof(names));
    assert_string_equal(cJSON_GetObjectItem(o, "by")->valuestring, by);
    cJSON_Delete(o);
    cJSON_free(ev);
    assert_int_equal(gw_command_apply(&cfg, units,
                                      "{\"unit\":\"A\",\"action\":\"reset_baseline\",\"by\":7}", 1,
                                      &ev),
                     1);
    o = event_of(ev, names, sizeof(names));
    assert_true(cJSON_IsNull(cJSON_GetObjectItem(o, "by")));
    cJSON_Delete(o);
    cJSON_free(ev);
}

/* what is no command: nothing reset, no event, -1 */
static void test_no_command(void **state)
{
    static const char *const bad[] = {
        "",
        "not json",
        "[]",
        "{\"unit\": \"A\"}",
        "{\"action\": \"reset_baseline\"}",
        "{\"unit\": 1, \"action\": \"reset_baseline\"}",
        "{\"unit\": \"A\", \"action\": \"reboot\"}",
        "{\"unit\": \"A\", \"action\": \"reset_baseline\"", /* cut */
        "{\"unit\": \"A\", \"action\": \"RESET_BASELINE\"}",
    };
    size_t k;

    (void)state;
    for (k = 0; k < sizeof(bad) / sizeof(bad[0]); k++) {
        char *ev = (char *)"untouched";

        clear();
        assert_int_equal(gw_command_apply(&cfg, units, bad[k], 1, &ev), -1);
        assert_null(ev);
        assert_true(!resets(0) && !resets(1) && !resets(2));
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_one_unit_reset_and_told),
        cmocka_unit_test(test_every_unit_and_none),
        cmocka_unit_test(test_by_kept_only_when_short),
        cmocka_unit_test(test_no_command),
    };

    return cmocka_run_group_tests(tests, setup, NULL);
}
