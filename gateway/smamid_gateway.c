/* SPDX-License-Identifier: MIT */
/*
 * smamid-gateway: polls smamid units on RS485 (Modbus RTU), turns their
 * averaged windows into calibrated tilts with uncertainties, and delivers
 * every result to MQTT through a durable SQLite outbox. docs/gateway.md.
 */
#define _POSIX_C_SOURCE 200809L
#define _DEFAULT_SOURCE /* explicit_bzero */
#include <cjson/cJSON.h>
#include <errno.h>
#include <sys/stat.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif
#include <unistd.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "gw_action.h"
#include "gw_alarm.h"
#include "gw_command.h"
#include "gw_config.h"
#include "gw_gateway.h"
#include "gw_json.h"
#include "gw_mqtt.h"
#include "gw_poll.h"
#include "gw_result.h"
#include "gw_store.h"
#include "gw_wake.h"
#include "host_clock.h"
#include "host_log.h"
#include "host_notify.h"
#include "host_opt.h"
#include "host_signal.h"

#define GW_VERSION SMAMID_VERSION_STRING
#define MAX_INFLIGHT 64
#define LIVE_WINDOW_MS 10000
#define MAX_DELETES 1024

static volatile sig_atomic_t stop_requested, reload_requested;

/* What the process took and let go of (the start's parsing and checks, a
 * reload, a backlog's batches) stays in it unless handed back: malloc keeps
 * freed memory below its top. Once a minute (issue 14: 0.12 MB of the RSS
 * at 32 units). */
static void give_back_freed_memory(void)
{
#ifdef __GLIBC__
    malloc_trim(0);
#endif
}

static void on_signal(int sig)
{
    if (sig == SIGHUP)
        reload_requested = 1;
    else
        stop_requested = 1;
    gw_wake();
}

struct inflight {
    int64_t id;
    double sent;
};

/* systemd's side: READY=1 once the buses have tried their ports, and the
 * watchdog's ping while none of their threads is overdue */
struct notify {
    int ready;
    double watchdog_s, next_ping;
    const struct gw_bus_rt *told_overdue;
};

struct daemon {
    struct gw_config *cfg;
    /* the configuration file, read again into spare at SIGHUP: a reload
     * that is refused leaves cfg as it is */
    const char *path;
    struct gw_config *spare;
    struct notify nt;
    double last_trim; /* host_mono() of the last trim of the outbox */
    struct gw_unit_rt units[GW_MAX_UNITS];
    struct gw_bus_rt buses[GW_MAX_BUSES];
    struct gw_stop poll_stop;
    struct gw_store *store;
    /* deletes of delivered messages, with lazy commits: each PUBACK batch
     * would otherwise be an fsync of its own besides the poll cycle's; a
     * power cut costs at most sending some messages again */
    struct gw_store *acks;
    struct gw_mqtt *mqtt;
    struct gw_actions *actions; /* the alarm actions' runner, handed to each bus */
    char status_topic[256], command_topic[256];
    struct inflight fl[MAX_INFLIGHT];
    int nfl;
    int64_t cursor_alarm, cursor_live, cursor_old;
    unsigned generation;
    int64_t boot_ms; /* this run's incarnation (gw_store_boot) */
    atomic_int stored; /* a handle stored messages since the last look (on_stored) */
    double last_look;
    int delivered; /* a broker acknowledged a message in this run: the clock may be trusted */
    int blocked; /* the last look stopped at MAX_INFLIGHT: a PUBACK makes room for more */
    /* acknowledged, not yet deleted (flush_deletes), sorted: kept until
     * deleted, however long a full disk refuses the DELETE, so that none
     * is sent again while its PUBACK is known */
    int64_t *del;
    size_t ndel, del_cap;
    double last_delete;
    int delete_failing;
};

/* The gateway's status: online when a connection is made, offline as its
 * last will and at a clean stop. boot_ms and connection name the
 * incarnation and the connection it is about: a monitoring centre orders
 * them by those, not by time_ms (a will is built before its connection's
 * online, docs/gateway.md, MQTT). */
static char *status_json(const struct daemon *d, const char *state, unsigned connection)
{
    const struct gw_config *c = d->cfg;
    cJSON *o = cJSON_CreateObject();
    char hash[16], when[40], *s;
    int64_t now = host_now_ms();

    snprintf(hash, sizeof(hash), "%08lx", gw_config_hash(c->path));
    host_iso8601(now, when, sizeof(when));
    cJSON_AddStringToObject(o, "schema", "smamid/v1/gateway-status");
    cJSON_AddStringToObject(o, "gateway", c->id);
    cJSON_AddStringToObject(o, "site", c->site);
    cJSON_AddStringToObject(o, "status", state);
    cJSON_AddStringToObject(o, "version", GW_VERSION);
    cJSON_AddStringToObject(o, "config_hash", hash);
    gw_json_int(o, "units", c->nunits);
    gw_json_int(o, "boot_ms", d->boot_ms);
    gw_json_int(o, "connection", connection);
    gw_json_int(o, "time_ms", now);
    cJSON_AddStringToObject(o, "time", when);
    s = cJSON_PrintUnformatted(o);
    cJSON_Delete(o);
    return s;
}

static char *will_json(void *ctx, unsigned connection)
{
    return status_json(ctx, "offline", connection);
}

static int start_polling(struct daemon *d)
{
    int b, i;

    gw_stop_clear(&d->poll_stop);
    memset(d->buses, 0, sizeof(d->buses));
    for (i = 0; i < d->cfg->nunits; i++) {
        struct gw_unit_rt *u = &d->units[i];
        struct gw_bus_rt *bus = &d->buses[d->cfg->unit[i].bus];

        memset(u, 0, sizeof(*u));
        u->cfg = d->cfg;
        u->ucfg = &d->cfg->unit[i];
        /* without its saved state a unit would number its results from 1
         * again, and the centre would take them for repeats: refuse */
        if (gw_store_unit_load(d->store, u->ucfg->name, &u->persist) != 0) {
            host_log(LOG_ERR, "unit %s: cannot read its saved state from the store: %s",
                     u->ucfg->name, gw_store_error(d->store));
            return -1;
        }
        gw_thermal_start(u, d->store, 0);
        gw_noise_check_start(&u->noise_check, u->ucfg->noise_ug_q8);
        if (gw_alarm_start(u) != 0) {
            host_log(LOG_ERR, "unit %s: cannot set up its alarms", u->ucfg->name);
            return -1;
        }
        bus->units[bus->nunits++] = u;
    }
    for (b = 0; b < d->cfg->nbus; b++) {
        struct gw_bus_rt *bus = &d->buses[b];
        char err[512];

        bus->cfg = d->cfg;
        bus->bcfg = &d->cfg->bus[b];
        bus->stop = &d->poll_stop;
        bus->actions = d->actions;
        if (bus->nunits == 0)
            continue;
        /* each thread its own SQLite connection on the same file */
        if (gw_store_attach(d->store, &bus->store, err,
                            sizeof(err)) != 0) {
            host_log(LOG_ERR, "%s", err);
            return -1;
        }
        gw_store_batch(bus->store);
        atomic_store(&bus->back_by_ms,
                     (long long)(host_mono() * 1000) + GW_CYCLE_MAX_MS(bus->nunits));
        if (pthread_create(&bus->thread, NULL, gw_poll_thread, bus) != 0) {
            host_log(LOG_ERR, "bus %s: cannot start its thread", bus->bcfg->name);
            return -1;
        }
    }
    return 0;
}

/* Every bus has tried its port once: the store is open, the threads run */
static int polls_started(const struct daemon *d)
{
    int b;

    for (b = 0; b < d->cfg->nbus; b++)
        if (d->buses[b].nunits > 0 && !atomic_load(&d->buses[b].tried_open))
            return 0;
    return 1;
}

/* The first poll thread that has not come back when it promised, or NULL */
static const struct gw_bus_rt *poll_overdue(const struct daemon *d)
{
    long long now = (long long)(host_mono() * 1000);
    int b;

    for (b = 0; b < d->cfg->nbus; b++)
        if (d->buses[b].nunits > 0 && now > atomic_load(&d->buses[b].back_by_ms))
            return &d->buses[b];
    return NULL;
}

/* systemd (Type=notify): READY=1 once the store is open and every bus has
 * tried its port; WATCHDOG=1 every half period while every poll thread
 * keeps its promise, so that a hung gateway is restarted (WatchdogSec=) */
static void notify_step(struct daemon *d, struct notify *n)
{
    const struct gw_bus_rt *late;

    if (!n->ready && polls_started(d)) {
        char st[160];

        snprintf(st, sizeof(st), "READY=1\nSTATUS=polling %d unit(s) on %d bus(es)",
                 d->cfg->nunits, d->cfg->nbus);
        host_notify(st);
        n->ready = 1;
    }
    if (n->watchdog_s <= 0 || host_mono() < n->next_ping)
        return;
    n->next_ping = host_mono() + n->watchdog_s / 2;
    late = poll_overdue(d);
    if (late == NULL) {
        host_notify("WATCHDOG=1");
        n->told_overdue = NULL;
    } else if (late != n->told_overdue) {
        host_log(LOG_ERR, "bus %s: its poll thread is %.0f s late back: not telling the watchdog "
                 "(systemd restarts the gateway)", late->bcfg->name,
                 host_mono() - (double)atomic_load(&late->back_by_ms) / 1000.0);
        n->told_overdue = late;
    }
}

static void stop_polling(struct daemon *d)
{
    int b, i;

    gw_stop_request(&d->poll_stop);
    for (b = 0; b < d->cfg->nbus; b++) {
        if (d->buses[b].nunits == 0 || d->buses[b].store == NULL)
            continue;
        pthread_join(d->buses[b].thread, NULL);
        gw_store_close(d->buses[b].store);
        d->buses[b].store = NULL;
    }
    for (i = 0; i < d->cfg->nunits; i++) {
        gw_alarm_stop(&d->units[i]);
        gw_average_free(&d->units[i].avg);
    }
}

/* Where id is, or would go, in the sorted del */
static size_t del_find(const struct daemon *d, int64_t id)
{
    size_t lo = 0, hi = d->ndel;

    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;

        if (d->del[mid] < id)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo;
}

/* Sent and not acknowledged yet, or acknowledged and not deleted yet: either
 * way not to be sent now. */
static int in_flight(const struct daemon *d, int64_t id)
{
    size_t k = del_find(d, id);
    int i;

    for (i = 0; i < d->nfl; i++)
        if (d->fl[i].id == id)
            return 1;
    return k < d->ndel && d->del[k] == id;
}

/* Delete what the broker has acknowledged, MAX_DELETES a transaction. What
 * the store refuses (a full disk: gw_store keeps room for deletes, and a
 * disk refilled by the backlog can still take it all) stays in del and is
 * tried again: forgotten, it would be sent again and again. */
static void flush_deletes(struct daemon *d)
{
    size_t done = 0;

    if (d->ndel == 0)
        return; /* and d->del may be NULL: no memmove of it */
    while (done < d->ndel) {
        int n = d->ndel - done > MAX_DELETES ? MAX_DELETES : (int)(d->ndel - done);

        if (gw_store_delete(d->acks, d->del + done, n) != 0) {
            if (!d->delete_failing)
                host_log(LOG_ERR,
                         "store: cannot delete %zu acknowledged message(s): %s (kept, "
                         "not sent again, deleted when the store can)",
                         d->ndel - done, gw_store_error(d->acks));
            d->delete_failing = 1;
            break;
        }
        done += (size_t)n;
    }
    if (done == d->ndel && d->delete_failing) {
        host_log(LOG_NOTICE, "store: deleting again (%zu acknowledged message(s) deleted)", done);
        d->delete_failing = 0;
    }
    if (done > 0 && done < d->ndel)
        memmove(d->del, d->del + done, (d->ndel - done) * sizeof(d->del[0]));
    d->ndel -= done;
    d->last_delete = host_mono();
}

/* Keep id as acknowledged; 0, or -1 when memory for it cannot be had */
static int del_add(struct daemon *d, int64_t id)
{
    size_t k = del_find(d, id);

    if (k < d->ndel && d->del[k] == id)
        return 0;
    if (d->ndel == d->del_cap) {
        size_t cap = d->del_cap ? 2 * d->del_cap : MAX_DELETES;
        int64_t *n = realloc(d->del, cap * sizeof(*n));

        if (n == NULL)
            return -1;
        d->del = n;
        d->del_cap = cap;
    }
    memmove(d->del + k + 1, d->del + k, (d->ndel - k) * sizeof(d->del[0]));
    d->del[k] = id;
    d->ndel++;
    return 0;
}

/* Send what the outbox holds: alarms first, in the order they happened; then
 * what was stored in the last seconds; then the backlog, oldest first; at
 * most MAX_INFLIGHT unacknowledged. */
static void publish_some(struct daemon *d)
{
    struct gw_msg msgs[MAX_INFLIGHT];
    int pass;

    d->blocked = 0;
    gw_store_read_begin(d->store);
    for (pass = 0; pass < 3 && d->nfl < MAX_INFLIGHT; pass++) {
        int64_t since = host_now_ms() - LIVE_WINDOW_MS;
        int64_t *cursor = pass == 0 ? &d->cursor_alarm : pass == 1 ? &d->cursor_live : &d->cursor_old;
        int n = pass == 0 ? gw_store_fetch_alarms(d->store, *cursor, msgs, MAX_INFLIGHT - d->nfl)
                          : gw_store_fetch(d->store, *cursor, pass == 1 ? since : -since, msgs,
                                           MAX_INFLIGHT - d->nfl),
            i;

        if (n == 0 && d->nfl == 0)
            *cursor = 0; /* look again from the start: something may have failed quietly */
        for (i = 0; i < n; i++) {
            int skip = in_flight(d, msgs[i].id);

            /* The cursor passes a message only once it is in flight: one that
             * could not be sent (the link just dropped) is taken again next time,
             * not left for the backlog pass to find seconds later. */
            if (!skip && (d->nfl >= MAX_INFLIGHT ||
                          gw_mqtt_publish(d->mqtt, msgs[i].topic, msgs[i].payload, msgs[i].len,
                                          msgs[i].qos, msgs[i].retain, msgs[i].id) != 0)) {
                for (; i < n; i++)
                    free(msgs[i].payload);
                d->blocked = 1; /* more to send once PUBACKs make room */
                gw_store_read_end(d->store);
                return;
            }
            if (!skip) {
                d->fl[d->nfl].id = msgs[i].id;
                d->fl[d->nfl].sent = host_mono();
                d->nfl++;
            }
            if (msgs[i].id > *cursor)
                *cursor = msgs[i].id;
            free(msgs[i].payload);
        }
    }
    gw_store_read_end(d->store);
}

/* Returns how many acknowledgements there were. Their rows are deleted in
 * batches (a full batch, or a second after the last): one small transaction
 * per PUBACK cost more CPU than everything else the gateway does. A row
 * acknowledged but not yet deleted is not sent again: in_flight() knows it. */
static int handle_acks(struct daemon *d)
{
    int64_t ids[256];
    int n, i, j, total = 0;

    while ((n = gw_mqtt_acks(d->mqtt, ids, 256)) > 0) {
        total += n;
        for (i = 0; i < n; i++) {
            if (d->ndel >= MAX_DELETES && !d->delete_failing)
                flush_deletes(d);
            if (del_add(d, ids[i]) != 0)
                host_log(LOG_ERR, "out of memory for an acknowledged id: message %lld may be "
                                  "sent again", (long long)ids[i]);
        }
        for (i = 0; i < n; i++)
            for (j = 0; j < d->nfl; j++)
                if (d->fl[j].id == ids[i]) {
                    d->fl[j] = d->fl[--d->nfl];
                    break;
                }
    }
    return total;
}

static void handle_command(struct daemon *d, const char *text)
{
    char topic[300], *event = NULL;
    int64_t now = host_now_ms();

    if (gw_command_apply(d->cfg, d->units, text, now, &event) < 0)
        return;
    snprintf(topic, sizeof(topic), "%s/event", d->command_topic);
    if (event == NULL ||
        gw_store_put(d->store, GW_KIND_ALARM, topic, event, strlen(event), 1, 0, now, NULL,
                     NULL) != 0)
        host_log(LOG_ERR, "command reset_baseline: its event could not be stored");
    cJSON_free(event);
}

/* A handle stored messages (from the storing thread): the publisher looks
 * at the outbox now, not at its next second. */
static void on_stored(void *ctx, unsigned long n)
{
    struct daemon *d = ctx;

    (void)n;
    atomic_store(&d->stored, 1);
    gw_wake();
}

static void publisher_step(struct daemon *d)
{
    unsigned gen;
    int stored;
    char cmd[512];
    int acked = handle_acks(d);

    /* what the main thread's own puts left in memory on a full disk */
    gw_store_flush_due(d->store, 1.0);
    /* each second; while the store refuses, each 5 s: a retry is a
     * transaction that fails after the WAL grew to the last byte */
    if (d->ndel > 0 && host_mono() - d->last_delete >= (d->delete_failing ? 5.0 : 1.0))
        flush_deletes(d);
    if (acked > 0 && !d->delivered) {
        d->delivered = 1;
        host_log(LOG_INFO, "first message delivered: retention by age from now on");
    }
    gw_mqtt_tick(d->mqtt);
    if (!gw_mqtt_connected(d->mqtt, &gen))
        return;
    if (gen != d->generation) {
        /* a new connection: what was in flight is lost with the old one */
        char *birth = status_json(d, "online", gen);

        d->generation = gen;
        d->nfl = 0;
        d->last_look = 0;
        flush_deletes(d);
        d->cursor_alarm = d->cursor_live = d->cursor_old = 0;
        if (birth != NULL) {
            gw_store_put(d->store, GW_KIND_STATUS, d->status_topic, birth, strlen(birth), 1, 1,
                         host_now_ms(), NULL, NULL);
            free(birth);
        }
    }
    while (gw_mqtt_command(d->mqtt, cmd, sizeof(cmd)))
        handle_command(d, cmd);
    /* a half-open link: nothing acknowledged in twice the keepalive */
    if (d->nfl > 0) {
        double oldest = d->fl[0].sent;
        int i;

        for (i = 1; i < d->nfl; i++)
            if (d->fl[i].sent < oldest)
                oldest = d->fl[i].sent;
        if (host_mono() - oldest > 2.0 * d->cfg->keepalive_s) {
            gw_mqtt_reconnect(d->mqtt);
            d->nfl = 0;
            return;
        }
    }
    /* look at the outbox when something was stored, when PUBACKs made room for
     * what did not fit in flight, and once a second in any case (a send that
     * failed quietly): each look is three queries */
    /* taken before the look: what is stored after it is news for the next */
    stored = atomic_exchange(&d->stored, 0);
    if (stored || (acked > 0 && d->blocked) || host_mono() - d->last_look >= 1.0) {
        d->last_look = host_mono();
        publish_some(d);
    }
}

/* How long the main thread may sleep when nothing wakes it: until the next
 * look at the outbox (once a second while connected: a send that failed
 * quietly, a half-open link), the MQTT client's next reconnection, or the
 * store's minute; a second at most. Never less than a millisecond: a deadline
 * that work did not move (no look while the broker is away) must not make
 * the loop spin. */
static double idle_s(struct daemon *d, double last_trim)
{
    double now = host_mono(), s = 1.0, m = gw_mqtt_next_tick_s(d->mqtt);

    if (gw_mqtt_connected(d->mqtt, NULL) && d->last_look + 1.0 - now < s)
        s = d->last_look + 1.0 - now;
    if (m < s)
        s = m;
    if (last_trim + 60 - now < s)
        s = last_trim + 60 - now;
    return s > 0.001 ? s : 0.001;
}

/* --check-config and --allow-root have no letter: neither is typed often */
enum { OPT_CHECK = HOST_OPT_LONG, OPT_ALLOW_ROOT };

static const struct host_opt opts[] = {
    {'c', "config", "FILE", "configuration (default /etc/smamid/gateway.ini)"},
    {OPT_CHECK, "check-config", NULL, "check the configuration and exit (0 valid, 2 invalid)"},
    {'f', "foreground", NULL, "run in the foreground (the only mode; for systemd)"},
    {OPT_ALLOW_ROOT, "allow-root", NULL,
     "run as root all the same (a test, a demo); the service\n"
     "runs as the user smamid, in the group dialout"},
    {'V', "version", NULL, "print the version"},
    HOST_OPT_HELP,
    HOST_OPT_END};

/* The command line: -1 to go on, else the exit status. */
static int parse_args(int argc, char **argv, const char **path, int *check, int *allow_root)
{
    static struct host_getopt g;
    int c;

    while ((c = host_getopt(&g, opts, argc, argv)) != -1) {
        switch (c) {
        case 'c':
            *path = optarg;
            break;
        case OPT_CHECK:
            *check = 1;
            break;
        case 'f':
            break;
        case OPT_ALLOW_ROOT:
            *allow_root = 1;
            break;
        case 'V':
            printf("smamid-gateway %s\n", GW_VERSION);
            return 0;
        case 'h':
            host_usage(
                stdout,
                "usage: smamid-gateway [-c FILE] [--check-config] [--foreground] [--allow-root]\n"
                "Polls smamid units on RS485 and publishes their tilts over MQTT.\n\n",
                opts,
                "Signals: SIGTERM/SIGINT finish the cycle, flush, publish offline, exit 0;\n"
                "SIGHUP reloads the configuration (an invalid one is reported and the old "
                "kept).\n"
                "Exit status: 0 stopped, 1 run-time failure, 2 bad usage or configuration.\n");
            return 0;
        default:
            fprintf(stderr, "smamid-gateway: see smamid-gateway --help\n");
            return 2;
        }
    }
    if (optind != argc) {
        fprintf(stderr, "smamid-gateway: unexpected %s (see smamid-gateway --help)\n",
                argv[optind]);
        return 2;
    }
    return -1;
}

/* --check-config on a file that loaded: valid, and which devices are not
 * there. Not an error (the adapter may be plugged in later: the gateway
 * retries every 2 s), but what a technician checking the file asks. */
static int check_config(const char *path, const struct gw_config *cfg)
{
    int b;

    printf("%s: valid: %d bus(es), %d unit(s), site %s, gateway %s\n", path, cfg->nbus,
           cfg->nunits, cfg->site, cfg->id);
    for (b = 0; b < cfg->nbus; b++) {
        struct stat st;

        if (stat(cfg->bus[b].device, &st) != 0)
            printf("%s: bus %s: device %s: %s (the gateway waits for it, trying every "
                   "2 s)\n", path, cfg->bus[b].name, cfg->bus[b].device, strerror(errno));
        else if (!S_ISCHR(st.st_mode))
            printf("%s: bus %s: device %s is not a character device (a serial port)\n", path,
                   cfg->bus[b].name, cfg->bus[b].device);
    }
    return 0;
}

/* The broker's client, with the login read from its file (the client keeps
 * copies; the password leaves this function's stack with it). */
static int mqtt_open(struct daemon *d)
{
    struct gw_mqtt_cfg mc;
    char password[256] = "";
    int rc;

    if (host_mqtt_password(&d->cfg->auth, password, sizeof(password)) != 0) {
        host_log(LOG_ERR, "[mqtt] password_file %s: %s", d->cfg->auth.password_file,
                 strerror(errno));
        return 2;
    }
    memset(&mc, 0, sizeof(mc));
    mc.uri = d->cfg->mqtt_uri;
    mc.client_id = d->cfg->client_id;
    mc.auth = &d->cfg->auth;
    mc.password = password;
    mc.keepalive_s = d->cfg->keepalive_s;
    mc.will_topic = d->status_topic;
    mc.will = will_json;
    mc.will_ctx = d;
    /* Commands change results (a baseline reset clears raised alarms): off
     * unless the site says so, and then only as safe as the broker's ACL on
     * the command topic (docs/gateway.md, Commands). */
    mc.command_topic = d->cfg->commands ? d->command_topic : NULL;
    mc.notify = gw_wake;
    if (!d->cfg->commands)
        host_log(LOG_INFO, "commands off: [mqtt] commands = yes takes them from %s",
                 d->command_topic);
    rc = gw_mqtt_start(&mc, &d->mqtt) != 0;
    explicit_bzero(password, sizeof(password)); /* not elided as a dead store may be */
    return rc;
}

/* The wake-ups, the outbox, the broker's client, the signals, the action
 * runner and the buses' threads: 0, or the exit status. */
static int gateway_open(struct daemon *d)
{
    static const int sigs[] = {SIGTERM, SIGINT, SIGHUP, 0};
    char err[1024];
    int rc;

    host_log_open("smamid-gateway", d->cfg->use_syslog, d->cfg->log_level);
    if (gw_wake_open() != 0 || gw_stop_init(&d->poll_stop) != 0) {
        host_log(LOG_ERR, "cannot set up the wake-ups: %s", strerror(errno));
        return 1;
    }
    if (gw_store_open(d->cfg->store_path, d->cfg->store_max_mb, &d->store, err, sizeof(err)) !=
        0) {
        host_log(LOG_ERR, "%s", err);
        return 1;
    }
    /* every handle attached to it (the deletes', each bus's) tells the same */
    gw_store_on_stored(d->store, on_stored, d);
    if (gw_store_attach(d->store, &d->acks, err, sizeof(err)) != 0) {
        host_log(LOG_ERR, "%s", err);
        gw_store_close(d->store);
        return 1;
    }
    if (gw_store_lazy_commits(d->acks) != 0)
        host_log(LOG_WARNING, "store: deletes stay synchronous: %s", gw_store_error(d->acks));
    snprintf(d->status_topic, sizeof(d->status_topic), "smamid/v1/%s/gateway/%s/status",
             d->cfg->site, d->cfg->id);
    snprintf(d->command_topic, sizeof(d->command_topic), "smamid/v1/%s/gateway/%s/command",
             d->cfg->site, d->cfg->id);
    d->boot_ms = gw_store_boot(d->store, host_now_ms());
    if ((rc = mqtt_open(d)) != 0)
        return rc;
    host_catch_signals(on_signal, sigs);
    signal(SIGPIPE, SIG_IGN);
    host_log(LOG_NOTICE,
             "smamid-gateway %s: site %s, gateway %s, %d unit(s) on %d bus(es), "
             "outbox %s (%lld waiting)",
             GW_VERSION, d->cfg->site, d->cfg->id, d->cfg->nunits, d->cfg->nbus,
             d->cfg->store_path, (long long)gw_store_count(d->store));
    if ((d->actions = gw_action_start()) == NULL || start_polling(d) != 0) {
        stop_polling(d);
        gw_action_stop(d->actions);
        return 1;
    }
    d->nt.watchdog_s = host_watchdog_s();
    return 0;
}

/* SIGHUP: the file read again; applied (the buses' threads stopped and
 * started on it) unless it is invalid or changes what only a restart does. */
static void reload(struct daemon *d)
{
    struct gw_config *next = d->spare;
    const char *fixed;
    char err[1024];

    if (gw_config_load(d->path, next, err, sizeof(err)) != 0) {
        host_log(LOG_ERR, "reload refused, keeping the running configuration: %s", err);
        return;
    }
    if ((fixed = gw_config_fixed_change(d->cfg, next)) != NULL) {
        host_log(LOG_ERR,
                 "reload refused, keeping the running configuration: %s: %s "
                 "changed, which only a restart applies",
                 d->path, fixed);
        return;
    }
    host_log(LOG_NOTICE, "reloading %s", d->path);
    host_notify("RELOADING=1");
    stop_polling(d);
    d->spare = d->cfg;
    d->cfg = next;
    host_log_open("smamid-gateway", d->cfg->use_syslog, d->cfg->log_level);
    if (start_polling(d) != 0)
        host_log(LOG_ERR, "reload: polling did not restart");
    d->nt.ready = 0; /* READY=1 again once the buses have tried their ports */
}

/* Once a minute: the outbox's age limit, its reserve, and freed memory
 * handed back. A box without RTC or network may start with its clock days
 * off, or have it set right after messages were stored under a wrong one:
 * no deletion by age before a broker has taken a message (the cap still
 * bounds the file). */
static void housekeeping(struct daemon *d)
{
    if (host_mono() - d->last_trim <= 60)
        return;
    gw_store_trim(d->store, d->delivered ? d->cfg->retention_days : 0, host_now_ms());
    gw_store_keep_reserve(d->store);
    give_back_freed_memory();
    d->last_trim = host_mono();
}

static void gateway_loop(struct daemon *d)
{
    while (!stop_requested) {
        double s, ping;

        notify_step(d, &d->nt);
        if (reload_requested) {
            reload_requested = 0;
            reload(d);
        }
        publisher_step(d);
        housekeeping(d);
        s = idle_s(d, d->last_trim);
        ping = d->nt.next_ping - host_mono();
        /* wake for the watchdog's ping too */
        gw_wake_wait(d->nt.watchdog_s > 0 && ping < s ? (ping > 0.001 ? ping : 0.001) : s);
    }
}

/* A clean stop: the cycle finished, up to 5 s to deliver what is waiting,
 * and offline said as the will of the connection it ends. */
static void gateway_close(struct daemon *d)
{
    double t0;
    unsigned gen = 0;
    char *offline;

    host_notify("STOPPING=1");
    host_log(LOG_NOTICE, "stopping: finishing the cycle and flushing the outbox");
    stop_polling(d);
    t0 = host_mono();
    while (host_mono() - t0 < 5 && gw_store_count(d->store) > 0) {
        publisher_step(d);
        flush_deletes(d);
        gw_wake_wait(0.1); /* a PUBACK wakes it sooner */
    }
    flush_deletes(d);
    gw_action_stop(d->actions);
    host_log(LOG_NOTICE, "stopped with %lld message(s) kept in the outbox",
             (long long)gw_store_count(d->store));
    gw_mqtt_connected(d->mqtt, &gen);
    offline = status_json(d, "offline", gen);
    gw_mqtt_stop(d->mqtt, offline);
    gw_store_close(d->acks);
    gw_store_close(d->store);
    free(d->del);
    free(offline);
}

int main(int argc, char **argv)
{
    static struct daemon d;
    static struct gw_config cfg_a, cfg_b;
    const char *path = "/etc/smamid/gateway.ini";
    char err[1024];
    int check = 0, allow_root = 0, rc;

    if ((rc = parse_args(argc, argv, &path, &check, &allow_root)) >= 0)
        return rc;
    if (gw_config_load(path, &cfg_a, err, sizeof(err)) != 0) {
        fprintf(stderr, "smamid-gateway: %s\n", err);
        return 2;
    }
    if (check)
        return check_config(path, &cfg_a);
    if (geteuid() == 0 && !allow_root) {
        /* a daemon that parses what units and a broker send needs no root; a
         * hole in it must not be one in the box */
        fprintf(stderr, "smamid-gateway: refusing to run as root: run it as the user smamid "
                        "(in the group dialout; gateway/smamid-gateway.service does), or pass "
                        "--allow-root\n");
        return 2;
    }
    d.cfg = &cfg_a;
    d.spare = &cfg_b;
    d.path = path;
    if ((rc = gateway_open(&d)) != 0)
        return rc;
    gateway_loop(&d);
    gateway_close(&d);
    return 0;
}
