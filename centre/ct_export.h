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

#endif
