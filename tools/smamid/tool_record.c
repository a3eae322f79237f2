/* SPDX-License-Identifier: MIT */
/* smamid record: a unit's raw samples into a recording (docs/recording-csv.md). */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "host_ini.h"
#include "tool.h"

int tool_record(int argc, char **argv)
{
    static const struct host_opt opts[] = {TOOL_BUS_OPTS,
                                           {'s', "seconds", "S", "how long"},
                                           {'o', "output", "FILE", "the CSV file"},
                                           HOST_OPT_HELP,
                                           HOST_OPT_END};
    static struct host_getopt g;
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
    while ((c = tool_getopt(&g, opts, &b, argc, argv)) != -1) {
        if (c == 's' && host_parse_double(optarg, 0.1, 7 * 86400, &seconds) == 0) {
            continue;
        } else if (c == 'o') {
            out = optarg;
        } else if (c == 'h') {
            host_usage(stdout,
                       "usage: smamid record --port DEV --unit N --seconds S -o FILE.csv\n"
                       "Records raw samples (each once, in order, from the unit's ring) to a CSV\n"
                       "file in the format calibrate --from-csv and analyze read\n"
                       "(docs/recording-csv.md); a progress bar on a terminal.\n\n",
                       opts, NULL);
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
