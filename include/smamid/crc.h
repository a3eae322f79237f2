/* SPDX-License-Identifier: MIT */
/** @file crc.h @brief Checksums for blobs kept in flash and holding registers. */
#ifndef SMAMID_CRC_H
#define SMAMID_CRC_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/**
 * @brief CRC-32 (IEEE 802.3 / ISO-HDLC: reflected, polynomial 0x04C11DB7,
 *        initial and final XOR 0xFFFFFFFF); "123456789" gives 0xCBF43926.
 *        Bitwise, so it needs no 1 KiB table in flash.
 * @param[in] data may be NULL only when len is 0
 * @return the CRC
 */
uint32_t smamid_crc32(const void *data, size_t len);

/**
 * @brief CRC-16/MODBUS (reflected, polynomial 0x8005, initial 0xFFFF);
 *        "123456789" gives 0x4B37. Sent low byte first on the wire.
 */
uint16_t smamid_crc16_modbus(const void *data, size_t len);

#ifdef __cplusplus
}
#endif

#endif /* SMAMID_CRC_H */
