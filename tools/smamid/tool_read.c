/* SPDX-License-Identifier: MIT */
/* smamid read: a unit's windows live, with their tilts. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "host_ini.h"
#include "tool.h"

static void show_window(const struct smamid_reg_window *w, const struct smamid_reg_identity *id,
                        const struct smamid_cal *cal, int has_cal, const uint32_t noise_ug_q8[3],
                        int tty)
{
    static const struct smamid_mount mount = {SMAMID_AXIS_Z, 1};
    struct smamid_cal_prep prep;
    struct smamid_conv conv[3];
    struct smamid_acc3 acc;
    int32_t cal_ug[3];
    double max_std = 0;
    int i, m;

    /* as the gateway does it: de-quantized on the unit's grid, then calibrated */
    host_convs_of(id->sens_lsb_per_g, conv);
    host_window_acc(w, conv, noise_ug_q8, &acc);
    smamid_cal_prepare(cal, w->temp_mdegc, &prep);
    smamid_cal_apply(&prep, acc.ug, cal_ug);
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
                printf("  %-22s %+11.4f gon  ± %.4f\n", host_method_label(m), a / 1e6,
                       s == UINT32_MAX ? INFINITY : s / 1e6);
            else
                printf("  %-22s   (out of its domain)\n", host_method_label(m));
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
    static const struct host_opt opts[] = {TOOL_BUS_OPTS,
                                           {'c', "cal", "FILE", "apply this calibration file"},
                                           {'n', "count", "N", "stop after N windows"},
                                           {'N', "noise-mg", "N",
                                            "the part's noise per sample, mg (or \"X Y Z\"):\n"
                                            "with it a mean below a count of noise is\n"
                                            "de-quantized and its σ holds (docs/calibration.md)"},
                                           HOST_OPT_HELP,
                                           HOST_OPT_END};
    static struct host_getopt g;
    struct tool_bus b;
    struct smamid_reg_identity id;
    struct smamid_cal cal;
    struct host_port *port;
    uint32_t last_seq = 0, noise[3] = {0, 0, 0};
    long count = 0, shown = 0;
    int c, ex, has_cal = 0, tty = isatty(STDOUT_FILENO);
    char err[512];

    tool_bus_defaults(&b);
    smamid_cal_identity(&cal);
    while ((c = tool_getopt(&g, opts, &b, argc, argv)) != -1) {
        if (c == 'c') {
            if (host_calfile_load(optarg, &cal, err, sizeof(err)) != 0) {
                fprintf(stderr, "smamid read: %s\n", err);
                return TOOL_USAGE;
            }
            has_cal = 1;
        } else if (c == 'n' && host_parse_long(optarg, 1, 100000000, &count) == 0) {
            continue;
        } else if (c == 'N') {
            if (host_parse_noise(optarg, noise) != 0) {
                fprintf(stderr,
                        "smamid read: --noise-mg %s: mg per sample, one number or "
                        "\"X Y Z\", each 0 to 1000\n",
                        optarg);
                return TOOL_USAGE;
            }
        } else if (c == 'h') {
            host_usage(stdout,
                       "usage: smamid read --port DEV --unit N [--cal FILE] [--count N] "
                       "[--noise-mg N]\n"
                       "A live view of one unit, refreshed in place on a terminal (one line per\n"
                       "window otherwise): counts, g, temperature, the tilt by each method with\n"
                       "its predicted uncertainty, and whether the unit is still.\n\n",
                       opts, NULL);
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

        /* a version 1 unit's block is shorter: a longer read is refused */
        unsigned nregs =
            id.map_version >= 2 ? SMAMID_IREG_WINDOW_COUNT : SMAMID_IREG_WINDOW_COUNT_V1;

        r = host_port_read_input(port, b.unit, SMAMID_IREG_WINDOW, nregs, regs, &detail);
        if (r == HOST_IO_PORT) {
            fprintf(stderr, "smamid read: %s: port error\n", b.cfg.device);
            ex = TOOL_FAILED;
            break;
        }
        if (r == HOST_IO_OK && smamid_reg_window_decode(regs, nregs, &w) == 0 &&
            w.seq != 0 && w.seq != last_seq) {
            show_window(&w, &id, &cal, has_cal, noise, tty);
            last_seq = w.seq;
            shown++;
            continue;
        }
        tool_sleep(0.05);
    }
    host_port_close(port);
    return ex;
}
