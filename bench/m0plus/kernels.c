/* SPDX-License-Identifier: MIT */
/* Inputs as bench/smamid_bench.c makes them: 12-bit counts from one LCG,
 * three sensitivities, a calibration with cross-axis terms. The float twin of
 * each kernel is the same work as a firmware without libsmamid would write
 * it (float, newlib's libm); on the M0+ it runs on libgcc's soft float. */
#include "kernels.h"

#include <math.h>
#include <string.h>

#include "smamid/smamid.h"

#define UGON_PER_RAD_F 63661977.236758f /* 2e8/π */

static int32_t counts_in[M0_CALLS][3];
static int32_t ug_in[M0_CALLS][3];
static struct smamid_conv conv[3];
static struct smamid_cal_prep prep;
static const struct smamid_mount mount = {SMAMID_AXIS_Z, 1};
static float gain_f[3], cal_f[3][3], bias_f[3];

/* one unit's alarms: a change level and the velocity over the last hour of
 * results every 10 s (360 points), as bench/smamid_bench.c's */
#define ALARM_POINTS  360
#define ALARM_STEP_MS 10000
static struct smamid_unit_alarm_cfg alarm_cfg;
static struct smamid_unit_alarms alarms;
static struct smamid_series_point alarm_buf[ALARM_POINTS + 1];
static float ring_f[ALARM_POINTS][2];
static int ring_head;

static int32_t alarm_value(int32_t k)
{
    return k * 1389 + (int32_t)(counts_in[k % M0_CALLS][0] % 600);
}

void bench_calibration(struct smamid_cal *cal)
{
    int i;

    smamid_cal_identity(cal);
    for (i = 0; i < 3; i++) {
        cal->axis[i].bias_ug = 1000 * (i + 1);
        cal->axis[i].scale_ppb = 1000000;
    }
    cal->cross_q30[0][1] = -3607000;
    cal->cross_q30[0][2] = 9563000;
    cal->cross_q30[1][2] = -22907000;
    cal->flags = SMAMID_CAL_HAS_CROSS;
}

void bench_alarm_cfg(struct smamid_unit_alarm_cfg *cfg, uint32_t points, uint32_t step_ms)
{
    memset(cfg, 0, sizeof(*cfg));
    cfg->q[SMAMID_AQ_CHANGE_H1].nlevels = 1;
    cfg->q[SMAMID_AQ_CHANGE_H1].flags = SMAMID_ALARM_ABS;
    cfg->q[SMAMID_AQ_CHANGE_H1].level[0].raise = 300000;
    cfg->q[SMAMID_AQ_CHANGE_H1].level[0].clear = 270000;
    cfg->q[SMAMID_AQ_RATE] = cfg->q[SMAMID_AQ_CHANGE_H1];
    cfg->rate_window_ms = (points - 1) * step_ms;
    cfg->rate_min_span_ms = cfg->rate_window_ms / 2;
}

void m0_setup(void)
{
    static const uint16_t sens[3] = {1024, 1010, 1040};
    struct smamid_cal cal;
    uint32_t s = 1;
    int i, j;

    for (i = 0; i < 3; i++) {
        smamid_conv_init(&conv[i], sens[i]);
        gain_f[i] = 1e6f / (float)sens[i];
    }
    bench_calibration(&cal);
    smamid_cal_prepare(&cal, 20000, &prep);
    for (i = 0; i < 3; i++) {
        bias_f[i] = (float)prep.bias_ug[i];
        for (j = 0; j < 3; j++)
            cal_f[i][j] = (float)prep.gain_q30[i][j] / 1073741824.0f;
    }
    for (i = 0; i < M0_CALLS; i++) {
        for (j = 0; j < 3; j++) {
            s = s * 1664525u + 1013904223u;
            counts_in[i][j] = (int32_t)(s >> 20) - 2048;
        }
        smamid_counts3_to_ug(conv, counts_in[i], ug_in[i]);
    }
    {
        struct smamid_alarm_input in;

        bench_alarm_cfg(&alarm_cfg, ALARM_POINTS, ALARM_STEP_MS);
        smamid_unit_alarms_init(&alarms, &alarm_cfg, alarm_buf, ALARM_POINTS + 1, NULL, 0);
        memset(&in, 0, sizeof(in));
        in.online = in.have_change = 1;
        for (i = 0; i < ALARM_POINTS; i++) {
            in.time_ms = (int64_t)i * ALARM_STEP_MS;
            in.change_ugon[0] = alarm_value(i);
            smamid_unit_alarms_update(&alarms, &alarm_cfg, &in, NULL, SMAMID_AQ_COUNT);
            ring_f[i][0] = (float)(i * (ALARM_STEP_MS / 1000));
            ring_f[i][1] = (float)in.change_ugon[0];
        }
    }
}

static int32_t ugon_of(float rad)
{
    return (int32_t)lroundf(rad * UGON_PER_RAD_F);
}

static int32_t convert3_smamid(int32_t i)
{
    int32_t out[3];

    smamid_counts3_to_ug(conv, counts_in[i], out);
    return out[0] + out[1] + out[2];
}

static int32_t convert3_float(int32_t i)
{
    int32_t sum = 0, j;

    for (j = 0; j < 3; j++)
        sum += (int32_t)lroundf((float)counts_in[i][j] * gain_f[j]);
    return sum;
}

static int32_t calapply_smamid(int32_t i)
{
    int32_t out[3];

    smamid_cal_apply(&prep, ug_in[i], out);
    return out[0] + out[1] + out[2];
}

static void calapply_f(const float u[3], float a[3])
{
    int r;

    for (r = 0; r < 3; r++)
        a[r] = cal_f[r][0] * (u[0] - bias_f[0]) + cal_f[r][1] * (u[1] - bias_f[1]) +
               cal_f[r][2] * (u[2] - bias_f[2]);
}

static int32_t calapply_float(int32_t i)
{
    float u[3] = {(float)ug_in[i][0], (float)ug_in[i][1], (float)ug_in[i][2]}, a[3];

    calapply_f(u, a);
    return (int32_t)lroundf(a[0] + a[1] + a[2]);
}

static int32_t atan2_smamid(int32_t i)
{
    int32_t a = 0;

    smamid_atan2_ugon(ug_in[i][0], ug_in[i][2], &a);
    return a;
}

static int32_t atan2_float(int32_t i)
{
    return ugon_of(atan2f((float)ug_in[i][0], (float)ug_in[i][2]));
}

/* asin and acos take x / 2.048 g, so the ratio stays within ±1 */
static int32_t asin_smamid(int32_t i)
{
    int32_t a = 0;

    smamid_asin_ugon(ug_in[i][0], 2048000, &a);
    return a;
}

static int32_t asin_float(int32_t i)
{
    return ugon_of(asinf((float)ug_in[i][0] / 2048000.0f));
}

static int32_t acos_smamid(int32_t i)
{
    int32_t a = 0;

    smamid_acos_ugon(ug_in[i][0], 2048000, &a);
    return a;
}

static int32_t acos_float(int32_t i)
{
    return ugon_of(acosf((float)ug_in[i][0] / 2048000.0f));
}

/* One sample as a firmware takes it: three counts → µg → calibrated → one
 * tilt, the angle only (smamid_tilt_angle: no uncertainty). */
static int32_t sample(int32_t i, enum smamid_tilt_method method)
{
    int32_t ug[3], cal[3], a = 0;

    smamid_counts3_to_ug(conv, counts_in[i], ug);
    smamid_cal_apply(&prep, ug, cal);
    smamid_tilt_angle(&mount, method, cal, &a);
    return a;
}

static void sample_f(int32_t i, float a[3])
{
    float u[3];
    int j;

    for (j = 0; j < 3; j++)
        u[j] = (float)counts_in[i][j] * gain_f[j];
    calapply_f(u, a);
}

static int32_t sample_triaxial_smamid(int32_t i)
{
    return sample(i, SMAMID_TILT_PITCH);
}

static int32_t sample_triaxial_float(int32_t i)
{
    float a[3];

    sample_f(i, a);
    return ugon_of(atan2f(a[0], sqrtf(a[1] * a[1] + a[2] * a[2])));
}

static int32_t sample_biaxial_smamid(int32_t i)
{
    return sample(i, SMAMID_TILT_BI_H1);
}

static int32_t sample_biaxial_float(int32_t i)
{
    float a[3];

    sample_f(i, a);
    return ugon_of(atan2f(a[0], a[2]));
}

/* One more result into one unit's alarms (call i is result 360 + i): its
 * change level and its velocity refitted over the hour; returns the events
 * and the velocity. The float twin is the same least squares as a firmware
 * without libsmamid would write it: the ring refitted on every result. */
static int32_t alarm_smamid(int32_t i)
{
    struct smamid_alarm_input in;
    struct smamid_alarm_event ev[SMAMID_AQ_COUNT];
    int n;

    memset(&in, 0, sizeof(in));
    in.online = in.have_change = 1;
    in.time_ms = (int64_t)(ALARM_POINTS + i) * ALARM_STEP_MS;
    in.change_ugon[0] = alarm_value(ALARM_POINTS + i);
    n = smamid_unit_alarms_update(&alarms, &alarm_cfg, &in, ev, SMAMID_AQ_COUNT);
    return n * 1000000 + alarms.rate_fit.slope_per_h % 1000000;
}

int32_t bench_refit_f(float (*ring)[2], int n, int newest)
{
    float mt = 0, mv = 0, sxx = 0, sxy = 0, rss = 0, b;
    int k;

    for (k = 0; k < n; k++) {
        mt += ring[k][0];
        mv += ring[k][1];
    }
    mt /= (float)n;
    mv /= (float)n;
    for (k = 0; k < n; k++) {
        sxx += (ring[k][0] - mt) * (ring[k][0] - mt);
        sxy += (ring[k][0] - mt) * (ring[k][1] - mv);
    }
    b = sxy / sxx;
    for (k = 0; k < n; k++) {
        float r = ring[k][1] - mv - b * (ring[k][0] - mt);

        rss += r * r;
    }
    return (fabsf(b * 3600) >= 300000 || fabsf(ring[newest][1]) >= 300000) +
           (int32_t)sqrtf(rss / (float)(n - 2) / sxx);
}

static int32_t alarm_float(int32_t i)
{
    ring_f[ring_head][0] = (float)((ALARM_POINTS + i) * (ALARM_STEP_MS / 1000));
    ring_f[ring_head][1] = (float)alarm_value(ALARM_POINTS + i);
    i = ring_head;
    ring_head = (ring_head + 1) % ALARM_POINTS;
    return bench_refit_f(ring_f, ALARM_POINTS, i);
}

/* Not a figure: the bits of many results, hashed (FNV-1a), so that the M0+
 * is checked against the host on far more than the kernels' 200 inputs:
 * every count of a 12-bit part at three sensitivities, atan2 over a grid
 * of every quadrant and 18 magnitudes each way, asin and acos across ±1,
 * a calibration prepared at every degree from -45 to 90 °C (its divisions:
 * a loop on the M0+, the divider's on the host), a calibration applied with
 * any gains to inputs at and past its clamp (its products: halves on the
 * M0+, one multiply on the host), and a sample's every tilt method. i
 * picks the part. */
static uint32_t fnv(uint32_t h, int32_t v)
{
    int k;

    for (k = 0; k < 4; k++)
        h = (h ^ (((uint32_t)v >> (8 * k)) & 0xFFu)) * 16777619u;
    return h;
}

static int32_t golden_smamid(int32_t i)
{
    uint32_t h = 2166136261u;
    int32_t a = 0, c, k;

    switch (i) {
    case 0: /* convert */
        for (k = 0; k < 3; k++)
            for (c = -2048; c <= 2047; c++) {
                smamid_counts_to_ug(&conv[k], c, &a);
                h = fnv(h, a);
            }
        break;
    case 1: /* atan2: y, x from 1 to 2^31 - 1 in 18 steps of about ×3.5 (the
             * last one saturates rather than overflow) */
        for (k = 0; k < 18 * 18 * 4; k++) {
            int32_t m = k % 18, n = (k / 18) % 18, y = 1, x = 1, j;

            for (j = 0; j < m; j++)
                y = y < INT32_MAX / 4 ? y / 2 * 7 + 3 : INT32_MAX;
            for (j = 0; j < n; j++)
                x = x < INT32_MAX / 4 ? x / 2 * 7 + 5 : INT32_MAX;
            smamid_atan2_ugon(k & 1 ? -y : y, k & 2 ? -x : x, &a);
            h = fnv(h, a);
        }
        break;
    case 2: /* asin and acos across ±1, 2001 steps */
        for (c = -1000; c <= 1000; c++) {
            smamid_asin_ugon(c * 997 + (c & 7), 997003, &a);
            h = fnv(h, a);
            smamid_acos_ugon(c * 997 + (c & 7), 997003, &a);
            h = fnv(h, a);
        }
        break;
    case 3: { /* a calibration with temperature terms, prepared across its range */
        struct smamid_cal cal;
        struct smamid_cal_prep p;

        bench_calibration(&cal);
        cal.temp_min_mdegc = -40000;
        cal.temp_max_mdegc = 85000;
        for (k = 0; k < 3; k++) {
            cal.axis[k].bias_tc_ng_per_degc = 7001 * (k - 1) - 1234567;
            cal.axis[k].scale_tc_ppb_per_degc = -31 * k + 17;
        }
        for (c = -45; c <= 90; c++) {
            if (smamid_cal_prepare(&cal, c * 1000 + 7 * c, &p) != SMAMID_OK)
                p.flags = 0xFF;
            h = fnv(h, (int32_t)p.flags);
            for (k = 0; k < 3; k++) {
                h = fnv(h, p.bias_ug[k]);
                h = fnv(h, p.gain_q30[k][0]);
                h = fnv(h, p.gain_q30[k][1]);
                h = fnv(h, p.gain_q30[k][2]);
            }
        }
        break;
    }
    case 4: { /* calibration applied on the edges: any gain, inputs at and past the clamp */
        static const int32_t edge[] = {INT32_MIN, INT32_MAX, -(1 << 30), 1 << 30, 0,
                                       -1,        1,         65535,      -65536};
        struct smamid_cal_prep p;
        uint32_t s = 12345;
        int32_t raw[3], out[3];
        int j;

        memset(&p, 0, sizeof(p));
        for (c = 0; c < 3000; c++) {
            for (k = 0; k < 3; k++) {
                for (j = 0; j < 3; j++) {
                    s = s * 1664525u + 1013904223u;
                    p.gain_q30[k][j] = c % 7 == 0 ? edge[(s >> 8) % 9] : (int32_t)s;
                }
                s = s * 1664525u + 1013904223u;
                raw[k] = c % 5 == 0 ? edge[(s >> 8) % 9] : (int32_t)s >> (s & 15);
                p.bias_ug[k] = c % 3 == 0 ? (int32_t)(s << 7) >> 9 : 0;
            }
            smamid_cal_apply(&p, raw, out);
            h = fnv(h, out[0]);
            h = fnv(h, out[1]);
            h = fnv(h, out[2]);
        }
        break;
    }
    default: /* a sample's every tilt method, on every input */
        for (c = 0; c < M0_CALLS; c++)
            for (k = 0; k < SMAMID_TILT_METHOD_COUNT; k++) {
                int32_t cal[3];

                smamid_cal_apply(&prep, ug_in[c], cal);
                if (smamid_tilt_angle(&mount, (enum smamid_tilt_method)k, cal, &a) != SMAMID_OK)
                    a = -1;
                h = fnv(h, a);
            }
        break;
    }
    return (int32_t)(h >> 1);
}

/* clang-format off */
#define K(name, exact) {#name, name, exact}
/* clang-format on */
const struct m0_kernel m0_kernels[] = {
    K(convert3_smamid, 1),
    K(convert3_float, 0),
    K(calapply_smamid, 1),
    K(calapply_float, 0),
    K(atan2_smamid, 1),
    K(atan2_float, 0),
    K(asin_smamid, 1),
    K(asin_float, 0),
    K(acos_smamid, 1),
    K(acos_float, 0),
    K(sample_triaxial_smamid, 1),
    K(sample_triaxial_float, 0),
    K(sample_biaxial_smamid, 1),
    K(sample_biaxial_float, 0),
    K(alarm_smamid, 1),
    K(alarm_float, 0),
    K(golden_smamid, 2),
};
const int m0_nkernels = (int)(sizeof(m0_kernels) / sizeof(m0_kernels[0]));
