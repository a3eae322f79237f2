/* SPDX-License-Identifier: MIT */
/* The clocks every program here reads: wall time for what is published and
 * recorded, the monotonic clock for every delay and deadline (it does not
 * jump when NTP sets the wall clock). */
#ifndef HOST_CLOCK_H
#define HOST_CLOCK_H

#include <stddef.h>
#include <stdint.h>

/* Milliseconds since the Unix epoch (CLOCK_REALTIME). */
int64_t host_now_ms(void);
/* Seconds on CLOCK_MONOTONIC. */
double host_mono(void);
/* The calling thread's timed waits end when asked, not up to 50 µs later
 * (Linux's default timer slack, which batches wake-ups): the silence a
 * Modbus master keeps at 115200 baud is 1.75 ms, so that slack, paid on
 * every request, is 3 % of the line. Nothing elsewhere. */
void host_precise_timers(void);
/* "2026-12-12T08:01:15.800Z" */
void host_iso8601(int64_t ms, char *buf, size_t n);

#endif
