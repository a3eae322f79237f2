/* SPDX-License-Identifier: MIT */
/* The centre's PostgreSQL (libpq): the tables and views of docs/centre.md,
 * created when missing, and one statement per kind of message, each its own
 * transaction, committed before the message is acknowledged. */
#ifndef CT_DB_H
#define CT_DB_H

#include <stddef.h>

#include "ct_ingest.h"

struct ct_db;

/* Connect and create what is missing; NULL with err when the database
 * cannot be reached or refuses the tables. settle_s and stale_s go into the
 * settings the real_gaps, unit_health and gateway_health views read. */
struct ct_db *ct_db_open(const char *conninfo, int settle_s, int stale_s, char *err, size_t n);
void ct_db_close(struct ct_db *db);

enum ct_stored { CT_STORED, CT_DUPLICATE, CT_REFUSED, CT_DB_DOWN };

/* One checked message (ct_check gave 0). CT_DB_DOWN when it is not committed
 * (the database is away: the caller keeps the message and tries again; the
 * connection is re-opened at most once a second); CT_REFUSED when the
 * database refuses this message itself (its words in ct_db_error: the
 * caller rejects it). */
enum ct_stored ct_db_store(struct ct_db *db, const struct ct_msg *m, const char *payload,
                           size_t len);
/* A message that failed its checks, kept with the reason. */
enum ct_stored ct_db_reject(struct ct_db *db, const char *topic, const char *payload, size_t len,
                            const char *why);

/* The real gaps (open settle_s after they were seen, at most 100) and the
 * late arrivals per unit of the last two days, into o as "real_gaps" and
 * "late_2d", and "database": "up"; or "database": "down" and -1. */
struct cJSON;
int ct_db_report(struct ct_db *db, struct cJSON *o);
/* The hourly rollups brought up to date (the hours with results received
 * since the last time, recomputed): the hours written, 0 when another ingest
 * has the turn, -1 with ct_db_error when the database failed. */
long ct_db_rollup(struct ct_db *db);

/* conninfo as a log may show it: every keyword but password (a libpq
 * connection string may hold one), or conninfo itself if libpq cannot read
 * it (it will say why on connecting). */
void ct_conninfo_shown(const char *conninfo, char *buf, size_t n);

/* The configuration's [unit SITE/UNIT] places into unit_place, replacing
 * those of the sites it names: 0, or -1 with ct_db_error. */
struct ct_config;
int ct_db_places(struct ct_db *db, const struct ct_config *c);

/* The database's words for the last failure. */
const char *ct_db_error(const struct ct_db *db);

#endif
