/* SPDX-License-Identifier: MIT */
/* One simulated unit: the paper's error model and the scenario's faults
 * around the unit firmware of examples/unit-firmware, which runs unchanged.
 * No I/O here. */
#ifndef SIM_UNIT_H
#define SIM_UNIT_H

#include <stdint.h>

#include "firmware.h"
#include "host_field.h"
#include "scenario.h"

#define SIM_IREG_SIZE FW_IREG_SIZE
#define SIM_HREG_SIZE FW_HREG_SIZE
#define SIM_FIRMWARE_VERSION 0x0100u

struct sim_unit {
    struct fw_unit fw;               /* the firmware, as on a real unit */
    const struct unit_spec *spec;
    double boot_t, next_sample_t;    /* simulated seconds */
    unsigned restarts_done;          /* bit i: restart fault i has fired */
    uint16_t frozen[SIM_IREG_SIZE];  /* what a stuck unit keeps showing */
    int frozen_valid;
    uint64_t rng;
    /* the open field (spec->field_profile, thermal_lag_h, flicker_mg,
     * random_walk_mg): host_field's air and slow noise, advanced once a
     * simulated second (its fastest pole is a minute), and the sensor's own
     * temperature behind the reading by the lag. Physics: a restart of the
     * unit does not restart it. */
    int open_field;
    struct host_field_unit field;
    double field_t, sensor_c, slow_mg[3];
    /* turned by hand through the control FIFO: the schedule no longer applies */
    int manual;
    double manual_pitch_gon, manual_roll_gon;
};

void unit_init(struct sim_unit *u, const struct unit_spec *spec, double t);
/* Generate every sample up to simulated time t. */
void unit_advance(struct sim_unit *u, double t);
/* Restart now: sequence numbers start again; unsaved settings are lost. */
void unit_restart(struct sim_unit *u, double t);
/* The address it answers at. */
int unit_address(const struct sim_unit *u);
/* Input registers 0..SIM_IREG_SIZE-1 as a master would read them at time t. */
void unit_inputs(struct sim_unit *u, double t, uint16_t *ireg);
/* the averaged block's length in the map version the unit speaks */
unsigned unit_window_regs(const struct sim_unit *u);
/* Holding registers 0..SIM_HREG_SIZE-1. */
void unit_holding(const struct sim_unit *u, uint16_t *hreg);
/* Apply a write of n holding registers from addr. Returns 0, or the Modbus
 * exception code to answer with (2 address, 3 value). *restart is set when the
 * unit must restart once the reply has gone. */
int unit_write(struct sim_unit *u, unsigned addr, const uint16_t *vals, unsigned n, double t,
               int *restart);

#endif
