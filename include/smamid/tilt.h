/* SPDX-License-Identifier: MIT */
/**
 * @file tilt.h
 * @brief Tilt angles from a (mean) acceleration vector, with their predicted
 *        standard uncertainty, and the variometric change against a reference.
 *
 * Frame: the mount names the unit axis that is vertical when the unit is level
 * and its sign there. The library works in the mount frame (h1, h2, v):
 * v = sign · a[vertical], h1 = a[vertical + 1], h2 = sign · a[vertical + 2]
 * (indices mod 3), which is right-handed and, for the default mount {z, +1},
 * is simply (x, y, z). Level means (0, 0, +1 g) in this frame.
 *
 * Angles are µgon (see angle.h). Uncertainties are first-order propagations of
 * the per-axis standard uncertainties of the mean (σ/√n of the window), in
 * µgon, rounded, saturating at UINT32_MAX where the method is singular
 * (asin at ±100 gon, acos at 0 gon).
 */
#ifndef SMAMID_TILT_H
#define SMAMID_TILT_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** 1 g in µg: the reference magnitude of the uni-axial methods (paper eq. 6, 8). */
#define SMAMID_G_UG 1000000

enum smamid_axis { SMAMID_AXIS_X = 0, SMAMID_AXIS_Y = 1, SMAMID_AXIS_Z = 2 };

/** How a unit is fixed to the structure. */
struct smamid_mount {
    uint8_t vertical_axis; /**< enum smamid_axis that is vertical when level */
    int8_t vertical_sign;  /**< +1 if it reads +1 g when level, −1 if it reads −1 g */
};

/** A mean acceleration and its standard uncertainty, per unit axis. */
struct smamid_acc3 {
    int32_t ug[3];           /**< µg */
    uint32_t sigma_ug_q8[3]; /**< standard uncertainty of ug[i], µg in Q24.8 (e.g. sem_ug_q8) */
    /** of that, the half-width of a flat part (a window on one code:
     *  smamid_mean_est.flat_ug_q8), µg in Q24.8; 0 when the error is
     *  Gaussian. With it, the σ of an angle is that of a Gaussian with the
     *  same 95 % interval. */
    uint32_t flat_ug_q8[3];
};

enum smamid_tilt_method {
    SMAMID_TILT_UNI_H1 = 0,      /**< asin(h1 / 1 g): the paper's x-axis method (eq. 6) */
    SMAMID_TILT_UNI_H2 = 1,      /**< asin(h2 / 1 g): the same on y */
    SMAMID_TILT_UNI_V = 2,       /**< acos(v / 1 g), signed as h1: the paper's z-axis method (eq. 8) */
    SMAMID_TILT_BI_H1 = 3,       /**< atan2(h1, v): the paper's bi-axial method (eq. 9) */
    SMAMID_TILT_BI_H2 = 4,       /**< atan2(h2, v): also the tri-axial roll */
    SMAMID_TILT_PITCH = 5,       /**< atan2(h1, √(h2² + v²)): tri-axial, good at every angle */
    SMAMID_TILT_TRI_H2 = 6,      /**< atan2(h2, √(h1² + v²)): the same for h2 */
    SMAMID_TILT_INCLINATION = 7, /**< atan2(√(h1² + h2²), v): angle of v from the vertical, ≥ 0 */
    SMAMID_TILT_METHOD_COUNT = 8
};
#define SMAMID_TILT_ROLL SMAMID_TILT_BI_H2

/** Which horizontal axis an `auto` choice is for. */
enum smamid_tilt_axis { SMAMID_TILT_ABOUT_H1 = 0, SMAMID_TILT_ABOUT_H2 = 1 };

/** How the change against a reference is formed. */
enum smamid_ref_mode {
    /** α(current) − α(reference): valid whatever the reference attitude. */
    SMAMID_REF_ANGLE = 0,
    /** The paper's variometric offset (eq. 5–7): the reference is taken as
     *  level, its departure from (0, 0, 1 g) subtracted as an offset, and the
     *  angle computed from the corrected vector. */
    SMAMID_REF_OFFSET = 1
};

/**
 * @brief Check a mount. @return 0, SMAMID_ENULL or SMAMID_EINVAL
 */
int smamid_mount_check(const struct smamid_mount *mount);

/**
 * @brief One angle by one method.
 * @param[in] mount the unit's mounting
 * @param[in] method enum smamid_tilt_method
 * @param[in] acc mean acceleration; its sigmas are used only when ret_sigma_ugon != NULL
 * @param[out] ret_ugon the angle, written only on success
 * @param[out] ret_sigma_ugon its predicted standard uncertainty (may be NULL to skip the cost)
 * @return 0, SMAMID_ENULL, SMAMID_EINVAL (mount or method), SMAMID_EDOMAIN (a
 *         uni-axial input beyond ±1 g, or a zero vector)
 */
int smamid_tilt(const struct smamid_mount *mount, enum smamid_tilt_method method,
                const struct smamid_acc3 *acc, int32_t *ret_ugon, uint32_t *ret_sigma_ugon);

/**
 * @brief One angle by one method, without its uncertainty: the per-sample
 *        call of a firmware (it links none of the propagation code).
 * @param[in] ug acceleration per unit axis, µg
 * @return as smamid_tilt()
 */
int smamid_tilt_angle(const struct smamid_mount *mount, enum smamid_tilt_method method,
                      const int32_t ug[3], int32_t *ret_ugon);

/**
 * @brief The method with the smallest predicted uncertainty for a rotation
 *        about one horizontal axis (h1: UNI_H1, UNI_V, BI_H1, PITCH; h2:
 *        UNI_H2, BI_H2, TRI_H2); ties go to the earlier in that list.
 * @return as smamid_tilt(); SMAMID_EDOMAIN only if no method applies
 */
int smamid_tilt_auto(const struct smamid_mount *mount, enum smamid_tilt_axis axis,
                     const struct smamid_acc3 *acc, enum smamid_tilt_method *ret_method,
                     int32_t *ret_ugon, uint32_t *ret_sigma_ugon);

/**
 * @brief Change of tilt since a reference window (the variometric angle).
 * @param[in] mode enum smamid_ref_mode
 * @param[in] ref,cur the reference and current means with their uncertainties
 * @param[out] ret_dugon the change, wrapped into (−200, 200] gon
 * @param[out] ret_sigma_ugon uncertainty of the change, both windows' noise included (may be NULL)
 * @return as smamid_tilt()
 */
int smamid_tilt_change(const struct smamid_mount *mount, enum smamid_tilt_method method,
                       enum smamid_ref_mode mode, const struct smamid_acc3 *ref,
                       const struct smamid_acc3 *cur, int32_t *ret_dugon,
                       uint32_t *ret_sigma_ugon);

/**
 * @brief The total change of tilt: the angle between two gravity vectors,
 *        atan2(|ref × cur|, ref · cur), whatever the axis of the rotation
 *        (and independent of the mount).
 * @param[in] ref_ug,cur_ug acceleration per unit axis, µg, each |component| ≤ 2^28
 * @param[out] ret_ugon the angle, 0 .. 200 gon
 * @return 0, SMAMID_ENULL, SMAMID_EINVAL (a component too large), SMAMID_EDOMAIN (a zero vector)
 */
int smamid_tilt_between(const int32_t ref_ug[3], const int32_t cur_ug[3], int32_t *ret_ugon);

#ifdef __cplusplus
}
#endif

#endif /* SMAMID_TILT_H */
