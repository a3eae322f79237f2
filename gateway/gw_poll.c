/* SPDX-License-Identifier: MIT */
/* One thread per bus: each cycle, one block read per unit; a unit that does
 * not answer costs one timeout and one retry, then is backed off alone. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "gw_poll.h"

#include "gw_alarm.h"
#include "gw_gateway.h"
#include "gw_result.h"
#include "host_clock.h"
#include "host_log.h"
#include "host_modbus.h"
#include "host_window.h"

#define BACKOFF_MAX_S 600.0
/* The share of the line's time a misbehaving unit may take from the others:
 * after a failure that kept the line busy for c seconds, it is next asked no
 * sooner than c / LINE_SHARE from now (docs/gateway.md, Polling). */
#define LINE_SHARE 0.01

int gw_stop_init(struct gw_stop *s)
{
    pthread_condattr_t a;
    int rc;

    atomic_store(&s->flag, 0);
    if (pthread_mutex_init(&s->lock, NULL) != 0 || pthread_condattr_init(&a) != 0)
        return -1;
    /* deadlines are on the monotonic clock: a wall clock set by NTP must not
     * make a thread sleep an hour or spin */
    rc = pthread_condattr_setclock(&a, CLOCK_MONOTONIC) != 0 || pthread_cond_init(&s->cond, &a) != 0;
    pthread_condattr_destroy(&a);
    return rc ? -1 : 0;
}

void gw_stop_clear(struct gw_stop *s)
{
    atomic_store(&s->flag, 0);
}

void gw_stop_request(struct gw_stop *s)
{
    pthread_mutex_lock(&s->lock);
    atomic_store(&s->flag, 1);
    pthread_cond_broadcast(&s->cond);
    pthread_mutex_unlock(&s->lock);
}

static int stopping(const struct gw_bus_rt *bus)
{
    return atomic_load(&bus->stop->flag);
}

/* The promise the watchdog holds the thread to: back at the loop's top by t
 * (host_mono s) plus the longest a cycle may take */
static void back_by(struct gw_bus_rt *bus, double t)
{
    atomic_store(&bus->back_by_ms, (long long)(t * 1000) + GW_CYCLE_MAX_MS(bus->nunits));
}

/* Sleep until t (host_mono) in one wait, or until the stop is requested. */
static void sleep_until(double t, struct gw_stop *stop)
{
    struct timespec ts;

    ts.tv_sec = (time_t)t;
    ts.tv_nsec = (long)((t - (double)ts.tv_sec) * 1e9);
    pthread_mutex_lock(&stop->lock);
    while (!atomic_load(&stop->flag) && host_mono() < t)
        if (pthread_cond_timedwait(&stop->cond, &stop->lock, &ts) != 0 && host_mono() >= t)
            break;
    pthread_mutex_unlock(&stop->lock);
}

static void set_status(struct gw_bus_rt *bus, struct gw_unit_rt *u, enum gw_unit_status s,
                       const char *reason)
{
    if (u->status == s && strcmp(u->reason, reason) == 0)
        return;
    if (s == GW_UNIT_ONLINE)
        host_log(LOG_NOTICE, "unit %s (bus %s, address %d): online", u->ucfg->name, bus->bcfg->name,
                 u->ucfg->address);
    else
        host_log(LOG_WARNING, "unit %s (bus %s, address %d): %s: %s", u->ucfg->name,
                 bus->bcfg->name, u->ucfg->address, s == GW_UNIT_FAULT ? "fault" : "offline",
                 reason);
    u->status = s;
    snprintf(u->reason, sizeof(u->reason), "%s", reason);
    (void)gw_status_store(bus, u, host_now_ms()); /* said, and kept for the next cycle */
}

static void count_failure(struct gw_unit_rt *u, enum host_io_result r)
{
    switch (r) {
    case HOST_IO_TIMEOUT:
        u->timeouts++;
        break;
    case HOST_IO_CRC:
        u->crc_errors++;
        break;
    case HOST_IO_EXCEPTION:
        u->exceptions++;
        break;
    default:
        u->other_errors++;
    }
}

/* Keep a unit that kept the line busy for busy_s more than a unit that does
 * not answer would have (its timeout) from taking more than LINE_SHARE of
 * the line's time. */
static void hold_off(struct gw_unit_rt *u, double busy_s)
{
    if (u->backoff_s < busy_s / LINE_SHARE)
        u->backoff_s = busy_s / LINE_SHARE;
    if (u->backoff_s > BACKOFF_MAX_S)
        u->backoff_s = BACKOFF_MAX_S;
    u->next_try = host_mono() + u->backoff_s;
}

/* A failed cycle: offline at once, then exponential backoff of this unit
 * only, longer when it kept the line busy (hold_off). */
static void unit_failed(struct gw_bus_rt *bus, struct gw_unit_rt *u, const char *reason,
                        double busy_s)
{
    u->failures++;
    u->backoff_s = u->failures == 1 ? bus->cfg->poll_interval_s : u->backoff_s * 2;
    hold_off(u, busy_s);
    set_status(bus, u, GW_UNIT_OFFLINE, reason);
}

static struct gw_unit_rt *unit_at(const struct gw_bus_rt *bus, int address)
{
    int i;

    for (i = 0; i < bus->nunits; i++)
        if (bus->units[i]->ucfg->address == address)
            return bus->units[i];
    return NULL;
}

/* What went wrong, in words an operator can act on. */
static void describe(enum host_io_result r, const struct host_io_info *in, int detail, char *why,
                     size_t n)
{
    if (r == HOST_IO_EXCEPTION)
        snprintf(why, n, "Modbus exception %d", detail);
    else if (r == HOST_IO_INCOMPLETE)
        snprintf(why, n, "incomplete reply (%u of %u bytes by the deadline; line busy %.1f s)",
                 in->got, in->want, in->line_s);
    else if (r == HOST_IO_PROTOCOL && in->other >= 0)
        snprintf(why, n, "protocol error (a reply from address %d)", in->other);
    else if (r == HOST_IO_PROTOCOL && in->got < 5)
        snprintf(why, n, "protocol error (%u bytes no reply starts with; line busy %.1f s)",
                 in->got + in->dropped, in->line_s);
    else if (r == HOST_IO_PROTOCOL)
        snprintf(why, n, "protocol error (a reply of %u bytes, %u expected)", in->got,
                 in->want);
    else
        snprintf(why, n, "%s", host_io_name(r));
}

int gw_blame(const struct gw_bus_rt *bus, const struct gw_unit_rt *asked,
             const struct host_io_info *in, struct gw_blame *b)
{
    struct gw_unit_rt *o;

    memset(b, 0, sizeof(*b));
    if (in->stray > 0 && (o = unit_at(bus, in->stray_after)) != NULL) {
        b->stray_unit = o;
        b->stray = in->stray;
        b->stray_s = in->stray_s;
        /* a few bytes after a reply cost next to nothing; a unit that goes on
         * talking (50 ms is 50 characters at 9600 baud) is held off */
        b->hold_stray = in->stray_s > 0.05;
        b->drips = in->talker == o->ucfg->address;
    }
    if (in->other >= 0 && (o = unit_at(bus, in->other)) != NULL && o != asked && o->timed_out) {
        b->late_unit = o;
        b->late_s = in->line_s;
        return 1;
    }
    return 0;
}

/* The line time the last exchange lost to someone other than the unit asked,
 * put down to them (gw_blame): bytes after another's reply (they trail it),
 * or another unit's whole reply (a late one: that unit timed out just
 * before). The asked unit is not blamed for that; it is asked again. 1 when
 * the reply was another's late one, else 0. */
static int blame_others(struct gw_bus_rt *bus, const struct gw_unit_rt *asked,
                        const struct host_io_info *in)
{
    struct gw_blame b;
    struct gw_unit_rt *o;
    int late = gw_blame(bus, asked, in, &b);

    if ((o = b.stray_unit) != NULL) {
        o->stray_bytes += b.stray;
        o->line_busy_s += b.stray_s;
        if (b.hold_stray)
            hold_off(o, b.stray_s);
        if (!o->stray_told)
            host_log(LOG_WARNING,
                     "unit %s (bus %s, address %d): %u bytes after its reply%s, "
                     "dropped (said once; counted in stray_bytes)",
                     o->ucfg->name, bus->bcfg->name, o->ucfg->address, b.stray,
                     b.drips ? ", which it had stopped short: it drips" : "");
        o->stray_told = 1;
    }
    if ((o = b.late_unit) != NULL) {
        char why[160];

        o->line_busy_s += b.late_s;
        snprintf(why, sizeof(why), "late: replied during %s's request; raise response_timeout_ms",
                 asked->ucfg->name);
        /* the failure its timeout counted, now understood: beyond that
         * timeout it cost the whole of this exchange */
        hold_off(o, b.late_s);
        o->timed_out = 0;
        set_status(bus, o, GW_UNIT_OFFLINE, why);
    }
    return late;
}

/* Ask a unit for n input registers from start: at most one retry, and not
 * after a timeout, an exception or an incomplete reply (asking again at
 * once will not help); a garbled reply is worth asking again. A failure is
 * counted, put down to whoever caused it, and, when `fail` is set, takes
 * the unit offline and backs it off. */
static enum host_io_result ask(struct gw_bus_rt *bus, struct host_port *port, struct gw_unit_rt *u,
                               int start, int n, uint16_t *regs, int fail, int *port_failed)
{
    const struct host_io_info *in = host_port_info(port);
    enum host_io_result r = HOST_IO_OK;
    double busy_s = 0;
    char why[160] = "";
    int attempt, detail = 0, late;

    for (attempt = 0; attempt < 2; attempt++) {
        u->requests++;
        r = host_port_read_input(port, u->ucfg->address, start, n, regs, &detail);
        late = blame_others(bus, u, in);
        if (r == HOST_IO_OK)
            break;
        if (r == HOST_IO_BUSY) {
            /* the line's: another unit (in->talker) was still talking, or
             * began its late reply in this one's; that one is held off for
             * it (blame_others), this one asked again next cycle */
            break;
        }
        count_failure(u, r);
        describe(r, in, detail, why, sizeof(why));
        if (r == HOST_IO_PORT) {
            *port_failed = 1;
            break;
        }
        /* a unit that answers nothing costs its timeout; one that answers
         * wrongly, the line time until the line fell quiet, unless what it
         * heard was another's late reply: beyond a timeout, that is held
         * against it */
        if (!late && in->line_s > in->allowed_s)
            busy_s += in->line_s - in->allowed_s;
        if (r == HOST_IO_EXCEPTION || r == HOST_IO_TIMEOUT || r == HOST_IO_INCOMPLETE)
            break;
    }
    u->timed_out = r == HOST_IO_TIMEOUT;
    u->line_busy_s += busy_s;
    if (r != HOST_IO_OK && r != HOST_IO_BUSY && fail)
        unit_failed(bus, u, why, busy_s);
    return r;
}

/* Merge windows into one result (gw_average.c): `average` of them, or as
 * many as arrive in `publish_interval_s`, whichever comes first. */
static int average(struct gw_unit_rt *u, const struct smamid_reg_window *w,
                   struct smamid_reg_window *out)
{
    int enough;

    if (u->ucfg->average <= 1 && u->ucfg->publish_interval_s <= 0) {
        *out = *w;
        return 1;
    }
    if (u->avg.n == 0)
        u->avg_started = host_mono();
    if (gw_average_add(&u->avg, w) != 0)
        host_log(LOG_WARNING, "unit %s: out of memory for the halves of a merged window: "
                 "it is read without them", u->ucfg->name);
    enough = u->ucfg->publish_interval_s > 0
                 ? host_mono() - u->avg_started >= u->ucfg->publish_interval_s ||
                       (u->ucfg->average > 1 && (int)u->avg.n >= u->ucfg->average)
                 : (int)u->avg.n >= u->ucfg->average;
    if (!enough)
        return 0;
    return gw_average_take(&u->avg, w, out) == 0;
}

/* A window no sensor of this unit can give (a broken or hostile unit): a mean
 * or a spread beyond 1.5 times its range (a calibration moves a reading by far
 * less), more samples than a window register holds, or a temperature no MEMS
 * part survives. 1 with the reason in why, else 0. */
int gw_window_implausible(uint16_t full_scale_g, const struct smamid_reg_window *w, char *why,
                          size_t n)
{
    double range_ug = (full_scale_g ? full_scale_g : 2) * 1.5e6;
    int i;

    for (i = 0; i < 3; i++) {
        int mean_bad = fabs((double)w->mean_ug[i]) > range_ug;

        if (mean_bad || w->std_ug_q8[i] / 256.0 > range_ug) {
            snprintf(why, n, "implausible window: %c %s %.3f g, beyond the ±%u g range",
                     'x' + i, mean_bad ? "mean" : "spread",
                     (mean_bad ? w->mean_ug[i] : w->std_ug_q8[i] / 256.0) / 1e6,
                     full_scale_g ? full_scale_g : 2u);
            return 1;
        }
    }
    if (w->count == 0 || w->count > 65535u) {
        snprintf(why, n, "implausible window: %lu samples (1..65535)", (unsigned long)w->count);
        return 1;
    }
    if (w->temp_mdegc < -60000 || w->temp_mdegc > 150000) {
        snprintf(why, n, "implausible window: %.1f °C", w->temp_mdegc / 1000.0);
        return 1;
    }
    return 0;
}

static void poll_unit(struct gw_bus_rt *bus, struct host_port *port, struct gw_unit_rt *u,
                      int *port_failed)
{
    uint16_t regs[SMAMID_IREG_IDENTITY_COUNT + SMAMID_IREG_WINDOW_COUNT];
    struct smamid_reg_window w, merged;

    if (!u->identity_ok) {
        struct smamid_reg_identity id;
        int rc;

        if (ask(bus, port, u, SMAMID_IREG_IDENTITY, SMAMID_IREG_IDENTITY_COUNT, regs, 1,
                port_failed) != HOST_IO_OK)
            return;
        rc = smamid_reg_identity_decode(regs, SMAMID_IREG_IDENTITY_COUNT, &id);
        if (rc != SMAMID_OK) {
            char reason[96];

            snprintf(reason, sizeof(reason), "%s (register 0 = 0x%04X, 1 = %u)",
                     smamid_strerror(rc), regs[0], regs[1]);
            u->failures = 10; /* not ours: look again only now and then */
            u->backoff_s = BACKOFF_MAX_S / 4;
            u->next_try = host_mono() + u->backoff_s;
            set_status(bus, u, GW_UNIT_FAULT, reason);
            return;
        }
        u->identity_ok = 1;
        host_convs_of(id.sens_lsb_per_g, u->conv);
        /* The halves (map version 2) cost 12 bytes a result on the line
         * (28 registers, not 22: 111 results/s at 115200 baud become 99).
         * They tell a truth that moved inside a window only where the codes
         * say more than the mean: a part whose noise is under half a count
         * on some axis, or not declared. A part that dithers its codes reads
         * the same without them, and the prefix of the block is a read of
         * its own (docs/register-map.md). */
        u->window_regs = SMAMID_IREG_WINDOW_COUNT_V1;
        if (id.map_version >= 2) {
            int i;

            for (i = 0; i < 3; i++)
                if (u->ucfg->noise_ug_q8[i] == 0 ||
                    (uint64_t)u->ucfg->noise_ug_q8[i] * 2u < smamid_conv_step_ug_q8(&u->conv[i]))
                    u->window_regs = SMAMID_IREG_WINDOW_COUNT;
        }
        u->full_scale_g = id.full_scale_g;
        /* the kept state is the physical unit's, not the name's: a box tried
         * on the bench and taken to a site has other units under the names */
        if (u->persist.serial != 0 && u->persist.serial != id.serial) {
            host_log(LOG_NOTICE,
                     "unit %s: serial %lu, where its kept state was learnt on serial %lu: "
                     "another unit under this name, so its baseline, thermal fit and noise "
                     "start afresh (its seq goes on from %llu)",
                     u->ucfg->name, (unsigned long)id.serial, (unsigned long)u->persist.serial,
                     (unsigned long long)u->persist.seq);
            u->other_unit = 1;
        }
        u->persist.serial = id.serial;
    }

    if (ask(bus, port, u, SMAMID_IREG_WINDOW, u->window_regs, regs, 1, port_failed) != HOST_IO_OK)
        return;
    u->failures = 0;
    u->backoff_s = 0;
    u->next_try = 0;

    smamid_reg_window_decode(regs, u->window_regs, &w);
    {
        char why[96];

        if (w.seq != 0 && gw_window_implausible(u->full_scale_g, &w, why, sizeof(why))) {
            /* said once, when it starts; the unit is reported, nothing published */
            if (!u->implausible)
                host_log(LOG_WARNING, "unit %s: window %u not published: %s", u->ucfg->name, w.seq,
                         why);
            u->implausible = 1;
            set_status(bus, u, GW_UNIT_FAULT, why);
            return;
        }
        if (u->implausible)
            host_log(LOG_NOTICE, "unit %s: plausible again from window %u", u->ucfg->name, w.seq);
        u->implausible = 0;
    }
    set_status(bus, u, GW_UNIT_ONLINE, "");
    if (w.seq == 0)
        return; /* no window since the unit started */
    if (u->have_last && w.seq == u->last_window_seq)
        return; /* de-duplicated: the same window */
    if (u->have_last && w.seq < u->last_window_seq) {
        u->restarts++;
        host_log(LOG_WARNING, "unit %s restarted (window %u after %u)", u->ucfg->name, w.seq,
                 u->last_window_seq);
    } else if (u->have_last && w.seq > u->last_window_seq + 1) {
        u->missed_windows += w.seq - u->last_window_seq - 1;
    }
    u->last_window_seq = w.seq;
    u->have_last = 1;
    u->windows++;
    if (average(u, &w, &merged))
        (void)gw_result_store(bus, u, &merged, host_now_ms()); /* what was lost is said */
}

/* The raw ring, where configured: one 125-register read; the same samples
 * read twice are stored once. */
static void poll_raw(struct gw_bus_rt *bus, struct host_port *port, struct gw_unit_rt *u,
                     int *port_failed)
{
    uint16_t regs[SMAMID_IREG_RING_COUNT];
    int16_t samples[SMAMID_RING_SAMPLES][3];
    struct smamid_reg_ring_header h;

    /* a failed read is not the unit failing: the next cycle asks again, the
     * ring is idempotent */
    if (ask(bus, port, u, SMAMID_IREG_RING, SMAMID_IREG_RING_COUNT, regs, 0, port_failed) !=
        HOST_IO_OK)
        return;
    if (smamid_reg_ring_decode(regs, SMAMID_IREG_RING_COUNT, &h, samples) == SMAMID_OK)
        /* one not stored is read again next cycle */
        (void)gw_raw_store(bus, u, &h, (const int16_t(*)[3])samples, host_now_ms());
}

void *gw_poll_thread(void *arg)
{
    struct gw_bus_rt *bus = arg;
    struct host_port *port = NULL;
    double next_cycle = host_mono(), next_open = 0;
    char err[512], last_err[512] = "";
    int i;

    host_precise_timers(); /* the silence before a request is waited to the microsecond */
    while (!stopping(bus)) {
        int port_failed = 0;
        double now = host_mono();

        back_by(bus, now);
        if (port == NULL) {
            if (now < next_open) {
                back_by(bus, next_open);
                sleep_until(next_open, bus->stop);
                continue;
            }
            port = host_port_open(bus->bcfg, err, sizeof(err));
            atomic_store(&bus->tried_open, 1);
            if (port == NULL) {
                /* say it once, not every two seconds */
                if (strcmp(err, last_err) != 0)
                    host_log(LOG_ERR, "bus %s: %s; retrying every 2 s", bus->bcfg->name, err);
                snprintf(last_err, sizeof(last_err), "%s", err);
                next_open = now + 2;
                continue;
            }
            if (last_err[0] != '\0')
                host_log(LOG_NOTICE, "bus %s: %s open again", bus->bcfg->name, bus->bcfg->device);
            last_err[0] = '\0';
        }
        for (i = 0; i < bus->nunits && !stopping(bus) && !port_failed; i++) {
            struct gw_unit_rt *u = bus->units[i];

            /* a status not stored (said where it failed) is stored again, every
             * 10 s at most: a store that fails hard logs each refusal */
            if (u->status_unsaved && host_mono() >= u->status_retry_at)
                (void)gw_status_store(bus, u, host_now_ms());
            if (host_mono() < u->next_try) {
                if (gw_alarm_no_data(bus, u, host_now_ms()))
                    (void)gw_status_store(bus, u, host_now_ms());
                continue;
            }
            poll_unit(bus, port, u, &port_failed);
            if (u->status != GW_UNIT_ONLINE && gw_alarm_no_data(bus, u, host_now_ms()))
                (void)gw_status_store(bus, u, host_now_ms());
            if (u->ucfg->raw && u->status == GW_UNIT_ONLINE && !port_failed)
                poll_raw(bus, port, u, &port_failed);
            /* a result waits at most [store] commit_wait_ms for the rest of the cycle */
            gw_store_flush_due(bus->store, bus->cfg->commit_wait_ms / 1000.0);
        }
        /* the cycle's results in one transaction: one fsync, published together */
        gw_store_flush(bus->store);
        if (port_failed) {
            host_log(LOG_ERR, "bus %s: port error on %s: reopening", bus->bcfg->name,
                     bus->bcfg->device);
            host_port_close(port);
            port = NULL;
            next_open = host_mono() + 1;
            continue;
        }
        next_cycle += bus->cfg->poll_interval_s;
        if (next_cycle < host_mono())
            next_cycle = host_mono(); /* a slow cycle: do not try to catch up */
        back_by(bus, next_cycle);
        sleep_until(next_cycle, bus->stop);
    }
    host_port_close(port);
    return NULL;
}
