/* SPDX-License-Identifier: MIT */
/* smamid scan: which units answer on a line, at which settings. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "host_ini.h"
#include "tool.h"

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
        printf("%7d  a smamid unit with register map version %u (this tool: %u to %u)\n", a,
               regs[1], SMAMID_REG_MAP_VERSION_MIN, SMAMID_REG_MAP_VERSION);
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
    static const struct host_opt opts[] = {
        TOOL_LINE_OPTS,
        {'T', "timeout-ms", "N",
         "reply timeout (default: the reply's wire time + 20 ms;\n"
         "a USB adapter with a 16 ms latency timer wants 50)"},
        {'a', "all-bauds", NULL, "try 9600, 19200, 38400, 57600 and 115200"},
        {'f', "first", "N", "the first address to try (default 1)"},
        {'l', "last", "N", "the last (default 247)"},
        HOST_OPT_HELP,
        HOST_OPT_END};
    static struct host_getopt g;
    static const int bauds[] = {9600, 19200, 38400, 57600, 115200};
    struct tool_bus b;
    long first = 1, last = 247;
    int c, all = 0, ex = TOOL_OK, total = 0;
    size_t i;

    tool_bus_defaults(&b);
    while ((c = tool_getopt(&g, opts, &b, argc, argv)) != -1) {
        if (c == 'a') {
            all = 1;
        } else if ((c == 'f' || c == 'l') &&
                   host_parse_long(optarg, 1, 247, c == 'f' ? &first : &last) == 0) {
            continue;
        } else if (c == 'h') {
            host_usage(stdout,
                       "usage: smamid scan --port DEV [--baud N] [--all-bauds] [options]\n"
                       "Finds the smamid units on the bus: address, serial, firmware, map\n"
                       "version, sample rate, status. A silent address costs one short\n"
                       "timeout.\n\n",
                       opts, NULL);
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
        t = b.timeout_set ? b.cfg.response_timeout_ms
                          : (int)ceil(9 * 11 * 1000.0 / b.cfg.baud) + 20;
        n = scan_once(&b, (int)first, (int)last, t, &ex);
        if (n < 0)
            return ex;
        total += n;
    }
    return total > 0 ? TOOL_OK : TOOL_NO_UNIT;
}
