/* SPDX-License-Identifier: MIT */
/**
 * @file stats.h
 * @brief Streaming mean and variance of µg samples, exact in integers.
 *
 * The accumulator keeps Σd and Σd² of d = x − x₀ (x₀ the first sample), with
 * Σd² in 128 bits, so nothing overflows for SMAMID_STATS_MAX_COUNT samples of
 * any int32 value, and the mean and variance are exact until the final
 * rounding. Subtracting x₀ keeps the sums of a static signal small, which is
 * what a window of an inclinometer mostly is.
 */
#ifndef SMAMID_STATS_H
#define SMAMID_STATS_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Most samples one accumulator takes: |d| < 2^32, so |Σd| < 2^63. */
#define SMAMID_STATS_MAX_COUNT 0x7FFFFFFFu

/** One axis's accumulator. Zero it with smamid_stats_reset(). */
struct smamid_stats {
    uint32_t count;
    int32_t shift_ug;  /**< x₀: the first sample */
    int64_t sum_ug;    /**< Σ(x − x₀), µg */
    uint64_t sumsq_hi; /**< Σ(x − x₀)², µg², high 64 bits */
    uint64_t sumsq_lo; /**< low 64 bits */
};

/** What a window's samples give. */
struct smamid_stats_result {
    uint32_t count;
    int32_t mean_ug;       /**< rounded to nearest µg (about 1/1000 LSb) */
    uint32_t std_ug_q8;    /**< sample standard deviation (n − 1), µg in Q24.8; saturates */
    uint32_t sem_ug_q8;    /**< standard error of the mean, std/√n, µg in Q24.8 */
    uint64_t var_ug2;      /**< sample variance, µg², rounded down; saturates */
};

/** @brief Empty an accumulator. @return 0 or SMAMID_ENULL */
int smamid_stats_reset(struct smamid_stats *st);

/**
 * @brief Add one sample.
 * @return 0, SMAMID_ENULL or SMAMID_EOVERFLOW (count at SMAMID_STATS_MAX_COUNT; nothing added)
 */
int smamid_stats_add(struct smamid_stats *st, int32_t x_ug);

/**
 * @brief Merge b into a (a becomes the accumulator of both sample sets).
 * @return 0, SMAMID_ENULL or SMAMID_EOVERFLOW (a unchanged)
 */
int smamid_stats_merge(struct smamid_stats *a, const struct smamid_stats *b);

/**
 * @brief Mean, standard deviation and standard error of the mean.
 * @param[out] ret written only on success. With one sample the deviations are 0.
 * @return 0, SMAMID_ENULL or SMAMID_ETOOFEW (no sample)
 */
int smamid_stats_get(const struct smamid_stats *st, struct smamid_stats_result *ret);

#ifdef __cplusplus
}
#endif

#endif /* SMAMID_STATS_H */
