/* SPDX-License-Identifier: MIT */
/*
 * The durable outbox (SQLite, WAL, synchronous=FULL): every message is
 * stored before it is published and deleted only after the broker's PUBACK.
 * Also the per-unit state that must survive a restart (sequence numbers,
 * baselines). Each thread opens its own handle on the same file.
 */
#ifndef GW_STORE_H
#define GW_STORE_H

#include <stddef.h>
#include <stdint.h>

#include "gw_baseline.h"

/* Kinds, in the order the size cap spares them (raw data goes first). */
enum gw_kind { GW_KIND_ALARM = 0, GW_KIND_RESULT = 1, GW_KIND_STATUS = 2, GW_KIND_RAW = 3 };

struct gw_store;

struct gw_msg {
    int64_t id;
    int kind, qos, retain;
    int64_t created_ms;
    char topic[256];
    char *payload; /* owned by the caller of gw_store_fetch: free() it */
    size_t len;
};

#define GW_ALARM_QUANTITIES 8 /* SMAMID_AQ_COUNT */

/* The in-place thermal fit a unit has made (host_thermal.h), kept across restarts. */
struct gw_thermal_fit {
    int valid;
    int tau_index;
    double k_gon_per_c[2], sigma_k[2], tmean_c, zero_gon[2];
};

struct gw_unit_persist {
    uint64_t seq;           /* last per-unit sequence number used */
    struct gw_baseline base;
    uint64_t alarm_seq;     /* last alarm event number used */
    uint8_t alarm_level[GW_ALARM_QUANTITIES]; /* current level per quantity */
    struct gw_thermal_fit thermal;
    /* the unit's learned noise (gw_noise_pack), written with this state when
     * not NULL: now and then, not with every result (it is kilobytes) */
    const void *noise;
    size_t noise_len;
    /* the physical unit the state was learnt on (its identity's serial; 0
     * not known yet): another unit under the name starts afresh */
    uint32_t serial;
};

/* One message to store. A retained one replaces any retained message on the
 * same topic not yet sent: only the newest state may reach the broker, and
 * live-first sending must not let an older one overwrite it. */
struct gw_put {
    int kind, qos, retain;
    const char *topic;
    const char *payload;
    size_t len;
    int64_t created_ms;
};

/* The schema version this gateway writes into a store (PRAGMA user_version):
 * a store of an older one is migrated at its open. */
int gw_store_schema_version(void);
/* Open (creating if needed). A file that fails SQLite's integrity check is
 * renamed aside (path.corrupt-TIMESTAMP), reported, and a new one created. */
int gw_store_open(const char *path, int64_t max_mb, struct gw_store **ret, char *err,
                  size_t errlen);
/* Another handle on the file of first, opened with gw_store_open (a bus's,
 * the deletes'): the same, without reading the whole file again, and
 * telling first's listener (gw_store_on_stored) of what it stores. */
int gw_store_attach(const struct gw_store *first, struct gw_store **ret, char *err,
                    size_t errlen);
/* This start's incarnation number, kept in the file: the wall clock in ms,
 * or one more than the last start's when the clock is behind it, so it
 * only grows while the outbox lives. Called once, at the start. */
int64_t gw_store_boot(struct gw_store *s, int64_t now_ms);
/* SQLite's words for the store's last failure ("no error" when none). */
const char *gw_store_error(const struct gw_store *s);
void gw_store_close(struct gw_store *s);

/* Store a message; with `unit` non-NULL also store that unit's state, in the
 * same transaction (so a crash never splits the two). */
int gw_store_put(struct gw_store *s, int kind, const char *topic, const char *payload, size_t len,
                 int qos, int retain, int64_t created_ms, const char *unit,
                 const struct gw_unit_persist *state);
/* Several messages and the unit's state in one transaction: a crash keeps
 * all or none (an alarm event and the level it moved to stay together). */
int gw_store_put_many(struct gw_store *s, const struct gw_put *msgs, int n, const char *unit,
                      const struct gw_unit_persist *state);
/* Batching, for the poll threads: from now on puts are kept in memory (put
 * returns 0) and gw_store_flush writes them in one transaction, so a poll
 * cycle costs one fsync rather than one per message. A crash loses at most
 * what was not flushed, with the unit state that goes with it: after a
 * restart the sequence numbers go on from the last message stored, without
 * a gap or a repeat. A flush that fails keeps everything for the next one
 * (returns -1); gw_store_close flushes. */
void gw_store_batch(struct gw_store *s);
int gw_store_flush(struct gw_store *s);
/* Flush when the oldest message kept has waited max_wait_s or more: a long
 * cycle still publishes its first results soon. 0, or as gw_store_flush. */
int gw_store_flush_due(struct gw_store *s, double max_wait_s);
/* This handle's commits reach the disk with the next durable one (another
 * handle's commit, a checkpoint) instead of an fsync each (WAL with
 * synchronous=NORMAL): for deleting delivered messages, where a power cut
 * costs at most sending some again. 0 or -1. */
int gw_store_lazy_commits(struct gw_store *s);
/* Call notify(ctx, n) from the storing thread each time this handle stores
 * n messages (a batching handle: at its flush). Handles attached to it later
 * (gw_store_attach) tell the same listener. */
void gw_store_on_stored(struct gw_store *s, void (*notify)(void *ctx, unsigned long n), void *ctx);
int gw_store_unit_load(struct gw_store *s, const char *unit, struct gw_unit_persist *st);
/* The unit's learned noise as last written, into buf: its length (0: none
 * kept, or longer than len), or -1. */
long gw_store_noise_load(struct gw_store *s, const char *unit, void *buf, size_t len);

/* Up to max messages with id > after_id, oldest first; live_since_ms ≥ 0
 * restricts to messages created since then, < 0 to those created before
 * -live_since_ms (the backlog). Returns how many, or -1. */
int gw_store_fetch(struct gw_store *s, int64_t after_id, int64_t live_since_ms, struct gw_msg *out,
                   int max);
/* Fetches between these two see one snapshot of the outbox, at the cost of
 * one read transaction (none is begun while the handle holds another). */
void gw_store_read_begin(struct gw_store *s);
void gw_store_read_end(struct gw_store *s);
/* Alarm messages only, id > after_id, oldest first: they go before anything else. */
int gw_store_fetch_alarms(struct gw_store *s, int64_t after_id, struct gw_msg *out, int max);
int gw_store_delete(struct gw_store *s, const int64_t *ids, int n);
int64_t gw_store_count(struct gw_store *s);
/* Apply the size cap and the retention (retention_days 0: none by age, for a
 * clock not yet trusted); returns rows deleted. */
int64_t gw_store_trim(struct gw_store *s, int retention_days, int64_t now_ms);
/* Keep free pages in the file (up to 4 MB) while the disk has room, for a
 * disk that others fill (gw_store_open does it; call it now and then). */
void gw_store_keep_reserve(struct gw_store *s);

#endif
