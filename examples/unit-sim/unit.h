/* SPDX-License-Identifier: MIT */
/* One simulated unit: the physics of the paper's error model, and the unit's
 * firmware logic, which is libsmamid (sampling, averaging windows, the raw
 * ring, on-unit calibration, the register map). No I/O here. */
#ifndef SIM_UNIT_H
#define SIM_UNIT_H

#include <stdint.h>

#include "scenario.h"
#include "smamid/smamid.h"

#define SIM_IREG_SIZE (SMAMID_IREG_RING + SMAMID_IREG_RING_COUNT)
#define SIM_HREG_SIZE (SMAMID_HREG_CAL + SMAMID_HREG_CAL_COUNT)
#define SIM_FIRMWARE_VERSION 0x0100u

struct sim_unit {
    const struct unit_spec *spec;
    int address;                     /* the address it answers at now */
    struct smamid_reg_config cfg, saved_cfg;
    struct smamid_conv conv[3];
    struct smamid_cal cal, saved_cal;
    int cal_valid, saved_cal_valid;
    struct smamid_cal_prep prep;
    uint16_t cal_regs[SMAMID_HREG_CAL_COUNT];

    /* the open window */
    struct smamid_stats acc[3];
    int64_t temp_sum_mdegc;
    uint16_t win_flags;
    int triggered;
    /* the last closed window */
    struct smamid_reg_window window;
    int have_window;

    int16_t ring[SMAMID_RING_SAMPLES][3];
    unsigned ring_head, ring_count;  /* ring_head: slot of the oldest sample */
    uint32_t sample_seq;             /* sequence number of the next sample */
    int32_t last_temp_mdegc;

    double boot_t, next_sample_t;    /* simulated seconds */
    unsigned restarts_done;          /* bit i: restart fault i has fired */
    uint16_t frozen[SIM_IREG_SIZE];  /* what a stuck unit keeps showing */
    int frozen_valid;
    uint64_t rng;
    /* turned by hand through the control FIFO: the schedule no longer applies */
    int manual;
    double manual_pitch_gon, manual_roll_gon;
};

void unit_init(struct sim_unit *u, const struct unit_spec *spec, double t);
/* Generate every sample up to simulated time t. */
void unit_advance(struct sim_unit *u, double t);
/* Restart now: sequence numbers start again; unsaved settings are lost. */
void unit_restart(struct sim_unit *u, double t);
/* Input registers 0..SIM_IREG_SIZE-1 as a master would read them at time t. */
void unit_inputs(struct sim_unit *u, double t, uint16_t *ireg);
/* Holding registers 0..SIM_HREG_SIZE-1. */
void unit_holding(const struct sim_unit *u, uint16_t *hreg);
/* Apply a write of n holding registers from addr. Returns 0, or the Modbus
 * exception code to answer with (2 address, 3 value). *restart is set when the
 * unit must restart once the reply has gone. */
int unit_write(struct sim_unit *u, unsigned addr, const uint16_t *vals, unsigned n, double t,
               int *restart);

#endif
