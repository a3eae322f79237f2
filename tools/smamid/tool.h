/* SPDX-License-Identifier: MIT */
/* The field tool `smamid`: what its subcommands share (docs/smamid.1). */
#ifndef TOOL_H
#define TOOL_H

#include <signal.h>
#include <stdint.h>
#include <stdio.h>

#include "host_calfile.h"
#include "host_clock.h"
#include "host_modbus.h"
#include "host_opt.h"
#include "host_signal.h"
#include "host_window.h"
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
    struct host_bus_cfg cfg;
    int unit;        /* --unit, 0 when not given */
    int timeout_set; /* --timeout-ms given */
};

/* Defaults: 19200 8E1 (the units' factory setting), 300 ms. */
void tool_bus_defaults(struct tool_bus *b);
/* The options every command on the line shares (host_opt entries); scan
 * has its own -T default, so the line and the timeout are apart. */
/* clang-format off */
#define TOOL_LINE_OPTS                                                                             \
    {'p', "port", "DEV", "the serial port (USB-RS485 adapter), e.g. /dev/ttyUSB0"},                \
        {'b', "baud", "N", "1200..921600 (default 19200)"},                                        \
        {'P', "parity", "E|O|N", "default E (N: 2 stop bits)"}
#define TOOL_BUS_OPTS                                                                              \
    TOOL_LINE_OPTS, {'T', "timeout-ms", "N", "reply timeout (default 300)"},                       \
        {'u', "unit", "N", "its address"}
/* clang-format on */

/* The next option of a command: the line's own (TOOL_BUS_OPTS) are taken
 * into b. Returns the next other key, '?' for an unknown option or a bad
 * value (said on stderr), -1 at the end, as getopt_long does. */
int tool_getopt(struct host_getopt *g, const struct host_opt *opts, struct tool_bus *b, int argc,
                char **argv);

/* Open the port; on failure say why in words a technician can act on. */
struct host_port *tool_open(const struct tool_bus *b, int *ret_exit);
/* Read and check a unit's identity: NULL-safe messages for no answer,
 * another device, another map version. Returns TOOL_OK or an exit status. */
int tool_identity(struct host_port *port, const struct tool_bus *b, int address,
                  struct smamid_reg_identity *id, int quiet);

/* A progress bar on stderr when it is a terminal (nothing otherwise). */
void tool_progress(const char *what, double done, double total, const char *extra);
void tool_progress_end(void);

/* Stop on SIGINT/SIGTERM: long commands poll this. */
extern volatile sig_atomic_t tool_stop;
void tool_signals(void);
void tool_sleep(double s);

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
    const char *cut; /* why the recording ended early, written as "# cut = ..."; NULL */
    long long start_unix; /* when it started (tool_rec_init), UTC s: "# start_utc = ..." */
};

void tool_rec_init(struct tool_rec *r, const struct smamid_reg_identity *id, int address);
int tool_rec_push(struct tool_rec *r, uint32_t seq, const int16_t counts[3], int32_t temp_mdegc);
void tool_rec_free(struct tool_rec *r);
int tool_rec_write(const struct tool_rec *r, const char *path, char *err, size_t errlen);

/* A recording as the analyses read it (tool_series.c): samples in µg, each
 * with its time. Files from smamid record, or from other loggers given a few
 * header lines (docs/recording-csv.md). */
struct tool_series {
    char unit_name[32];    /* "serial-N" or "address-N" from the header, or "" */
    int address, has_serial;
    uint32_t serial;
    double rate_hz;        /* the header's, or the median step of t_s (the mean one of a
                              clock that comes in bursts) */
    int rate_from_t;
    int burst_clock;       /* t_s comes in bursts: the rate is the file's mean, and no
                              sample is counted lost from t_s */
    double median_step_s;  /* t_s's median step (0 when the rate was given) */
    unsigned sens[3];      /* counts per g of samples given in counts; 0 in g or m/s² */
    double step_ug[3];     /* one count, µg (the quantization step); 0 in g or m/s² */
    double offset_counts[3];
    int has_seq, has_t, has_temp;
    size_t n, cap;
    double *t_s;           /* from t_s, else from seq / rate, else index / rate */
    uint32_t *seq;         /* the file's seq, or the index */
    int32_t (*ug)[3];      /* counts converted with the header's sensitivities */
    int32_t *temp_mdegc;   /* 0 when has_temp is 0 */
    unsigned long lost, gaps; /* samples missing by seq or by the clock */
    char cut[128];         /* the header's "# cut = why": the recording ended early */
    int has_start;
    long long start_unix;  /* the header's "# start_utc": the first sample's time, UTC s */
};
/* 0, or -1 with err = "FILE:LINE: what is wrong". */
int tool_series_read(const char *path, struct tool_series *s, char *err, size_t errlen);
void tool_series_free(struct tool_series *s);
/* Apply a calibration to every sample, at its temperature (the calibration's
 * own when the file has none). 0, or a negative smamid_error. */
int tool_series_calibrate(struct tool_series *s, const struct smamid_cal *cal);
/* "FILE: N samples at R Hz over T s" on stdout; lost samples, loudly, on stderr. */
void tool_series_report(const char *prog, const char *path, const struct tool_series *s);

/* --- still detection relative to the sensor's own noise (tool_still.c) ---- */
struct tool_still_cfg {
    double k;     /* threshold = k × the noise's variance norm (IMU-TK's criterion) */
    double min_s; /* shortest still stretch, seconds */
};
#define TOOL_STILL_K_DEFAULT 6.0 /* IMU-TK's best on its Xsens data (k swept 2..10) */
/* clang-format off */
#define TOOL_STILL_K_OPT                                                                           \
    {'k', "still-k", "K",                                                                          \
     "still: window variance under K x the sensor's own noise\n"                                   \
     "(default 6; raise it for a unit that drifts or hums)"}
/* clang-format on */
struct tool_still_info {
    double noise_ug[3];   /* per-axis standard deviation of the reference */
    double ref_s;         /* length of the initial still period used; 0: a robust estimate */
    double thr_std_ug;    /* the threshold as a per-axis standard deviation */
    double window_s;      /* a second, or a quarter of min_s when that is less */
    double rate_hz;
    int window_floor;     /* the window is its fewest samples, more than a quarter of min_s */
    int quant_floor;      /* the threshold was raised to the quantization step's */
    int no_reference;     /* even the quietest seconds move: nothing is still */
    int always_moving;    /* every window holds motion, not noise (and no_reference) */
    size_t found;         /* stretches at least min_s long */
    double longest_s, longest_t0; /* the longest still stretch of any length */
};
/* Every still stretch of at least min_s; 0, or a negative smamid_error. */
int tool_still_find(const struct tool_series *s, const struct tool_still_cfg *cfg,
                    struct smamid_static_interval *iv, size_t max, size_t *ret_n,
                    struct tool_still_info *info);
/* The means, variances and variance norm (µg, µg²) of n samples; the
 * accumulators too when ret_st is not NULL. */
double tool_block_stats(const int32_t (*ug)[3], size_t n, double mean[3], double var[3],
                        struct smamid_stats ret_st[3]);
/* What was measured, and which option to change, when too little is still. */
void tool_still_explain(const char *prog, const char *path, const struct tool_still_cfg *cfg,
                        const struct tool_still_info *info);
/* Parse a --still-k or --min-still-s value (name without dashes); 0, or -1 reported. */
int tool_still_option(const char *prog, struct tool_still_cfg *cfg, const char *name,
                      const char *arg);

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
    unsigned fails; /* reads in a row without a reply */
};
/* Reads in a row without a good reply before a unit counts as gone: a few
 * timeouts, so record and calibrate stop within seconds, not never. */
#define TOOL_RING_MAX_FAILS 5
/* Start following: poll twice per ring length. */
void tool_ring_init(struct tool_ring *ring, const struct smamid_reg_identity *id);
/* One ring read; pushes new samples into rec. Returns TOOL_OK (a missed read
 * is read again: the ring is idempotent) or TOOL_FAILED (the port failed, or
 * TOOL_RING_MAX_FAILS reads in a row had no good reply). */
int tool_ring_poll(struct host_port *port, int address, struct tool_ring *ring,
                   struct tool_rec *rec);

/* Subcommands. */
int tool_scan(int argc, char **argv);
int tool_read(int argc, char **argv);
int tool_record(int argc, char **argv);
int tool_calibrate(int argc, char **argv);
/* calibrate field: the in-place thermal fit on a centre export (tool_field.c) */
int tool_calibrate_field(int argc, char **argv);
int tool_analyze(int argc, char **argv);

#endif
