/* SPDX-License-Identifier: MIT */
/*
 * smamid-bench: accuracy figures, and kernels whose instruction counts
 * scripts/bench reads with valgrind --tool=callgrind (instruction counts are
 * repeatable; wall time on a shared machine is not).
 *
 *   smamid-bench            every figure: accuracy, then instructions per call
 *                           (it runs itself under valgrind --tool=callgrind)
 *   smamid-bench accuracy   one "name: value" line per accuracy figure
 *   smamid-bench kernels    runs every kernel KERNEL_CALLS times, for callgrind
 *
 * Each kernel_* function does the same work with libsmamid, with libm double
 * and with libm float, so their counts divide into ratios.
 */
#define _POSIX_C_SOURCE 200809L /* popen, mkstemp */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "m0plus/kernels.h"
#include "smamid/smamid.h"

#define KERNEL_CALLS 1000
#define UGON_PER_RAD (2e8L / 3.141592653589793238462643383279502884L)

#if defined(__GNUC__)
#define NOINLINE __attribute__((noinline))
#else
#define NOINLINE
#endif

static int32_t counts_in[KERNEL_CALLS][3];
static int32_t ug_in[KERNEL_CALLS][3];
static volatile int32_t sink_i;
static volatile double sink_d;
static volatile float sink_f;

static struct smamid_conv conv[3];
static struct smamid_cal_prep prep;
static const struct smamid_mount mount = {SMAMID_AXIS_Z, 1};
static double gain_d[3] = {1e6 / 1024.0, 1e6 / 1010.0, 1e6 / 1040.0};
static float gain_f[3] = {1e6f / 1024.0f, 1e6f / 1010.0f, 1e6f / 1040.0f};
static double cal_d[3][3], bias_d[3];
static float cal_f[3][3], bias_f[3];

static void setup(void)
{
    struct smamid_cal cal;
    unsigned s = 1;
    int i, j;

    smamid_conv_init(&conv[0], 1024);
    smamid_conv_init(&conv[1], 1010);
    smamid_conv_init(&conv[2], 1040);
    bench_calibration(&cal);
    smamid_cal_prepare(&cal, 20000, &prep);
    for (i = 0; i < 3; i++) {
        bias_d[i] = prep.bias_ug[i];
        bias_f[i] = (float)bias_d[i];
        for (j = 0; j < 3; j++) {
            cal_d[i][j] = prep.gain_q30[i][j] / 1073741824.0;
            cal_f[i][j] = (float)cal_d[i][j];
        }
    }
    for (i = 0; i < KERNEL_CALLS; i++) {
        for (j = 0; j < 3; j++) {
            s = s * 1664525u + 1013904223u;
            counts_in[i][j] = (int32_t)(s >> 20) - 2048;
        }
        smamid_counts3_to_ug(conv, counts_in[i], ug_in[i]);
    }
}

/* --- counts → µg, three axes ------------------------------------------------ */
static NOINLINE void kernel_convert3_smamid(void)
{
    int i;
    int32_t out[3];

    for (i = 0; i < KERNEL_CALLS; i++) {
        smamid_counts3_to_ug(conv, counts_in[i], out);
        sink_i = out[0] + out[1] + out[2];
    }
}

static NOINLINE void kernel_convert3_double(void)
{
    int i, j;

    for (i = 0; i < KERNEL_CALLS; i++) {
        int32_t sum = 0;

        for (j = 0; j < 3; j++)
            sum += (int32_t)lround(counts_in[i][j] * gain_d[j]);
        sink_i = sum;
    }
}

static NOINLINE void kernel_convert3_float(void)
{
    int i, j;

    for (i = 0; i < KERNEL_CALLS; i++) {
        int32_t sum = 0;

        for (j = 0; j < 3; j++)
            sum += (int32_t)lroundf((float)counts_in[i][j] * gain_f[j]);
        sink_i = sum;
    }
}

/* --- calibration apply (bias, scale, cross-axis) ---------------------------- */
static NOINLINE void kernel_calapply_smamid(void)
{
    int i;
    int32_t out[3];

    for (i = 0; i < KERNEL_CALLS; i++) {
        smamid_cal_apply(&prep, ug_in[i], out);
        sink_i = out[0] + out[1] + out[2];
    }
}

static NOINLINE void kernel_calapply_double(void)
{
    int i, r, c;

    for (i = 0; i < KERNEL_CALLS; i++) {
        double out = 0;

        for (r = 0; r < 3; r++)
            for (c = 0; c < 3; c++)
                out += cal_d[r][c] * (ug_in[i][c] - bias_d[c]);
        sink_d = out;
    }
}

static NOINLINE void kernel_calapply_float(void)
{
    int i, r, c;

    for (i = 0; i < KERNEL_CALLS; i++) {
        float out = 0;

        for (r = 0; r < 3; r++)
            for (c = 0; c < 3; c++)
                out += cal_f[r][c] * ((float)ug_in[i][c] - bias_f[c]);
        sink_f = out;
    }
}

/* --- angle functions ---------------------------------------------------------- */
#define ANGLE_KERNELS(name, smamid_call, double_call, float_call)                                  \
    static NOINLINE void kernel_##name##_smamid(void)                                              \
    {                                                                                              \
        int i;                                                                                     \
        int32_t a;                                                                                 \
        for (i = 0; i < KERNEL_CALLS; i++) {                                                       \
            const int32_t *v = ug_in[i];                                                           \
            smamid_call;                                                                           \
            sink_i = a;                                                                            \
        }                                                                                          \
    }                                                                                              \
    static NOINLINE void kernel_##name##_double(void)                                              \
    {                                                                                              \
        int i;                                                                                     \
        for (i = 0; i < KERNEL_CALLS; i++) {                                                       \
            const int32_t *v = ug_in[i];                                                           \
            sink_d = double_call;                                                                  \
        }                                                                                          \
    }                                                                                              \
    static NOINLINE void kernel_##name##_float(void)                                               \
    {                                                                                              \
        int i;                                                                                     \
        for (i = 0; i < KERNEL_CALLS; i++) {                                                       \
            const int32_t *v = ug_in[i];                                                           \
            sink_f = float_call;                                                                   \
        }                                                                                          \
    }

/* inputs: µg within ±2 g; asin/acos take x/2 g so the ratio stays in [−1, 1] */
ANGLE_KERNELS(atan2, smamid_atan2_ugon(v[0], v[2], &a), atan2((double)v[0], (double)v[2]),
              atan2f((float)v[0], (float)v[2]))
ANGLE_KERNELS(asin, smamid_asin_ugon(v[0], 2048000, &a), asin(v[0] / 2048000.0),
              asinf((float)v[0] / 2048000.0f))
ANGLE_KERNELS(acos, smamid_acos_ugon(v[0], 2048000, &a), acos(v[0] / 2048000.0),
              acosf((float)v[0] / 2048000.0f))

static NOINLINE void kernel_pitch_smamid(void)
{
    int i;
    int32_t a;
    struct smamid_acc3 acc = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};

    for (i = 0; i < KERNEL_CALLS; i++) {
        memcpy(acc.ug, ug_in[i], sizeof(acc.ug));
        smamid_tilt(&mount, SMAMID_TILT_PITCH, &acc, &a, NULL);
        sink_i = a;
    }
}

static double pitch_d(const int32_t *v)
{
    return atan2((double)v[0], sqrt((double)v[1] * v[1] + (double)v[2] * v[2]));
}

static float pitch_f(const int32_t *v)
{
    float y = (float)v[1], z = (float)v[2];

    return atan2f((float)v[0], sqrtf(y * y + z * z));
}

static NOINLINE void kernel_pitch_double(void)
{
    int i;

    for (i = 0; i < KERNEL_CALLS; i++)
        sink_d = pitch_d(ug_in[i]);
}

static NOINLINE void kernel_pitch_float(void)
{
    int i;

    for (i = 0; i < KERNEL_CALLS; i++)
        sink_f = pitch_f(ug_in[i]);
}

/* --- whole per-sample pipeline: counts → µg → calibration → pitch ----------- */
static NOINLINE void kernel_pipeline_smamid(void)
{
    int i;
    int32_t ug[3], a;
    struct smamid_acc3 acc = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};

    for (i = 0; i < KERNEL_CALLS; i++) {
        smamid_counts3_to_ug(conv, counts_in[i], ug);
        smamid_cal_apply(&prep, ug, acc.ug);
        smamid_tilt(&mount, SMAMID_TILT_PITCH, &acc, &a, NULL);
        sink_i = a;
    }
}

static NOINLINE void kernel_pipeline_double(void)
{
    int i, r, c;

    for (i = 0; i < KERNEL_CALLS; i++) {
        double u[3], a[3];

        for (c = 0; c < 3; c++)
            u[c] = counts_in[i][c] * gain_d[c] - bias_d[c];
        for (r = 0; r < 3; r++)
            a[r] = cal_d[r][0] * u[0] + cal_d[r][1] * u[1] + cal_d[r][2] * u[2];
        sink_d = atan2(a[0], sqrt(a[1] * a[1] + a[2] * a[2]));
    }
}

static NOINLINE void kernel_pipeline_float(void)
{
    int i, r, c;

    for (i = 0; i < KERNEL_CALLS; i++) {
        float u[3], a[3];

        for (c = 0; c < 3; c++)
            u[c] = (float)counts_in[i][c] * gain_f[c] - bias_f[c];
        for (r = 0; r < 3; r++)
            a[r] = cal_f[r][0] * u[0] + cal_f[r][1] * u[1] + cal_f[r][2] * u[2];
        sink_f = atan2f(a[0], sqrtf(a[1] * a[1] + a[2] * a[2]));
    }
}

/* --- one unit's alarms on one result ------------------------------------------- */
/* A change level alarm and the velocity over one hour of results every 10 s
 * (360 points, refitted on every result), against the same least squares
 * and threshold test in libm double and float. */
#define ALARM_POINTS 360
#define ALARM_STEP_MS 10000

static struct smamid_unit_alarm_cfg alarm_cfg;
static struct smamid_unit_alarms alarms;
static struct smamid_series_point alarm_buf[ALARM_POINTS + 1];
static double ring_d[ALARM_POINTS][2];
static float ring_f[ALARM_POINTS][2];

static void alarm_setup(void)
{
    struct smamid_alarm_input in;
    int i;

    bench_alarm_cfg(&alarm_cfg, ALARM_POINTS, ALARM_STEP_MS);
    smamid_unit_alarms_init(&alarms, &alarm_cfg, alarm_buf, ALARM_POINTS + 1, NULL, 0);
    memset(&in, 0, sizeof(in));
    in.online = in.have_change = 1;
    for (i = 0; i < ALARM_POINTS; i++) {
        in.time_ms = (int64_t)i * ALARM_STEP_MS;
        in.change_ugon[0] = i * 1389 + (int32_t)(counts_in[i][0] % 600);
        smamid_unit_alarms_update(&alarms, &alarm_cfg, &in, NULL, 0);
        ring_d[i][0] = ring_f[i][0] = (float)(in.time_ms / 1000);
        ring_d[i][1] = in.change_ugon[0];
        ring_f[i][1] = (float)in.change_ugon[0];
    }
}

static NOINLINE void kernel_alarm_smamid(void)
{
    struct smamid_alarm_input in;
    struct smamid_alarm_event ev[SMAMID_AQ_COUNT];
    int i;

    memset(&in, 0, sizeof(in));
    in.online = in.have_change = 1;
    for (i = 0; i < KERNEL_CALLS; i++) {
        in.time_ms = (int64_t)(ALARM_POINTS + i) * ALARM_STEP_MS;
        in.change_ugon[0] = (ALARM_POINTS + i) * 1389 + (int32_t)(counts_in[i][0] % 600);
        sink_i = smamid_unit_alarms_update(&alarms, &alarm_cfg, &in, ev, SMAMID_AQ_COUNT);
    }
}

/* The double twin: the same centred least squares with its residuals, and
 * both threshold tests. */
static NOINLINE void kernel_alarm_double(void)
{
    int i, k, head = 0;

    for (i = 0; i < KERNEL_CALLS; i++) {
        double mt = 0, mv = 0, sxx = 0, sxy = 0, rss = 0, b;

        ring_d[head][0] = (ALARM_POINTS + i) * 10.0;
        ring_d[head][1] = (ALARM_POINTS + i) * 1389.0 + counts_in[i][0] % 600;
        head = (head + 1) % ALARM_POINTS;
        for (k = 0; k < ALARM_POINTS; k++) {
            mt += ring_d[k][0];
            mv += ring_d[k][1];
        }
        mt /= ALARM_POINTS;
        mv /= ALARM_POINTS;
        for (k = 0; k < ALARM_POINTS; k++) {
            sxx += (ring_d[k][0] - mt) * (ring_d[k][0] - mt);
            sxy += (ring_d[k][0] - mt) * (ring_d[k][1] - mv);
        }
        b = sxy / sxx;
        for (k = 0; k < ALARM_POINTS; k++) {
            double r = ring_d[k][1] - mv - b * (ring_d[k][0] - mt);

            rss += r * r;
        }
        sink_d = sqrt(rss / (ALARM_POINTS - 2) / sxx);
        sink_i = fabs(b * 3600) >= 300000 || fabs(ring_d[(head + ALARM_POINTS - 1) % ALARM_POINTS][1]) >= 300000;
    }
}

static NOINLINE void kernel_alarm_float(void)
{
    int i, head = 0;

    for (i = 0; i < KERNEL_CALLS; i++) {
        ring_f[head][0] = (float)(ALARM_POINTS + i) * 10.0f;
        ring_f[head][1] = (float)((ALARM_POINTS + i) * 1389 + counts_in[i][0] % 600);
        sink_i = bench_refit_f(ring_f, ALARM_POINTS, head);
        head = (head + 1) % ALARM_POINTS;
    }
}

static void run_kernels(void)
{
    kernel_convert3_smamid();
    kernel_convert3_double();
    kernel_convert3_float();
    kernel_calapply_smamid();
    kernel_calapply_double();
    kernel_calapply_float();
    kernel_atan2_smamid();
    kernel_atan2_double();
    kernel_atan2_float();
    kernel_asin_smamid();
    kernel_asin_double();
    kernel_asin_float();
    kernel_acos_smamid();
    kernel_acos_double();
    kernel_acos_float();
    kernel_pitch_smamid();
    kernel_pitch_double();
    kernel_pitch_float();
    kernel_pipeline_smamid();
    kernel_pipeline_double();
    kernel_pipeline_float();
    kernel_alarm_smamid();
    kernel_alarm_double();
    kernel_alarm_float();
}

/* --- accuracy ------------------------------------------------------------------ */
static void accuracy(void)
{
    long double e_atan2 = 0, e_asin = 0, e_acos = 0, e_conv = 0;
    int32_t y, x, n, a;
    uint32_t sens;

    for (x = -2048; x <= 2047; x++)
        for (y = -2048; y <= 2047; y++) {
            long double r, e;

            if (x == 0 && y == 0)
                continue;
            smamid_atan2_ugon(y, x, &a);
            r = (y == 0 && x < 0) ? 2e8L : atan2l(y, x) * UGON_PER_RAD;
            e = fabsl(a - r);
            if (e > e_atan2)
                e_atan2 = e;
        }
    for (n = -1000000; n <= 1000000; n++) {
        long double r = n / 1e6L;

        smamid_asin_ugon(n, 1000000, &a);
        if (fabsl(a - asinl(r) * UGON_PER_RAD) > e_asin)
            e_asin = fabsl(a - asinl(r) * UGON_PER_RAD);
        smamid_acos_ugon(n, 1000000, &a);
        if (fabsl(a - acosl(r) * UGON_PER_RAD) > e_acos)
            e_acos = fabsl(a - acosl(r) * UGON_PER_RAD);
    }
    for (sens = 974; sens <= 1074; sens++) {
        struct smamid_conv c;

        smamid_conv_init(&c, sens);
        for (x = -2048; x <= 2047; x++) {
            smamid_counts_to_ug(&c, x, &a);
            if (fabsl(a - x * 1e6L / sens) > e_conv)
                e_conv = fabsl(a - x * 1e6L / sens);
        }
    }
    printf("atan2_max_err_ugon: %.3Lf\n", e_atan2);
    printf("asin_max_err_ugon: %.3Lf\n", e_asin);
    printf("acos_max_err_ugon: %.3Lf\n", e_acos);
    printf("counts_to_ug_max_err_ug: %.4Lf\n", e_conv);
}

/* Instructions per call of every kernel: run this program's kernels under
 * callgrind, read the inclusive counts back with callgrind_annotate, and print
 * each smamid kernel beside its libm double and float twins, with ratios. */
static int instructions(const char *self)
{
    static const char *const ops[] = {"convert3", "calapply", "atan2", "asin",
                                      "acos",     "pitch",    "pipeline", "alarm"};
    static const char *const kinds[] = {"smamid", "double", "float"};
    double ir[8][3] = {{0}};
    char out[] = "/tmp/smamid-bench.XXXXXX";
    char cmd[1024], line[1024];
    FILE *p;
    int fd = mkstemp(out), rc;
    size_t o, k;

    if (fd < 0) {
        perror("smamid-bench: mkstemp");
        return 1;
    }
    close(fd);
    snprintf(cmd, sizeof(cmd),
             "valgrind --tool=callgrind --callgrind-out-file=%s '%s' kernels >/dev/null 2>&1 && "
             "callgrind_annotate --inclusive=yes --threshold=100 %s 2>/dev/null",
             out, self, out);
    p = popen(cmd, "r");
    if (p == NULL) {
        perror("smamid-bench: popen");
        return 1;
    }
    while (fgets(line, sizeof(line), p) != NULL) {
        char *at = strstr(line, "kernel_"), *c, digits[64];
        size_t nd = 0;

        if (at == NULL)
            continue;
        for (c = line; c < at && nd + 1 < sizeof(digits); c++)
            if (*c >= '0' && *c <= '9')
                digits[nd++] = *c;
            else if (*c != ',' && nd > 0)
                break;
        digits[nd] = '\0';
        for (o = 0; o < 8; o++)
            for (k = 0; k < 3; k++) {
                char name[64];

                snprintf(name, sizeof(name), "kernel_%s_%s", ops[o], kinds[k]);
                if (strncmp(at, name, strlen(name)) == 0 &&
                    (at[strlen(name)] == ' ' || at[strlen(name)] == '\n' ||
                     at[strlen(name)] == '\'' || at[strlen(name)] == '('))
                    ir[o][k] = strtod(digits, NULL) / KERNEL_CALLS;
            }
    }
    rc = pclose(p);
    remove(out);
    if (rc != 0 || ir[0][0] == 0) {
        fprintf(stderr, "smamid-bench: valgrind --tool=callgrind did not run\n");
        return 1;
    }
    for (o = 0; o < 8; o++) {
        printf("instr_per_call_%s_smamid: %.0f\n", ops[o], ir[o][0]);
        printf("instr_per_call_%s_libm_double: %.0f\n", ops[o], ir[o][1]);
        printf("instr_per_call_%s_libm_float: %.0f\n", ops[o], ir[o][2]);
        if (ir[o][1] > 0)
            printf("ratio_%s_smamid_over_double: %.2f\n", ops[o], ir[o][0] / ir[o][1]);
        if (ir[o][2] > 0)
            printf("ratio_%s_smamid_over_float: %.2f\n", ops[o], ir[o][0] / ir[o][2]);
    }
    return 0;
}

int main(int argc, char **argv)
{
    setup();
    alarm_setup();
    if (argc == 1) {
        accuracy();
        return instructions(argv[0]);
    }
    if (argc == 2 && strcmp(argv[1], "accuracy") == 0) {
        accuracy();
        return 0;
    }
    if (argc == 2 && strcmp(argv[1], "kernels") == 0) {
        run_kernels();
        printf("kernel_calls: %d\n", KERNEL_CALLS);
        return 0;
    }
    fprintf(stderr, "usage: smamid-bench [accuracy|kernels]\n");
    return 2;
}
