/* SPDX-License-Identifier: MIT */
#include "host_field.h"

#include <math.h>
#include <string.h>

#define PI 3.14159265358979323846
#define DAY_S 86400.0

double host_field_uniform(uint64_t *s)
{
    /* splitmix64: one unit's draws are its own and the same at every run */
    uint64_t z = (*s += 0x9E3779B97F4A7C15u);

    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9u;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBu;
    z ^= z >> 31;
    return ((double)(z >> 11) + 0.5) / 9007199254740992.0;
}

double host_field_gauss(uint64_t *s)
{
    return sqrt(-2 * log(host_field_uniform(s))) * cos(2 * PI * host_field_uniform(s));
}

static double in(uint64_t *s, const double r[2])
{
    return r[0] + (r[1] - r[0]) * host_field_uniform(s);
}

/* log-uniform: noise levels spread over decades */
static double log_in(uint64_t *s, const double r[2])
{
    if (r[0] <= 0 || r[1] <= 0)
        return 0;
    return exp(log(r[0]) + (log(r[1]) - log(r[0])) * host_field_uniform(s));
}

static double signed_in(uint64_t *s, const double r[2])
{
    return (host_field_uniform(s) < 0.5 ? -1 : 1) * in(s, r);
}

void host_field_defaults(struct host_field_ranges *r)
{
    static const struct host_field_ranges d = {
        .daily_swing_c = {5, 25},      /* peak to peak: a shaded box to a sunny one */
        .sun_c = {0, 8},               /* the sun on the box, then the shade */
        .front_max_c = {10, 10},       /* weather fronts: ±10 °C over 1-3 days */
        .season_amp_c = {5, 12},       /* the year's swing about the mean, each way */
        .lag_h = {0, 3},               /* the sensor behind its own thermometer */
        .bias_mg_per_c = {0, 1},       /* consumer to industrial parts' offset drift */
        .scale_ppm_per_c = {0, 450},   /* the paper's -0.045 %/°C, either sign */
        .white_mg = {0.1, 6},          /* the paper's units to a cheap part */
        .flicker_mg = {0.01, 0.1},     /* consumer MEMS Allan floors */
        .rw_mg_per_sqrt_day = {0.01, 0.1},
        .tilt_gon = 10,
    };

    *r = d;
}

void host_field_draw(struct host_field_unit *u, const struct host_field_ranges *r, uint64_t seed)
{
    uint64_t *s = &u->rng;
    int i;

    memset(u, 0, sizeof(*u));
    u->rng = seed * 0x2545F4914F6CDD1Du + 1;
    u->pitch_gon = r->tilt_gon * (2 * host_field_uniform(s) - 1);
    u->roll_gon = r->tilt_gon * (2 * host_field_uniform(s) - 1);
    u->temp_mean_c = 5 + 15 * host_field_uniform(s);
    u->daily_swing_c = in(s, r->daily_swing_c);
    u->season_amp_c = in(s, r->season_amp_c);
    u->season_phase_d = 365.25 * host_field_uniform(s);
    u->sun_c = in(s, r->sun_c);
    u->sun_on_h = 9 + 3 * host_field_uniform(s);
    u->sun_off_h = u->sun_on_h + 2 + 5 * host_field_uniform(s);
    u->sunny_fraction = 0.6;
    u->front_max_c = in(s, r->front_max_c);
    u->lag_s = 3600 * in(s, r->lag_h);
    u->temp_ref_c = 20;
    for (i = 0; i < 3; i++) {
        u->bias_mg[i] = 20 * (2 * host_field_uniform(s) - 1);
        u->bias_mg_per_c[i] = signed_in(s, r->bias_mg_per_c);
        u->scale_ppm_per_c[i] = signed_in(s, r->scale_ppm_per_c);
    }
    u->white_mg = log_in(s, r->white_mg);
    u->flicker_mg = log_in(s, r->flicker_mg);
    u->rw_mg_per_sqrt_day = log_in(s, r->rw_mg_per_sqrt_day);
    u->sens_lsb_per_g = 1024;
    u->creep_start_s = INFINITY;
    host_field_start(u);
}

void host_field_start(struct host_field_unit *u)
{
    int i;

    /* the state at t = 0: flicker at its stationary spread, no front yet */
    for (i = 0; i < 3; i++) {
        int k;

        for (k = 0; k < HOST_FIELD_FLICKER_POLES; k++)
            u->flicker[i][k] = u->flicker_mg * host_field_gauss(&u->rng);
        u->rw[i] = 0;
    }
    u->t_s = 0;
    u->front_from_c = u->front_to_c = 0;
    u->front_start_s = 0;
    u->next_front_s = DAY_S * 6 * -log(host_field_uniform(&u->rng));
    u->front_len_s = 1;
    u->day = -1;
    u->sensor_temp_c = host_field_air_c(u);
}

void host_field_slow_mg(const struct host_field_unit *u, double slow_mg[3])
{
    int i, k;

    for (i = 0; i < 3; i++) {
        slow_mg[i] = u->rw[i];
        for (k = 0; k < HOST_FIELD_FLICKER_POLES; k++)
            slow_mg[i] += u->flicker[i][k];
    }
}

static double smoothstep(double x)
{
    x = x < 0 ? 0 : (x > 1 ? 1 : x);
    return x * x * (3 - 2 * x);
}

double host_field_air_c(const struct host_field_unit *u)
{
    double d = u->t_s / DAY_S, h = 24 * (d - floor(d)), sun = 0;
    double front = u->front_from_c +
                   (u->front_to_c - u->front_from_c) *
                       smoothstep((u->t_s - u->front_start_s) / u->front_len_s);

    /* the sun on the box between sun_on_h and sun_off_h of a sunny day, with
     * 20-minute edges: the shade takes the step back */
    if (u->sunny_today)
        sun = u->sun_c * smoothstep((h - u->sun_on_h) * 3) * smoothstep((u->sun_off_h - h) * 3);
    return u->temp_mean_c + u->season_amp_c * sin(2 * PI * (d - u->season_phase_d) / 365.25) +
           u->daily_swing_c / 2 * sin(2 * PI * (h - 9) / 24) + front + sun;
}

void host_field_advance(struct host_field_unit *u, double t_s)
{
    double dt = t_s - u->t_s, air;
    int i, k;

    if (dt <= 0)
        return;
    u->t_s = t_s;
    if ((long)floor(t_s / DAY_S) != u->day) {
        u->day = (long)floor(t_s / DAY_S);
        u->sunny_today = host_field_uniform(&u->rng) < u->sunny_fraction;
    }
    if (t_s >= u->next_front_s) {
        /* a front: from where the last one left the air to a new level */
        u->front_from_c = u->front_to_c;
        u->front_to_c = u->front_max_c * (2 * host_field_uniform(&u->rng) - 1);
        u->front_start_s = t_s;
        u->front_len_s = DAY_S * (1 + 2 * host_field_uniform(&u->rng));
        u->next_front_s = t_s + u->front_len_s + DAY_S * 6 * -log(host_field_uniform(&u->rng));
    }
    air = host_field_air_c(u);
    /* first order: the sensor's mass follows the air */
    u->sensor_temp_c = u->lag_s < 1 ? air : air + (u->sensor_temp_c - air) * exp(-dt / u->lag_s);
    for (i = 0; i < 3; i++) {
        for (k = 0; k < HOST_FIELD_FLICKER_POLES; k++) {
            double tau = 60 * pow(10, k), a = exp(-dt / tau);

            u->flicker[i][k] =
                u->flicker[i][k] * a + u->flicker_mg * sqrt(1 - a * a) * host_field_gauss(&u->rng);
        }
        u->rw[i] += u->rw_mg_per_sqrt_day * sqrt(dt / DAY_S) * host_field_gauss(&u->rng);
    }
}

void host_field_tilt(const struct host_field_unit *u, double *pitch_gon, double *roll_gon)
{
    double creep = u->t_s > u->creep_start_s
                       ? u->creep_gon_day * (u->t_s - u->creep_start_s) / DAY_S
                       : 0;

    *pitch_gon = u->pitch_gon + creep;
    *roll_gon = u->roll_gon;
}

void host_field_sample(struct host_field_unit *u, int16_t counts[3])
{
    double pitch, roll, f[3], slow[3], dt = u->sensor_temp_c - u->temp_ref_c;
    int i;

    host_field_tilt(u, &pitch, &roll);
    pitch *= PI / 200;
    roll *= PI / 200;
    /* specific force, the unit's z up (mounting z+), as the simulated unit */
    f[0] = sin(pitch);
    f[1] = cos(pitch) * sin(roll);
    f[2] = cos(pitch) * cos(roll);
    host_field_slow_mg(u, slow);
    for (i = 0; i < 3; i++) {
        double a;
        long c;

        a = (1 + u->scale_ppm_per_c[i] * 1e-6 * dt) * f[i] +
            (u->bias_mg[i] + u->bias_mg_per_c[i] * dt + slow[i] +
             u->white_mg * host_field_gauss(&u->rng)) / 1000;
        c = lround(a * u->sens_lsb_per_g);
        counts[i] = (int16_t)(c > 2047 ? 2047 : (c < -2048 ? -2048 : c));
    }
}
