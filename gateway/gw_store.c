/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "gw_store.h"

#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <time.h>
#include <unistd.h>

#include "gw_pending.h"
#include "host_clock.h"
#include "host_log.h"


/* A cycle's puts are written together once they exceed this, and at most
 * PENDING_MAX wait in memory while the file cannot be written: beyond it
 * room is made by priority (gw_pending.h), and a put that finds none fails
 * (its caller goes on without it). While writing fails, only the end of a
 * cycle tries again: a retry per put would rewrite megabytes for every
 * message. */
#define PENDING_FLUSH ((size_t)1 << 20)
#define PENDING_MAX ((size_t)16 << 20)
/* What waits is written this much a transaction: a backlog bigger than the
 * disk's room goes in as far as it fits and leaves memory as it does (one
 * transaction of it all needs room for all of it in the WAL, or nothing). */
#define WRITE_CHUNK ((size_t)256 << 10)

struct gw_store {
    sqlite3 *db;
    char path[600];
    int64_t max_mb;
    /* told each time this handle stores messages (gw_store_on_stored): the
     * listener of the handle it was attached to */
    void (*notify)(void *ctx, unsigned long n);
    void *notify_ctx;
    char err[256]; /* SQLite's words for the last failure, taken before a reset clears them */
    int errcode; /* SQLite's primary result code of that failure */
    int batching, flush_failing, refusing;
    unsigned long reliefs;                  /* full disks met (relieve) */
    int reserve_told;
    /* a file beside the store that holds disk room for deletes (room_keep):
     * a DELETE needs room in the WAL, and on a disk the backlog refilled
     * there is none, so nothing delivered could go and nothing new come in */
    char room[620];
    int room_told;
    struct gw_pending q; /* what waits in memory for the next flush */
    double pending_since; /* host_mono() of the oldest pending call */
    sqlite3_stmt *put, *supersede, *fetch_live, *fetch_old, *fetch_alarm, *del, *unit_put,
        *unit_get, *begin, *commit, *begin_read, *noise_put, *noise_get;
    int reading; /* a read transaction of gw_store_read_begin() is open */
};

static const char schema[] =
    "PRAGMA journal_mode=WAL;"
    "PRAGMA synchronous=FULL;"
    "CREATE TABLE IF NOT EXISTS outbox ("
    "  id INTEGER PRIMARY KEY AUTOINCREMENT,"
    "  kind INTEGER NOT NULL, qos INTEGER NOT NULL, retain INTEGER NOT NULL,"
    "  created_ms INTEGER NOT NULL, topic TEXT NOT NULL, payload BLOB NOT NULL);"
    "CREATE INDEX IF NOT EXISTS outbox_created ON outbox(created_ms);"
    "CREATE INDEX IF NOT EXISTS outbox_retained ON outbox(topic) WHERE retain = 1;"
    "CREATE INDEX IF NOT EXISTS outbox_alarm ON outbox(id) WHERE kind = 0;"
    "CREATE TABLE IF NOT EXISTS unit_state ("
    "  unit TEXT PRIMARY KEY, seq INTEGER NOT NULL, have_baseline INTEGER NOT NULL,"
    "  bx INTEGER, by INTEGER, bz INTEGER, sx INTEGER, sy INTEGER, sz INTEGER);"
    /* the gateway's incarnations (gw_store_boot): one row, the last one's number */
    "CREATE TABLE IF NOT EXISTS boot (id INTEGER PRIMARY KEY CHECK (id = 1), boot_ms INTEGER);"
    /* each unit's learned slow noise (gw_noise_pack), written now and then */
    "CREATE TABLE IF NOT EXISTS unit_noise (unit TEXT PRIMARY KEY, noise BLOB NOT NULL);";

/* What was added to the schema since the first store, in order. The file says
 * how many it has had (PRAGMA user_version, the store's schema version), so
 * a gateway applies only the ones after that, all or none, and an upgrade
 * that cannot apply one says which. Append only: a step is never changed or
 * removed once released, and each only adds (a column with its default, a
 * table), so that a gateway of an older release still runs on the file after
 * a downgrade. */
static const char *const migrations[] = {
    "ALTER TABLE unit_state ADD COLUMN alarm_seq INTEGER NOT NULL DEFAULT 0",
    "ALTER TABLE unit_state ADD COLUMN alarms TEXT NOT NULL DEFAULT ''",
    /* the baseline's flat parts (smamid_acc3.flat_ug_q8): 0, Gaussian, before */
    "ALTER TABLE unit_state ADD COLUMN fx INTEGER NOT NULL DEFAULT 0",
    "ALTER TABLE unit_state ADD COLUMN fy INTEGER NOT NULL DEFAULT 0",
    "ALTER TABLE unit_state ADD COLUMN fz INTEGER NOT NULL DEFAULT 0",
    /* the in-place thermal fit: "" or its numbers (put_unit) */
    "ALTER TABLE unit_state ADD COLUMN thermal TEXT NOT NULL DEFAULT ''",
    /* the physical unit the state belongs to (issue 32: a bench box taken to a
     * site inherited its bench units' baselines under the same names) */
    "ALTER TABLE unit_state ADD COLUMN serial INTEGER NOT NULL DEFAULT 0"};
#define STORE_VERSION ((int)(sizeof(migrations) / sizeof(migrations[0])))
/* Release 0.1.0 and before wrote no version: such a file has had some of the
 * first steps, and "duplicate column" from those is expected. */
#define STORE_UNVERSIONED_STEPS 7

int gw_store_schema_version(void)
{
    return STORE_VERSION;
}

static int prepare(struct gw_store *s, sqlite3_stmt **st, const char *sql)
{
    return sqlite3_prepare_v2(s->db, sql, -1, st, NULL);
}

/* SQLite's process-wide memory settings, before its first handle: each
 * handle would take 20 pages of cache in one block at its first transaction
 * (87 kB) and 120 kB of lookaside slots, whether it needs them or not; the
 * gateway holds four handles (issue 14: 0.3 MB of its RSS). Without the
 * block, cache pages are taken as they are used. */
static void sqlite_memory_once(void)
{
    sqlite3_config(SQLITE_CONFIG_PAGECACHE, NULL, 0, 0);
    sqlite3_config(SQLITE_CONFIG_LOOKASIDE, 128, 32);
}

/* The WAL's frames between two automatic checkpoints (4 kB pages: 2 MB);
 * the disk kept free beyond the file's growth, which the WAL may take
 * before a checkpoint writes the growth into the file (growth_limit). */
#define WAL_CHECKPOINT_PAGES "512"
#define GROWTH_MARGIN ((int64_t)4 << 20)

static int open_db(const char *path, sqlite3 **db)
{
    static pthread_once_t once = PTHREAD_ONCE_INIT;
    int rc;

    pthread_once(&once, sqlite_memory_once);
    rc = sqlite3_open_v2(path, db,
                         SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX, NULL);

    if (rc == SQLITE_OK) {
        sqlite3_busy_timeout(*db, 10000);
        /* SQLite's default cache is 2 MB a handle, and the start's
         * quick_check and reserve filled the first one: 2.7 MB of the
         * gateway's 3.6 MB of heap at 32 units (issue 14). A handle works
         * at the ends of the outbox (the newest rows, the oldest unsent):
         * 256 kB holds those paths many times over. */
        sqlite3_exec(*db, "PRAGMA cache_size = -256", NULL, NULL, NULL);
        /* a checkpoint every 2 MB of WAL, not SQLite's 4 MB: what the WAL
         * may take of the disk between two is within GROWTH_MARGIN */
        sqlite3_exec(*db, "PRAGMA wal_autocheckpoint = " WAL_CHECKPOINT_PAGES, NULL, NULL, NULL);
    }
    return rc;
}

/* quick_check reads every page: a torn or foreign file shows here. */
static int healthy(sqlite3 *db)
{
    sqlite3_stmt *st;
    int ok = 0;

    if (sqlite3_prepare_v2(db, "PRAGMA quick_check", -1, &st, NULL) != SQLITE_OK)
        return 0;
    if (sqlite3_step(st) == SQLITE_ROW)
        ok = strcmp((const char *)sqlite3_column_text(st, 0), "ok") == 0;
    sqlite3_finalize(st);
    return ok;
}

static int exec(struct gw_store *s, const char *sql);
static int step_done(struct gw_store *s, sqlite3_stmt *st);

static int schema_version(sqlite3 *db)
{
    sqlite3_stmt *st;
    int v = -1;

    if (sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &st, NULL) != SQLITE_OK)
        return -1;
    if (sqlite3_step(st) == SQLITE_ROW)
        v = sqlite3_column_int(st, 0);
    sqlite3_finalize(st);
    return v;
}

/* A store that holds something (not one made a moment ago). */
static int has_units(sqlite3 *db)
{
    sqlite3_stmt *st;
    int any = 0;

    if (sqlite3_prepare_v2(db,
                           "SELECT 1 FROM unit_state UNION ALL SELECT 1 FROM outbox LIMIT 1", -1,
                           &st, NULL) != SQLITE_OK)
        return 0;
    any = sqlite3_step(st) == SQLITE_ROW;
    sqlite3_finalize(st);
    return any;
}

/* The steps after the file's version, in one transaction with the new
 * version: a gateway killed in the middle leaves the file as it was. */
static int migrate(struct gw_store *s, const char *path, int first, char *err, size_t errlen)
{
    int from, i;
    char *msg = NULL, sql[40];

    if (exec(s, "BEGIN IMMEDIATE") != 0) {
        snprintf(err, errlen, "store %s: %s", path, s->err);
        return -1;
    }
    from = schema_version(s->db);
    if (from > STORE_VERSION && first) /* said once, not by every handle of the gateway */
        host_log(LOG_WARNING,
                 "store %s has schema version %d, this gateway knows %d (a downgrade?): "
                 "running on it, the newer columns left as they are",
                 path, from, STORE_VERSION);
    for (i = from < 0 ? 0 : from; i < STORE_VERSION; i++) {
        if (sqlite3_exec(s->db, migrations[i], NULL, NULL, &msg) == SQLITE_OK)
            continue;
        if (from == 0 && i < STORE_UNVERSIONED_STEPS && msg != NULL &&
            strstr(msg, "duplicate column") != NULL) {
            sqlite3_free(msg);
            msg = NULL;
            continue;
        }
        snprintf(err, errlen, "store %s: schema version %d to %d, step %d (%s): %s", path, from,
                 STORE_VERSION, i + 1, migrations[i], msg ? msg : sqlite3_errmsg(s->db));
        sqlite3_free(msg);
        sqlite3_exec(s->db, "ROLLBACK", NULL, NULL, NULL);
        return -1;
    }
    if (from < STORE_VERSION) {
        snprintf(sql, sizeof(sql), "PRAGMA user_version = %d", STORE_VERSION);
        if (exec(s, sql) != 0 || exec(s, "COMMIT") != 0) {
            snprintf(err, errlen, "store %s: schema version %d: %s", path, STORE_VERSION, s->err);
            sqlite3_exec(s->db, "ROLLBACK", NULL, NULL, NULL);
            return -1;
        }
        if (from > 0 || has_units(s->db))
            host_log(LOG_NOTICE, "store %s: schema version %d -> %d", path, from, STORE_VERSION);
        return 0;
    }
    return exec(s, "COMMIT") == 0 ? 0 : (snprintf(err, errlen, "store %s: %s", path, s->err), -1);
}

/* first: the process's first handle on the file, which checks every page,
 * sets a corrupt file aside and keeps the reserve; the others (one per bus,
 * the deletes) share what it found rather than read the whole file again. */
static int store_open(const char *path, int64_t max_mb, int first, struct gw_store **ret,
                      char *err, size_t errlen)
{
    struct gw_store *s = calloc(1, sizeof(*s));
    char *msg = NULL;

    if (s == NULL) {
        snprintf(err, errlen, "out of memory");
        return -1;
    }
    s->max_mb = max_mb;
    snprintf(s->path, sizeof(s->path), "%s", path);
    gw_pending_init(&s->q, PENDING_MAX);
    snprintf(s->room, sizeof(s->room), "%s-room", path);
    if (open_db(path, &s->db) != SQLITE_OK || (first && !healthy(s->db))) {
        char aside[600];

        sqlite3_close(s->db);
        s->db = NULL;
        snprintf(aside, sizeof(aside), "%s.corrupt-%ld", path, (long)time(NULL));
        if (rename(path, aside) == 0) {
            host_log(LOG_ERR, "store %s is unreadable or corrupt: kept as %s, starting a new one",
                     path, aside);
            {
                char side[620];

                /* the WAL and shared-memory files belong to the old one */
                snprintf(side, sizeof(side), "%s-wal", path);
                snprintf(aside, sizeof(aside), "%s.corrupt-%ld-wal", path, (long)time(NULL));
                rename(side, aside);
                snprintf(side, sizeof(side), "%s-shm", path);
                remove(side);
            }
        }
        if (open_db(path, &s->db) != SQLITE_OK) {
            snprintf(err, errlen, "store %s: %s", path, s->db ? sqlite3_errmsg(s->db) : "cannot open");
            gw_store_close(s);
            return -1;
        }
    }
    if (sqlite3_exec(s->db, schema, NULL, NULL, &msg) != SQLITE_OK) {
        snprintf(err, errlen, "store %s: %s", path, msg ? msg : sqlite3_errmsg(s->db));
        sqlite3_free(msg);
        gw_store_close(s);
        return -1;
    }
    if (migrate(s, path, first, err, errlen) != 0) {
        gw_store_close(s);
        return -1;
    }
    /* A store the gateway cannot write is an error at the start, not a
     * gateway that runs and publishes nothing: SQLite opens a file it may
     * only read read-only without a word, and says so only at the first write. */
    if (sqlite3_db_readonly(s->db, "main") == 1 || exec(s, "BEGIN IMMEDIATE") != 0 ||
        exec(s, "INSERT INTO unit_state(unit, seq, have_baseline) VALUES('', 0, 0)") != 0 ||
        exec(s, "ROLLBACK") != 0) {
        snprintf(err, errlen, "store %s cannot be written: %s", path,
                 sqlite3_db_readonly(s->db, "main") == 1 ? "read-only (permissions?)" : s->err);
        sqlite3_exec(s->db, "ROLLBACK", NULL, NULL, NULL);
        gw_store_close(s);
        return -1;
    }
    if (prepare(s, &s->put,
                "INSERT INTO outbox(kind, qos, retain, created_ms, topic, payload) "
                "VALUES(?,?,?,?,?,?)") ||
        prepare(s, &s->supersede, "DELETE FROM outbox WHERE retain = 1 AND topic = ?") ||
        prepare(s, &s->fetch_alarm,
                "SELECT id, kind, qos, retain, created_ms, topic, payload "
                "FROM outbox WHERE id > ? AND kind = 0 ORDER BY id LIMIT ?") ||
        prepare(s, &s->fetch_live,
                "SELECT id, kind, qos, retain, created_ms, topic, payload "
                "FROM outbox WHERE id > ? AND created_ms >= ? ORDER BY id LIMIT ?") ||
        prepare(s, &s->fetch_old,
                "SELECT id, kind, qos, retain, created_ms, topic, payload "
                "FROM outbox WHERE id > ? AND created_ms < ? ORDER BY id LIMIT ?") ||
        prepare(s, &s->del, "DELETE FROM outbox WHERE id = ?") ||
        /* prepared, not sqlite3_exec'd: compiling them took more
         * instructions than the messages they wrap (issue 14) */
        prepare(s, &s->begin, "BEGIN IMMEDIATE") || prepare(s, &s->commit, "COMMIT") ||
        prepare(s, &s->begin_read, "BEGIN") ||
        prepare(s, &s->unit_put,
                "INSERT OR REPLACE INTO unit_state(unit, seq, have_baseline, "
                "bx, by, bz, sx, sy, sz, alarm_seq, alarms, fx, fy, fz, thermal, serial) "
                "VALUES(?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)") ||
        prepare(s, &s->unit_get,
                "SELECT seq, have_baseline, bx, by, bz, sx, sy, sz, alarm_seq, "
                "alarms, fx, fy, fz, thermal, serial FROM unit_state WHERE unit = ?") ||
        prepare(s, &s->noise_put, "INSERT OR REPLACE INTO unit_noise(unit, noise) VALUES(?,?)") ||
        prepare(s, &s->noise_get, "SELECT noise FROM unit_noise WHERE unit = ?")) {
        snprintf(err, errlen, "store %s: %s", path, sqlite3_errmsg(s->db));
        gw_store_close(s);
        return -1;
    }
    if (first)
        gw_store_keep_reserve(s);
    *ret = s;
    return 0;
}

int gw_store_open(const char *path, int64_t max_mb, struct gw_store **ret, char *err,
                  size_t errlen)
{
    return store_open(path, max_mb, 1, ret, err, errlen);
}

int64_t gw_store_boot(struct gw_store *s, int64_t now_ms)
{
    sqlite3_stmt *st;
    int64_t last = 0, boot;

    if (prepare(s, &st, "SELECT boot_ms FROM boot WHERE id = 1") == SQLITE_OK) {
        if (sqlite3_step(st) == SQLITE_ROW)
            last = sqlite3_column_int64(st, 0);
        sqlite3_finalize(st);
    }
    /* the clock when it is right; one past the last when it went back (a box
     * without RTC starts in 1970 until NTP): a centre orders incarnations by it */
    boot = now_ms > last ? now_ms : last + 1;
    if (prepare(s, &st, "INSERT INTO boot VALUES (1, ?) ON CONFLICT (id) DO UPDATE SET "
                        "boot_ms = excluded.boot_ms") != SQLITE_OK)
        return boot;
    sqlite3_bind_int64(st, 1, boot);
    if (!step_done(s, st))
        host_log(LOG_WARNING, "store: the boot number is not kept: %s", s->err);
    sqlite3_finalize(st);
    return boot;
}

int gw_store_attach(const struct gw_store *first, struct gw_store **ret, char *err,
                    size_t errlen)
{
    if (store_open(first->path, first->max_mb, 0, ret, err, errlen) != 0)
        return -1;
    (*ret)->notify = first->notify;
    (*ret)->notify_ctx = first->notify_ctx;
    return 0;
}

void gw_store_close(struct gw_store *s)
{
    if (s == NULL)
        return;
    if (gw_store_flush(s) != 0)
        host_log(LOG_ERR, "store: %zu bytes of messages lost at close, the file refused them: %s",
                 s->q.bytes, s->err);
    gw_pending_take(&s->q, NULL);
    sqlite3_finalize(s->put);
    sqlite3_finalize(s->supersede);
    sqlite3_finalize(s->fetch_alarm);
    sqlite3_finalize(s->fetch_live);
    sqlite3_finalize(s->fetch_old);
    sqlite3_finalize(s->del);
    sqlite3_finalize(s->unit_put);
    sqlite3_finalize(s->unit_get);
    sqlite3_finalize(s->noise_put);
    sqlite3_finalize(s->noise_get);
    sqlite3_finalize(s->begin);
    sqlite3_finalize(s->commit);
    sqlite3_finalize(s->begin_read);
    sqlite3_close(s->db);
    free(s);
}

/* Keep SQLite's message of a failure: sqlite3_reset() and the ROLLBACK that
 * follow replace it (a log then said "not an error"). */
static void note(struct gw_store *s)
{
    snprintf(s->err, sizeof(s->err), "%s", sqlite3_errmsg(s->db));
    s->errcode = sqlite3_errcode(s->db);
}

static int exec(struct gw_store *s, const char *sql)
{
    if (sqlite3_exec(s->db, sql, NULL, NULL, NULL) == SQLITE_OK)
        return 0;
    note(s);
    return -1;
}

/* Step a prepared write; on failure keep the reason before the reset. */
static int step_done(struct gw_store *s, sqlite3_stmt *st)
{
    int ok = sqlite3_step(st) == SQLITE_DONE;

    if (!ok)
        note(s);
    sqlite3_reset(st);
    return ok;
}

static int begin(struct gw_store *s)
{
    return step_done(s, s->begin) ? 0 : -1;
}

static int commit(struct gw_store *s)
{
    return step_done(s, s->commit) ? 0 : -1;
}

/* Free bytes of the disk under the store, -1 when unknown. */
static int64_t disk_free(const struct gw_store *s)
{
    struct statvfs fs;
    char dir[620], *slash;

    snprintf(dir, sizeof(dir), "%s", s->path);
    slash = strrchr(dir, '/');
    if (slash == NULL)
        snprintf(dir, sizeof(dir), ".");
    else
        slash[slash == dir ? 1 : 0] = '\0';
    if (statvfs(dir, &fs) != 0)
        return -1;
    return (int64_t)fs.f_bavail * (int64_t)fs.f_frsize;
}

static int64_t scalar(struct gw_store *s, const char *sql);

/* What a write transaction may grow the file by. Pages added past the
 * file's end sit in the WAL until a checkpoint writes them into the file,
 * which must then grow: on a disk that cannot take it the checkpoint fails,
 * the WAL can never be reset, and no delete, no write can ever be made
 * again (seen in CI: a megabyte freed on a full disk, the backlog committed
 * into it, the outbox stuck full for good; and on armhf, the deletes' WAL
 * taking the last 900 kB before 23 pages of growth were checkpointed). So
 * the file grows only while the disk keeps GROWTH_MARGIN free (what the WAL
 * may take before the next checkpoint) beside what the growth needs twice
 * (the WAL's copy, then the file's) and what the checkpoints not yet made
 * will add. A disk tighter than that takes writes in free pages only, and a
 * full disk is met as the cap is (relieve). Under BEGIN IMMEDIATE: no other
 * handle moves the page count meanwhile. */
static void growth_limit(struct gw_store *s)
{
    int64_t page = scalar(s, "PRAGMA page_size"), pages = scalar(s, "PRAGMA page_count");
    int64_t free_b = disk_free(s), limit, unwritten;
    struct stat st;
    char sql[64];

    if (page <= 0 || pages < 0 || free_b < 0 || stat(s->path, &st) != 0)
        return; /* not known: SQLite's own limit, as before */
    unwritten = pages - (int64_t)st.st_size / page; /* pages only the WAL has */
    if (unwritten < 0)
        unwritten = 0;
    limit = pages + (free_b - GROWTH_MARGIN - unwritten * page) / (2 * page);
    if (limit < pages)
        limit = pages;
    snprintf(sql, sizeof(sql), "PRAGMA max_page_count = %lld", (long long)limit);
    sqlite3_exec(s->db, sql, NULL, NULL, NULL);
}

static int64_t room_bytes(const struct gw_store *s);

/* Bound what the file still owes the disk: growth committed in the WAL and
 * not yet in the file needs that room again at its checkpoint, which a
 * program filling the disk meanwhile takes (a real full disk, test_gw_store).
 * Written into the file once it passes half the room kept for deletes, which
 * then covers the rest (checkpoint_truncate). Only while the file grows: at
 * its cap the pages are reused and nothing is owed. */
static void bound_unwritten(struct gw_store *s)
{
    int64_t page = scalar(s, "PRAGMA page_size"), pages = scalar(s, "PRAGMA page_count");
    struct stat st;

    if (page <= 0 || pages < 0 || stat(s->path, &st) != 0)
        return;
    if (pages * page - (int64_t)st.st_size > room_bytes(s) / 2)
        sqlite3_exec(s->db, "PRAGMA wal_checkpoint(PASSIVE)", NULL, NULL, NULL);
}

static int begin_write(struct gw_store *s)
{
    if (begin(s) != 0)
        return -1;
    growth_limit(s);
    return 0;
}

const char *gw_store_error(const struct gw_store *s)
{
    return s->err[0] ? s->err : "no error";
}

static int put_one(struct gw_store *s, const struct gw_put *m)
{
    int ok = 1;

    if (m->retain) {
        sqlite3_bind_text(s->supersede, 1, m->topic, -1, SQLITE_STATIC);
        ok = step_done(s, s->supersede);
    }
    sqlite3_bind_int(s->put, 1, m->kind);
    sqlite3_bind_int(s->put, 2, m->qos);
    sqlite3_bind_int(s->put, 3, m->retain);
    sqlite3_bind_int64(s->put, 4, m->created_ms);
    sqlite3_bind_text(s->put, 5, m->topic, -1, SQLITE_STATIC);
    sqlite3_bind_blob(s->put, 6, m->payload, (int)m->len, SQLITE_STATIC);
    return ok && step_done(s, s->put);
}

static int put_unit(struct gw_store *s, const char *unit, const struct gw_unit_persist *state)
{
    char levels[GW_ALARM_QUANTITIES + 1];
    int i;

    for (i = 0; i < GW_ALARM_QUANTITIES; i++)
        levels[i] = (char)('0' + (state->alarm_level[i] % 10));
    levels[GW_ALARM_QUANTITIES] = '\0';
    sqlite3_bind_text(s->unit_put, 1, unit, -1, SQLITE_STATIC);
    sqlite3_bind_int64(s->unit_put, 2, (sqlite3_int64)state->seq);
    sqlite3_bind_int(s->unit_put, 3, state->base.have);
    for (i = 0; i < 3; i++) {
        sqlite3_bind_int(s->unit_put, 4 + i, state->base.acc.ug[i]);
        sqlite3_bind_int64(s->unit_put, 7 + i, state->base.acc.sigma_ug_q8[i]);
        sqlite3_bind_int64(s->unit_put, 12 + i, state->base.acc.flat_ug_q8[i]);
    }
    sqlite3_bind_int64(s->unit_put, 10, (sqlite3_int64)state->alarm_seq);
    sqlite3_bind_text(s->unit_put, 11, levels, -1, SQLITE_TRANSIENT);
    {
        const struct gw_thermal_fit *f = &state->thermal;
        char th[256] = "";

        /* %.17g: the numbers come back as they went */
        if (f->valid)
            snprintf(th, sizeof(th), "1 %d %.17g %.17g %.17g %.17g %.17g %.17g %.17g",
                     f->tau_index, f->k_gon_per_c[0], f->k_gon_per_c[1], f->sigma_k[0],
                     f->sigma_k[1], f->tmean_c, f->zero_gon[0], f->zero_gon[1]);
        sqlite3_bind_text(s->unit_put, 15, th, -1, SQLITE_TRANSIENT);
    }
    sqlite3_bind_int64(s->unit_put, 16, (sqlite3_int64)state->serial);
    if (!step_done(s, s->unit_put))
        return 0;
    if (state->noise == NULL)
        return 1;
    sqlite3_bind_text(s->noise_put, 1, unit, -1, SQLITE_STATIC);
    sqlite3_bind_blob(s->noise_put, 2, state->noise, (int)state->noise_len, SQLITE_TRANSIENT);
    return step_done(s, s->noise_put);
}

static int put_body(struct gw_store *s, const struct gw_put *msgs, int n, const char *unit,
                    const struct gw_unit_persist *state)
{
    int ok = 1, i;

    for (i = 0; i < n && ok; i++)
        ok = put_one(s, &msgs[i]);
    return ok && (unit == NULL || put_unit(s, unit, state));
}

void gw_store_on_stored(struct gw_store *s, void (*notify)(void *ctx, unsigned long n), void *ctx)
{
    s->notify = notify;
    s->notify_ctx = ctx;
}

static void count_stored(struct gw_store *s, unsigned long n)
{
    if (n > 0 && s->notify != NULL)
        s->notify(s->notify_ctx, n); /* the publisher sends it now, not at its next look */
}

/* Keep a call in memory for the next flush; one that would pass
 * PENDING_FLUSH writes what waits first. */
static int enqueue(struct gw_store *s, const struct gw_put *msgs, int n, const char *unit,
                   const struct gw_unit_persist *state)
{
    size_t bytes = gw_pending_size(msgs, n, unit, state);

    if (s->q.bytes + bytes > PENDING_FLUSH && !s->flush_failing)
        gw_store_flush(s);
    if (s->q.bytes + bytes > s->q.max && !s->refusing) {
        host_log(LOG_ERR,
                 "store: %zu bytes wait to be written: dropping raw first, then "
                 "status, then the oldest results, never alarms, until the store "
                 "can be written",
                 s->q.bytes);
        s->refusing = 1;
    }
    return gw_pending_add(&s->q, msgs, n, unit, state);
}

void gw_store_batch(struct gw_store *s)
{
    s->batching = 1;
}

/* Write what waits, WRITE_CHUNK a transaction, oldest first; what is
 * written leaves memory (added to *n) even when a later chunk fails. */
static int write_pending(struct gw_store *s, unsigned long *n)
{
    while (s->q.head != NULL) {
        struct gw_pending_call *p;
        size_t bytes = 0;
        unsigned long k = 0;
        int ok = begin_write(s) == 0;

        for (p = s->q.head; p != NULL && ok && bytes < WRITE_CHUNK; p = p->next) {
            ok = put_body(s, p->msgs, p->n, p->unit, &p->state);
            k += (unsigned long)p->n;
            bytes += p->bytes;
        }
        if (!ok || commit(s) != 0) {
            sqlite3_exec(s->db, "ROLLBACK", NULL, NULL, NULL); /* keeps s->err */
            return -1;
        }
        gw_pending_take(&s->q, p);
        *n += k;
        bound_unwritten(s);
    }
    return 0;
}

/* The room kept for deletes: ROOM_MAX, or an eighth of the cap when less */
#define ROOM_MAX ((int64_t)1 << 20)
static int64_t room_bytes(const struct gw_store *s)
{
    int64_t cap = s->max_mb * 1024 * 1024 / 8;

    return cap < ROOM_MAX ? cap : ROOM_MAX;
}

/* Give the room back to the disk, for the delete (or the bite) that follows
 * it at once. 1 when there was some. */
static int room_release(struct gw_store *s)
{
    if (unlink(s->room) != 0)
        return 0;
    host_log(LOG_WARNING,
             "store: disk full: gave back the %lld kB kept for deleting what was delivered",
             (long long)(room_bytes(s) / 1024));
    return 1;
}

/* Write the WAL into the file and give the WAL's space back. A checkpoint
 * that must grow the file (pages committed past its end while the disk had
 * room, which another program then took) fails on a full disk, and then so
 * does every write and delete: the room kept for deletes is given to it. */
static void checkpoint_truncate(struct gw_store *s)
{
    if (sqlite3_exec(s->db, "PRAGMA wal_checkpoint(TRUNCATE)", NULL, NULL, NULL) == SQLITE_FULL &&
        room_release(s))
        sqlite3_exec(s->db, "PRAGMA wal_checkpoint(TRUNCATE)", NULL, NULL, NULL);
}

/* Hold the room again once the disk has `times` times it free: allocated
 * blocks (posix_fallocate), not a sparse file, or it holds nothing. */
static void room_keep(struct gw_store *s, int times)
{
    int64_t want = room_bytes(s), free_b = disk_free(s);
    struct stat st;
    int fd, rc;

    if (stat(s->room, &st) == 0 && st.st_size >= want)
        return;
    if (free_b < 0 || free_b < times * want)
        return;
    fd = open(s->room, O_WRONLY | O_CREAT | O_CLOEXEC, 0600);
    if (fd < 0)
        return;
    rc = posix_fallocate(fd, 0, (off_t)want);
    close(fd);
    if (rc != 0) {
        unlink(s->room);
        if (!s->room_told)
            host_log(LOG_WARNING, "store: cannot keep %lld kB for deletes in %s: %s",
                     (long long)(want / 1024), s->room, strerror(rc));
        s->room_told = 1;
        return;
    }
    s->room_told = 0;
}

/* Delete one bite (1 % of the rows, at least 50) of the oldest stored
 * messages of this kind: the rows deleted, -1 when the DELETE failed (a
 * full disk: it needs room in the WAL; not "none left"). On a full disk the
 * room kept for deletes is given back and the bite tried once more. */
static int bite(struct gw_store *s, int kind)
{
    char sql[200];

    snprintf(sql, sizeof(sql),
             "DELETE FROM outbox WHERE id IN (SELECT id FROM outbox WHERE kind = %d "
             "ORDER BY id LIMIT (SELECT count(*) / 100 + 50 FROM outbox))",
             kind);
    if (exec(s, sql) == 0)
        return sqlite3_changes(s->db);
    if (s->errcode == SQLITE_FULL && room_release(s) && exec(s, sql) == 0)
        return sqlite3_changes(s->db);
    return -1;
}

/* A full disk is met as the cap is: give the WAL's space back, then make
 * room in the file by the cap's order (raw, then status, then the oldest
 * results; alarms never), a bite at a time, trying the write after each.
 * At most RELIEF_BITES bites a flush, so a cycle is not held for long. */
#define RELIEF_BITES 20

static int relieve(struct gw_store *s, unsigned long *n)
{
    long gone[GW_KIND_RAW + 1] = {0};
    int kind = GW_KIND_RAW, bites = 0, rc;

    /* first reuse the WAL from its start (its file keeps its room, which
     * whoever fills the disk cannot take); then give its space back */
    sqlite3_exec(s->db, "PRAGMA wal_checkpoint(RESTART)", NULL, NULL, NULL);
    rc = write_pending(s, n);
    if (rc != 0 && s->errcode == SQLITE_FULL) {
        checkpoint_truncate(s);
        rc = write_pending(s, n);
    }
    while (rc != 0 && s->errcode == SQLITE_FULL && kind >= GW_KIND_RESULT &&
           bites < RELIEF_BITES) {
        int d = bite(s, kind);

        if (d < 0)
            break; /* no room even to delete: the next flush tries again */
        if (d == 0) {
            kind--;
            continue;
        }
        gone[kind] += d;
        bites++;
        checkpoint_truncate(s);
        rc = write_pending(s, n);
    }
    /* said the first time and every 100th, not at every cycle of a small disk */
    if (s->reliefs++ % 100 == 0 || gone[GW_KIND_RAW] + gone[GW_KIND_STATUS] +
                                        gone[GW_KIND_RESULT] > 0)
        host_log(LOG_WARNING,
                 "store: disk full (%lu time(s)): gave the WAL's space back, deleted "
                 "%ld raw, %ld status and %ld result messages not yet sent (%s)",
                 s->reliefs, gone[GW_KIND_RAW], gone[GW_KIND_STATUS], gone[GW_KIND_RESULT],
                 rc == 0 ? "written again" : "still full");
    return rc;
}

int gw_store_flush(struct gw_store *s)
{
    unsigned long n = 0;

    if (s->q.head == NULL)
        return 0;
    /* Back from a full disk: the room for deletes is taken before the
     * backlog, which would fill what the disk gave back and leave no delete
     * possible (seen under the sanitizers' slower gateway: 1 MB freed, the
     * backlog in it before the next minute's keep, the outbox stuck full) */
    if (s->flush_failing)
        room_keep(s, 2);
    if (write_pending(s, &n) != 0 && (s->errcode != SQLITE_FULL || relieve(s, &n) != 0)) {
        /* kept for the next flush; said once until a flush works again */
        if (!s->flush_failing)
            host_log(LOG_ERR, "store: cannot write %zu bytes of messages: %s (kept, retrying)",
                     s->q.bytes, s->err);
        s->flush_failing = 1;
        s->pending_since = host_mono(); /* gw_store_flush_due: not again at once */
        count_stored(s, n); /* the chunks that went in are news for the publisher */
        return -1;
    }
    if (s->flush_failing || s->refusing) {
        unsigned long *d = s->q.dropped;

        host_log(LOG_NOTICE,
                 "store: writing again (%lu message(s) kept meanwhile; dropped "
                 "from memory: %lu raw, %lu status, %lu results, %lu alarms)",
                 n, d[GW_KIND_RAW], d[GW_KIND_STATUS], d[GW_KIND_RESULT], d[GW_KIND_ALARM]);
        memset(s->q.dropped, 0, sizeof(s->q.dropped));
    }
    s->flush_failing = 0;
    s->refusing = 0;
    count_stored(s, n);
    return 0;
}

int gw_store_flush_due(struct gw_store *s, double max_wait_s)
{
    if (s->q.head == NULL || host_mono() - s->pending_since < max_wait_s)
        return 0;
    return gw_store_flush(s);
}

int gw_store_lazy_commits(struct gw_store *s)
{
    return exec(s, "PRAGMA synchronous=NORMAL");
}

int gw_store_put_many(struct gw_store *s, const struct gw_put *msgs, int n, const char *unit,
                      const struct gw_unit_persist *state)
{
    /* an unbatched handle writes at once, after what waits from a full disk
     * (a retained status written before an older one would be superseded) */
    if (!s->batching && s->q.head != NULL)
        gw_store_flush(s);
    if (s->batching || s->q.head != NULL) {
        if (s->q.head == NULL)
            s->pending_since = host_mono();
        return enqueue(s, msgs, n, unit, state);
    }
    if (begin_write(s) != 0) {
        host_log(LOG_ERR, "store: begin: %s", s->err);
        return -1;
    }
    if (!put_body(s, msgs, n, unit, state) || commit(s) != 0) {
        sqlite3_exec(s->db, "ROLLBACK", NULL, NULL, NULL); /* keeps s->err */
        if (s->errcode == SQLITE_FULL) {
            /* a full disk: kept in memory like a batch, and written with
             * the next flush that finds room (gw_store_flush_due); the
             * gateway's "online" lost here would leave it offline at a centre */
            host_log(LOG_WARNING, "store: disk full: %d message(s) for %s kept in memory", n,
                     n > 0 ? msgs[0].topic : unit);
            s->pending_since = host_mono();
            return enqueue(s, msgs, n, unit, state);
        }
        host_log(LOG_ERR, "store: cannot store %d message(s) for %s: %s", n,
                 n > 0 ? msgs[0].topic : unit, s->err);
        return -1;
    }
    bound_unwritten(s);
    count_stored(s, (unsigned long)n);
    return 0;
}

int gw_store_put(struct gw_store *s, int kind, const char *topic, const char *payload, size_t len,
                 int qos, int retain, int64_t created_ms, const char *unit,
                 const struct gw_unit_persist *state)
{
    const struct gw_put m = {kind, qos, retain, topic, payload, len, created_ms};

    return gw_store_put_many(s, &m, 1, unit, state);
}

long gw_store_noise_load(struct gw_store *s, const char *unit, void *buf, size_t len)
{
    long got = 0;
    int rc;

    sqlite3_bind_text(s->noise_get, 1, unit, -1, SQLITE_STATIC);
    rc = sqlite3_step(s->noise_get);
    if (rc == SQLITE_ROW) {
        int n = sqlite3_column_bytes(s->noise_get, 0);
        const void *b = sqlite3_column_blob(s->noise_get, 0);

        if (b != NULL && n > 0 && (size_t)n <= len) {
            memcpy(buf, b, (size_t)n);
            got = n;
        }
    } else if (rc != SQLITE_DONE) {
        note(s);
        got = -1;
    }
    sqlite3_reset(s->noise_get);
    return got;
}

int gw_store_unit_load(struct gw_store *s, const char *unit, struct gw_unit_persist *st)
{
    int rc, i;

    memset(st, 0, sizeof(*st));
    sqlite3_bind_text(s->unit_get, 1, unit, -1, SQLITE_STATIC);
    rc = sqlite3_step(s->unit_get);
    if (rc == SQLITE_ROW) {
        st->seq = (uint64_t)sqlite3_column_int64(s->unit_get, 0);
        st->base.have = sqlite3_column_int(s->unit_get, 1);
        for (i = 0; i < 3; i++) {
            st->base.acc.ug[i] = sqlite3_column_int(s->unit_get, 2 + i);
            st->base.acc.sigma_ug_q8[i] = (uint32_t)sqlite3_column_int64(s->unit_get, 5 + i);
            st->base.acc.flat_ug_q8[i] = (uint32_t)sqlite3_column_int64(s->unit_get, 10 + i);
        }
        st->alarm_seq = (uint64_t)sqlite3_column_int64(s->unit_get, 8);
        {
            const char *lv = (const char *)sqlite3_column_text(s->unit_get, 9);

            for (i = 0; lv != NULL && i < GW_ALARM_QUANTITIES && lv[i] >= '0' && lv[i] <= '9'; i++)
                st->alarm_level[i] = (uint8_t)(lv[i] - '0');
        }
        st->serial = (uint32_t)sqlite3_column_int64(s->unit_get, 14);
        {
            const char *th = (const char *)sqlite3_column_text(s->unit_get, 13);
            struct gw_thermal_fit *f = &st->thermal;

            /* anything but a whole fit is none: the unit learns again */
            if (th == NULL ||
                sscanf(th, "%d %d %lf %lf %lf %lf %lf %lf %lf", &f->valid, &f->tau_index,
                       &f->k_gon_per_c[0], &f->k_gon_per_c[1], &f->sigma_k[0], &f->sigma_k[1],
                       &f->tmean_c, &f->zero_gon[0], &f->zero_gon[1]) != 9 ||
                f->valid != 1 || f->tau_index < 0 || f->tau_index >= 64)
                memset(f, 0, sizeof(*f));
        }
    } else if (rc != SQLITE_DONE) {
        note(s);
    }
    sqlite3_reset(s->unit_get);
    return rc == SQLITE_ROW || rc == SQLITE_DONE ? 0 : -1;
}

static int fetch_rows(sqlite3_stmt *st, struct gw_msg *out, int max)
{
    int n = 0;

    while (n < max && sqlite3_step(st) == SQLITE_ROW) {
        struct gw_msg *m = &out[n];
        const void *p = sqlite3_column_blob(st, 6);
        int len = sqlite3_column_bytes(st, 6);

        m->id = sqlite3_column_int64(st, 0);
        m->kind = sqlite3_column_int(st, 1);
        m->qos = sqlite3_column_int(st, 2);
        m->retain = sqlite3_column_int(st, 3);
        m->created_ms = sqlite3_column_int64(st, 4);
        snprintf(m->topic, sizeof(m->topic), "%s", (const char *)sqlite3_column_text(st, 5));
        m->payload = malloc((size_t)len + 1);
        if (m->payload == NULL)
            break;
        if (len > 0)
            memcpy(m->payload, p, (size_t)len);
        m->payload[len] = '\0';
        m->len = (size_t)len;
        n++;
    }
    sqlite3_reset(st);
    return n;
}

int gw_store_fetch(struct gw_store *s, int64_t after_id, int64_t live_since_ms, struct gw_msg *out,
                   int max)
{
    sqlite3_stmt *st = live_since_ms >= 0 ? s->fetch_live : s->fetch_old;

    sqlite3_bind_int64(st, 1, after_id);
    sqlite3_bind_int64(st, 2, live_since_ms >= 0 ? live_since_ms : -live_since_ms);
    sqlite3_bind_int(st, 3, max);
    return fetch_rows(st, out, max);
}

/* One snapshot for a look's three fetches: each fetch alone is a read
 * transaction of its own, with its locks and its check of the WAL (issue
 * 14). Only when the handle has no transaction open: one a batch of puts
 * holds is not this function's to end. */
void gw_store_read_begin(struct gw_store *s)
{
    s->reading = sqlite3_get_autocommit(s->db) && step_done(s, s->begin_read);
}

void gw_store_read_end(struct gw_store *s)
{
    if (s->reading && !step_done(s, s->commit))
        sqlite3_exec(s->db, "ROLLBACK", NULL, NULL, NULL);
    s->reading = 0;
}

int gw_store_fetch_alarms(struct gw_store *s, int64_t after_id, struct gw_msg *out, int max)
{
    sqlite3_bind_int64(s->fetch_alarm, 1, after_id);
    sqlite3_bind_int(s->fetch_alarm, 2, max);
    return fetch_rows(s->fetch_alarm, out, max);
}

static int delete_ids(struct gw_store *s, const int64_t *ids, int n)
{
    int i, ok = 1;

    if (begin(s) != 0)
        return -1;
    for (i = 0; i < n && ok; i++) {
        sqlite3_bind_int64(s->del, 1, ids[i]);
        ok = step_done(s, s->del);
    }
    if (!ok || commit(s) != 0) {
        sqlite3_exec(s->db, "ROLLBACK", NULL, NULL, NULL); /* keeps s->err */
        return -1;
    }
    return 0;
}

int gw_store_delete(struct gw_store *s, const int64_t *ids, int n)
{
    if (n == 0)
        return 0;
    if (delete_ids(s, ids, n) == 0)
        return 0;
    /* a delete needs room in the WAL too: on a full disk, give the WAL's
     * space back and try once more */
    if (s->errcode != SQLITE_FULL)
        return -1;
    checkpoint_truncate(s);
    if (delete_ids(s, ids, n) == 0)
        return 0;
    /* the room kept for this (room_keep), and once more */
    if (s->errcode != SQLITE_FULL || !room_release(s))
        return -1;
    return delete_ids(s, ids, n);
}

/* 64 bits: a page count times the page size passes 2^31 at 2 GB, and long
 * is 32 bits on armhf. */
static int64_t scalar(struct gw_store *s, const char *sql)
{
    sqlite3_stmt *st;
    int64_t v = -1;

    if (sqlite3_prepare_v2(s->db, sql, -1, &st, NULL) != SQLITE_OK)
        return -1;
    if (sqlite3_step(st) == SQLITE_ROW)
        v = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    return v;
}

int64_t gw_store_count(struct gw_store *s)
{
    return scalar(s, "SELECT count(*) FROM outbox");
}

/* Free pages kept inside the file while the disk has room: on a disk that
 * others fill, SQLite can still checkpoint its WAL and store messages in
 * them (a checkpoint that must grow the file fails there, and then nothing
 * can be written at all). 4 MB, or a quarter of the cap when that is less. */
static int64_t reserve_bytes(const struct gw_store *s)
{
    int64_t cap = s->max_mb * 1024 * 1024 / 4;

    return cap < ((int64_t)4 << 20) ? cap : (int64_t)4 << 20;
}

static void pages_keep(struct gw_store *s)
{
    int64_t have = scalar(s, "SELECT freelist_count * page_size FROM pragma_freelist_count, "
                             "pragma_page_size");
    int64_t want = reserve_bytes(s);
    char sql[200];

    if (have < 0 || have >= want / 2)
        return;
    snprintf(sql, sizeof(sql), "INSERT INTO reserve VALUES(zeroblob(%lld))",
             (long long)(want - have));
    if (begin_write(s) != 0 || exec(s, "CREATE TABLE IF NOT EXISTS reserve(b BLOB)") ||
        exec(s, sql) != 0 || exec(s, "DELETE FROM reserve") != 0 || exec(s, "COMMIT") != 0) {
        sqlite3_exec(s->db, "ROLLBACK", NULL, NULL, NULL);
        if (!s->reserve_told)
            host_log(LOG_WARNING, "store: no room on the disk for a reserve of %lld kB: %s",
                     (long long)(want / 1024), s->err);
        s->reserve_told = 1;
        return;
    }
    s->reserve_told = 0;
    /* into the file now, while there is room for it */
    sqlite3_exec(s->db, "PRAGMA wal_checkpoint(PASSIVE)", NULL, NULL, NULL);
}

void gw_store_keep_reserve(struct gw_store *s)
{
    /* the room for deletes first: on a disk with room for one, deletes come first */
    room_keep(s, 4);
    pages_keep(s);
}

int64_t gw_store_trim(struct gw_store *s, int retention_days, int64_t now_ms)
{
    char sql[256];
    int64_t before = gw_store_count(s), after;
    int kind;

    /* retention: what nobody could receive in time any more (alarms are kept);
     * none by age while the caller cannot trust its clock (retention_days 0) */
    if (retention_days > 0) {
        snprintf(sql, sizeof(sql), "DELETE FROM outbox WHERE kind != %d AND created_ms < %lld",
                 GW_KIND_ALARM, (long long)(now_ms - (int64_t)retention_days * 86400000));
        exec(s, sql);
    }
    /* the cap: live bytes = pages in use; raw goes first, then status, then
     * results, oldest first, a small bite at a time (1 % of the rows, at least
     * 50) so no more goes than the cap needs; alarms never */
    for (kind = GW_KIND_RAW; kind >= GW_KIND_RESULT; kind--)
        while (scalar(s, "SELECT (page_count - freelist_count) * page_size FROM "
                         "pragma_page_count, pragma_freelist_count, pragma_page_size") >
                   s->max_mb * 1024 * 1024 && /* int64_t: no overflow below 8 EB */
               bite(s, kind) > 0)
            ;
    after = gw_store_count(s);
    if (after < before)
        host_log(LOG_WARNING, "store: trimmed %lld messages (retention %d days, cap %lld MB)",
                 (long long)(before - after), retention_days, (long long)s->max_mb);
    return before - after;
}
