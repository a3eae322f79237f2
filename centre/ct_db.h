/* SPDX-License-Identifier: MIT */
/* The centre's PostgreSQL (libpq): the tables and views of docs/centre.md,
 * created when missing, and one statement per kind of message: many to a
 * transaction from the journal (ct_db_batch_begin), or each its own. */
#ifndef CT_DB_H
#define CT_DB_H

#include <stddef.h>
#include <stdint.h>

#include "ct_ingest.h"

struct ct_db;

struct ct_config;

/* Connect and create what is missing; NULL with err when the database
 * cannot be reached or refuses the tables. The configuration's settle_s,
 * stale_s, keep_months and payload_months go into the settings the views
 * and the retention read; payload says whether results keep theirs. */
struct ct_db *ct_db_open(const struct ct_config *c, char *err, size_t n);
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

/* Many messages in one transaction (the journal's drain, smamid_centre.c),
 * sent as one pipeline: begin, then ct_db_store and ct_db_reject as for one
 * (each returns CT_STORED once sent, or CT_DB_DOWN), then end, which
 * records in the same transaction how far into the journal named journal
 * (generation gen, offset end) the database now holds, commits, and reads
 * every outcome: CT_STORED with *ret_repeats the stores that changed
 * nothing (repeats, older states); CT_REFUSED when the database refused one
 * of its messages (ct_db_error: nothing is committed; abort, then take the
 * messages one to a batch, rejecting the one refused alone); CT_DB_DOWN
 * (nothing of the batch is known to be committed: it is taken again, and
 * what was committed of it comes back as repeats). At most 1000 messages. */
enum ct_stored ct_db_batch_begin(struct ct_db *db);
enum ct_stored ct_db_batch_end(struct ct_db *db, const char *journal, uint64_t gen, uint64_t end,
                               unsigned *ret_repeats);
void ct_db_batch_abort(struct ct_db *db);
/* Where the journal's drain reached: 0 with gen and end, 1 none recorded
 * (both 0), -1 the database failed (ct_db_error). */
int ct_db_journal_at(struct ct_db *db, const char *journal, uint64_t *ret_gen, uint64_t *ret_end);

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
