/* SPDX-License-Identifier: MIT */
/**
 * @file convert.h
 * @brief Raw register values → counts → acceleration in micro-g.
 *
 * Units: acceleration is `int32_t` micro-g (`_ug`) everywhere in smamid.
 * One LSb of the paper's 12-bit part at 1024 LSb/g is 976.5625 µg, so µg keeps
 * three decimal digits below one LSb (averages of many samples resolve finer
 * than one LSb and must not be rounded to it), and ±2^31 µg holds ±2147 g.
 */
#ifndef SMAMID_CONVERT_H
#define SMAMID_CONVERT_H

#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Smallest accepted sensitivity. Below it the Q32 gain would overflow 64 bits. */
#ifndef SMAMID_SENS_MIN_LSB_PER_G
#define SMAMID_SENS_MIN_LSB_PER_G 100u
#endif
/** Largest accepted sensitivity (a 16-bit part at ±0.5 g). */
#ifndef SMAMID_SENS_MAX_LSB_PER_G
#define SMAMID_SENS_MAX_LSB_PER_G 65535u
#endif
/** Largest count magnitude accepted by the conversion (16-bit parts). */
#define SMAMID_COUNTS_MAX 32768

/** How a unit lays its sample out in a 16-bit register. */
enum smamid_raw_format {
    SMAMID_RAW_S12_RIGHT = 0, /**< 12-bit two's complement in bits 11..0 (bits 15..12 ignored) */
    SMAMID_RAW_S12_LEFT = 1,  /**< 12-bit two's complement in bits 15..4 (bits 3..0 ignored) */
    SMAMID_RAW_S16 = 2,       /**< 16-bit two's complement */
    SMAMID_RAW_U16_OFFSET = 3 /**< 16-bit offset binary, zero at 0x8000 (e.g. the Xsens ADC) */
};

/**
 * @brief Decode one register into signed counts.
 * @param[in] reg the register as read from the unit
 * @param[in] fmt its layout
 * @param[out] ret_counts signed counts (−2048..2047 for 12-bit, −32768..32767 for 16-bit)
 * @param[out] ret_saturated true when the value sits at either rail of its range; may be NULL
 * @return 0, SMAMID_ENULL, or SMAMID_EINVAL for an unknown format
 */
int smamid_raw_decode(uint16_t reg, enum smamid_raw_format fmt, int32_t *ret_counts,
                      bool *ret_saturated);

/**
 * Per-axis conversion, prepared once from the sensitivity so that the per-sample
 * step is one multiplication. Public and fixed in size; the caller owns it.
 */
struct smamid_conv {
    /** µg per count, Q32.32 (1 µg/count == 2^32), rounded to nearest. */
    uint64_t gain_ug_q32;
    /** The sensitivity it was prepared from, LSb per g. */
    uint32_t sens_lsb_per_g;
};

/**
 * @brief Prepare the conversion for one axis.
 * @param[out] ret_conv written only on success
 * @param[in] sens_lsb_per_g sensitivity in LSb/g, SMAMID_SENS_MIN..MAX_LSB_PER_G
 *            (974–1074 at ±2 g and about 341 at ±6 g for the paper's 12-bit part)
 * @return 0, SMAMID_ENULL or SMAMID_ESENSITIVITY
 */
int smamid_conv_init(struct smamid_conv *ret_conv, uint32_t sens_lsb_per_g);

/**
 * @brief One count of this axis in µg, Q24.8 (the quantization step that
 *        smamid_sem_quantized() takes), rounded to nearest.
 * @return the step, or 0 for NULL
 */
uint32_t smamid_conv_step_ug_q8(const struct smamid_conv *conv);

/**
 * @brief Counts → µg, correctly rounded.
 *
 * The result is within ½ µg of the exact value counts × 10^6 / sensitivity
 * (halves round away from zero, so the conversion is odd-symmetric).
 * @param[in] conv prepared by smamid_conv_init()
 * @param[in] counts −32768..32768
 * @param[out] ret_ug written only on success
 * @return 0, SMAMID_ENULL or SMAMID_EINVAL (counts out of range)
 */
int smamid_counts_to_ug(const struct smamid_conv *conv, int32_t counts, int32_t *ret_ug);

/**
 * @brief Three axes at once: ret_ug[i] = counts[i] converted with conv[i].
 * @return as smamid_counts_to_ug(); on error nothing is written
 */
int smamid_counts3_to_ug(const struct smamid_conv conv[3], const int32_t counts[3],
                         int32_t ret_ug[3]);

#ifdef __cplusplus
}
#endif

#endif /* SMAMID_CONVERT_H */
