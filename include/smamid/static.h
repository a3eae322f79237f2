/* SPDX-License-Identifier: MIT */
/**
 * @file static.h
 * @brief Static-interval (plateau) detection: a streaming detector with
 *        constant memory in a caller-provided buffer, and a batch helper.
 *
 * A sample is still when the variances of the three axes over a centred
 * sliding window of `window` samples (sample variance, n − 1) have a norm
 * ‖(σx², σy², σz²)‖ below the threshold: the criterion of IMU-TK
 * (Tedaldi et al., ICRA 2014), so that the same recording gives the same
 * intervals. A streaming detector decides on sample i when sample
 * i + window/2 arrives, so it reports an interval window/2 samples late.
 *
 * An interval is the run [start, end) of still samples, less `trim` samples
 * at each end (where the unit may still be settling); it is reported when
 * that count is at least `min_samples`, with the mean and deviation of each
 * axis over it. Samples are int32 in any one unit (µg normally; for counts
 * use counts · 256 so the variance keeps sub-count resolution).
 */
#ifndef SMAMID_STATIC_H
#define SMAMID_STATIC_H

#include <stddef.h>
#include <stdint.h>

#include "smamid/stats.h"

#ifdef __cplusplus
extern "C" {
#endif

#ifndef SMAMID_STATIC_MAX_WINDOW
#define SMAMID_STATIC_MAX_WINDOW 65535u
#endif

struct smamid_static_cfg {
    uint32_t window;        /**< odd, 3..SMAMID_STATIC_MAX_WINDOW */
    uint64_t threshold_q16; /**< limit of the variance norm, (sample unit)², Q48.16; > 0 */
    uint32_t min_samples;   /**< shortest interval reported (after trimming); ≥ 1 */
    uint32_t trim;          /**< samples left out at each end; ≤ window / 2 */
};

struct smamid_static_interval {
    uint32_t start;         /**< index of the first sample used */
    uint32_t end;           /**< index one past the last sample used */
    struct smamid_stats_result axis[3];
};

/** The detector's state. Public and fixed-size; the ring is the caller's. */
struct smamid_static {
    struct smamid_static_cfg cfg;
    int32_t (*ring)[3];      /**< the last `window` samples */
    uint32_t n;              /**< samples pushed so far */
    int32_t ref[3];          /**< first sample: sums are of x − ref */
    int64_t sum[3];          /**< window Σ(x − ref) */
    uint64_t sumsq_hi[3];    /**< window Σ(x − ref)², 128 bits */
    uint64_t sumsq_lo[3];
    uint32_t start;          /**< first still sample of the open run */
    uint8_t still;           /**< a run is open */
    struct smamid_stats acc[3]; /**< the open run's samples, after the leading trim */
};

/**
 * @brief Threshold = k × the variance norm of a reference still period
 *        (IMU-TK uses the first 50 s and k = 2..10).
 * @param[in] ref the period's accumulators, per axis (≥ 2 samples each)
 * @param[in] k_q8 the multiplier, Q24.8 (6.0 == 1536)
 * @param[out] ret_threshold_q16 written only on success
 * @return 0, SMAMID_ENULL, SMAMID_ETOOFEW or SMAMID_EINVAL (k == 0 or a zero threshold)
 */
int smamid_static_threshold(const struct smamid_stats ref[3], uint32_t k_q8,
                            uint64_t *ret_threshold_q16);

/**
 * @brief Start a detector.
 * @param[in] ring caller's buffer of ring_len ≥ cfg->window samples, used until the detector is dropped
 * @return 0, SMAMID_ENULL, SMAMID_EINVAL (a cfg field out of range) or SMAMID_ENOSPACE (ring too short)
 */
int smamid_static_init(struct smamid_static *det, const struct smamid_static_cfg *cfg,
                       int32_t (*ring)[3], size_t ring_len);

/**
 * @brief Push the next sample.
 * @param[out] ret_interval written when an interval closes
 * @return 1 when an interval closed and was written, 0 when not, or
 *         SMAMID_ENULL / SMAMID_EOVERFLOW (2^32 samples: start a new detector)
 */
int smamid_static_push(struct smamid_static *det, const int32_t x[3],
                       struct smamid_static_interval *ret_interval);

/**
 * @brief End of data: close the open run, if any.
 * @return 1 when an interval was written, 0 when none, SMAMID_ENULL
 */
int smamid_static_flush(struct smamid_static *det, struct smamid_static_interval *ret_interval);

/**
 * @brief Every interval of a recorded series.
 * @param[out] out room for max_out intervals; *ret_count gets how many were found
 * @return 0, SMAMID_ENULL, SMAMID_EINVAL, SMAMID_ENOSPACE (more than max_out
 *         intervals; the first max_out are in out and *ret_count is max_out)
 */
int smamid_static_find(const int32_t (*xyz)[3], size_t n, const struct smamid_static_cfg *cfg,
                       int32_t (*ring)[3], size_t ring_len, struct smamid_static_interval *out,
                       size_t max_out, size_t *ret_count);

#ifdef __cplusplus
}
#endif

#endif /* SMAMID_STATIC_H */
