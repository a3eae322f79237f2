/* SPDX-License-Identifier: MIT */
/* smamid-centre report: one self-contained HTML page of a site over a time
 * range, for the monitoring room and for print (docs/centre.md, The
 * report): the site's overview (each unit's state, last result, alarm
 * level, data completeness and gaps; each gateway's state), then per unit
 * the change and the tilt with their ±2σ band, the velocity and the
 * temperature on one time axis, with the alarm events and the gaps marked.
 * Inline SVG and CSS: no network, no JavaScript. Each plot says how many
 * rows it draws (data-rows), each series how many points (data-points), so
 * a test can hold the page against the database. */
#ifndef CT_REPORT_H
#define CT_REPORT_H

#include <stddef.h>
#include <stdio.h>

struct ct_report_req {
    const char *site;     /* required */
    const char *from, *to; /* times PostgreSQL reads as timestamptz; NULL: the data's own */
};

/* The page into out: the number of units drawn; -1 with the database's words
 * in err; -2 for a time PostgreSQL cannot read (named in err). */
long ct_report(const char *conninfo, const struct ct_report_req *r, FILE *out, char *err,
               size_t n);

#endif
