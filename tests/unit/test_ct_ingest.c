/* SPDX-License-Identifier: MIT */
/* The centre's checks of a message (centre/ct_ingest.c): the kinds the
 * topics give (docs/gateway.md, Topics), and a message that breaks a rule
 * the database relies on named by its field. The valid tilt is the
 * gateway's own form (gw_result.c), as docs/schemas/tilt.schema.json has it. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <cmocka.h>

#include "ct_config.h"
#include "ct_ingest.h"

static const char tilt[] =
    "{\"schema\":\"smamid/v1/tilt\",\"site\":\"s1\",\"gateway\":\"gw\",\"unit\":\"FU28\","
    "\"time_ms\":1734567890123,\"time\":\"2024-12-19T00:24:50.123Z\",\"seq\":42,"
    "\"unit_window_seq\":40,\"acc_g\":{\"x\":0.012,\"y\":-0.004,\"z\":0.99993},"
    "\"std_g\":{\"x\":0.0001,\"y\":0.0001,\"z\":0.0001},\"samples\":40,"
    "\"temperature_c\":21.5,\"method\":\"tri-axial\","
    "\"angle\":{\"gon\":0.764,\"deg\":0.6876,\"sigma_gon\":0.0021},\"change\":null,"
    "\"quality\":{\"still\":true,\"saturated\":false,\"calibrated\":true,"
    "\"temp_clamped\":false,\"missed_windows\":0}}";

static char buf[2048];

/* tilt with one piece of text replaced */
static const char *with(const char *from, const char *to)
{
    const char *at = strstr(tilt, from);

    assert_non_null(at);
    snprintf(buf, sizeof(buf), "%.*s%s%s", (int)(at - tilt), tilt, to, at + strlen(from));
    return buf;
}

static int check(const char *topic, const char *payload, struct ct_msg *m, char *why)
{
    return ct_check(topic, payload, strlen(payload), m, why, 256);
}

static void topics(void **state)
{
    struct ct_msg m;
    char why[256];

    (void)state;
    assert_int_equal(ct_topic("smamid/v1/s1/FU28/tilt", &m, why, sizeof(why)), 0);
    assert_int_equal(m.kind, CT_RESULT);
    assert_string_equal(m.site, "s1");
    assert_string_equal(m.unit, "FU28");
    assert_int_equal(ct_topic("smamid/v1/s1/FU28/alarm/event", &m, why, sizeof(why)), 0);
    assert_int_equal(m.kind, CT_ALARM_EVENT);
    assert_int_equal(ct_topic("smamid/v1/s1/FU28/alarm", &m, why, sizeof(why)), 0);
    assert_int_equal(m.kind, CT_ALARM_STATE);
    assert_int_equal(ct_topic("smamid/v1/s1/FU28/status", &m, why, sizeof(why)), 0);
    assert_int_equal(m.kind, CT_UNIT_STATUS);
    assert_int_equal(ct_topic("smamid/v1/s1/gateway/gw1/status", &m, why, sizeof(why)), 0);
    assert_int_equal(m.kind, CT_GATEWAY_STATUS);
    assert_string_equal(m.unit, "gw1");
    assert_int_equal(ct_topic("smamid/v1/s1/gateway/gw1/command/event", &m, why, sizeof(why)), 0);
    assert_int_equal(m.kind, CT_IGNORED);
    assert_int_equal(ct_topic("smamid/v1/s1/FU28/raw", &m, why, sizeof(why)), 0);
    assert_int_equal(m.kind, CT_IGNORED);
    /* not ours, or names no gateway gives */
    assert_int_equal(ct_topic("other/v1/s1/FU28/tilt", &m, why, sizeof(why)), -1);
    assert_int_equal(ct_topic("smamid/v1/s1//tilt", &m, why, sizeof(why)), -1);
    assert_int_equal(ct_topic("smamid/v1/s 1/FU28/tilt", &m, why, sizeof(why)), -1);
}

static void valid_tilt(void **state)
{
    struct ct_msg m;
    char why[256] = "";

    (void)state;
    assert_int_equal(check("smamid/v1/s1/FU28/tilt", tilt, &m, why), 0);
    assert_int_equal(m.seq, 42);
    assert_true(m.time_ms == 1734567890123);
    /* the row's columns in the results statement's order (centre/ct_db.c),
     * each the payload's value as text PostgreSQL reads back exactly */
    {
        static const char *const want[] = {
            "42",  "1734567890123", "gw",      "40",      "tri-axial", "0.76400000000000001",
            "0.68759999999999999", "0.0020999999999999999", NULL, NULL, "0.012",
            "-0.0040000000000000001", "0.99992999999999999", "21.5", "t", "f", NULL,
            NULL, NULL, NULL};
        size_t i;

        assert_int_equal(m.ncol, (int)(sizeof(want) / sizeof(want[0])));
        for (i = 0; i < sizeof(want) / sizeof(want[0]); i++) {
            if (want[i] == NULL)
                assert_null(ct_col(&m, (int)i));
            else
                assert_string_equal(ct_col(&m, (int)i), want[i]);
        }
    }
    /* a change since the baseline is an angle like the tilt */
    assert_int_equal(check("smamid/v1/s1/FU28/tilt",
                           with("\"change\":null",
                                "\"change\":{\"gon\":-0.01,\"deg\":-0.009,\"sigma_gon\":0.003}"),
                           &m, why),
                     0);
    /* the change before the thermal fit and the velocity have columns of
     * their own (the centre reads them when the payload is not kept):
     * the last three, the payload's numbers to 17 digits */
    assert_int_equal(check("smamid/v1/s1/FU28/tilt",
                           with("\"change\":null",
                                "\"change\":{\"gon\":-0.01,\"deg\":-0.009,\"sigma_gon\":0.003},"
                                "\"thermal\":{\"change_raw\":{\"gon\":0.25}},"
                                "\"velocity\":{\"gon_h\":0.0015,\"sigma_gon_h\":0.0003}"),
                           &m, why),
                     0);
    assert_int_equal(m.ncol, 20);
    assert_string_equal(ct_col(&m, 17), "0.25");
    assert_string_equal(ct_col(&m, 18), "0.0015");
    assert_string_equal(ct_col(&m, 19), "0.00029999999999999997");
}

static void broken_tilts_named_by_field(void **state)
{
    static const struct {
        const char *from, *to, *field;
    } cases[] = {
        {"\"seq\":42", "\"seq\":0", "seq:"},
        {"\"seq\":42", "\"seq\":4.5", "seq:"},
        {"\"seq\":42", "\"seq\":\"42\"", "seq:"},
        {"\"site\":\"s1\"", "\"site\":\"s2\"", "site:"},
        {"\"unit\":\"FU28\"", "\"unit\":\"FU29\"", "unit:"},
        {"\"schema\":\"smamid/v1/tilt\"", "\"schema\":\"smamid/v1/raw\"", "schema:"},
        {"\"gon\":0.764", "\"gon\":401", "angle.gon:"},
        {"\"sigma_gon\":0.0021", "\"sigma_gon\":-1", "angle.sigma_gon:"},
        {"\"z\":0.99993", "\"z\":30", "acc_g.z:"},
        {"\"temperature_c\":21.5", "\"temperature_c\":200", "temperature_c:"},
        {"\"still\":true", "\"still\":1", "quality.still:"},
        {"\"time_ms\":1734567890123", "\"time_ms\":-5", "time_ms:"},
        {"\"change\":null", "\"change\":{\"gon\":\"x\"}", "change.gon:"},
    };
    struct ct_msg m;
    char why[256];
    size_t i;

    (void)state;
    for (i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        why[0] = '\0';
        assert_int_equal(check("smamid/v1/s1/FU28/tilt", with(cases[i].from, cases[i].to), &m, why),
                         -1);
        if (strncmp(why, cases[i].field, strlen(cases[i].field)) != 0)
            fail_msg("case %zu: \"%s\", expected %s", i, why, cases[i].field);
    }
    assert_int_equal(check("smamid/v1/s1/FU28/tilt", "{\"schema\":", &m, why), -1);
    assert_string_equal(why, "not a JSON object");
    assert_int_equal(check("smamid/v1/s1/FU28/tilt", "[1,2]", &m, why), -1);
}

static void other_kinds(void **state)
{
    static const char event[] =
        "{\"schema\":\"smamid/v1/alarm-event\",\"site\":\"s1\",\"gateway\":\"gw\","
        "\"unit\":\"FU28\",\"seq\":3,\"time_ms\":5,\"time\":\"t\",\"unit_window_seq\":7,"
        "\"unit_uptime_s\":1.5,\"quantity\":\"offline\",\"kind\":\"raise\","
        "\"from\":{\"level\":0,\"name\":\"normal\"},\"to\":{\"level\":1,\"name\":\"fault\"},"
        "\"value\":true,\"threshold\":null,\"units\":\"\"}";
    static const char gw[] = "{\"schema\":\"smamid/v1/gateway-status\",\"gateway\":\"gw1\","
                             "\"site\":\"s1\",\"status\":\"online\",\"version\":\"0.1.0\","
                             "\"config_hash\":\"ab\",\"units\":3,\"time_ms\":1798000000009,"
                             "\"time\":\"t\"}";
    struct ct_msg m;
    char why[256];

    (void)state;
    assert_int_equal(check("smamid/v1/s1/FU28/alarm/event", event, &m, why), 0);
    assert_int_equal(m.kind, CT_ALARM_EVENT);
    assert_int_equal(m.seq, 3);
    assert_int_equal(check("smamid/v1/s1/gateway/gw1/status", gw, &m, why), 0);
    assert_int_equal(m.kind, CT_GATEWAY_STATUS);
    /* one made before incarnations: its time stands for one, connection 0 */
    assert_int_equal(m.ncol, 4);
    assert_string_equal(ct_col(&m, 1), "online");
    assert_string_equal(ct_col(&m, 2), "1798000000009");
    assert_string_equal(ct_col(&m, 3), "0");
    {
        char now[512];

        snprintf(now, sizeof(now), "%.*s,\"boot_ms\":1798000000000,\"connection\":3}",
                 (int)strlen(gw) - 1, gw);
        assert_int_equal(check("smamid/v1/s1/gateway/gw1/status", now, &m, why), 0);
        assert_string_equal(ct_col(&m, 0), "1798000000009");
        assert_string_equal(ct_col(&m, 2), "1798000000000");
        assert_string_equal(ct_col(&m, 3), "3");
        /* an incarnation needs its connection, a whole number from 1 */
        snprintf(now, sizeof(now), "%.*s,\"boot_ms\":1798000000000}", (int)strlen(gw) - 1, gw);
        assert_int_equal(check("smamid/v1/s1/gateway/gw1/status", now, &m, why), -1);
        assert_string_equal(why, "connection: an integer >= 1");
        snprintf(now, sizeof(now), "%.*s,\"boot_ms\":-1,\"connection\":1}", (int)strlen(gw) - 1,
                 gw);
        assert_int_equal(check("smamid/v1/s1/gateway/gw1/status", now, &m, why), -1);
        assert_string_equal(why, "boot_ms: an integer >= 0 (ms since 1970)");
        /* booted after it spoke: an incarnation from the future would order above
         * every real one, and freeze the gateway's state (issue 29) */
        snprintf(now, sizeof(now), "%.*s,\"boot_ms\":9007199254740991,\"connection\":1}",
                 (int)strlen(gw) - 1, gw);
        assert_int_equal(check("smamid/v1/s1/gateway/gw1/status", now, &m, why), -1);
        assert_string_equal(why, "boot_ms: after the message's time_ms (a gateway speaks after "
                                 "it boots)");
    }
    /* the event's boolean value as a number, its null threshold a NULL */
    assert_int_equal(check("smamid/v1/s1/FU28/alarm/event", event, &m, why), 0);
    assert_int_equal(m.ncol, 11);
    assert_string_equal(ct_col(&m, 6), "1");
    assert_null(ct_col(&m, 7));
    assert_string_equal(ct_col(&m, 8), "");
    /* and the levels' names beside their numbers (the message's own words) */
    assert_string_equal(ct_col(&m, 9), "normal");
    assert_string_equal(ct_col(&m, 10), "fault");
    assert_int_equal(check("smamid/v1/s1/gateway/gw1/status", gw, &m, why), 0);
    /* the gateway status of another gateway's topic */
    assert_int_equal(check("smamid/v1/s1/gateway/gw2/status", gw, &m, why), -1);
    assert_string_equal(why, "gateway: not the topic's");
    /* an ignored kind is not looked at */
    assert_int_equal(check("smamid/v1/s1/FU28/raw", "not json", &m, why), 0);
    assert_int_equal(m.kind, CT_IGNORED);
}

/* Whom the centre believes: its sites, each from its own gateways, and
 * nothing timed beyond max_ahead_s of its clock (issue 29, point 2). */
static void whom_to_believe(void **state)
{
    static struct ct_config c; /* 280 kB: not on the stack */
    const int64_t t = 1734567890123; /* the tilt's time_ms */
    struct ct_msg m;
    char why[256];

    (void)state;
    memset(&c, 0, sizeof(c));
    c.max_ahead_s = 600;
    assert_int_equal(check("smamid/v1/s1/FU28/tilt", tilt, &m, why), 0);
    assert_string_equal(m.gateway, "gw");
    /* no [site] section: every site (the centre warns at start) */
    assert_int_equal(ct_accept(&c, &m, t, why, sizeof(why)), 0);
    c.nsites = 1;
    snprintf(c.site[0].name, sizeof(c.site[0].name), "s1");
    snprintf(c.site[0].gateway[0], sizeof(c.site[0].gateway[0]), "gw0");
    snprintf(c.site[0].gateway[1], sizeof(c.site[0].gateway[1]), "gw");
    c.site[0].ngateways = 2;
    assert_int_equal(ct_accept(&c, &m, t, why, sizeof(why)), 0);
    /* a gateway the site does not have */
    assert_int_equal(check("smamid/v1/s1/FU28/tilt", with("\"gw\"", "\"gw9\""), &m, why), 0);
    assert_int_equal(ct_accept(&c, &m, t, why, sizeof(why)), -1);
    assert_string_equal(why, "gateway: gw9 is not one of site s1's ([site s1] gateways = ...)");
    /* a site nobody has */
    assert_int_equal(check("smamid/v1/s2/FU28/tilt", with("\"s1\"", "\"s2\""), &m, why), 0);
    assert_int_equal(ct_accept(&c, &m, t, why, sizeof(why)), -1);
    assert_string_equal(why, "site: s2 is not one of this centre's (its [site NAME] sections)");
    /* a message that names no gateway, where the site has a list */
    assert_int_equal(
        check("smamid/v1/s1/FU28/tilt", with("\"gateway\":\"gw\",", ""), &m, why), 0);
    assert_int_equal(ct_accept(&c, &m, t, why, sizeof(why)), -1);
    assert_string_equal(why, "gateway: missing (site s1 takes only its own gateways)");
    /* a gateway that is not a name */
    assert_int_equal(check("smamid/v1/s1/FU28/tilt", with("\"gw\"", "7"), &m, why), -1);
    assert_string_equal(why, "gateway: a gateway id (letters, digits, '-', '_', '.')");
    /* time: 600 s ahead of the centre's clock is taken, 601 s is not */
    assert_int_equal(check("smamid/v1/s1/FU28/tilt", tilt, &m, why), 0);
    assert_int_equal(ct_accept(&c, &m, t - 600000, why, sizeof(why)), 0);
    assert_int_equal(ct_accept(&c, &m, t - 601000, why, sizeof(why)), -1);
    assert_true(strncmp(why, "time_ms: 601 s ahead of the centre's clock (at most [centre] "
                             "max_ahead_s = 600)", 74) == 0);
    /* far in the past is a backlog, not a forgery */
    assert_int_equal(ct_accept(&c, &m, t + 86400000LL * 365, why, sizeof(why)), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(topics),
        cmocka_unit_test(valid_tilt),
        cmocka_unit_test(broken_tilts_named_by_field),
        cmocka_unit_test(other_kinds),
        cmocka_unit_test(whom_to_believe),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
