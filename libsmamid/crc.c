/* SPDX-License-Identifier: MIT */
#include "smamid/crc.h"

uint32_t smamid_crc32(const void *data, size_t len)
{
    const uint8_t *p = data;
    uint32_t crc = 0xFFFFFFFFu;
    size_t i;
    int b;

    for (i = 0; i < len; i++) {
        crc ^= p[i];
        for (b = 0; b < 8; b++)
            crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

uint16_t smamid_crc16_modbus(const void *data, size_t len)
{
    const uint8_t *p = data;
    uint16_t crc = 0xFFFFu;
    size_t i;
    int b;

    for (i = 0; i < len; i++) {
        crc ^= p[i];
        for (b = 0; b < 8; b++)
            crc = (uint16_t)((crc >> 1) ^ (0xA001u & (0u - (crc & 1u))));
    }
    return crc;
}
