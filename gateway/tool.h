/* SPDX-License-Identifier: MIT */
/* The field tool `smamid`: what its subcommands share (docs/smamid.1). */
#ifndef TOOL_H
#define TOOL_H

#include <stdint.h>
#include <stdio.h>

#include "gw_config.h"
#include "gw_modbus.h"
#include "smamid/smamid.h"

/* Exit status, documented in the man page. */
enum tool_exit {
    TOOL_OK = 0,
    TOOL_FAILED = 1,  /* the bus stopped answering, a file could not be written */
    TOOL_USAGE = 2,   /* unknown option, missing argument, unreadable input file */
    TOOL_PORT = 3,    /* the port cannot be opened: no such port, permission denied */
    TOOL_NO_UNIT = 4, /* no smamid unit at that address, or another map version */
    TOOL_NO_RESULT = 5 /* the data give no result: no plateau, a rejected calibration */
};

/* The bus options every live subcommand takes. */
struct tool_bus {
    struct gw_bus_cfg cfg;
    int unit; /* --unit, 0 when not given */
};

/* Defaults: 19200 8E1 (the units' factory setting), 300 ms. */
void tool_bus_defaults(struct tool_bus *b);
/* Handle one bus option (port, baud, parity, timeout-ms, unit); 1 taken, 0 not
 * a bus option, -1 a bad value (reported). */
int tool_bus_option(struct tool_bus *b, int opt, const char *arg);
#define TOOL_BUS_LONGOPTS                                                                        \
    {"port", required_argument, NULL, 'p'}, {"baud", required_argument, NULL, 'b'},              \
        {"parity", required_argument, NULL, 'P'}, {"timeout-ms", required_argument, NULL, 'T'}, \
        {"unit", required_argument, NULL, 'u'}
#define TOOL_BUS_SHORTOPTS "p:b:P:T:u:"
/* scan has its own -T default, so the line options are listed apart */
#define TOOL_LINE_HELP                                                                           \
    "  -p, --port DEV       the serial port (USB-RS485 adapter), e.g. /dev/ttyUSB0\n"            \
    "  -b, --baud N         1200..921600 (default 19200)\n"                                      \
    "  -P, --parity E|O|N   default E (N: 2 stop bits)\n"
#define TOOL_BUS_HELP TOOL_LINE_HELP "  -T, --timeout-ms N   reply timeout (default 300)\n"

/* Open the port; on failure say why in words a technician can act on. */
struct gw_port *tool_open(const struct tool_bus *b, int *ret_exit);
/* Read and check a unit's identity: NULL-safe messages for no answer,
 * another device, another map version. Returns TOOL_OK or an exit status. */
int tool_identity(struct gw_port *port, const struct tool_bus *b, int address,
                  struct smamid_reg_identity *id, int quiet);

/* A progress bar on stderr when it is a terminal (nothing otherwise). */
void tool_progress(const char *what, double done, double total, const char *extra);
void tool_progress_end(void);

/* Stop on SIGINT/SIGTERM: long commands poll this. */
extern volatile int tool_stop;
void tool_signals(void);
void tool_sleep(double s);
double tool_mono(void);

/* --- recordings (docs/recording-csv.md) ----------------------------------- */
struct tool_rec {
    int address;
    uint32_t serial;
    unsigned sample_rate_hz;
    unsigned sens[3];
    size_t n, cap;
    uint32_t *seq;
    int16_t (*counts)[3];
    int32_t *temp_mdegc;
};

void tool_rec_init(struct tool_rec *r, const struct smamid_reg_identity *id, int address);
int tool_rec_push(struct tool_rec *r, uint32_t seq, const int16_t counts[3], int32_t temp_mdegc);
void tool_rec_free(struct tool_rec *r);
int tool_rec_write(const struct tool_rec *r, const char *path, char *err, size_t errlen);
int tool_rec_read(const char *path, struct tool_rec *r, char *err, size_t errlen);
/* Samples in µg with the nominal sensitivities (malloc'ed, n × 3). */
int32_t (*tool_rec_ug(const struct tool_rec *r))[3];

/* Follow a unit's raw ring: each sample once, in order, gaps counted. */
struct tool_ring {
    uint32_t next;
    int have;
    unsigned long lost;
    double poll_s; /* how often to read: set from the measured pace, halved on a loss */
    unsigned ring_samples;
    int paced;
    double t0;
    uint32_t seq0;
};
/* Start following: poll twice per ring length. */
void tool_ring_init(struct tool_ring *ring, const struct smamid_reg_identity *id);
/* One ring read; pushes new samples into rec. Returns TOOL_OK or TOOL_FAILED. */
int tool_ring_poll(struct gw_port *port, int address, struct tool_ring *ring, struct tool_rec *rec);

/* Subcommands. */
int tool_scan(int argc, char **argv);
int tool_read(int argc, char **argv);
int tool_record(int argc, char **argv);
int tool_calibrate(int argc, char **argv);
int tool_analyze(int argc, char **argv);

#endif
