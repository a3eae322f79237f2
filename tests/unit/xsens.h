/* SPDX-License-Identifier: MIT */
/* Loader for the Xsens multi-position recording of IMU-TK (shared/data/imu_tk_xsens),
 * shared by the static-interval and multi-position tests. Test code only. */
#ifndef SMAMID_TEST_XSENS_H
#define SMAMID_TEST_XSENS_H

#include <stdio.h>
#include <stdlib.h>

#include "smamid/stats.h"

#define XSENS_CSV SMAMID_SHARED_DATA_DIR "/imu_tk_xsens/xsens_acc.csv"
#define XSENS_MAX_ROWS 60000

struct xsens {
    size_t n;
    double t[XSENS_MAX_ROWS];
    int32_t raw[XSENS_MAX_ROWS][3]; /* 16-bit unsigned ADC counts, zero near 32768 */
};

/* Returns NULL when the file is not there (the test then fails). */
static struct xsens *xsens_load(void)
{
    FILE *f = fopen(XSENS_CSV, "r");
    struct xsens *x;
    char line[256];

    if (f == NULL)
        return NULL;
    x = calloc(1, sizeof(*x));
    if (x == NULL || fgets(line, sizeof(line), f) == NULL) {
        fclose(f);
        free(x);
        return NULL;
    }
    while (x->n < XSENS_MAX_ROWS && fgets(line, sizeof(line), f) != NULL) {
        double t;
        long a, b, c;

        if (sscanf(line, "%lf,%ld,%ld,%ld", &t, &a, &b, &c) != 4)
            break;
        x->t[x->n] = t;
        x->raw[x->n][0] = (int32_t)a;
        x->raw[x->n][1] = (int32_t)b;
        x->raw[x->n][2] = (int32_t)c;
        x->n++;
    }
    fclose(f);
    return x;
}

/* IMU-TK's initial still period: the samples of the first 50 s. */
static size_t xsens_init_samples(const struct xsens *x)
{
    size_t i = 0;

    while (i < x->n && x->t[i] - x->t[0] < 50.0)
        i++;
    return i;
}

/* The recording as counts · 256 (what the detector gets: sub-count variances)
 * and the accumulators of its first 50 s, for the threshold. The caller frees. */
static int32_t (*xsens_q8(const struct xsens *x, struct smamid_stats ref[3]))[3]
{
    int32_t(*q8)[3] = calloc(x->n, sizeof(*q8));
    size_t i, n_init = xsens_init_samples(x);
    int a;

    if (q8 == NULL)
        return NULL;
    for (i = 0; i < x->n; i++)
        for (a = 0; a < 3; a++)
            q8[i][a] = (x->raw[i][a] - 32768) * 256;
    for (a = 0; a < 3; a++) {
        smamid_stats_reset(&ref[a]);
        for (i = 0; i < n_init; i++)
            smamid_stats_add(&ref[a], q8[i][a]);
    }
    return q8;
}

#endif
