/* SPDX-License-Identifier: MIT */
/* smamid-centre export: a table of the centre's database as CSV for a
 * report, written by PostgreSQL itself (COPY ... TO STDOUT, CSV, a header
 * line), so quoting and numbers are the database's, not ours. */
#ifndef CT_EXPORT_H
#define CT_EXPORT_H

#include <stddef.h>
#include <stdio.h>

enum ct_export_what { CT_EXPORT_RESULTS, CT_EXPORT_ALARMS, CT_EXPORT_GAPS };

struct ct_export_req {
    enum ct_export_what what;
    const char *site, *unit; /* NULL: every one */
    const char *from, *to;   /* times PostgreSQL reads as timestamptz; NULL: open */
};

/* "results", "alarms" or "gaps" into *ret: 0, or -1 for another word. */
int ct_export_what_parse(const char *s, enum ct_export_what *ret);

/* The query's rows as CSV into out: their number; -1 with the database's
 * words in err; -2 for a time PostgreSQL cannot read, named in err
 * ("--from 1st of May: invalid input syntax ..."). A time without a zone is
 * taken as UTC. */
long ct_export(const char *conninfo, const struct ct_export_req *r, FILE *out, char *err, size_t n);

/* A connection for a one-off query (export, report), its times in UTC, the
 * --from and --to times checked: the connection, or NULL with err
 * (*bad_time set when a time PostgreSQL cannot read is the cause). */
struct pg_conn;
struct pg_conn *ct_connect_query(const char *conninfo, const char *from, const char *to,
                                 char *err, size_t n, int *bad_time);

#endif
