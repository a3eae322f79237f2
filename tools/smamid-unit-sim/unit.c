/* SPDX-License-Identifier: MIT */
/* The simulated physics and faults around the unit firmware: what differs
 * from a real unit is here, and only here. */
#include "unit.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

#define PI 3.14159265358979323846

static double uniform(uint64_t *s)
{
    /* xorshift64: deterministic per unit, so a test sees the same noise */
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return ((double)(*s >> 11) + 0.5) / 9007199254740992.0;
}

static double gauss(uint64_t *s)
{
    return sqrt(-2 * log(uniform(s))) * cos(2 * PI * uniform(s));
}

static uint32_t uptime_ms(const struct sim_unit *u, double t)
{
    return (uint32_t)llround((t - u->boot_t) * 1000);
}

void unit_restart(struct sim_unit *u, double t)
{
    fw_restart(&u->fw);
    u->boot_t = t;
    u->next_sample_t = t;
}

/* The temperature the unit's thermometer reads at t (what it reports). */
static double reading_c(const struct sim_unit *u, double t)
{
    if (u->spec->field_profile) {
        const struct unit_spec *s = u->spec;
        double heat = s->warmup_tau_s > 0 ? s->warmup_c * (1 - exp(-t / s->warmup_tau_s)) : 0;

        return host_field_air_c(&u->field) + heat;
    }
    return scenario_temperature(u->spec, t);
}

/* The open field's state from the scenario's keys: host_field's model with
 * the sim's own error model and attitude (so its tilt, bias and scale terms
 * stay 0 here), seeded by the address so that a test sees the same weather. */
static void field_init(struct sim_unit *u, double t)
{
    const struct unit_spec *s = u->spec;
    struct host_field_unit *f = &u->field;

    u->open_field = s->field_profile || s->thermal_lag_h > 0 || s->flicker_mg > 0 ||
                    s->random_walk_mg > 0;
    memset(f, 0, sizeof(*f));
    f->rng = 0xD1B54A32D192ED03u ^ (uint64_t)s->address * 0x9E3779B97F4A7C15u;
    f->temp_mean_c = s->temp_mean_c;
    f->daily_swing_c = s->daily_swing_c;
    f->season_amp_c = s->season_c;
    f->sun_c = s->sun_c;
    f->sun_on_h = 10; /* the sun on the box from 10:00 to 15:00 on 60 % of days */
    f->sun_off_h = 15;
    f->sunny_fraction = s->sun_c > 0 ? 0.6 : 0;
    f->front_max_c = s->front_c;
    f->creep_start_s = INFINITY;
    f->flicker_mg = s->flicker_mg;
    f->rw_mg_per_sqrt_day = s->random_walk_mg;
    host_field_start(f);
    if (s->front_c <= 0)
        f->next_front_s = INFINITY;
    u->field_t = t;
    u->sensor_c = reading_c(u, t);
    host_field_slow_mg(f, u->slow_mg);
}

/* One simulated second of the open field: the air, the slow noise, and the
 * sensor's temperature following the reading through its lag. */
static void field_advance(struct sim_unit *u, double t)
{
    double dt = t - u->field_t, air, lag_s = u->spec->thermal_lag_h * 3600;

    if (dt < 1)
        return;
    host_field_advance(&u->field, t);
    host_field_slow_mg(&u->field, u->slow_mg);
    air = reading_c(u, t);
    u->sensor_c = lag_s < 1 ? air : air + (u->sensor_c - air) * exp(-dt / lag_s);
    u->field_t = t;
}

void unit_init(struct sim_unit *u, const struct unit_spec *spec, double t)
{
    struct fw_identity id;
    int i;

    memset(u, 0, sizeof(*u));
    u->spec = spec;
    u->rng = 0x9E3779B97F4A7C15u ^ (uint64_t)spec->address * 0x100000001B3u;
    field_init(u, t);
    memset(&id, 0, sizeof(id));
    id.serial = spec->serial;
    id.firmware_version = SIM_FIRMWARE_VERSION;
    for (i = 0; i < 3; i++)
        id.sens_2g[i] = spec->sens_lsb_per_g[i];
    id.address = (uint16_t)spec->address;
    id.sample_rate_hz = spec->sample_rate_hz;
    id.full_scale_g = spec->full_scale_g;
    id.window_samples = spec->window_samples;
    fw_init(&u->fw, &id);
    u->boot_t = t;
    u->next_sample_t = t;
}

int unit_address(const struct sim_unit *u)
{
    return fw_address(&u->fw);
}

/* One sample of the sensor: paper eq. 1 in the specific-force convention,
 * thermal terms on bias and scale, white noise growing with rate and range,
 * 12-bit quantization and the rails. */
static void sense(struct sim_unit *u, double t, int16_t counts[3], int32_t *temp_mdegc)
{
    const struct unit_spec *s = u->spec;
    const struct smamid_reg_config *cfg = &u->fw.cfg;
    double pitch, roll, knock, f[3], temp = reading_c(u, t);
    double dt = (s->thermal_lag_h > 0 ? u->sensor_c : temp) - s->temp_ref_c;
    double sigma = s->noise_mg / 1000 * sqrt(cfg->sample_rate_hz / 40.0) *
                   (cfg->full_scale_g / 2.0);
    int saturate = scenario_fault(s, FAULT_SATURATION, t) != NULL;
    int i;

    if (u->manual) {
        pitch = u->manual_pitch_gon;
        roll = u->manual_roll_gon;
        knock = 0;
    } else {
        scenario_attitude(s, t, &pitch, &roll, &knock);
    }
    /* the unit as it sits on what the schedule turns: its own pitch and roll
     * on the plate, then a yaw about its z axis */
    pitch = (pitch + s->mount_gon[1]) * PI / 200;
    roll = (roll + s->mount_gon[2]) * PI / 200;
    {
        double x = sin(pitch), y = cos(pitch) * sin(roll), yaw = s->mount_gon[0] * PI / 200;

        f[0] = x * cos(yaw) + y * sin(yaw);
        f[1] = -x * sin(yaw) + y * cos(yaw);
        f[2] = cos(pitch) * cos(roll);
    }
    for (i = 0; i < 3; i++) {
        /* cross-axis sensitivity: each axis sees a little of the other two */
        static const int other[3][2] = {{1, 2}, {0, 2}, {0, 1}};
        double cross = (s->cross_ppm[2 * i] * f[other[i][0]] +
                        s->cross_ppm[2 * i + 1] * f[other[i][1]]) * 1e-6;
        double scale = (s->scale_ppm[i] + s->scale_tc_ppm_per_c[i] * dt) * 1e-6;
        double bias = (s->bias_mg[i] + s->bias_tc_mg_per_c[i] * dt + u->slow_mg[i]) / 1000;
        double a = (1 + scale) * f[i] + cross + bias + sigma * gauss(&u->rng) +
                   knock * gauss(&u->rng);
        long c = lround(a * fw_sensitivity(&u->fw, i));

        if (saturate)
            c = a >= 0 ? 2047 : -2048;
        counts[i] = (int16_t)(c > 2047 ? 2047 : (c < -2048 ? -2048 : c));
    }
    *temp_mdegc = (int32_t)lround(temp * 1000);
}

void unit_advance(struct sim_unit *u, double t)
{
    while (u->next_sample_t <= t) {
        double ts = u->next_sample_t;
        int16_t counts[3];
        int32_t temp;
        int i;

        for (i = 0; i < u->spec->nfault; i++) {
            const struct fault *f = &u->spec->fault[i];

            if (f->kind == FAULT_RESTART && !(u->restarts_done & (1u << i)) && ts >= f->start_s) {
                u->restarts_done |= 1u << i;
                unit_restart(u, ts);
            }
        }
        if (u->open_field)
            field_advance(u, ts);
        sense(u, ts, counts, &temp);
        if (fw_sample(&u->fw, counts, temp, uptime_ms(u, ts)) &&
            scenario_fault(u->spec, FAULT_IMPLAUSIBLE, ts) != NULL) {
            /* a broken or hostile unit: values its sensor cannot give */
            u->fw.window.mean_ug[0] = 1073000000;
            u->fw.window.std_ug_q8[1] = 0;
            u->fw.window.temp_mdegc = INT32_MAX;
            u->fw.window.count = UINT32_MAX;
        }
        u->next_sample_t = ts + 1.0 / u->fw.cfg.sample_rate_hz;
    }
}

static void encode_inputs(const struct sim_unit *u, double t, uint16_t *ireg)
{
    fw_inputs(&u->fw, uptime_ms(u, t), ireg);
    if (u->spec->map_version != 0) /* a unit of another firmware generation */
        ireg[SMAMID_IREG_IDENTITY + 1] = u->spec->map_version;
    if (u->spec->map_version == 1) {
        /* version 1's averaged block ends before the halves (and its reads
         * past it are refused: unit_window_regs) */
        ireg[SMAMID_IREG_WINDOW + 19] &= (uint16_t)~SMAMID_WIN_HALVES;
        memset(ireg + SMAMID_IREG_WINDOW + SMAMID_IREG_WINDOW_COUNT_V1, 0,
               (SMAMID_IREG_WINDOW_COUNT - SMAMID_IREG_WINDOW_COUNT_V1) * sizeof(*ireg));
    }
}

unsigned unit_window_regs(const struct sim_unit *u)
{
    return u->spec->map_version == 1 ? SMAMID_IREG_WINDOW_COUNT_V1 : SMAMID_IREG_WINDOW_COUNT;
}

void unit_inputs(struct sim_unit *u, double t, uint16_t *ireg)
{
    if (scenario_fault(u->spec, FAULT_STUCK, t) != NULL) {
        /* a stuck unit answers, but with what it showed when it stuck */
        if (!u->frozen_valid) {
            encode_inputs(u, t, u->frozen);
            u->frozen_valid = 1;
        }
        memcpy(ireg, u->frozen, sizeof(u->frozen));
        return;
    }
    u->frozen_valid = 0;
    encode_inputs(u, t, ireg);
}

void unit_holding(const struct sim_unit *u, uint16_t *hreg)
{
    fw_holding(&u->fw, hreg);
}

int unit_write(struct sim_unit *u, unsigned addr, const uint16_t *vals, unsigned n, double t,
               int *restart)
{
    (void)t;
    return fw_write(&u->fw, addr, vals, n, restart);
}
