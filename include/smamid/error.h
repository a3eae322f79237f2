/* SPDX-License-Identifier: MIT */
/**
 * @file error.h
 * @brief The library's one error convention.
 *
 * Every function that can fail returns `int`: 0 on success, or one of the
 * negative codes below. Codes are never renumbered; new ones are added last.
 * errno is never used (newlib and glibc disagree on its numbers).
 */
#ifndef SMAMID_ERROR_H
#define SMAMID_ERROR_H

#ifdef __cplusplus
extern "C" {
#endif

enum smamid_error {
    SMAMID_OK = 0,
    SMAMID_ENULL = -1,          /**< a required pointer was NULL */
    SMAMID_EINVAL = -2,         /**< an argument outside its documented domain */
    SMAMID_ESENSITIVITY = -3,   /**< sensitivity outside SMAMID_SENS_MIN..MAX */
    SMAMID_ETOOFEW = -4,        /**< too few samples, positions or points */
    SMAMID_EDEGENERATE = -5,    /**< the data do not constrain the model */
    SMAMID_EBLOB_LENGTH = -6,   /**< calibration blob of the wrong length */
    SMAMID_EBLOB_VERSION = -7,  /**< calibration blob of an unknown version */
    SMAMID_EBLOB_CRC = -8,      /**< calibration blob whose CRC does not match */
    SMAMID_ENOSPACE = -9,       /**< the caller's buffer is too small */
    SMAMID_EOVERFLOW = -10,     /**< an accumulator is full */
    SMAMID_EDOMAIN = -11,       /**< a ratio outside [-1, 1], or atan2(0, 0) */
    SMAMID_EMOVING = -12,       /**< the data show motion where stillness was required */
    SMAMID_EWRONGFACE = -13,    /**< a face of the six-position test is not the one expected */
    SMAMID_EMAGIC = -14,        /**< registers that do not start with the smamid magic word */
    SMAMID_EMAPVERSION = -15    /**< a register map version this library does not speak */
};

/** The most negative code in use (tests walk every code down to it). */
#define SMAMID_ERROR_MIN SMAMID_EMAPVERSION

/**
 * @brief A short English description of an error code.
 * @param[in] err a value returned by a libsmamid function
 * @return a static string; "unknown error" for a value not in the enum
 */
const char *smamid_strerror(int err);

#ifdef __cplusplus
}
#endif

#endif /* SMAMID_ERROR_H */
