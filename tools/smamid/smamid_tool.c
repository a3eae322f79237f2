/* SPDX-License-Identifier: MIT */
/*
 * smamid: the field tool. One command with subcommands, for a technician on
 * site with a laptop and a USB-RS485 adapter, or over SSH on the gateway box:
 * find the units, see what they read, record them, calibrate them, analyze a
 * recording. Built on libsmamid and on the gateway's bus code. docs/smamid.1.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <getopt.h>
#include <grp.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "host_ini.h"
#include "tool.h"

volatile sig_atomic_t tool_stop;

static void on_signal(int sig)
{
    (void)sig;
    tool_stop = 1;
}

void tool_signals(void)
{
    static const int sigs[] = {SIGINT, SIGTERM, 0};

    host_catch_signals(on_signal, sigs);
}

void tool_sleep(double s)
{
    struct timespec ts;

    if (s <= 0)
        return;
    ts.tv_sec = (time_t)s;
    ts.tv_nsec = (long)((s - (double)ts.tv_sec) * 1e9);
    nanosleep(&ts, NULL);
}

void tool_bus_defaults(struct tool_bus *b)
{
    memset(b, 0, sizeof(*b));
    host_bus_defaults(&b->cfg, "field");
}

/* One option of the line's; 1 taken, 0 not the line's, -1 a bad value (said). */
static int bus_option(struct tool_bus *b, int opt, const char *arg)
{
    long v;

    switch (opt) {
    case 'p':
        if (strlen(arg) == 0 || strlen(arg) >= sizeof(b->cfg.device)) {
            fprintf(stderr, "smamid: --port %s: a device path\n", arg);
            return -1;
        }
        snprintf(b->cfg.device, sizeof(b->cfg.device), "%s", arg);
        return 1;
    case 'b':
        if (host_parse_baud(arg, &b->cfg.baud) != 0) {
            fprintf(stderr, "smamid: --baud %s: " HOST_BAUDS_ALLOWED "\n", arg);
            return -1;
        }
        return 1;
    case 'P':
        if (host_parse_parity(arg, &b->cfg.parity) != 0) {
            fprintf(stderr, "smamid: --parity %s: " HOST_PARITY_ALLOWED "\n", arg);
            return -1;
        }
        b->cfg.stop_bits = b->cfg.parity == 'N' ? 2 : 1;
        return 1;
    case 'T':
        if (host_parse_long(arg, 5, 10000, &v) != 0) {
            fprintf(stderr, "smamid: --timeout-ms %s: 5..10000\n", arg);
            return -1;
        }
        b->cfg.response_timeout_ms = (int)v;
        b->timeout_set = 1;
        return 1;
    case 'u':
        if (host_parse_long(arg, 1, 247, &v) != 0) {
            fprintf(stderr, "smamid: --unit %s: an address 1..247\n", arg);
            return -1;
        }
        b->unit = (int)v;
        return 1;
    default:
        return 0;
    }
}

int tool_getopt(struct host_getopt *g, const struct host_opt *opts, struct tool_bus *b, int argc,
                char **argv)
{
    for (;;) {
        int c = host_getopt(g, opts, argc, argv), rc;

        if (c == -1 || c == '?')
            return c;
        rc = bus_option(b, c, optarg);
        if (rc < 0)
            return '?';
        if (rc == 0)
            return c;
    }
}

struct host_port *tool_open(const struct tool_bus *b, int *ret_exit)
{
    struct host_port *port;
    struct stat st;
    char err[512];

    *ret_exit = TOOL_PORT;
    if (b->cfg.device[0] == '\0') {
        fprintf(stderr, "smamid: --port is required (e.g. --port /dev/ttyUSB0)\n");
        *ret_exit = TOOL_USAGE;
        return NULL;
    }
    if (stat(b->cfg.device, &st) != 0) {
        fprintf(stderr, "smamid: no such port %s: is the adapter plugged in? "
                        "(ls /dev/ttyUSB* /dev/ttyACM* /dev/serial/by-id/)\n",
                b->cfg.device);
        return NULL;
    }
    if (access(b->cfg.device, R_OK | W_OK) != 0 && errno == EACCES) {
        struct group *g = getgrgid(st.st_gid);

        fprintf(stderr,
                "smamid: permission denied on %s: join the group %s (sudo usermod -aG %s "
                "$USER, then log in again)\n",
                b->cfg.device, g ? g->gr_name : "that owns it", g ? g->gr_name : "GROUP");
        return NULL;
    }
    port = host_port_open(&b->cfg, err, sizeof(err));
    if (port == NULL)
        fprintf(stderr, "smamid: %s\n", err);
    return port;
}

int tool_identity(struct host_port *port, const struct tool_bus *b, int address,
                  struct smamid_reg_identity *id, int quiet)
{
    uint16_t regs[SMAMID_IREG_IDENTITY_COUNT];
    enum host_io_result r;
    int detail, rc, tries = 0;

    /* a garbled or late reply (a stale one on the line) is asked again, twice */
    do
        r = host_port_read_input(port, address, SMAMID_IREG_IDENTITY, SMAMID_IREG_IDENTITY_COUNT,
                                 regs, &detail);
    while ((r == HOST_IO_TIMEOUT || r == HOST_IO_CRC || r == HOST_IO_PROTOCOL ||
            r == HOST_IO_INCOMPLETE) &&
           ++tries < 3);
    if (r == HOST_IO_PORT) {
        fprintf(stderr, "smamid: %s: port error: %s\n", b->cfg.device, strerror(detail));
        return TOOL_FAILED;
    }
    if (r != HOST_IO_OK) {
        if (!quiet)
            fprintf(stderr,
                    "smamid: no unit answers at address %d on %s (%d baud, parity %c): %s; "
                    "check the wiring (A/B), the address and the baud rate (smamid scan)\n",
                    address, b->cfg.device, b->cfg.baud, b->cfg.parity, host_io_name(r));
        return TOOL_NO_UNIT;
    }
    rc = smamid_reg_identity_decode(regs, SMAMID_IREG_IDENTITY_COUNT, id);
    if (rc == SMAMID_EMAGIC) {
        if (!quiet)
            fprintf(stderr, "smamid: address %d answers but is not a smamid unit "
                            "(register 0 = 0x%04X, not 0x%04X)\n",
                    address, regs[0], SMAMID_REG_MAGIC);
        return TOOL_NO_UNIT;
    }
    if (rc == SMAMID_EMAPVERSION) {
        if (!quiet)
            fprintf(stderr, "smamid: the unit at address %d speaks register map version %u; "
                            "this tool speaks versions %u to %u: update one of them\n",
                    address, regs[1], SMAMID_REG_MAP_VERSION_MIN, SMAMID_REG_MAP_VERSION);
        return TOOL_NO_UNIT;
    }
    return rc == SMAMID_OK ? TOOL_OK : TOOL_FAILED;
}

static int progress_shown;

void tool_progress(const char *what, double done, double total, const char *extra)
{
    char bar[41];
    int i, full;

    if (!isatty(STDERR_FILENO))
        return;
    full = total > 0 ? (int)(40 * (done > total ? total : done) / total) : 0;
    for (i = 0; i < 40; i++)
        bar[i] = i < full ? '#' : '.';
    bar[40] = '\0';
    fprintf(stderr, "\r%s [%s] %5.1f / %.0f s %s\033[K", what, bar, done, total,
            extra ? extra : "");
    progress_shown = 1;
}

void tool_progress_end(void)
{
    if (progress_shown)
        fprintf(stderr, "\n");
    progress_shown = 0;
}

/* --- recordings -------------------------------------------------------------- */

void tool_rec_init(struct tool_rec *r, const struct smamid_reg_identity *id, int address)
{
    int i;

    memset(r, 0, sizeof(*r));
    r->start_unix = (long long)time(NULL); /* the first sample is read next */
    r->address = address;
    r->serial = id->serial;
    r->sample_rate_hz = id->sample_rate_hz;
    for (i = 0; i < 3; i++)
        r->sens[i] = id->sens_lsb_per_g[i];
}

int tool_rec_push(struct tool_rec *r, uint32_t seq, const int16_t counts[3], int32_t temp_mdegc)
{
    if (r->n == r->cap) {
        size_t cap = r->cap ? r->cap * 2 : 4096;
        uint32_t *s = realloc(r->seq, cap * sizeof(*s));
        int16_t(*c)[3] = s ? realloc(r->counts, cap * sizeof(*c)) : NULL;
        int32_t *t = c ? realloc(r->temp_mdegc, cap * sizeof(*t)) : NULL;

        if (s)
            r->seq = s;
        if (c)
            r->counts = c;
        if (t == NULL)
            return -1;
        r->temp_mdegc = t;
        r->cap = cap;
    }
    r->seq[r->n] = seq;
    memcpy(r->counts[r->n], counts, sizeof(r->counts[0]));
    r->temp_mdegc[r->n] = temp_mdegc;
    r->n++;
    return 0;
}

void tool_rec_free(struct tool_rec *r)
{
    free(r->seq);
    free(r->counts);
    free(r->temp_mdegc);
    memset(r, 0, sizeof(*r));
}

int tool_rec_write(const struct tool_rec *r, const char *path, char *err, size_t errlen)
{
    FILE *f = fopen(path, "w");
    size_t i;

    if (f == NULL) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        return -1;
    }
    fprintf(f, "# smamid recording (docs/recording-csv.md)\n# format = 1\n# address = %d\n"
               "# serial = %lu\n# sample_rate_hz = %u\n# sens_lsb_per_g = %u %u %u\n",
            r->address, (unsigned long)r->serial, r->sample_rate_hz, r->sens[0], r->sens[1],
            r->sens[2]);
    if (r->cut != NULL)
        fprintf(f, "# cut = %s\n", r->cut);
    if (r->start_unix > 0) {
        time_t t = (time_t)r->start_unix;
        struct tm tm;
        char at[32];

        if (gmtime_r(&t, &tm) != NULL && strftime(at, sizeof(at), "%Y-%m-%dT%H:%M:%SZ", &tm) > 0)
            fprintf(f, "# start_utc = %s\n", at); /* the figure's dates (smamid analyze) */
    }
    fprintf(f, "seq,t_s,x,y,z,temp_c\n");
    for (i = 0; i < r->n; i++)
        fprintf(f, "%lu,%.4f,%d,%d,%d,%.3f\n", (unsigned long)r->seq[i],
                (double)(r->seq[i] - r->seq[0]) / r->sample_rate_hz, r->counts[i][0],
                r->counts[i][1], r->counts[i][2], r->temp_mdegc[i] / 1000.0);
    if (fclose(f) != 0) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        return -1;
    }
    return 0;
}

void tool_ring_init(struct tool_ring *ring, const struct smamid_reg_identity *id)
{
    memset(ring, 0, sizeof(*ring));
    ring->ring_samples = id->ring_samples;
    /* fast until the ring's real pace is measured (a simulated unit may run
     * faster than its nominal rate) */
    ring->poll_s = 0.05 * id->ring_samples / id->sample_rate_hz;
}

int tool_ring_poll(struct host_port *port, int address, struct tool_ring *ring,
                   struct tool_rec *rec)
{
    uint16_t regs[SMAMID_IREG_RING_COUNT];
    int16_t samples[SMAMID_RING_SAMPLES][3];
    struct smamid_reg_ring_header h;
    enum host_io_result r;
    uint32_t skip = 0, i;
    int detail;

    r = host_port_read_input(port, address, SMAMID_IREG_RING, SMAMID_IREG_RING_COUNT, regs,
                             &detail);
    if (r == HOST_IO_TIMEOUT || r == HOST_IO_CRC || r == HOST_IO_PROTOCOL ||
        r == HOST_IO_EXCEPTION || r == HOST_IO_INCOMPLETE)
        /* the ring is idempotent: the next read gets them, unless the unit is gone */
        return ++ring->fails < TOOL_RING_MAX_FAILS ? TOOL_OK : TOOL_FAILED;
    if (r != HOST_IO_OK || smamid_reg_ring_decode(regs, SMAMID_IREG_RING_COUNT, &h, samples) != 0)
        return TOOL_FAILED;
    ring->fails = 0;
    if (h.count == 0)
        return TOOL_OK;
    if (ring->have) {
        uint32_t end = h.first_seq + h.count;

        if (end == ring->next)
            return TOOL_OK;
        if (end > ring->next) {
            if (h.first_seq <= ring->next)
                skip = ring->next - h.first_seq;
            else {
                ring->lost += h.first_seq - ring->next;
                /* the ring turns faster than we read it (a faster unit, a slow line) */
                if (ring->poll_s > 0.005)
                    ring->poll_s /= 2;
            }
        }
    }
    for (i = skip; i < h.count; i++)
        if (tool_rec_push(rec, h.first_seq + i, samples[i], h.temp_mdegc) != 0)
            return TOOL_FAILED;
    ring->next = h.first_seq + h.count;
    if (!ring->have) {
        ring->t0 = host_mono();
        ring->seq0 = ring->next;
    } else if (!ring->paced && host_mono() - ring->t0 >= 0.5 && ring->next > ring->seq0) {
        /* read the ring four times while it turns over once */
        double rate = (ring->next - ring->seq0) / (host_mono() - ring->t0);

        ring->poll_s = 0.25 * ring->ring_samples / rate;
        ring->paced = 1;
    }
    ring->have = 1;
    return TOOL_OK;
}

/* --- main ------------------------------------------------------------------------ */

static void usage(FILE *f)
{
    fprintf(f,
            "usage: smamid COMMAND [options]   (smamid COMMAND --help for each)\n"
            "The field tool for smamid inclinometer units on RS485 (Modbus RTU).\n\n"
            "  scan        find the units on the bus\n"
            "  read        a live view of one unit: counts, g, temperature, tilts, stability\n"
            "  record      raw samples of one unit to a CSV file\n"
            "  calibrate   six-position (guided, or --from-csv), multi-position, thermal\n"
            "  analyze     the paper's variometric analysis of a recording, with --plot\n"
            "  --version   the version\n\n"
            "Exit status: 0 done; 1 failed during the run; 2 bad usage or input file;\n"
            "3 the port cannot be opened; 4 no smamid unit there (or another map version);\n"
            "5 the data give no result. See smamid(1).\n");
}

int main(int argc, char **argv)
{
    static const struct {
        const char *name;
        int (*run)(int, char **);
    } cmds[] = {{"scan", tool_scan},
                {"read", tool_read},
                {"record", tool_record},
                {"calibrate", tool_calibrate},
                {"analyze", tool_analyze}};
    size_t i;

    if (argc < 2 || strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0 ||
        strcmp(argv[1], "help") == 0) {
        usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? TOOL_USAGE : TOOL_OK;
    }
    if (strcmp(argv[1], "--version") == 0) {
        printf("smamid %s\n", SMAMID_VERSION_STRING);
        return TOOL_OK;
    }
    for (i = 0; i < sizeof(cmds) / sizeof(cmds[0]); i++)
        if (strcmp(argv[1], cmds[i].name) == 0) {
            tool_signals();
            return cmds[i].run(argc - 1, argv + 1);
        }
    fprintf(stderr, "smamid: unknown command \"%s\"\n", argv[1]);
    usage(stderr);
    return TOOL_USAGE;
}
