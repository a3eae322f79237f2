/* SPDX-License-Identifier: MIT */
/*
 * smamid-unit-sim: simulated smamid units on one serial line (a real device or
 * a pseudo-terminal), answering Modbus RTU for one or several slave
 * addresses. The units' firmware is libsmamid; the port and the replies are
 * libmodbus. See docs/unit-sim.md.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <modbus.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/select.h>
#include <time.h>
#include <unistd.h>

#include "host_clock.h"
#include "host_ini.h"
#include "host_modbus.h"
#include "host_opt.h"
#include "host_rtu.h"
#include "host_signal.h"
#include "scenario.h"
#include "unit.h"

static volatile sig_atomic_t stop_requested;

static void on_signal(int sig)
{
    (void)sig;
    stop_requested = 1;
}

struct bus {
    modbus_t *ctx;
    modbus_mapping_t *map;
    int fd, baud, verbose;
    int control_fd; /* --control FIFO, or -1 */
    char control_buf[256];
    size_t control_len;
    double factor, t0;
    unsigned long long bytes_in, bytes_out, replies; /* what crossed the line */
    struct scenario sc;
    struct sim_unit unit[SIM_MAX_UNITS];
    int nunits;
};

static double sim_time(const struct bus *b)
{
    return (host_mono() - b->t0) * b->factor;
}

static void sleep_s(double s)
{
    struct timespec ts;

    if (s <= 0)
        return;
    ts.tv_sec = (time_t)s;
    ts.tv_nsec = (long)((s - (double)ts.tv_sec) * 1e9);
    while (nanosleep(&ts, &ts) != 0 && errno == EINTR && !stop_requested)
        ;
}

static void logmsg(const struct bus *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static void logmsg(const struct bus *b, const char *fmt, ...)
{
    va_list ap;

    if (!b->verbose)
        return;
    va_start(ap, fmt);
    fprintf(stderr, "smamid-unit-sim: [%9.3f] ", sim_time(b));
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

/* A pseudo-terminal moves bytes at once: wait what the request and the
 * reply would take on a real line (11-bit characters) and the unit's
 * turnaround, the 3.5-character silence (at least 1.75 ms above 19200 baud)
 * a unit keeps between the end of the request and its reply, so the bus
 * behaves like one. The silence after the reply is the master's to keep. */
static void wire_wait(struct bus *b, int req_len, int rsp_len)
{
    b->bytes_out += (unsigned long long)rsp_len;
    b->replies++;
    sleep_s(host_rtu_chars_s(b->baud, req_len + rsp_len) + host_rtu_silence_s(b->baud));
}

static struct sim_unit *unit_at(struct bus *b, int addr)
{
    int i;

    for (i = 0; i < b->nunits; i++)
        if (unit_address(&b->unit[i]) == addr)
            return &b->unit[i];
    return NULL;
}

static int in_block(unsigned start, unsigned count, unsigned bstart, unsigned bcount)
{
    return start >= bstart && start + count <= bstart + bcount;
}

static void reply_exception(struct bus *b, const uint8_t *req, int len, int code)
{
    wire_wait(b, len, 5);
    modbus_reply_exception(b->ctx, req, (unsigned)code);
}

/* Bytes no unit would send, the same on every run (a 32-bit LCG). */
static void junk(uint8_t *dst, unsigned n, uint32_t *state)
{
    unsigned i;

    for (i = 0; i < n; i++) {
        *state = *state * 1664525u + 1013904223u;
        dst[i] = (uint8_t)(*state >> 24);
    }
}

/* Write a reply as the active faults of the unit have it: one byte every
 * `drip` ms, or random bytes in its place (`garbage`), with junk after it
 * (`trailing`). */
static void send_reply(struct bus *b, const struct sim_unit *u, double t, const uint8_t *rsp,
                       unsigned n)
{
    const struct fault *drip = scenario_fault(u->spec, FAULT_DRIP, t);
    const struct fault *garbage = scenario_fault(u->spec, FAULT_GARBAGE, t);
    const struct fault *trailing = scenario_fault(u->spec, FAULT_TRAILING, t);
    static uint32_t state = 12345u;
    uint8_t out[5 + 2 * 125 + 256];
    unsigned len = 0, i;

    if (garbage != NULL) {
        len = (unsigned)garbage->param;
        junk(out, len, &state);
    } else {
        memcpy(out, rsp, n);
        len = n;
    }
    if (trailing != NULL) {
        junk(out + len, (unsigned)trailing->param, &state);
        len += (unsigned)trailing->param;
    }
    if (drip != NULL) {
        for (i = 0; i < len && !stop_requested; i++) {
            if (write(b->fd, out + i, 1) != 1)
                fprintf(stderr, "smamid-unit-sim: write: %s\n", strerror(errno));
            sleep_s(drip->param / 1000);
        }
        return;
    }
    if (write(b->fd, out, len) != (ssize_t)len)
        fprintf(stderr, "smamid-unit-sim: write: %s\n", strerror(errno));
}

/* A read reply built by hand, for the faults libmodbus would never send. */
static void reply_faulty_read(struct bus *b, const struct sim_unit *u, double t,
                              const uint8_t *req, int len, const uint16_t *regs, unsigned count)
{
    uint8_t rsp[5 + 2 * 125];
    unsigned i, n = 0;

    if (scenario_fault(u->spec, FAULT_WRONG_COUNT, t) != NULL && count > 1)
        count--;
    rsp[n++] = (uint8_t)(scenario_fault(u->spec, FAULT_WRONG_ADDRESS, t) != NULL ? req[0] % 247 + 1
                                                                                 : req[0]);
    rsp[n++] = req[1];
    rsp[n++] = (uint8_t)(2 * count);
    for (i = 0; i < count; i++) {
        rsp[n++] = (uint8_t)(regs[i] >> 8);
        rsp[n++] = (uint8_t)regs[i];
    }
    n = (unsigned)host_rtu_seal(rsp, (int)n);
    if (scenario_fault(u->spec, FAULT_CRC, t) != NULL) {
        rsp[n - 2] ^= 0xFFu;
        rsp[n - 1] ^= 0xFFu;
    }
    wire_wait(b, len, (int)n);
    send_reply(b, u, t, rsp, n);
}

/* The values a write request carries (FC06: one; FC16: count). */
static unsigned write_values(const uint8_t *req, int fc, unsigned count, uint16_t v[123])
{
    unsigned k, n = fc == 6 ? 1 : count;

    for (k = 0; k < n && k < 123; k++) {
        unsigned hi = fc == 6 ? req[4] : req[7 + 2 * k], lo = fc == 6 ? req[5] : req[8 + 2 * k];

        v[k] = (uint16_t)((hi << 8) | lo);
    }
    return k;
}

/* A write to every unit, never answered */
static void handle_broadcast(struct bus *b, const uint8_t *req, double t)
{
    int fc = req[1], restart = 0, i;
    unsigned start = ((unsigned)req[2] << 8) | req[3];
    unsigned count = ((unsigned)req[4] << 8) | req[5];

    if (fc != 6 && fc != 16)
        return;
    for (i = 0; i < b->nunits; i++) {
        uint16_t v[123];
        unsigned n = write_values(req, fc, count, v);

        if (unit_write(&b->unit[i], start, v, n, t, &restart) == 0 && restart)
            unit_restart(&b->unit[i], t);
    }
}

/* A read of input (4) or holding (3) registers, inside one block (a block
 * is one consistent snapshot), faulty when a fault says so */
static void handle_read(struct bus *b, struct sim_unit *u, const uint8_t *req, int len, double t)
{
    int fc = req[1];
    unsigned start = ((unsigned)req[2] << 8) | req[3];
    unsigned count = ((unsigned)req[4] << 8) | req[5];
    const uint16_t *regs;

    if (count < 1 || count > 125) {
        reply_exception(b, req, len, MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);
        return;
    }
    if (fc == 4 ? !(in_block(start, count, SMAMID_IREG_IDENTITY, SMAMID_IREG_IDENTITY_COUNT) ||
                    in_block(start, count, SMAMID_IREG_WINDOW, unit_window_regs(u)) ||
                    in_block(start, count, SMAMID_IREG_RING, SMAMID_IREG_RING_COUNT))
                : !(in_block(start, count, SMAMID_HREG_CONFIG, SMAMID_HREG_CONFIG_COUNT + 1) ||
                    in_block(start, count, SMAMID_HREG_CAL, SMAMID_HREG_CAL_COUNT))) {
        reply_exception(b, req, len, MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS);
        return;
    }
    if (fc == 4) {
        unit_inputs(u, t, b->map->tab_input_registers);
        regs = b->map->tab_input_registers + start;
    } else {
        unit_holding(u, b->map->tab_registers);
        regs = b->map->tab_registers + start;
    }
    if (scenario_fault(u->spec, FAULT_CRC, t) != NULL ||
        scenario_fault(u->spec, FAULT_WRONG_ADDRESS, t) != NULL ||
        scenario_fault(u->spec, FAULT_WRONG_COUNT, t) != NULL ||
        scenario_fault(u->spec, FAULT_TRAILING, t) != NULL ||
        scenario_fault(u->spec, FAULT_DRIP, t) != NULL ||
        scenario_fault(u->spec, FAULT_GARBAGE, t) != NULL) {
        logmsg(b, "unit %d: faulty reply", req[0]);
        reply_faulty_read(b, u, t, req, len, regs, count);
        return;
    }
    wire_wait(b, len, 5 + 2 * (int)count);
    modbus_reply(b->ctx, req, len, b->map);
}

/* A write of one (6) or several (16) holding registers, echoed */
static void handle_write(struct bus *b, struct sim_unit *u, const uint8_t *req, int len, double t)
{
    int fc = req[1], restart = 0, rc;
    unsigned start = ((unsigned)req[2] << 8) | req[3];
    unsigned count = ((unsigned)req[4] << 8) | req[5];
    uint16_t v[123];
    unsigned n;

    if (fc == 16 && (count < 1 || count > 123 || req[6] != 2 * count)) {
        reply_exception(b, req, len, MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);
        return;
    }
    n = write_values(req, fc, count, v);
    rc = unit_write(u, start, v, n, t, &restart);
    if (rc != 0) {
        logmsg(b, "unit %d: write of %u at %u refused (exception %d)", req[0], n, start, rc);
        reply_exception(b, req, len, rc);
        return;
    }
    unit_holding(u, b->map->tab_registers);
    wire_wait(b, len, 8);
    /* libmodbus writes the same values into the map and sends the echo */
    modbus_reply(b->ctx, req, len, b->map);
    if (restart) {
        logmsg(b, "unit %d: restarting", req[0]);
        unit_restart(u, t);
    }
}

static void handle(struct bus *b, const uint8_t *req, int len)
{
    int addr = req[0], fc = req[1];
    double t = sim_time(b);
    const struct fault *late, *ex;
    struct sim_unit *u;

    if (addr == MODBUS_BROADCAST_ADDRESS) {
        handle_broadcast(b, req, t);
        return;
    }
    u = unit_at(b, addr);
    if (u == NULL)
        return;
    unit_advance(u, t);
    if (scenario_fault(u->spec, FAULT_DEAD, t) != NULL) {
        logmsg(b, "unit %d: dead, no reply", addr);
        return;
    }
    modbus_set_slave(b->ctx, addr);
    if ((ex = scenario_fault(u->spec, FAULT_EXCEPTION, t)) != NULL) {
        logmsg(b, "unit %d: exception %d", addr, (int)ex->param);
        reply_exception(b, req, len, (int)ex->param);
        return;
    }
    late = scenario_fault(u->spec, FAULT_LATE, t);
    if (late != NULL) {
        logmsg(b, "unit %d: replying %d ms late", addr, (int)late->param);
        sleep_s(late->param / 1000);
    }
    if (fc == 3 || fc == 4)
        handle_read(b, u, req, len, t);
    else if (fc == 6 || fc == 16)
        handle_write(b, u, req, len, t);
    else
        reply_exception(b, req, len, MODBUS_EXCEPTION_ILLEGAL_FUNCTION);
}

/* The control FIFO: a test (or a person) turns a unit by hand, as an
 * operator turns a real one during a six-position test. One command a line:
 *   turn ADDRESS PITCH_GON ROLL_GON */
static void control_line(struct bus *b, const char *line)
{
    struct sim_unit *u;
    double p, r;
    int addr;

    if (sscanf(line, "turn %d %lf %lf", &addr, &p, &r) != 3 || (u = unit_at(b, addr)) == NULL) {
        fprintf(stderr, "smamid-unit-sim: control: ignored \"%s\" (expected: turn ADDRESS "
                        "PITCH_GON ROLL_GON, a simulated address)\n", line);
        return;
    }
    u->manual = 1;
    u->manual_pitch_gon = p;
    u->manual_roll_gon = r;
    fprintf(stderr, "smamid-unit-sim: control: unit %d turned to pitch %g gon, roll %g gon\n",
            addr, p, r);
}

static void control_read(struct bus *b)
{
    ssize_t r = read(b->control_fd, b->control_buf + b->control_len,
                     sizeof(b->control_buf) - 1 - b->control_len);
    char *nl;

    if (r <= 0)
        return;
    b->control_len += (size_t)r;
    b->control_buf[b->control_len] = '\0';
    while ((nl = strchr(b->control_buf, '\n')) != NULL) {
        *nl = '\0';
        control_line(b, b->control_buf);
        b->control_len -= (size_t)(nl + 1 - b->control_buf);
        memmove(b->control_buf, nl + 1, b->control_len + 1);
    }
    if (b->control_len == sizeof(b->control_buf) - 1)
        b->control_len = 0; /* a line too long: dropped */
}

/* Read and frame requests ourselves (host_rtu.h) rather than with
 * modbus_receive(): libmodbus's RTU slave drops a request for another
 * address and can then take the next frame for the wrong one, and we answer
 * for several addresses. */
static void serve(struct bus *b)
{
    uint8_t buf[512];
    int len = 0, i;
    double last_byte = 0, gap = host_rtu_silence_s(b->baud);

    while (!stop_requested) {
        fd_set rd;
        struct timeval tv = {0, 5000};
        double t = sim_time(b);
        int n;

        for (i = 0; i < b->nunits; i++)
            unit_advance(&b->unit[i], t);
        FD_ZERO(&rd);
        FD_SET(b->fd, &rd);
        if (b->control_fd >= 0)
            FD_SET(b->control_fd, &rd);
        n = select((b->control_fd > b->fd ? b->control_fd : b->fd) + 1, &rd, NULL, NULL, &tv);
        if (n < 0 && errno != EINTR) {
            fprintf(stderr, "smamid-unit-sim: select: %s\n", strerror(errno));
            return;
        }
        if (n > 0 && b->control_fd >= 0 && FD_ISSET(b->control_fd, &rd))
            control_read(b);
        if (n > 0 && FD_ISSET(b->fd, &rd)) {
            ssize_t r = read(b->fd, buf + len, sizeof(buf) - (size_t)len);

            if (r > 0) {
                len += (int)r;
                b->bytes_in += (unsigned long long)r;
                last_byte = host_mono();
            } else if (r < 0 && errno != EAGAIN && errno != EINTR) {
                /* the other end of a pseudo-terminal went away: wait for it */
                sleep_s(0.05);
            }
        }
        while (len > 0) {
            int need = host_rtu_request_length(buf, len);

            if (need == 0 || (need > 0 && len < need)) {
                if (host_mono() - last_byte > gap + 0.05) {
                    logmsg(b, "dropped %d bytes of an incomplete frame", len);
                    len = 0;
                }
                break;
            }
            if (need < 0) {
                /* unknown function: the frame is whatever came before the gap */
                if (host_mono() - last_byte <= gap + 0.01)
                    break;
                if (len >= 4 && host_rtu_crc_ok(buf, len) && unit_at(b, buf[0]) != NULL)
                    reply_exception(b, buf, len, MODBUS_EXCEPTION_ILLEGAL_FUNCTION);
                len = 0;
                break;
            }
            if (host_rtu_crc_ok(buf, need)) {
                handle(b, buf, need);
                memmove(buf, buf + need, (size_t)(len - need));
                len -= need;
            } else {
                /* a garbled frame is ignored, as on a real line */
                logmsg(b, "dropped a frame with a bad CRC");
                len = 0;
            }
        }
        if (len == (int)sizeof(buf))
            len = 0;
    }
}

static const struct host_opt opts[] = {
    {'d', "device", "PATH", "serial device or pseudo-terminal (required to run)"},
    {'b', "baud", "N", "baud rate (default 19200)"},
    {'p', "parity", "E|O|N", "parity (default E; N uses 2 stop bits)"},
    {'t', "time-factor", "F", "run the scenario F times faster (default 1)"},
    {'C', "control", "FIFO",
     "read \"turn ADDRESS PITCH_GON ROLL_GON\" lines from FIFO\n"
     "(the unit then stays there, whatever its schedule)"},
    {'c', "check", NULL, "check the scenario file and exit"},
    {'v', "verbose", NULL, "log every fault and refused request"},
    HOST_OPT_HELP,
    HOST_OPT_END};

/* The command line: -1 to go on, else the exit status. */
static int parse_args(int argc, char **argv, struct bus *b, const char **device,
                      const char **control, char *parity, int *check)
{
    static struct host_getopt g;
    int c;

    while ((c = host_getopt(&g, opts, argc, argv)) != -1) {
        switch (c) {
        case 'C':
            *control = optarg;
            break;
        case 'd':
            *device = optarg;
            break;
        case 'b':
            if (host_parse_baud(optarg, &b->baud) != 0) {
                fprintf(stderr, "smamid-unit-sim: --baud %s: " HOST_BAUDS_ALLOWED "\n", optarg);
                return 2;
            }
            break;
        case 'p':
            if (host_parse_parity(optarg, parity) != 0) {
                fprintf(stderr, "smamid-unit-sim: --parity %s: " HOST_PARITY_ALLOWED "\n", optarg);
                return 2;
            }
            break;
        case 't':
            if (host_parse_double(optarg, 0.01, 10000, &b->factor) != 0) {
                fprintf(stderr, "smamid-unit-sim: --time-factor %s: expected 0.01..10000\n",
                        optarg);
                return 2;
            }
            break;
        case 'c':
            *check = 1;
            break;
        case 'v':
            b->verbose = 1;
            break;
        case 'h':
            host_usage(stdout,
                       "usage: smamid-unit-sim [options] SCENARIO\n"
                       "Simulated smamid units answering Modbus RTU on one serial line.\n\n",
                       opts,
                       "The scenario format is in docs/unit-sim.md. Exit status: 0 stopped by a\n"
                       "signal or --check passed, 1 run-time error, 2 bad usage or scenario.\n");
            return 0;
        default:
            fprintf(stderr, "smamid-unit-sim: see smamid-unit-sim --help\n");
            return 2;
        }
    }
    if (optind != argc - 1) {
        fprintf(stderr, "smamid-unit-sim: one SCENARIO file, not %d (see smamid-unit-sim --help)\n",
                argc - optind);
        return 2;
    }
    return -1;
}

/* The line (libmodbus's RTU context on the device), the register map and
 * the control FIFO: 0, or 1 said. */
static int bus_open(struct bus *b, const char *device, const char *control, char parity)
{
    b->control_fd = -1;
    /* read and write: the FIFO never reports end of file when a writer leaves */
    if (control != NULL && (b->control_fd = open(control, O_RDWR | O_NONBLOCK)) < 0) {
        fprintf(stderr, "smamid-unit-sim: --control %s: %s\n", control, strerror(errno));
        return 1;
    }
    b->ctx = modbus_new_rtu(device, b->baud, parity, 8, parity == 'N' ? 2 : 1);
    if (b->ctx == NULL || modbus_connect(b->ctx) != 0) {
        fprintf(stderr, "smamid-unit-sim: %s: %s\n", device, modbus_strerror(errno));
        return 1;
    }
    b->fd = modbus_get_socket(b->ctx);
    b->map = modbus_mapping_new(0, 0, SIM_HREG_SIZE, SIM_IREG_SIZE);
    if (b->map == NULL) {
        fprintf(stderr, "smamid-unit-sim: %s\n", modbus_strerror(errno));
        return 1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    static struct bus b;
    static const int sigs[] = {SIGINT, SIGTERM, 0};
    const char *device = NULL, *control = NULL;
    char parity = 'E', err[512];
    int check = 0, i, rc;

    b.baud = 19200;
    b.factor = 1;
    host_precise_timers(); /* the wire's time, not the wire's time and 50 µs */
    if ((rc = parse_args(argc, argv, &b, &device, &control, &parity, &check)) >= 0)
        return rc;
    if (scenario_load(argv[optind], &b.sc, err, sizeof(err)) != 0) {
        fprintf(stderr, "smamid-unit-sim: %s\n", err);
        return 2;
    }
    if (check) {
        printf("%s: %d unit(s), valid\n", argv[optind], b.sc.nunits);
        return 0;
    }
    if (device == NULL) {
        fprintf(stderr, "smamid-unit-sim: --device is required\n");
        return 2;
    }
    if (bus_open(&b, device, control, parity) != 0)
        return 1;
    host_catch_signals(on_signal, sigs);
    b.t0 = host_mono();
    b.nunits = b.sc.nunits;
    for (i = 0; i < b.nunits; i++)
        unit_init(&b.unit[i], &b.sc.unit[i], 0);
    fprintf(stderr, "smamid-unit-sim: %d unit(s) on %s at %d baud, parity %c, time x%g\n",
            b.nunits, device, b.baud, parity, b.factor);
    serve(&b);
    fprintf(stderr, "smamid-unit-sim: wire: %llu bytes received, %llu bytes sent, %llu replies\n",
            b.bytes_in, b.bytes_out, b.replies);
    modbus_mapping_free(b.map);
    modbus_close(b.ctx);
    modbus_free(b.ctx);
    return 0;
}
