/* SPDX-License-Identifier: MIT */
#include "gw_average.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "smamid/error.h"

int gw_average_add(struct gw_average *a, const struct smamid_reg_window *w)
{
    int i;

    if (a->n == 0) {
        a->count = 0;
        a->temp_sum = 0;
        a->flags = 0;
        a->halves_lost = 0;
        a->first_seq = w->seq;
        for (i = 0; i < 3; i++)
            smamid_stats_reset(&a->axis[i]);
    }
    if (w->count == 0 || (uint64_t)a->count + w->count > SMAMID_STATS_MAX_COUNT)
        return -1; /* nothing to merge, or 2^31 samples: the window is left out */
    for (i = 0; i < 3; i++) {
        struct smamid_stats one;

        smamid_stats_of_window(w->count, w->mean_ug[i], w->std_ug_q8[i], &one);
        smamid_stats_merge(&a->axis[i], &one);
    }
    a->temp_sum += (int64_t)w->temp_mdegc * w->count;
    a->count += w->count;
    a->flags |= w->flags;
    if (!(w->flags & SMAMID_WIN_HALVES) || a->n >= GW_AVERAGE_HALVES_MAX)
        a->halves_lost = 1;
    if (!a->halves_lost && a->n >= a->cap) {
        unsigned cap = a->cap ? 2 * a->cap : 16;
        struct gw_average_part *p;

        if (cap > GW_AVERAGE_HALVES_MAX)
            cap = GW_AVERAGE_HALVES_MAX;
        p = realloc(a->part, cap * sizeof(*p));
        if (!p) {
            a->halves_lost = 1;
            a->n++;
            return -1;
        }
        a->part = p;
        a->cap = cap;
    }
    if (!a->halves_lost) {
        struct gw_average_part *p = &a->part[a->n];

        p->count = w->count;
        p->flags = w->flags;
        memcpy(p->mean_ug, w->mean_ug, sizeof(p->mean_ug));
        memcpy(p->half_diff_ug, w->half_diff_ug, sizeof(p->half_diff_ug));
    }
    a->n++;
    return 0;
}

static int32_t round_sat(double x)
{
    if (x >= 2147483647.0)
        return INT32_MAX;
    if (x <= -2147483648.0)
        return INT32_MIN;
    return (int32_t)lround(x);
}

/* The merge's halves from its windows' (see gw_average.h): 1 and d, or 0. */
static int merged_halves(const struct gw_average *a, int32_t d[3])
{
    uint32_t split = a->count / 2, before = 0;
    unsigned k;
    int i;

    if (a->halves_lost || split == 0)
        return 0;
    for (k = 0; k < a->n && before + a->part[k].count <= split; k++)
        before += a->part[k].count;
    /* windows 0..k-1 are wholly in the first half; the split is in window k
     * (or at its start) */
    if (k < a->n && split != before && split - before != a->part[k].count / 2)
        return 0;
    for (i = 0; i < 3; i++) {
        double first = 0, all = 0;
        unsigned j;

        for (j = 0; j < a->n; j++) {
            double s = (double)a->part[j].count * a->part[j].mean_ug[i];

            all += s;
            if (j < k)
                first += s;
        }
        if (k < a->n && split != before) {
            /* window k's first ⌊c/2⌋ samples: its mean less d·n₂/c */
            const struct gw_average_part *p = &a->part[k];
            uint32_t n1 = p->count / 2, n2 = p->count - n1;

            first += n1 * (p->mean_ug[i] - (double)p->half_diff_ug[i] * n2 / p->count);
        }
        d[i] = round_sat((all - first) / (a->count - split) - first / split);
    }
    return 1;
}

int gw_average_take(struct gw_average *a, const struct smamid_reg_window *last,
                    struct smamid_reg_window *out)
{
    int i;

    if (a->n == 0)
        return -1;
    if (a->count == 0) { /* every window was left out */
        a->n = 0;
        return -1;
    }
    *out = *last;
    for (i = 0; i < 3; i++) {
        struct smamid_stats_result r;

        smamid_stats_get(&a->axis[i], &r); /* count > 0: it cannot fail */
        out->mean_ug[i] = r.mean_ug;
        out->std_ug_q8[i] = r.std_ug_q8;
    }
    out->count = a->count;
    /* to the nearest m°C, halves away from zero */
    out->temp_mdegc = (int32_t)((a->temp_sum + (a->temp_sum < 0 ? -1 : 1) * (int64_t)(a->count / 2)) /
                                (int64_t)a->count);
    out->flags = a->flags & (uint16_t)~SMAMID_WIN_HALVES;
    memset(out->half_diff_ug, 0, sizeof(out->half_diff_ug));
    if (merged_halves(a, out->half_diff_ug))
        out->flags |= SMAMID_WIN_HALVES;
    a->n = 0;
    return 0;
}

void gw_average_free(struct gw_average *a)
{
    free(a->part);
    a->part = NULL;
    a->cap = 0;
    a->n = 0;
}
