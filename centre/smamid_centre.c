/* SPDX-License-Identifier: MIT */
/*
 * smamid-centre: a monitoring centre's ingest. Subscribes to the gateways'
 * messages (smamid/v1/#) with a persistent session at QoS 1, or with its
 * share of an MQTT shared subscription ($share/GROUP/...) beside other
 * ingests, checks each message (ct_ingest.c) and writes it into PostgreSQL
 * (ct_db.c), durable before it is acknowledged (docs/centre.md).
 *
 * Nothing is lost between the broker and the database: paho calls the
 * message callback before it sends the PUBACK, and the callback returns
 * only once the message is synced to the ingest's journal (ct_journal.c),
 * from which a thread of its own takes it into PostgreSQL many messages to
 * a transaction, each transaction recording how far it reached; a restart
 * takes the rest first. Without the journal ([centre] journal = no) the
 * callback returns once the row is committed. While the database is away
 * the journal takes up to JOURNAL_MAX_BACKLOG; then (or at once, without a
 * journal) the callback waits, holding the message unacknowledged: the
 * broker keeps it and what follows (the persistent session), and sends it
 * again if the connection drops meanwhile. Declining it instead (returning
 * 0) would have paho acknowledge it, keep it in a file without fsync and
 * offer it again once per second of its receive loop: an outage's backlog
 * would take minutes to drain.
 */
#define _POSIX_C_SOURCE 200809L
#include <cjson/cJSON.h>
#include <dirent.h>
#include <errno.h>
#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "ct_config.h"
#include "ct_db.h"
#include "ct_export.h"
#include "ct_journal.h"
#include "ct_report.h"
#include "ct_ingest.h"
#include "host_clock.h"
#include "host_log.h"
#include "host_mqtt.h"
#include "host_opt.h"
#include "host_signal.h"
#include "smamid/version.h"

static volatile sig_atomic_t stop_requested;


static void on_signal(int sig)
{
    (void)sig;
    stop_requested = 1;
}

/* The journal's side of the ingest: appended by paho's thread, drained into
 * the database by its own. */
struct journal_state {
    struct ct_journal j;  /* appended by paho's thread only */
    pthread_mutex_t mu;
    pthread_cond_t more, room;
    uint64_t gen, end;    /* the file's generation and its end, as appended */
    uint64_t committed;   /* how far the database holds it (in gen) */
    int stop;
    double stop_by; /* host_mono(): a stop drains no longer than this */
    pthread_t drain;
    int running;
};

/* The ingest's state: made in main and passed to each callback and thread
 * (paho's context, the drain's argument), never a global. */
struct centre {
    const struct ct_config *cfg;
    struct ct_db *db;     /* used by paho's thread only, once running */
    struct ct_db *report; /* the main thread's, for the status topic */
    char status_topic[128];
    const struct host_paho *paho; /* the client library (host_mqtt.h) */
    MQTTAsync client;
    char filter[512];
    atomic_int connecting, ever; /* ever: paho reconnects by itself from then on */
    atomic_ulong stored, duplicates, rejected, ignored, waits;
    char password[256];       /* [mqtt] password_file's, read at start */
    char conninfo_shown[512]; /* the database, for the log: no password */
    struct host_mqtt_conn conn; /* paho reads it again at each reconnect */
    struct journal_state J;
};

/* What a message came to, counted once it is committed. */
struct tally {
    unsigned long stored, duplicates, rejected, ignored;
};

static void tally_add(struct centre *c, const struct tally *t)
{
    atomic_fetch_add(&c->stored, t->stored);
    atomic_fetch_add(&c->duplicates, t->duplicates);
    atomic_fetch_add(&c->rejected, t->rejected);
    atomic_fetch_add(&c->ignored, t->ignored);
}

/* A message kept apart, with the reason. */
static enum ct_stored reject(struct centre *c, const char *topic, const char *payload, size_t len,
                             const char *why, struct tally *t)
{
    enum ct_stored r = ct_db_reject(c->db, topic, payload, len, why);

    if (r != CT_DB_DOWN) {
        t->rejected++;
        host_log(LOG_WARNING, "rejected %s: %s (kept in table rejected)", topic, why);
    }
    return r;
}

/* One message into the database, checked as of now_ms (its arrival):
 * CT_DB_DOWN when it could not be. In a batch (in_batch), a message the
 * database refuses itself has aborted the transaction: CT_REFUSED, and the
 * caller takes the batch's messages one at a time. */
static enum ct_stored take(struct centre *c, const char *topic, const char *payload, size_t len,
                           int64_t now_ms, int in_batch, struct tally *t)
{
    struct ct_msg m;
    char why[256];
    enum ct_stored r;

    if (ct_check(topic, payload, len, &m, why, sizeof(why)) != 0 ||
        ct_accept(c->cfg, &m, now_ms, why, sizeof(why)) != 0)
        return reject(c, topic, payload, len, why, t);
    if (m.kind == CT_IGNORED) {
        t->ignored++;
        return CT_STORED;
    }
    r = ct_db_store(c->db, &m, payload, len);
    if (r == CT_REFUSED) {
        if (in_batch)
            return CT_REFUSED;
        snprintf(why, sizeof(why), "%s", ct_db_error(c->db));
        r = reject(c, topic, payload, len, why, t);
    } else if (r == CT_STORED) {
        t->stored++;
    } else if (r == CT_DUPLICATE) {
        t->duplicates++;
    }
    return r;
}

/* The message callback without a journal ([centre] journal = no): 1 once
 * the message is in the database (or kept apart as rejected, or not ours
 * to keep). While the database is away it waits, unacknowledged (the
 * database is tried once a second); 0 only when the ingest stops meanwhile:
 * paho keeps it in state_dir for the next start. */
static int on_message_direct(void *ctx, char *topic, int topic_len, MQTTAsync_message *msg)
{
    struct tally t = {0, 0, 0, 0};

    struct centre *c = ctx;

    (void)topic_len; /* smamid topics have no NUL in them */
    if (take(c, topic, msg->payload, (size_t)msg->payloadlen, host_now_ms(), 0, &t) ==
        CT_DB_DOWN) {
        atomic_fetch_add(&c->waits, 1);
        do {
            struct timespec ts = {0, 250000000};

            if (stop_requested)
                return 0;
            nanosleep(&ts, NULL);
        } while (take(c, topic, msg->payload, (size_t)msg->payloadlen, host_now_ms(), 0, &t) ==
                 CT_DB_DOWN);
    }
    tally_add(c, &t);
    c->paho->freeMessage(&msg);
    c->paho->free(topic);
    return 1;
}

/* --- the journal (ct_journal.h, docs/centre.md, The journal) ------------- */

/* Past this much in the journal not yet in the database (an outage of it),
 * the callback waits, holding the message unacknowledged, as without a
 * journal: the broker keeps the rest. */
#define JOURNAL_MAX_BACKLOG (1024ull << 20)
/* Once all of the journal is in the database and it holds this much, it
 * starts again, empty. */
#define JOURNAL_RESTART_BYTES (64ull << 20)


static void wait_on(struct centre *c, pthread_cond_t *cond, long ms)
{
    struct timespec ts;

    clock_gettime(CLOCK_REALTIME, &ts);
    ts.tv_nsec += ms * 1000000L;
    ts.tv_sec += ts.tv_nsec / 1000000000L;
    ts.tv_nsec %= 1000000000L;
    pthread_cond_timedwait(cond, &c->J.mu, &ts);
}

/* The message callback with the journal: 1 once the message is in the
 * journal and synced (the drain takes it on into the database); while the
 * journal holds JOURNAL_MAX_BACKLOG the database has not taken, it waits
 * unacknowledged; 0 only when the ingest stops meanwhile. */
static int on_message_journal(void *ctx, char *topic, int topic_len, MQTTAsync_message *msg)
{
    char err[768];
    uint64_t end;
    int told = 0;

    struct centre *c = ctx;

    (void)topic_len;
    pthread_mutex_lock(&c->J.mu);
    while (!stop_requested && c->J.end - c->J.committed >= JOURNAL_MAX_BACKLOG) {
        if (!told)
            atomic_fetch_add(&c->waits, 1);
        told = 1;
        wait_on(c, &c->J.room, 250);
    }
    while (!stop_requested && c->J.committed == c->J.end && c->J.end >= JOURNAL_RESTART_BYTES) {
        if (ct_journal_restart(&c->J.j, err, sizeof(err)) == 0) {
            c->J.gen = c->J.j.gen;
            c->J.end = c->J.committed = c->J.j.end;
            break;
        }
        /* a disk error: nothing is appended to a file in doubt; the
         * message waits, unacknowledged, and the restart is tried again */
        if (!told)
            host_log(LOG_ERR, "%s (the message waits, unacknowledged)", err);
        told = 1;
        wait_on(c, &c->J.room, 1000);
    }
    pthread_mutex_unlock(&c->J.mu);
    if (stop_requested)
        return 0;
    while (ct_journal_append(&c->J.j, host_now_ms(), topic, msg->payload, (size_t)msg->payloadlen,
                             &end, err, sizeof(err)) != 0) {
        struct timespec ts = {1, 0};

        /* a full disk, an I/O error: not acknowledged, tried again */
        if (!told)
            host_log(LOG_ERR, "%s (the message waits, unacknowledged)", err);
        told = 1;
        if (stop_requested)
            return 0;
        nanosleep(&ts, NULL);
    }
    pthread_mutex_lock(&c->J.mu);
    c->J.end = end;
    pthread_cond_signal(&c->J.more);
    pthread_mutex_unlock(&c->J.mu);
    c->paho->freeMessage(&msg);
    c->paho->free(topic);
    return 1;
}

/* The drain waits for this much of the journal, or this long, before a
 * batch (a hundred results of about 1 kB) */
#define DRAIN_LINGER_S 0.02
#define DRAIN_FULL_BYTES (100u << 10)

/* One transaction's worth of the journal's records */
struct batch {
    struct centre *c;
    unsigned max, n;
    const char *refused; /* this record alone was refused by the database: reject it so */
    enum ct_stored rc;
    uint64_t end;
    struct tally t;
    char why[256];
};

static int batch_take(void *ctx, const struct ct_journal_rec *r)
{
    struct batch *b = ctx;
    struct centre *c = b->c;
    enum ct_stored rc = b->refused != NULL
                            ? reject(c, r->topic, r->payload, r->payload_len, b->refused, &b->t)
                            : take(c, r->topic, r->payload, r->payload_len, r->arrival_ms, 1,
                                   &b->t);

    if (rc == CT_REFUSED)
        snprintf(b->why, sizeof(b->why), "%s", ct_db_error(c->db));
    b->rc = rc == CT_DUPLICATE ? CT_STORED : rc;
    if (b->rc != CT_STORED)
        return 1;
    b->end = r->end;
    return ++b->n >= b->max;
}

/* The drain: the journal's records into the database, up to [centre] batch
 * a transaction, each transaction recording where it reached. A batch the
 * database refuses a message of is taken again one record a transaction,
 * the refused one rejected with the database's reason. At a stop, what the
 * database takes within 5 s is taken; the rest waits in the journal for the
 * next start. */
/* Until the journal holds records beyond *from: a batch's worth, or what
 * 20 ms brings (fewer, fuller commits leave the disk's flushes to the
 * journal, whose every sync a message waits for). A journal started again
 * meanwhile holds everything before in the database: *gen and *from follow
 * it. Returns the end to read to; *stopping, whether the ingest stops. */
static uint64_t drain_wait(struct centre *c, uint64_t *gen, uint64_t *from, unsigned alone,
                           int *stopping)
{
    uint64_t limit;

    pthread_mutex_lock(&c->J.mu);
    while (!c->J.stop && c->J.gen == *gen && *from >= c->J.end)
        wait_on(c, &c->J.more, 200);
    if (c->J.gen != *gen) {
        *gen = c->J.gen;
        *from = c->J.committed;
    }
    if (!c->J.stop && c->J.gen == *gen && *from < c->J.end && !alone) {
        double until = host_mono() + DRAIN_LINGER_S;

        while (!c->J.stop && c->J.gen == *gen && c->J.end - *from < DRAIN_FULL_BYTES &&
               host_mono() < until)
            wait_on(c, &c->J.more, 5);
    }
    if (c->J.gen != *gen) {
        *gen = c->J.gen;
        *from = c->J.committed;
    }
    limit = c->J.end;
    *stopping = c->J.stop;
    pthread_mutex_unlock(&c->J.mu);
    return limit;
}

static void *drain_main(void *arg)
{
    struct centre *c = arg;
    uint64_t gen, from;
    unsigned alone = 0; /* records to take one a transaction */
    char refused[256] = "", err[768];
    int have_refused = 0, down = 0; /* down: the database away, counted once */

    pthread_mutex_lock(&c->J.mu);
    gen = c->J.gen;
    from = c->J.committed;
    pthread_mutex_unlock(&c->J.mu);
    for (;;) {
        struct batch b;
        uint64_t limit;
        enum ct_stored end_rc;
        unsigned repeats = 0;
        int stopping, rc;

        limit = drain_wait(c, &gen, &from, alone, &stopping);
        if (from >= limit || (stopping && host_mono() > c->J.stop_by))
            break; /* stopping, and nothing left (or no more time) */
        memset(&b, 0, sizeof(b));
        b.c = c;
        b.max = alone ? 1 : (unsigned)c->cfg->batch;
        b.refused = have_refused ? refused : NULL;
        b.rc = CT_STORED;
        if (ct_db_batch_begin(c->db) != CT_STORED) {
            struct timespec ts = {0, 250000000};

            if (!down)
                atomic_fetch_add(&c->waits, 1);
            down = 1;
            if (stopping)
                break;
            nanosleep(&ts, NULL);
            continue;
        }
        rc = ct_journal_read(&c->J.j, from, limit, 0, batch_take, &b, err, sizeof(err));
        end_rc = CT_DB_DOWN;
        if (rc >= 0 && b.rc == CT_STORED && b.n > 0)
            end_rc = ct_db_batch_end(c->db, c->cfg->client_id, gen, b.end, &repeats);
        if (end_rc != CT_STORED) {
            struct timespec ts = {0, 250000000};

            if (end_rc == CT_REFUSED)
                snprintf(b.why, sizeof(b.why), "%s", ct_db_error(c->db));
            ct_db_batch_abort(c->db);
            if (rc < 0) {
                host_log(LOG_ERR, "%s", err);
            } else if (b.rc == CT_REFUSED || end_rc == CT_REFUSED) {
                /* again one at a time; the one refused alone is rejected */
                if (alone) {
                    snprintf(refused, sizeof(refused), "%s", b.why);
                    have_refused = 1;
                } else {
                    alone = (unsigned)c->cfg->batch;
                }
                continue;
            }
            if (rc >= 0 && !down)
                atomic_fetch_add(&c->waits, 1);
            down = rc >= 0;
            if (stopping)
                break;
            nanosleep(&ts, NULL);
            continue;
        }
        down = 0;
        /* what the batch's statements said: a store that changed nothing */
        b.t.stored -= repeats < b.t.stored ? repeats : b.t.stored;
        b.t.duplicates += repeats;
        tally_add(c, &b.t);
        from = b.end;
        have_refused = 0;
        if (alone)
            alone--;
        pthread_mutex_lock(&c->J.mu);
        c->J.committed = from;
        pthread_cond_broadcast(&c->J.room);
        pthread_mutex_unlock(&c->J.mu);
    }
    return NULL;
}

/* Another client id's journal in state_dir is nobody's to drain: what it
 * holds reaches the database only under that id again. Said at each start. */
static void other_journals(struct centre *c, const char *mine)
{
    DIR *d = opendir(c->cfg->state_dir);
    struct dirent *e;

    if (d == NULL)
        return;
    while ((e = readdir(d)) != NULL)
        if (strncmp(e->d_name, "journal-", 8) == 0 && strcmp(e->d_name, mine) != 0)
            host_log(LOG_WARNING, "%s/%s: the journal of client id %s, not this ingest's (%s): "
                     "what it holds beyond its last mark reaches the database only if an ingest "
                     "runs as %s again", c->cfg->state_dir, e->d_name, e->d_name + 8,
                     c->cfg->client_id, e->d_name + 8);
    closedir(d);
}

/* Open the journal and start its drain from where the database reached:
 * 0, or -1 logged. */
static int journal_start(struct centre *c)
{
    char path[700], err[900];
    uint64_t gen, end, from;
    int at, rc;

    snprintf(path, sizeof(path), "%s/journal-%s", c->cfg->state_dir, c->cfg->client_id);
    other_journals(c, strrchr(path, '/') + 1);
    at = ct_db_journal_at(c->db, c->cfg->client_id, &gen, &end);
    if (at < 0) {
        host_log(LOG_ERR, "database (%s): %s", c->conninfo_shown, ct_db_error(c->db));
        return -1;
    }
    /* a new file follows the generation the database knows: never one it
     * could take for an old one */
    if (ct_journal_open(&c->J.j, path, at == 0 ? gen + 1 : 1, err, sizeof(err)) != 0) {
        host_log(LOG_ERR, "%s", err);
        return -1;
    }
    rc = ct_journal_read(&c->J.j, CT_JOURNAL_HEADER, UINT64_MAX, 1, NULL, NULL, err, sizeof(err));
    if (rc < 0) {
        host_log(LOG_ERR, "%s", err);
        return -1;
    }
    if (rc == 1)
        host_log(LOG_WARNING, "%s", err);
    from = at == 0 && gen == c->J.j.gen ? end : CT_JOURNAL_HEADER;
    if (from > c->J.j.end) {
        host_log(LOG_WARNING, "journal %s: the database holds it to %llu, beyond its end %llu",
                 path, (unsigned long long)from, (unsigned long long)c->J.j.end);
        from = c->J.j.end;
    }
    c->J.gen = c->J.j.gen;
    c->J.end = c->J.j.end;
    c->J.committed = from;
    if (from < c->J.end)
        host_log(LOG_NOTICE, "journal %s: %llu bytes not yet in the database, taken first", path,
                 (unsigned long long)(c->J.end - from));
    if (pthread_create(&c->J.drain, NULL, drain_main, c) != 0) {
        host_log(LOG_ERR, "journal: cannot start its drain");
        return -1;
    }
    c->J.running = 1;
    return 0;
}

static void journal_stop(struct centre *c)
{
    if (!c->J.running)
        return;
    pthread_mutex_lock(&c->J.mu);
    c->J.stop = 1;
    c->J.stop_by = host_mono() + 5;
    pthread_cond_signal(&c->J.more);
    pthread_mutex_unlock(&c->J.mu);
    pthread_join(c->J.drain, NULL);
    c->J.running = 0;
    if (c->J.committed < c->J.end)
        host_log(LOG_NOTICE, "journal: %llu bytes wait in it for the next start",
                 (unsigned long long)(c->J.end - c->J.committed));
    ct_journal_close(&c->J.j);
}

static void on_subscribed(void *ctx, MQTTAsync_successData *resp)
{
    struct centre *c = ctx;

    (void)resp;
    host_log(LOG_NOTICE, "subscribed to %s (QoS 1)", c->filter);
}

static void on_subscribe_failed(void *ctx, MQTTAsync_failureData *resp)
{
    struct centre *c = ctx;

    host_log(LOG_ERR, "subscribing to %s refused (code %d): check the broker's ACL", c->filter,
             resp ? resp->code : 0);
}

/* On every connection, the first and each automatic reconnection: the
 * session keeps the subscription, but a broker that lost its state (no
 * persistence) would not, so it is asked again. */
static void on_connected(void *ctx, char *cause)
{
    MQTTAsync_responseOptions ro = MQTTAsync_responseOptions_initializer;

    struct centre *c = ctx;

    (void)cause;
    atomic_store(&c->connecting, 0);
    atomic_store(&c->ever, 1);
    host_log(LOG_NOTICE, "connected to %s as %s", c->cfg->mqtt_uri, c->cfg->client_id);
    ro.context = c;
    ro.onSuccess = on_subscribed;
    ro.onFailure = on_subscribe_failed;
    if (c->paho->subscribe(c->client, c->filter, 1, &ro) != MQTTASYNC_SUCCESS)
        host_log(LOG_ERR, "cannot subscribe to %s", c->filter);
}

static void on_lost(void *ctx, char *cause)
{
    (void)ctx;
    host_log(LOG_WARNING,
             "broker connection lost%s%s (reconnecting; the session keeps what "
             "arrives meanwhile)",
             cause ? ": " : "", cause ? cause : "");
}

static void on_connect_failed(void *ctx, MQTTAsync_failureData *resp)
{
    struct centre *c = ctx;

    atomic_store(&c->connecting, 0);
    host_log(
        LOG_WARNING, "cannot connect to %s (code %d%s%s)%s: retrying", c->cfg->mqtt_uri,
        resp ? resp->code : 0, resp && resp->message ? ": " : "",
        resp && resp->message ? resp->message : "",
        host_mqtt_connect_hint(c->cfg->mqtt_uri, c->cfg->auth.cert_file, resp ? resp->code : -1));
}

static void on_connect_ok(void *ctx, MQTTAsync_successData *resp)
{
    struct centre *c = ctx;

    (void)resp;
    atomic_store(&c->ever, 1);
    atomic_store(&c->connecting, 0);
}

static int start_connect(struct centre *c)
{
    MQTTAsync_connectOptions *co = &c->conn.co;

    host_mqtt_conn_init(&c->conn, c->cfg->mqtt_uri, &c->cfg->auth, c->password,
                        c->cfg->keepalive_s);
    co->cleansession = 0; /* the broker keeps the session while the ingest is away */
    co->automaticReconnect = 1;
    /* a broker back after an outage is found within 4 s: the queue it kept
     * for the session starts draining then, not a long backoff later */
    co->minRetryInterval = 1;
    co->maxRetryInterval = 4;
    co->context = c;
    co->onSuccess = on_connect_ok;
    co->onFailure = on_connect_failed;
    atomic_store(&c->connecting, 1);
    return c->paho->connect(c->client, co);
}

/* smamid-centre/ID/status, retained: the ingest's counters, the database's
 * state, the real gaps and the late arrivals per unit (docs/centre.md). */
static void publish_status(struct centre *c)
{
    MQTTAsync_message msg = MQTTAsync_message_initializer;
    cJSON *o = cJSON_CreateObject(), *cnt;
    char when[40], *text;
    int64_t now = host_now_ms();

    host_iso8601(now, when, sizeof(when));
    cJSON_AddStringToObject(o, "schema", "smamid-centre/v1/status");
    cJSON_AddStringToObject(o, "centre", c->cfg->id);
    cJSON_AddNumberToObject(o, "time_ms", (double)now);
    cJSON_AddStringToObject(o, "time", when);
    cnt = cJSON_AddObjectToObject(o, "counters");
    cJSON_AddNumberToObject(cnt, "stored", (double)atomic_load(&c->stored));
    cJSON_AddNumberToObject(cnt, "repeats", (double)atomic_load(&c->duplicates));
    cJSON_AddNumberToObject(cnt, "rejected", (double)atomic_load(&c->rejected));
    cJSON_AddNumberToObject(cnt, "ignored", (double)atomic_load(&c->ignored));
    cJSON_AddNumberToObject(cnt, "database_waits", (double)atomic_load(&c->waits));
    ct_db_report(c->report, o);
    text = cJSON_PrintUnformatted(o);
    cJSON_Delete(o);
    if (text == NULL)
        return;
    msg.payload = text;
    msg.payloadlen = (int)strlen(text);
    msg.qos = 1;
    msg.retained = 1;
    if (c->paho->sendMessage(c->client, c->status_topic, &msg, NULL) != MQTTASYNC_SUCCESS)
        host_log(LOG_WARNING, "status not sent to %s", c->status_topic);
    cJSON_free(text);
}

static const struct host_opt opts[] = {
    {'c', "config", "FILE", "the configuration (default /etc/smamid/centre.ini)"},
    {HOST_OPT_LONG, "check-config", NULL, "check the configuration and the database, then exit"},
    {'V', "version", NULL, "print the version"},
    HOST_OPT_HELP,
    HOST_OPT_END};

/* the options export and report share */
#define CT_OPT_CONFIG                                                                              \
    {'c', "config", "FILE",                                                                        \
     "the configuration whose [database] to read (default\n"                                      \
     "/etc/smamid/centre.ini)"}
#define CT_OPT_OUTPUT {'o', "output", "FILE", "into FILE (written whole, then renamed); default stdout"}
#define CT_FROM_HELP "from this time on (what PostgreSQL reads: 2026-12-01,\n2026-12-01T06:00Z, ...)"

static const struct host_opt export_opts[] = {
    CT_OPT_CONFIG,
    {'w', "what", "WHAT", "results (default), alarms (the events) or gaps (the real ones)"},
    {'s', "site", "SITE", "this site's only"},
    {'u', "unit", "UNIT", "this unit's only"},
    {'f', "from", "TIME", CT_FROM_HELP},
    {'t', "to", "TIME", "before this time"},
    CT_OPT_OUTPUT,
    HOST_OPT_HELP,
    HOST_OPT_END};

static const struct host_opt report_opts[] = {
    CT_OPT_CONFIG,
    {'s', "site", "SITE", "the site (required)"},
    {'f', "from", "TIME", CT_FROM_HELP "; default the\nsite's first result"},
    {'t', "to", "TIME", "before this time; default its last"},
    CT_OPT_OUTPUT,
    HOST_OPT_HELP,
    HOST_OPT_END};

static void export_usage(int report)
{
    if (report) {
        host_usage(stdout,
                   "usage: smamid-centre report [-c FILE] -s SITE [-f TIME] [-t TIME]\n"
                   "                            [-o FILE.html]\n"
                   "One self-contained HTML page of a site over a time range: each\n"
                   "unit's state, last result, alarm level and completeness, each\n"
                   "gateway's state; per unit the change and the tilt with their\n"
                   "+-2 sigma band, the velocity, the temperature, the alarm events\n"
                   "and the gaps. Inline SVG, no network, no JavaScript; prints to "
                   "PDF.\n\n",
                   report_opts,
                   "Times without a zone are UTC's. Exit status: 0 written, 1 the "
                   "database\nfailed, 2 bad usage (a time PostgreSQL cannot read "
                   "among them).\n");
        return;
    }
    host_usage(stdout,
               "usage: smamid-centre export [-c FILE] [-w WHAT] [-s SITE] [-u UNIT]\n"
               "                            [-f TIME] [-t TIME] [-o FILE]\n"
               "The centre's results, alarm events or real gaps as CSV with a header "
               "line,\nin site, unit and sequence order; times in UTC.\n\n",
               export_opts,
               "Times without a zone are UTC's. Exit status: 0 written, 1 the database\n"
               "failed, 2 bad usage (a time PostgreSQL cannot read among them).\n");
}

/* export's and report's options: -1 to go on, else the exit status. */
static int export_args(int argc, char **argv, int report, struct ct_export_req *req,
                       const char **path, const char **output)
{
    static struct host_getopt g;
    const char *word = report ? "report" : "export";
    int opt;

    while ((opt = host_getopt(&g, report ? report_opts : export_opts, argc, argv)) != -1) {
        switch (opt) {
        case 'c':
            *path = optarg;
            break;
        case 'w':
            if (ct_export_what_parse(optarg, &req->what) != 0) {
                fprintf(stderr, "smamid-centre export: --what %s: results, alarms or gaps\n",
                        optarg);
                return 2;
            }
            break;
        case 's':
            req->site = optarg;
            break;
        case 'u':
            req->unit = optarg;
            break;
        case 'f':
            req->from = optarg;
            break;
        case 't':
            req->to = optarg;
            break;
        case 'o':
            *output = optarg;
            break;
        case 'h':
            export_usage(report);
            return 0;
        default:
            fprintf(stderr, "smamid-centre %s: see smamid-centre %s --help\n", word, word);
            return 2;
        }
    }
    if (optind != argc) {
        fprintf(stderr, "smamid-centre %s: unexpected %s (see smamid-centre %s --help)\n", word,
                argv[optind], word);
        return 2;
    }
    if (report && req->site == NULL) {
        fprintf(stderr, "smamid-centre report: --site SITE is required\n");
        return 2;
    }
    return -1;
}

/* FILE.part closed and renamed FILE once whole (a half-written report
 * never takes the name), or stdout flushed: rows, or -1 with err set; a
 * failure before (rows < 0) is returned as it is, its err kept. */
static long export_finish(FILE *out, const char *output, const char *part, long rows, char *err,
                          size_t errlen)
{
    if (output == NULL) {
        if (fflush(stdout) != 0 && rows >= 0) {
            snprintf(err, errlen, "stdout: %s", strerror(errno));
            rows = -1;
        }
        return rows;
    }
    if (fclose(out) != 0 && rows >= 0) {
        snprintf(err, errlen, "%s: %s", part, strerror(errno));
        rows = -1;
    }
    if (rows >= 0 && rename(part, output) != 0) {
        snprintf(err, errlen, "%s: %s", output, strerror(errno));
        rows = -1;
    }
    if (rows < 0)
        remove(part);
    return rows;
}

/* smamid-centre export [OPTIONS]: a table as CSV for a report; smamid-centre
 * report [OPTIONS]: a site's page (report != 0). */
static int export_main(int argc, char **argv, int report)
{
    static struct ct_config cfg;
    struct ct_export_req req = {CT_EXPORT_RESULTS, NULL, NULL, NULL, NULL};
    const char *path = "/etc/smamid/centre.ini", *output = NULL;
    const char *word = report ? "report" : "export";
    char err[1024], part[600];
    FILE *out = stdout;
    long rows;
    int rc;

    if ((rc = export_args(argc, argv, report, &req, &path, &output)) >= 0)
        return rc;
    if (ct_config_load(path, &cfg, err, sizeof(err)) != 0) {
        fprintf(stderr, "smamid-centre %s: %s\n", word, err);
        return 2;
    }
    if (output != NULL) {
        if ((size_t)snprintf(part, sizeof(part), "%s.part", output) >= sizeof(part) ||
            (out = fopen(part, "w")) == NULL) {
            fprintf(stderr, "smamid-centre %s: %s: %s\n", word, output, strerror(errno));
            return 1;
        }
    }
    if (report) {
        struct ct_report_req rr = {req.site, req.from, req.to};

        rows = ct_report(cfg.conninfo, &rr, out, err, sizeof(err));
    } else {
        rows = ct_export(cfg.conninfo, &req, out, err, sizeof(err));
    }
    rows = export_finish(out, output, part, rows, err, sizeof(err));
    if (rows < 0) {
        fprintf(stderr, "smamid-centre %s: %s\n", word, err);
        return rows == -2 ? 2 : 1;
    }
    fprintf(stderr, "smamid-centre %s: %ld %s%s%s\n", word, rows, report ? "units" : "rows",
            output ? " to " : "", output ? output : "");
    return 0;
}

/* The ingest's options: -1 to go on, else the exit status. */
static int parse_args(int argc, char **argv, const char **path, int *check)
{
    static struct host_getopt g;
    int opt;

    while ((opt = host_getopt(&g, opts, argc, argv)) != -1) {
        switch (opt) {
        case 'c':
            *path = optarg;
            break;
        case HOST_OPT_LONG:
            *check = 1;
            break;
        case 'V':
            printf("smamid-centre %s\n", SMAMID_VERSION_STRING);
            return 0;
        case 'h':
            host_usage(stdout,
                       "usage: smamid-centre [-c FILE] [--check-config]\n"
                       "       smamid-centre export [OPTIONS]  (see smamid-centre export --help)\n"
                       "       smamid-centre report [OPTIONS]  (see smamid-centre report --help)\n"
                       "Takes the gateways' results, alarms and statuses from MQTT into "
                       "PostgreSQL.\n\n",
                       opts,
                       "Signals: SIGTERM/SIGINT finish the message in hand and exit 0.\n"
                       "Exit status: 0 stopped, 1 run-time failure, 2 bad usage or "
                       "configuration.\n");
            return 0;
        default:
            fprintf(stderr, "smamid-centre: see smamid-centre --help\n");
            return 2;
        }
    }
    if (optind != argc) {
        fprintf(stderr, "smamid-centre: unexpected %s (see smamid-centre --help)\n", argv[optind]);
        return 2;
    }
    return -1;
}

/* Everything before the first message: the login, the ingest's database
 * and the main thread's, the state directory, the signals, the journal and
 * its drain, the MQTT client. -1 to go on; else the exit status (that of
 * --check-config too). */
static int centre_open(struct centre *c, const char *path, int check)
{
    char err[1024];
    int rc;

    if (host_mqtt_password(&c->cfg->auth, c->password, sizeof(c->password)) != 0) {
        fprintf(stderr, "smamid-centre: [mqtt] password_file %s: %s\n", c->cfg->auth.password_file,
                strerror(errno));
        return 2;
    }
    ct_config_filter(c->cfg, c->filter, sizeof(c->filter));
    host_log_open("smamid-centre", c->cfg->use_syslog, c->cfg->log_level);
    ct_conninfo_shown(c->cfg->conninfo, c->conninfo_shown, sizeof(c->conninfo_shown));
    c->db = ct_db_open(c->cfg, err, sizeof(err));
    if (c->db == NULL) {
        host_log(LOG_ERR, "database (%s): %s", c->conninfo_shown, err);
        return check ? 2 : 1;
    }
    if (ct_db_places(c->db, c->cfg) != 0) {
        host_log(LOG_ERR, "database (%s): %s", c->conninfo_shown, ct_db_error(c->db));
        ct_db_close(c->db);
        return check ? 2 : 1;
    }
    if (check) {
        printf("%s: valid: subscribes to %s as %s on %s; database ready\n", path, c->filter,
               c->cfg->client_id, c->cfg->mqtt_uri);
        ct_db_close(c->db);
        return 0;
    }
    c->report = ct_db_open(c->cfg, err, sizeof(err));
    if (c->report == NULL) {
        host_log(LOG_ERR, "database (%s): %s", c->conninfo_shown, err);
        return 1;
    }
    snprintf(c->status_topic, sizeof(c->status_topic), "smamid-centre/%s/status", c->cfg->id);
    if (mkdir(c->cfg->state_dir, 0700) != 0 && errno != EEXIST) {
        host_log(LOG_ERR, "[mqtt] state_dir %s: %s", c->cfg->state_dir, strerror(errno));
        return 1;
    }
    {
        static const int sigs[] = {SIGTERM, SIGINT, 0};

        host_catch_signals(on_signal, sigs);
    }
    if (c->cfg->journal && journal_start(c) != 0)
        return 1;
    /* paho's own persistence (files under state_dir) keeps only a message
     * declined at a stop during a database outage, for the next start (the
     * directory's name is only read: paho's parameter is not const) */
    if ((c->paho = host_paho_load(c->cfg->mqtt_uri, err, sizeof(err))) == NULL) {
        host_log(LOG_ERR, "MQTT client for %s: %s", c->cfg->mqtt_uri, err);
        return 1;
    }
    rc = c->paho->create(&c->client, c->cfg->mqtt_uri, c->cfg->client_id,
                         MQTTCLIENT_PERSISTENCE_DEFAULT, (char *)c->cfg->state_dir);
    if (rc != MQTTASYNC_SUCCESS ||
        c->paho->setCallbacks(c->client, c, on_lost,
                               c->cfg->journal ? on_message_journal : on_message_direct,
                               NULL) != MQTTASYNC_SUCCESS ||
        c->paho->setConnected(c->client, c, on_connected) != MQTTASYNC_SUCCESS) {
        host_log(LOG_ERR, "MQTT client for %s: code %d", c->cfg->mqtt_uri, rc);
        return 1;
    }
    host_log(LOG_NOTICE, "smamid-centre %s: %s from %s into %s", SMAMID_VERSION_STRING, c->filter,
             c->cfg->mqtt_uri, c->conninfo_shown);
    if (c->cfg->nsites == 0)
        host_log(LOG_WARNING, "%s names no site: every site and gateway that can publish on the "
                 "broker is believed (give each a [site NAME] section with its gateways)",
                 c->cfg->path);
    else
        host_log(LOG_NOTICE, "believing %d site(s) from their own gateways; nothing timed more "
                 "than %d s ahead", c->cfg->nsites, c->cfg->max_ahead_s);
    return -1;
}

/* Until a signal: the first connection (paho reconnects by itself once
 * one has), the status topic, the rollups, a line in the log a minute. */
static void centre_loop(struct centre *c)
{
    double last_report = 0, next_connect = 0, next_status = 0, next_rollup = 0;

    while (!stop_requested) {
        struct timespec ts = {0, 200000000};

        /* the first connection, every 2 s until it works (paho reconnects
         * by itself once one has) */
        if (!atomic_load(&c->ever) && !atomic_load(&c->connecting) && host_mono() >= next_connect) {
            next_connect = host_mono() + 2;
            if (start_connect(c) != MQTTASYNC_SUCCESS)
                atomic_store(&c->connecting, 0);
        }
        if (c->paho->isConnected(c->client) && host_mono() >= next_status) {
            publish_status(c);
            next_status = host_mono() + c->cfg->status_interval_s;
        }
        if (host_mono() >= next_rollup) {
            /* on the main thread's connection: the messages go on meanwhile */
            if (ct_db_rollup(c->report) < 0)
                host_log(LOG_WARNING, "rollups: %s", ct_db_error(c->report));
            next_rollup = host_mono() + c->cfg->rollup_interval_s;
        }
        if (host_mono() - last_report >= 60) {
            host_log(LOG_INFO,
                     "stored %lu, repeats %lu, rejected %lu, ignored %lu, database waits %lu",
                     atomic_load(&c->stored), atomic_load(&c->duplicates),
                     atomic_load(&c->rejected),
                     atomic_load(&c->ignored), atomic_load(&c->waits));
            last_report = host_mono();
        }
        nanosleep(&ts, NULL);
    }
}

static void centre_close(struct centre *c)
{
    host_log(LOG_NOTICE, "stopping: stored %lu, repeats %lu, rejected %lu, database waits %lu",
             atomic_load(&c->stored), atomic_load(&c->duplicates), atomic_load(&c->rejected),
             atomic_load(&c->waits));
    {
        MQTTAsync_disconnectOptions dopt = MQTTAsync_disconnectOptions_initializer;

        dopt.timeout = 2000;
        c->paho->disconnect(c->client, &dopt);
        sleep(1);
    }
    c->paho->destroy(&c->client);
    journal_stop(c);
    ct_db_close(c->db);
    ct_db_close(c->report);
}

int main(int argc, char **argv)
{
    static struct ct_config cfg;
    static struct centre centre = {
        .J = {.mu = PTHREAD_MUTEX_INITIALIZER, .more = PTHREAD_COND_INITIALIZER,
              .room = PTHREAD_COND_INITIALIZER}};
    const char *path = "/etc/smamid/centre.ini";
    char err[1024];
    int check = 0, rc, i;

    /* smamid-centre -c FILE export ...: the options before the word are the
     * export's too (it takes -c; any other is refused by its own usage) */
    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "export") == 0 || strcmp(argv[i], "report") == 0) {
            char *word = argv[i];

            memmove(&argv[2], &argv[1], (size_t)(i - 1) * sizeof(*argv));
            argv[1] = word;
            return export_main(argc - 1, argv + 1, strcmp(word, "report") == 0);
        }
        if ((strcmp(argv[i], "-c") == 0 || strcmp(argv[i], "--config") == 0) && i + 1 < argc)
            i++;
        else if (argv[i][0] != '-')
            break;
    }
    if ((rc = parse_args(argc, argv, &path, &check)) >= 0)
        return rc;
    if (ct_config_load(path, &cfg, err, sizeof(err)) != 0) {
        fprintf(stderr, "smamid-centre: %s\n", err);
        return 2;
    }
    centre.cfg = &cfg;
    if ((rc = centre_open(&centre, path, check)) >= 0)
        return rc;
    centre_loop(&centre);
    centre_close(&centre);
    return 0;
}
