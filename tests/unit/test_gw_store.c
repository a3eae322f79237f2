/* SPDX-License-Identifier: MIT */
/* The gateway's outbox on a real SQLite file: order, acknowledgement, the
 * per-unit state in the same transaction, the size cap's policy, and a
 * corrupt file set aside, never deleted. */
#define _POSIX_C_SOURCE 200809L
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <dirent.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>
#include <cmocka.h>
#include <sqlite3.h>

#include "host_log.h"
#include "gw_store.h"

static char dir[64], path[128];

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof(dir), "/tmp/smamid-store.XXXXXX");
    if (mkdtemp(dir) == NULL)
        return -1;
    snprintf(path, sizeof(path), "%s/outbox.sqlite", dir);
    host_log_open("test", 0, LOG_ERR);
    return 0;
}

static int teardown(void **state)
{
    char cmd[160];

    (void)state;
    snprintf(cmd, sizeof(cmd), "%s/disk", dir);
    umount2(cmd, MNT_DETACH); /* a full-disk test that failed left its tmpfs */
    snprintf(cmd, sizeof(cmd), "rm -rf %s", dir);
    return system(cmd) == 0 ? 0 : -1;
}

static struct gw_store *open_store(int64_t max_mb)
{
    struct gw_store *s = NULL;
    char err[256];

    assert_int_equal(gw_store_open(path, max_mb, &s, err, sizeof(err)), 0);
    return s;
}

/* No store file (the tests share one directory). */
static void remove_store(void)
{
    char side[160];

    unlink(path);
    snprintf(side, sizeof(side), "%s-wal", path);
    unlink(side);
    snprintf(side, sizeof(side), "%s-shm", path);
    unlink(side);
    snprintf(side, sizeof(side), "%s-room", path); /* the room kept for deletes */
    unlink(side);
}

/* The store file's schema version, read by SQLite itself. */
static int user_version(void)
{
    sqlite3 *db;
    sqlite3_stmt *st;
    int v;

    assert_int_equal(sqlite3_open_v2(path, &db, SQLITE_OPEN_READONLY, NULL), SQLITE_OK);
    assert_int_equal(sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &st, NULL), SQLITE_OK);
    assert_int_equal(sqlite3_step(st), SQLITE_ROW);
    v = sqlite3_column_int(st, 0);
    sqlite3_finalize(st);
    sqlite3_close(db);
    return v;
}

static void set_user_version(int v)
{
    sqlite3 *db;
    char sql[40];

    snprintf(sql, sizeof(sql), "PRAGMA user_version = %d", v);
    assert_int_equal(sqlite3_open(path, &db), SQLITE_OK);
    assert_int_equal(sqlite3_exec(db, sql, NULL, NULL, NULL), SQLITE_OK);
    sqlite3_close(db);
}

/* A new, empty store file (the tests share one directory). */
static struct gw_store *fresh_store(void)
{
    remove_store();
    return open_store(100);
}

static void put(struct gw_store *s, int kind, int64_t created, size_t len)
{
    char *payload = malloc(len + 1);

    assert_non_null(payload);
    memset(payload, 'x', len);
    payload[len] = '\0';
    assert_int_equal(gw_store_put(s, kind, "smamid/v1/t/u/tilt", payload, len, 1, 0, created, NULL,
                                  NULL),
                     0);
    free(payload);
}

static void test_store_survives_reopen_and_fetches_in_order(void **state)
{
    struct gw_store *s = open_store(100);
    struct gw_msg m[10];
    struct gw_unit_persist st = {41, {1, {{1, 2, 3}, {4, 5, 6}, {7, 8, 9}}}, 0, {0}}, back;
    int64_t ids[2];
    int n, i;

    (void)state;
    /* a thermal fit with numbers no short decimal holds: they come back bit for bit */
    st.thermal.valid = 1;
    st.thermal.tau_index = 5;
    st.thermal.k_gon_per_c[0] = 1.0 / 3;
    st.thermal.k_gon_per_c[1] = -0.1;
    st.thermal.sigma_k[0] = 1e-300;
    st.thermal.sigma_k[1] = 2.5e-5;
    st.thermal.tmean_c = -17.125;
    st.thermal.zero_gon[0] = 0.3;
    st.thermal.zero_gon[1] = -1.0 / 7;
    for (i = 0; i < 5; i++)
        put(s, GW_KIND_RESULT, 1000 + i, 10);
    assert_int_equal(gw_store_put(s, GW_KIND_RESULT, "t", "{}", 2, 1, 0, 2000, "FU28", &st), 0);
    gw_store_close(s);

    /* what was committed is there after a reopen, with the unit's state */
    s = open_store(100);
    assert_int_equal(gw_store_count(s), 6);
    assert_int_equal(gw_store_unit_load(s, "FU28", &back), 0);
    assert_int_equal(back.seq, 41);
    assert_int_equal(back.base.have, 1);
    assert_memory_equal(&st.base.acc, &back.base.acc, sizeof(st.base.acc)); /* σ and flat too */
    assert_memory_equal(&st.thermal, &back.thermal, sizeof(st.thermal));
    assert_int_equal(gw_store_unit_load(s, "nobody", &back), 0);
    assert_int_equal(back.seq, 0);

    /* the backlog (created before 1500) oldest first; the live part separately */
    n = gw_store_fetch(s, 0, -1500, m, 10);
    assert_int_equal(n, 5);
    for (i = 1; i < n; i++)
        assert_true(m[i].id > m[i - 1].id);
    ids[0] = m[0].id;
    ids[1] = m[1].id;
    for (i = 0; i < n; i++)
        free(m[i].payload);
    n = gw_store_fetch(s, 0, 1500, m, 10);
    assert_int_equal(n, 1);
    assert_string_equal(m[0].payload, "{}");
    free(m[0].payload);

    /* acknowledged messages leave */
    assert_int_equal(gw_store_delete(s, ids, 2), 0);
    assert_int_equal(gw_store_count(s), 4);
    gw_store_close(s);
}

static void test_store_cap_drops_raw_first_and_never_alarms(void **state)
{
    struct gw_store *s = open_store(1); /* 1 MB */
    struct gw_msg m[600];
    int i, n, alarms = 0, results = 0, raw = 0;

    (void)state;
    unlink(path);
    gw_store_close(s);
    s = open_store(1);
    /* 0.4 MB of alarms, 0.8 MB of results, 0.8 MB of raw data */
    for (i = 0; i < 100; i++)
        put(s, GW_KIND_ALARM, 1000 + i, 4000);
    for (i = 0; i < 200; i++)
        put(s, GW_KIND_RESULT, 2000 + i, 4000);
    for (i = 0; i < 200; i++)
        put(s, GW_KIND_RAW, 3000 + i, 4000);
    assert_true(gw_store_trim(s, 3650, 5000) > 0);
    n = gw_store_fetch(s, 0, 0, m, 600);
    for (i = 0; i < n; i++) {
        alarms += m[i].kind == GW_KIND_ALARM;
        results += m[i].kind == GW_KIND_RESULT;
        raw += m[i].kind == GW_KIND_RAW;
        free(m[i].payload);
    }
    print_message("after the cap: %d alarms, %d results, %d raw\n", alarms, results, raw);
    assert_int_equal(alarms, 100);  /* never dropped */
    assert_int_equal(raw, 0);       /* dropped before any result */
    assert_true(results > 0 && results < 200);
    gw_store_close(s);
}

static void test_store_retention_keeps_alarms(void **state)
{
    struct gw_store *s;
    int64_t day = 86400000;

    (void)state;
    unlink(path);
    s = open_store(100);
    put(s, GW_KIND_ALARM, 0, 10);
    put(s, GW_KIND_RESULT, 0, 10);
    put(s, GW_KIND_RESULT, 40 * day, 10);
    /* before the clock can be trusted (nothing delivered yet in this run, the
     * gateway passes 0) nothing goes by age: a clock set right after results
     * were stored under a wrong one makes them look 40 days old */
    assert_int_equal(gw_store_trim(s, 0, 41 * day), 0);
    assert_int_equal(gw_store_count(s), 3);
    gw_store_trim(s, 30, 41 * day);
    assert_int_equal(gw_store_count(s), 2);
    gw_store_close(s);
}

static void test_store_corrupt_file_is_set_aside(void **state)
{
    struct gw_store *s;
    FILE *f;
    DIR *d;
    struct dirent *e;
    int aside = 0;

    (void)state;
    unlink(path);
    f = fopen(path, "w");
    assert_non_null(f);
    fputs("this is not a database, and it was never one; 0123456789 0123456789 0123456789\n", f);
    fclose(f);
    s = open_store(100);
    assert_int_equal(gw_store_count(s), 0);
    put(s, GW_KIND_RESULT, 1, 10);
    gw_store_close(s);
    d = opendir(dir);
    while ((e = readdir(d)) != NULL)
        if (strstr(e->d_name, "outbox.sqlite.corrupt-") != NULL) {
            char p[400], buf[64];

            snprintf(p, sizeof(p), "%s/%s", dir, e->d_name);
            f = fopen(p, "r");
            assert_non_null(f);
            assert_non_null(fgets(buf, sizeof(buf), f));
            fclose(f);
            assert_memory_equal(buf, "this is not a database", 22);
            aside++;
        }
    closedir(d);
    assert_int_equal(aside, 1);
}

/* A retained message replaces an unsent retained one on its topic: a backlog
 * sent after newer live data must not put an old state back on the broker.
 * Messages that are not retained are all kept. */
static void test_store_retained_supersedes_unsent_state(void **state)
{
    struct gw_store *s = fresh_store();
    struct gw_msg m[10];
    int n, i;

    (void)state;
    assert_int_equal(gw_store_put(s, GW_KIND_STATUS, "u/status", "offline", 7, 1, 1, 1, NULL, NULL), 0);
    assert_int_equal(gw_store_put(s, GW_KIND_ALARM, "u/alarm/event", "e1", 2, 1, 0, 2, NULL, NULL), 0);
    assert_int_equal(gw_store_put(s, GW_KIND_ALARM, "u/alarm/event", "e2", 2, 1, 0, 3, NULL, NULL), 0);
    assert_int_equal(gw_store_put(s, GW_KIND_STATUS, "v/status", "online", 6, 1, 1, 4, NULL, NULL), 0);
    assert_int_equal(gw_store_put(s, GW_KIND_STATUS, "u/status", "online", 6, 1, 1, 5, NULL, NULL), 0);
    n = gw_store_fetch(s, 0, 0, m, 10);
    assert_int_equal(n, 4);
    assert_string_equal(m[0].payload, "e1");
    assert_string_equal(m[1].payload, "e2");
    assert_string_equal(m[2].topic, "v/status");
    assert_string_equal(m[3].topic, "u/status");
    assert_string_equal(m[3].payload, "online");
    for (i = 0; i < n; i++)
        free(m[i].payload);
    gw_store_close(s);
}

/* Alarms come out on their own, oldest first, whatever else is waiting. */
static void test_store_fetches_alarms_apart(void **state)
{
    struct gw_store *s = fresh_store();
    struct gw_msg m[10];
    int n, i;

    (void)state;
    put(s, GW_KIND_RESULT, 1, 10);
    assert_int_equal(gw_store_put(s, GW_KIND_ALARM, "a", "1", 1, 1, 0, 2, NULL, NULL), 0);
    put(s, GW_KIND_RAW, 3, 10);
    assert_int_equal(gw_store_put(s, GW_KIND_ALARM, "a", "2", 1, 1, 0, 4, NULL, NULL), 0);
    n = gw_store_fetch_alarms(s, 0, m, 10);
    assert_int_equal(n, 2);
    assert_string_equal(m[0].payload, "1");
    assert_string_equal(m[1].payload, "2");
    assert_int_equal(gw_store_fetch_alarms(s, m[1].id, m + 2, 8), 0);
    for (i = 0; i < n; i++)
        free(m[i].payload);
    gw_store_close(s);
}

/* The alarm levels and event number travel with the messages that move
 * them, all or nothing, and a store made before they existed gains them. */
static void test_store_alarm_state_and_old_schema(void **state)
{
    struct gw_store *s;
    struct gw_unit_persist st, back;
    const struct gw_put msgs[2] = {{GW_KIND_ALARM, 1, 0, "u/alarm/event", "{}", 2, 7},
                                   {GW_KIND_ALARM, 1, 1, "u/alarm", "{}", 2, 7}};
    sqlite3 *db;

    (void)state;
    gw_store_close(fresh_store());
    unlink(path);
    /* the first release's unit_state, without the alarm columns */
    assert_int_equal(sqlite3_open(path, &db), SQLITE_OK);
    assert_int_equal(sqlite3_exec(db,
                                  "CREATE TABLE unit_state (unit TEXT PRIMARY KEY, seq INTEGER "
                                  "NOT NULL, have_baseline INTEGER NOT NULL, bx INTEGER, by "
                                  "INTEGER, bz INTEGER, sx INTEGER, sy INTEGER, sz INTEGER);"
                                  "INSERT INTO unit_state VALUES('old', 9, 0, 0, 0, 0, 0, 0, 0);",
                                  NULL, NULL, NULL),
                     SQLITE_OK);
    sqlite3_close(db);
    s = open_store(100);
    assert_int_equal(user_version(), gw_store_schema_version());
    assert_int_equal(gw_store_unit_load(s, "old", &back), 0);
    assert_int_equal(back.seq, 9);
    assert_int_equal(back.alarm_seq, 0);
    assert_int_equal(back.alarm_level[0], 0);

    memset(&st, 0, sizeof(st));
    st.seq = 12;
    st.alarm_seq = 3;
    st.alarm_level[0] = 2;
    st.alarm_level[4] = 1;
    assert_int_equal(gw_store_put_many(s, msgs, 2, "FU28", &st), 0);
    gw_store_close(s);
    s = open_store(100);
    assert_int_equal(gw_store_unit_load(s, "FU28", &back), 0);
    assert_int_equal(back.seq, 12);
    assert_int_equal(back.alarm_seq, 3);
    assert_memory_equal(back.alarm_level, st.alarm_level, sizeof(st.alarm_level));
    assert_int_equal(gw_store_count(s), 2);
    gw_store_close(s);
}

/* A store of release 0.1.0 wrote no schema version and had some of the added
 * columns (alarm_seq and alarms here, as a store of that time did): it opens
 * with all of them, its rows kept, and is marked with the version. */
static void test_store_unversioned_store_is_migrated(void **state)
{
    struct gw_store *s;
    struct gw_unit_persist back;
    sqlite3 *db;

    (void)state;
    remove_store();
    assert_int_equal(sqlite3_open(path, &db), SQLITE_OK);
    assert_int_equal(sqlite3_exec(db,
                                  "CREATE TABLE unit_state (unit TEXT PRIMARY KEY, seq INTEGER "
                                  "NOT NULL, have_baseline INTEGER NOT NULL, bx INTEGER, by "
                                  "INTEGER, bz INTEGER, sx INTEGER, sy INTEGER, sz INTEGER,"
                                  "alarm_seq INTEGER NOT NULL DEFAULT 0,"
                                  "alarms TEXT NOT NULL DEFAULT '');"
                                  "INSERT INTO unit_state VALUES('u', 41, 1, 10, 20, 1000, 1, 1, "
                                  "1, 5, '2');",
                                  NULL, NULL, NULL),
                     SQLITE_OK);
    sqlite3_close(db);
    assert_int_equal(user_version(), 0);
    s = open_store(100);
    assert_int_equal(user_version(), gw_store_schema_version());
    assert_int_equal(gw_store_unit_load(s, "u", &back), 0);
    assert_int_equal(back.seq, 41);
    assert_int_equal(back.alarm_seq, 5);
    assert_int_equal(back.serial, 0); /* the last step's column, with its default */
    gw_store_close(s);
    /* opened again: nothing to do, nothing changed */
    s = open_store(100);
    assert_int_equal(user_version(), gw_store_schema_version());
    gw_store_close(s);
}

/* A versioned store gets exactly the steps after its version: a step that
 * fails there is an error that names it, and the file is left as it was. */
static void test_store_versioned_step_that_fails_is_an_error(void **state)
{
    struct gw_store *s = NULL;
    char err[512];
    int v = gw_store_schema_version();

    (void)state;
    gw_store_close(fresh_store());
    /* one step back, yet its column is there: the step cannot be applied */
    set_user_version(v - 1);
    assert_int_not_equal(gw_store_open(path, 100, &s, err, sizeof(err)), 0);
    assert_null(s);
    assert_non_null(strstr(err, "duplicate column"));
    {
        char step[32];

        snprintf(step, sizeof(step), "step %d", v);
        assert_non_null(strstr(err, step));
    }
    assert_int_equal(user_version(), v - 1);
    /* a store of a newer gateway (a downgrade) is run on, as it is */
    set_user_version(v + 5);
    s = open_store(100);
    assert_int_equal(user_version(), v + 5);
    gw_store_close(s);
}

/* What a handle's listener is told: messages stored, summed */
static void count_told(void *ctx, unsigned long n)
{
    *(unsigned long *)ctx += n;
}

/* A poll thread's handle keeps its puts until the end of the cycle and
 * writes them in one transaction: another handle (the publisher's) sees
 * nothing before the flush and all of it, in order, after; its listener is
 * told of the five at the flush, once. */
static void test_store_batch_writes_a_cycle_at_once(void **state)
{
    struct gw_store *s = fresh_store(), *pub = open_store(100);
    struct gw_unit_persist st = {7, {1, {{1, 2, 3}, {4, 5, 6}, {7, 8, 9}}}, 0, {0}}, back;
    struct gw_msg m[10];
    unsigned long told = 0;
    char topic[64], payload[64], *big;
    size_t big_len = (size_t)1 << 20;
    int i, n;

    (void)state;
    gw_store_on_stored(s, count_told, &told);
    gw_store_batch(s);
    for (i = 0; i < 3; i++) {
        /* the caller's buffers are reused at once: the store keeps copies */
        snprintf(topic, sizeof(topic), "smamid/v1/t/U/tilt");
        snprintf(payload, sizeof(payload), "{\"seq\":%d}", i + 5);
        assert_int_equal(gw_store_put(s, GW_KIND_RESULT, topic, payload, strlen(payload), 1, 0,
                                      1000 + i, i == 2 ? "U" : NULL, i == 2 ? &st : NULL),
                         0);
        memset(payload, '#', sizeof(payload));
    }
    assert_int_equal(gw_store_put(s, GW_KIND_STATUS, "smamid/v1/t/U/status", "old", 3, 1, 1, 1003,
                                  NULL, NULL),
                     0);
    assert_int_equal(gw_store_put(s, GW_KIND_STATUS, "smamid/v1/t/U/status", "new", 3, 1, 1, 1004,
                                  NULL, NULL),
                     0);
    assert_int_equal(gw_store_count(pub), 0);
    assert_int_equal(gw_store_unit_load(pub, "U", &back), 0);
    assert_int_equal(back.seq, 0);
    assert_int_equal(told, 0);

    assert_int_equal(gw_store_flush(s), 0);
    assert_int_equal(told, 5);
    /* the newer retained state superseded the older one within the batch too */
    n = gw_store_fetch(pub, 0, 0, m, 10);
    assert_int_equal(n, 4);
    for (i = 0; i < 3; i++) {
        char want[16];

        snprintf(want, sizeof(want), "{\"seq\":%d}", i + 5);
        assert_string_equal(m[i].payload, want);
        assert_string_equal(m[i].topic, "smamid/v1/t/U/tilt");
        assert_int_equal(m[i].created_ms, 1000 + i);
    }
    assert_string_equal(m[3].payload, "new");
    assert_int_equal(m[3].retain, 1);
    for (i = 0; i < n; i++)
        free(m[i].payload);
    assert_int_equal(gw_store_unit_load(pub, "U", &back), 0);
    assert_int_equal(back.seq, 7);
    assert_int_equal(gw_store_flush(s), 0); /* nothing left: nothing written twice */
    assert_int_equal(gw_store_count(pub), 4);

    /* a put that would take what waits past a megabyte first writes what waits */
    big = malloc(big_len);
    assert_non_null(big);
    memset(big, 'r', big_len);
    assert_int_equal(gw_store_put(s, GW_KIND_RAW, "r", big, 10, 1, 0, 2000, NULL, NULL), 0);
    assert_int_equal(gw_store_put(s, GW_KIND_RAW, "r", big, big_len, 1, 0, 2001, NULL, NULL), 0);
    assert_int_equal(gw_store_count(pub), 5);
    free(big);

    /* a clean close writes what is left */
    gw_store_close(s);
    assert_int_equal(gw_store_count(pub), 6);
    gw_store_close(pub);
}

static void exec_sql(const char *sql)
{
    sqlite3 *db;

    assert_int_equal(sqlite3_open(path, &db), SQLITE_OK);
    assert_int_equal(sqlite3_exec(db, sql, NULL, NULL, NULL), SQLITE_OK);
    sqlite3_close(db);
}

/* From now on SQLite refuses every insert into the outbox, as a failing disk
 * would (DROP TRIGGER refuse lifts it). */
static void refuse_writes(void)
{
    exec_sql("CREATE TRIGGER refuse BEFORE INSERT ON outbox "
             "BEGIN SELECT RAISE(ABORT, 'refused by the test'); END");
}

/* A megabyte of one byte, for filling memory fast. */
static char *megabyte(char fill)
{
    char *big = malloc((size_t)1 << 20);

    assert_non_null(big);
    memset(big, fill, (size_t)1 << 20);
    return big;
}

/* A store that cannot be written (a trigger makes SQLite refuse every insert,
 * as a full disk would): the cycle's messages are kept and written, in order,
 * by the first flush that works; past 16 MB waiting, new ones are refused. */
static void test_store_batch_kept_while_the_file_refuses(void **state)
{
    struct gw_store *s = fresh_store(), *pub = open_store(100);
    struct gw_msg m[20];
    size_t mb = (size_t)1 << 20;
    char *big = megabyte('r');
    int i, n;

    (void)state;
    gw_store_batch(s);
    refuse_writes();
    assert_int_equal(gw_store_put(s, GW_KIND_RESULT, "t", "{\"seq\":1}", 9, 1, 0, 1, NULL, NULL), 0);
    assert_int_equal(gw_store_flush(s), -1);
    /* SQLite's own words, not the "not an error" a reset leaves behind */
    print_message("store error: %s\n", gw_store_error(s));
    assert_non_null(strstr(gw_store_error(s), "refused by the test"));
    assert_int_equal(gw_store_put(s, GW_KIND_RESULT, "t", "{\"seq\":2}", 9, 1, 0, 2, NULL, NULL), 0);
    assert_int_equal(gw_store_flush(s), -1);
    assert_int_equal(gw_store_count(pub), 0);
    /* 15 more megabytes are kept; the next would pass 16 MB: the oldest raw
     * makes room for it (raw goes first, oldest first) */
    for (i = 0; i < 15; i++)
        assert_int_equal(gw_store_put(s, GW_KIND_RAW, "r", big, mb, 1, 0, 10 + i, NULL, NULL), 0);
    assert_int_equal(gw_store_put(s, GW_KIND_RAW, "r", big, mb, 1, 0, 99, NULL, NULL), 0);

    exec_sql("DROP TRIGGER refuse");
    assert_int_equal(gw_store_flush(s), 0);
    n = gw_store_fetch(pub, 0, 0, m, 20);
    assert_int_equal(n, 17);
    assert_string_equal(m[0].payload, "{\"seq\":1}");
    assert_string_equal(m[1].payload, "{\"seq\":2}");
    for (i = 2; i < n; i++) {
        assert_int_equal(m[i].created_ms, i + 1 < n ? 11 + i - 2 : 99);
        assert_int_equal(m[i].len, mb);
    }
    for (i = 0; i < n; i++)
        free(m[i].payload);
    /* and it takes messages again */
    assert_int_equal(gw_store_put(s, GW_KIND_RAW, "r", big, mb, 1, 0, 100, NULL, NULL), 0);
    free(big);
    gw_store_close(s);
    assert_int_equal(gw_store_count(pub), 18);
    gw_store_close(pub);
}

/* A store the gateway cannot write does not open (the gateway then refuses to
 * start) and says why in SQLite's words (issue 11, point 6). */
static void test_store_that_cannot_be_written_is_an_error(void **state)
{
    struct gw_store *s = fresh_store(), *t = NULL;
    char err[256];

    (void)state;
    gw_store_close(s);
    exec_sql("CREATE TRIGGER refuse BEFORE INSERT ON unit_state "
             "BEGIN SELECT RAISE(ABORT, 'the disk said no'); END");
    assert_int_equal(gw_store_open(path, 100, &t, err, sizeof(err)), -1);
    print_message("%s\n", err);
    assert_non_null(strstr(err, "cannot be written"));
    assert_non_null(strstr(err, "the disk said no"));
    exec_sql("DROP TRIGGER refuse");
    s = open_store(100);
    assert_string_equal(gw_store_error(s), "no error");
    gw_store_close(s);
}

/* Sizes in 64 bits: a cap above 2048 MB keeps a small store whole (on a
 * 32-bit long, max_mb * 1024 * 1024 wrapped negative and every trim deleted
 * all that could go; issue 11, point 7). */
static void test_store_cap_above_2_gb(void **state)
{
    struct gw_store *s = fresh_store(), *big;
    int i;

    (void)state;
    gw_store_close(s);
    big = open_store(4096);
    for (i = 0; i < 50; i++)
        assert_int_equal(gw_store_put(big, GW_KIND_RESULT, "t", "{}", 2, 1, 0, 1000 + i, NULL,
                                      NULL), 0);
    assert_int_equal(gw_store_trim(big, 36500, 1000 + 50), 0);
    assert_int_equal(gw_store_count(big), 50);
    gw_store_close(big);
}

static long count_kind(struct gw_store *pub, int kind)
{
    struct gw_msg m[64];
    long total = 0;
    int64_t after = 0;
    int n, i;

    while ((n = gw_store_fetch(pub, after, 0, m, 64)) > 0) {
        for (i = 0; i < n; i++) {
            total += m[i].kind == kind;
            after = m[i].id;
            free(m[i].payload);
        }
    }
    return total;
}

/* Fill a file until the disk refuses, then give `back` bytes of it back. */
static void fill_disk(const char *file, long back)
{
    static char block[65536];
    FILE *f = fopen(file, "wb");
    long size = 0;

    assert_non_null(f);
    setvbuf(f, NULL, _IONBF, 0);
    while (fwrite(block, 1, sizeof(block), f) == sizeof(block))
        size += (long)sizeof(block);
    fclose(f); /* what a short write left in it is counted by truncate's size */
    assert_int_equal(truncate(file, size - back), 0);
}

/* A tmpfs of `size` at DIR/disk (needs root, as CI runs; the test is
 * skipped without), the store's path on it in store. */
static void mount_disk(char *disk, size_t n, const char *size, char *store, size_t sn)
{
    char opt[32];

    snprintf(disk, n, "%s/disk", dir);
    assert_int_equal(mkdir(disk, 0700), 0);
    snprintf(opt, sizeof(opt), "size=%s", size);
    if (mount("smamid-test", disk, "tmpfs", 0, opt) != 0) {
        print_message("cannot mount a tmpfs (not root?): skipped\n");
        rmdir(disk);
        skip();
    }
    snprintf(store, sn, "%s/outbox.sqlite", disk);
}

static void unmount_disk(const char *disk)
{
    assert_int_equal(umount(disk), 0);
    assert_int_equal(rmdir(disk), 0);
}

/* A full disk: another file took all of it. First the file's reserve takes
 * what comes (free pages kept while the disk had room); once that is used
 * up, the disk is met as the cap is: stored raw makes room and the cycle is
 * written; alarms and results are all kept (issue 11, point 1). */
static void test_store_full_disk_drops_raw_first(void **state)
{
    char disk[160], store[200], filler[200], raw[8000], err[256];
    struct gw_store *s = NULL, *pub = NULL;
    int i;

    (void)state;
    mount_disk(disk, sizeof(disk), "8m", store, sizeof(store));
    snprintf(filler, sizeof(filler), "%s/filler", disk);
    /* a 1 MB cap: a reserve of 256 kB in the file */
    assert_int_equal(gw_store_open(store, 1, &s, err, sizeof(err)), 0);
    assert_int_equal(gw_store_open(store, 1, &pub, err, sizeof(err)), 0);
    gw_store_keep_reserve(s);
    memset(raw, 'r', sizeof(raw));
    /* the disk full at once: the reserve takes a cycle of 100 kB */
    fill_disk(filler, 0);
    gw_store_batch(s);
    for (i = 0; i < 100; i++)
        assert_int_equal(gw_store_put(s, GW_KIND_RESULT, "t", raw, 1000, 1, 0, i, NULL, NULL), 0);
    assert_int_equal(gw_store_flush(s), 0);
    assert_int_equal(count_kind(pub, GW_KIND_RESULT), 100);
    /* room again: 320 kB of raw and an alarm; then full again, the reserve gone */
    assert_int_equal(unlink(filler), 0);
    for (i = 0; i < 40; i++)
        assert_int_equal(gw_store_put(s, GW_KIND_RAW, "r", raw, sizeof(raw), 1, 0, 200 + i, NULL,
                                      NULL),
                         0);
    assert_int_equal(gw_store_put(s, GW_KIND_ALARM, "a", raw, 300, 1, 0, 300, NULL, NULL), 0);
    assert_int_equal(gw_store_flush(s), 0);
    fill_disk(filler, 0);
    for (i = 0; i < 120; i++)
        assert_int_equal(gw_store_put(s, GW_KIND_RESULT, "t", raw, 1000, 1, 0, 400 + i, NULL, NULL),
                         0);
    assert_int_equal(gw_store_put(s, GW_KIND_ALARM, "a", raw, 300, 1, 0, 600, NULL, NULL), 0);
    assert_int_equal(gw_store_flush(s), 0);
    print_message("after a full disk: %ld raw, %ld results, %ld alarms stored\n",
                  count_kind(pub, GW_KIND_RAW), count_kind(pub, GW_KIND_RESULT),
                  count_kind(pub, GW_KIND_ALARM));
    assert_true(count_kind(pub, GW_KIND_RAW) < 40);
    assert_int_equal(count_kind(pub, GW_KIND_RESULT), 220);
    assert_int_equal(count_kind(pub, GW_KIND_ALARM), 2);
    gw_store_close(s);
    gw_store_close(pub);
    unmount_disk(disk);
}

/* While the file takes nothing at all, what waits in memory (16 MB at most)
 * is kept by priority: an alarm is never refused while anything else can be
 * dropped; raw goes first, then the oldest results; raw never pushes out a
 * result (issue 11, point 1). */
static void test_store_memory_keeps_alarms_while_the_file_refuses(void **state)
{
    struct gw_store *s = fresh_store(), *pub = open_store(100);
    size_t mb = (size_t)1 << 20;
    char *big = megabyte('x');
    int i;

    (void)state;
    gw_store_batch(s);
    refuse_writes();
    assert_int_equal(gw_store_put(s, GW_KIND_ALARM, "a", "{\"a\":1}", 7, 1, 0, 1, NULL, NULL), 0);
    for (i = 0; i < 8; i++)
        assert_int_equal(gw_store_put(s, GW_KIND_RAW, "r", big, mb, 1, 0, 10 + i, NULL, NULL), 0);
    for (i = 0; i < 7; i++)
        assert_int_equal(gw_store_put(s, GW_KIND_RESULT, "t", big, mb, 1, 0, 20 + i, NULL, NULL),
                         0);
    assert_int_equal(gw_store_flush(s), -1);
    /* full: a big alarm pushes out raw, results push out the rest of the raw
     * and then the oldest results */
    assert_int_equal(gw_store_put(s, GW_KIND_ALARM, "a", big, mb, 1, 0, 30, NULL, NULL), 0);
    for (i = 0; i < 10; i++)
        assert_int_equal(gw_store_put(s, GW_KIND_RESULT, "t", big, mb, 1, 0, 40 + i, NULL, NULL),
                         0);
    /* no raw is left to drop, and raw may not push out a result */
    assert_int_equal(gw_store_put(s, GW_KIND_RAW, "r", big, mb, 1, 0, 60, NULL, NULL), -1);
    /* an alarm still finds room */
    assert_int_equal(gw_store_put(s, GW_KIND_ALARM, "a", "{\"a\":2}", 7, 1, 0, 61, NULL, NULL), 0);

    exec_sql("DROP TRIGGER refuse");
    assert_int_equal(gw_store_flush(s), 0);
    print_message("kept: %ld raw, %ld results, %ld alarms\n", count_kind(pub, GW_KIND_RAW),
                  count_kind(pub, GW_KIND_RESULT), count_kind(pub, GW_KIND_ALARM));
    assert_int_equal(count_kind(pub, GW_KIND_ALARM), 3);
    assert_int_equal(count_kind(pub, GW_KIND_RAW), 0);
    /* 16 MB hold 15 results of 1 MB beside the big alarm: the newest ones */
    {
        struct gw_msg m[64];
        int n = gw_store_fetch(pub, 0, 0, m, 64), results = 0;

        for (i = 0; i < n; i++) {
            if (m[i].kind == GW_KIND_RESULT) {
                results++;
                assert_true(m[i].created_ms >= 20);
            }
            free(m[i].payload);
        }
        assert_true(results >= 10);
        assert_int_equal(m[n - 1].created_ms, 61); /* the last alarm */
    }
    free(big);
    gw_store_close(s);
    gw_store_close(pub);
}

/* The learned noise goes with the unit's state when given (a batch copies
 * it: the caller's buffer is reused at once), is read back byte for byte,
 * and a state put without it leaves what was kept. */
static void test_store_keeps_the_learned_noise(void **state)
{
    struct gw_store *s = fresh_store();
    struct gw_unit_persist st = {3, {0, {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}}, 0, {0}};
    unsigned char blob[3000], back[4000];
    int i;

    (void)state;
    for (i = 0; i < (int)sizeof(blob); i++)
        blob[i] = (unsigned char)(i * 7 + 1);
    assert_int_equal(gw_store_noise_load(s, "U", back, sizeof(back)), 0); /* none yet */
    gw_store_batch(s);
    st.noise = blob;
    st.noise_len = sizeof(blob);
    assert_int_equal(gw_store_put(s, GW_KIND_RESULT, "t", "{}", 2, 1, 0, 1000, "U", &st), 0);
    memset(blob, 0, sizeof(blob));
    st.noise = NULL;
    assert_int_equal(gw_store_put(s, GW_KIND_RESULT, "t", "{}", 2, 1, 0, 1001, "U", &st), 0);
    assert_int_equal(gw_store_flush(s), 0);
    gw_store_close(s);
    s = open_store(100);
    assert_int_equal(gw_store_noise_load(s, "U", back, sizeof(back)), (long)sizeof(blob));
    for (i = 0; i < (int)sizeof(blob); i++)
        assert_int_equal(back[i], (unsigned char)(i * 7 + 1));
    /* a buffer too short for it: none, rather than a part */
    assert_int_equal(gw_store_noise_load(s, "U", back, 100), 0);
    gw_store_close(s);
}


/* A real full disk (a tmpfs; needs root, as CI runs), the one the gateway
 * meets when another file filled it and then gave a megabyte back, less
 * than the backlog waiting in memory (tests/e2e: FullDisk, its backlog
 * test, which met this in CI). The backlog goes into the freed megabyte;
 * what is delivered must then still be deletable and the rest written: a
 * transaction that grew the file past what its checkpoint could then write
 * left the WAL unresettable on the refilled disk, every delete and write
 * failing for good. Every result and alarm arrives; raw may be dropped. */
static void test_store_backlog_refilling_a_freed_disk(void **state)
{
    char disk[160], store[200], filler[200], raw[8000];
    struct gw_store *s = NULL;
    char err[256];
    long results = 0, alarms = 0;
    int i, round, rc = -1;

    (void)state;
    mount_disk(disk, sizeof(disk), "8m", store, sizeof(store));
    snprintf(filler, sizeof(filler), "%s/filler", disk);
    /* a cap of 2 MB: a reserve of 512 kB in the file, 256 kB for deletes */
    assert_int_equal(gw_store_open(store, 2, &s, err, sizeof(err)), 0);
    gw_store_keep_reserve(s);
    fill_disk(filler, 1L << 20);
    /* 3 MB made meanwhile: 300 raw of 8 kB, 200 results, 10 alarms */
    memset(raw, 'r', sizeof(raw));
    gw_store_batch(s);
    for (i = 0; i < 300; i++) {
        assert_int_equal(gw_store_put(s, GW_KIND_RAW, "r", raw, sizeof(raw), 1, 0, i, NULL, NULL),
                         0);
        if (i % 3 == 0)
            assert_int_equal(gw_store_put(s, GW_KIND_RESULT, "t", raw, 2000, 1, 0, i, NULL, NULL),
                             0);
        if (i % 30 == 0)
            assert_int_equal(gw_store_put(s, GW_KIND_ALARM, "a", raw, 500, 1, 0, i, NULL, NULL), 0);
    }
    /* the publisher's rounds: deliver what is stored, write what waits */
    for (round = 0; round < 100; round++) {
        struct gw_msg m[64];
        int n, k;

        while ((n = gw_store_fetch(s, 0, 0, m, 64)) > 0) {
            int64_t ids[64];

            for (k = 0; k < n; k++) {
                results += m[k].kind == GW_KIND_RESULT;
                alarms += m[k].kind == GW_KIND_ALARM;
                ids[k] = m[k].id;
                free(m[k].payload);
            }
            if (gw_store_delete(s, ids, n) != 0)
                break;
        }
        if (n > 0)
            continue; /* a delete failed: the next round tries again */
        if (rc == 0) /* the last flush wrote all that waited; it is delivered */
            break;
        rc = gw_store_flush(s);
    }
    print_message("after %d round(s): flush %d, %lld left, %ld results and %ld alarms delivered\n",
                  round, rc, (long long)gw_store_count(s), results, alarms);
    gw_store_close(s);
    unmount_disk(disk);
    assert_true(round < 100);
    assert_int_equal(results, 100);
    assert_int_equal(alarms, 10);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_store_survives_reopen_and_fetches_in_order),
        cmocka_unit_test(test_store_keeps_the_learned_noise),
        cmocka_unit_test(test_store_cap_drops_raw_first_and_never_alarms),
        cmocka_unit_test(test_store_retention_keeps_alarms),
        cmocka_unit_test(test_store_corrupt_file_is_set_aside),
        cmocka_unit_test(test_store_retained_supersedes_unsent_state),
        cmocka_unit_test(test_store_fetches_alarms_apart),
        cmocka_unit_test(test_store_alarm_state_and_old_schema),
        cmocka_unit_test(test_store_unversioned_store_is_migrated),
        cmocka_unit_test(test_store_versioned_step_that_fails_is_an_error),
        cmocka_unit_test(test_store_batch_writes_a_cycle_at_once),
        cmocka_unit_test(test_store_batch_kept_while_the_file_refuses),
        cmocka_unit_test(test_store_that_cannot_be_written_is_an_error),
        cmocka_unit_test(test_store_cap_above_2_gb),
        cmocka_unit_test(test_store_full_disk_drops_raw_first),
        cmocka_unit_test(test_store_memory_keeps_alarms_while_the_file_refuses),
        cmocka_unit_test(test_store_backlog_refilling_a_freed_disk),
    };

    return cmocka_run_group_tests(tests, setup, teardown);
}
