/* SPDX-License-Identifier: MIT */
/*
 * Windows merged by the gateway (gateway/gw_average.c): the merge must be the
 * window the unit would have reported had it taken all those samples at once.
 * The reference is exact: the samples are drawn here, each window's registers
 * made from them as the unit firmware makes them (smamid_stats, the first
 * ⌊n/2⌋ accumulated on their own, smamid_stats_half_diff), and the merge is
 * compared with the library's statistics of all the samples concatenated. The
 * truth sweeps three codes over the merge (a slope that heats through a long
 * publish interval), at 0.1 count of noise: the case the halves are for.
 * Tolerances: the registers round each mean and halves' difference to 1 µg
 * and σ to 1/256 µg, so a merge's mean is within 0.5 µg of the exact one and
 * its halves within 1.5 µg (half a µg from each half's mean and from the
 * straddled window's difference); smamid_mean_estimate_halves allows 2 µg for
 * that rounding.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "gw_average.h"
#include "mc.h"

#define MAX_SAMPLES 4096

struct sweep {
    int32_t ug[MAX_SAMPLES][3];
    uint32_t n;
};

/* n samples: the truth from 300 codes to 303 across the merge, per axis a
 * different start, 0.1 count of noise, rounded to counts of 1024 LSb/g */
static void draw(struct sweep *s, uint32_t n, uint64_t seed)
{
    struct mc_rng r = {seed};
    struct smamid_conv conv;
    uint32_t k;
    int i;

    smamid_conv_init(&conv, 1024);
    for (k = 0; k < n; k++)
        for (i = 0; i < 3; i++) {
            double x = 300 + 0.3 * i + 3.0 * k / (n - 1) + 0.1 * mc_gauss(&r);

            smamid_counts_to_ug(&conv, (int32_t)lround(x), &s->ug[k][i]);
        }
    s->n = n;
}

/* The registers of samples [from, from + count) as the unit firmware fills them */
static void window_of(const struct sweep *s, uint32_t from, uint32_t count, uint32_t seq,
                      int with_halves, struct smamid_reg_window *w)
{
    int i;

    memset(w, 0, sizeof(*w));
    for (i = 0; i < 3; i++) {
        struct smamid_stats all, first;
        struct smamid_stats_result r;
        uint32_t k;

        smamid_stats_reset(&all);
        smamid_stats_reset(&first);
        for (k = 0; k < count; k++) {
            smamid_stats_add(&all, s->ug[from + k][i]);
            if (k < count / 2)
                smamid_stats_add(&first, s->ug[from + k][i]);
        }
        assert_int_equal(smamid_stats_get(&all, &r), 0);
        w->mean_ug[i] = r.mean_ug;
        w->std_ug_q8[i] = r.std_ug_q8;
        if (count >= 2)
            assert_int_equal(smamid_stats_half_diff(&first, &all, &w->half_diff_ug[i]), 0);
    }
    w->count = count;
    w->seq = seq;
    w->temp_mdegc = 21000 + (int32_t)seq;
    w->flags = SMAMID_WIN_CALIBRATED | (with_halves ? SMAMID_WIN_HALVES : 0);
}

/* Merge windows of the given lengths (the samples in order) and compare with
 * the whole; halves: whether the merge must carry its own */
static void merge_and_check(const uint32_t *counts, unsigned nw, int no_halves_at, int halves)
{
    static struct sweep s;
    struct gw_average a = {0};
    struct smamid_reg_window w, out;
    uint32_t total = 0, from = 0;
    unsigned j;
    int i;

    for (j = 0; j < nw; j++)
        total += counts[j];
    draw(&s, total, 0x5eed0000u + total);
    for (j = 0; j < nw; j++) {
        window_of(&s, from, counts[j], 10 + j, (int)j != no_halves_at, &w);
        from += counts[j];
        assert_int_equal(gw_average_add(&a, &w), 0);
    }
    assert_int_equal(gw_average_take(&a, &w, &out), 0);
    assert_int_equal(a.n, 0);
    assert_int_equal(out.count, total);
    assert_int_equal(out.seq, 10 + nw - 1);
    assert_true(out.flags & SMAMID_WIN_CALIBRATED);
    assert_int_equal(!!(out.flags & SMAMID_WIN_HALVES), halves);
    for (i = 0; i < 3; i++) {
        struct smamid_stats all, first;
        struct smamid_stats_result r;
        int32_t d;
        uint32_t k;

        smamid_stats_reset(&all);
        smamid_stats_reset(&first);
        for (k = 0; k < total; k++) {
            smamid_stats_add(&all, s.ug[k][i]);
            if (k < total / 2)
                smamid_stats_add(&first, s.ug[k][i]);
        }
        assert_int_equal(smamid_stats_get(&all, &r), 0);
        assert_int_equal(smamid_stats_half_diff(&first, &all, &d), 0);
        /* the sweep is the point: its halves differ by 1.5 counts (1465 µg),
         * give or take what rounding to 3 or 4 codes leaves of each half */
        assert_true(d > 1000 && d < 1950);
        assert_true(abs(out.mean_ug[i] - r.mean_ug) <= 1);
        assert_true(fabs(out.std_ug_q8[i] / 256.0 - r.std_ug_q8 / 256.0) <= 0.5);
        if (halves)
            assert_true(abs(out.half_diff_ug[i] - d) <= 1.5 + 0.5); /* see the head */
        else
            assert_int_equal(out.half_diff_ug[i], 0);
    }
    gw_average_free(&a);
}

/* ⌊n/2⌋ between two windows: 8 of 40 */
static void even_count_of_windows(void **state)
{
    static const uint32_t c[] = {40, 40, 40, 40, 40, 40, 40, 40};

    (void)state;
    merge_and_check(c, 8, -1, 1);
}

/* ⌊n/2⌋ at the middle window's own half: 5 of 40, 5 of 41 (n odd), 7 of 41 */
static void odd_count_of_windows(void **state)
{
    static const uint32_t c40[] = {40, 40, 40, 40, 40}, c41[] = {41, 41, 41, 41, 41, 41, 41};

    (void)state;
    merge_and_check(c40, 5, -1, 1);
    merge_and_check(c41, 5, -1, 1);
    merge_and_check(c41, 7, -1, 1);
}

/* one window: its own halves */
static void one_window(void **state)
{
    static const uint32_t c[] = {400};

    (void)state;
    merge_and_check(c, 1, -1, 1);
}

/* windows of different lengths: exact where ⌊n/2⌋ falls between two
 * (30 + 20 | 50), else none (30 | 20 of 50 splits the 50 at 20, not 25) */
static void uneven_windows(void **state)
{
    static const uint32_t on_edge[] = {30, 20, 50}, inside[] = {30, 50, 20};

    (void)state;
    merge_and_check(on_edge, 3, -1, 1);
    merge_and_check(inside, 3, -1, 0);
}

/* a window without its halves (a version 1 unit, or a part read from 22
 * registers): the merge has none either, wherever it is */
static void a_window_without_halves(void **state)
{
    static const uint32_t c[] = {40, 40, 40, 40, 40, 40};

    (void)state;
    merge_and_check(c, 6, 0, 0);
    merge_and_check(c, 6, 5, 0);
}

/* more windows than a merge keeps for its halves: read without them, and
 * the mean and spread still right */
static void too_many_windows(void **state)
{
    struct gw_average a = {0};
    struct smamid_reg_window w, out;
    unsigned j;

    (void)state;
    memset(&w, 0, sizeof(w));
    w.count = 2;
    w.flags = SMAMID_WIN_HALVES;
    w.mean_ug[0] = 1000;
    w.std_ug_q8[0] = 256;
    for (j = 0; j <= GW_AVERAGE_HALVES_MAX; j++)
        assert_int_equal(gw_average_add(&a, &w), 0);
    assert_int_equal(gw_average_take(&a, &w, &out), 0);
    assert_false(out.flags & SMAMID_WIN_HALVES);
    assert_int_equal(out.count, 2 * (GW_AVERAGE_HALVES_MAX + 1));
    assert_int_equal(out.mean_ug[0], 1000);
    /* pooled, N windows of 2 samples each spread by 1 µg about one mean:
     * s² = Σ(c − 1)s² / (n − 1) = N / (2N − 1) */
    assert_true(fabs(out.std_ug_q8[0] / 256.0 -
                     sqrt((double)(GW_AVERAGE_HALVES_MAX + 1) / (2 * (GW_AVERAGE_HALVES_MAX + 1) - 1))) <
                0.01);
    assert_int_equal(gw_average_take(&a, &w, &out), -1);
    gw_average_free(&a);
}

/* A day of 1-s windows on a 1 g axis (publish_interval_s = 86400): 86 400
 * windows of 40 samples, constant within each (a quiet part on one code),
 * their means 20 µg apart in turn. The pooled spread is exactly
 * s² = N·10² / (N − 1) (every sample 10 µg from the mean 10^6), s·256 =
 * 2560.0004: within the rounding of one Q8 unit. Pooled in double, Σx² of
 * 3.5·10^18 µg² cancels against N·x̄² and gave 2577.8 (0.07 µg, 0.7 % off;
 * 5 % over a week). Temperatures pool exactly too. */
static void a_day_of_windows_on_a_1_g_axis(void **state)
{
    struct gw_average a = {0};
    struct smamid_reg_window w, out;
    uint32_t k, windows = 86400;
    long double n = 40.0L * windows;

    (void)state;
    memset(&w, 0, sizeof(w));
    w.count = 40;
    for (k = 0; k < windows; k++) {
        w.mean_ug[2] = k % 2 ? 1000010 : 999990;
        w.temp_mdegc = k % 2 ? 20001 : 20000;
        assert_int_equal(gw_average_add(&a, &w), 0);
    }
    assert_int_equal(gw_average_take(&a, &w, &out), 0);
    assert_int_equal(out.count, 40u * windows);
    assert_int_equal(out.mean_ug[2], 1000000);
    assert_int_equal(out.std_ug_q8[2], (uint32_t)(sqrtl(n * 100 / (n - 1)) * 256 + 0.5L));
    assert_int_equal(out.mean_ug[0], 0);
    assert_int_equal(out.std_ug_q8[0], 0);
    assert_int_equal(out.temp_mdegc, 20001); /* 20000.5 to the nearest, away from zero */
    gw_average_free(&a);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(even_count_of_windows), cmocka_unit_test(odd_count_of_windows),
        cmocka_unit_test(one_window),            cmocka_unit_test(uneven_windows),
        cmocka_unit_test(a_window_without_halves), cmocka_unit_test(too_many_windows),
        cmocka_unit_test(a_day_of_windows_on_a_1_g_axis),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
