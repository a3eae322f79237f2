/* SPDX-License-Identifier: MIT */
/*
 * Still stretches of a recording, with a threshold relative to the sensor's
 * own noise (IMU-TK's criterion: the norm of the per-axis variances over a
 * sliding window of about 1 s against k times that of a reference still
 * period). A fixed threshold in mg cannot serve parts from 0.05 to 60 mg of
 * noise: it finds nothing still on a noisy consumer part, or everything on a
 * navigation-grade one.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "host_ini.h"
#include "tool.h"

#define INIT_MIN_S 10.0  /* an initial still period shorter than this is not a reference */
#define INIT_MAX_S 50.0  /* IMU-TK's reference: the first 50 s */
#define STILL_LIKE 4.0   /* a 1-s block within 4x the quietest tenth is still */
#define STILL_MIN_WINDOW 9 /* samples: the fewest a window's variance is judged on */
/* No still MEMS part is this noisy (the noisiest consumer parts at full rate
 * have about 60 mg): a recording whose quietest seconds vary more never stops. */
#define MAX_NOISE_UG 150000.0
/* A block whose variance on some axis is more than this times its samples'
 * own scatter, half the variance of their steps (step_var), holds motion,
 * not noise: white noise gives 1 (flicker and a random walk a little more),
 * a unit turning smoothly hundreds (issue 30: a sweep read at 20 Hz had its
 * motion taken for 43-56 mg of noise, and 48 still orientations). */
#define MOTION_RATIO 4.0

/* Half the variance about their mean of a block's steps between samples lag
 * apart, on axis i (µg²) */
static double lag_var(const int32_t (*ug)[3], size_t n, size_t lag, int i)
{
    double sum = 0, sum2 = 0;
    size_t k, m = n > lag ? n - lag : 0;

    for (k = lag; k < n; k++) {
        double d = (double)ug[k][i] - ug[k - lag][i];

        sum += d;
        sum2 += d * d;
    }
    return m > 1 ? (sum2 - sum * sum / (double)m) / (double)(m - 1) / 2 : 0;
}

/* The samples' own scatter per axis (µg²): half the variance of their steps,
 * the most of those one sample apart and an eighth of the block apart (and
 * one more). White noise gives its variance at every lag. A low-passed
 * noise (a part filtered to a twentieth of its rate or less) moves its
 * neighbours together, so that one sample apart its steps are small, but not
 * an eighth of a block apart; a hum or a logger's pattern repeats at some
 * lag, but not at all three. A steady motion's steps are their mean, which
 * is taken out, and a smooth turn hardly adds to them. */
static void step_var(const int32_t (*ug)[3], size_t n, double dv[3])
{
    size_t lag = n / 8 > 1 ? n / 8 : 1;
    int i;

    for (i = 0; i < 3; i++) {
        double a = lag_var(ug, n, 1, i), b = lag_var(ug, n, lag, i),
               c = lag_var(ug, n, lag + 1, i);

        dv[i] = a > b ? (a > c ? a : c) : (b > c ? b : c);
    }
}

double tool_block_stats(const int32_t (*ug)[3], size_t n, double mean[3], double var[3],
                        struct smamid_stats ret_st[3])
{
    double n2 = 0;
    int i;

    for (i = 0; i < 3; i++) {
        struct smamid_stats st;
        struct smamid_stats_result r;
        size_t k;

        smamid_stats_reset(&st);
        for (k = 0; k < n; k++)
            smamid_stats_add(&st, ug[k][i]);
        smamid_stats_get(&st, &r);
        mean[i] = r.mean_ug;
        var[i] = pow(r.std_ug_q8 / 256.0, 2);
        n2 += var[i] * var[i];
        if (ret_st != NULL)
            ret_st[i] = st;
    }
    return sqrt(n2);
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;

    return (x > y) - (x < y);
}

/* The reference still period and the threshold from it (Q16, µg²). */
/* Each block of w samples: its norm of variances (HUGE_VAL for one that
 * moves), the same sorted, its mean, and how far a next block's mean may sit
 * and still hold the same one. */
struct blocks {
    size_t nb, nmoving;
    double *norm, *sorted, (*mean)[3], (*lim)[3];
    double moving_dv[3]; /* the moving blocks' step variances, summed */
};

static void blocks_free(struct blocks *k)
{
    free(k->norm);
    free(k->sorted);
    free(k->mean);
    free(k->lim);
}

static int blocks_measure(const struct tool_series *s, uint32_t w, struct blocks *k)
{
    size_t b, n;
    int i;

    memset(k, 0, sizeof(*k));
    k->nb = s->n / w;
    n = k->nb ? k->nb : 1;
    k->norm = malloc(n * sizeof(*k->norm));
    k->sorted = malloc(n * sizeof(*k->sorted));
    k->mean = malloc(n * sizeof(*k->mean));
    k->lim = malloc(n * sizeof(*k->lim));
    if (k->norm == NULL || k->sorted == NULL || k->mean == NULL || k->lim == NULL) {
        blocks_free(k);
        return SMAMID_ENOSPACE;
    }
    for (b = 0; b < k->nb; b++) {
        double dv[3], var[3];
        int moving = 0;

        k->norm[b] = k->sorted[b] = tool_block_stats(s->ug + b * w, w, k->mean[b], var, NULL);
        step_var(s->ug + b * w, w, dv);
        for (i = 0; i < 3; i++) {
            k->lim[b][i] = 6 * sqrt(2.0) * sqrt(var[i] / w) + s->step_ug[i];
            /* a count's rounding on both sides: a constant reading is not motion */
            moving |= var[i] > MOTION_RATIO * dv[i] + s->step_ug[i] * s->step_ug[i] / 6;
        }
        if (moving) {
            k->norm[b] = k->sorted[b] = HUGE_VAL; /* never a still-like block */
            k->nmoving++;
            for (i = 0; i < 3; i++)
                k->moving_dv[i] += dv[i];
        }
    }
    qsort(k->sorted, k->nb, sizeof(*k->sorted), cmp_double);
    return SMAMID_OK;
}

/* The reference still period's statistics: the still start (quiet blocks
 * that also hold one mean) when long enough, else the median still-like
 * block. */
static void reference(const struct tool_series *s, uint32_t w, const struct blocks *k,
                      double floor_norm, struct tool_still_info *info, double var[3],
                      struct smamid_stats ref[3])
{
    double lead_sum[3] = {0, 0, 0}, mean[3], median;
    size_t lead = 0, quiet = 0, b;
    int i;

    /* a small first turn of a noisy part is quiet too, and would count its
     * step as noise: the start must hold one mean as well */
    while (lead < k->nb && k->norm[lead] <= STILL_LIKE * floor_norm) {
        int same = 1;

        for (i = 0; i < 3; i++)
            same &= lead == 0 ||
                    fabs(k->mean[lead][i] - lead_sum[i] / (double)lead) <= k->lim[lead][i];
        if (!same)
            break;
        for (i = 0; i < 3; i++)
            lead_sum[i] += k->mean[lead][i];
        lead++;
    }
    info->ref_s = 0;
    if ((double)(lead * w) / s->rate_hz >= INIT_MIN_S) {
        /* IMU-TK's way: the initial still period, as one (its slow drift included) */
        size_t m = lead * w, cap = (size_t)(INIT_MAX_S * s->rate_hz);

        m = m < cap ? m : cap;
        tool_block_stats(s->ug, m, mean, var, ref);
        info->ref_s = s->t_s[m - 1] - s->t_s[0];
        return;
    }
    /* no still start: the median of the still-like blocks, a robust estimate
     * that motion (the upper part of the distribution) does not move */
    for (b = 0; b < k->nb; b++)
        if (k->sorted[b] <= STILL_LIKE * floor_norm)
            quiet = b;
    median = k->sorted[quiet / 2];
    for (b = 0; b < k->nb && k->norm[b] != median; b++)
        ;
    tool_block_stats(s->ug + b * w, w, mean, var, ref);
}

static int threshold(const struct tool_series *s, uint32_t w, const struct tool_still_cfg *cfg,
                     struct tool_still_info *info, uint64_t *ret_q16)
{
    struct blocks k;
    double floor_norm, qnorm = 0, var[3];
    struct smamid_stats ref[3];
    uint64_t thr = 0;
    int i, rc;

    if ((rc = blocks_measure(s, w, &k)) != SMAMID_OK)
        return rc;
    /* one count's quantization noise, step²/12 per axis: a still unit whose
     * noise is far below one count reads a constant, variance 0 */
    for (i = 0; i < 3; i++)
        qnorm += pow(s->step_ug[i] * s->step_ug[i] / 12, 2);
    qnorm = sqrt(qnorm);
    if (k.nb > 0 && k.nmoving == k.nb) {
        /* it moves throughout: nothing is still, whatever its noise (the
         * steps' scatter says that noise, for the message) */
        for (i = 0; i < 3; i++)
            info->noise_ug[i] = sqrt(k.moving_dv[i] / (double)k.nmoving);
        info->no_reference = 1;
        info->always_moving = 1;
        blocks_free(&k);
        *ret_q16 = 1;
        return SMAMID_OK;
    }
    /* the quietest tenth of the blocks that do not move */
    floor_norm = k.sorted[(k.nb - k.nmoving) / 10] > qnorm ? k.sorted[(k.nb - k.nmoving) / 10]
                                                           : qnorm;
    reference(s, w, &k, floor_norm, info, var, ref);
    blocks_free(&k);
    for (i = 0; i < 3; i++) {
        info->noise_ug[i] = sqrt(var[i]);
        if (info->ref_s == 0 && info->noise_ug[i] > MAX_NOISE_UG)
            info->no_reference = 1;
    }
    /* SMAMID_EINVAL is a zero threshold (a reference that never changed):
     * the floor below takes over */
    if (smamid_static_threshold(ref, (uint32_t)lround(cfg->k * 256), &thr) != SMAMID_OK)
        thr = 0;
    info->quant_floor = 0;
    if ((double)thr < cfg->k * qnorm * 65536.0) {
        thr = (uint64_t)(cfg->k * qnorm * 65536.0);
        info->quant_floor = 1;
    }
    if (thr == 0)
        thr = 1; /* data in g that never change: anything that moves is not still */
    info->thr_std_ug = sqrt((double)thr / 65536.0 / sqrt(3.0));
    *ret_q16 = thr;
    return SMAMID_OK;
}

struct found {
    const struct tool_series *s;
    const struct tool_still_cfg *cfg;
    struct tool_still_info *info;
    struct smamid_static_interval *iv;
    size_t max, n;
    size_t w; /* the detector's window, samples */
};

/* The σ a mean of one sample has on each axis: the sensor's noise, never
 * less than one count's rounding (a part far below a count reads a constant). */
static void sample_sd(const struct found *f, double sd[3])
{
    int i;

    for (i = 0; i < 3; i++) {
        double q = f->s->step_ug[i] / sqrt(12.0);

        sd[i] = f->info->noise_ug[i] > q ? f->info->noise_ug[i] : q;
        if (sd[i] <= 0)
            sd[i] = 1; /* samples in g that never change: 1 µg */
    }
}

/* Σ of each axis over [a, b) */
static void sums(const struct found *f, size_t a, size_t b, double ret[3])
{
    size_t k;
    int i;

    for (i = 0; i < 3; i++)
        ret[i] = 0;
    for (k = a; k < b; k++)
        for (i = 0; i < 3; i++)
            ret[i] += f->s->ug[k][i];
}

/* Whether an end window of n1 samples (sums e) and the rest of n2 (sums r)
 * differ in mean by more than z σ of the difference, and by more than a
 * count, on any axis. */
static int means_differ(const struct found *f, const double e[3], double n1, const double r[3],
                        double n2, double z)
{
    double sd[3];
    int i;

    sample_sd(f, sd);
    for (i = 0; i < 3; i++) {
        double diff = fabs(e[i] / n1 - r[i] / n2);

        if (diff > z * sd[i] * sqrt(1.0 / n1 + 1.0 / n2) && diff > f->s->step_ug[i])
            return 1;
    }
    return 0;
}

/* A turn starts and ends slowly: its first and last moments move less than
 * a noisy part's noise, and a window's variance lets them in (a 40-gon turn
 * in 3 s moves 0.2 g/s: within one second's window, under twice the
 * variance of a 60-mg part). Such an end pulls the plateau's mean towards
 * the turn, by many σ of a mean of 10^4 samples. Each end is cut back a
 * quarter of a window at a time while its last window's mean differs from
 * the rest's by over TRIM_Z σ of the difference. White noise passes but in
 * 1 % of looks, and then loses a quarter of a window; 4 σ left the 60-mg
 * part's changes within 2σ 9 times in 10, 3 σ 95 % (tests/e2e/test_real_sensors.py,
 * test_analyze_sigma_covers_every_noise). */
#define TRIM_Z 3.0

static void trim_ends(const struct found *f, size_t *from, size_t *to, size_t w)
{
    size_t q = w / 4 ? w / 4 : 1;
    double total[3], e[3], r[3], cut[3];
    int i, end;

    /* the stretch's sums kept as it shrinks: each look reads one window, not
     * the whole stretch (a 10-minute plateau at 1 kHz is 600 000 samples) */
    sums(f, *from, *to, total);
    for (end = 0; end < 2; end++)
        while (*to - *from > 3 * w) {
            size_t a = end == 0 ? *from : *to - w;

            sums(f, a, a + w, e);
            for (i = 0; i < 3; i++)
                r[i] = total[i] - e[i];
            if (!means_differ(f, e, (double)w, r, (double)(*to - *from - w), TRIM_Z))
                break;
            sums(f, end == 0 ? *from : *to - q, end == 0 ? *from + q : *to, cut);
            for (i = 0; i < 3; i++)
                total[i] -= cut[i];
            if (end == 0)
                *from += q;
            else
                *to -= q;
        }
    /* and a quarter of a window more at each end: what is left of a turn is
     * under the test's 3σ and a count, but it leans the mean of a part with
     * under a count of noise towards the turn. A staircase of 1-gon steps at
     * half a count had 72 % of its changes within 2σ (rms 1.8σ); with this
     * guard 97 % (rms 0.97σ), for 2 % of each plateau's samples (issue 30,
     * point 4; tests/e2e/test_real_sensors.py, the staircase) */
    if (*to - *from > 3 * w + 2 * q) {
        *from += q;
        *to -= q;
    }
}

/* One still stretch [from, to): measured by the clock (lost samples
 * included), kept when long enough, and averaged without its ends where a
 * turn leaks in (what is found does not change; its mean does). */
static void emit(struct found *f, size_t from, size_t to)
{
    const struct tool_series *s = f->s;
    struct smamid_static_interval cur;
    double len;
    size_t k;
    int i;

    if (to <= from)
        return;
    len = s->t_s[to - 1] - s->t_s[from] + 1.0 / s->rate_hz;
    if (len > f->info->longest_s) {
        f->info->longest_s = len;
        f->info->longest_t0 = s->t_s[from] - s->t_s[0];
    }
    if (len < f->cfg->min_s)
        return;
    f->info->found++;
    if (f->n == f->max)
        return;
    trim_ends(f, &from, &to, f->w);
    cur.start = (uint32_t)from;
    cur.end = (uint32_t)to;
    for (i = 0; i < 3; i++) {
        struct smamid_stats st;

        smamid_stats_reset(&st);
        for (k = from; k < to; k++)
            smamid_stats_add(&st, s->ug[k][i]);
        smamid_stats_get(&st, &cur.axis[i]);
    }
    f->iv[f->n++] = cur;
}

/* A stretch is still only if it holds one mean. A slow or small turn of a
 * noisy part can keep every window's variance under the threshold (a 1-gon
 * step is 16 mg, a quarter of a 60-mg part's noise) and so join two
 * orientations; the means on either side of the turn then differ by many σ
 * of their difference, σ √(1/n_left + 1/n_right). Binary segmentation: cut
 * where that is largest, if over CUT_Z σ and over one count, leaving a window
 * out on each side, and look again in each part. White noise alone stays
 * under 5 σ; drift within a plateau of a few minutes stays far under. */
#define CUT_Z 10.0

static void segment(struct found *f, size_t from, size_t to, size_t w)
{
    const struct tool_series *s = f->s;
    double total[3] = {0, 0, 0}, left[3] = {0, 0, 0}, sd[3], best = 0;
    size_t k, m, cut = 0;
    int i;

    if (to - from < 4 * w) {
        emit(f, from, to);
        return;
    }
    sample_sd(f, sd);
    for (k = from; k < to; k++)
        for (i = 0; i < 3; i++)
            total[i] += s->ug[k][i];
    for (m = from; m + w < to; m++) {
        for (i = 0; i < 3; i++)
            left[i] += s->ug[m][i];
        if (m + 1 - from < w)
            continue;
        {
            double nl = (double)(m + 1 - from), nr = (double)(to - m - 1);

            for (i = 0; i < 3; i++) {
                double d = fabs(left[i] / nl - (total[i] - left[i]) / nr);
                double z = d / (sd[i] * sqrt(1 / nl + 1 / nr));

                if (z > best && d > s->step_ug[i]) {
                    best = z;
                    cut = m + 1;
                }
            }
        }
    }
    if (best <= CUT_Z) {
        emit(f, from, to);
        return;
    }
    segment(f, from, cut > from + w ? cut - w : from, w);
    segment(f, cut + w < to ? cut + w : to, to, w);
}

int tool_still_find(const struct tool_series *s, const struct tool_still_cfg *cfg,
                    struct smamid_static_interval *iv, size_t max, size_t *ret_n,
                    struct tool_still_info *info)
{
    struct smamid_static_cfg dcfg;
    struct smamid_static det;
    struct smamid_static_interval cur;
    struct found f = {s, cfg, info, iv, max, 0, 0};
    int32_t(*ring)[3];
    size_t k;
    /* the window: a second, or a quarter of the shortest stretch wanted when
     * that is less (a 1-s window never fits in a rest of 0.4 s; a stretch
     * found is its rest less a window, less half a window trimmed at each
     * end), and never under STILL_MIN_WINDOW samples (a variance needs a few) */
    double want_s = cfg->min_s / 4 < 1.0 ? cfg->min_s / 4 : 1.0;
    long w = lround(s->rate_hz * want_s);
    int rc;

    memset(info, 0, sizeof(*info));
    *ret_n = 0;
    if (w < STILL_MIN_WINDOW) {
        w = STILL_MIN_WINDOW;
        info->window_floor = (double)w / s->rate_hz > want_s * 1.01;
    }
    dcfg.window = (uint32_t)(w > 65535 ? 65535 : w) | 1u; /* odd */
    info->window_s = dcfg.window / s->rate_hz;
    info->rate_hz = s->rate_hz;
    f.w = dcfg.window;
    if (s->n < 3 * (size_t)dcfg.window)
        return SMAMID_ETOOFEW;
    rc = threshold(s, dcfg.window, cfg, info, &dcfg.threshold_q16);
    if (rc != SMAMID_OK || info->no_reference)
        return rc;
    dcfg.min_samples = 1; /* lengths are judged in seconds, by emit() */
    dcfg.trim = dcfg.window / 2;
    ring = malloc(dcfg.window * sizeof(*ring));
    if (ring == NULL)
        return SMAMID_ENOSPACE;
    rc = smamid_static_init(&det, &dcfg, ring, dcfg.window);
    for (k = 0; rc == SMAMID_OK && k <= s->n; k++) {
        int got = k < s->n ? smamid_static_push(&det, s->ug[k], &cur)
                           : smamid_static_flush(&det, &cur);

        if (got < 0)
            rc = got;
        else if (got == 1)
            segment(&f, cur.start, cur.end, dcfg.window);
    }
    free(ring);
    *ret_n = f.n;
    return rc;
}

void tool_still_explain(const char *prog, const char *path, const struct tool_still_cfg *cfg,
                        const struct tool_still_info *info)
{
    if (info->always_moving) {
        fprintf(stderr,
                "%s: %s: nothing is still: the unit moves in every %.2g-s window (its readings "
                "vary more than %.0f times what their steps from sample to sample show; the "
                "sensor's noise is about %.1f / %.1f / %.1f mg, x / y / z); the longest still "
                "stretch is 0 s.\n",
                prog, path, info->window_s, MOTION_RATIO, info->noise_ug[0] / 1000,
                info->noise_ug[1] / 1000, info->noise_ug[2] / 1000);
        /* rests shorter than the window hold a turn in every window: a
         * shorter --min-still-s makes shorter windows (a quarter of it) */
        if (!info->window_floor && info->window_s * info->rate_hz > STILL_MIN_WINDOW + 1)
            fprintf(stderr,
                    "  If the unit rested for less than %.2g s at a time, give --min-still-s "
                    "half the rests' length (a window is a quarter of it, at least %d samples: "
                    "%.2g s here, and a stretch is found a window short of its rest); --still-k "
                    "does not change this.\n",
                    info->window_s, STILL_MIN_WINDOW, STILL_MIN_WINDOW / info->rate_hz);
        else
            fprintf(stderr,
                    "  Neither --still-k nor --min-still-s changes that: a calibration needs the "
                    "unit held still in each orientation, so record it resting for %.2g s or "
                    "more.\n",
                    4 * info->window_s);
        return;
    }
    if (info->no_reference) {
        fprintf(stderr,
                "%s: %s: nothing is still: the sensor's noise is %.1f / %.1f / %.1f mg (x / y / "
                "z) even in its quietest %.2g-s windows, more than a still MEMS part has (up to "
                "about 60 mg); the longest still stretch is 0 s.\n"
                "  Record the unit resting, or for a part really that noisy give a still start "
                "of 10 s or more (then --still-k and --min-still-s apply to it).\n",
                prog, path, info->noise_ug[0] / 1000, info->noise_ug[1] / 1000,
                info->noise_ug[2] / 1000, info->window_s);
        return;
    }
    if (info->window_floor)
        fprintf(stderr,
                "%s: %s: at %.4g Hz a still window needs %d samples (%.2f s), more than a "
                "quarter of --min-still-s %.2f: stretches that short cannot be told still; "
                "record faster, or rest the unit at least %.2f s.\n",
                prog, path, info->rate_hz, STILL_MIN_WINDOW, info->window_s, cfg->min_s,
                4 * info->window_s);
    fprintf(stderr,
            "%s: %s: the sensor's noise is %.3f / %.3f / %.3f mg (x / y / z, %s); a window of "
            "%.2f s is still when its variance stays under %.3g x that (about %.3f mg per "
            "axis%s). The longest still stretch is %.1f s (at t = %.1f s); %zu reach %.1f s.\n"
            "  Change --min-still-s (now %.1f) for shorter stretches (about half the rests' "
            "length: a stretch is found a window short of its rest), or --still-k (now %.3g) "
            "for a unit that drifts or hums.\n",
            prog, path, info->noise_ug[0] / 1000, info->noise_ug[1] / 1000,
            info->noise_ug[2] / 1000,
            info->ref_s > 0 ? "from the still start of the recording"
                            : "from its quietest windows",
            info->window_s, cfg->k, info->thr_std_ug / 1000,
            info->quant_floor ? ", the quantization step's" : "", info->longest_s,
            info->longest_t0, info->found, cfg->min_s, cfg->min_s, cfg->k);
}

int tool_still_option(const char *prog, struct tool_still_cfg *cfg, const char *name,
                      const char *arg)
{
    if (strcmp(name, "still-k") == 0) {
        if (host_parse_double(arg, 1, 10000, &cfg->k) == 0)
            return 0;
        fprintf(stderr, "%s: --still-k %s: 1..10000\n", prog, arg);
    } else {
        if (host_parse_double(arg, 0.05, 86400, &cfg->min_s) == 0)
            return 0;
        fprintf(stderr, "%s: --min-still-s %s: 0.05..86400\n", prog, arg);
    }
    return -1;
}
