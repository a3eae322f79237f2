/* SPDX-License-Identifier: MIT */
#include "host_rtu.h"

#include "smamid/crc.h"

double host_rtu_chars_s(int baud, int n)
{
    return n * 11.0 / baud; /* start, 8 data, parity or a second stop, stop */
}

double host_rtu_silence_s(int baud)
{
    return baud > 19200 ? 1.75e-3 : host_rtu_chars_s(baud, 1) * 3.5;
}

int host_rtu_reply_length(const uint8_t *f, int len, int fn)
{
    if (len < 2)
        return 0;
    if (f[1] == (fn | 0x80))
        return 5; /* address, function, exception code, CRC */
    if (f[1] != fn)
        return -1;
    if (fn == 3 || fn == 4)
        return len < 3 ? 0 : 5 + f[2]; /* its byte count */
    return 8; /* 16: the echo of address and count */
}

int host_rtu_request_length(const uint8_t *f, int len)
{
    if (len < 2)
        return 0;
    switch (f[1]) {
    case 3:
    case 4:
    case 6:
        return 8;
    case 16:
        return len < 7 ? 0 : 9 + f[6]; /* its byte count */
    default:
        return -1;
    }
}

int host_rtu_crc_ok(const uint8_t *f, int n)
{
    uint16_t crc;

    if (n < 4)
        return 0; /* no frame is shorter than address, function and CRC */
    crc = smamid_crc16_modbus(f, (size_t)(n - 2));
    return f[n - 2] == (uint8_t)crc && f[n - 1] == (uint8_t)(crc >> 8); /* low byte first */
}

int host_rtu_seal(uint8_t *f, int n)
{
    uint16_t crc = smamid_crc16_modbus(f, (size_t)n);

    f[n] = (uint8_t)crc;
    f[n + 1] = (uint8_t)(crc >> 8);
    return n + 2;
}
