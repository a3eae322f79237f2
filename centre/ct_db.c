/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "ct_db.h"

#include <cjson/cJSON.h>
#include <libpq-fe.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "host_clock.h"
#include "host_log.h"

struct ct_db {
    PGconn *pg;
    char conninfo[1024];
    int settle_s;
    double next_try; /* host_mono() of the next reconnection */
    int down_told;
    char err[512];
};

/* Results and alarm events are rows keyed by (site, unit, seq): a QoS 1
 * repeat, a backlog sent again after a gateway restart or a second ingest's
 * copy is a no-op. The states are one row per unit, replaced only by a newer
 * message (a retained state delivered after a live one never goes back). */
static const char schema[] =
    "CREATE TABLE IF NOT EXISTS results ("
    " site text NOT NULL, unit text NOT NULL, seq bigint NOT NULL,"
    " time_ms bigint NOT NULL, time timestamptz NOT NULL,"
    " received timestamptz NOT NULL DEFAULT now(),"
    " late boolean NOT NULL DEFAULT false,"
    " gateway text, unit_window_seq bigint, method text,"
    " angle_gon float8, angle_deg float8, sigma_gon float8,"
    " change_gon float8, sigma_change_gon float8,"
    " acc_x_g float8, acc_y_g float8, acc_z_g float8, temperature_c float8,"
    " still boolean, saturated boolean, alarm_level integer,"
    " payload jsonb NOT NULL, PRIMARY KEY (site, unit, seq));"
    "CREATE INDEX IF NOT EXISTS results_time ON results (site, unit, time);"
    /* the status report looks at the last two days only (ct_db_report) */
    "CREATE INDEX IF NOT EXISTS results_received ON results (received);"
    "CREATE TABLE IF NOT EXISTS alarm_events ("
    " site text NOT NULL, unit text NOT NULL, seq bigint NOT NULL,"
    " time_ms bigint NOT NULL, time timestamptz NOT NULL,"
    " received timestamptz NOT NULL DEFAULT now(),"
    " quantity text, kind text, from_level integer, to_level integer,"
    " value float8, threshold float8, units text,"
    " payload jsonb NOT NULL, PRIMARY KEY (site, unit, seq));"
    "CREATE TABLE IF NOT EXISTS alarm_state ("
    " site text NOT NULL, unit text NOT NULL, time_ms bigint NOT NULL,"
    " received timestamptz NOT NULL DEFAULT now(), level integer, name text,"
    " payload jsonb NOT NULL, PRIMARY KEY (site, unit));"
    "CREATE TABLE IF NOT EXISTS unit_status ("
    " site text NOT NULL, unit text NOT NULL, time_ms bigint NOT NULL,"
    " received timestamptz NOT NULL DEFAULT now(), status text, reason text,"
    " payload jsonb NOT NULL, PRIMARY KEY (site, unit));"
    "CREATE TABLE IF NOT EXISTS gateway_status ("
    " site text NOT NULL, gateway text NOT NULL, time_ms bigint NOT NULL,"
    " received timestamptz NOT NULL DEFAULT now(), status text,"
    " payload jsonb NOT NULL, PRIMARY KEY (site, gateway));"
    "CREATE TABLE IF NOT EXISTS rejected ("
    " id bigserial PRIMARY KEY, received timestamptz NOT NULL DEFAULT now(),"
    " topic text NOT NULL, payload bytea NOT NULL, reason text NOT NULL);"
    "CREATE TABLE IF NOT EXISTS settings (key text PRIMARY KEY, value text NOT NULL);"
    /* a missing run of sequence numbers, seen once the result after it came */
    "CREATE OR REPLACE VIEW gaps AS"
    " SELECT site, unit, prev + 1 AS first_missing, seq - 1 AS last_missing,"
    "  seq - prev - 1 AS missing, received AS seen_after FROM ("
    "  SELECT site, unit, seq, received,"
    "   lag(seq) OVER (PARTITION BY site, unit ORDER BY seq) AS prev FROM results) s"
    " WHERE seq - prev > 1;"
    /* the backlog follows live results after an outage: a gap is real only
     * when it is still open settle_s after it was seen */
    "CREATE OR REPLACE VIEW real_gaps AS"
    " SELECT g.* FROM gaps g WHERE g.seen_after < now() - make_interval(secs =>"
    "  coalesce((SELECT value::float8 FROM settings WHERE key = 'settle_s'), 600));"
    "CREATE OR REPLACE VIEW last_tilt AS"
    " SELECT DISTINCT ON (site, unit) * FROM results ORDER BY site, unit, seq DESC;";

enum { ST_RESULT, ST_EVENT, ST_ALARM, ST_STATUS, ST_GATEWAY, ST_REJECT, ST_COUNT };

/* Each takes $1 the payload (jsonb), $2 the site, $3 the unit or gateway. */
static const char *const statement[ST_COUNT] = {
    "INSERT INTO results (site, unit, seq, time_ms, time, gateway, unit_window_seq, method,"
    " angle_gon, angle_deg, sigma_gon, change_gon, sigma_change_gon, acc_x_g, acc_y_g, acc_z_g,"
    " temperature_c, still, saturated, alarm_level, late, payload)"
    " SELECT $2, $3, (p->>'seq')::bigint, (p->>'time_ms')::bigint,"
    "  to_timestamp((p->>'time_ms')::bigint / 1000.0), p->>'gateway',"
    "  (p->>'unit_window_seq')::bigint, p->>'method',"
    "  (p#>>'{angle,gon}')::float8, (p#>>'{angle,deg}')::float8,"
    "  (p#>>'{angle,sigma_gon}')::float8, (p#>>'{change,gon}')::float8,"
    "  (p#>>'{change,sigma_gon}')::float8, (p#>>'{acc_g,x}')::float8,"
    "  (p#>>'{acc_g,y}')::float8, (p#>>'{acc_g,z}')::float8, (p->>'temperature_c')::float8,"
    "  (p#>>'{quality,still}')::boolean, (p#>>'{quality,saturated}')::boolean,"
    "  (p#>>'{alarm,level}')::integer,"
    /* late: a newer result of the unit was here first (the backlog after an outage) */
    "  EXISTS (SELECT 1 FROM results r WHERE r.site = $2 AND r.unit = $3"
    "   AND r.seq > (p->>'seq')::bigint), p"
    " FROM (SELECT $1::jsonb AS p) s ON CONFLICT (site, unit, seq) DO NOTHING",
    "INSERT INTO alarm_events (site, unit, seq, time_ms, time, quantity, kind, from_level,"
    " to_level, value, threshold, units, payload)"
    " SELECT $2, $3, (p->>'seq')::bigint, (p->>'time_ms')::bigint,"
    "  to_timestamp((p->>'time_ms')::bigint / 1000.0), p->>'quantity', p->>'kind',"
    "  (p#>>'{from,level}')::integer, (p#>>'{to,level}')::integer,"
    "  CASE jsonb_typeof(p->'value') WHEN 'number' THEN (p->>'value')::float8"
    "   WHEN 'boolean' THEN CASE WHEN (p->>'value')::boolean THEN 1 ELSE 0 END END,"
    "  (p->>'threshold')::float8, p->>'units', p"
    " FROM (SELECT $1::jsonb AS p) s ON CONFLICT (site, unit, seq) DO NOTHING",
    "INSERT INTO alarm_state (site, unit, time_ms, level, name, payload)"
    " SELECT $2, $3, (p->>'time_ms')::bigint, (p->>'level')::integer, p->>'name', p"
    " FROM (SELECT $1::jsonb AS p) s ON CONFLICT (site, unit) DO UPDATE SET"
    " time_ms = EXCLUDED.time_ms, level = EXCLUDED.level, name = EXCLUDED.name,"
    " payload = EXCLUDED.payload, received = now() WHERE alarm_state.time_ms <= EXCLUDED.time_ms",
    "INSERT INTO unit_status (site, unit, time_ms, status, reason, payload)"
    " SELECT $2, $3, (p->>'time_ms')::bigint, p->>'status', p->>'reason', p"
    " FROM (SELECT $1::jsonb AS p) s ON CONFLICT (site, unit) DO UPDATE SET"
    " time_ms = EXCLUDED.time_ms, status = EXCLUDED.status, reason = EXCLUDED.reason,"
    " payload = EXCLUDED.payload, received = now() WHERE unit_status.time_ms <= EXCLUDED.time_ms",
    "INSERT INTO gateway_status (site, gateway, time_ms, status, payload)"
    " SELECT $2, $3, (p->>'time_ms')::bigint, p->>'status', p"
    " FROM (SELECT $1::jsonb AS p) s ON CONFLICT (site, gateway) DO UPDATE SET"
    " time_ms = EXCLUDED.time_ms, status = EXCLUDED.status, payload = EXCLUDED.payload,"
    " received = now() WHERE gateway_status.time_ms <= EXCLUDED.time_ms",
    "INSERT INTO rejected (topic, payload, reason) VALUES ($1, $2, $3)"};

static void note(struct ct_db *db, const char *what)
{
    snprintf(db->err, sizeof(db->err), "%s: %s", what,
             db->pg != NULL ? PQerrorMessage(db->pg) : "no connection");
    db->err[strcspn(db->err, "\n")] = '\0';
}

static int run(struct ct_db *db, const char *sql)
{
    PGresult *r = PQexec(db->pg, sql);
    int ok = PQresultStatus(r) == PGRES_COMMAND_OK || PQresultStatus(r) == PGRES_TUPLES_OK;

    if (!ok)
        note(db, "database");
    PQclear(r);
    return ok ? 0 : -1;
}

/* PostgreSQL's notices ("relation already exists, skipping" at every
 * start) are not the operator's business; its errors come back as results. */
static void quiet(void *arg, const char *message)
{
    (void)arg;
    (void)message;
}

/* connect_db's steps; a failure leaves the connection to it */
static int connect_steps(struct ct_db *db)
{
    char sql[160], name[8];
    int i;

    if (db->pg != NULL)
        PQfinish(db->pg);
    db->pg = PQconnectdb(db->conninfo);
    if (PQstatus(db->pg) != CONNECTION_OK) {
        note(db, "cannot connect");
        return -1;
    }
    PQsetNoticeProcessor(db->pg, quiet, NULL);
    /* two ingests starting together must not race on CREATE: one at a time */
    snprintf(sql, sizeof(sql),
             "INSERT INTO settings VALUES ('settle_s', '%d') ON CONFLICT (key) DO UPDATE "
             "SET value = EXCLUDED.value",
             db->settle_s);
    if (run(db, "BEGIN") != 0 || run(db, "SELECT pg_advisory_xact_lock(580120)") != 0 ||
        run(db, schema) != 0 || run(db, sql) != 0 || run(db, "COMMIT") != 0)
        return -1;
    for (i = 0; i < ST_COUNT; i++) {
        PGresult *r;

        snprintf(name, sizeof(name), "s%d", i);
        r = PQprepare(db->pg, name, statement[i], 3, NULL);
        if (PQresultStatus(r) != PGRES_COMMAND_OK) {
            note(db, "prepare");
            PQclear(r);
            return -1;
        }
        PQclear(r);
    }
    return 0;
}

/* Connect, create what is missing, prepare the statements: 0, or -1 with
 * db->err and no connection (one half set up would look usable). */
static int connect_db(struct ct_db *db)
{
    if (connect_steps(db) == 0)
        return 0;
    PQfinish(db->pg);
    db->pg = NULL;
    return -1;
}

struct ct_db *ct_db_open(const char *conninfo, int settle_s, char *err, size_t n)
{
    struct ct_db *db = calloc(1, sizeof(*db));

    if (db == NULL) {
        snprintf(err, n, "out of memory");
        return NULL;
    }
    snprintf(db->conninfo, sizeof(db->conninfo), "%s", conninfo);
    db->settle_s = settle_s;
    if (connect_db(db) != 0) {
        snprintf(err, n, "%s", db->err);
        ct_db_close(db);
        return NULL;
    }
    return db;
}

void ct_db_close(struct ct_db *db)
{
    if (db == NULL)
        return;
    PQfinish(db->pg);
    free(db);
}

const char *ct_db_error(const struct ct_db *db)
{
    return db->err;
}

/* A connection that failed is opened again at most once a second; the
 * caller keeps what it could not store meanwhile. */
static int usable(struct ct_db *db)
{
    if (db->pg != NULL && PQstatus(db->pg) == CONNECTION_OK)
        return 1;
    if (host_mono() < db->next_try)
        return 0;
    db->next_try = host_mono() + 1;
    if (connect_db(db) != 0) {
        if (!db->down_told)
            host_log(LOG_ERR, "database: %s (retrying every second; messages wait)", db->err);
        db->down_told = 1;
        return 0;
    }
    if (db->down_told)
        host_log(LOG_NOTICE, "database: connected again");
    db->down_told = 0;
    return 1;
}

static enum ct_stored exec_prepared(struct ct_db *db, int st, const char *const *values,
                                    const int *lengths, const int *formats)
{
    char name[8];
    PGresult *r;
    enum ct_stored rc;

    if (!usable(db))
        return CT_DB_DOWN;
    snprintf(name, sizeof(name), "s%d", st);
    /* autocommit: the row is durable when this returns (synchronous_commit
     * as the database has it) */
    r = PQexecPrepared(db->pg, name, 3, values, lengths, formats, 0);
    if (PQresultStatus(r) != PGRES_COMMAND_OK) {
        const char *state = PQresultErrorField(r, PG_DIAG_SQLSTATE);

        note(db, "store");
        PQclear(r);
        /* The database refusing this message (a value jsonb cannot hold, a
         * number out of its type's range: SQLSTATE classes 22, 23) would
         * refuse it again: the caller keeps it apart. Anything else (the
         * connection, a shutdown, a full disk) is the database's state, not
         * the message's: it waits, on a fresh connection. */
        if (PQstatus(db->pg) == CONNECTION_OK && state != NULL &&
            (strncmp(state, "22", 2) == 0 || strncmp(state, "23", 2) == 0))
            return CT_REFUSED;
        host_log(LOG_WARNING, "database: %s", db->err);
        PQfinish(db->pg);
        db->pg = NULL;
        return CT_DB_DOWN;
    }
    rc = strcmp(PQcmdTuples(r), "0") == 0 ? CT_DUPLICATE : CT_STORED;
    PQclear(r);
    return rc;
}

enum ct_stored ct_db_store(struct ct_db *db, const struct ct_msg *m, const char *payload,
                           size_t len)
{
    static const int kind_st[] = {ST_RESULT, ST_EVENT, ST_ALARM, ST_STATUS, ST_GATEWAY};
    const char *values[3];
    enum ct_stored rc;
    char *text;

    if (m->kind >= CT_IGNORED)
        return CT_DUPLICATE; /* nothing of it has a table */
    /* libpq takes text NUL-terminated; paho's payload is not */
    text = malloc(len + 1);
    if (text == NULL)
        return CT_DB_DOWN; /* kept and tried again, as when the database is away */
    memcpy(text, payload, len);
    text[len] = '\0';
    values[0] = text;
    values[1] = m->site;
    values[2] = m->unit;
    rc = exec_prepared(db, kind_st[m->kind], values, NULL, NULL);
    free(text);
    return rc;
}

enum ct_stored ct_db_reject(struct ct_db *db, const char *topic, const char *payload, size_t len,
                            const char *why)
{
    const char *values[3] = {topic, payload, why};
    const int lengths[3] = {0, (int)len, 0}, formats[3] = {0, 1, 0}; /* the payload as bytes */

    return exec_prepared(db, ST_REJECT, values, lengths, formats);
}

/* The real gaps and the late arrivals of the last two days: what the
 * status topic says. The whole table's view (real_gaps) would scan every
 * result ever stored at each report. */
static const char report_gaps[] =
    "SELECT site, unit, prev + 1, seq - 1 FROM ("
    " SELECT site, unit, seq, received,"
    "  lag(seq) OVER (PARTITION BY site, unit ORDER BY seq) AS prev"
    " FROM results WHERE received > now() - interval '2 days') s"
    " WHERE seq - prev > 1 AND received < now() - make_interval(secs => $1::float8)"
    " ORDER BY site, unit, prev LIMIT 100";
static const char report_late[] =
    "SELECT site, unit, count(*) FROM results"
    " WHERE late AND received > now() - interval '2 days' GROUP BY site, unit ORDER BY 1, 2";

static int report_rows(struct ct_db *db, const char *sql, cJSON *arr, int gaps)
{
    char settle[16];
    const char *values[1] = {settle};
    PGresult *r;
    int i;

    snprintf(settle, sizeof(settle), "%d", db->settle_s);
    r = PQexecParams(db->pg, sql, gaps ? 1 : 0, NULL, gaps ? values : NULL, NULL, NULL, 0);
    if (PQresultStatus(r) != PGRES_TUPLES_OK) {
        note(db, "report");
        PQclear(r);
        return -1;
    }
    for (i = 0; i < PQntuples(r); i++) {
        cJSON *o = cJSON_CreateObject();

        cJSON_AddStringToObject(o, "site", PQgetvalue(r, i, 0));
        cJSON_AddStringToObject(o, "unit", PQgetvalue(r, i, 1));
        if (gaps) {
            cJSON_AddRawToObject(o, "first_missing", PQgetvalue(r, i, 2));
            cJSON_AddRawToObject(o, "last_missing", PQgetvalue(r, i, 3));
        } else {
            cJSON_AddRawToObject(o, "late", PQgetvalue(r, i, 2));
        }
        cJSON_AddItemToArray(arr, o);
    }
    PQclear(r);
    return 0;
}

int ct_db_report(struct ct_db *db, cJSON *o)
{
    if (!usable(db) ||
        report_rows(db, report_gaps, cJSON_AddArrayToObject(o, "real_gaps"), 1) != 0 ||
        report_rows(db, report_late, cJSON_AddArrayToObject(o, "late_2d"), 0) != 0) {
        cJSON_DeleteItemFromObject(o, "real_gaps");
        cJSON_DeleteItemFromObject(o, "late_2d");
        cJSON_AddStringToObject(o, "database", "down");
        return -1;
    }
    cJSON_AddStringToObject(o, "database", "up");
    return 0;
}

void ct_conninfo_shown(const char *conninfo, char *buf, size_t n)
{
    PQconninfoOption *opts = PQconninfoParse(conninfo, NULL), *o;
    size_t len = 0;

    if (opts == NULL) {
        snprintf(buf, n, "%s", conninfo);
        return;
    }
    buf[0] = '\0';
    for (o = opts; o->keyword != NULL && len < n; o++) {
        if (o->val == NULL || o->val[0] == '\0' || strcmp(o->keyword, "password") == 0)
            continue;
        len += (size_t)snprintf(buf + len, n - len, "%s%s=%s", len ? " " : "", o->keyword, o->val);
    }
    PQconninfoFree(opts);
}
