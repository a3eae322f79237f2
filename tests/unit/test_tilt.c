/* SPDX-License-Identifier: MIT */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <cmocka.h>

#include "mc.h"
#include "smamid/error.h"
#include "smamid/tilt.h"

#define PI_L 3.141592653589793238462643383279502884L
#define UGON_PER_RAD (2e8L / PI_L)

static const struct smamid_mount level_z = {SMAMID_AXIS_Z, 1};

/* Long-double reference of every method, in the mount frame (h1, h2, v). */
static long double ref_angle(enum smamid_tilt_method m, const long double f[3])
{
    long double h1 = f[0], h2 = f[1], v = f[2], g = 1e6L;

    switch (m) {
    case SMAMID_TILT_UNI_H1:
        return asinl(h1 / g);
    case SMAMID_TILT_UNI_H2:
        return asinl(h2 / g);
    case SMAMID_TILT_UNI_V:
        return h1 < 0 ? -acosl(v / g) : acosl(v / g);
    case SMAMID_TILT_BI_H1:
        return atan2l(h1, v);
    case SMAMID_TILT_BI_H2:
        return atan2l(h2, v);
    case SMAMID_TILT_PITCH:
        return atan2l(h1, sqrtl(h2 * h2 + v * v));
    case SMAMID_TILT_TRI_H2:
        return atan2l(h2, sqrtl(h1 * h1 + v * v));
    case SMAMID_TILT_INCLINATION:
        return atan2l(sqrtl(h1 * h1 + h2 * h2), v);
    default:
        return NAN;
    }
}

/* First-order uncertainty by central differences of the reference: an
 * independent check of the closed forms inside the library. */
static long double ref_sigma(enum smamid_tilt_method m, const long double f[3],
                             const long double s[3])
{
    long double var = 0;
    int i;

    for (i = 0; i < 3; i++) {
        long double p[3] = {f[0], f[1], f[2]}, q[3] = {f[0], f[1], f[2]}, d;
        const long double h = 0.01L; /* µg */

        p[i] += h;
        q[i] -= h;
        d = (ref_angle(m, p) - ref_angle(m, q)) / (2 * h);
        var += d * d * s[i] * s[i];
    }
    return sqrtl(var) * UGON_PER_RAD;
}

static void frame_of(const struct smamid_mount *mt, const int32_t ug[3], long double f[3])
{
    unsigned va = mt->vertical_axis;
    long double s = mt->vertical_sign;

    f[0] = ug[(va + 1) % 3];
    f[1] = s * ug[(va + 2) % 3];
    f[2] = s * ug[va];
}

static void check_all_methods(const struct smamid_mount *mt, const struct smamid_acc3 *acc)
{
    long double f[3], s[3];
    int m;

    frame_of(mt, acc->ug, f);
    {
        unsigned va = mt->vertical_axis;

        s[0] = acc->sigma_ug_q8[(va + 1) % 3] / 256.0L;
        s[1] = acc->sigma_ug_q8[(va + 2) % 3] / 256.0L;
        s[2] = acc->sigma_ug_q8[va] / 256.0L;
    }
    for (m = 0; m < SMAMID_TILT_METHOD_COUNT; m++) {
        int32_t a;
        uint32_t sg;
        long double r = ref_angle((enum smamid_tilt_method)m, f);
        int rc = smamid_tilt(mt, (enum smamid_tilt_method)m, acc, &a, &sg);

        if (isnan(r)) {
            assert_int_equal(rc, SMAMID_EDOMAIN);
            continue;
        }
        assert_int_equal(rc, SMAMID_OK);
        if (fabsl(a - r * UGON_PER_RAD) > 2.0L)
            fail_msg("method %d: %d vs %.2Lf ugon", m, a, r * UGON_PER_RAD);
        {
            long double rs = ref_sigma((enum smamid_tilt_method)m, f, s);

            if (rs < 1e9L && fabsl(sg - rs) > 0.01L * rs + 1)
                fail_msg("method %d sigma: %u vs %.1Lf ugon", m, sg, rs);
        }
    }
}

static void test_tilt_every_method_against_long_double(void **state)
{
    uint32_t seed = 5;
    int k;

    (void)state;
    for (k = 0; k < 3000; k++) {
        struct smamid_acc3 acc = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
        long double th, ph;
        int i;

        seed = seed * 1664525u + 1013904223u;
        th = (seed / 4294967296.0L) * PI_L; /* inclination 0..180° */
        seed = seed * 1664525u + 1013904223u;
        ph = (seed / 4294967296.0L) * 2 * PI_L;
        acc.ug[0] = (int32_t)lroundl(1e6L * sinl(th) * cosl(ph));
        acc.ug[1] = (int32_t)lroundl(1e6L * sinl(th) * sinl(ph));
        acc.ug[2] = (int32_t)lroundl(1e6L * cosl(th));
        for (i = 0; i < 3; i++)
            acc.sigma_ug_q8[i] = (uint32_t)(256 * (5 + i * 3)); /* 5, 8, 11 µg */
        check_all_methods(&level_z, &acc);
    }
}

/* A flat error through the propagation: on one axis alone (σ = h/√3, all
 * of it flat) an angle's error is flat over ±|w|h, and 95 % of it lies
 * within 0.95 |w| h: the σ reported is that over 1.96. Two equal flat axes
 * through the bi-axial atan2 at 50 gon give a triangle, whose 95 % lies
 * within 1.902 σ (the σ reported is 2.5 % less: the factor is that of a flat plus a
 * Gaussian error of the same kurtosis, 1.857 σ). */
static void test_tilt_flat_error_95(void **state)
{
    const long double w = 1 / sqrtl(1e12L - 300000.0L * 300000.0L); /* d asin(a/g)/da */
    struct smamid_acc3 one = {{300000, 0, 953939}, {0, 0, 0}, {0, 0, 0}};
    struct smamid_acc3 two = {{707107, 0, 707107}, {0, 0, 0}, {0, 0, 0}};
    const uint32_t h = 256 * 500; /* ±500 µg */
    int32_t a;
    uint32_t sg, plain;
    long double want;

    (void)state;
    one.sigma_ug_q8[0] = (uint32_t)lroundl(h / sqrtl(3));
    assert_int_equal(smamid_tilt(&level_z, SMAMID_TILT_UNI_H1, &one, &a, &plain), 0);
    one.flat_ug_q8[0] = h;
    assert_int_equal(smamid_tilt(&level_z, SMAMID_TILT_UNI_H1, &one, &a, &sg), 0);
    want = 0.95L * w * 500 * UGON_PER_RAD / 1.959964L;
    assert_true(fabsl(sg - want) < 0.002L * want);
    assert_true(plain > sg); /* the RMS alone: 100 % within 2σ */

    two.sigma_ug_q8[0] = two.sigma_ug_q8[2] = (uint32_t)lroundl(h / sqrtl(3));
    two.flat_ug_q8[0] = two.flat_ug_q8[2] = h;
    assert_int_equal(smamid_tilt(&level_z, SMAMID_TILT_BI_H1, &two, &a, &sg), 0);
    /* |w| = 1/√2 µg⁻¹ per axis at 1 g: σ_rms = √2 · (500/√3) / 10^6 / √2 rad */
    want = 1.902L * (500 / sqrtl(3)) / 1e6L * UGON_PER_RAD / 1.959964L;
    if (fabsl(sg - want) > 0.03L * want)
        fail_msg("bi-axial: %u ugon, want %.1Lf", sg, want);
}

static void test_tilt_mounts_see_the_same_attitude(void **state)
{
    /* A unit tilted 10 gon about its h1 axis, fixed in each of the six ways:
     * in the mount frame the vector is the same, so every angle is too. */
    static const struct smamid_mount mounts[] = {
        {SMAMID_AXIS_Z, 1}, {SMAMID_AXIS_Z, -1}, {SMAMID_AXIS_X, 1},
        {SMAMID_AXIS_X, -1}, {SMAMID_AXIS_Y, 1}, {SMAMID_AXIS_Y, -1},
    };
    const int32_t frame[3] = {156434, 0, 987688}; /* sin, cos of 10 gon, in µg */
    size_t k;

    (void)state;
    for (k = 0; k < sizeof(mounts) / sizeof(mounts[0]); k++) {
        const struct smamid_mount *mt = &mounts[k];
        unsigned va = mt->vertical_axis;
        struct smamid_acc3 acc = {{0, 0, 0}, {256, 256, 256}, {0, 0, 0}};
        int32_t a;

        acc.ug[(va + 1) % 3] = frame[0];
        acc.ug[(va + 2) % 3] = mt->vertical_sign * frame[1];
        acc.ug[va] = mt->vertical_sign * frame[2];
        assert_int_equal(smamid_tilt(mt, SMAMID_TILT_BI_H1, &acc, &a, NULL), 0);
        assert_true(9999000 <= a && a <= 10001000);
        check_all_methods(mt, &acc);
    }
}

static void test_tilt_auto_picks_smallest_uncertainty(void **state)
{
    /* Near level the z axis sees nothing (the paper: nothing below 5-6 gon)
     * and the x axis is best; near 100 gon it is the other way round. */
    struct smamid_acc3 level = {{15620, 0, 999878}, {2560, 2560, 2560}, {0, 0, 0}};
    struct smamid_acc3 steep = {{999878, 0, 15620}, {2560, 2560, 2560}, {0, 0, 0}};
    enum smamid_tilt_method m;
    int32_t a;
    uint32_t s, s_each;
    int k;

    (void)state;
    assert_int_equal(smamid_tilt_auto(&level_z, SMAMID_TILT_ABOUT_H1, &level, &m, &a, &s), 0);
    assert_true(m == SMAMID_TILT_UNI_H1 || m == SMAMID_TILT_BI_H1 || m == SMAMID_TILT_PITCH);
    for (k = 0; k < SMAMID_TILT_METHOD_COUNT; k++) {
        if (k == SMAMID_TILT_UNI_H2 || k == SMAMID_TILT_BI_H2 || k == SMAMID_TILT_TRI_H2 ||
            k == SMAMID_TILT_INCLINATION)
            continue;
        assert_int_equal(smamid_tilt(&level_z, (enum smamid_tilt_method)k, &level, &a, &s_each), 0);
        assert_true(s <= s_each);
    }
    assert_int_equal(smamid_tilt(&level_z, SMAMID_TILT_UNI_V, &level, &a, &s_each), 0);
    assert_true(s_each > 50 * s); /* acos near level is useless */

    assert_int_equal(smamid_tilt_auto(&level_z, SMAMID_TILT_ABOUT_H1, &steep, &m, &a, &s), 0);
    assert_true(m != SMAMID_TILT_UNI_H1);
    /* 100 gon − asin(0.01562) = 99.0056 gon */
    assert_true(fabsl(a - atan2l(999878, 15620) * UGON_PER_RAD) < 1000);
    assert_int_equal(smamid_tilt_auto(&level_z, SMAMID_TILT_ABOUT_H2, &level, &m, &a, &s), 0);
    assert_true(m == SMAMID_TILT_UNI_H2 || m == SMAMID_TILT_BI_H2 || m == SMAMID_TILT_TRI_H2);
}

/* Every method at its singular points: where the angle's derivative is
 * infinite (asin at ±1 g, acos at ±1 g) the uncertainty saturates at
 * UINT32_MAX rather than wrapping to 0, and the half turn is +200 gon. */
static void test_tilt_singular_points(void **state)
{
    static const struct {
        enum smamid_tilt_method m;
        int32_t ug[3];
        int32_t angle; /* µgon, exact */
        int saturated; /* σ is infinite there */
    } pts[] = {
        {SMAMID_TILT_UNI_H1, {1000000, 0, 0}, 100000000, 1},
        {SMAMID_TILT_UNI_H1, {-1000000, 0, 0}, -100000000, 1},
        {SMAMID_TILT_UNI_H2, {0, 1000000, 0}, 100000000, 1},
        {SMAMID_TILT_UNI_V, {0, 0, 1000000}, 0, 1},
        {SMAMID_TILT_UNI_V, {0, 0, -1000000}, 200000000, 1},
        {SMAMID_TILT_BI_H1, {0, 0, -1000000}, 200000000, 0},
        {SMAMID_TILT_BI_H1, {1000000, 0, 0}, 100000000, 0},
        {SMAMID_TILT_BI_H2, {0, 0, -1000000}, 200000000, 0},
        {SMAMID_TILT_PITCH, {1000000, 0, 0}, 100000000, 0},
        {SMAMID_TILT_PITCH, {-1000000, 0, 0}, -100000000, 0},
        {SMAMID_TILT_TRI_H2, {0, -1000000, 0}, -100000000, 0},
        {SMAMID_TILT_INCLINATION, {0, 0, 1000000}, 0, 0},
        {SMAMID_TILT_INCLINATION, {0, 0, -1000000}, 200000000, 0},
    };
    size_t k;

    (void)state;
    for (k = 0; k < sizeof(pts) / sizeof(pts[0]); k++) {
        struct smamid_acc3 acc = {
            {pts[k].ug[0], pts[k].ug[1], pts[k].ug[2]}, {2560, 2560, 2560}, {0, 0, 0}};
        int32_t a;
        uint32_t sg;

        assert_int_equal(smamid_tilt(&level_z, pts[k].m, &acc, &a, &sg), 0);
        if (a != pts[k].angle)
            fail_msg("point %zu: %d ugon, not %d", k, a, pts[k].angle);
        if (pts[k].saturated)
            assert_int_equal(sg, UINT32_MAX);
        else
            assert_true(sg > 0 && sg < UINT32_MAX);
    }
    /* a uni-axial reading a hair past 1 g is out of its domain, not 0 */
    {
        struct smamid_acc3 over = {{1000001, 0, 0}, {2560, 2560, 2560}, {0, 0, 0}};
        int32_t a;
        uint32_t sg;

        assert_int_equal(smamid_tilt(&level_z, SMAMID_TILT_UNI_H1, &over, &a, &sg),
                         SMAMID_EDOMAIN);
    }
    /* auto never takes a method whose σ is infinite: 1 mg of x and exactly
     * 1 g of z is 0.0637 gon of tilt, not acos(1) = 0 with σ 0 */
    {
        struct smamid_acc3 acc = {{1000, 0, 1000000}, {2560, 2560, 2560}, {0, 0, 0}};
        enum smamid_tilt_method m;
        int32_t a;
        uint32_t sg;

        assert_int_equal(smamid_tilt_auto(&level_z, SMAMID_TILT_ABOUT_H1, &acc, &m, &a, &sg), 0);
        assert_true(m != SMAMID_TILT_UNI_V);
        assert_true(fabsl(a - atan2l(1000, 1e6L) * UGON_PER_RAD) < 2);
        assert_true(sg > 0 && sg < 1000); /* 2.56 µg / 1 g: about 163 µgon */
    }
}

/* Monte Carlo of every method's σ, from windows of a 12-bit part (40 samples,
 * 1024 LSb/g) with 0.05 to 10 counts of noise, pitch and roll anywhere in
 * 0..100 gon: the share of angles within 2σ of the truth (long double).
 * Each axis is estimated with the part's noise known (smamid_mean_estimate:
 * de-quantized, its flat part carried to the angle): 95 ± 2 % for every
 * method at every noise; without the noise (the mean as it is, the rule of
 * smamid_sem_quantized) at least 93 %, up to 100 % below half a count.
 * Within 10 σ of a uni-axial method's singular point (asin at ±1 g, acos at
 * +1 g) what is reported is the first-order σ = σa/√(g² − a²) at the
 * measured value (UINT32_MAX at exactly 1 g, test_tilt_singular_points): the
 * angle's error is not Gaussian there and no 95 % is promised; those angles
 * are counted apart ("near") and must still be covered more often than not.
 * A reading past ±1 g is SMAMID_EDOMAIN, no angle. */
static void test_tilt_sigma_covers_the_truth(void **state)
{
    static const double noise[] = {0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1, 2, 10};
    struct mc_rng rng = {0x71u};
    struct smamid_conv conv[3];
    size_t a;
    int i, known;

    (void)state;
    for (i = 0; i < 3; i++)
        smamid_conv_init(&conv[i], 1024);
    for (a = 0; a < sizeof(noise) / sizeof(noise[0]); a++) {
        int inside[2][SMAMID_TILT_METHOD_COUNT] = {{0}}, total[2][SMAMID_TILT_METHOD_COUNT] = {{0}};
        int near_in[SMAMID_TILT_METHOD_COUNT] = {0}, near_n[SMAMID_TILT_METHOD_COUNT] = {0};
        uint32_t noise_q8 = (uint32_t)lround(noise[a] * 1e6 / 1024 * 256);
        int t, m;

        for (t = 0; t < 3000; t++) {
            double th = mc_uniform(&rng) * M_PI / 2, ph = mc_uniform(&rng) * M_PI / 2;
            long double f[3] = {1e6L * sin(th), 1e6L * cos(th) * sin(ph),
                                1e6L * cos(th) * cos(ph)};
            struct smamid_acc3 acc[2];

            for (i = 0; i < 3; i++) {
                struct smamid_stats st;
                struct smamid_stats_result r;

                mc_window(&rng, &conv[i], (double)f[i], noise[a], 40, &st);
                smamid_stats_get(&st, &r);
                for (known = 0; known < 2; known++) {
                    struct smamid_mean_est e;

                    assert_int_equal(smamid_mean_estimate(&conv[i], r.mean_ug, r.std_ug_q8, r.count,
                                                          known ? noise_q8 : 0, &e),
                                     0);
                    acc[known].ug[i] = e.mean_ug;
                    acc[known].sigma_ug_q8[i] = e.sigma_ug_q8;
                    acc[known].flat_ug_q8[i] = e.flat_ug_q8;
                }
            }
            for (m = 0; m < SMAMID_TILT_METHOD_COUNT; m++) {
                long double truth = ref_angle((enum smamid_tilt_method)m, f) * UGON_PER_RAD;
                /* the axis a uni-axial method reads (level_z: h1 x, h2 y, v z), and how
                 * far the truth is from ±1 g there, in σ of the reading */
                int ax = m == SMAMID_TILT_UNI_H1 ? 0 : m == SMAMID_TILT_UNI_H2 ? 1 : 2;
                double margin =
                    (double)(1e6L - fabsl(f[ax])) / (acc[1].sigma_ug_q8[ax] / 256.0 + 1);
                int is_uni = m == SMAMID_TILT_UNI_H1 || m == SMAMID_TILT_UNI_H2 ||
                             m == SMAMID_TILT_UNI_V;

                for (known = 0; known < 2; known++) {
                    int32_t ang;
                    uint32_t sg;
                    int ok;

                    if (smamid_tilt(&level_z, (enum smamid_tilt_method)m, &acc[known], &ang, &sg) !=
                        0)
                        continue; /* past ±1 g: no angle */
                    ok = fabsl(remainderl(ang - truth, 4e8L)) <= 2.0L * sg;
                    if (is_uni && margin < 10) {
                        if (known) {
                            near_in[m] += ok;
                            near_n[m]++;
                        }
                    } else {
                        inside[known][m] += ok;
                        total[known][m]++;
                    }
                }
            }
        }
        for (m = 0; m < SMAMID_TILT_METHOD_COUNT; m++) {
            double cov = (double)inside[1][m] / total[1][m];
            double cov0 = (double)inside[0][m] / total[0][m];

            print_message("noise %5.2f counts, method %d: %5.1f %% within 2 sigma (%d; noise "
                          "unknown: %5.1f %%), near the singular point %5.1f %% (%d)\n",
                          noise[a], m, 100 * cov, total[1][m], 100 * cov0,
                          near_n[m] ? 100.0 * near_in[m] / near_n[m] : 100.0, near_n[m]);
            /* below 0.3 count a mean covers every truth of its plateau
             * (test_quant.c, test_covers_the_truth_at_every_phase): over */
            assert_true(cov >= 0.93 && cov <= (noise[a] < 0.25 ? 1.0 : 0.97));
            assert_true(cov0 >= 0.93);
            if (near_n[m] >= 20)
                assert_true((double)near_in[m] / near_n[m] >= 0.6);
        }
    }
}

/* Every method at fixed angles, not at random (issue 30: atan at 10 gon put
 * 90.8 % within 2σ at 0.05 count): pitch 0 to 95 gon in steps of 5 and roll
 * 0, so that each axis's truth sits at one place in its code, on 12- and
 * 16-bit parts (1024 and 16384 LSb/g, 40 samples), 0.05 to 10 counts, the
 * noise known. At each angle at least 88 % within 2σ (300 windows: 1.3 % of
 * spread at 95 %; the axes' own floor is 93 %), and over the angles 93 to
 * 97 % from 0.3 count up, at least 93 % below. The uni-axial methods' angles
 * within 10 σ of their singular point are left out (no 95 % is promised
 * there: test_tilt_sigma_covers_the_truth), and the inclination's within 10 σ
 * of 0. The table (the least and the mean
 * over the angles) is printed: docs/calibration.md has it. */
static void test_tilt_sigma_covers_every_angle(void **state)
{
    static const double noise[] = {0.05, 0.1, 0.2, 0.5, 1, 10};
    static const uint32_t parts[] = {1024, 16384};
    const int angles = 20, trials = 300;
    struct mc_rng rng = {0x7a11u};
    size_t l, a;

    (void)state;
    for (l = 0; l < 2; l++) {
        struct smamid_conv conv;

        smamid_conv_init(&conv, parts[l]);
        for (a = 0; a < sizeof(noise) / sizeof(noise[0]); a++) {
            double least[SMAMID_TILT_METHOD_COUNT], sum[SMAMID_TILT_METHOD_COUNT];
            int used[SMAMID_TILT_METHOD_COUNT] = {0};
            uint32_t noise_q8 = (uint32_t)lround(noise[a] * 1e6 / parts[l] * 256);
            char line[256];
            int k, m, len = 0;

            for (m = 0; m < SMAMID_TILT_METHOD_COUNT; m++) {
                least[m] = 1;
                sum[m] = 0;
            }
            for (k = 0; k < angles; k++) {
                long double th = 5 * k * PI_L / 200;
                long double f[3] = {1e6L * sinl(th), 0, 1e6L * cosl(th)};
                int inside[SMAMID_TILT_METHOD_COUNT] = {0}, n[SMAMID_TILT_METHOD_COUNT] = {0};
                int t, i;

                for (t = 0; t < trials; t++) {
                    struct smamid_acc3 acc;

                    for (i = 0; i < 3; i++) {
                        struct smamid_stats st;
                        struct smamid_stats_result r;
                        struct smamid_mean_est e;

                        mc_window(&rng, &conv, (double)f[i], noise[a], 40, &st);
                        smamid_stats_get(&st, &r);
                        assert_int_equal(smamid_mean_estimate(&conv, r.mean_ug, r.std_ug_q8,
                                                              r.count, noise_q8, &e),
                                         0);
                        acc.ug[i] = e.mean_ug;
                        acc.sigma_ug_q8[i] = e.sigma_ug_q8;
                        acc.flat_ug_q8[i] = e.flat_ug_q8;
                    }
                    for (m = 0; m < SMAMID_TILT_METHOD_COUNT; m++) {
                        long double truth = ref_angle((enum smamid_tilt_method)m, f) * UGON_PER_RAD;
                        int ax = m == SMAMID_TILT_UNI_H1 ? 0 : m == SMAMID_TILT_UNI_H2 ? 1 : 2;
                        int is_uni = m == SMAMID_TILT_UNI_H1 || m == SMAMID_TILT_UNI_H2 ||
                                     m == SMAMID_TILT_UNI_V;
                        int32_t ang;
                        uint32_t sg;

                        if (is_uni && (double)(1e6L - fabsl(f[ax])) <
                                          10 * (acc.sigma_ug_q8[ax] / 256.0 + 1))
                            continue;
                        /* the inclination near 0 is a length, √(h1² + h2²):
                         * at 0 its error is Rayleigh's, 1 − e⁻² = 86.5 %
                         * within 2σ whatever σ's accuracy */
                        if (m == SMAMID_TILT_INCLINATION &&
                            (double)(1e6L * th) < 10 * (acc.sigma_ug_q8[0] / 256.0 + 1))
                            continue;
                        if (smamid_tilt(&level_z, (enum smamid_tilt_method)m, &acc, &ang, &sg) !=
                            0)
                            continue;
                        inside[m] += fabsl(remainderl(ang - truth, 4e8L)) <= 2.0L * sg;
                        n[m]++;
                    }
                }
                for (m = 0; m < SMAMID_TILT_METHOD_COUNT; m++) {
                    double c;

                    if (n[m] < trials / 2)
                        continue; /* near a singular point, or past ±1 g */
                    c = (double)inside[m] / n[m];
                    used[m]++;
                    sum[m] += c;
                    if (c < least[m])
                        least[m] = c;
                }
            }
            for (m = 0; m < SMAMID_TILT_METHOD_COUNT; m++)
                len += snprintf(line + len, sizeof(line) - (size_t)len, " %4.1f/%4.1f",
                                100 * least[m], used[m] ? 100 * sum[m] / used[m] : 100.0);
            print_message("%5u LSb/g, noise %5.2f, least/mean %% within 2 sigma by method:%s\n",
                          parts[l], noise[a], line);
            for (m = 0; m < SMAMID_TILT_METHOD_COUNT; m++) {
                assert_true(used[m] >= angles / 2);
                assert_true(least[m] >= 0.88);
                assert_true(sum[m] / used[m] >= 0.93 &&
                            (noise[a] < 0.25 || sum[m] / used[m] <= 0.97));
            }
        }
    }
}

static void test_tilt_change_paper_offset_method(void **state)
{
    /* Paper eq. 5-7: the reference plateau (300 gon) carries the offset; the
     * next plateau (299 gon) less the reference is the gravity component.
     * A unit with bias (+3000, −2000, +1500) µg, turned by 1 gon about y. */
    const long double t = PI_L / 200; /* 1 gon */
    const int32_t bias[3] = {3000, -2000, 1500};
    struct smamid_acc3 ref = {{bias[0], bias[1], 1000000 + bias[2]}, {1280, 1280, 1280}, {0, 0, 0}};
    struct smamid_acc3 cur = {{(int32_t)lroundl(1e6L * sinl(t)) + bias[0], bias[1],
                               (int32_t)lroundl(1e6L * cosl(t)) + bias[2]},
                              {1280, 1280, 1280},
                              {0, 0, 0}};
    int32_t d;
    uint32_t s;

    (void)state;
    assert_int_equal(smamid_tilt_change(&level_z, SMAMID_TILT_UNI_H1, SMAMID_REF_OFFSET, &ref,
                                         &cur, &d, &s),
                     0);
    assert_true(999900 <= d && d <= 1000100);
    /* σ = √2 · 5 µg / 1 g in rad */
    assert_true(fabsl(s - sqrtl(2) * 5e-6L * UGON_PER_RAD) < 0.02L * s);
    assert_int_equal(smamid_tilt_change(&level_z, SMAMID_TILT_BI_H1, SMAMID_REF_OFFSET, &ref,
                                         &cur, &d, NULL),
                     0);
    assert_true(999900 <= d && d <= 1000100);
}

static void test_tilt_change_angle_mode(void **state)
{
    /* Angle differences need no level reference: from 20 gon to 25 gon. */
    const long double a0 = 20 * PI_L / 200, a1 = 25 * PI_L / 200;
    struct smamid_acc3 ref = {
        {(int32_t)lroundl(1e6L * sinl(a0)), 0, (int32_t)lroundl(1e6L * cosl(a0))},
        {256, 256, 256},
        {0, 0, 0}};
    struct smamid_acc3 cur = {
        {(int32_t)lroundl(1e6L * sinl(a1)), 0, (int32_t)lroundl(1e6L * cosl(a1))},
        {256, 256, 256},
        {0, 0, 0}};
    int32_t d;
    uint32_t s;

    (void)state;
    assert_int_equal(smamid_tilt_change(&level_z, SMAMID_TILT_PITCH, SMAMID_REF_ANGLE, &ref, &cur,
                                         &d, &s),
                     0);
    assert_true(4999950 <= d && d <= 5000050);
    assert_true(s > 0);
}

static void test_tilt_errors_leave_outputs_untouched(void **state)
{
    struct smamid_acc3 acc = {{1200000, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    struct smamid_acc3 zero = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    struct smamid_acc3 over_v = {{0, 0, -1000001}, {0, 0, 0}, {0, 0, 0}};
    const struct smamid_mount bad_axis = {3, 1}, bad_sign = {SMAMID_AXIS_Z, 0};
    enum smamid_tilt_method m = SMAMID_TILT_ROLL;
    int32_t a = 42;
    uint32_t s = 43;

    (void)state;
    assert_int_equal(smamid_tilt(&level_z, SMAMID_TILT_UNI_H1, &acc, &a, &s), SMAMID_EDOMAIN);
    assert_int_equal(smamid_tilt(&level_z, SMAMID_TILT_UNI_V, &over_v, &a, &s), SMAMID_EDOMAIN);
    assert_int_equal(smamid_tilt(&level_z, SMAMID_TILT_PITCH, &zero, &a, &s), SMAMID_EDOMAIN);
    assert_int_equal(smamid_tilt(&level_z, (enum smamid_tilt_method)99, &acc, &a, &s),
                     SMAMID_EINVAL);
    assert_int_equal(smamid_tilt(&bad_axis, SMAMID_TILT_PITCH, &acc, &a, &s), SMAMID_EINVAL);
    assert_int_equal(smamid_tilt(&bad_sign, SMAMID_TILT_PITCH, &acc, &a, &s), SMAMID_EINVAL);
    assert_int_equal(smamid_tilt(NULL, SMAMID_TILT_PITCH, &acc, &a, &s), SMAMID_ENULL);
    assert_int_equal(smamid_tilt(&level_z, SMAMID_TILT_PITCH, NULL, &a, &s), SMAMID_ENULL);
    assert_int_equal(smamid_tilt(&level_z, SMAMID_TILT_PITCH, &acc, NULL, &s), SMAMID_ENULL);
    assert_int_equal(smamid_tilt_auto(&level_z, SMAMID_TILT_ABOUT_H1, &zero, &m, &a, &s),
                     SMAMID_EDOMAIN);
    assert_int_equal(smamid_tilt_auto(&level_z, (enum smamid_tilt_axis)5, &acc, &m, &a, &s),
                     SMAMID_EINVAL);
    assert_int_equal(smamid_tilt_change(&level_z, SMAMID_TILT_PITCH, (enum smamid_ref_mode)7,
                                         &acc, &acc, &a, &s),
                     SMAMID_EINVAL);
    assert_int_equal(smamid_tilt_change(&level_z, SMAMID_TILT_PITCH, SMAMID_REF_ANGLE, NULL,
                                         &acc, &a, &s),
                     SMAMID_ENULL);
    assert_int_equal(a, 42);
    assert_int_equal(s, 43);
    assert_int_equal(m, SMAMID_TILT_ROLL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_tilt_every_method_against_long_double),
        cmocka_unit_test(test_tilt_flat_error_95),
        cmocka_unit_test(test_tilt_mounts_see_the_same_attitude),
        cmocka_unit_test(test_tilt_auto_picks_smallest_uncertainty),
        cmocka_unit_test(test_tilt_singular_points),
        cmocka_unit_test(test_tilt_sigma_covers_the_truth),
        cmocka_unit_test(test_tilt_sigma_covers_every_angle),
        cmocka_unit_test(test_tilt_change_paper_offset_method),
        cmocka_unit_test(test_tilt_change_angle_mode),
        cmocka_unit_test(test_tilt_errors_leave_outputs_untouched),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
