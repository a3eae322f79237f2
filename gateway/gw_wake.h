/* SPDX-License-Identifier: MIT */
/* The main thread's one wake-up: it sleeps until there is work (a result
 * stored, a PUBACK, a connection that came or went, a command, a signal) or
 * its next deadline, instead of ticking. A self-pipe, so that a signal
 * handler may post too. */
#ifndef GW_WAKE_H
#define GW_WAKE_H

/* Once, before any thread or handler posts; 0 or -1 (errno). */
int gw_wake_open(void);
/* Wake the main thread (async-signal-safe; never blocks: posts pending
 * already wake it). */
void gw_wake(void);
/* Sleep until woken or timeout_s have passed; takes every post so far. */
void gw_wake_wait(double timeout_s);

#endif
