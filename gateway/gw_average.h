/* SPDX-License-Identifier: MIT */
/* Windows merged into one result (`average`, `publish_interval_s`): the
 * pooled mean and spread, and the merge's own halves (register map 2), so
 * that a truth that moved across codes over a long merged result is read as
 * a sweep, as the unit's own windows are (smamid_mean_estimate_halves). Pure:
 * no clock, no log; gw_poll.c decides when a merge is complete. */
#ifndef GW_AVERAGE_H
#define GW_AVERAGE_H

#include <stdint.h>

#include "smamid/regmap.h"
#include "smamid/stats.h"

/* Windows whose counts and halves a merge keeps to find its own halves: more
 * (a publish interval of over an hour of one-second windows) and the merge is
 * read without them, as a version 1 unit's windows are. */
#define GW_AVERAGE_HALVES_MAX 4096u

struct gw_average_part {
    uint32_t count;
    int32_t mean_ug[3];
    int32_t half_diff_ug[3];
    uint16_t flags;
};

struct gw_average {
    unsigned n;                  /* windows merged so far */
    /* per axis the library's exact accumulator of the windows' samples
     * (smamid_stats_of_window, smamid_stats_merge): a day of a 1 g axis in
     * double sums 10^18 µg² and loses a part's variance to cancellation */
    struct smamid_stats axis[3];
    int64_t temp_sum; /* Σ temperature·count, m°C */
    uint32_t count, first_seq;
    uint16_t flags;              /* the windows' flags, or'ed */
    int halves_lost;             /* a window without its halves, or too many */
    struct gw_average_part *part; /* the first min(n, GW_AVERAGE_HALVES_MAX) windows */
    unsigned cap;
};

/* Add one window. 0, or -1 when out of memory (then the merge goes on
 * without its halves), or when the window has no sample or would take the
 * merge past SMAMID_STATS_MAX_COUNT samples (then it is left out). */
int gw_average_add(struct gw_average *a, const struct smamid_reg_window *w);

/* The merge of the windows added since the last take, as one window whose
 * seq, uptime and flags other than the halves are last's; then empty again.
 * The halves are the merge's own (the last n − ⌊n/2⌋ samples' mean less the
 * first ⌊n/2⌋'s) where the windows give them exactly: ⌊n/2⌋ falls between two
 * windows, or at the middle of one that has its halves, which it always does
 * when the windows are of one length; else SMAMID_WIN_HALVES is clear. 0, or
 * -1 when nothing was added. */
int gw_average_take(struct gw_average *a, const struct smamid_reg_window *last,
                    struct smamid_reg_window *out);

void gw_average_free(struct gw_average *a);

#endif /* GW_AVERAGE_H */
