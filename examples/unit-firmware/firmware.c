/* SPDX-License-Identifier: MIT */
#include "firmware.h"

#include <string.h>

uint16_t fw_sensitivity(const struct fw_unit *u, int axis)
{
    /* 4096 counts over ±2 g or ±6 g: the ±2 g sensitivity scaled, rounded */
    uint32_t fs = u->cfg.full_scale_g ? u->cfg.full_scale_g : 2u;

    return (uint16_t)(((uint32_t)u->ident.sens_2g[axis] * 2u + fs / 2u) / fs);
}

uint16_t fw_address(const struct fw_unit *u)
{
    return u->address;
}

static void window_reset(struct fw_unit *u)
{
    int i;

    for (i = 0; i < 3; i++) {
        smamid_stats_reset(&u->acc[i]);
        smamid_stats_reset(&u->first[i]);
    }
    u->temp_sum_mdegc = 0;
    u->win_flags = 0;
    u->prep_due = u->cal_valid;
}

static void configure(struct fw_unit *u)
{
    int i;

    for (i = 0; i < 3; i++)
        smamid_conv_init(&u->conv[i], fw_sensitivity(u, i));
    u->ring_head = u->ring_count = 0;
    window_reset(u);
}

void fw_restart(struct fw_unit *u)
{
    u->cfg = u->saved_cfg;
    u->cal = u->saved_cal;
    u->cal_valid = u->saved_cal_valid;
    u->address = u->cfg.address;
    u->have_window = 0;
    memset(&u->window, 0, sizeof(u->window));
    u->sample_seq = 0;
    u->triggered = 0;
    configure(u);
}

void fw_init(struct fw_unit *u, const struct fw_identity *ident)
{
    memset(u, 0, sizeof(*u));
    u->ident = *ident;
    smamid_reg_config_default(&u->saved_cfg);
    u->saved_cfg.address = ident->address;
    u->saved_cfg.sample_rate_hz = ident->sample_rate_hz;
    u->saved_cfg.full_scale_g = ident->full_scale_g;
    u->saved_cfg.window_samples = ident->window_samples;
    smamid_cal_identity(&u->saved_cal);
    u->saved_cal_valid = 0;
    fw_restart(u);
}

static void close_window(struct fw_unit *u, uint32_t uptime_ms)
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
        if (smamid_stats_half_diff(&u->first[i], &u->acc[i], &w.half_diff_ug[i]) == SMAMID_OK)
            u->win_flags |= SMAMID_WIN_HALVES;
    }
    w.temp_mdegc = (int32_t)(u->temp_sum_mdegc / (int64_t)w.count);
    w.flags = u->win_flags;
    w.end_uptime_ms = uptime_ms;
    u->window = w;
    u->have_window = 1;
    u->triggered = 0;
    window_reset(u);
}

int fw_sample(struct fw_unit *u, const int16_t counts[3], int32_t temp_mdegc, uint32_t uptime_ms)
{
    int32_t c[3], ug[3];
    unsigned slot;
    int i;

    /* the raw ring: the newest sample overwrites the oldest */
    slot = (u->ring_head + u->ring_count) % SMAMID_RING_SAMPLES;
    if (u->ring_count == SMAMID_RING_SAMPLES) {
        slot = u->ring_head;
        u->ring_head = (u->ring_head + 1) % SMAMID_RING_SAMPLES;
    } else {
        u->ring_count++;
    }
    memcpy(u->ring[slot], counts, sizeof(u->ring[slot]));
    u->sample_seq++;
    u->last_temp_mdegc = temp_mdegc;

    for (i = 0; i < 3; i++)
        c[i] = counts[i];
    smamid_counts3_to_ug(u->conv, c, ug);
    if (u->prep_due) {
        /* once per window, at its temperature: the per-sample step is multiplies only */
        u->cal_valid = smamid_cal_prepare(&u->cal, temp_mdegc, &u->prep) == SMAMID_OK;
        u->prep_due = 0;
    }
    if (u->cal_valid) {
        int32_t cal[3];

        smamid_cal_apply(&u->prep, ug, cal);
        memcpy(ug, cal, sizeof(cal));
    }
    if (u->cfg.trigger_mode == 1 && !u->triggered) {
        /* acquire only once |a| departs from 1 g by more than the threshold */
        int32_t d;

        if (smamid_norm_departure_ug(ug, &d) != SMAMID_OK ||
            (d < 0 ? -(int64_t)d : d) <= (int64_t)u->cfg.trigger_threshold_mg * 1000)
            return 0;
        u->triggered = 1;
    }
    for (i = 0; i < 3; i++) {
        /* the first ⌊n/2⌋ samples again on their own: the halves' difference
         * tells a truth that moved inside the window from a still one */
        if (u->acc[i].count < u->cfg.window_samples / 2u)
            smamid_stats_add(&u->first[i], ug[i]);
        smamid_stats_add(&u->acc[i], ug[i]);
        if (counts[i] == 2047 || counts[i] == -2048)
            u->win_flags |= SMAMID_WIN_SATURATED;
    }
    if (u->cal_valid) {
        u->win_flags |= SMAMID_WIN_CALIBRATED;
        if (u->prep.flags & SMAMID_CAL_PREP_CLAMPED)
            u->win_flags |= SMAMID_WIN_TEMP_CLAMPED;
    }
    u->temp_sum_mdegc += temp_mdegc;
    if (u->acc[0].count < u->cfg.window_samples)
        return 0;
    close_window(u, uptime_ms);
    return 1;
}

static uint16_t status_bits(const struct fw_unit *u)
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

void fw_inputs(const struct fw_unit *u, uint32_t uptime_ms, uint16_t *ireg)
{
    struct smamid_reg_identity id;
    struct smamid_reg_ring_header h;
    int16_t ring[SMAMID_RING_SAMPLES][3];
    unsigned i;

    memset(ireg, 0, FW_IREG_SIZE * sizeof(*ireg));
    memset(&id, 0, sizeof(id));
    id.map_version = SMAMID_REG_MAP_VERSION;
    id.firmware_version = u->ident.firmware_version;
    id.status = status_bits(u);
    id.sample_rate_hz = u->cfg.sample_rate_hz;
    id.full_scale_g = u->cfg.full_scale_g;
    for (i = 0; i < 3; i++)
        id.sens_lsb_per_g[i] = fw_sensitivity(u, (int)i);
    id.uptime_s = uptime_ms / 1000u;
    id.ring_samples = SMAMID_RING_SAMPLES;
    id.window_samples = u->cfg.window_samples;
    id.serial = u->ident.serial;
    smamid_reg_identity_encode(&id, ireg + SMAMID_IREG_IDENTITY, SMAMID_IREG_IDENTITY_COUNT);
    smamid_reg_window_encode(&u->window, ireg + SMAMID_IREG_WINDOW, SMAMID_IREG_WINDOW_COUNT);

    for (i = 0; i < u->ring_count; i++)
        memcpy(ring[i], u->ring[(u->ring_head + i) % SMAMID_RING_SAMPLES], sizeof(ring[i]));
    h.count = (uint16_t)u->ring_count;
    h.first_seq = u->sample_seq - u->ring_count;
    h.temp_mdegc = u->last_temp_mdegc;
    smamid_reg_ring_encode(&h, (const int16_t(*)[3])ring, ireg + SMAMID_IREG_RING,
                           SMAMID_IREG_RING_COUNT);
}

void fw_holding(const struct fw_unit *u, uint16_t *hreg)
{
    memset(hreg, 0, FW_HREG_SIZE * sizeof(*hreg));
    smamid_reg_config_encode(&u->cfg, hreg + SMAMID_HREG_CONFIG, SMAMID_HREG_CONFIG_COUNT);
    memcpy(hreg + SMAMID_HREG_CAL, u->cal_regs, sizeof(u->cal_regs));
}

static int command(struct fw_unit *u, uint16_t cmd, int *restart)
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
        window_reset(u);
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
        window_reset(u);
        return 0;
    case SMAMID_CMD_CLEAR_CAL:
        u->cal_valid = 0;
        window_reset(u);
        return 0;
    default:
        return 3;
    }
}

int fw_write(struct fw_unit *u, unsigned addr, const uint16_t *vals, unsigned n, int *restart)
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
        return command(u, vals[0], restart);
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
            configure(u);
        return 0;
    }
    return 2;
}
