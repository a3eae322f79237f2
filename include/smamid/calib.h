/* SPDX-License-Identifier: MIT */
/**
 * @file calib.h
 * @brief Calibration: the error model, its fixed-point application, a compact
 *        binary form, the six-position solver and the thermal fit.
 *
 * The model of one axis i (paper eq. 1, with the thermal terms on both bias
 * and scale), for a reading r_i in µg from the nominal sensitivity:
 *
 *     r_i = (1 + s_i(T)) · u_i + b_i(T),   b_i(T) = b_i + cb_i · (T − T_ref),
 *                                           s_i(T) = s_i + cs_i · (T − T_ref)
 *     a   = M · u                           (M: optional 3×3 cross-axis matrix)
 *
 * so the correction is applied in this order: (1) clamp T into the calibrated
 * range [temp_min, temp_max] and flag it when clamped, (2) subtract the bias at
 * T, (3) divide by 1 + s at T, (4) multiply by M.
 *
 * Units: bias in µg; scale factor s in parts per 10^9 (ppb: the paper's 1e-3
 * is 1 000 000 ppb); thermal terms in ng/°C and ppb/°C (−0.045 %/°C is
 * −450 000 ppb/°C); temperatures in m°C; M in Q2.30 (1.0 == 2^30).
 */
#ifndef SMAMID_CALIB_H
#define SMAMID_CALIB_H

#include <stddef.h>
#include <stdint.h>

#include "smamid/stats.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SMAMID_Q30_ONE (INT32_C(1) << 30)

enum smamid_cal_flags {
    SMAMID_CAL_HAS_CROSS = 1u << 0,  /**< cross_q30 is not the identity */
    SMAMID_CAL_HAS_THERMAL = 1u << 1 /**< the thermal terms were fitted */
};

struct smamid_cal_axis {
    int32_t bias_ug;               /**< b at T_ref, µg */
    int32_t scale_ppb;             /**< s at T_ref, 1e-9; > −500 000 000 */
    int32_t bias_tc_ng_per_degc;   /**< db/dT, ng/°C */
    int32_t scale_tc_ppb_per_degc; /**< ds/dT, ppb/°C */
};

struct smamid_cal {
    struct smamid_cal_axis axis[3];
    int32_t cross_q30[3][3];        /**< M, Q2.30; diagonal within (0.5, 1.5), others within ±0.25 */
    int32_t ref_temp_mdegc;         /**< T_ref */
    int32_t temp_min_mdegc;         /**< calibrated range, inclusive */
    int32_t temp_max_mdegc;
    uint32_t flags;                 /**< enum smamid_cal_flags */
};

/** A calibration evaluated at one temperature: the per-sample step is multiplies only. */
struct smamid_cal_prep {
    int32_t bias_ug[3];
    int32_t gain_q30[3][3];         /**< M_ij / (1 + s_j(T)), Q2.30 */
    uint32_t flags;                 /**< SMAMID_CAL_PREP_CLAMPED */
};
#define SMAMID_CAL_PREP_CLAMPED 1u  /**< T was outside the calibrated range and was clamped */
#define SMAMID_CAL_PREP_DIAGONAL 2u /**< no cross-axis terms: apply() does 3 multiplies, not 9 */

/** Hottest and coldest temperature a calibration may name, m°C. */
#define SMAMID_CAL_TEMP_LIMIT_MDEGC 200000

/** @brief The identity calibration (no correction) valid over ±200 °C. @return 0 or SMAMID_ENULL */
int smamid_cal_identity(struct smamid_cal *ret_cal);

/** @brief Check every field against its documented range. @return 0, SMAMID_ENULL or SMAMID_EINVAL */
int smamid_cal_check(const struct smamid_cal *cal);

/**
 * @brief Evaluate the calibration at a temperature.
 * @param[in] temp_mdegc the unit's temperature (its own sensor)
 * @param[out] ret_prep written only on success; flags tell whether T was clamped
 * @return 0, SMAMID_ENULL or SMAMID_EINVAL (a field out of range)
 */
int smamid_cal_prepare(const struct smamid_cal *cal, int32_t temp_mdegc,
                       struct smamid_cal_prep *ret_prep);

/**
 * @brief Apply a prepared calibration to one reading (three axes, µg).
 *        Results round to nearest and saturate to the int32 range.
 * @return 0 or SMAMID_ENULL
 */
int smamid_cal_apply(const struct smamid_cal_prep *prep, const int32_t raw_ug[3],
                     int32_t ret_ug[3]);

/** Size of the binary form, bytes (an even number: 54 Modbus registers). */
#define SMAMID_CAL_BLOB_SIZE 108u
#define SMAMID_CAL_BLOB_VERSION 1u

/**
 * @brief Serialize to the binary form: little-endian fields, version, length,
 *        and a CRC-32 of everything before it (layout in docs/calibration.md).
 * @param[out] buf at least SMAMID_CAL_BLOB_SIZE bytes
 * @return 0, SMAMID_ENULL, SMAMID_ENOSPACE or SMAMID_EINVAL (cal fails smamid_cal_check)
 */
int smamid_cal_pack(const struct smamid_cal *cal, uint8_t *buf, size_t len);

/**
 * @brief Parse the binary form.
 * @param[out] ret_cal written only on success
 * @return 0, SMAMID_ENULL, SMAMID_EBLOB_LENGTH, SMAMID_EBLOB_VERSION,
 *         SMAMID_EBLOB_CRC, or SMAMID_EINVAL (a well-formed blob with a field out of range)
 */
int smamid_cal_unpack(const uint8_t *buf, size_t len, struct smamid_cal *ret_cal);

/** Sign convention of the six-position test. */
enum smamid_sixpos_convention {
    /** An axis pointing up reads +1 g (specific force; what most MEMS parts report). */
    SMAMID_SIXPOS_SPECIFIC_FORCE = 0,
    /** An axis pointing up reads −1 g: the paper's eq. 2, z_up = −g + b − s·g. */
    SMAMID_SIXPOS_PAPER = 1
};

/** What the six-position test gives for each axis. */
struct smamid_sixpos_result {
    int32_t bias_ug[3];            /**< eq. 3: b = (z_up + z_dw) / 2 */
    int32_t scale_ppb[3];          /**< eq. 3: s = (z_dw − z_up − 2g) / 2g (paper convention) */
    uint32_t noise_ug_q8[3];       /**< eq. 4: standard deviation of the residuals, both faces pooled */
    uint32_t bias_sigma_ug_q8[3];  /**< predicted standard uncertainty of bias_ug */
    uint32_t scale_sigma_ppb[3];   /**< predicted standard uncertainty of scale_ppb */
};

/**
 * @brief Solve bias, scale factor and noise from each axis's up and down faces
 *        (IEEE 517 six-position test, paper eq. 2–4).
 * @param[in] up,down per axis i: the accumulator of axis i's samples while axis i
 *            pointed up, and while it pointed down (at least 2 samples each)
 * @param[in] conv enum smamid_sixpos_convention of the readings
 * @param[in] step_ug_q8 one count of each axis, µg Q24.8 (smamid_conv_step_ug_q8()), for
 *            the uncertainties (smamid_sem_quantized()); NULL when the readings are not
 *            quantized
 * @param[out] ret written only on success
 * @return 0, SMAMID_ENULL, SMAMID_EINVAL (convention), SMAMID_ETOOFEW, or
 *         SMAMID_EWRONGFACE (a face whose mean is not within 0.5 g of the expected ±1 g)
 */
int smamid_sixpos_solve(const struct smamid_stats up[3], const struct smamid_stats down[3],
                        enum smamid_sixpos_convention conv, const uint32_t step_ug_q8[3],
                        struct smamid_sixpos_result *ret);

/**
 * @brief A calibration from a six-position result, made at one temperature.
 * @param[in] temp_mdegc the temperature of the test (becomes T_ref; the range is T_ref only
 *            until a thermal fit widens it or the caller sets it: smamid calibrate gives
 *            T_ref ± 10 °C unless told otherwise)
 * @return 0, SMAMID_ENULL or SMAMID_EINVAL
 */
int smamid_sixpos_to_cal(const struct smamid_sixpos_result *res, int32_t temp_mdegc,
                         struct smamid_cal *ret_cal);

/** Most calibrations one thermal fit takes. */
#ifndef SMAMID_THERMAL_MAX_POINTS
#define SMAMID_THERMAL_MAX_POINTS 32u
#endif

/**
 * @brief Least-squares thermal terms from calibrations at several temperatures.
 *
 * For each axis, fits b(T) and s(T) as straight lines through the points
 * (cals[k].axis[i].bias_ug at temps_mdegc[k], and likewise the scale). The
 * result has T_ref = the mean temperature (rounded), the bias and scale on the
 * fitted lines there, the slopes as the thermal terms, the range
 * [min T, max T], and the cross-axis matrix of cals[0].
 * @param[in] n 2..SMAMID_THERMAL_MAX_POINTS
 * @return 0, SMAMID_ENULL, SMAMID_ETOOFEW, SMAMID_EINVAL (n too large, a
 *         temperature beyond ±200 °C) or SMAMID_EDEGENERATE (all at one temperature)
 */
int smamid_thermal_fit(const struct smamid_cal *cals, const int32_t *temps_mdegc, size_t n,
                       struct smamid_cal *ret_cal);

#ifdef __cplusplus
}
#endif

#endif /* SMAMID_CALIB_H */
