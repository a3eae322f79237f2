/* SPDX-License-Identifier: MIT */
#include "ct_export.h"

#include "ct_db.h"

#include <errno.h>
#include <libpq-fe.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Times as the gateways' messages write them (ISO 8601, UTC, ms), booleans
 * as true and false, and the columns a report reads; the payload stays in
 * the database. */
#define ISO(column)                                                                                \
    "to_char(" column " AT TIME ZONE 'UTC', 'YYYY-MM-DD\"T\"HH24:MI:SS.MS\"Z\"') AS " column
#define TIME_ISO ISO("time")
#define SEEN_ISO ISO("seen_after")

static const char *const select_of[] = {
    [CT_EXPORT_RESULTS] = "SELECT site, unit, seq, " TIME_ISO ", time_ms, gateway, method,"
                          " angle_gon, angle_deg, sigma_gon, change_gon, sigma_change_gon,"
                          /* the change before the gateway's thermal fit, where it made one
                           * (smamid calibrate field fits it again offline) */
                          " coalesce(change_raw_gon, change_gon) AS change_raw_gon,"
                          " acc_x_g, acc_y_g, acc_z_g, temperature_c, still::text AS still,"
                          " saturated::text AS saturated, alarm_level, late::text AS late"
                          " FROM results",
    [CT_EXPORT_ALARMS] = "SELECT site, unit, seq, " TIME_ISO ", time_ms, kind, quantity,"
                         " from_level, to_level, value, threshold, units FROM alarm_events",
    /* a gap has no time of its own: it is filtered by when it was seen */
    [CT_EXPORT_GAPS] =
        "SELECT site, unit, first_missing, last_missing, missing, " SEEN_ISO " FROM real_gaps",
};
static const char *const order_of[] = {
    [CT_EXPORT_RESULTS] = " ORDER BY site, unit, seq",
    [CT_EXPORT_ALARMS] = " ORDER BY site, unit, seq",
    [CT_EXPORT_GAPS] = " ORDER BY site, unit, first_missing",
};

int ct_export_what_parse(const char *s, enum ct_export_what *ret)
{
    static const char *const names[] = {"results", "alarms", "gaps"};
    size_t i;

    for (i = 0; i < sizeof(names) / sizeof(names[0]); i++)
        if (strcmp(s, names[i]) == 0) {
            *ret = (enum ct_export_what)i;
            return 0;
        }
    return -1;
}

/* " AND column op 'value'" with the value quoted by libpq, appended to sql;
 * -1 when it does not fit or libpq cannot quote it. */
static int add_cond(PGconn *c, char *sql, size_t n, const char *column, const char *op,
                    const char *value, const char *cast)
{
    char *lit;
    size_t len = strlen(sql);
    int w;

    if (value == NULL)
        return 0;
    lit = PQescapeLiteral(c, value, strlen(value));
    if (lit == NULL)
        return -1;
    w = snprintf(sql + len, n - len, " AND %s %s %s%s", column, op, lit, cast);
    PQfreemem(lit);
    return w < 0 || (size_t)w >= n - len ? -1 : 0;
}

/* A time PostgreSQL cannot read, named by its option before the database's
 * words. 0 when it reads, or when there is none. */
static int check_time(PGconn *c, const char *opt, const char *value, char *err, size_t n)
{
    const char *params[1] = {value};
    PGresult *res;
    int ok;

    if (value == NULL)
        return 0;
    res = PQexecParams(c, "SELECT $1::timestamptz", 1, NULL, params, NULL, NULL, 0);
    ok = PQresultStatus(res) == PGRES_TUPLES_OK;
    if (!ok) {
        const char *why = PQresultErrorField(res, PG_DIAG_MESSAGE_PRIMARY);

        snprintf(err, n, "%s %s: %s", opt, value, why != NULL ? why : PQresultErrorMessage(res));
    }
    PQclear(res);
    return ok ? 0 : -1;
}

PGconn *ct_connect_query(const char *conninfo, const char *from, const char *to, char *err,
                         size_t n, int *bad_time)
{
    PGconn *c = PQconnectdb(conninfo);
    PGresult *res;

    *bad_time = 0;
    if (PQstatus(c) != CONNECTION_OK) {
        char shown[512];

        ct_conninfo_shown(conninfo, shown, sizeof(shown));
        snprintf(err, n, "database (%s): %s", shown, PQerrorMessage(c));
        err[strcspn(err, "\n")] = '\0';
        PQfinish(c);
        return NULL;
    }
    /* a time without a zone is UTC's, as every time the centre writes */
    res = PQexec(c, "SET TimeZone = 'UTC'");
    PQclear(res);
    /* a month's partitions each compiled by JIT cost seconds (ct_db.c) */
    res = PQexec(c, "SET jit = off");
    PQclear(res);
    if (check_time(c, "--from", from, err, n) != 0 || check_time(c, "--to", to, err, n) != 0) {
        *bad_time = 1;
        PQfinish(c);
        return NULL;
    }
    return c;
}

long ct_export(const char *conninfo, const struct ct_export_req *r, FILE *out, char *err, size_t n)
{
    /* WHERE sees the table's columns, not the select list's text of them */
    const char *time_col = r->what == CT_EXPORT_GAPS ? "seen_after" : "time";
    char sql[2048];
    int bad_time;
    PGconn *c = ct_connect_query(conninfo, r->from, r->to, err, n, &bad_time);
    PGresult *res;
    long rows = -1;
    size_t len;
    char *buf;
    int got;

    if (c == NULL)
        return bad_time ? -2 : -1;
    snprintf(sql, sizeof(sql), "COPY (%s WHERE true", select_of[r->what]);
    if (add_cond(c, sql, sizeof(sql), "site", "=", r->site, "") != 0 ||
        add_cond(c, sql, sizeof(sql), "unit", "=", r->unit, "") != 0 ||
        add_cond(c, sql, sizeof(sql), time_col, ">=", r->from, "::timestamptz") != 0 ||
        add_cond(c, sql, sizeof(sql), time_col, "<", r->to, "::timestamptz") != 0 ||
        (len = strlen(sql),
         (size_t)snprintf(sql + len, sizeof(sql) - len, "%s) TO STDOUT WITH (FORMAT csv, HEADER)",
                          order_of[r->what]) >= sizeof(sql) - len)) {
        snprintf(err, n, "the query does not fit %zu bytes", sizeof(sql));
        PQfinish(c);
        return -1;
    }
    res = PQexec(c, sql);
    if (PQresultStatus(res) != PGRES_COPY_OUT) {
        snprintf(err, n, "%s", PQresultErrorMessage(res));
        err[strcspn(err, "\n")] = '\0';
        PQclear(res);
        PQfinish(c);
        return -1;
    }
    PQclear(res);
    /* one row a chunk; the first is the header */
    while ((got = PQgetCopyData(c, &buf, 0)) > 0) {
        int ok = fwrite(buf, 1, (size_t)got, out) == (size_t)got;

        PQfreemem(buf);
        if (!ok) {
            snprintf(err, n, "writing: %s", strerror(errno));
            PQfinish(c); /* ends the copy on the server too */
            return -1;
        }
    }
    res = PQgetResult(c);
    if (got == -1 && PQresultStatus(res) == PGRES_COMMAND_OK) {
        rows = strtol(PQcmdTuples(res), NULL, 10);
    } else {
        snprintf(err, n, "%s", PQresultErrorMessage(res));
        err[strcspn(err, "\n")] = '\0';
    }
    PQclear(res);
    PQfinish(c);
    return rows;
}
