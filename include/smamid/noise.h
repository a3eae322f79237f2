/* SPDX-License-Identifier: MIT */
/**
 * @file noise.h
 * @brief A unit's slow noise learned in place from its own results, in
 *        O(1) memory: the σ of a change between two times and of a velocity
 *        that carries flicker and a bias random walk, not white noise alone.
 *
 * A window's σ (smamid_mean_estimate) is the white part: what the samples of
 * one window scatter by. A real MEMS part also has flicker noise and a bias
 * random walk (its Allan deviation flattens, then rises), and a unit in the
 * field keeps what its thermal compensation leaves: slow errors that one
 * window cannot see and that grow with the time between two results. This
 * learns them as the structure function of the unit's own series,
 *
 *     D(Δ) = E[(x(t + Δ) − x(t))²] − σ_a² − σ_b²,
 *
 * the variance of a change over Δ beyond the two results' own σ, at lags
 * that double: the period's octaves up to a quarter of a day, then half a
 * day and whole days (a daily thermal residual leaves a dip in D at each
 * whole day, which an octave grid of the period would step over). Each level holds
 * one point and pairs it with the first one a lag later (pairs do not
 * overlap: level j sees one pair in 2^j results), so its memory is a few
 * words whatever the history; a level's sums fade after
 * SMAMID_NOISE_MEMORY pairs (or 30 days), so a unit's noise is followed as
 * it ages, and a difference beyond 4σ of what a level knows counts as 4σ. The
 * differences' mean is removed: a slope that creeps at a steady rate is not
 * taken for noise (it would hide itself behind a σ it inflates).
 *
 * It is the Allan variance's equivalent for what an inclinometer asks (the
 * change between two times, not the average over τ): for white noise D is
 * 0; for a bias random walk of q per unit time, q·Δ; for flicker, a
 * logarithmic rise; for a daily thermal residual, a bump at half a day. No
 * model is fitted: between levels D is interpolated linearly, below the
 * first level it falls linearly to 0, above the last learned one it grows
 * as a random walk would (linearly), the cautious reading of what has not
 * been seen. Integer arithmetic, no division by a variable wider than 32
 * bits outside smamid's own helpers: it runs on a unit as on the gateway.
 *
 * Values are int32 in the caller's unit (µgon for a change of tilt), σ the
 * same, time in ms on the caller's monotonic clock.
 */
#ifndef SMAMID_NOISE_H
#define SMAMID_NOISE_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Lags learned: the period's octaves up to a quarter of a day, then 12 h and
 *  1, 2, 4, ... days (smamid_noise_lag_ms), 24 in all: from one result a
 *  second, octaves to 4.6 h and days to 128; from one in 10 minutes, to 2^16 days. */
#define SMAMID_NOISE_LEVELS 24
#define SMAMID_NOISE_DAY_MS UINT64_C(86400000)
/** Pairs after which a level's older pairs fade (an exponential memory), or
 *  as many as span SMAMID_NOISE_MEMORY_MS when that is more. */
#define SMAMID_NOISE_MEMORY 256u
#define SMAMID_NOISE_MEMORY_MS (30 * SMAMID_NOISE_DAY_MS)
/** Pairs a level needs before its D is used. */
#define SMAMID_NOISE_MIN_PAIRS 12u
/** Differences are clipped to ±this, about a gon in µgon (a jump is not noise,
 *  and the sums of up to 2^22 pairs stay in 64 bits). */
#define SMAMID_NOISE_MAX_STEP 1048576

struct smamid_noise_level {
    int64_t held_ms;   /**< the point waiting for its pair */
    int32_t held;
    uint32_t held_sigma;
    uint8_t have_held;
    uint32_t pairs;    /**< ≤ SMAMID_NOISE_MEMORY (faded) */
    int64_t sum_d;     /**< Σ d (faded) */
    uint64_t sum_d2;   /**< Σ d² */
    uint64_t sum_s2;   /**< Σ (σ_a² + σ_b²) */
    uint64_t sum_lag_ms;
};

/** One series' slow noise. Start it with smamid_noise_init(). */
struct smamid_noise {
    uint32_t period_ms; /**< the results' nominal spacing: level 0's lag */
    struct smamid_noise_level l[SMAMID_NOISE_LEVELS];
};

/**
 * @brief Start learning a series of one result per period_ms.
 * @return 0, SMAMID_ENULL or SMAMID_EINVAL (period_ms 0 or above a day)
 */
int smamid_noise_init(struct smamid_noise *nz, uint32_t period_ms);

/**
 * @brief The series starts again from another origin (a new baseline, a
 *        new thermal correction): what was learned stays, the pending
 *        points go, so no pair straddles the jump.
 */
void smamid_noise_break(struct smamid_noise *nz);

/**
 * @brief Add one result: its value and its own (white) σ.
 * @param[in] t_ms never before the previous result's (equal: ignored)
 * @return 0, SMAMID_ENULL or SMAMID_EINVAL (t_ms before the last result; nothing added)
 */
int smamid_noise_add(struct smamid_noise *nz, int64_t t_ms, int32_t value, uint32_t sigma);

/**
 * @brief The slow part of the variance of a change over lag_ms: D(lag), in
 *        the value's unit squared (saturated).
 * @return 0, SMAMID_ENULL, SMAMID_ETOOFEW (no level learned yet: *ret_var 0)
 */
int smamid_noise_change_var(const struct smamid_noise *nz, uint64_t lag_ms, uint64_t *ret_var);

/**
 * @brief What one result's σ lacks beyond its own: the variance that nearby
 *        results do not share, D(one period)/2, clamped at 0.
 *
 * A window's σ (smamid_mean_estimate) is what its samples scatter by about
 * their mean. Noise correlated over the window or longer, flicker that a
 * window holds as an offset, scatters the means of consecutive windows by
 * more than their σ say, and all of that excess shows in D at the results'
 * own spacing: var(x_a − x_b) − σ_a² − σ_b² = 2 (var of a mean − σ²) when
 * two results a period apart share none of it. So √(σ² + this) is the σ of
 * one result about the unit's level over a few periods, the scatter its
 * neighbours show (a plot's error bars); what is slower than the period is
 * a level that moves, the σ of a change over a longer lag.
 * @return 0, SMAMID_ENULL, SMAMID_ETOOFEW (the period's level not learned: *ret_var 0)
 */
int smamid_noise_mean_var(const struct smamid_noise *nz, uint64_t *ret_var);

/** @brief Level j's lag, ms (0 when j is out of range or nz NULL). */
uint64_t smamid_noise_lag_ms(const struct smamid_noise *nz, unsigned j);

/** @brief Pairs learned at level j (0 when j is out of range or nz NULL). */
uint32_t smamid_noise_pairs(const struct smamid_noise *nz, unsigned j);

/* --- the σ of a velocity, learned from the velocity itself ----------------- */

/**
 * A velocity over a window of results is a weighted sum of them whose
 * weights nearly cancel: its σ from a learned D would be a small difference
 * of large sums, and D's own sampling error would swamp it. So the
 * velocity's variance is learned from the velocity: the estimator the
 * alarms use, sampled once per window (samples that do not overlap), its
 * spread about a faded mean (a steady creep is not noise) over the last
 * SMAMID_NOISE_SPREAD_MEMORY samples, a sample beyond 4σ counting as 4σ.
 * Whatever makes a velocity wander (white noise, flicker, a random walk,
 * the heat a fit leaves, a gap, a restart) is in it.
 */
#define SMAMID_NOISE_SPREAD_MEMORY 64u
#define SMAMID_NOISE_SPREAD_MIN 8u
/** Samples are clipped to ±this, the value's unit (16 gon/h in µgon/h). */
#define SMAMID_NOISE_SPREAD_MAX 16777216

struct smamid_noise_spread {
    uint32_t every_ms;  /**< one sample per this (the velocity's window) */
    int64_t last_ms;    /**< when the last sample was taken */
    uint8_t have_last;
    uint32_t n;         /**< ≤ SMAMID_NOISE_SPREAD_MEMORY (faded) */
    int32_t ref;        /**< the sums are of value − ref, ref kept at their mean: a
                             fade's rounding then costs nothing however far from 0 */
    int64_t sum;
    uint64_t sum2;
};

/** @brief Start: one sample per every_ms. @return 0, SMAMID_ENULL or SMAMID_EINVAL (0) */
int smamid_noise_spread_init(struct smamid_noise_spread *sp, uint32_t every_ms);

/**
 * @brief Offer a value at t_ms: taken when every_ms have passed since the
 *        last one taken. @return 1 taken, 0 not, SMAMID_ENULL
 */
int smamid_noise_spread_add(struct smamid_noise_spread *sp, int64_t t_ms, int32_t value);

/**
 * @brief The samples' variance about their mean (n − 1), the value's unit squared.
 * @return 0, SMAMID_ENULL, SMAMID_ETOOFEW (fewer than SMAMID_NOISE_SPREAD_MIN samples: 0)
 */
int smamid_noise_spread_var(const struct smamid_noise_spread *sp, uint64_t *ret_var);

#ifdef __cplusplus
}
#endif

#endif /* SMAMID_NOISE_H */
