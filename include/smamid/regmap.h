/* SPDX-License-Identifier: MIT */
/**
 * @file regmap.h
 * @brief The unit's Modbus register map (docs/register-map.md): pure encode
 *        and decode of every block over uint16_t register arrays, shared by a
 *        unit's firmware (and the simulated unit) and by every master.
 *
 * 32-bit values take two registers, high word first ("big-endian word
 * order", as most Modbus masters expect by default). Signed values are two's
 * complement. Encoders write exactly the block's register count; decoders
 * need at least that many and leave their outputs untouched on error.
 */
#ifndef SMAMID_REGMAP_H
#define SMAMID_REGMAP_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SMAMID_REG_MAGIC 0x534Du /**< "SM" */
#define SMAMID_REG_MAP_VERSION 2u
/** The oldest map this library reads: version 1 has no half difference in
 *  the averaged block (22 registers; SMAMID_WIN_HALVES clear). */
#define SMAMID_REG_MAP_VERSION_MIN 1u

/* --- input registers (function code 04) ----------------------------------- */
#define SMAMID_IREG_IDENTITY 0u
#define SMAMID_IREG_IDENTITY_COUNT 16u
#define SMAMID_IREG_WINDOW 32u
#define SMAMID_IREG_WINDOW_COUNT 28u
#define SMAMID_IREG_WINDOW_COUNT_V1 22u /**< the averaged block of a map version 1 unit */
#define SMAMID_IREG_RING 256u
#define SMAMID_RING_SAMPLES 40u /**< K: one block read of 125 registers fetches the ring */
#define SMAMID_IREG_RING_HEADER 5u
#define SMAMID_IREG_RING_COUNT (SMAMID_IREG_RING_HEADER + 3u * SMAMID_RING_SAMPLES)

/* --- holding registers (function codes 03, 06, 16) ------------------------- */
#define SMAMID_HREG_CONFIG 0u
#define SMAMID_HREG_CONFIG_COUNT 9u
#define SMAMID_HREG_COMMAND 9u
#define SMAMID_HREG_CAL 16u
#define SMAMID_HREG_CAL_COUNT 54u /**< SMAMID_CAL_BLOB_SIZE / 2 */

/** Values of the command register: two ASCII letters, so a stray write of a
 *  small number does nothing. */
enum smamid_reg_command {
    SMAMID_CMD_SAVE = 0x5341u,      /**< "SA": keep config and calibration over a restart */
    SMAMID_CMD_RESET_STATS = 0x5253u, /**< "RS": start a new averaging window now */
    SMAMID_CMD_RESTART = 0x5254u,   /**< "RT": restart (sequence numbers start again) */
    SMAMID_CMD_APPLY_CAL = 0x4341u, /**< "CA": check and apply the calibration registers */
    SMAMID_CMD_CLEAR_CAL = 0x4343u  /**< "CC": go back to no on-unit calibration */
};

/** Identity status bits (register 3). */
enum smamid_reg_status {
    SMAMID_STATUS_SAMPLING = 1u << 0,    /**< acquiring (continuous, or triggered and armed) */
    SMAMID_STATUS_CAL_VALID = 1u << 1,   /**< an on-unit calibration is applied */
    SMAMID_STATUS_SATURATED = 1u << 2,   /**< the last window had a sample at a rail */
    SMAMID_STATUS_TEMP_CLAMPED = 1u << 3,/**< temperature outside the calibration's range */
    SMAMID_STATUS_UNSAVED = 1u << 4,     /**< configuration changed and not saved */
    SMAMID_STATUS_TRIGGERED = 1u << 5,   /**< triggered mode: the threshold was crossed */
    SMAMID_STATUS_NO_WINDOW = 1u << 6    /**< no window completed since the (re)start */
};

struct smamid_reg_identity {
    uint16_t map_version;
    uint16_t firmware_version; /**< major << 8 | minor */
    uint16_t status;           /**< enum smamid_reg_status */
    uint16_t sample_rate_hz;   /**< 40, 160 or 640 */
    uint16_t full_scale_g;     /**< 2 or 6 */
    uint16_t sens_lsb_per_g[3];/**< nominal sensitivities */
    uint32_t uptime_s;
    uint16_t ring_samples;     /**< K */
    uint16_t window_samples;
    uint32_t serial;
};

/** Window flags (registers 18-19 of the block, a 32-bit value whose high word is 0). */
enum smamid_reg_window_flags {
    SMAMID_WIN_SATURATED = 1u << 0,    /**< a sample of the window sat at a rail */
    SMAMID_WIN_CALIBRATED = 1u << 1,   /**< means are after the on-unit calibration */
    SMAMID_WIN_TEMP_CLAMPED = 1u << 2, /**< the calibration's temperature was clamped */
    SMAMID_WIN_HALVES = 1u << 3        /**< half_diff_ug holds the halves' difference */
};

struct smamid_reg_window {
    uint32_t seq;            /**< window sequence number; starts at 1 after a (re)start */
    int32_t mean_ug[3];
    uint32_t std_ug_q8[3];   /**< sample standard deviation, µg Q24.8 */
    uint32_t count;          /**< samples in the window */
    int32_t temp_mdegc;      /**< mean temperature */
    uint16_t flags;          /**< enum smamid_reg_window_flags */
    uint32_t end_uptime_ms;  /**< uptime when the window closed (wraps after 49 days) */
    /** the mean of the window's last n − ⌊n/2⌋ samples minus that of its first
     *  ⌊n/2⌋, µg (smamid_stats_half_diff), valid with SMAMID_WIN_HALVES: what
     *  tells a window whose truth moved from one whose noise is white, which
     *  the mean and s alone cannot (smamid_mean_estimate_halves) */
    int32_t half_diff_ug[3];
};

struct smamid_reg_ring_header {
    uint32_t first_seq;      /**< sample sequence number of samples[0] (the oldest) */
    uint16_t count;          /**< valid samples, ≤ SMAMID_RING_SAMPLES */
    int32_t temp_mdegc;      /**< temperature at the newest sample */
};

struct smamid_reg_config {
    uint16_t address;             /**< 1..247 */
    uint16_t baud_div100;         /**< 12, 24, 48, 96, 192 (default), 384, 576, 1152 */
    uint16_t parity;              /**< 0 none (2 stop bits), 1 odd, 2 even (default; 1 stop bit) */
    uint16_t sample_rate_hz;      /**< 40, 160, 640 */
    uint16_t full_scale_g;        /**< 2, 6 */
    uint16_t window_samples;      /**< 2..65535 */
    uint16_t trigger_mode;        /**< 0 continuous, 1 acquire when |a − 1 g| > threshold */
    uint16_t trigger_threshold_mg;/**< 1..6000 */
    uint16_t reserved;            /**< 0 */
};

/** @brief Identity block → registers. @return 0, SMAMID_ENULL or SMAMID_ENOSPACE */
int smamid_reg_identity_encode(const struct smamid_reg_identity *id, uint16_t *regs, size_t n);
/**
 * @brief Registers → identity block.
 * @return 0, SMAMID_ENULL, SMAMID_ENOSPACE, SMAMID_EMAGIC, SMAMID_EMAPVERSION
 *         (not SMAMID_REG_MAP_VERSION_MIN..SMAMID_REG_MAP_VERSION)
 */
int smamid_reg_identity_decode(const uint16_t *regs, size_t n, struct smamid_reg_identity *ret);

/** @brief Averaged block → registers. @return 0, SMAMID_ENULL or SMAMID_ENOSPACE */
int smamid_reg_window_encode(const struct smamid_reg_window *w, uint16_t *regs, size_t n);
/**
 * @brief Registers → averaged block: SMAMID_IREG_WINDOW_COUNT registers, or
 *        the SMAMID_IREG_WINDOW_COUNT_V1 of a version 1 unit (then half_diff_ug
 *        is 0 and SMAMID_WIN_HALVES clear).
 * @return 0, SMAMID_ENULL or SMAMID_ENOSPACE
 */
int smamid_reg_window_decode(const uint16_t *regs, size_t n, struct smamid_reg_window *ret);

/**
 * @brief Raw ring → registers (samples in counts, oldest first; unused slots written as 0).
 * @return 0, SMAMID_ENULL, SMAMID_ENOSPACE or SMAMID_EINVAL (count > K)
 */
int smamid_reg_ring_encode(const struct smamid_reg_ring_header *h, const int16_t (*samples)[3],
                           uint16_t *regs, size_t n);
/**
 * @brief Registers → raw ring; samples gets h.count entries (room for K).
 * @return 0, SMAMID_ENULL, SMAMID_ENOSPACE or SMAMID_EINVAL (count > K)
 */
int smamid_reg_ring_decode(const uint16_t *regs, size_t n, struct smamid_reg_ring_header *ret_h,
                           int16_t (*ret_samples)[3]);

/** @brief Check every configuration field. @return 0, SMAMID_ENULL or SMAMID_EINVAL */
int smamid_reg_config_check(const struct smamid_reg_config *c);
/** @brief Configuration → registers. @return 0, SMAMID_ENULL, SMAMID_ENOSPACE, SMAMID_EINVAL */
int smamid_reg_config_encode(const struct smamid_reg_config *c, uint16_t *regs, size_t n);
/** @brief Registers → configuration, checked. @return as encode */
int smamid_reg_config_decode(const uint16_t *regs, size_t n, struct smamid_reg_config *ret);
/** @brief The default configuration (address 1, 19200 8E1, 40 Hz, ±2 g, 40-sample window). */
int smamid_reg_config_default(struct smamid_reg_config *ret);

/**
 * @brief Calibration blob (smamid_cal_pack()) ↔ holding registers: byte 2i in
 *        the high half of register i, so the bytes cross the wire in order.
 * @return 0, SMAMID_ENULL or SMAMID_ENOSPACE (fewer than 54 registers or 108 bytes)
 */
int smamid_reg_cal_from_blob(const uint8_t *blob, size_t len, uint16_t *regs, size_t n);
int smamid_reg_cal_to_blob(const uint16_t *regs, size_t n, uint8_t *blob, size_t len);

#ifdef __cplusplus
}
#endif

#endif /* SMAMID_REGMAP_H */
