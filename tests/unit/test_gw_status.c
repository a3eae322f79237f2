/* SPDX-License-Identifier: MIT */
/*
 * A unit's retained status that the store refuses (gateway/gw_result.c,
 * gw_status_store) is not forgotten: the failure is said and the unit marked,
 * so the poller stores it again next cycle (gw_poll.c); a centre would
 * otherwise keep the status before ("online") for good. On a real SQLite
 * file that refuses inserts, as a failing disk does.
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
#include <sqlite3.h>

#include "gw_gateway.h"
#include "gw_result.h"
#include "gw_store.h"
#include "host_log.h"

static char dir[64], path[128];

static void exec_sql(const char *sql)
{
    sqlite3 *db;

    assert_int_equal(sqlite3_open(path, &db), SQLITE_OK);
    assert_int_equal(sqlite3_exec(db, sql, NULL, NULL, NULL), SQLITE_OK);
    sqlite3_close(db);
}

static void test_refused_status_is_stored_again(void **state)
{
    static struct gw_config cfg;
    static struct gw_unit_cfg ucfg;
    static struct host_bus_cfg bcfg;
    static struct gw_unit_rt u;
    static struct gw_bus_rt bus;
    struct gw_store *s = NULL;
    struct gw_msg m[4];
    char err[256];
    int n;

    (void)state;
    snprintf(dir, sizeof(dir), "/tmp/smamid-status.XXXXXX");
    assert_non_null(mkdtemp(dir));
    snprintf(path, sizeof(path), "%s/outbox.sqlite", dir);
    assert_int_equal(gw_store_open(path, 10, &s, err, sizeof(err)), 0);
    snprintf(cfg.site, sizeof(cfg.site), "slope");
    snprintf(cfg.id, sizeof(cfg.id), "gw1");
    snprintf(ucfg.name, sizeof(ucfg.name), "u7");
    ucfg.address = 7;
    snprintf(bcfg.name, sizeof(bcfg.name), "rs485a");
    u.cfg = &cfg;
    u.ucfg = &ucfg;
    u.status = GW_UNIT_OFFLINE;
    snprintf(u.reason, sizeof(u.reason), "no reply");
    bus.cfg = &cfg;
    bus.bcfg = &bcfg;
    bus.store = s;

    exec_sql("CREATE TRIGGER refuse BEFORE INSERT ON outbox "
             "BEGIN SELECT RAISE(ABORT, 'refused by the test'); END");
    assert_int_equal(gw_status_store(&bus, &u, 1000), -1);
    assert_int_equal(u.status_unsaved, 1); /* the poller's cue to store it again */
    assert_int_equal(gw_store_count(s), 0);

    exec_sql("DROP TRIGGER refuse");
    assert_int_equal(gw_status_store(&bus, &u, 2000), 0);
    assert_int_equal(u.status_unsaved, 0);
    n = gw_store_fetch(s, 0, 0, m, 4);
    assert_int_equal(n, 1);
    assert_string_equal(m[0].topic, "smamid/v1/slope/u7/status");
    assert_non_null(strstr(m[0].payload, "\"status\":\"offline\""));
    assert_non_null(strstr(m[0].payload, "\"reason\":\"no reply\""));
    assert_int_equal(m[0].retain, 1);
    free(m[0].payload);
    gw_store_close(s);
    unlink(path);
    {
        char side[160];

        snprintf(side, sizeof(side), "%s-wal", path);
        unlink(side);
        snprintf(side, sizeof(side), "%s-shm", path);
        unlink(side);
        snprintf(side, sizeof(side), "%s-room", path);
        unlink(side);
    }
    rmdir(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_refused_status_is_stored_again),
    };

    host_log_open("test", 0, LOG_ERR);
    return cmocka_run_group_tests(tests, NULL, NULL);
}
