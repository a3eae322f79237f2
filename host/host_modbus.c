/* SPDX-License-Identifier: MIT */
/* The RS485 line, through libmodbus for the port and the requests. Replies
 * are read and framed here (host_rtu.h), not with
 * modbus_receive_confirmation(): libmodbus resets its
 * byte timeout at every byte (a unit dripping a byte every 100 ms holds the
 * master for seconds) and, when a reply is wrong, says neither which unit sent
 * it nor how much of it came. The poll loop needs both to put the line time a
 * misbehaving unit costs where it belongs (gw_poll.c). */
#define _POSIX_C_SOURCE 200809L
#include "host_modbus.h"

#include <errno.h>
#include <modbus.h>
#include <poll.h>
#include <stdio.h>
#include <sys/select.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "host_clock.h"
#include "host_rtu.h"

/* The longest a line may stay busy after a failure before we give up waiting
 * for it to fall quiet and ask anyway. */
#define DRAIN_MAX_MS 10000
/* The silence that ends a reply cut short: a unit that stopped mid-frame may
 * be dripping (a byte every 450 ms, beyond any response timeout), and its
 * next byte must not land in the next unit's reply. Longer than libmodbus's
 * 500 ms byte timeout: no reply pauses that long and goes on being Modbus. */
#define DRIP_SILENCE_S 1.0

struct host_port {
    modbus_t *ctx;
    int fd, baud, timeout_ms;
    double quiet_s; /* silence before each request: frame_delay_ms, at least 3.5 characters */
    int prev_addr; /* the unit asked last, whose reply stray bytes may trail; -1 */
    int talker;    /* a unit whose reply stopped short, until a DRIP_SILENCE_S of silence; -1 */
    /* the last unit that did not answer in time, and when: its first byte
     * may come in the next exchange (a drip slower than the timeout) */
    int timed_out;
    double timed_out_at;
    double last_busy; /* when the line was last busy (host_mono): the silence counts from there */
    struct host_io_info info;
    /* bytes read after the end of the last reply (a reply is read whole in
     * one read() where it can be: two system calls fewer a result, issue
     * 14): they are the line's next bytes, and the next drain counts them */
    uint8_t surplus[5 + 255];
    unsigned nsurplus;
};

/* Read and drop what arrives until the line has been quiet for quiet_s (at
 * most max_ms in all): the bytes dropped. The wait is to the microsecond
 * (pselect): poll's milliseconds would round 1.75 ms of silence up to 2 or 3,
 * a quarter of a 115200-baud transaction. */
static unsigned drain_q(struct host_port *p, double quiet_s, int max_ms, int *ret_quiet)
{
    double end = host_mono() + max_ms / 1e3;
    uint8_t buf[256];
    unsigned n = p->nsurplus;

    p->nsurplus = 0;
    *ret_quiet = 0;
    for (;;) {
        double left = end - host_mono(), wait = quiet_s > 0 ? quiet_s : 0;
        struct timespec ts;
        fd_set rd;
        int rc;
        ssize_t r;

        if (left <= 0)
            break;
        if (wait > left)
            wait = left;
        ts.tv_sec = (time_t)wait;
        ts.tv_nsec = (long)((wait - (double)ts.tv_sec) * 1e9);
        if (p->fd >= FD_SETSIZE) { /* not for select: milliseconds will do */
            struct pollfd pf = {p->fd, POLLIN, 0};

            rc = poll(&pf, 1, (int)(wait * 1e3 + 0.999));
        } else {
            FD_ZERO(&rd);
            FD_SET(p->fd, &rd);
            rc = pselect(p->fd + 1, &rd, NULL, NULL, &ts, NULL); /* a zero wait: what is there */
        }
        if (rc < 0 && errno == EINTR)
            continue;
        if (rc <= 0) {
            /* quiet (or a port error, which the next request reports) */
            *ret_quiet = wait >= quiet_s;
            break;
        }
        r = read(p->fd, buf, sizeof(buf));
        if (r <= 0)
            break; /* a pseudo-terminal whose other side went: nothing will come */
        n += (unsigned)r;
    }
    return n;
}

static unsigned drain(struct host_port *p, double quiet_s, int max_ms)
{
    int quiet;

    return drain_q(p, quiet_s, max_ms, &quiet);
}

void host_bus_defaults(struct host_bus_cfg *b, const char *name)
{
    memset(b, 0, sizeof(*b));
    if (name != NULL)
        snprintf(b->name, sizeof(b->name), "%s", name);
    b->baud = 19200;
    b->parity = 'E';
    b->stop_bits = 1;
    b->response_timeout_ms = 300;
    b->frame_delay_ms = 0; /* the standard's 3.5 characters, no more (issue 14) */
}

int host_parse_baud(const char *s, int *ret_baud)
{
    static const long bauds[] = {1200,  2400,   4800,   9600,   19200, 38400,
                                 57600, 115200, 230400, 460800, 921600};
    char *end;
    long v;
    size_t i;

    errno = 0;
    v = strtol(s, &end, 10);
    if (errno != 0 || end == s || *end != '\0')
        return -1;
    for (i = 0; i < sizeof(bauds) / sizeof(bauds[0]); i++)
        if (v == bauds[i]) {
            *ret_baud = (int)v;
            return 0;
        }
    return -1;
}

int host_parse_parity(const char *s, char *ret_parity)
{
    static const char *const words[][2] = {{"E", "even"}, {"O", "odd"}, {"N", "none"}};
    size_t i;

    for (i = 0; i < 3; i++)
        if (strcmp(s, words[i][0]) == 0 || strcmp(s, words[i][1]) == 0) {
            *ret_parity = words[i][0][0];
            return 0;
        }
    return -1;
}

struct host_port *host_port_open(const struct host_bus_cfg *b, char *err, size_t errlen)
{
    struct host_port *p = calloc(1, sizeof(*p));
    double silence_s;

    if (p == NULL) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    p->ctx = modbus_new_rtu(b->device, b->baud, b->parity, 8, b->stop_bits);
    if (p->ctx == NULL) {
        snprintf(err, errlen, "%s: %s", b->device, modbus_strerror(errno));
        free(p);
        return NULL;
    }
    if (modbus_connect(p->ctx) != 0) {
        snprintf(err, errlen, "%s: %s%s", b->device, modbus_strerror(errno),
                 errno == EACCES ? " (join the dialout group)" : "");
        modbus_free(p->ctx);
        free(p);
        return NULL;
    }
    if (b->rs485 && modbus_rtu_set_serial_mode(p->ctx, MODBUS_RTU_RS485) != 0) {
        snprintf(err, errlen, "%s: RS485 mode: %s", b->device, modbus_strerror(errno));
        host_port_close(p);
        return NULL;
    }
    p->fd = modbus_get_socket(p->ctx);
    p->baud = b->baud;
    p->timeout_ms = b->response_timeout_ms;
    /* a frame ends after 3.5 characters of silence; frame_delay_ms may ask for more */
    silence_s = host_rtu_silence_s(b->baud);
    p->quiet_s = b->frame_delay_ms / 1e3 > silence_s ? b->frame_delay_ms / 1e3 : silence_s;
    p->prev_addr = -1;
    p->talker = -1;
    p->timed_out = -1;
    /* what arrived before we opened (a reply to another master, noise at
     * plug-in, a late reply to the gateway we replace) is not the answer to
     * our first request: drop it, and, when the line is not quiet, what is
     * still coming */
    modbus_flush(p->ctx);
    if (drain(p, p->quiet_s, DRAIN_MAX_MS) > 0)
        drain(p, p->timeout_ms / 1e3, DRAIN_MAX_MS);
    p->last_busy = host_mono();
    return p;
}

void host_port_close(struct host_port *p)
{
    if (p == NULL)
        return;
    modbus_close(p->ctx);
    modbus_free(p->ctx);
    free(p);
}

enum host_io_result host_reply_check(const uint8_t *req, int nregs, const uint8_t *rsp, int len,
                                     uint16_t *regs, int *detail, int *other)
{
    int fn = req[1], need = host_rtu_reply_length(rsp, len, fn), i;

    *other = -1;
    if (len == 0)
        return HOST_IO_TIMEOUT;
    if (need < 0)
        return HOST_IO_PROTOCOL; /* no reply to this request starts so: noise, or another's */
    if (need == 0 || len < need)
        return HOST_IO_INCOMPLETE;
    if (!host_rtu_crc_ok(rsp, need))
        return HOST_IO_CRC;
    if (rsp[0] != req[0]) {
        *other = rsp[0]; /* a whole, good frame from another unit: its late reply */
        return HOST_IO_PROTOCOL;
    }
    if (rsp[1] & 0x80) {
        *detail = rsp[2];
        return HOST_IO_EXCEPTION;
    }
    if (fn == 16 ? memcmp(rsp + 2, req + 2, 4) != 0 : rsp[2] != 2 * nregs)
        return HOST_IO_PROTOCOL; /* another register count than asked */
    for (i = 0; fn != 16 && i < nregs; i++)
        regs[i] = (uint16_t)(rsp[3 + 2 * i] << 8 | rsp[4 + 2 * i]);
    return HOST_IO_OK;
}

/* One request and its reply, within a deadline: the response timeout plus the
 * time request and reply take on the wire, whatever the unit's byte pace. */
static enum host_io_result exchange(struct host_port *p, const uint8_t *req, int req_len, int fn,
                                    int nregs, uint16_t *regs, int *detail)
{
    uint8_t rsp[5 + 255];
    int want = fn == 16 ? 8 : 5 + 2 * nregs, need = 0, len = 0, addr = req[0];
    struct host_io_info *in = &p->info;
    double t0, deadline;
    enum host_io_result r;

    memset(in, 0, sizeof(*in));
    in->other = -1;
    in->stray_after = p->prev_addr;
    in->talker = p->talker;
    *detail = 0;
    /* the silence Modbus wants before a request, and no more: what remains
     * of it since the line was last busy. What breaks it trails the
     * previous reply (a unit that sends more than it should); then the whole
     * silence after it. */
    t0 = host_mono();
    {
        double left = p->quiet_s - (t0 - p->last_busy);

        in->stray = drain(p, left, DRAIN_MAX_MS);
    }
    if (in->stray || p->talker >= 0) {
        /* after a reply cut short, the whole silence a dripping unit
         * breaks: its bytes are the line's, put down to it, not to the
         * unit asked next (whose request they would garble) */
        int quiet;

        in->stray += drain_q(p, p->talker >= 0 ? DRIP_SILENCE_S : p->quiet_s, DRAIN_MAX_MS, &quiet);
        in->stray_s = host_mono() - t0;
        if (p->talker >= 0) {
            in->stray_after = p->talker;
            if (!quiet) {
                /* still talking after DRAIN_MAX_MS: nobody can be asked */
                p->last_busy = host_mono();
                in->line_s = in->stray_s;
                return HOST_IO_BUSY;
            }
            p->talker = -1;
        }
    }
    p->prev_addr = addr;
    modbus_set_slave(p->ctx, addr);
    t0 = host_mono();
    if (modbus_send_raw_request(p->ctx, req, req_len) < 0) {
        *detail = errno;
        return HOST_IO_PORT;
    }
    in->allowed_s = p->timeout_ms / 1e3 + host_rtu_chars_s(p->baud, req_len + 2 + want);
    deadline = t0 + in->allowed_s;
    for (;;) {
        struct pollfd pf = {p->fd, POLLIN, 0};
        double left_ms = (deadline - host_mono()) * 1e3;
        ssize_t got;
        int rc;

        if (left_ms <= 0)
            break;
        rc = poll(&pf, 1, (int)left_ms + 1);
        if (rc < 0 && errno == EINTR)
            continue;
        if (rc < 0) {
            *detail = errno;
            return HOST_IO_PORT;
        }
        if (rc == 0)
            continue; /* the loop's deadline test ends it */
        /* the whole reply at once, as it usually comes: as much as the
         * frame needs, or what this request's reply is when that is not
         * known yet */
        got = read(p->fd, rsp + len, (size_t)((need > 0 ? need : want) - len));
        if (got < 0 && (errno == EINTR || errno == EAGAIN))
            continue;
        if (got <= 0) {
            *detail = got < 0 ? errno : EIO;
            return HOST_IO_PORT;
        }
        len += (int)got;
        need = host_rtu_reply_length(rsp, len, fn);
        if (need < 0 || (need > 0 && len >= need))
            break;
    }
    if (need > 0 && len > need) { /* what came after a shorter frame (an exception) */
        p->nsurplus = (unsigned)(len - need);
        memcpy(p->surplus, rsp + need, p->nsurplus);
        len = need;
    }
    in->got = (unsigned)len;
    in->want = (unsigned)want;
    r = host_reply_check(req, nregs, rsp, len, regs, detail, &in->other);
    {
        /* A reply that is not one and starts with the address of the unit
         * that timed out just before: that unit's reply, begun late (a
         * drip), which garbled this request. Its, not this unit's. */
        int culprit = -1;

        if (r != HOST_IO_OK && r != HOST_IO_EXCEPTION && in->other < 0 && len > 0 &&
            p->timed_out >= 0 && p->timed_out != addr && rsp[0] == p->timed_out &&
            t0 - p->timed_out_at < 2 * DRIP_SILENCE_S)
            culprit = p->timed_out;
        if (r == HOST_IO_TIMEOUT) {
            p->timed_out = addr;
            p->timed_out_at = host_mono();
        }
        if (culprit >= 0) {
            int quiet;
            unsigned more = drain_q(p, DRIP_SILENCE_S, DRAIN_MAX_MS, &quiet);

            p->talker = quiet ? -1 : culprit;
            p->timed_out = -1;
            p->last_busy = host_mono();
            in->line_s = p->last_busy - t0;
            in->stray = (unsigned)len + more;
            in->stray_after = culprit;
            in->stray_s = in->line_s;
            in->talker = culprit;
            return HOST_IO_BUSY;
        }
    }
    if (r != HOST_IO_OK && r != HOST_IO_EXCEPTION) {
        /* Wait out the line before anyone is asked again. A frame that came
         * whole and alone (a bad CRC, a wrong count) or nothing at all (a
         * late reply shows itself later as another's frame) needs only the
         * usual silence; anything else means a unit is still talking, maybe
         * our own reply behind another's: wait for a response timeout of
         * silence. */
        unsigned more = drain(p, p->quiet_s, DRAIN_MAX_MS);

        if (r == HOST_IO_INCOMPLETE) {
            /* a reply that stopped short: a unit dripping is still talking
             * (its silence never comes); until a whole DRIP_SILENCE_S of
             * it, its bytes are its own */
            int quiet;
            double s = p->timeout_ms / 1e3 > DRIP_SILENCE_S ? p->timeout_ms / 1e3 : DRIP_SILENCE_S;

            more += drain_q(p, s, DRAIN_MAX_MS, &quiet);
            p->talker = quiet ? -1 : addr;
        } else if (more || in->other >= 0 || need < 0)
            more += drain(p, p->timeout_ms / 1e3, DRAIN_MAX_MS);
        in->dropped = more;
    }
    p->last_busy = host_mono();
    in->line_s = p->last_busy - t0;
    return r;
}

enum host_io_result host_port_read_input(struct host_port *p, int address, int start, int n,
                                         uint16_t *regs, int *detail)
{
    uint8_t req[6] = {(uint8_t)address, 4, (uint8_t)(start >> 8), (uint8_t)start,
                      (uint8_t)(n >> 8), (uint8_t)n};

    return exchange(p, req, sizeof(req), 4, n, regs, detail);
}

enum host_io_result host_port_write_holding(struct host_port *p, int address, int start, int n,
                                            const uint16_t *regs, int *detail)
{
    uint8_t req[7 + 2 * 123];
    int i;

    if (n < 1 || n > 123) {
        *detail = EINVAL;
        return HOST_IO_PROTOCOL;
    }
    req[0] = (uint8_t)address;
    req[1] = 16;
    req[2] = (uint8_t)(start >> 8);
    req[3] = (uint8_t)start;
    req[4] = (uint8_t)(n >> 8);
    req[5] = (uint8_t)n;
    req[6] = (uint8_t)(2 * n);
    for (i = 0; i < n; i++) {
        req[7 + 2 * i] = (uint8_t)(regs[i] >> 8);
        req[8 + 2 * i] = (uint8_t)regs[i];
    }
    return exchange(p, req, 7 + 2 * n, 16, n, NULL, detail);
}

const struct host_io_info *host_port_info(const struct host_port *p)
{
    return &p->info;
}

const char *host_io_name(enum host_io_result r)
{
    static const char *const n[] = {"ok",         "timeout",        "bad CRC",
                                    "exception",  "protocol error", "incomplete reply",
                                    "port error", "line busy"};

    return n[r];
}
