/* SPDX-License-Identifier: MIT */
/* The gateway's computation (gw_pipeline.c) against long double: a window
 * of a tilted unit, through its calibration, to the tilt, the change since
 * its baseline and what the alarms see. The angles' references are the
 * paper's formulas (eq. 6, 8, 9 and the tri-axial pitch) in long double. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "gw_pipeline.h"
#include "host_window.h"

#define PI_L 3.141592653589793238462643383279502884L
#define UGON_PER_RAD (2e8L / PI_L)
#define GON (PI_L / 200)

static const uint16_t sens[3] = {1024, 1024, 1024}; /* the paper's 12-bit part at ±2 g */

static struct gw_unit_cfg unit(enum gw_method m)
{
    struct gw_unit_cfg c;

    memset(&c, 0, sizeof(c));
    smamid_cal_identity(&c.cal);
    c.mount.vertical_axis = SMAMID_AXIS_Z;
    c.mount.vertical_sign = 1;
    c.method = m;
    return c;
}

/* A still window of a unit tilted by pitch about y (x rises) and roll about
 * x, as read through a calibration bias b and scale s: raw = (1 + s)·a + b. */
static struct smamid_reg_window window(long double pitch, long double roll, const int32_t b[3],
                                       const long double s[3], uint32_t std_counts_q8)
{
    struct smamid_reg_window w;
    long double a[3] = {1e6L * sinl(pitch), 1e6L * cosl(pitch) * sinl(roll),
                        1e6L * cosl(pitch) * cosl(roll)};
    int i;

    memset(&w, 0, sizeof(w));
    for (i = 0; i < 3; i++) {
        w.mean_ug[i] = (int32_t)lroundl(a[i] * (1 + (s ? s[i] : 0)) + (b ? b[i] : 0));
        /* one count is 976.5625 µg */
        w.std_ug_q8[i] = (uint32_t)((uint64_t)std_counts_q8 * 976562u / 1000u);
    }
    w.count = 100;
    w.temp_mdegc = 20000;
    w.seq = 7;
    w.end_uptime_ms = 123456;
    return w;
}

static void steps(struct smamid_conv conv[3])
{
    host_convs_of(sens, conv);
}

/* The uni-axial angle and its σ: asin(x / 1 g) (paper eq. 6), σ from the
 * axis's σ by first-order propagation, σx / √(g² − x²). */
static void uniaxial_angle_and_sigma(void **state)
{
    struct gw_unit_cfg c = unit(GW_METHOD_X);
    struct gw_baseline none = {0};
    struct smamid_conv step[3];
    long double th;

    (void)state;
    steps(step);
    for (th = 0; th < 90 * GON; th += 7.3L * GON) {
        struct smamid_reg_window w = window(th, 0, NULL, NULL, 128); /* 0.5 count */
        struct gw_tilt t;
        long double ref, sx, sref;

        assert_int_equal(gw_pipeline_window(&c, c.noise_ug_q8, &none, step, &w, &t), 0);
        assert_true(t.have_acc);
        assert_int_equal(t.method, SMAMID_TILT_UNI_H1);
        ref = asinl(w.mean_ug[0] / 1e6L) * UGON_PER_RAD;
        assert_true(fabsl(t.angle_ugon - ref) <= 2);
        sx = t.acc.sigma_ug_q8[0] / 256.0L;
        sref = sx / sqrtl(1e12L - (long double)w.mean_ug[0] * w.mean_ug[0]) * UGON_PER_RAD;
        assert_true(fabsl(t.sigma_ugon - sref) <= 0.01L * sref + 2);
    }
}

/* Through a calibration: bias and scale come off before the angle, so the
 * tri-axial pitch and the bi-axial angle are the unit's true tilt. */
static void calibration_comes_off(void **state)
{
    static const int32_t b[3] = {3000, -2000, 1500};
    static const long double s[3] = {0.002L, -0.001L, 0.0005L};
    struct gw_unit_cfg tri = unit(GW_METHOD_TRIAXIAL), bi = unit(GW_METHOD_BIAXIAL);
    struct gw_baseline none = {0};
    struct smamid_reg_window w = window(12.5L * GON, 3 * GON, b, s, 64);
    struct gw_tilt t;
    struct smamid_conv step[3];
    int i;

    (void)state;
    steps(step);
    for (i = 0; i < 3; i++) {
        tri.cal.axis[i].bias_ug = b[i];
        tri.cal.axis[i].scale_ppb = (int32_t)lroundl(s[i] * 1e9L);
    }
    bi.cal = tri.cal;
    assert_int_equal(gw_pipeline_window(&tri, tri.noise_ug_q8, &none, step, &w, &t), 0);
    assert_int_equal(t.method, SMAMID_TILT_PITCH);
    /* the truth within the µg rounding of the window (≈ 1 µg ≈ 64 µgon) */
    assert_true(fabsl(t.angle_ugon - 12.5e6L) <= 150);
    assert_int_equal(gw_pipeline_window(&bi, bi.noise_ug_q8, &none, step, &w, &t), 0);
    assert_int_equal(t.method, SMAMID_TILT_BI_H1);
    /* atan2(x, z) of the true acceleration: tan⁻¹(tan(pitch) / cos(roll)) */
    assert_true(fabsl(t.angle_ugon - atan2l(sinl(12.5L * GON), cosl(12.5L * GON) * cosl(3 * GON)) *
                                         UGON_PER_RAD) <= 150);
    assert_false(t.temp_clamped);
    /* a calibration of 15..25 °C read at 40 °C: clamped, and said so */
    tri.cal.temp_min_mdegc = 15000;
    tri.cal.temp_max_mdegc = 25000;
    w.temp_mdegc = 40000;
    assert_int_equal(gw_pipeline_window(&tri, tri.noise_ug_q8, &none, step, &w, &t), 0);
    assert_true(t.temp_clamped);
}

/* The first still window becomes the baseline (change 0); a later window
 * turned by 0.05 gon about y gives that change on the unit's axis, ~0 about
 * the other, and the total; a window that moves takes no baseline. */
static void baseline_and_change(void **state)
{
    struct gw_unit_cfg c = unit(GW_METHOD_X);
    struct gw_baseline base = {0};
    struct smamid_reg_window w0 = window(4 * GON, 0, NULL, NULL, 128);
    struct smamid_reg_window w1 = window(4.05L * GON, 0, NULL, NULL, 128);
    struct smamid_reg_window moving = window(4 * GON, 0, NULL, NULL, 256 * 3);
    struct gw_tilt t;
    struct smamid_conv step[3];
    long double ref;

    (void)state;
    steps(step);
    assert_int_equal(gw_pipeline_window(&c, c.noise_ug_q8, &base, step, &moving, &t), 0);
    assert_false(t.still); /* 3 counts ≈ 2930 µg > 2000 */
    assert_false(t.new_baseline);
    assert_false(t.have_change);
    assert_int_equal(t.sigma_change_ugon, UINT32_MAX);
    assert_false(t.obs.have_change);

    assert_int_equal(gw_pipeline_window(&c, c.noise_ug_q8, &base, step, &w0, &t), 0);
    assert_true(t.still && t.new_baseline && t.have_change);
    assert_int_equal(t.change_ugon, 0);
    assert_true(t.obs.new_baseline);
    gw_baseline_take(&t, &base);
    assert_true(base.have);
    assert_memory_equal(base.acc.ug, w0.mean_ug, sizeof(base.acc.ug));

    assert_int_equal(gw_pipeline_window(&c, c.noise_ug_q8, &base, step, &w1, &t), 0);
    assert_false(t.new_baseline);
    assert_true(t.have_change);
    ref = (asinl(w1.mean_ug[0] / 1e6L) - asinl(w0.mean_ug[0] / 1e6L)) * UGON_PER_RAD;
    assert_true(fabsl(t.change_ugon - ref) <= 3);
    assert_true(t.sigma_change_ugon > 0 && t.sigma_change_ugon < 100000);
    assert_int_equal(t.obs.change_ugon[0], t.change_ugon);
    assert_true(abs(t.obs.change_ugon[1]) <= 3); /* nothing about x */
    assert_true(fabsl(t.obs.change_ugon[2] - fabsl(ref)) <= 100);
    assert_int_equal(t.obs.window_seq, 7);
    assert_int_equal(t.obs.end_uptime_ms, 123456);
}

/* A baseline given in the config is an angle: change = angle − baseline. */
static void configured_baseline(void **state)
{
    struct gw_unit_cfg c = unit(GW_METHOD_X);
    struct gw_baseline none = {0};
    struct smamid_reg_window w = window(4.2L * GON, 0, NULL, NULL, 128);
    struct gw_tilt t;
    struct smamid_conv step[3];

    (void)state;
    steps(step);
    c.baseline_set = 1;
    c.baseline_gon = 4;
    assert_int_equal(gw_pipeline_window(&c, c.noise_ug_q8, &none, step, &w, &t), 0);
    assert_false(t.new_baseline);
    assert_true(t.have_change);
    assert_int_equal(t.change_ugon, t.angle_ugon - 4000000);
    assert_int_equal(t.sigma_change_ugon, t.sigma_ugon);
}

/* No angle (x past 1 g for asin): an error, the acceleration still there for
 * the data-quality alarms, no change; a calibration that cannot be applied:
 * nothing at all. */
static void no_angle_and_bad_calibration(void **state)
{
    struct gw_unit_cfg c = unit(GW_METHOD_X);
    struct gw_baseline none = {0};
    struct smamid_reg_window w = window(0, 0, NULL, NULL, 128);
    struct gw_tilt t;
    struct smamid_conv step[3];

    (void)state;
    steps(step);
    w.mean_ug[0] = 1100000;
    w.flags = SMAMID_WIN_SATURATED;
    assert_true(gw_pipeline_window(&c, c.noise_ug_q8, &none, step, &w, &t) < 0);
    assert_true(t.have_acc);
    assert_false(t.have_change);
    assert_int_equal(t.obs.acc_ug[0], 1100000);
    assert_true(t.obs.saturated);

    c.cal.axis[1].scale_ppb = -600000000; /* below the documented −500 000 000 */
    assert_true(gw_pipeline_window(&c, c.noise_ug_q8, &none, step, &w, &t) < 0);
    assert_false(t.have_acc);
}

/* The slow noise in the change's σ (gw_pipeline_noise): a unit whose bias
 * walks at q = 10^8 µgon² a day (10 mgon/√day) and whose windows have 2 mgon
 * of their own. Once 12 hours are learned, the σ of the change since the
 * baseline holds q·age (the random walk's variance, Var = q·Δ) beside the
 * window's: within the sampling error of 12 to 256 pairs (±40 %) of it.
 * Before, and across a window that moved, nothing is added or learned. */
static void slow_noise_in_sigma(void **state)
{
    static struct gw_noise n;
    struct gw_tilt t;
    uint64_t seed = 7;
    double x = 0, q = 1e8, white = 2000;
    int i, before = 0;

    (void)state;
    gw_noise_start(&n, 0, 600000, 86400000);
    for (i = 0; i < 30 * 144; i++) {
        double u1, u2;

        memset(&t, 0, sizeof(t));
        seed = seed * 6364136223846793005u + 1442695040888963407u;
        u1 = ((double)(seed >> 11) + 0.5) / 9007199254740992.0;
        seed = seed * 6364136223846793005u + 1442695040888963407u;
        u2 = ((double)(seed >> 11) + 0.5) / 9007199254740992.0;
        x += sqrt(q / 144) * sqrt(-2 * log(u1)) * cos(6.283185307179586 * u2);
        t.have_change = 1;
        t.still = 1;
        t.new_baseline = i == 0;
        t.change_ugon = (int32_t)lround(x);
        t.sigma_ugon = (uint32_t)white;
        t.sigma_change_ugon = (uint32_t)(white * 1.4142);
        t.obs.have_change = 1;
        t.obs.change_ugon[0] = t.change_ugon;
        t.obs.sigma_change_ugon[0] = t.sigma_change_ugon;
        gw_pipeline_noise(&n, (int64_t)i * 600000, 0, &t);
        assert_int_equal(t.white_sigma_change_ugon, (uint32_t)(white * 1.4142));
        if (i < 6 * 12) /* under 12 hours: the white σ alone */
            before += t.sigma_change_ugon == t.white_sigma_change_ugon;
    }
    assert_int_equal(before, 6 * 12);
    {
        double age_d = (30 * 144 - 1) / 144.0, want = sqrt(2 * white * white + q * age_d);
        double got = t.sigma_change_ugon, slow = gw_noise_slow_ugon(&n, 86400);

        print_message("after 30 days: σ %.0f µgon, the walk's %.0f; slow 1 d %.0f (q: %.0f)\n",
                      got, want, slow, sqrt(q));
        assert_true(got > 0.6 * want && got < 1.4 * want);
        assert_true(slow > 0.6 * sqrt(q) && slow < 1.4 * sqrt(q));
    }
    /* what the store keeps comes back to the same configuration only */
    {
        static struct gw_noise_saved saved;
        static struct gw_noise other;
        double slow = gw_noise_slow_ugon(&n, 86400);

        gw_noise_pack(&n, 0, &saved);
        gw_noise_start(&other, 0, 600000, 86400000);
        assert_int_equal(gw_noise_unpack(&other, &saved, (long)sizeof(saved)), 1);
        assert_true(gw_noise_slow_ugon(&other, 86400) == slow);
        gw_noise_start(&other, 0, 60000, 86400000); /* another cadence: learned again */
        assert_int_equal(gw_noise_unpack(&other, &saved, (long)sizeof(saved)), 0);
        gw_noise_start(&other, 1, 600000, 86400000); /* another axis */
        assert_int_equal(gw_noise_unpack(&other, &saved, (long)sizeof(saved)), 0);
        gw_noise_start(&other, 0, 600000, 86400000);
        assert_int_equal(gw_noise_unpack(&other, &saved, 100), 0); /* a part */
        assert_true(gw_noise_slow_ugon(&other, 86400) < 0);
    }
    /* a thermal fit made: learned again from nothing */
    gw_pipeline_noise(&n, (int64_t)(30 * 144) * 600000, 1, &t);
    assert_true(gw_noise_slow_ugon(&n, 86400) < 0);
    /* a window that moved breaks the series: the still one after it pairs
     * with nothing (the fit's result and a still one: one pair at 10
     * minutes; then moving, still: none; still again: the second) */
    for (i = 0; i < 3; i++) {
        t.still = i != 1;
        t.change_ugon += i == 1 ? 1000000 : 0;
        gw_pipeline_noise(&n, (int64_t)(30 * 144 + 1 + i) * 600000, 0, &t);
    }
    assert_int_equal(smamid_noise_pairs(&n.nz[0], 0), 1);
    /* 20 minutes: the fit's result would pair with the last, across the move */
    assert_int_equal(smamid_noise_pairs(&n.nz[0], 1), 0);
    t.still = 1;
    gw_pipeline_noise(&n, (int64_t)(30 * 144 + 4) * 600000, 0, &t);
    assert_int_equal(smamid_noise_pairs(&n.nz[0], 0), 2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(uniaxial_angle_and_sigma),
        cmocka_unit_test(calibration_comes_off),
        cmocka_unit_test(baseline_and_change),
        cmocka_unit_test(configured_baseline),
        cmocka_unit_test(no_angle_and_bad_calibration),
        cmocka_unit_test(slow_noise_in_sigma),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
