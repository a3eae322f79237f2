/* SPDX-License-Identifier: MIT */
/*
 * The paper's variometric test, simulated in memory (D'Urso & Barbati,
 * section 3): three units on a theodolite, zenith angle 300 → 284 gon in
 * 1 gon steps, 40 Hz, ±2 g, 12-bit, 1024 LSb/g, bias and scale about 1e-3,
 * noise 1e-4 g. libsmamid detects the plateaus, averages them and computes
 * the angle of each plateau against the first by every method; the output is
 * the table of the paper's figures 9 (x axis), 11 (z axis) and 12 (bi-axial),
 * plus the tri-axial pitch, with residuals and the mean deviation per method.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "smamid/smamid.h"

#define RATE_HZ 40
#define STILL_S 12     /* each plateau */
#define TURN_S 3       /* turning the theodolite, with a knock */
#define STEPS 17       /* 300, 299, ..., 284 gon */
#define UNITS 3
#define MAX_SAMPLES (STEPS * (STILL_S + TURN_S) * RATE_HZ)
#define PI 3.14159265358979323846

static uint64_t rng = 0x9E3779B97F4A7C15u;

static double uniform(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return ((double)(rng >> 11) + 0.5) / 9007199254740992.0;
}

static double gauss(void)
{
    return sqrt(-2 * log(uniform())) * cos(2 * PI * uniform());
}

struct unit {
    int id;
    double bias_g[3], scale[3], noise_g;
};

/* One sample of the unit at tilt alpha (rad, about y): the error model of
 * paper eq. 1 in the specific-force convention, then 12-bit quantization. */
static void sample(const struct unit *u, double alpha, double shake, int32_t counts[3])
{
    double a[3] = {sin(alpha), 0, cos(alpha)};
    int i;

    for (i = 0; i < 3; i++) {
        double m = (1 + u->scale[i]) * a[i] + u->bias_g[i] + u->noise_g * gauss() + shake * gauss();
        long c = lround(m * 1024);

        counts[i] = (int32_t)(c > 2047 ? 2047 : (c < -2048 ? -2048 : c));
    }
}

static const enum smamid_tilt_method methods[] = {SMAMID_TILT_UNI_H1, SMAMID_TILT_UNI_V,
                                                  SMAMID_TILT_BI_H1, SMAMID_TILT_PITCH};
static const char *const method_names[] = {"x (eq.6)", "z (eq.8)", "bi-axial (eq.9)",
                                           "tri-axial pitch"};
#define NMETHODS 4

/* One axis of a plateau as the library estimates it, given the part's noise. */
static void est(const struct smamid_conv *conv, const struct smamid_stats_result *r, double noise_g,
                struct smamid_acc3 *acc, int axis)
{
    struct smamid_mean_est e;

    smamid_mean_estimate(conv, r->mean_ug, r->std_ug_q8, r->count,
                         (uint32_t)lround(noise_g * 1e6 * 256), &e);
    acc->ug[axis] = e.mean_ug;
    acc->sigma_ug_q8[axis] = e.sigma_ug_q8;
    acc->flat_ug_q8[axis] = e.flat_ug_q8;
}

int main(void)
{
    static const struct unit units[UNITS] = {
        {28, {0.0012, -0.0008, 0.0015}, {0.0011, 0.0009, -0.0010}, 1e-4},
        {29, {-0.0010, 0.0011, -0.0009}, {0.0008, -0.0012, 0.0012}, 1e-4},
        {30, {0.0009, 0.0013, 0.0011}, {-0.0009, 0.0010, 0.0009}, 1e-4},
    };
    static int32_t ug[MAX_SAMPLES][3];
    static int32_t ring[41][3];
    static struct smamid_static_interval iv[64];
    const struct smamid_mount mount = {SMAMID_AXIS_Z, 1};
    double sum_dev[NMETHODS] = {0}, max_dev[NMETHODS] = {0};
    int n_dev[NMETHODS] = {0};
    int u, k, m;

    printf("smamid %s: the paper's variometric test, simulated (3 units, 300 -> 284 gon)\n\n",
           SMAMID_VERSION_STRING);
    for (u = 0; u < UNITS; u++) {
        struct smamid_conv conv;
        struct smamid_static_cfg cfg = {41, 0, 200, 20};
        size_t n = 0, count;
        int step, i, a;

        smamid_conv_init(&conv, 1024);
        for (step = 0; step < STEPS; step++) {
            double alpha = step * PI / 200; /* zenith 300 − step gon → tilt of step gon */

            for (i = 0; i < (STILL_S + TURN_S) * RATE_HZ; i++, n++) {
                int32_t c[3];
                double t = (double)i / RATE_HZ, shake = 0, al = alpha;

                if (t >= STILL_S) {
                    /* turning to the next step, with a knock at the start */
                    double f = (t - STILL_S) / TURN_S;

                    al = alpha + f * PI / 200;
                    shake = t < STILL_S + 0.5 ? 0.05 : 0.002;
                }
                sample(&units[u], al, shake, c);
                smamid_counts3_to_ug((const struct smamid_conv[3]){conv, conv, conv}, c, ug[n]);
            }
        }
        /* The paper's noise (1e-4 g) is a tenth of one LSb (0.98 mg), so a
         * still plateau's variance is set by where it sits between two codes:
         * from 0 to LSb²/4 per axis. An absolute limit of (1 mg)² on the
         * norm keeps every plateau and still rejects the turns (5 mg a second). */
        cfg.threshold_q16 = (uint64_t)1000000 << 16;
        if (smamid_static_find((const int32_t(*)[3])ug, n, &cfg, ring, 41, iv, 64, &count) != 0 ||
            count != STEPS) {
            fprintf(stderr, "unit %d: found %zu plateaus, expected %d\n", units[u].id, count,
                    STEPS);
            return 1;
        }

        printf("FU %d: %zu plateaus found\n", units[u].id, count);
        printf("  zenith  imposed |");
        for (m = 0; m < NMETHODS; m++)
            printf(" %16s  resid |", method_names[m]);
        printf("\n");
        for (k = 1; k < (int)count; k++) {
            struct smamid_acc3 r0, rk;

            for (a = 0; a < 3; a++) {
                /* a tenth of a count of noise cannot dither the converter:
                 * a plateau's mean sits on one or two codes. With the part's
                 * noise known the library de-quantizes it and its σ holds
                 * (std/√n alone said ±0.0000) */
                est(&conv, &iv[0].axis[a], units[u].noise_g, &r0, a);
                est(&conv, &iv[k].axis[a], units[u].noise_g, &rk, a);
            }
            printf("  %4d   %6.3f   |", 300 - k, (double)k);
            for (m = 0; m < NMETHODS; m++) {
                int32_t d;
                uint32_t s;
                /* the paper's offset method for its three; angle change for pitch */
                enum smamid_ref_mode mode =
                    methods[m] == SMAMID_TILT_PITCH ? SMAMID_REF_ANGLE : SMAMID_REF_OFFSET;

                if (smamid_tilt_change(&mount, methods[m], mode, &r0, &rk, &d, &s) != 0) {
                    printf(" %16s  %5s |", "-", "-");
                    continue;
                }
                {
                    double gon = d / 1e6, res = gon - k;

                    printf(" %8.4f ±%6.4f %6.3f |", gon, s / 1e6, res);
                    sum_dev[m] += fabs(res);
                    if (fabs(res) > max_dev[m])
                        max_dev[m] = fabs(res);
                    n_dev[m]++;
                }
            }
            printf("\n");
        }
        printf("\n");
    }
    printf(
        "± is the sigma of the noise and the rounding (the means de-quantized with the\n"
        "part's 0.1 mg); the residuals are mostly the units' uncalibrated scale (1e-3 of the\n"
        "change) and bias, which no sigma of noise shows (docs/calibration.md, Uncertainty).\n\n");
    printf("mean |deviation| over the three units (paper: x 0.05 gon, bi-axial 0.08 gon;\n"
           "z sees nothing below 5-6 gon):\n");
    for (m = 0; m < NMETHODS; m++)
        printf("  %-16s mean %.4f gon  max %.4f gon  (%d angles)\n", method_names[m],
               sum_dev[m] / n_dev[m], max_dev[m], n_dev[m]);
    return 0;
}
