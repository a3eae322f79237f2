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

#include "smamid/convert.h"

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
 * @brief The accumulator of a window known only by what it reported (a
 *        master merging windows into one, as the gateway's average does):
 *        count samples of mean mean_ug and sample standard deviation
 *        std_ug_q8 (n − 1, Q24.8). Merged with smamid_stats_merge, windows
 *        pool exactly in integers (no cancellation of Σx² against n·x̄², as
 *        in double, where a day of a 1 g axis holds 10^18 µg²); what is lost
 *        is only what the reports rounded.
 * @return 0, SMAMID_ENULL or SMAMID_EINVAL (count 0 or over SMAMID_STATS_MAX_COUNT)
 */
int smamid_stats_of_window(uint32_t count, int32_t mean_ug, uint32_t std_ug_q8,
                           struct smamid_stats *st);

/**
 * @brief Mean, standard deviation and standard error of the mean.
 * @param[out] ret written only on success. With one sample the deviations are 0.
 * @return 0, SMAMID_ENULL or SMAMID_ETOOFEW (no sample)
 */
int smamid_stats_get(const struct smamid_stats *st, struct smamid_stats_result *ret);

/**
 * @brief The mean of a window's later samples minus that of its first ones:
 *        first holds the window's first samples (⌊n/2⌋ of them for
 *        smamid_mean_estimate_halves), all the whole window. A unit keeps the
 *        two accumulators side by side (the unit firmware sample does).
 * @param[out] ret_diff_ug µg, rounded, saturating; written only on success
 * @return 0, SMAMID_ENULL or SMAMID_ETOOFEW (first empty, or not fewer than all)
 */
int smamid_stats_half_diff(const struct smamid_stats *first, const struct smamid_stats *all,
                           int32_t *ret_diff_ug);

/**
 * @brief The standard uncertainty of a mean of n samples read through a
 *        converter whose step (one count) is step_ug, when the part's noise
 *        is not known: the noise's s²/n plus the rounding that averaging
 *        cannot remove. smamid_mean_estimate() uses it when it is given no
 *        noise; with the noise it does better.
 *
 * Noise well above a count dithers the converter: the rounding is in s
 * already and averages out, σ = s/√n. Noise far below a count leaves every
 * sample on one code: the mean is off by up to half a count whatever n,
 * σ = q/√12 (the RMS of that offset). In between, the offset-averaged bias
 * of a quantized Gaussian (Widrow & Kollár) from the noise that s implies.
 * The result is a standard deviation: where the error is bounded (noise
 * below half a count) 95 to 100 % of means lie within 2σ; with 0.7 count of
 * noise or more, 95 ± 2 % (tests/unit/test_stats.c). A window's s cannot tell
 * more: on two codes the truth sits u·Φ⁻¹(p) from their boundary, for a
 * noise u that s does not give.
 *
 * @param[in] std_ug_q8 the samples' standard deviation, µg Q24.8 (smamid_stats_result)
 * @param[in] n the number of samples, ≥ 1
 * @param[in] step_ug_q8 one count in µg, Q24.8 (10^6 / sensitivity · 256); 0 when the
 *            samples are not quantized (then σ = s/√n)
 * @param[out] ret_sigma_ug_q8 µg Q24.8, saturating; written only on success
 * @return 0, SMAMID_ENULL or SMAMID_ETOOFEW (n == 0)
 */
int smamid_sem_quantized(uint32_t std_ug_q8, uint32_t n, uint32_t step_ug_q8,
                         uint32_t *ret_sigma_ug_q8);

/** A window's mean as an estimate of the truth, and its uncertainty. */
struct smamid_mean_est {
    /** µg: the window's mean, de-quantized when the part's noise is known and
     *  below half a count (otherwise the mean as it is) */
    int32_t mean_ug;
    /** the standard uncertainty of mean_ug, µg Q24.8: the RMS of its error
     *  where the truth's place in its code biases it most */
    uint32_t sigma_ug_q8;
    /** of that error, the half-width of the part that is flat (a plateau of
     *  one code that no sample left), µg Q24.8; 0 when it is Gaussian. The
     *  tilt functions take it (smamid_acc3.flat_ug_q8) to make ±2σ hold 95 % */
    uint32_t flat_ug_q8;
};

/**
 * @brief The best estimate of the truth from a window of quantized samples,
 *        given the part's noise, with an uncertainty of which 93 % of results (measured: 92.2 to
 *        100 %) lie within 2σ (smamid_sigma95_ug_q8) wherever the truth sits
 *        in its code, and 95 ± 2 % on average over where it sits from 0.3
 *        count of noise up (below, more: windows of one code cannot tell the
 *        truths of a plateau apart, and an interval that covers each covers
 *        them all), from 0.05 to 10 counts of noise, on 12- and 16-bit parts
 *        (1024 and 16384 LSb/g), windows of 40 and 400 samples
 *        (tests/unit/test_quant.c, test_covers_the_truth_at_every_phase).
 *
 * A window whose noise is far below a count holds one, two or three codes,
 * and its mean and s fix how many samples lie on each. With the noise u
 * known (the part's, not the window's: a datasheet or a bench test), the
 * shares tell where the truth lies: on two codes with a share P on the
 * minority one, u·Q⁻¹(P) from their boundary (the maximum likelihood, with
 * the binomial share's σ); on three, both boundaries' estimates combined;
 * on one code, a plateau, flat to within about u·Q⁻¹(1/n) of either edge.
 * With noise from 0.45 count up, or more than three codes, the mean stands,
 * with σ² = (u² + 1/12)/n (the window's s² when it is twice that: the unit
 * moved) plus the rounding bias B(u) q². The mean's own rounding to 1 µg is
 * part of σ. Without the noise (noise_ug_q8 == 0) the mean stands and σ is
 * smamid_sem_quantized()'s, conservative below half a count. A window that
 * itself shows 1.5 times the declared noise or more (smamid_window_noise:
 * three codes, or a wider spread) is read with the noise it shows.
 *
 * @param[in] conv the axis's conversion (its step is the unit's own sensitivity)
 * @param[in] mean_ug, std_ug_q8, n the window (smamid_stats_result, or the unit's registers)
 * @param[in] noise_ug_q8 the part's noise, one sample's σ, µg Q24.8; 0 unknown
 * @param[out] ret written only on success
 * @return 0, SMAMID_ENULL, SMAMID_ETOOFEW (n == 0) or SMAMID_EINVAL (conv not prepared)
 */
int smamid_mean_estimate(const struct smamid_conv *conv, int32_t mean_ug, uint32_t std_ug_q8,
                         uint32_t n, uint32_t noise_ug_q8, struct smamid_mean_est *ret);

/**
 * @brief smamid_mean_estimate() for a window that also says how its halves
 *        differ (smamid_stats_half_diff: the last n − ⌊n/2⌋ samples' mean
 *        minus the first ⌊n/2⌋'s), which tells a truth that moved inside the
 *        window from a still one: the mean and s alone cannot.
 *
 * A still window's halves differ by its noise alone, σ² = s²(1/n₁ + 1/n₂).
 * Past three times that (and the µg rounding of the registers), the truth
 * moved: by D = 2·|d| counts over the window, were it a line. The histogram
 * of such a window is not the shares of one truth in Gaussian noise, so it
 * is not de-quantized (a drift of one count over 400 samples at 0.1 count of
 * noise puts the de-quantized mean 0.2 count off, with a σ of 0.01); the
 * truth's mean over the window is the samples' mean, whose error is
 *   - the noise and the rounding at each sample, averaged: per sample
 *     u² + 1/12 − B(u) (the rounding error's share that does not average
 *     away when the truth sweeps the codes, Widrow & Kollár), over n·min(D, 1);
 *   - what a sweep of D codes leaves of the rounding: a whole code sweeps it
 *     to 0, the fraction f of one does not, a flat error of up to
 *     G(u, f)/D (tabulated from the rounding error's Fourier series; f(1 − f)/2D
 *     with no noise), by where the sweep starts;
 *   - the noise as the residual s² − d²(n + 1)/3n shows it, where that is
 *     twice the declared, as for a still window.
 * A still window is read as by smamid_mean_estimate().
 *
 * @param half_diff_ug the halves' difference, µg
 * @return as smamid_mean_estimate()
 */
int smamid_mean_estimate_halves(const struct smamid_conv *conv, int32_t mean_ug,
                                uint32_t std_ug_q8, uint32_t n, int32_t half_diff_ug,
                                uint32_t noise_ug_q8, struct smamid_mean_est *ret);

/**
 * @brief The σ to print beside one axis: the σ of a Gaussian with the same
 *        95 % interval as an error of RMS sigma whose flat part is ±flat
 *        (smaller than sigma by up to 16 %, for an error that is all flat).
 * @return µg Q24.8
 */
uint32_t smamid_sigma95_ug_q8(uint32_t sigma_ug_q8, uint32_t flat_ug_q8);

/**
 * @brief The part's noise, one sample's σ, as one window shows it, where a
 *        window can: with three codes (at least 5 samples on each neighbour
 *        of the middle one), the boundaries are one count apart, so
 *        u = 1 / (Q⁻¹(P₋) + Q⁻¹(P₊)); with more codes, or a spread of more
 *        than 0.58 count, Sheppard's u² = s² − 1/12. One code or two cannot
 *        tell any noise from any other.
 *
 * A declared noise that is too small makes the de-quantized mean of a two-
 * code window wrong by many σ (the truth sits u·Q⁻¹(P) from the boundary);
 * the windows that can tell, and smamid_noise_seen, find it out.
 *
 * @param[in] conv, mean_ug, std_ug_q8, n the window, as for smamid_mean_estimate
 * @param[out] ret_noise_ug_q8 µg Q24.8, written only on success
 * @return 0, SMAMID_ENULL, SMAMID_EINVAL (conv not prepared) or SMAMID_ETOOFEW
 *         (this window cannot tell)
 */
int smamid_window_noise(const struct smamid_conv *conv, int32_t mean_ug, uint32_t std_ug_q8,
                        uint32_t n, uint32_t *ret_noise_ug_q8);

/** A part's noise learned from the windows that show it (smamid_window_noise):
 *  a running median, so that the windows in which the unit was turned, knocked
 *  or crept (a still window by its spread can hold a turn of a gon a minute)
 *  teach nothing while they are fewer than the quiet ones. It starts from the
 *  least of the first SMAMID_NOISE_SEEN_MIN windows (a knock as the unit is
 *  fixed is not a start); then each window moves it towards its own by 1/k of
 *  it (k the windows so far, at most 64), never past it: within about 2 %.
 *  Zero it to start. O(1), integer. */
struct smamid_noise_seen {
    uint32_t median_ug_q8; /**< µg Q24.8 */
    uint32_t n;            /**< windows learned from, saturating */
};

/** Learn from one window's noise (µg Q24.8) */
void smamid_noise_seen_add(struct smamid_noise_seen *s, uint32_t noise_ug_q8);

/** What the windows show against what is declared */
enum smamid_noise_verdict {
    SMAMID_NOISE_UNSEEN = 0, /**< fewer than SMAMID_NOISE_SEEN_MIN windows could tell */
    SMAMID_NOISE_AGREES,     /**< within a factor 1.5 either way */
    SMAMID_NOISE_MORE,       /**< 1.5 times the declared or more: the seen is used */
    SMAMID_NOISE_LESS,       /**< under two thirds of it: the declared (larger) is kept */
    SMAMID_NOISE_UNDECLARED  /**< seen, and nothing declared: used stays 0 (unknown) */
};
#define SMAMID_NOISE_SEEN_MIN 8u

/**
 * @brief The noise to use for a part: the larger of the declared one and the
 *        one its windows show (once SMAMID_NOISE_SEEN_MIN windows showed it),
 *        and the verdict. A declared 0 (unknown) stays 0: the rule of the
 *        moments needs none and holds without one.
 * @param[out] ret_used_ug_q8, ret_seen_ug_q8 µg Q24.8 (seen 0 while unseen); either may be NULL
 */
enum smamid_noise_verdict smamid_noise_choose(const struct smamid_noise_seen *s,
                                              uint32_t declared_ug_q8, uint32_t *ret_used_ug_q8,
                                              uint32_t *ret_seen_ug_q8);

#ifdef __cplusplus
}
#endif

#endif /* SMAMID_STATS_H */
