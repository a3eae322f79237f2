/* SPDX-License-Identifier: MIT */
/**
 * @file angle.h
 * @brief Integer asin, acos and atan2 in micro-gon, without libm or floats.
 *
 * Units: every angle in smamid is `int32_t` micro-gon (`_ugon`):
 * 400 gon = 360° = one turn = 400 000 000 µgon, so ±2^31 holds more than ±5
 * turns and one µgon (1.57e-8 rad) is 30 times finer than the 0.06 gon one
 * LSb resolves near level, and 1/25 000 of the paper's best mean deviation.
 *
 * Accuracy: within 1 µgon of the exact value for every input (the tests
 * check it against long double, exhaustively over all pairs of 12-bit counts
 * for atan2 and over ±1 g at 1 µg for asin/acos: 0.56 at most), exact at 0,
 * ±50 (atan2), ±100 and 200 gon, and monotonic. The method, after folding the
 * input into the first octant: the ratio from a 16-bit reciprocal corrected
 * by its remainder, and atan from 16 polynomial pieces, in 32-bit fixed
 * point (349 instructions for an atan2 on a Cortex-M0+; the error budget is
 * in libsmamid/angle.c).
 */
#ifndef SMAMID_ANGLE_H
#define SMAMID_ANGLE_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SMAMID_UGON_PER_GON 1000000
#define SMAMID_UGON_RIGHT 100000000 /**< 100 gon = 90° */
#define SMAMID_UGON_HALF 200000000  /**< 200 gon = 180° */
#define SMAMID_UGON_TURN 400000000  /**< 400 gon = 360° */

/**
 * @brief atan2(y, x) in µgon, in (−200, 200] gon.
 * @param[in] y,x any int32 values, in the same unit, not both zero
 * @param[out] ret_ugon written only on success
 * @return 0, SMAMID_ENULL, or SMAMID_EDOMAIN for atan2(0, 0)
 */
int smamid_atan2_ugon(int32_t y, int32_t x, int32_t *ret_ugon);

/**
 * @brief asin(num / den) in µgon, in [−100, 100] gon.
 * @param[in] num,den den > 0 and |num| ≤ den (e.g. an axis in µg over 10^6 µg = 1 g)
 * @param[out] ret_ugon written only on success
 * @return 0, SMAMID_ENULL, or SMAMID_EDOMAIN
 */
int smamid_asin_ugon(int32_t num, int32_t den, int32_t *ret_ugon);

/**
 * @brief acos(num / den) in µgon, in [0, 200] gon.
 * @return as smamid_asin_ugon()
 */
int smamid_acos_ugon(int32_t num, int32_t den, int32_t *ret_ugon);

/** @brief µgon → µdeg (× 9/10), rounded to nearest, halves away from zero. */
int32_t smamid_ugon_to_udeg(int32_t ugon);

/** @brief µdeg → µgon (× 10/9), rounded to nearest, saturated to the int32 range. */
int32_t smamid_udeg_to_ugon(int32_t udeg);

/** @brief Wrap an angle difference into (−200, 200] gon. */
int32_t smamid_ugon_wrap(int64_t ugon);

#ifdef __cplusplus
}
#endif

#endif /* SMAMID_ANGLE_H */
