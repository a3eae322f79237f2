/* SPDX-License-Identifier: MIT */
/* Monte Carlo helpers shared by the uncertainty tests: a seeded Gaussian and
 * a window of samples read through a real converter (Gaussian noise, then
 * rounding to a count, then smamid_conv to µg). Test code only. */
#ifndef SMAMID_TEST_MC_H
#define SMAMID_TEST_MC_H

#include <math.h>
#include <stdint.h>

#include "smamid/convert.h"
#include "smamid/stats.h"

struct mc_rng {
    uint64_t s;
};

static inline double mc_uniform(struct mc_rng *r)
{
    /* xorshift64*: plenty for a few million draws, and the same on every host */
    r->s ^= r->s >> 12;
    r->s ^= r->s << 25;
    r->s ^= r->s >> 27;
    return (double)((r->s * UINT64_C(2685821657736338717)) >> 11) * (1.0 / 9007199254740992.0);
}

static inline double mc_gauss(struct mc_rng *r)
{
    double u = mc_uniform(r), v = mc_uniform(r);

    return sqrt(-2 * log(u > 0 ? u : 1e-300)) * cos(6.283185307179586 * v);
}

/* n samples of truth_ug + noise (noise_counts counts, 1 σ), each rounded to a
 * count and converted with conv, into st (reset first). */
static inline void mc_window(struct mc_rng *r, const struct smamid_conv *conv, double truth_ug,
                      double noise_counts, uint32_t n, struct smamid_stats *st)
{
    double counts_per_ug = conv->sens_lsb_per_g / 1e6;
    uint32_t k;

    smamid_stats_reset(st);
    for (k = 0; k < n; k++) {
        double c = truth_ug * counts_per_ug + noise_counts * mc_gauss(r);
        int32_t ug;

        smamid_counts_to_ug(conv, (int32_t)lround(c), &ug);
        smamid_stats_add(st, ug);
    }
}

/* One count of conv in µg, Q24.8: the step smamid_sem_quantized takes. */
static inline uint32_t mc_step_q8(const struct smamid_conv *conv)
{
    return (uint32_t)lround(1e6 * 256.0 / conv->sens_lsb_per_g);
}

#endif
