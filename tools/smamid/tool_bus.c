/* SPDX-License-Identifier: MIT */
/* smamid scan, read and record: the subcommands that only look at a unit. */
#define _POSIX_C_SOURCE 200809L
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "host_ini.h"
#include "tool.h"

/* --- scan ----------------------------------------------------------------------- */

static void print_identity(int address, const struct smamid_reg_identity *id)
{
    printf("%7d  %10lu  %4u.%-4u %3u  %5u Hz  ±%u g  %6u  %s%s%s\n", address,
           (unsigned long)id->serial, id->firmware_version >> 8, id->firmware_version & 0xFFu,
           id->map_version, id->sample_rate_hz, id->full_scale_g, id->window_samples,
           (id->status & SMAMID_STATUS_SAMPLING) ? "sampling" : "idle",
           (id->status & SMAMID_STATUS_CAL_VALID) ? ", calibrated" : "",
           (id->status & SMAMID_STATUS_SATURATED) ? ", SATURATED" : "");
}

/* Probe one address: 1 a smamid unit (printed), 0 nothing, -1 garbled (a late
 * reply, perhaps the previous address's), -2 the port failed. */
static int probe(struct host_port *port, struct tool_bus *b, int a)
{
    uint16_t regs[2];
    struct smamid_reg_identity id;
    int detail, rc;
    enum host_io_result r = host_port_read_input(port, a, SMAMID_IREG_IDENTITY, 2, regs, &detail);

    if (r == HOST_IO_PORT)
        return -2;
    if (r == HOST_IO_TIMEOUT)
        return 0;
    if (r != HOST_IO_OK)
        return -1;
    tool_progress_end();
    /* the 16-register identity takes longer on the wire than the probe: the
     * port's deadline allows for each reply's own length (host_modbus.c) */
    rc = tool_identity(port, b, a, &id, 1);
    if (rc == TOOL_OK) {
        print_identity(a, &id);
        return 1;
    }
    if (regs[0] == SMAMID_REG_MAGIC)
        printf("%7d  a smamid unit with register map version %u (this tool: %u)\n", a, regs[1],
               SMAMID_REG_MAP_VERSION);
    else
        printf("%7d  not a smamid unit (register 0 = 0x%04X)\n", a, regs[0]);
    return 0;
}

/* One pass over the addresses at one baud rate; returns units found or -1. */
static int scan_once(struct tool_bus *b, int first, int last, int timeout_ms, int *ret_exit)
{
    struct host_port *port;
    double t0 = host_mono();
    int a, found = 0, rc = 0, nsus = 0;
    int suspect[2 * 247];

    b->cfg.response_timeout_ms = timeout_ms;
    port = tool_open(b, ret_exit);
    if (port == NULL)
        return -1;
    printf("scanning %s at %d baud, parity %c, addresses %d-%d (%d ms each)\n", b->cfg.device,
           b->cfg.baud, b->cfg.parity, first, last, timeout_ms);
    printf("address      serial  firmware map  rate     range  window  status\n");
    for (a = first; a <= last && !tool_stop; a++) {
        tool_progress("scan", a - first + 1, last - first + 1, NULL);
        rc = probe(port, b, a);
        if (rc == -2)
            break;
        found += rc > 0;
        /* a garbled reply is most often the previous unit answering late: ask
         * both again, patiently, at the end */
        if (rc == -1) {
            if (a > first && (nsus == 0 || suspect[nsus - 1] != a - 1))
                suspect[nsus++] = a - 1;
            suspect[nsus++] = a;
        }
    }
    tool_progress_end();
    if (rc != -2 && nsus > 0) {
        int i;

        host_port_close(port);
        b->cfg.response_timeout_ms = 10 * timeout_ms;
        port = tool_open(b, ret_exit);
        for (i = 0; port != NULL && i < nsus; i++) {
            rc = probe(port, b, suspect[i]);
            if (rc == -2)
                break;
            if (rc == -1)
                printf("%7d  something answers, garbled\n", suspect[i]);
            found += rc > 0;
        }
    }
    if (port == NULL || rc == -2) {
        fprintf(stderr, "smamid: %s: port error during the scan\n", b->cfg.device);
        host_port_close(port);
        *ret_exit = TOOL_FAILED;
        return -1;
    }
    host_port_close(port);
    printf("%d unit(s) at %d baud, %.1f s\n", found, b->cfg.baud, host_mono() - t0);
    return found;
}

int tool_scan(int argc, char **argv)
{
    static const struct option opts[] = {TOOL_BUS_LONGOPTS,
                                         {"all-bauds", no_argument, NULL, 'a'},
                                         {"first", required_argument, NULL, 'f'},
                                         {"last", required_argument, NULL, 'l'},
                                         {"help", no_argument, NULL, 'h'},
                                         {NULL, 0, NULL, 0}};
    static const int bauds[] = {9600, 19200, 38400, 57600, 115200};
    struct tool_bus b;
    long first = 1, last = 247;
    int c, all = 0, timeout_ms = 0, ex = TOOL_OK, total = 0;
    size_t i;

    tool_bus_defaults(&b);
    while ((c = getopt_long(argc, argv, TOOL_BUS_SHORTOPTS "afl:h", opts, NULL)) != -1) {
        int rc = tool_bus_option(&b, c, optarg);

        if (rc < 0)
            return TOOL_USAGE;
        if (rc > 0) {
            if (c == 'T')
                timeout_ms = b.cfg.response_timeout_ms;
            continue;
        }
        if (c == 'a') {
            all = 1;
        } else if ((c == 'f' || c == 'l') &&
                   host_parse_long(optarg, 1, 247, c == 'f' ? &first : &last) == 0) {
            continue;
        } else if (c == 'h') {
            printf("usage: smamid scan --port DEV [--baud N] [--all-bauds] [options]\n"
                   "Finds the smamid units on the bus: address, serial, firmware, map version,\n"
                   "sample rate, status. A silent address costs one short timeout.\n\n" TOOL_LINE_HELP
                   "  -T, --timeout-ms N   reply timeout (default: the reply's wire time + 20 ms;\n"
                   "                       a USB adapter with a 16 ms latency timer wants 50)\n"
                   "  -a, --all-bauds      try 9600, 19200, 38400, 57600 and 115200\n"
                   "      --first N, --last N   the addresses to try (default 1-247)\n");
            return TOOL_OK;
        } else {
            fprintf(stderr, "smamid scan: see smamid scan --help\n");
            return TOOL_USAGE;
        }
    }
    if (optind != argc || first > last) {
        fprintf(stderr, "smamid scan: see smamid scan --help\n");
        return TOOL_USAGE;
    }
    for (i = 0; i < (all ? sizeof(bauds) / sizeof(bauds[0]) : 1); i++) {
        int n, t;

        if (all)
            b.cfg.baud = bauds[i];
        /* a unit answers within its reply's wire time (9 bytes of 11 bits) and a
         * few ms of its own: waiting longer only makes the scan slow */
        t = timeout_ms > 0 ? timeout_ms : (int)ceil(9 * 11 * 1000.0 / b.cfg.baud) + 20;
        n = scan_once(&b, (int)first, (int)last, t, &ex);
        if (n < 0)
            return ex;
        total += n;
    }
    return total > 0 ? TOOL_OK : TOOL_NO_UNIT;
}

/* --- read ------------------------------------------------------------------------- */

static const char *const method_label[SMAMID_TILT_METHOD_COUNT] = {
    "x uni-axial (eq.6)", "y uni-axial", "z uni-axial (eq.8)", "x bi-axial (eq.9)",
    "y bi-axial (roll)", "x tri-axial (pitch)", "y tri-axial", "inclination"};

static void show_window(const struct smamid_reg_window *w, const struct smamid_reg_identity *id,
                        const struct smamid_cal *cal, int has_cal, int tty)
{
    static const struct smamid_mount mount = {SMAMID_AXIS_Z, 1};
    struct smamid_cal_prep prep;
    struct smamid_acc3 acc;
    int32_t cal_ug[3];
    uint32_t step[3];
    double max_std = 0;
    int i, m;

    smamid_cal_prepare(cal, w->temp_mdegc, &prep);
    smamid_cal_apply(&prep, w->mean_ug, cal_ug);
    host_steps_of(id->sens_lsb_per_g, step);
    host_window_sigma(w, step, acc.sigma_ug_q8);
    for (i = 0; i < 3; i++) {
        double std = w->std_ug_q8[i] / 256.0;

        acc.ug[i] = cal_ug[i];
        if (std > max_std)
            max_std = std;
    }
    if (tty) {
        printf("\033[H\033[2J");
        printf("window %lu  (%lu samples, %.1f °C)%s\n\n", (unsigned long)w->seq,
               (unsigned long)w->count, w->temp_mdegc / 1000.0,
               has_cal ? "  calibrated" : "  uncalibrated (--cal FILE)");
        printf("          counts        g          std mg\n");
        for (i = 0; i < 3; i++)
            printf("  %c  %10.2f  %+10.6f  %8.3f\n", 'x' + i,
                   w->mean_ug[i] * id->sens_lsb_per_g[i] / 1e6, cal_ug[i] / 1e6,
                   w->std_ug_q8[i] / 256.0 / 1000);
        printf("\n  |a| %.6f g\n\n", sqrt((double)cal_ug[0] * cal_ug[0] +
                                        (double)cal_ug[1] * cal_ug[1] +
                                        (double)cal_ug[2] * cal_ug[2]) / 1e6);
        for (m = 0; m < SMAMID_TILT_METHOD_COUNT; m++) {
            int32_t a;
            uint32_t s;

            if (smamid_tilt(&mount, (enum smamid_tilt_method)m, &acc, &a, &s) == SMAMID_OK)
                printf("  %-22s %+11.4f gon  ± %.4f\n", method_label[m], a / 1e6,
                       s == UINT32_MAX ? INFINITY : s / 1e6);
            else
                printf("  %-22s   (out of its domain)\n", method_label[m]);
        }
        printf("\n  %s (largest std %.2f mg)\n", max_std < 2000 ? "STILL" : "MOVING",
               max_std / 1000);
        printf("\nCtrl-C to stop\n");
    } else {
        int32_t pitch, roll;
        uint32_t sp, sr;

        smamid_tilt(&mount, SMAMID_TILT_PITCH, &acc, &pitch, &sp);
        smamid_tilt(&mount, SMAMID_TILT_ROLL, &acc, &roll, &sr);
        printf("window=%lu x_g=%.6f y_g=%.6f z_g=%.6f temp_c=%.2f pitch_gon=%.5f "
               "pitch_sigma_gon=%.5f roll_gon=%.5f roll_sigma_gon=%.5f still=%d\n",
               (unsigned long)w->seq, cal_ug[0] / 1e6, cal_ug[1] / 1e6, cal_ug[2] / 1e6,
               w->temp_mdegc / 1000.0, pitch / 1e6, sp / 1e6, roll / 1e6, sr / 1e6,
               max_std < 2000);
    }
    fflush(stdout);
}

int tool_read(int argc, char **argv)
{
    static const struct option opts[] = {TOOL_BUS_LONGOPTS,
                                         {"cal", required_argument, NULL, 'c'},
                                         {"count", required_argument, NULL, 'n'},
                                         {"help", no_argument, NULL, 'h'},
                                         {NULL, 0, NULL, 0}};
    struct tool_bus b;
    struct smamid_reg_identity id;
    struct smamid_cal cal;
    struct host_port *port;
    uint32_t last_seq = 0;
    long count = 0, shown = 0;
    int c, ex, has_cal = 0, tty = isatty(STDOUT_FILENO);
    char err[512];

    tool_bus_defaults(&b);
    smamid_cal_identity(&cal);
    while ((c = getopt_long(argc, argv, TOOL_BUS_SHORTOPTS "c:n:h", opts, NULL)) != -1) {
        int rc = tool_bus_option(&b, c, optarg);

        if (rc < 0)
            return TOOL_USAGE;
        if (rc > 0)
            continue;
        if (c == 'c') {
            if (host_calfile_load(optarg, &cal, err, sizeof(err)) != 0) {
                fprintf(stderr, "smamid read: %s\n", err);
                return TOOL_USAGE;
            }
            has_cal = 1;
        } else if (c == 'n' && host_parse_long(optarg, 1, 100000000, &count) == 0) {
            continue;
        } else if (c == 'h') {
            printf("usage: smamid read --port DEV --unit N [--cal FILE] [--count N]\n"
                   "A live view of one unit, refreshed in place on a terminal (one line per\n"
                   "window otherwise): counts, g, temperature, the tilt by each method with its\n"
                   "predicted uncertainty, and whether the unit is still.\n\n" TOOL_BUS_HELP
                   "  -u, --unit N         its address\n"
                   "  -c, --cal FILE       apply this calibration file\n"
                   "  -n, --count N        stop after N windows\n");
            return TOOL_OK;
        } else {
            fprintf(stderr, "smamid read: see smamid read --help\n");
            return TOOL_USAGE;
        }
    }
    if (optind != argc || b.unit == 0) {
        fprintf(stderr, "smamid read: --port and --unit are required (smamid read --help)\n");
        return TOOL_USAGE;
    }
    port = tool_open(&b, &ex);
    if (port == NULL)
        return ex;
    ex = tool_identity(port, &b, b.unit, &id, 0);
    while (ex == TOOL_OK && !tool_stop && (count == 0 || shown < count)) {
        uint16_t regs[SMAMID_IREG_WINDOW_COUNT];
        struct smamid_reg_window w;
        enum host_io_result r;
        int detail;

        r = host_port_read_input(port, b.unit, SMAMID_IREG_WINDOW, SMAMID_IREG_WINDOW_COUNT, regs,
                                 &detail);
        if (r == HOST_IO_PORT) {
            fprintf(stderr, "smamid read: %s: port error\n", b.cfg.device);
            ex = TOOL_FAILED;
            break;
        }
        if (r == HOST_IO_OK && smamid_reg_window_decode(regs, SMAMID_IREG_WINDOW_COUNT, &w) == 0 &&
            w.seq != 0 && w.seq != last_seq) {
            show_window(&w, &id, &cal, has_cal, tty);
            last_seq = w.seq;
            shown++;
            continue;
        }
        tool_sleep(0.05);
    }
    host_port_close(port);
    return ex;
}

/* --- record ------------------------------------------------------------------------- */

int tool_record(int argc, char **argv)
{
    static const struct option opts[] = {TOOL_BUS_LONGOPTS,
                                         {"seconds", required_argument, NULL, 's'},
                                         {"output", required_argument, NULL, 'o'},
                                         {"help", no_argument, NULL, 'h'},
                                         {NULL, 0, NULL, 0}};
    struct tool_bus b;
    struct smamid_reg_identity id;
    struct tool_rec rec;
    struct tool_ring ring;
    struct host_port *port;
    double seconds = 0;
    const char *out = NULL;
    size_t want;
    int c, ex;
    char err[512], extra[64], cut[128];

    tool_bus_defaults(&b);
    while ((c = getopt_long(argc, argv, TOOL_BUS_SHORTOPTS "s:o:h", opts, NULL)) != -1) {
        int rc = tool_bus_option(&b, c, optarg);

        if (rc < 0)
            return TOOL_USAGE;
        if (rc > 0)
            continue;
        if (c == 's' && host_parse_double(optarg, 0.1, 7 * 86400, &seconds) == 0) {
            continue;
        } else if (c == 'o') {
            out = optarg;
        } else if (c == 'h') {
            printf("usage: smamid record --port DEV --unit N --seconds S -o FILE.csv\n"
                   "Records raw samples (each once, in order, from the unit's ring) to a CSV\n"
                   "file in the format calibrate --from-csv and analyze read\n"
                   "(docs/recording-csv.md); a progress bar on a terminal.\n\n" TOOL_BUS_HELP
                   "  -u, --unit N         its address\n"
                   "  -s, --seconds S      how long\n"
                   "  -o, --output FILE    the CSV file\n");
            return TOOL_OK;
        } else {
            fprintf(stderr, "smamid record: see smamid record --help\n");
            return TOOL_USAGE;
        }
    }
    if (optind != argc || b.unit == 0 || seconds <= 0 || out == NULL) {
        fprintf(stderr, "smamid record: --port, --unit, --seconds and -o are required\n");
        return TOOL_USAGE;
    }
    port = tool_open(&b, &ex);
    if (port == NULL)
        return ex;
    ex = tool_identity(port, &b, b.unit, &id, 0);
    if (ex != TOOL_OK) {
        host_port_close(port);
        return ex;
    }
    tool_rec_init(&rec, &id, b.unit);
    want = (size_t)ceil(seconds * id.sample_rate_hz);
    tool_ring_init(&ring, &id);
    while (rec.n < want && !tool_stop && ex == TOOL_OK) {
        double t = host_mono();

        ex = tool_ring_poll(port, b.unit, &ring, &rec);
        snprintf(extra, sizeof(extra), "%zu samples, %lu lost", rec.n, ring.lost);
        tool_progress("record", (double)rec.n / id.sample_rate_hz, seconds, extra);
        tool_sleep(ring.poll_s - (host_mono() - t));
    }
    tool_progress_end();
    host_port_close(port);
    if (rec.n > want)
        rec.n = want;
    if (ex != TOOL_OK || tool_stop) {
        /* a cut file says so, in its header and here, and the exit status too */
        snprintf(cut, sizeof(cut), "%s after %.1f s of %.1f",
                 ex != TOOL_OK ? "the unit stopped answering" : "stopped by a signal (Ctrl-C)",
                 (double)rec.n / id.sample_rate_hz, seconds);
        rec.cut = cut;
        ex = TOOL_FAILED;
        fprintf(stderr, "smamid record: %s; the file keeps what came and says it was cut\n",
                cut);
    }
    if (tool_rec_write(&rec, out, err, sizeof(err)) != 0) {
        fprintf(stderr, "smamid record: %s\n", err);
        tool_rec_free(&rec);
        return TOOL_FAILED;
    }
    printf("%s: %zu samples (%.1f s at %u Hz), %lu lost\n", out, rec.n,
           (double)rec.n / id.sample_rate_hz, id.sample_rate_hz, ring.lost);
    if (ring.lost > 0)
        fprintf(stderr, "smamid record: %lu samples left the ring before they were read "
                        "(a faster baud rate helps)\n", ring.lost);
    tool_rec_free(&rec);
    return ex;
}
