/* SPDX-License-Identifier: MIT */
/* The in-place thermal fit (host/host_thermal.c) on series made here from
 * the model it assumes, with known truths: an apparent tilt of k gon per
 * degC of the unit's temperature through a first-order lag τ, white noise,
 * and a trend. The truth is the generator's parameter, never the code's
 * output: the fit must find the lag on its grid, k within 3 of its σ, the
 * trend within 3 of its σ, take the heat out and keep the movement, and
 * refuse a period whose temperature hardly moved or whose slope moved. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "host_field.h"
#include "host_thermal.h"

#define DAY 86400.0
#define STEP 600.0 /* a result every 10 minutes */
#define PI 3.14159265358979323846

struct truth {
    double k[2], tau_s, trend_gon_day, noise_gon, daily_c, front_c;
};

/* The unit's reading: a daily cycle and a slower swing; the sensor behind it */
static double reading(const struct truth *tr, double t)
{
    return 15 + tr->daily_c / 2 * sin(2 * PI * t / DAY) + tr->front_c * sin(2 * PI * t / (3.3 * DAY));
}

/* Feed `days` of results; comp gets the last compensated change, ret the
 * largest |compensated - truth| after the period (the heat left over). */
static int run(struct host_thermal *th, const struct truth *tr, double days, double *left,
               int *ended_at)
{
    uint64_t rng = 12345;
    long double lag = reading(tr, 0);
    double t, worst = 0;
    int ended = 0;

    host_thermal_start(th, 7 * DAY, 3, 0.02);
    for (t = 0; t <= days * DAY; t += STEP) {
        double T = reading(tr, t), c[2], comp[2], sig[2], move = tr->trend_gon_day * t / DAY;
        int a;

        lag = tr->tau_s > 0 ? T + (lag - T) * expl(-(long double)STEP / tr->tau_s) : T;
        for (a = 0; a < 2; a++)
            c[a] = tr->k[a] * (double)(lag - 15) + (a == 0 ? move : 0) +
                   tr->noise_gon * host_field_gauss(&rng);
        if (host_thermal_update(th, t, T, c, comp, sig) && !ended) {
            ended = 1;
            *ended_at = (int)(t / DAY + 0.5);
        }
        /* after the fit: what is left is the movement since the period began */
        if (th->valid && !th->learning) {
            double err = fabs(comp[0] - move);

            worst = err > worst ? err : worst;
        }
    }
    *left = worst;
    return ended;
}

static void finds_the_lag_and_takes_the_heat_out(void **state)
{
    /* 0.05 gon/degC (a 1 mg/degC offset at level), 1.5 h behind, 20 degC days */
    const struct truth tr = {{0.05, -0.02}, 1.5 * 3600, 0, 0.01, 20, 6};
    struct host_thermal th;
    double left;
    int at = 0;

    (void)state;
    assert_true(run(&th, &tr, 30, &left, &at));
    assert_int_equal(at, 7);
    assert_true(th.valid);
    assert_string_equal(th.why, "");
    assert_true(fabs(host_thermal_tau_s(&th) - tr.tau_s) < 1);
    assert_true(fabs(th.k_gon_per_c[0] - tr.k[0]) < 3 * th.sigma_k[0]);
    assert_true(fabs(th.k_gon_per_c[1] - tr.k[1]) < 3 * th.sigma_k[1]);
    assert_true(th.sigma_k[0] < 0.001); /* 1000 results of 0.01 gon over 26 degC */
    /* the raw change swings k x 26 degC = 1.3 gon; what is left is the noise
     * (0.01 gon: 5 sigma over 3000 results is 0.05) */
    assert_true(left < 0.05);
}

static void keeps_a_slow_movement(void **state)
{
    /* 0.01 gon/day, half the refusal's limit: the trend term takes it, not k */
    const struct truth tr = {{0.04, 0.03}, 0.5 * 3600, 0.01, 0.01, 15, 5};
    struct host_thermal th;
    double left;
    int at = 0;

    (void)state;
    assert_true(run(&th, &tr, 30, &left, &at));
    assert_true(th.valid);
    assert_true(fabs(th.trend_gon_day[0] - tr.trend_gon_day) < 3 * th.sigma_trend[0]);
    assert_true(fabs(th.k_gon_per_c[0] - tr.k[0]) < 3 * th.sigma_k[0]);
    /* 30 days on, the compensated change is the 0.3 gon moved, not 0.3 +- heat */
    assert_true(left < 0.05);
}

/* Eight days of tr: the period's fit refused with these words, and learning again */
static void refused(const struct truth *tr, const char *words1, const char *words2)
{
    struct host_thermal th;
    double left;
    int at = 0;

    assert_true(run(&th, tr, 8, &left, &at));
    assert_false(th.valid);
    assert_non_null(strstr(th.why, words1));
    assert_non_null(strstr(th.why, words2));
    assert_int_equal(th.refusals, 1);
    assert_true(th.learning);
}

static void refuses_a_period_the_heat_cannot_tell(void **state)
{
    /* 1.5 degC of swing: under the 3 degC asked */
    const struct truth tr = {{0.05, 0.05}, 0, 0, 0.01, 1, 0.25};

    (void)state;
    refused(&tr, "the temperature moved 1.", "3.0 needed");
}

static void refuses_a_period_the_slope_moved_in(void **state)
{
    /* 0.1 gon/day: five times the limit, far beyond its σ */
    const struct truth tr = {{0.05, 0.0}, 3600, 0.1, 0.01, 20, 5};

    (void)state;
    refused(&tr, "the unit moved: +0.1", "about x");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(finds_the_lag_and_takes_the_heat_out),
        cmocka_unit_test(keeps_a_slow_movement),
        cmocka_unit_test(refuses_a_period_the_heat_cannot_tell),
        cmocka_unit_test(refuses_a_period_the_slope_moved_in),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
