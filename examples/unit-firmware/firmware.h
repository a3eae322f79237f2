/* SPDX-License-Identifier: MIT */
/* What a smamid unit's firmware does, on libsmamid and nothing else: counts
 * in, averaging windows, the raw ring, the on-unit calibration, the register
 * image and the commands of docs/register-map.md out. C99, integers only, no
 * malloc, no I/O, no clock of its own (the caller gives the uptime): what a
 * vendor copies onto a Cortex-M0+ beside its sensor and RS485 drivers. The
 * simulated unit (tools/smamid-unit-sim) runs exactly this on simulated physics. */
#ifndef SMAMID_UNIT_FIRMWARE_H
#define SMAMID_UNIT_FIRMWARE_H

#include <stdint.h>

#include "smamid/smamid.h"

#define FW_IREG_SIZE (SMAMID_IREG_RING + SMAMID_IREG_RING_COUNT)
#define FW_HREG_SIZE (SMAMID_HREG_CAL + SMAMID_HREG_CAL_COUNT)

/* What the factory writes once: who the unit is. */
struct fw_identity {
    uint32_t serial;
    uint16_t firmware_version;  /* major << 8 | minor */
    uint16_t sens_2g[3];        /* the part's sensitivity on its ±2 g range, LSb/g */
    uint16_t address;           /* factory address, 1..247 */
    uint16_t sample_rate_hz, full_scale_g, window_samples; /* factory settings */
};

struct fw_unit {
    struct fw_identity ident;
    uint16_t address; /* answered at: the running config's as of the last restart */
    struct smamid_reg_config cfg, saved_cfg; /* running, and kept over a restart */
    struct smamid_conv conv[3];
    struct smamid_cal cal, saved_cal;
    int cal_valid, saved_cal_valid;
    struct smamid_cal_prep prep;
    int prep_due; /* the calibration is evaluated once per window, at its first sample */
    uint16_t cal_regs[SMAMID_HREG_CAL_COUNT];

    /* the open window */
    struct smamid_stats acc[3];
    struct smamid_stats first[3]; /* its first ⌊n/2⌋ samples: the halves' difference */
    int64_t temp_sum_mdegc;
    uint16_t win_flags;
    int triggered;
    /* the last closed window */
    struct smamid_reg_window window;
    int have_window;

    int16_t ring[SMAMID_RING_SAMPLES][3];
    unsigned ring_head, ring_count; /* ring_head: slot of the oldest sample */
    uint32_t sample_seq;            /* sequence number of the next sample */
    int32_t last_temp_mdegc;
};

/* Power on with the factory settings. */
void fw_init(struct fw_unit *u, const struct fw_identity *ident);
/* Restart: the saved settings and calibration come back, sequence numbers
 * start again, what was not saved is lost. */
void fw_restart(struct fw_unit *u);
/* One sample of the sensor (counts of its 12-bit converter, ±2047) at the
 * unit's temperature; uptime_ms stamps a window it closes. Returns 1 when it
 * closed a window (u->window), else 0. */
int fw_sample(struct fw_unit *u, const int16_t counts[3], int32_t temp_mdegc, uint32_t uptime_ms);
/* The sensitivity of an axis on the configured range, LSb/g. */
uint16_t fw_sensitivity(const struct fw_unit *u, int axis);
/* The address the unit answers at (a new one takes effect at a restart). */
uint16_t fw_address(const struct fw_unit *u);

/* Input registers 0..FW_IREG_SIZE-1 as a master reads them. */
void fw_inputs(const struct fw_unit *u, uint32_t uptime_ms, uint16_t *ireg);
/* Holding registers 0..FW_HREG_SIZE-1. */
void fw_holding(const struct fw_unit *u, uint16_t *hreg);
/* A write of n holding registers from addr: 0, or the Modbus exception code
 * to answer with (2 address, 3 value). *restart is set when the unit must
 * restart once its reply has gone (fw_restart). */
int fw_write(struct fw_unit *u, unsigned addr, const uint16_t *vals, unsigned n, int *restart);

#endif
