/* SPDX-License-Identifier: MIT */
/*
 * Modbus RTU frames as this project reads them itself, at both ends of the
 * line: the master (host_modbus.c) and the simulated unit
 * (tools/smamid-unit-sim) frame what they receive here rather than through
 * libmodbus's receive paths (each says why). Only the framing: the timing
 * of the line, the lengths a function's frames have, the CRC.
 * Modbus over Serial Line V1.02, 2.5.1.1 (the silences) and 6 (the frames).
 */
#ifndef HOST_RTU_H
#define HOST_RTU_H

#include <stdint.h>

/* The silence that ends a frame: 3.5 characters of 11 bits, and a fixed
 * 1.75 ms above 19200 baud (the spec's value for fast lines). */
double host_rtu_silence_s(int baud);
/* The time n characters of 11 bits take on the wire. */
double host_rtu_chars_s(int baud, int n);

/* The length of the reply, begun with the len bytes at f, to a request of
 * function fn (3, 4 or 16; an exception reply too): 0 while not known yet,
 * -1 when no reply to fn starts so (noise, or another master's frame). */
int host_rtu_reply_length(const uint8_t *f, int len, int fn);
/* The length of the request begun with the len bytes at f (functions 3, 4,
 * 6 and 16: what a unit serves): 0 while not known yet, -1 for another
 * function (its frame ends at the next silence). */
int host_rtu_request_length(const uint8_t *f, int len);

/* 1 when the last two of the n bytes at f are the CRC of the others. */
int host_rtu_crc_ok(const uint8_t *f, int n);
/* Append the CRC to the n bytes at f: the frame's length, n + 2. */
int host_rtu_seal(uint8_t *f, int n);

#endif
