/* SPDX-License-Identifier: MIT */
#include "smamid/regmap.h"

#include "smamid/calib.h"
#include "smamid/error.h"

static void put32(uint16_t *r, uint32_t v)
{
    r[0] = (uint16_t)(v >> 16);
    r[1] = (uint16_t)v;
}

static uint32_t get32(const uint16_t *r)
{
    return ((uint32_t)r[0] << 16) | r[1];
}

/* Two's complement without implementation-defined conversions. */
static int32_t s32(uint32_t v)
{
    return v <= INT32_MAX ? (int32_t)v : -(int32_t)(~v) - 1;
}

static void zero(uint16_t *r, size_t n)
{
    size_t i;

    for (i = 0; i < n; i++)
        r[i] = 0;
}

int smamid_reg_identity_encode(const struct smamid_reg_identity *id, uint16_t *regs, size_t n)
{
    int i;

    if (id == NULL || regs == NULL)
        return SMAMID_ENULL;
    if (n < SMAMID_IREG_IDENTITY_COUNT)
        return SMAMID_ENOSPACE;
    zero(regs, SMAMID_IREG_IDENTITY_COUNT);
    regs[0] = SMAMID_REG_MAGIC;
    regs[1] = id->map_version;
    regs[2] = id->firmware_version;
    regs[3] = id->status;
    regs[4] = id->sample_rate_hz;
    regs[5] = id->full_scale_g;
    for (i = 0; i < 3; i++)
        regs[6 + i] = id->sens_lsb_per_g[i];
    put32(regs + 9, id->uptime_s);
    regs[11] = id->ring_samples;
    regs[12] = id->window_samples;
    put32(regs + 13, id->serial);
    return SMAMID_OK;
}

int smamid_reg_identity_decode(const uint16_t *regs, size_t n, struct smamid_reg_identity *ret)
{
    struct smamid_reg_identity id;
    int i;

    if (regs == NULL || ret == NULL)
        return SMAMID_ENULL;
    if (n < SMAMID_IREG_IDENTITY_COUNT)
        return SMAMID_ENOSPACE;
    if (regs[0] != SMAMID_REG_MAGIC)
        return SMAMID_EMAGIC;
    if (regs[1] < SMAMID_REG_MAP_VERSION_MIN || regs[1] > SMAMID_REG_MAP_VERSION)
        return SMAMID_EMAPVERSION;
    id.map_version = regs[1];
    id.firmware_version = regs[2];
    id.status = regs[3];
    id.sample_rate_hz = regs[4];
    id.full_scale_g = regs[5];
    for (i = 0; i < 3; i++)
        id.sens_lsb_per_g[i] = regs[6 + i];
    id.uptime_s = get32(regs + 9);
    id.ring_samples = regs[11];
    id.window_samples = regs[12];
    id.serial = get32(regs + 13);
    *ret = id;
    return SMAMID_OK;
}

int smamid_reg_window_encode(const struct smamid_reg_window *w, uint16_t *regs, size_t n)
{
    int i;

    if (w == NULL || regs == NULL)
        return SMAMID_ENULL;
    if (n < SMAMID_IREG_WINDOW_COUNT)
        return SMAMID_ENOSPACE;
    zero(regs, SMAMID_IREG_WINDOW_COUNT);
    put32(regs, w->seq);
    for (i = 0; i < 3; i++) {
        put32(regs + 2 + 2 * i, (uint32_t)w->mean_ug[i]);
        put32(regs + 8 + 2 * i, w->std_ug_q8[i]);
    }
    put32(regs + 14, w->count);
    put32(regs + 16, (uint32_t)w->temp_mdegc);
    put32(regs + 18, w->flags);
    put32(regs + 20, w->end_uptime_ms);
    for (i = 0; i < 3; i++)
        put32(regs + 22 + 2 * i, (uint32_t)w->half_diff_ug[i]);
    return SMAMID_OK;
}

int smamid_reg_window_decode(const uint16_t *regs, size_t n, struct smamid_reg_window *ret)
{
    struct smamid_reg_window w;
    int i;

    if (regs == NULL || ret == NULL)
        return SMAMID_ENULL;
    if (n < SMAMID_IREG_WINDOW_COUNT_V1)
        return SMAMID_ENOSPACE;
    w.seq = get32(regs);
    for (i = 0; i < 3; i++) {
        w.mean_ug[i] = s32(get32(regs + 2 + 2 * i));
        w.std_ug_q8[i] = get32(regs + 8 + 2 * i);
    }
    w.count = get32(regs + 14);
    w.temp_mdegc = s32(get32(regs + 16));
    w.flags = (uint16_t)get32(regs + 18);
    w.end_uptime_ms = get32(regs + 20);
    for (i = 0; i < 3; i++)
        w.half_diff_ug[i] = n >= SMAMID_IREG_WINDOW_COUNT ? s32(get32(regs + 22 + 2 * i)) : 0;
    if (n < SMAMID_IREG_WINDOW_COUNT)
        w.flags &= (uint16_t)~SMAMID_WIN_HALVES;
    *ret = w;
    return SMAMID_OK;
}

int smamid_reg_ring_encode(const struct smamid_reg_ring_header *h, const int16_t (*samples)[3],
                           uint16_t *regs, size_t n)
{
    unsigned i, a;

    if (h == NULL || samples == NULL || regs == NULL)
        return SMAMID_ENULL;
    if (n < SMAMID_IREG_RING_COUNT)
        return SMAMID_ENOSPACE;
    if (h->count > SMAMID_RING_SAMPLES)
        return SMAMID_EINVAL;
    zero(regs, SMAMID_IREG_RING_COUNT);
    put32(regs, h->first_seq);
    regs[2] = h->count;
    put32(regs + 3, (uint32_t)h->temp_mdegc);
    for (i = 0; i < h->count; i++)
        for (a = 0; a < 3; a++)
            regs[SMAMID_IREG_RING_HEADER + 3 * i + a] = (uint16_t)samples[i][a];
    return SMAMID_OK;
}

int smamid_reg_ring_decode(const uint16_t *regs, size_t n, struct smamid_reg_ring_header *ret_h,
                           int16_t (*ret_samples)[3])
{
    struct smamid_reg_ring_header h;
    unsigned i, a;

    if (regs == NULL || ret_h == NULL || ret_samples == NULL)
        return SMAMID_ENULL;
    if (n < SMAMID_IREG_RING_COUNT)
        return SMAMID_ENOSPACE;
    h.first_seq = get32(regs);
    h.count = regs[2];
    h.temp_mdegc = s32(get32(regs + 3));
    if (h.count > SMAMID_RING_SAMPLES)
        return SMAMID_EINVAL;
    for (i = 0; i < h.count; i++)
        for (a = 0; a < 3; a++) {
            uint16_t v = regs[SMAMID_IREG_RING_HEADER + 3 * i + a];

            ret_samples[i][a] = (int16_t)(v >= 0x8000u ? (int32_t)v - 65536 : (int32_t)v);
        }
    *ret_h = h;
    return SMAMID_OK;
}

int smamid_reg_config_check(const struct smamid_reg_config *c)
{
    static const uint16_t bauds[] = {12, 24, 48, 96, 192, 384, 576, 1152};
    unsigned i;
    int baud_ok = 0;

    if (c == NULL)
        return SMAMID_ENULL;
    for (i = 0; i < sizeof(bauds) / sizeof(bauds[0]); i++)
        if (c->baud_div100 == bauds[i])
            baud_ok = 1;
    if (c->address < 1 || c->address > 247 || !baud_ok || c->parity > 2 ||
        (c->sample_rate_hz != 40 && c->sample_rate_hz != 160 && c->sample_rate_hz != 640) ||
        (c->full_scale_g != 2 && c->full_scale_g != 6) || c->window_samples < 2 ||
        c->trigger_mode > 1 || c->trigger_threshold_mg < 1 || c->trigger_threshold_mg > 6000 ||
        c->reserved != 0)
        return SMAMID_EINVAL;
    return SMAMID_OK;
}

int smamid_reg_config_encode(const struct smamid_reg_config *c, uint16_t *regs, size_t n)
{
    int rc;

    if (c == NULL || regs == NULL)
        return SMAMID_ENULL;
    if (n < SMAMID_HREG_CONFIG_COUNT)
        return SMAMID_ENOSPACE;
    rc = smamid_reg_config_check(c);
    if (rc != SMAMID_OK)
        return rc;
    regs[0] = c->address;
    regs[1] = c->baud_div100;
    regs[2] = c->parity;
    regs[3] = c->sample_rate_hz;
    regs[4] = c->full_scale_g;
    regs[5] = c->window_samples;
    regs[6] = c->trigger_mode;
    regs[7] = c->trigger_threshold_mg;
    regs[8] = c->reserved;
    return SMAMID_OK;
}

int smamid_reg_config_decode(const uint16_t *regs, size_t n, struct smamid_reg_config *ret)
{
    struct smamid_reg_config c;
    int rc;

    if (regs == NULL || ret == NULL)
        return SMAMID_ENULL;
    if (n < SMAMID_HREG_CONFIG_COUNT)
        return SMAMID_ENOSPACE;
    c.address = regs[0];
    c.baud_div100 = regs[1];
    c.parity = regs[2];
    c.sample_rate_hz = regs[3];
    c.full_scale_g = regs[4];
    c.window_samples = regs[5];
    c.trigger_mode = regs[6];
    c.trigger_threshold_mg = regs[7];
    c.reserved = regs[8];
    rc = smamid_reg_config_check(&c);
    if (rc != SMAMID_OK)
        return rc;
    *ret = c;
    return SMAMID_OK;
}

int smamid_reg_config_default(struct smamid_reg_config *ret)
{
    const struct smamid_reg_config c = {1, 192, 2, 40, 2, 40, 0, 50, 0};

    if (ret == NULL)
        return SMAMID_ENULL;
    *ret = c;
    return SMAMID_OK;
}

int smamid_reg_cal_from_blob(const uint8_t *blob, size_t len, uint16_t *regs, size_t n)
{
    unsigned i;

    if (blob == NULL || regs == NULL)
        return SMAMID_ENULL;
    if (len < SMAMID_CAL_BLOB_SIZE || n < SMAMID_HREG_CAL_COUNT)
        return SMAMID_ENOSPACE;
    for (i = 0; i < SMAMID_HREG_CAL_COUNT; i++)
        regs[i] = (uint16_t)((blob[2 * i] << 8) | blob[2 * i + 1]);
    return SMAMID_OK;
}

int smamid_reg_cal_to_blob(const uint16_t *regs, size_t n, uint8_t *blob, size_t len)
{
    unsigned i;

    if (blob == NULL || regs == NULL)
        return SMAMID_ENULL;
    if (len < SMAMID_CAL_BLOB_SIZE || n < SMAMID_HREG_CAL_COUNT)
        return SMAMID_ENOSPACE;
    for (i = 0; i < SMAMID_HREG_CAL_COUNT; i++) {
        blob[2 * i] = (uint8_t)(regs[i] >> 8);
        blob[2 * i + 1] = (uint8_t)regs[i];
    }
    return SMAMID_OK;
}
