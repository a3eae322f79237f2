/* SPDX-License-Identifier: MIT */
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

/* Nominal sensitivity on the configured range: 4096 counts over ±2 g or ±6 g. */
static uint32_t range_sensitivity(const struct sim_unit *u, int axis)
{
    return (uint32_t)lround(u->spec->sens_lsb_per_g[axis] * 2.0 / u->cfg.full_scale_g);
}

static void window_reset(struct sim_unit *u, double t)
{
    int i;

    for (i = 0; i < 3; i++)
        smamid_stats_reset(&u->acc[i]);
    u->temp_sum_mdegc = 0;
    u->win_flags = 0;
    /* the calibration is evaluated once per window, at its temperature */
    if (u->cal_valid) {
        int32_t temp = (int32_t)lround(scenario_temperature(u->spec, t) * 1000);

        if (smamid_cal_prepare(&u->cal, temp, &u->prep) != SMAMID_OK)
            u->cal_valid = 0;
    }
}

static void firmware_configure(struct sim_unit *u, double t)
{
    int i;

    for (i = 0; i < 3; i++)
        smamid_conv_init(&u->conv[i], range_sensitivity(u, i));
    u->ring_head = u->ring_count = 0;
    window_reset(u, t);
}

void unit_restart(struct sim_unit *u, double t)
{
    u->cfg = u->saved_cfg;
    u->cal = u->saved_cal;
    u->cal_valid = u->saved_cal_valid;
    u->address = u->cfg.address;
    u->have_window = 0;
    memset(&u->window, 0, sizeof(u->window));
    u->sample_seq = 0;
    u->triggered = 0;
    u->boot_t = t;
    u->next_sample_t = t;
    firmware_configure(u, t);
}

void unit_init(struct sim_unit *u, const struct unit_spec *spec, double t)
{
    memset(u, 0, sizeof(*u));
    u->spec = spec;
    u->rng = 0x9E3779B97F4A7C15u ^ (uint64_t)spec->address * 0x100000001B3u;
    smamid_reg_config_default(&u->saved_cfg);
    u->saved_cfg.address = (uint16_t)spec->address;
    u->saved_cfg.sample_rate_hz = spec->sample_rate_hz;
    u->saved_cfg.full_scale_g = spec->full_scale_g;
    u->saved_cfg.window_samples = spec->window_samples;
    smamid_cal_identity(&u->saved_cal);
    u->saved_cal_valid = 0;
    unit_restart(u, t);
}

/* One sample of the sensor: paper eq. 1 in the specific-force convention,
 * thermal terms on bias and scale, white noise growing with rate and range,
 * 12-bit quantization and the rails. */
static void sense(struct sim_unit *u, double t, int16_t counts[3], int32_t *temp_mdegc)
{
    const struct unit_spec *s = u->spec;
    double pitch, roll, knock, f[3], temp = scenario_temperature(s, t), dt = temp - s->temp_ref_c;
    double sigma = s->noise_mg / 1000 * sqrt(u->cfg.sample_rate_hz / 40.0) *
                   (u->cfg.full_scale_g / 2.0);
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
        double bias = (s->bias_mg[i] + s->bias_tc_mg_per_c[i] * dt) / 1000;
        double a = (1 + scale) * f[i] + cross + bias + sigma * gauss(&u->rng) +
                   knock * gauss(&u->rng);
        long c = lround(a * range_sensitivity(u, i));

        if (saturate)
            c = a >= 0 ? 2047 : -2048;
        counts[i] = (int16_t)(c > 2047 ? 2047 : (c < -2048 ? -2048 : c));
    }
    *temp_mdegc = (int32_t)lround(temp * 1000);
}

static void close_window(struct sim_unit *u, double t)
{
    struct smamid_reg_window w;
    int i;

    memset(&w, 0, sizeof(w));
    w.seq = u->window.seq + 1;
    for (i = 0; i < 3; i++) {
        struct smamid_stats_result r;

        smamid_stats_get(&u->acc[i], &r);
        w.mean_ug[i] = r.mean_ug;
        w.std_ug_q8[i] = r.std_ug_q8;
        w.count = r.count;
    }
    w.temp_mdegc = (int32_t)(u->temp_sum_mdegc / (int64_t)w.count);
    w.flags = u->win_flags;
    if (scenario_fault(u->spec, FAULT_IMPLAUSIBLE, t) != NULL) {
        /* a broken or hostile unit: values its sensor cannot give */
        w.mean_ug[0] = 1073000000;
        w.std_ug_q8[1] = 0;
        w.temp_mdegc = INT32_MAX;
        w.count = UINT32_MAX;
    }
    w.end_uptime_ms = (uint32_t)llround((t - u->boot_t) * 1000);
    u->window = w;
    u->have_window = 1;
    u->triggered = 0;
    window_reset(u, t);
}

/* The firmware's work for one sample: libsmamid all the way. */
static void firmware_sample(struct sim_unit *u, double t)
{
    int16_t c16[3];
    int32_t counts[3], ug[3], temp;
    unsigned slot;
    int i;

    sense(u, t, c16, &temp);
    for (i = 0; i < 3; i++)
        counts[i] = c16[i];

    /* the raw ring: the newest sample overwrites the oldest */
    slot = (u->ring_head + u->ring_count) % SMAMID_RING_SAMPLES;
    if (u->ring_count == SMAMID_RING_SAMPLES) {
        slot = u->ring_head;
        u->ring_head = (u->ring_head + 1) % SMAMID_RING_SAMPLES;
    } else {
        u->ring_count++;
    }
    memcpy(u->ring[slot], c16, sizeof(c16));
    u->sample_seq++;
    u->last_temp_mdegc = temp;

    smamid_counts3_to_ug(u->conv, counts, ug);
    if (u->cal_valid) {
        int32_t cal[3];

        smamid_cal_apply(&u->prep, ug, cal);
        memcpy(ug, cal, sizeof(cal));
    }
    if (u->cfg.trigger_mode == 1 && !u->triggered) {
        /* acquire only once |a| departs from 1 g by more than the threshold */
        double n = sqrt((double)ug[0] * ug[0] + (double)ug[1] * ug[1] + (double)ug[2] * ug[2]);

        if (fabs(n - 1e6) <= u->cfg.trigger_threshold_mg * 1000.0)
            return;
        u->triggered = 1;
    }
    for (i = 0; i < 3; i++) {
        smamid_stats_add(&u->acc[i], ug[i]);
        if (counts[i] == 2047 || counts[i] == -2048)
            u->win_flags |= SMAMID_WIN_SATURATED;
    }
    if (u->cal_valid) {
        u->win_flags |= SMAMID_WIN_CALIBRATED;
        if (u->prep.flags & SMAMID_CAL_PREP_CLAMPED)
            u->win_flags |= SMAMID_WIN_TEMP_CLAMPED;
    }
    u->temp_sum_mdegc += temp;
    if (u->acc[0].count >= u->cfg.window_samples)
        close_window(u, t);
}

void unit_advance(struct sim_unit *u, double t)
{
    while (u->next_sample_t <= t) {
        double ts = u->next_sample_t;
        int i;

        for (i = 0; i < u->spec->nfault; i++) {
            const struct fault *f = &u->spec->fault[i];

            if (f->kind == FAULT_RESTART && !(u->restarts_done & (1u << i)) && ts >= f->start_s) {
                u->restarts_done |= 1u << i;
                unit_restart(u, ts);
            }
        }
        firmware_sample(u, ts);
        u->next_sample_t = ts + 1.0 / u->cfg.sample_rate_hz;
    }
}

static uint16_t status_bits(const struct sim_unit *u)
{
    uint16_t s = 0;

    if (u->cfg.trigger_mode == 0 || !u->triggered)
        s |= SMAMID_STATUS_SAMPLING;
    if (u->cal_valid)
        s |= SMAMID_STATUS_CAL_VALID;
    if (u->have_window && (u->window.flags & SMAMID_WIN_SATURATED))
        s |= SMAMID_STATUS_SATURATED;
    if (u->have_window && (u->window.flags & SMAMID_WIN_TEMP_CLAMPED))
        s |= SMAMID_STATUS_TEMP_CLAMPED;
    if (memcmp(&u->cfg, &u->saved_cfg, sizeof(u->cfg)) != 0 || u->cal_valid != u->saved_cal_valid)
        s |= SMAMID_STATUS_UNSAVED;
    if (u->triggered)
        s |= SMAMID_STATUS_TRIGGERED;
    if (!u->have_window)
        s |= SMAMID_STATUS_NO_WINDOW;
    return s;
}

static void encode_inputs(const struct sim_unit *u, double t, uint16_t *ireg)
{
    struct smamid_reg_identity id;
    struct smamid_reg_ring_header h;
    int16_t ring[SMAMID_RING_SAMPLES][3];
    unsigned i;

    memset(ireg, 0, SIM_IREG_SIZE * sizeof(*ireg));
    memset(&id, 0, sizeof(id));
    id.map_version = SMAMID_REG_MAP_VERSION;
    id.firmware_version = SIM_FIRMWARE_VERSION;
    id.status = status_bits(u);
    id.sample_rate_hz = u->cfg.sample_rate_hz;
    id.full_scale_g = u->cfg.full_scale_g;
    for (i = 0; i < 3; i++)
        id.sens_lsb_per_g[i] = (uint16_t)range_sensitivity(u, (int)i);
    id.uptime_s = (uint32_t)floor(t - u->boot_t);
    id.ring_samples = SMAMID_RING_SAMPLES;
    id.window_samples = u->cfg.window_samples;
    id.serial = u->spec->serial;
    smamid_reg_identity_encode(&id, ireg + SMAMID_IREG_IDENTITY, SMAMID_IREG_IDENTITY_COUNT);
    if (u->spec->map_version != 0) /* a unit of another firmware generation */
        ireg[SMAMID_IREG_IDENTITY + 1] = u->spec->map_version;
    smamid_reg_window_encode(&u->window, ireg + SMAMID_IREG_WINDOW, SMAMID_IREG_WINDOW_COUNT);

    for (i = 0; i < u->ring_count; i++)
        memcpy(ring[i], u->ring[(u->ring_head + i) % SMAMID_RING_SAMPLES], sizeof(ring[i]));
    h.count = (uint16_t)u->ring_count;
    h.first_seq = u->sample_seq - u->ring_count;
    h.temp_mdegc = u->last_temp_mdegc;
    smamid_reg_ring_encode(&h, (const int16_t(*)[3])ring, ireg + SMAMID_IREG_RING,
                           SMAMID_IREG_RING_COUNT);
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
    memset(hreg, 0, SIM_HREG_SIZE * sizeof(*hreg));
    smamid_reg_config_encode(&u->cfg, hreg + SMAMID_HREG_CONFIG, SMAMID_HREG_CONFIG_COUNT);
    memcpy(hreg + SMAMID_HREG_CAL, u->cal_regs, sizeof(u->cal_regs));
}

static int command(struct sim_unit *u, uint16_t cmd, double t, int *restart)
{
    uint8_t blob[SMAMID_CAL_BLOB_SIZE];
    struct smamid_cal cal;

    switch (cmd) {
    case SMAMID_CMD_SAVE:
        u->saved_cfg = u->cfg;
        u->saved_cal = u->cal;
        u->saved_cal_valid = u->cal_valid;
        return 0;
    case SMAMID_CMD_RESET_STATS:
        window_reset(u, t);
        return 0;
    case SMAMID_CMD_RESTART:
        *restart = 1;
        return 0;
    case SMAMID_CMD_APPLY_CAL:
        smamid_reg_cal_to_blob(u->cal_regs, SMAMID_HREG_CAL_COUNT, blob, sizeof(blob));
        if (smamid_cal_unpack(blob, sizeof(blob), &cal) != SMAMID_OK)
            return 3; /* a blob with a bad length, version or CRC */
        u->cal = cal;
        u->cal_valid = 1;
        window_reset(u, t);
        return 0;
    case SMAMID_CMD_CLEAR_CAL:
        u->cal_valid = 0;
        window_reset(u, t);
        return 0;
    default:
        return 3;
    }
}

int unit_write(struct sim_unit *u, unsigned addr, const uint16_t *vals, unsigned n, double t,
               int *restart)
{
    unsigned end = addr + n, i;

    *restart = 0;
    if (n == 0)
        return 3;
    if (addr >= SMAMID_HREG_CAL && end <= SMAMID_HREG_CAL + SMAMID_HREG_CAL_COUNT) {
        memcpy(u->cal_regs + (addr - SMAMID_HREG_CAL), vals, n * sizeof(*vals));
        return 0;
    }
    if (addr == SMAMID_HREG_COMMAND && n == 1)
        return command(u, vals[0], t, restart);
    if (end <= SMAMID_HREG_CONFIG + SMAMID_HREG_CONFIG_COUNT) {
        uint16_t regs[SMAMID_HREG_CONFIG_COUNT];
        struct smamid_reg_config c;
        int rate_changed;

        smamid_reg_config_encode(&u->cfg, regs, SMAMID_HREG_CONFIG_COUNT);
        for (i = 0; i < n; i++)
            regs[addr + i] = vals[i];
        if (smamid_reg_config_decode(regs, SMAMID_HREG_CONFIG_COUNT, &c) != SMAMID_OK)
            return 3;
        rate_changed = c.sample_rate_hz != u->cfg.sample_rate_hz ||
                       c.full_scale_g != u->cfg.full_scale_g ||
                       c.window_samples != u->cfg.window_samples ||
                       c.trigger_mode != u->cfg.trigger_mode;
        /* address and serial settings take effect at the next restart */
        u->cfg = c;
        if (rate_changed)
            firmware_configure(u, t);
        return 0;
    }
    return 2;
}
