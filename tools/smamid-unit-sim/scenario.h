/* SPDX-License-Identifier: MIT */
/* The simulated unit's scenario file (docs/unit-sim.md): per unit, its error
 * model, a schedule of orientations, a temperature profile and faults. */
#ifndef SIM_SCENARIO_H
#define SIM_SCENARIO_H

#include <stddef.h>
#include <stdint.h>

#define SIM_MAX_UNITS 247 /* every address of a Modbus line: benchmarks of large buses */
#define SIM_MAX_SEGMENTS 512
#define SIM_MAX_TEMPS 64
#define SIM_MAX_FAULTS 16

enum seg_kind { SEG_HOLD, SEG_TURN, SEG_CREEP, SEG_FAILURE };

struct segment {
    enum seg_kind kind;
    double duration_s;
    double pitch_gon, roll_gon; /* SEG_TURN: target; SEG_CREEP, SEG_FAILURE: (initial) rates,
                                   gon per hour */
    double ttf_s;               /* SEG_FAILURE: time to failure from the segment's start */
    double knock_mg;            /* SEG_TURN: shaking during its first half second */
};

enum fault_kind {
    FAULT_DEAD,          /* no reply */
    FAULT_LATE,          /* reply after param ms */
    FAULT_CRC,           /* reply with a corrupted CRC */
    FAULT_WRONG_ADDRESS, /* reply from the next address */
    FAULT_EXCEPTION,     /* reply with exception param (default 6, busy) */
    FAULT_STUCK,         /* the blocks stop changing */
    FAULT_SATURATION,    /* every sample at a rail */
    FAULT_RESTART,       /* restart once at start_s */
    FAULT_IMPLAUSIBLE,   /* windows no sensor can read: 1073 g, 2147483 °C, 2^32 − 1 samples */
    FAULT_TRAILING,      /* a good reply, then param junk bytes (default 12) */
    FAULT_DRIP,          /* the reply one byte every param ms (default 100) */
    FAULT_GARBAGE,       /* param random bytes instead of a reply (default 20) */
    FAULT_WRONG_COUNT    /* a well-formed reply with one register fewer than asked */
};

struct fault {
    enum fault_kind kind;
    double start_s, end_s; /* simulated time; end_s < 0: until the end */
    double param;
};

struct temp_point {
    double t_s, temp_c;
};

struct unit_spec {
    int address;
    char name[32];
    uint32_t serial;
    double bias_mg[3], scale_ppm[3];
    double bias_tc_mg_per_c[3], scale_tc_ppm_per_c[3];
    double temp_ref_c;
    double cross_ppm[6];        /* XY XZ YX YZ ZX ZY: axis X reads XY·a_y + XZ·a_z besides a_x */
    double mount_gon[3];        /* yaw, pitch, roll of the unit on what the schedule turns */
    double warmup_c, warmup_tau_s; /* self-heating after power-on: +ΔT (1 − e^(−t/τ)) */
    double settle_gon, settle_tau_s; /* each turn stops short by this and creeps the rest */
    uint16_t sens_lsb_per_g[3]; /* at ±2 g */
    double noise_mg;            /* at 40 Hz and ±2 g */
    /* the open field (host/host_field.h, the model scripts/bench-field runs):
     * the air's temperature as a daily cycle (peak to peak), the sun on the
     * box on sunny days, weather fronts and a season, instead of the
     * temperature = points; the sensor behind its own thermometer by a
     * first-order lag; flicker (each of five poles, a minute to a week) and a
     * bias random walk (mg/√day). 0: none. */
    double temp_mean_c, daily_swing_c, sun_c, front_c, season_c;
    double thermal_lag_h, flicker_mg, random_walk_mg;
    int field_profile; /* any of daily_swing_c, sun_c, front_c, season_c, temp_mean_c given */
    uint16_t map_version;       /* what register 1 says: another firmware's map (tests) */
    uint16_t sample_rate_hz, full_scale_g, window_samples;
    double start_pitch_gon, start_roll_gon;
    int loop;
    struct segment seg[SIM_MAX_SEGMENTS];
    int nseg;
    struct temp_point temp[SIM_MAX_TEMPS];
    int ntemp;
    struct fault fault[SIM_MAX_FAULTS];
    int nfault;
};

struct scenario {
    struct unit_spec unit[SIM_MAX_UNITS];
    int nunits;
};

/* Parse a scenario file. On error returns -1 with "FILE:LINE: message" in err. */
int scenario_load(const char *path, struct scenario *sc, char *err, size_t errlen);

/* Orientation (gon) and knock amplitude (g) of a unit at simulated time t. */
void scenario_attitude(const struct unit_spec *u, double t_s, double *pitch_gon, double *roll_gon,
                       double *knock_g);
/* Temperature (°C) at simulated time t: piecewise linear, constant outside
 * (a unit with a field profile is the simulated unit's: unit.c). */
double scenario_temperature(const struct unit_spec *u, double t_s);
/* The fault of a kind active at t, or NULL. */
const struct fault *scenario_fault(const struct unit_spec *u, enum fault_kind kind, double t_s);

#endif
