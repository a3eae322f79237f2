/* SPDX-License-Identifier: MIT */
/* What a unit on a slope lives through, as numbers: the air's temperature
 * over days and seasons (a daily cycle, the sun and the shade, weather
 * fronts, the season), the sensor's own temperature lagging it, and the
 * sensor's errors that follow it (bias and scale per °C, unknown to the
 * gateway), besides noise that is not white (flicker, a bias random walk)
 * and a slope that may start to creep. docs/benchmarks.md (The open field)
 * gives the model and its ranges; scripts/bench-field draws units from them
 * and the simulated unit takes the same model from its scenario keys. No I/O, no
 * clock: time is the caller's, in seconds from the unit's installation. */
#ifndef HOST_FIELD_H
#define HOST_FIELD_H

#include <stdint.h>

/* The sums of independent Ornstein-Uhlenbeck processes with time constants
 * from a minute to a week, one decade apart, of equal variance: a spectrum
 * close to 1/f over that band (flicker noise). */
#define HOST_FIELD_FLICKER_POLES 5

struct host_field_unit {
    /* the slope: its true tilt, and a creep about x (h1) from creep_start_s on */
    double pitch_gon, roll_gon;
    double creep_gon_day, creep_start_s;
    /* the air at the unit (its own temperature sensor reads this) */
    double temp_mean_c, daily_swing_c, season_amp_c, season_phase_d; /* swing: peak to peak */
    double sun_c, sun_on_h, sun_off_h, sunny_fraction;
    double front_max_c; /* each front moves the temperature to a new level within ±this */
    /* the sensor's temperature follows the air's with this time constant */
    double lag_s;
    /* the sensor's errors, per axis (x, y, z), against temp_ref_c */
    double temp_ref_c;
    double bias_mg[3], bias_mg_per_c[3], scale_ppm_per_c[3];
    double white_mg;                 /* one sample's white noise */
    double flicker_mg;               /* each flicker pole's standard deviation */
    double rw_mg_per_sqrt_day;       /* the bias random walk's growth */
    double sens_lsb_per_g;           /* the part's (12 bits, ±2 g: 1024) */
    /* the state, advanced by host_field_advance */
    uint64_t rng;
    double t_s, sensor_temp_c;
    double front_from_c, front_to_c, front_start_s, front_len_s, next_front_s;
    int sunny_today;
    long day;
    double flicker[3][HOST_FIELD_FLICKER_POLES], rw[3];
};

/* The ranges a unit is drawn from; host_field_defaults gives issue 28's
 * default field set. A range [lo, hi] with lo = hi is that value. */
struct host_field_ranges {
    double daily_swing_c[2], sun_c[2], front_max_c[2], season_amp_c[2], lag_h[2];
    double bias_mg_per_c[2];   /* magnitude; the sign is drawn */
    double scale_ppm_per_c[2]; /* magnitude; the sign is drawn */
    double white_mg[2];        /* drawn log-uniform */
    double flicker_mg[2];      /* log-uniform; 0 0: none */
    double rw_mg_per_sqrt_day[2]; /* log-uniform; 0 0: none */
    double tilt_gon;           /* pitch and roll within ±this */
};

void host_field_defaults(struct host_field_ranges *r);

/* A unit drawn from r with its own seed, stable (no creep), at t = 0. */
void host_field_draw(struct host_field_unit *u, const struct host_field_ranges *r, uint64_t seed);

/* Start the state at t = 0 from the parameters already in u (and u->rng):
 * the flicker at its stationary spread, no random walk yet, no front. What
 * host_field_draw ends with; the simulated unit fills the parameters from
 * its scenario keys instead of drawing them. */
void host_field_start(struct host_field_unit *u);

/* The slow noise now (flicker and random walk), mg per axis. */
void host_field_slow_mg(const struct host_field_unit *u, double slow_mg[3]);

/* Move the unit's state to t_s (≥ the last time): the air, the sensor's
 * lagging temperature, the flicker and the random walk. */
void host_field_advance(struct host_field_unit *u, double t_s);

/* The air's temperature at the unit now (what its sensor reads), °C. */
double host_field_air_c(const struct host_field_unit *u);

/* The true tilt now, gon: pitch (about h1, with the creep) and roll. */
void host_field_tilt(const struct host_field_unit *u, double *pitch_gon, double *roll_gon);

/* One sample's counts now: the true specific force with the unit's errors at
 * the sensor's temperature, the slow noise, one draw of white noise, the
 * part's quantization and rails (12 bits). */
void host_field_sample(struct host_field_unit *u, int16_t counts[3]);

/* The unit's generator: uniform in (0, 1), and a standard normal. */
double host_field_uniform(uint64_t *s);
double host_field_gauss(uint64_t *s);

#endif
