/* SPDX-License-Identifier: MIT */
/* Level alarms, the least-squares velocity, the data-quality values, the
 * inverse-velocity forecast and the total change of tilt. Expected values
 * come from the definitions (thresholds, holds), from long-double references
 * of the least-squares formulas, and from the closed form of a slope that
 * fails by tertiary creep. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "smamid/alarm.h"
#include "smamid/error.h"
#include "smamid/tilt.h"

#define PI_L 3.141592653589793238462643383279502884L
#define UGON_PER_RAD (2e8L / PI_L)
#define H_MS 3600000LL

/* Deterministic Gaussian noise (xorshift64 + Box-Muller), σ = 1. */
static uint64_t rng = 88172645463325252ULL;

static double gauss(void)
{
    double u1, u2;

    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    u1 = ((double)(rng >> 11) + 0.5) / 9007199254740992.0;
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    u2 = ((double)(rng >> 11) + 0.5) / 9007199254740992.0;
    return sqrt(-2 * log(u1)) * cos(2 * 3.14159265358979323846 * u2);
}

static void expect_transition(const struct smamid_alarm_event *ev, int from, int to)
{
    assert_int_equal(ev->from, from);
    assert_int_equal(ev->to, to);
}

/* Three levels at 0.3, 0.6, 1.0 gon with 0.05 gon hysteresis, in µgon. */
static struct smamid_alarm_cfg three_levels(uint32_t raise_hold, uint32_t clear_hold)
{
    struct smamid_alarm_cfg c;
    int k;

    memset(&c, 0, sizeof(c));
    c.nlevels = 3;
    c.flags = SMAMID_ALARM_ABS;
    for (k = 0; k < 3; k++) {
        static const int32_t t[3] = {300000, 600000, 1000000};

        c.level[k].raise = t[k];
        c.level[k].clear = t[k] - 50000;
        c.level[k].raise_hold_ms = raise_hold;
        c.level[k].clear_hold_ms = clear_hold;
    }
    return c;
}

static void check_rejects_bad_configs(void **state)
{
    struct smamid_alarm_cfg c = three_levels(0, 0);

    (void)state;
    assert_int_equal(smamid_alarm_check(&c), 0);
    assert_int_equal(smamid_alarm_check(NULL), SMAMID_ENULL);
    c.level[1].clear = c.level[1].raise + 1; /* clear above raise */
    assert_int_equal(smamid_alarm_check(&c), SMAMID_EINVAL);
    c = three_levels(0, 0);
    c.level[2].raise = c.level[1].raise; /* not ascending */
    assert_int_equal(smamid_alarm_check(&c), SMAMID_EINVAL);
    c = three_levels(0, 0);
    c.level[1].clear = c.level[0].raise; /* overlaps the level below */
    assert_int_equal(smamid_alarm_check(&c), SMAMID_EINVAL);
    c = three_levels(0, 0);
    c.nlevels = SMAMID_ALARM_MAX_LEVELS + 1;
    assert_int_equal(smamid_alarm_check(&c), SMAMID_EINVAL);
    c = three_levels(0, 0);
    c.flags = 0x80;
    assert_int_equal(smamid_alarm_check(&c), SMAMID_EINVAL);
}

/* Without holds: raise at ≥ raise, clear only below raise − hysteresis. */
static void level_thresholds_and_hysteresis(void **state)
{
    struct smamid_alarm_cfg c = three_levels(0, 0);
    struct smamid_alarm st;
    struct smamid_alarm_event ev;
    int64_t t = 0;

    (void)state;
    smamid_alarm_init(&st);
    assert_int_equal(smamid_alarm_update(&c, &st, t++, 299999, &ev), 0);
    assert_int_equal(smamid_alarm_update(&c, &st, t, 300000, &ev), 1);
    expect_transition(&ev, 0, 1);
    assert_int_equal(ev.value, 300000);
    assert_int_equal(ev.threshold, 300000);
    assert_int_equal(ev.time_ms, t);
    t++;
    /* inside the hysteresis band: stays */
    assert_int_equal(smamid_alarm_update(&c, &st, t++, 250000, &ev), 0);
    assert_int_equal(st.level, 1);
    assert_int_equal(smamid_alarm_update(&c, &st, t++, 600000, &ev), 1);
    assert_int_equal(ev.to, 2);
    assert_int_equal(smamid_alarm_update(&c, &st, t++, 1000000, &ev), 1);
    expect_transition(&ev, 2, 3);
    assert_int_equal(smamid_alarm_update(&c, &st, t++, 950000, &ev), 0);
    assert_int_equal(smamid_alarm_update(&c, &st, t++, 949999, &ev), 1);
    expect_transition(&ev, 3, 2);
    assert_int_equal(ev.threshold, 950000);
    /* the sign does not matter with SMAMID_ALARM_ABS */
    assert_int_equal(smamid_alarm_update(&c, &st, t++, -620000, &ev), 0);
    assert_int_equal(smamid_alarm_update(&c, &st, t++, -200000, &ev), 1);
    expect_transition(&ev, 2, 0);
    assert_int_equal(ev.value, 200000);
    assert_int_equal(ev.threshold, 250000);
}

/* A jump past several levels is one escalation; a fall one de-escalation. */
static void escalation_and_deescalation_in_one_event(void **state)
{
    struct smamid_alarm_cfg c = three_levels(0, 0);
    struct smamid_alarm st;
    struct smamid_alarm_event ev;

    (void)state;
    smamid_alarm_init(&st);
    assert_int_equal(smamid_alarm_update(&c, &st, 0, 1200000, &ev), 1);
    expect_transition(&ev, 0, 3);
    assert_int_equal(ev.threshold, 1000000);
    assert_int_equal(smamid_alarm_update(&c, &st, 1, 400000, &ev), 1);
    expect_transition(&ev, 3, 1);
    assert_int_equal(ev.threshold, 550000); /* the clear of level 2, the lowest cleared */
}

/* Holds: the condition must last the hold time, and a break restarts it. */
static void hold_times(void **state)
{
    struct smamid_alarm_cfg c = three_levels(60000, 300000);
    struct smamid_alarm st;
    struct smamid_alarm_event ev;
    int64_t t;

    (void)state;
    smamid_alarm_init(&st);
    for (t = 0; t < 59000; t += 1000)
        assert_int_equal(smamid_alarm_update(&c, &st, t, 400000, &ev), 0);
    /* one value below breaks the hold */
    assert_int_equal(smamid_alarm_update(&c, &st, 59000, 290000, &ev), 0);
    for (t = 60000; t < 120000; t += 1000)
        assert_int_equal(smamid_alarm_update(&c, &st, t, 400000, &ev), 0);
    assert_int_equal(smamid_alarm_update(&c, &st, 120000, 400000, &ev), 1);
    assert_int_equal(ev.time_ms, 120000); /* 60 s after the condition began again */
    assert_int_equal(ev.to, 1);
    /* clearing needs 300 s below 0.25 gon */
    for (t = 121000; t < 421000; t += 1000)
        assert_int_equal(smamid_alarm_update(&c, &st, t, 100000, &ev), 0);
    assert_int_equal(smamid_alarm_update(&c, &st, 421000, 100000, &ev), 1);
    assert_int_equal(ev.to, 0);
    assert_int_equal(ev.time_ms, 121000 + 300000);
}

/* A higher level's hold counts from when its own condition began, even while
 * the lower level was still waiting for its hold. */
static void hold_counts_from_each_levels_own_start(void **state)
{
    struct smamid_alarm_cfg c = three_levels(10000, 0);
    struct smamid_alarm st;
    struct smamid_alarm_event ev;
    int n = 0, rc;
    int64_t t;

    (void)state;
    smamid_alarm_init(&st);
    for (t = 0; t <= 20000; t += 1000) {
        /* 0.4 gon from 0, 0.7 gon from 5 s */
        rc = smamid_alarm_update(&c, &st, t, t < 5000 ? 400000 : 700000, &ev);
        if (rc == 1) {
            n++;
            if (n == 1) {
                assert_int_equal(ev.time_ms, 10000);
                assert_int_equal(ev.to, 1);
            } else {
                assert_int_equal(ev.time_ms, 15000);
                assert_int_equal(ev.to, 2);
            }
        }
    }
    assert_int_equal(n, 2);
}

/* A slow creep through a threshold with measured noise: hysteresis turns
 * it into one raise (and one clear on the way back); without hysteresis it
 * chatters, which shows the test can tell the difference. */
static int count_events(const struct smamid_alarm_cfg *c, double sigma_ugon)
{
    struct smamid_alarm st;
    struct smamid_alarm_event ev;
    int n = 0;
    int64_t t;

    smamid_alarm_init(&st);
    /* 0 → 0.6 gon in 2 h, back to 0 in 2 h, a window every 10 s */
    for (t = 0; t <= 4 * H_MS; t += 10000) {
        double v = 0.3e6 * (double)(t <= 2 * H_MS ? t : 4 * H_MS - t) / H_MS;

        n += smamid_alarm_update(c, &st, t, (int32_t)lround(v + sigma_ugon * gauss()), &ev);
    }
    return n;
}

static void noise_with_and_without_hysteresis(void **state)
{
    struct smamid_alarm_cfg c;
    int bare, held;

    (void)state;
    memset(&c, 0, sizeof(c));
    c.nlevels = 1;
    c.level[0].raise = 300000;
    /* 2 mgon of noise per window; the band is 10 σ */
    c.level[0].clear = 280000;
    assert_int_equal(count_events(&c, 2000), 2);
    c.level[0].clear = 300000;
    bare = count_events(&c, 2000);
    /* a 1-minute hold without hysteresis removes some of the chatter */
    c.level[0].raise_hold_ms = c.level[0].clear_hold_ms = 60000;
    held = count_events(&c, 2000);
    print_message("crossings with noise: %d events without hysteresis, %d with a hold\n", bare,
                  held);
    assert_true(bare > 2);
    assert_true(held >= 2 && held < bare);
}

/* After a restart at the saved level: no second raise, and a clear arrives. */
static void restore_without_duplicate_raise(void **state)
{
    struct smamid_alarm_cfg c = three_levels(30000, 30000);
    struct smamid_alarm st;
    struct smamid_alarm_event ev;
    int64_t t;

    (void)state;
    assert_int_equal(smamid_alarm_restore(&c, &st, 4), SMAMID_EINVAL);
    assert_int_equal(smamid_alarm_restore(&c, &st, 2), 0);
    for (t = 0; t < 100000; t += 1000)
        assert_int_equal(smamid_alarm_update(&c, &st, t, 700000, &ev), 0);
    assert_int_equal(st.level, 2);
    for (t = 100000; t < 130000; t += 1000)
        assert_int_equal(smamid_alarm_update(&c, &st, t, 100000, &ev), 0);
    assert_int_equal(smamid_alarm_update(&c, &st, 130000, 100000, &ev), 1);
    expect_transition(&ev, 2, 0);
}

static void time_must_not_go_back(void **state)
{
    struct smamid_alarm_cfg c = three_levels(0, 0);
    struct smamid_alarm st;
    struct smamid_alarm_event ev;

    (void)state;
    smamid_alarm_init(&st);
    assert_int_equal(smamid_alarm_update(&c, &st, 1000, 0, &ev), 0);
    assert_int_equal(smamid_alarm_update(&c, &st, 999, 2000000, &ev), SMAMID_EINVAL);
    assert_int_equal(st.level, 0);
    assert_int_equal(smamid_alarm_update(&c, &st, 1000, 2000000, &ev), 1);
    assert_int_equal(smamid_alarm_update(NULL, &st, 1000, 0, &ev), SMAMID_ENULL);
}

/* The least-squares reference in long double. */
static void ref_fit(const int64_t *t, const int32_t *v, int n, long double *slope_per_h,
                    long double *sigma_per_h, long double *t_zero)
{
    long double mt = 0, mv = 0, sxx = 0, sxy = 0, rss = 0, b;
    int i;

    /* explicit: long double is only double on 32-bit ARM (times in ms stay
     * far below 2^53, exact there too) */
    for (i = 0; i < n; i++) {
        mt += (long double)t[i];
        mv += v[i];
    }
    mt /= n;
    mv /= n;
    for (i = 0; i < n; i++) {
        sxx += ((long double)t[i] - mt) * ((long double)t[i] - mt);
        sxy += ((long double)t[i] - mt) * (v[i] - mv);
    }
    b = sxy / sxx;
    for (i = 0; i < n; i++) {
        long double r = v[i] - mv - b * ((long double)t[i] - mt);
        rss += r * r;
    }
    *slope_per_h = b * H_MS;
    *sigma_per_h = sqrtl(rss / (n - 2) / sxx) * H_MS;
    *t_zero = mt - mv / b;
}

static void series_fit_matches_long_double(void **state)
{
    struct smamid_series_point buf[400];
    struct smamid_series s;
    struct smamid_series_fit f;
    int64_t t[360];
    int32_t v[360];
    long double slope, sigma, tz;
    int i;

    (void)state;
    assert_int_equal(smamid_series_init(&s, buf, 400, (uint32_t)H_MS), 0);
    /* 0.5 gon/h from −0.3 gon, 2 mgon of noise, a point every 10 s over an hour,
     * on a clock that has run for a month */
    for (i = 0; i < 360; i++) {
        t[i] = 30LL * 24 * H_MS + 10000LL * i + (i % 3);
        v[i] = (int32_t)lround(-300000 + 0.5e6 * (10000.0 * i) / H_MS + 2000 * gauss());
        assert_int_equal(smamid_series_add(&s, t[i], v[i]), 0);
    }
    assert_int_equal(smamid_series_fit(&s, 0, &f), 0);
    ref_fit(t, v, 360, &slope, &sigma, &tz);
    assert_int_equal(f.points, 360);
    assert_true(fabsl(f.slope_per_h - slope) <= 1.0L);
    assert_true(fabsl(f.sigma_slope_per_h - sigma) <= 1.0L + 1e-6L * sigma);
    assert_true(fabsl((long double)f.t_zero_ms - tz) <= 2.0L);
    /* and the truth lies within 3 σ of the estimate */
    assert_true(fabsl(f.slope_per_h - 500000.0L) < 3 * sigma);
    /* σ of the slope from the noise alone: 2000 / √Sxx, Sxx = n (n² − 1) / 12 · (10 s)² */
    /* σ of the slope from the noise alone: 2000 / √Sxx, Sxx = n (n² − 1) / 12 · (10 s)²;
     * a σ estimated from 358 degrees of freedom has a relative standard error of
     * 1/√(2 · 358) = 3.7 %: allow four of them */
    assert_true(fabsl(sigma - 2000.0L / sqrtl(360.0L * (360.0L * 360 - 1) / 12 * 1e8L) * H_MS) <
                4 * 0.037L * sigma);
    assert_true(f.r2_q16 > 65000);
}

/* The fit is O(1) from running sums (libsmamid/alarm.c): points leave as
 * the window slides, the sums' origin moves when the clock passes 2^32 ms
 * (49.7 days) from it, and at every look the fit must still be the long
 * double one of the points then in the window: slope within a unit, σ within
 * 0.1 % (or a unit), the zero crossing within a few ms. 55 days of a point
 * every 10 s, a velocity that changes every day, on a clock of a year. */
static void series_fit_slides_and_rebases(void **state)
{
    static struct smamid_series_point buf[400];
    struct smamid_series s;
    struct smamid_series_fit f;
    int64_t t[400], start = 365LL * 24 * H_MS;
    int32_t v[400];
    long double slope, sigma, tz;
    int i, k, looks = 0;
    double value = -2e6;

    (void)state;
    assert_int_equal(smamid_series_init(&s, buf, 400, (uint32_t)H_MS), 0);
    for (i = 0; i < 55 * 24 * 360; i++) {
        int64_t ti = start + 10000LL * i + (i % 5);
        /* −0.6, −0.2, +0.2, +0.6 gon/h, a day each */
        double rate = ((i / (24 * 360)) % 4 - 1.5) * 0.4e6;

        value += rate * 10000.0 / H_MS;
        assert_int_equal(smamid_series_add(&s, ti, (int32_t)lround(value + 800 * gauss())), 0);
        if (i % 47111 != 47110)
            continue;
        for (k = 0; k < s.n; k++) {
            t[k] = s.buf[(s.head + k) % s.cap].t_ms;
            v[k] = s.buf[(s.head + k) % s.cap].value;
        }
        assert_int_equal(smamid_series_fit(&s, 0, &f), 0);
        ref_fit(t, v, s.n, &slope, &sigma, &tz);
        if (fabsl(f.slope_per_h - slope) > 1.0L ||
            fabsl(f.sigma_slope_per_h - sigma) > 1.0L + 1e-3L * sigma ||
            fabsl((long double)f.t_zero_ms - tz) > 4.0L)
            fail_msg("look %d (%d points): slope %ld (%.3Lf), sigma %lu (%.3Lf), zero %lld (%.1Lf)",
                     looks, s.n, (long)f.slope_per_h, slope, (unsigned long)f.sigma_slope_per_h,
                     sigma, (long long)f.t_zero_ms, tz);
        looks++;
    }
    assert_int_equal(looks, 10);
    /* the sums' origin moved on: a rebase happened and the fits held */
    assert_true(s.t0 > start);
}

/* A line with no noise over 360 points: N_xy² / D is past 2^64 there, so the
 * residual comes from the library's float; σ stays within 2^-15 of the slope. */
static void series_fit_of_a_clean_long_line(void **state)
{
    static struct smamid_series_point buf[400];
    struct smamid_series s;
    struct smamid_series_fit f;
    int i;

    (void)state;
    assert_int_equal(smamid_series_init(&s, buf, 400, (uint32_t)H_MS), 0);
    for (i = 0; i < 360; i++)
        assert_int_equal(smamid_series_add(&s, 10000LL * i, -300000 + 1389 * i), 0);
    assert_int_equal(smamid_series_fit(&s, 0, &f), 0);
    /* 1389 µgon per 10 s = 500 040 µgon/h */
    assert_int_equal(f.slope_per_h, 500040);
    assert_true(f.sigma_slope_per_h <= 500040u / 32768u + 1u);
    assert_int_equal(f.r2_q16, 65536);
}

static void series_exact_line_and_window(void **state)
{
    struct smamid_series_point buf[8];
    struct smamid_series s;
    struct smamid_series_fit f;
    int i;

    (void)state;
    assert_int_equal(smamid_series_init(&s, buf, 8, 60000), 0);
    assert_int_equal(smamid_series_fit(&s, 0, &f), SMAMID_ETOOFEW);
    /* v = 1000 − 36 000 µgon/h: −10 per second, zero at t = 100 s */
    for (i = 0; i < 20; i++)
        assert_int_equal(smamid_series_add(&s, 1000LL * i, 1000 - 10 * i), 0);
    /* capacity 8 keeps t = 12..19 s */
    assert_int_equal(s.n, 8);
    assert_int_equal(smamid_series_fit(&s, 0, &f), 0);
    assert_int_equal(f.slope_per_h, -36000);
    assert_int_equal(f.sigma_slope_per_h, 0);
    assert_int_equal(f.r2_q16, 65536);
    assert_int_equal(f.t_zero_ms, 100000);
    assert_int_equal(f.span_ms, 7000);
    assert_int_equal(f.t_mid_ms, 15500);
    assert_int_equal(smamid_series_fit(&s, 7001, &f), SMAMID_ETOOFEW);
    /* a gap longer than the window: everything older leaves */
    assert_int_equal(smamid_series_add(&s, 200000, 5), 0);
    assert_int_equal(s.n, 1);
    assert_int_equal(smamid_series_add(&s, 199999, 5), SMAMID_EINVAL);
    assert_int_equal(smamid_series_init(&s, buf, 2, 1000), SMAMID_EINVAL);
}

/* The limits are the build's (smamid/version.h, or the compiler's -D: the
 * alarm_limits test builds this file with 6 levels and 8192 points): a
 * config with every level passes, one more fails; the longest series opens,
 * one point more does not. */
static void build_time_limits(void **state)
{
    static struct smamid_series_point big[SMAMID_SERIES_MAX_POINTS];
    struct smamid_alarm_cfg c;
    struct smamid_series s;
    int k;

    (void)state;
    memset(&c, 0, sizeof(c));
    c.nlevels = SMAMID_ALARM_MAX_LEVELS;
    for (k = 0; k < SMAMID_ALARM_MAX_LEVELS; k++) {
        c.level[k].raise = 1000 * (k + 1);
        c.level[k].clear = 1000 * (k + 1) - 100;
    }
    assert_int_equal(smamid_alarm_check(&c), 0);
    assert_int_equal(smamid_series_init(&s, big, SMAMID_SERIES_MAX_POINTS, 1000), 0);
    assert_int_equal(smamid_series_init(&s, big, SMAMID_SERIES_MAX_POINTS + 1u, 1000),
                     SMAMID_EINVAL);
    print_message("alarm levels %d, series points %u\n", SMAMID_ALARM_MAX_LEVELS,
                  (unsigned)SMAMID_SERIES_MAX_POINTS);
}

static void data_quality_values(void **state)
{
    const int32_t level[3] = {0, 0, 1000000}, hit[3] = {300000, -200000, 1100000};
    int32_t d;
    long double n = sqrtl(300000.0L * 300000 + 200000.0L * 200000 + 1100000.0L * 1100000);

    (void)state;
    assert_int_equal(smamid_norm_departure_ug(level, &d), 0);
    assert_int_equal(d, 0);
    assert_int_equal(smamid_norm_departure_ug(hit, &d), 0);
    assert_true(fabsl(d - (n - 1e6L)) <= 1.0L);
    assert_int_equal(smamid_temp_excursion_mdegc(25000, -10000, 40000, &d), 0);
    assert_int_equal(d, 0);
    assert_int_equal(smamid_temp_excursion_mdegc(-12500, -10000, 40000, &d), 0);
    assert_int_equal(d, 2500);
    assert_int_equal(smamid_temp_excursion_mdegc(41000, -10000, 40000, &d), 0);
    assert_int_equal(d, 1000);
    assert_int_equal(smamid_temp_excursion_mdegc(0, 1, 0, &d), SMAMID_EINVAL);
}

static void tilt_between_matches_long_double(void **state)
{
    int32_t a[3], b[3], got;
    long double worst = 0;
    int i, k;

    (void)state;
    for (i = 0; i < 20000; i++) {
        long double ra[3], rb[3], cr[3], dot = 0, cn, ref;

        for (k = 0; k < 3; k++) {
            a[k] = (int32_t)lround(1e6 * gauss());
            /* half of the pairs nearly parallel: the tilts a monitor sees */
            b[k] = i % 2 ? (int32_t)lround(a[k] + 100 * gauss()) : (int32_t)lround(1e6 * gauss());
            ra[k] = a[k];
            rb[k] = b[k];
        }
        cr[0] = ra[1] * rb[2] - ra[2] * rb[1];
        cr[1] = ra[2] * rb[0] - ra[0] * rb[2];
        cr[2] = ra[0] * rb[1] - ra[1] * rb[0];
        for (k = 0; k < 3; k++)
            dot += ra[k] * rb[k];
        cn = sqrtl(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);
        ref = atan2l(cn, dot) * UGON_PER_RAD;
        assert_int_equal(smamid_tilt_between(a, b, &got), 0);
        if (fabsl(got - ref) > worst)
            worst = fabsl(got - ref);
    }
    print_message("tilt_between: max error %.3Lf ugon\n", worst);
    assert_true(worst <= 2.0L);
    a[0] = a[1] = a[2] = 0;
    assert_int_equal(smamid_tilt_between(a, b, &got), SMAMID_EDOMAIN);
    a[0] = (1 << 28) + 1;
    assert_int_equal(smamid_tilt_between(a, b, &got), SMAMID_EINVAL);
}

/* --- one unit ------------------------------------------------------------- */

static struct smamid_series_point rate_buf[720], inv_buf[720];

static struct smamid_unit_alarm_cfg unit_cfg(void)
{
    struct smamid_unit_alarm_cfg c;

    memset(&c, 0, sizeof(c));
    c.q[SMAMID_AQ_CHANGE_H1] = three_levels(0, 0);
    c.q[SMAMID_AQ_RATE].nlevels = 1;
    c.q[SMAMID_AQ_RATE].flags = SMAMID_ALARM_ABS;
    c.q[SMAMID_AQ_RATE].level[0].raise = 200000; /* 0.2 gon/h */
    c.q[SMAMID_AQ_RATE].level[0].clear = 100000;
    c.rate_of = SMAMID_AQ_CHANGE_H1;
    c.rate_window_ms = 1800000;
    c.rate_min_span_ms = 900000;
    c.q[SMAMID_AQ_OFFLINE].nlevels = 1;
    c.q[SMAMID_AQ_OFFLINE].level[0].raise = 1;
    c.q[SMAMID_AQ_OFFLINE].level[0].clear = 1;
    c.q[SMAMID_AQ_OFFLINE].level[0].raise_hold_ms = 60000;
    c.q[SMAMID_AQ_SATURATION] = c.q[SMAMID_AQ_OFFLINE];
    c.q[SMAMID_AQ_SATURATION].level[0].raise_hold_ms = 0;
    c.q[SMAMID_AQ_NORM].nlevels = 1;
    c.q[SMAMID_AQ_NORM].level[0].raise = 20000; /* 20 mg */
    c.q[SMAMID_AQ_NORM].level[0].clear = 15000;
    c.q[SMAMID_AQ_TEMPERATURE].nlevels = 1;
    c.q[SMAMID_AQ_TEMPERATURE].level[0].raise = 1;
    c.q[SMAMID_AQ_TEMPERATURE].level[0].clear = 1;
    c.temp_min_mdegc = -10000;
    c.temp_max_mdegc = 40000;
    return c;
}

static struct smamid_alarm_input still_input(int64_t t, int32_t change)
{
    struct smamid_alarm_input in;

    memset(&in, 0, sizeof(in));
    in.time_ms = t;
    in.online = 1;
    in.have_change = 1;
    in.change_ugon[0] = change;
    in.acc_ug[2] = 1000000;
    in.temp_mdegc = 20000;
    return in;
}

/* A creep of 0.5 gon/h from t = 1 h: the rate alarm is raised once the
 * velocity over the window passes 0.2 gon/h, and the change levels at
 * 0.3/0.6/1.0 gon when the physics says, within one window (10 s). */
static void unit_creep_raises_rate_and_levels(void **state)
{
    struct smamid_unit_alarm_cfg c = unit_cfg();
    struct smamid_unit_alarms ua;
    struct smamid_alarm_event ev[SMAMID_AQ_COUNT];
    int64_t t, raised[4] = {0, 0, 0, 0}, rate_raised = 0;
    int n, i;

    (void)state;
    assert_int_equal(smamid_unit_alarms_init(&ua, &c, rate_buf, 720, NULL, 0), 0);
    for (t = 0; t <= 4 * H_MS; t += 10000) {
        double truth = t < H_MS ? 0 : 0.5e6 * (double)(t - H_MS) / H_MS;
        struct smamid_alarm_input in = still_input(t, (int32_t)lround(truth + 600 * gauss()));

        n = smamid_unit_alarms_update(&ua, &c, &in, ev, SMAMID_AQ_COUNT);
        assert_true(n >= 0);
        for (i = 0; i < n; i++) {
            assert_true(ev[i].to > ev[i].from); /* nothing clears on the way up */
            if (ev[i].quantity == SMAMID_AQ_CHANGE_H1)
                raised[ev[i].to] = t;
            else if (ev[i].quantity == SMAMID_AQ_RATE)
                rate_raised = t;
            else
                fail_msg("unexpected alarm on quantity %d", ev[i].quantity);
        }
    }
    /* 0.3 gon at 1.6 h, 0.6 at 2.2 h, 1.0 at 3 h */
    assert_true(llabs(raised[1] - (H_MS + 6 * H_MS / 10)) <= 10000);
    assert_true(llabs(raised[2] - (H_MS + 12 * H_MS / 10)) <= 10000);
    assert_true(llabs(raised[3] - 3 * H_MS) <= 10000);
    /* the window's slope reaches 0.2 gon/h when the creep has filled 40 % of the
     * 30-minute window — after 0.4 · 30 = 12 min, but never before the minimum
     * span; the fit of a ramp into a window is (w − τ)²-shaped so allow a few minutes */
    assert_true(rate_raised > H_MS && rate_raised < H_MS + 20 * 60000);
    assert_true(ua.have_rate);
    assert_true(labs(ua.rate_fit.slope_per_h - 500000) < 3 * (long)ua.rate_fit.sigma_slope_per_h + 1);
    assert_int_equal(smamid_unit_alarms_level(&ua), 3);
}

static void unit_quality_alarms(void **state)
{
    struct smamid_unit_alarm_cfg c = unit_cfg();
    struct smamid_unit_alarms ua;
    struct smamid_alarm_event ev[SMAMID_AQ_COUNT];
    struct smamid_alarm_input in;
    int64_t t;
    int n;

    (void)state;
    assert_int_equal(smamid_unit_alarms_init(&ua, &c, rate_buf, 720, NULL, 0), 0);
    /* offline for 59 s: nothing; at 60 s: raised; first answer: cleared */
    for (t = 0; t < 60000; t += 1000) {
        in = still_input(t, 0);
        in.online = 0;
        assert_int_equal(smamid_unit_alarms_update(&ua, &c, &in, ev, SMAMID_AQ_COUNT), 0);
    }
    in.time_ms = 60000;
    assert_int_equal(smamid_unit_alarms_update(&ua, &c, &in, ev, SMAMID_AQ_COUNT), 1);
    assert_int_equal(ev[0].quantity, SMAMID_AQ_OFFLINE);
    assert_int_equal(ev[0].to, 1);
    in = still_input(61000, 0);
    assert_int_equal(smamid_unit_alarms_update(&ua, &c, &in, ev, SMAMID_AQ_COUNT), 1);
    assert_int_equal(ev[0].quantity, SMAMID_AQ_OFFLINE);
    assert_int_equal(ev[0].to, 0);
    /* a blow: saturated and |a| 30 mg off at once, two events */
    in = still_input(62000, 0);
    in.saturated = 1;
    in.acc_ug[2] = 1030000;
    n = smamid_unit_alarms_update(&ua, &c, &in, ev, SMAMID_AQ_COUNT);
    assert_int_equal(n, 2);
    assert_int_equal(ev[0].quantity, SMAMID_AQ_SATURATION);
    assert_int_equal(ev[1].quantity, SMAMID_AQ_NORM);
    assert_int_equal(ev[1].value, 30000);
    /* too hot, and less room than one event per watched quantity: nothing
     * moves (a level raised without its event would never be told); with the
     * room, the same window raises it */
    in = still_input(63000, 0);
    in.temp_mdegc = 45000;
    in.saturated = 1;
    in.acc_ug[2] = 1030000;
    assert_true(smamid_unit_alarms_room(&c) > 2 && smamid_unit_alarms_room(&c) <= SMAMID_AQ_COUNT);
    assert_int_equal(smamid_unit_alarms_update(&ua, &c, &in, ev, smamid_unit_alarms_room(&c) - 1),
                     SMAMID_ENOSPACE);
    assert_int_equal(ua.st[SMAMID_AQ_TEMPERATURE].level, 0);
    assert_int_equal(smamid_unit_alarms_update(&ua, &c, &in, ev, smamid_unit_alarms_room(&c)), 1);
    assert_int_equal(ev[0].quantity, SMAMID_AQ_TEMPERATURE);
    assert_int_equal(ua.st[SMAMID_AQ_TEMPERATURE].level, 1);
    in.time_ms = 62999;
    assert_int_equal(smamid_unit_alarms_update(&ua, &c, &in, ev, SMAMID_AQ_COUNT), SMAMID_EINVAL);
}

/* A window without a change (no angle from it) holds the change and velocity
 * alarms; a new baseline starts the velocity again. */
static void unit_hold_and_new_baseline(void **state)
{
    struct smamid_unit_alarm_cfg c = unit_cfg();
    struct smamid_unit_alarms ua;
    struct smamid_alarm_event ev[SMAMID_AQ_COUNT];
    struct smamid_alarm_input in;
    int64_t t;

    (void)state;
    assert_int_equal(smamid_unit_alarms_init(&ua, &c, rate_buf, 720, NULL, 0), 0);
    for (t = 0; t <= H_MS; t += 10000) {
        in = still_input(t, (int32_t)(0.5e6 * (double)t / H_MS) + 400000);
        assert_true(smamid_unit_alarms_update(&ua, &c, &in, ev, SMAMID_AQ_COUNT) >= 0);
    }
    assert_int_equal(ua.st[SMAMID_AQ_CHANGE_H1].level, 2);
    assert_int_equal(ua.st[SMAMID_AQ_RATE].level, 1);
    /* no change known: nothing clears, the velocity window keeps its points */
    in = still_input(t, 0);
    in.have_change = 0;
    assert_int_equal(smamid_unit_alarms_update(&ua, &c, &in, ev, SMAMID_AQ_COUNT), 0);
    assert_int_equal(ua.st[SMAMID_AQ_CHANGE_H1].level, 2);
    assert_true(ua.have_rate);
    assert_int_equal(ua.rate.n, 181);
    /* a new baseline: the change is 0 again (and clears), the velocity starts over */
    in = still_input(t + 10000, 0);
    in.new_baseline = 1;
    assert_true(smamid_unit_alarms_update(&ua, &c, &in, ev, SMAMID_AQ_COUNT) >= 1);
    assert_int_equal(ua.st[SMAMID_AQ_CHANGE_H1].level, 0);
    assert_int_equal(ua.rate.n, 1);
    assert_false(ua.have_rate);
}

/*
 * Tertiary creep to failure at t_f (Fukuzono 1985, α = 2): v = 1 / (A (t_f − t)),
 * so 1/v = A (t_f − t) is a line reaching 0 at t_f, and the tilt is
 * θ(t) = (1/A) ln(t_f / (t_f − t)). From 0.05 gon/h at t = 0, t_f = 48 h.
 * With 0.5 mgon of noise per 10-s window the forecast, made from the
 * velocities of 1-h windows placed at their mean times, must find t_f.
 */
static void fukuzono_finds_the_time_of_failure(void **state)
{
    struct smamid_unit_alarm_cfg c = unit_cfg();
    struct smamid_unit_alarms ua;
    struct smamid_alarm_event ev[SMAMID_AQ_COUNT];
    const double tf_h = 48, v0 = 0.05e6; /* µgon/h */
    const double a = 1 / (v0 * tf_h);     /* 1/v = a (t_f − t), h/µgon per h */
    int64_t t, first = -1;
    int forecasts = 0;

    (void)state;
    c.q[SMAMID_AQ_CHANGE_H1].nlevels = 0;
    c.q[SMAMID_AQ_RATE].nlevels = 0;
    c.rate_window_ms = (uint32_t)H_MS;
    c.rate_min_span_ms = (uint32_t)(H_MS / 2);
    c.forecast_min_rate_ugon_h = 50000;
    c.forecast_min_points = 8;
    c.forecast_window_ms = (uint32_t)(12 * H_MS);
    assert_int_equal(smamid_unit_alarms_init(&ua, &c, rate_buf, 720, inv_buf, 720), 0);
    for (t = 0; t <= 46 * H_MS; t += 60000) {
        double th = (double)t / H_MS, theta = log(tf_h / (tf_h - th)) / a;
        struct smamid_alarm_input in = still_input(t, (int32_t)lround(theta + 500 * gauss()));

        assert_true(smamid_unit_alarms_update(&ua, &c, &in, ev, SMAMID_AQ_COUNT) >= 0);
        if (ua.have_forecast) {
            forecasts++;
            if (first < 0)
                first = t;
            if (t >= 24 * H_MS) {
                double err_h = (double)(ua.forecast.failure_ms - (int64_t)(tf_h * H_MS)) / H_MS;

                /* within 5 % of the time still left */
                if (fabs(err_h) > 0.05 * (tf_h - th))
                    fail_msg("at %.1f h: forecast %+.2f h off", th, err_h);
            }
        }
    }
    print_message("fukuzono: first forecast at %.1f h, %d forecasts, last %.3f h (truth 48), "
                  "r2 %.4f\n", (double)first / H_MS, forecasts,
                  (double)ua.forecast.failure_ms / H_MS, ua.forecast.r2_q16 / 65536.0);
    assert_true(ua.have_forecast);
    assert_true(first >= 0 && first < 24 * H_MS);
    assert_true(ua.forecast.r2_q16 > 62000);
}

/* A steady creep (constant velocity) is not a failure in view. */
static void fukuzono_silent_on_steady_creep(void **state)
{
    struct smamid_unit_alarm_cfg c = unit_cfg();
    struct smamid_unit_alarms ua;
    struct smamid_alarm_event ev[SMAMID_AQ_COUNT];
    int64_t t;
    int forecasts = 0, updates = 0;

    (void)state;
    c.q[SMAMID_AQ_CHANGE_H1].nlevels = 0;
    c.rate_window_ms = (uint32_t)H_MS;
    c.rate_min_span_ms = (uint32_t)(H_MS / 2);
    c.forecast_min_rate_ugon_h = 50000;
    c.forecast_min_points = 8;
    c.forecast_window_ms = (uint32_t)(12 * H_MS);
    assert_int_equal(smamid_unit_alarms_init(&ua, &c, rate_buf, 720, inv_buf, 720), 0);
    for (t = 0; t <= 24 * H_MS; t += 60000) {
        struct smamid_alarm_input in =
            still_input(t, (int32_t)lround(0.5e6 * (double)t / H_MS + 500 * gauss()));

        assert_true(smamid_unit_alarms_update(&ua, &c, &in, ev, SMAMID_AQ_COUNT) >= 0);
        updates++;
        forecasts += ua.have_forecast;
    }
    print_message("steady creep: %d forecasts in %d updates\n", forecasts, updates);
    assert_true(forecasts <= updates / 20);
}

/* The velocity's σ from the running sums against a two-pass long-double
 * reference (the residuals about the fitted line, then
 * σ_b = √(RSS / (n − 2) / Σ(t − t̄)²)): clean long windows of a fast line
 * (20 gon/h, 4096 points a second apart, ±60 µgon of noise), whose residual
 * part is below 2^-32 of the sums. In a float's 32 bits the difference of
 * two nearly equal sums lost it, and σ came out 0 where it is 2-4 /h. */
static void slope_sigma_of_clean_long_windows(void **state)
{
    static struct smamid_series_point buf[4096];
    struct smamid_series s;
    struct smamid_series_fit f;
    int w, i, zeros = 0;
    double worst = 0;

    (void)state;
    for (w = 0; w < 200; w++) {
        long double st = 0, sy = 0, sxx = 0, sxy = 0, rss = 0, b, ref;
        static int32_t y[4096];
        uint64_t r = 88172645463325252u + (uint64_t)w;

        assert_int_equal(smamid_series_init(&s, buf, 4096, 5000000), 0);
        for (i = 0; i < 4096; i++) {
            r ^= r << 13;
            r ^= r >> 7;
            r ^= r << 17;
            y[i] = (int32_t)(20000000.0 * i / 3600 + (double)(r % 121) - 60 + 1000 * w);
            assert_int_equal(smamid_series_add(&s, (int64_t)i * 1000 + 7 * w, y[i]), 0);
            st += i;
            sy += y[i];
        }
        for (i = 0; i < 4096; i++) {
            long double dt = i - st / 4096;

            sxx += dt * dt;
            sxy += dt * (y[i] - sy / 4096);
        }
        b = sxy / sxx;
        for (i = 0; i < 4096; i++) {
            long double e = (y[i] - sy / 4096) - b * (i - st / 4096);

            rss += e * e;
        }
        /* per second in the sums' time (1 point a second): ·3600 per hour */
        ref = sqrtl(rss / 4094 / sxx) * 3600;
        assert_int_equal(smamid_series_fit(&s, 0, &f), 0);
        zeros += f.sigma_slope_per_h == 0;
        if (fabsl((long double)f.sigma_slope_per_h - ref) > worst)
            worst = (double)fabsl((long double)f.sigma_slope_per_h - ref);
        assert_true(ref > 1.5);
        /* the library's σ is rounded to a whole unit an hour */
        assert_true(fabsl((long double)f.sigma_slope_per_h - ref) <= 0.5 + 1e-6 * ref);
    }
    print_message("200 windows: σ 0 in %d, worst |σ − reference| %.3f /h\n", zeros, worst);
    assert_int_equal(zeros, 0);
}

/* Levels stated in σ as well (smamid_unit_alarms_update_sigma): change
 * levels at 0.3/0.6/1.0 gon (clear 0.05 below) and 5/6/7 σ. With σ = 0.1
 * gon the first level needs max(0.3, 0.5) = 0.5 gon and clears below 0.45,
 * the second max(0.6, 0.6) = 0.6, the third 1.0 (7σ = 0.7 is below it);
 * with σ unknown (0) the level holds: neither raised nor cleared. */
static void levels_in_sigma(void **state)
{
    struct smamid_unit_alarm_cfg c = unit_cfg();
    struct smamid_alarm_sigma sg;
    struct smamid_unit_alarms ua;
    struct smamid_alarm_event ev[SMAMID_AQ_COUNT];
    static const int32_t v[] = {400000, 520000, 610000, 460000, 440000};
    static const int lvl[] = {0, 1, 2, 1, 0};
    int i, n;

    (void)state;
    memset(&sg, 0, sizeof(sg));
    sg.times_q4[SMAMID_AQ_CHANGE_H1][0] = 5 * 16;
    sg.times_q4[SMAMID_AQ_CHANGE_H1][1] = 6 * 16;
    sg.times_q4[SMAMID_AQ_CHANGE_H1][2] = 7 * 16;
    sg.sigma[SMAMID_AQ_CHANGE_H1] = 100000;
    assert_int_equal(smamid_unit_alarms_init(&ua, &c, rate_buf, 720, NULL, 0), 0);
    for (i = 0; i < 5; i++) {
        struct smamid_alarm_input in = still_input((int64_t)i * 1000, v[i]);

        n = smamid_unit_alarms_update_sigma(&ua, &c, &sg, &in, ev, SMAMID_AQ_COUNT);
        assert_true(n >= 0);
        assert_int_equal(ua.st[SMAMID_AQ_CHANGE_H1].level, lvl[i]);
        if (i == 1) { /* the event says the threshold used */
            assert_int_equal(n, 1);
            assert_int_equal(ev[0].threshold, 500000);
        }
    }
    /* σ not known: level 0 stays at 0.7 gon (above every gon threshold but
     * the third), and level 1, once raised, stays at 0 gon */
    sg.sigma[SMAMID_AQ_CHANGE_H1] = 0;
    assert_int_equal(smamid_unit_alarms_init(&ua, &c, rate_buf, 720, NULL, 0), 0);
    {
        struct smamid_alarm_input in = still_input(0, 700000);

        assert_int_equal(smamid_unit_alarms_update_sigma(&ua, &c, &sg, &in, ev, SMAMID_AQ_COUNT), 0);
        assert_int_equal(ua.st[SMAMID_AQ_CHANGE_H1].level, 0);
        sg.sigma[SMAMID_AQ_CHANGE_H1] = 100000;
        in = still_input(1000, 520000);
        assert_int_equal(smamid_unit_alarms_update_sigma(&ua, &c, &sg, &in, ev, SMAMID_AQ_COUNT), 1);
        sg.sigma[SMAMID_AQ_CHANGE_H1] = 0;
        in = still_input(2000, 0);
        assert_int_equal(smamid_unit_alarms_update_sigma(&ua, &c, &sg, &in, ev, SMAMID_AQ_COUNT), 0);
        assert_int_equal(ua.st[SMAMID_AQ_CHANGE_H1].level, 1);
    }
    /* a σ so large every threshold saturates: the levels stay apart, no overflow */
    sg.sigma[SMAMID_AQ_CHANGE_H1] = UINT32_MAX;
    assert_int_equal(smamid_unit_alarms_init(&ua, &c, rate_buf, 720, NULL, 0), 0);
    {
        struct smamid_alarm_input in = still_input(0, INT32_MAX - 1);

        assert_int_equal(smamid_unit_alarms_update_sigma(&ua, &c, &sg, &in, ev, SMAMID_AQ_COUNT), 1);
        assert_int_equal(ua.st[SMAMID_AQ_CHANGE_H1].level, 3);
    }
    assert_int_equal(smamid_unit_alarms_update_sigma(&ua, &c, NULL, NULL, ev, 8), SMAMID_ENULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(check_rejects_bad_configs),
        cmocka_unit_test(levels_in_sigma),
        cmocka_unit_test(slope_sigma_of_clean_long_windows),
        cmocka_unit_test(build_time_limits),
        cmocka_unit_test(level_thresholds_and_hysteresis),
        cmocka_unit_test(escalation_and_deescalation_in_one_event),
        cmocka_unit_test(hold_times),
        cmocka_unit_test(hold_counts_from_each_levels_own_start),
        cmocka_unit_test(noise_with_and_without_hysteresis),
        cmocka_unit_test(restore_without_duplicate_raise),
        cmocka_unit_test(time_must_not_go_back),
        cmocka_unit_test(series_fit_matches_long_double),
        cmocka_unit_test(series_fit_slides_and_rebases),
        cmocka_unit_test(series_fit_of_a_clean_long_line),
        cmocka_unit_test(series_exact_line_and_window),
        cmocka_unit_test(data_quality_values),
        cmocka_unit_test(tilt_between_matches_long_double),
        cmocka_unit_test(unit_creep_raises_rate_and_levels),
        cmocka_unit_test(unit_quality_alarms),
        cmocka_unit_test(unit_hold_and_new_baseline),
        cmocka_unit_test(fukuzono_finds_the_time_of_failure),
        cmocka_unit_test(fukuzono_silent_on_steady_creep),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
