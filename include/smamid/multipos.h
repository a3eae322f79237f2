/* SPDX-License-Identifier: MIT */
/**
 * @file multipos.h
 * @brief Multi-position calibration (host only: uses double and libm; not in
 *        bare-metal builds, where SMAMID_HAVE_MULTIPOS is not defined).
 *
 * The 9-parameter model of IMU-TK (Tedaldi, Pretto, Menegatti, ICRA 2014):
 *
 *     a = T · K · (x − B),   T = | 1  −mis_yz   mis_zy |,  K = diag(scale),
 *                                | 0    1     −mis_zx |   B = bias
 *                                | 0    0        1    |
 *
 * fitted by Levenberg–Marquardt so that |a| = g for every static input,
 * minimising cost = ½ Σ (g − |a_i|)². Inputs are static samples or static
 * means in arbitrary orientations, in any one unit (raw counts, µg, ...).
 */
#ifndef SMAMID_MULTIPOS_H
#define SMAMID_MULTIPOS_H

#include <stddef.h>
#include <stdint.h>

#include "smamid/calib.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Largest condition number accepted of the normal matrix in physical units
 *  (each parameter scaled by its own size; about 300 for a good session). */
#ifndef SMAMID_MULTIPOS_MAX_COND
#define SMAMID_MULTIPOS_MAX_COND 1e8
#endif

struct smamid_multipos_model {
    double mis_yz, mis_zy, mis_zx; /**< the upper off-diagonals of T, as above */
    double scale[3];               /**< K: output unit (that of g) per input unit */
    double bias[3];                /**< B: input units */
};

struct smamid_multipos_result {
    struct smamid_multipos_model model;
    double cost;          /**< ½ Σ (g − |a_i|)² at the solution */
    double rms_residual;  /**< √(Σ (g − |a_i|)² / n), in the unit of g */
    double condition;     /**< condition number of the scaled normal matrix */
    unsigned iterations;
};

/**
 * @brief Fit the model.
 * @param[in] x n input vectors, n ≥ 9
 * @param[in] g the magnitude every calibrated vector should have (> 0)
 * @param[in] init starting point, or NULL to start from each axis's extremes
 * @param[out] ret written only on success
 * @return 0, SMAMID_ENULL, SMAMID_EINVAL (g ≤ 0 or a non-finite input),
 *         SMAMID_ETOOFEW (n < 9), SMAMID_EDEGENERATE (the orientations do not
 *         constrain the model: condition number above SMAMID_MULTIPOS_MAX_COND,
 *         or no convergence)
 */
int smamid_multipos_fit(const double (*x)[3], size_t n, double g,
                        const struct smamid_multipos_model *init,
                        struct smamid_multipos_result *ret);

/**
 * @brief Express a fitted model as a libsmamid calibration for readings
 *        converted with each axis's nominal sensitivity.
 * @param[in] m fitted on raw inputs x = counts + offset_counts
 * @param[in] g the g of the fit, in the unit of K's output
 * @param[in] offset_counts each axis's zero (32768 for offset-binary 16-bit data, else 0)
 * @param[in] sens_lsb_per_g the nominal sensitivity each axis's readings are converted
 *            with (a unit's three may differ; each axis's bias and scale use its own)
 * @param[in] temp_mdegc temperature of the session
 * @param[out] ret_cal written only on success
 * @return 0, SMAMID_ENULL, SMAMID_EINVAL (a zero sensitivity, or the result would be out
 *         of smamid_cal's ranges)
 */
int smamid_multipos_to_cal(const struct smamid_multipos_model *m, double g,
                           const double offset_counts[3], const uint32_t sens_lsb_per_g[3],
                           int32_t temp_mdegc, struct smamid_cal *ret_cal);

#ifdef __cplusplus
}
#endif

#endif /* SMAMID_MULTIPOS_H */
