/* SPDX-License-Identifier: MIT */
/* Signals the way every program here takes them: sigaction, an empty mask,
 * no SA_RESTART (a blocking read or sleep returns EINTR and the loop sees the
 * flag at once). */
#ifndef HOST_SIGNAL_H
#define HOST_SIGNAL_H

/* Run handler on each signal of the 0-terminated list; 0, or -1 (errno). */
int host_catch_signals(void (*handler)(int), const int *sigs);

#endif
