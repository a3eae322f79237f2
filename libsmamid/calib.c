/* SPDX-License-Identifier: MIT */
#include "smamid/calib.h"

#include "internal.h"
#include "smamid/crc.h"
#include "smamid/error.h"

#define G_UG INT64_C(1000000)
#define PPB INT64_C(1000000000)
#define SCALE_MIN_PPB (-500000000) /* 1 + s ≥ 0.5: the gain stays below 2 */
#define SCALE_MAX_PPB 1000000000
#define CROSS_DIAG_MIN (SMAMID_Q30_ONE / 2)
#define CROSS_DIAG_MAX (SMAMID_Q30_ONE + SMAMID_Q30_ONE / 2)
#define CROSS_OFF_MAX (SMAMID_Q30_ONE / 4)
#define KNOWN_FLAGS (SMAMID_CAL_HAS_CROSS | SMAMID_CAL_HAS_THERMAL)

int smamid_cal_identity(struct smamid_cal *ret_cal)
{
    struct smamid_cal c = {0};
    int i;

    if (ret_cal == NULL)
        return SMAMID_ENULL;
    for (i = 0; i < 3; i++)
        c.cross_q30[i][i] = SMAMID_Q30_ONE;
    c.temp_min_mdegc = -SMAMID_CAL_TEMP_LIMIT_MDEGC;
    c.temp_max_mdegc = SMAMID_CAL_TEMP_LIMIT_MDEGC;
    *ret_cal = c;
    return SMAMID_OK;
}

static int temp_ok(int32_t t)
{
    return t >= -SMAMID_CAL_TEMP_LIMIT_MDEGC && t <= SMAMID_CAL_TEMP_LIMIT_MDEGC;
}

int smamid_cal_check(const struct smamid_cal *cal)
{
    int i, j;

    if (cal == NULL)
        return SMAMID_ENULL;
    if ((cal->flags & ~(uint32_t)KNOWN_FLAGS) != 0)
        return SMAMID_EINVAL;
    if (!temp_ok(cal->ref_temp_mdegc) || !temp_ok(cal->temp_min_mdegc) ||
        !temp_ok(cal->temp_max_mdegc) || cal->temp_min_mdegc > cal->temp_max_mdegc)
        return SMAMID_EINVAL;
    for (i = 0; i < 3; i++) {
        if (cal->axis[i].scale_ppb <= SCALE_MIN_PPB || cal->axis[i].scale_ppb >= SCALE_MAX_PPB)
            return SMAMID_EINVAL;
        for (j = 0; j < 3; j++) {
            int32_t m = cal->cross_q30[i][j];

            if (i == j ? (m <= CROSS_DIAG_MIN || m >= CROSS_DIAG_MAX)
                       : (m <= -CROSS_OFF_MAX || m >= CROSS_OFF_MAX))
                return SMAMID_EINVAL;
        }
    }
    return SMAMID_OK;
}

static int32_t sat32(int64_t v)
{
    if (v > INT32_MAX)
        return INT32_MAX;
    if (v < INT32_MIN)
        return INT32_MIN;
    return (int32_t)v;
}

int smamid_cal_prepare(const struct smamid_cal *cal, int32_t temp_mdegc,
                       struct smamid_cal_prep *ret_prep)
{
    struct smamid_cal_prep p;
    int64_t s[3];
    int32_t dt;
    int32_t t = temp_mdegc;
    int i, j, diagonal = 1;
    int rc;

    if (ret_prep == NULL)
        return SMAMID_ENULL;
    rc = smamid_cal_check(cal);
    if (rc != SMAMID_OK)
        return rc;

    p.flags = 0;
    if (t < cal->temp_min_mdegc) {
        t = cal->temp_min_mdegc;
        p.flags |= SMAMID_CAL_PREP_CLAMPED;
    } else if (t > cal->temp_max_mdegc) {
        t = cal->temp_max_mdegc;
        p.flags |= SMAMID_CAL_PREP_CLAMPED;
    }
    dt = t - cal->ref_temp_mdegc; /* both checked within ±2·10^5 m°C */

    for (i = 0; i < 3; i++) {
        const struct smamid_cal_axis *ax = &cal->axis[i];

        /* ng/°C · m°C = 1e-6 µg; the exact 32 × 32-bit products (no libgcc
         * 64-bit multiply on the M0+) */
        p.bias_ug[i] = sat32(
            ax->bias_ug + smamid__div_round(smamid__smul32(ax->bias_tc_ng_per_degc, dt), 1000000));
        s[i] =
            ax->scale_ppb + smamid__div_round(smamid__smul32(ax->scale_tc_ppb_per_degc, dt), 1000);
        if (s[i] <= SCALE_MIN_PPB || s[i] >= SCALE_MAX_PPB)
            return SMAMID_EINVAL;
    }
    for (i = 0; i < 3; i++) {
        int64_t row = 0;

        for (j = 0; j < 3; j++) {
            /* |M| < 2^31 and 10^9 < 2^30: the product fits 64 bits */
            int64_t g =
                smamid__div_round(smamid__smul32(cal->cross_q30[i][j], (int32_t)PPB), PPB + s[j]);

            if (g > INT32_MAX || g < INT32_MIN)
                return SMAMID_EINVAL;
            p.gain_q30[i][j] = (int32_t)g;
            row += g < 0 ? -g : g;
            if (i != j && g != 0)
                diagonal = 0;
        }
        /* Σ|g| ≤ 4 with inputs clamped to ±2^30 µg keeps apply() within 2^62. */
        if (row > (INT64_C(4) << 30))
            return SMAMID_EINVAL;
    }
    if (diagonal)
        p.flags |= SMAMID_CAL_PREP_DIAGONAL;
    *ret_prep = p;
    return SMAMID_OK;
}

/* round(v / 2^30), halves upwards, with a portable floor shift. */
static int32_t round_q30(int64_t v)
{
    int64_t w = v + (INT64_C(1) << 29);
    int64_t q = w >= 0 ? (int64_t)((uint64_t)w >> 30) : ~(int64_t)((uint64_t)~w >> 30);

    return sat32(q);
}

int smamid_cal_apply(const struct smamid_cal_prep *prep, const int32_t raw_ug[3],
                     int32_t ret_ug[3])
{
    int32_t d[3];
    int32_t out[3];
    int i;

    if (prep == NULL || raw_ug == NULL || ret_ug == NULL)
        return SMAMID_ENULL;
    for (i = 0; i < 3; i++) {
        /* raw − bias clamped to ±2^30 in 32-bit arithmetic (a 64-bit
         * subtraction and compare cost twice as much on the M0+): the
         * difference wraps only when the signs differ and it has the
         * bias's sign, and then it is beyond ±2^31 */
        const int32_t r = raw_ug[i], b = prep->bias_ug[i], lim = INT32_C(1) << 30;
        uint32_t u = (uint32_t)r - (uint32_t)b;
        int32_t v = u <= INT32_MAX ? (int32_t)u : -(int32_t)~u - 1;

        if ((r < 0) != (b < 0) && (v < 0) == (b < 0))
            v = r < 0 ? -lim : lim;
        d[i] = v > lim ? lim : (v < -lim ? -lim : v);
    }
    for (i = 0; i < 3; i++) {
        const int32_t *g = prep->gain_q30[i];

        /* without cross-axis terms only the diagonal is multiplied */
        out[i] = round_q30(prep->flags & SMAMID_CAL_PREP_DIAGONAL
                               ? smamid__smul32(d[i], g[i])
                               : smamid__smul32(d[0], g[0]) + smamid__smul32(d[1], g[1]) +
                                     smamid__smul32(d[2], g[2]));
    }
    for (i = 0; i < 3; i++)
        ret_ug[i] = out[i];
    return SMAMID_OK;
}

/* --- binary form ---------------------------------------------------------- */

static void put16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static void put32(uint8_t *p, uint32_t v)
{
    put16(p, (uint16_t)v);
    put16(p + 2, (uint16_t)(v >> 16));
}

static uint16_t get16(const uint8_t *p)
{
    return (uint16_t)(p[0] | (p[1] << 8));
}

static uint32_t get32(const uint8_t *p)
{
    return get16(p) | ((uint32_t)get16(p + 2) << 16);
}

/* Two's complement without implementation-defined conversions. */
static int32_t s32(uint32_t v)
{
    return v <= INT32_MAX ? (int32_t)v : -(int32_t)(~v) - 1;
}

#define OFF_VERSION 0
#define OFF_LENGTH 2
#define OFF_FLAGS 4
#define OFF_TEMPS 8
#define OFF_AXES 20
#define OFF_CROSS 68
#define OFF_CRC 104

int smamid_cal_pack(const struct smamid_cal *cal, uint8_t *buf, size_t len)
{
    uint8_t b[SMAMID_CAL_BLOB_SIZE];
    int i, j, rc;

    if (cal == NULL || buf == NULL)
        return SMAMID_ENULL;
    if (len < SMAMID_CAL_BLOB_SIZE)
        return SMAMID_ENOSPACE;
    rc = smamid_cal_check(cal);
    if (rc != SMAMID_OK)
        return rc;

    b[OFF_VERSION] = SMAMID_CAL_BLOB_VERSION;
    b[OFF_VERSION + 1] = 0;
    put16(b + OFF_LENGTH, SMAMID_CAL_BLOB_SIZE);
    put32(b + OFF_FLAGS, cal->flags);
    put32(b + OFF_TEMPS, (uint32_t)cal->ref_temp_mdegc);
    put32(b + OFF_TEMPS + 4, (uint32_t)cal->temp_min_mdegc);
    put32(b + OFF_TEMPS + 8, (uint32_t)cal->temp_max_mdegc);
    for (i = 0; i < 3; i++) {
        uint8_t *p = b + OFF_AXES + 16 * i;

        put32(p, (uint32_t)cal->axis[i].bias_ug);
        put32(p + 4, (uint32_t)cal->axis[i].scale_ppb);
        put32(p + 8, (uint32_t)cal->axis[i].bias_tc_ng_per_degc);
        put32(p + 12, (uint32_t)cal->axis[i].scale_tc_ppb_per_degc);
        for (j = 0; j < 3; j++)
            put32(b + OFF_CROSS + 4 * (3 * i + j), (uint32_t)cal->cross_q30[i][j]);
    }
    put32(b + OFF_CRC, smamid_crc32(b, OFF_CRC));
    for (i = 0; i < (int)SMAMID_CAL_BLOB_SIZE; i++)
        buf[i] = b[i];
    return SMAMID_OK;
}

int smamid_cal_unpack(const uint8_t *buf, size_t len, struct smamid_cal *ret_cal)
{
    struct smamid_cal c;
    int i, j, rc;

    if (buf == NULL || ret_cal == NULL)
        return SMAMID_ENULL;
    if (len != SMAMID_CAL_BLOB_SIZE)
        return SMAMID_EBLOB_LENGTH;
    if (buf[OFF_VERSION] != SMAMID_CAL_BLOB_VERSION)
        return SMAMID_EBLOB_VERSION;
    if (get16(buf + OFF_LENGTH) != SMAMID_CAL_BLOB_SIZE)
        return SMAMID_EBLOB_LENGTH;
    if (get32(buf + OFF_CRC) != smamid_crc32(buf, OFF_CRC))
        return SMAMID_EBLOB_CRC;

    c.flags = get32(buf + OFF_FLAGS);
    c.ref_temp_mdegc = s32(get32(buf + OFF_TEMPS));
    c.temp_min_mdegc = s32(get32(buf + OFF_TEMPS + 4));
    c.temp_max_mdegc = s32(get32(buf + OFF_TEMPS + 8));
    for (i = 0; i < 3; i++) {
        const uint8_t *p = buf + OFF_AXES + 16 * i;

        c.axis[i].bias_ug = s32(get32(p));
        c.axis[i].scale_ppb = s32(get32(p + 4));
        c.axis[i].bias_tc_ng_per_degc = s32(get32(p + 8));
        c.axis[i].scale_tc_ppb_per_degc = s32(get32(p + 12));
        for (j = 0; j < 3; j++)
            c.cross_q30[i][j] = s32(get32(buf + OFF_CROSS + 4 * (3 * i + j)));
    }
    rc = smamid_cal_check(&c);
    if (rc != SMAMID_OK)
        return rc;
    *ret_cal = c;
    return SMAMID_OK;
}

/* --- six-position test ------------------------------------------------------ */

int smamid_sixpos_solve(const struct smamid_stats up[3], const struct smamid_stats down[3],
                        enum smamid_sixpos_convention conv, const uint32_t step_ug_q8[3],
                        struct smamid_sixpos_result *ret)
{
    struct smamid_sixpos_result r;
    const int64_t half_g_q16 = (G_UG / 2) << 16;
    const int64_t two_g_q16 = (2 * G_UG) << 16;
    int i;

    if (up == NULL || down == NULL || ret == NULL)
        return SMAMID_ENULL;
    if (conv != SMAMID_SIXPOS_SPECIFIC_FORCE && conv != SMAMID_SIXPOS_PAPER)
        return SMAMID_EINVAL;

    for (i = 0; i < 3; i++) {
        int64_t mu, md, span;
        uint64_t vu, vd, nu = up[i].count, nd = down[i].count, pooled;
        struct smamid_xf sigma;

        if (nu < 2 || nd < 2)
            return SMAMID_ETOOFEW;
        smamid__stats_moments(&up[i], &mu, &vu);
        smamid__stats_moments(&down[i], &md, &vd);

        /* The sign convention decides which face reads +1 g. */
        if (conv == SMAMID_SIXPOS_SPECIFIC_FORCE) {
            if (mu < half_g_q16 || md > -half_g_q16)
                return SMAMID_EWRONGFACE;
            span = mu - md;
        } else {
            if (mu > -half_g_q16 || md < half_g_q16)
                return SMAMID_EWRONGFACE;
            span = md - mu;
        }
        /* eq. 3 */
        r.bias_ug[i] = (int32_t)smamid__round_shift(mu + md, 17);
        r.scale_ppb[i] = (int32_t)smamid__muldiv(span - two_g_q16, PPB, two_g_q16);

        /* eq. 4: the residuals about each face's model value are the samples
         * about the face means; pooled with nu + nd − 2 degrees of freedom. */
        if (vu == UINT64_MAX || vd == UINT64_MAX) {
            pooled = UINT64_MAX;
        } else {
            struct smamid_u128 a = smamid__u128_mul64(vu, nu - 1u);
            struct smamid_u128 b = smamid__u128_mul64(vd, nd - 1u);
            struct smamid_u128 q = smamid__u128_div64(smamid__u128_add(a, b), nu + nd - 2u, NULL);

            pooled = q.hi != 0 ? UINT64_MAX : q.lo;
        }
        {
            uint64_t sd = smamid__isqrt64(pooled);

            r.noise_ug_q8[i] = sd > UINT32_MAX ? UINT32_MAX : (uint32_t)sd;
        }
        /* σ_b = √(σ_up² + σ_dn²)/2, σ_s = √(σ_up² + σ_dn²)/(2g), each face's
         * mean with its own rounding (smamid_sem_quantized: a face whose noise
         * cannot dither the converter is off by up to half a count, however
         * long it is held) */
        {
            uint32_t su, sd2, step = step_ug_q8 != NULL ? step_ug_q8[i] : 0u;
            struct smamid_xf a, b;

            smamid_sem_quantized(r.noise_ug_q8[i], (uint32_t)nu, step, &su);
            smamid_sem_quantized(r.noise_ug_q8[i], (uint32_t)nd, step, &sd2);
            a = smamid__xf_from_u64(su);
            b = smamid__xf_from_u64(sd2);
            sigma = smamid__xf_sqrt(smamid__xf_add(smamid__xf_mul(a, a), smamid__xf_mul(b, b)));
        }
        r.bias_sigma_ug_q8[i] = smamid__xf_to_u32(smamid__xf_shl(sigma, -1));
        /* (σ_q8 / 256) · 10^9 / (2 · 10^6) = σ_q8 · 500 / 256 */
        r.scale_sigma_ppb[i] =
            smamid__xf_to_u32(smamid__xf_shl(smamid__xf_mul(sigma, smamid__xf_from_u64(500)), -8));
    }
    *ret = r;
    return SMAMID_OK;
}

int smamid_sixpos_to_cal(const struct smamid_sixpos_result *res, int32_t temp_mdegc,
                         struct smamid_cal *ret_cal)
{
    struct smamid_cal c;
    int i, rc;

    if (res == NULL || ret_cal == NULL)
        return SMAMID_ENULL;
    if (!temp_ok(temp_mdegc))
        return SMAMID_EINVAL;
    smamid_cal_identity(&c);
    for (i = 0; i < 3; i++) {
        c.axis[i].bias_ug = res->bias_ug[i];
        c.axis[i].scale_ppb = res->scale_ppb[i];
    }
    c.ref_temp_mdegc = temp_mdegc;
    c.temp_min_mdegc = temp_mdegc;
    c.temp_max_mdegc = temp_mdegc;
    rc = smamid_cal_check(&c);
    if (rc != SMAMID_OK)
        return rc;
    *ret_cal = c;
    return SMAMID_OK;
}

/* --- thermal fit ------------------------------------------------------------ */

/* Least-squares line y = ȳ + slope · (T − T̄): returns slope · per_unit (rounded)
 * and the value at t_ref. */
static void fit_line(const int32_t *t, const int32_t *y, size_t n, int64_t per_unit,
                     int64_t t_ref, int64_t *ret_slope, int64_t *ret_at_ref)
{
    int64_t st = 0, sy = 0, stt = 0, sty = 0, sxx, sxy, nn = (int64_t)n;
    size_t k;

    for (k = 0; k < n; k++) {
        st += t[k];
        sy += y[k];
        stt += (int64_t)t[k] * t[k];
        sty += (int64_t)t[k] * y[k];
    }
    /* n ≤ 32, |t| ≤ 2·10^5, |y| < 2^31: every term stays below 2^58 */
    sxx = nn * stt - st * st;
    sxy = nn * sty - st * sy;
    assert(sxx > 0);
    *ret_slope = smamid__muldiv(sxy, per_unit, sxx);
    /* ȳ + slope · (t_ref − T̄), with |t_ref − T̄| ≤ ½ m°C */
    *ret_at_ref = smamid__div_round(sy, nn) +
                  smamid__muldiv(*ret_slope, nn * t_ref - st, nn * per_unit);
}

int smamid_thermal_fit(const struct smamid_cal *cals, const int32_t *temps_mdegc, size_t n,
                       struct smamid_cal *ret_cal)
{
    struct smamid_cal c;
    int32_t yb[SMAMID_THERMAL_MAX_POINTS], ys[SMAMID_THERMAL_MAX_POINTS];
    int64_t tsum = 0, t_ref;
    int32_t tmin, tmax;
    size_t k;
    int i, rc;

    if (cals == NULL || temps_mdegc == NULL || ret_cal == NULL)
        return SMAMID_ENULL;
    if (n < 2)
        return SMAMID_ETOOFEW;
    if (n > SMAMID_THERMAL_MAX_POINTS)
        return SMAMID_EINVAL;
    tmin = tmax = temps_mdegc[0];
    for (k = 0; k < n; k++) {
        if (!temp_ok(temps_mdegc[k]))
            return SMAMID_EINVAL;
        rc = smamid_cal_check(&cals[k]);
        if (rc != SMAMID_OK)
            return rc;
        tsum += temps_mdegc[k];
        if (temps_mdegc[k] < tmin)
            tmin = temps_mdegc[k];
        if (temps_mdegc[k] > tmax)
            tmax = temps_mdegc[k];
    }
    if (tmin == tmax)
        return SMAMID_EDEGENERATE;
    t_ref = smamid__div_round(tsum, (int64_t)n);

    c = cals[0];
    for (i = 0; i < 3; i++) {
        int64_t slope, at_ref;

        for (k = 0; k < n; k++) {
            yb[k] = cals[k].axis[i].bias_ug;
            ys[k] = cals[k].axis[i].scale_ppb;
        }
        /* µg per m°C → ng per °C is × 10^6; ppb per m°C → ppb per °C is × 10^3 */
        fit_line(temps_mdegc, yb, n, 1000000, t_ref, &slope, &at_ref);
        if (slope > INT32_MAX || slope < INT32_MIN || at_ref > INT32_MAX || at_ref < INT32_MIN)
            return SMAMID_EINVAL;
        c.axis[i].bias_tc_ng_per_degc = (int32_t)slope;
        c.axis[i].bias_ug = (int32_t)at_ref;
        fit_line(temps_mdegc, ys, n, 1000, t_ref, &slope, &at_ref);
        if (slope > INT32_MAX || slope < INT32_MIN || at_ref > INT32_MAX || at_ref < INT32_MIN)
            return SMAMID_EINVAL;
        c.axis[i].scale_tc_ppb_per_degc = (int32_t)slope;
        c.axis[i].scale_ppb = (int32_t)at_ref;
    }
    c.ref_temp_mdegc = (int32_t)t_ref;
    c.temp_min_mdegc = tmin;
    c.temp_max_mdegc = tmax;
    c.flags |= SMAMID_CAL_HAS_THERMAL;
    rc = smamid_cal_check(&c);
    if (rc != SMAMID_OK)
        return rc;
    *ret_cal = c;
    return SMAMID_OK;
}
