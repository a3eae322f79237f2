/* SPDX-License-Identifier: MIT */
/* systemd's service notifications (sd_notify(3)) without libsystemd: the
 * protocol is one datagram of "KEY=VALUE" lines to the AF_UNIX socket named
 * by $NOTIFY_SOCKET (a path, or '@' for the abstract namespace). A daemon
 * run by Type=notify says READY=1 once it serves, RELOADING=1 and READY=1
 * around a reload, STOPPING=1 when it stops, and WATCHDOG=1 at least every
 * $WATCHDOG_USEC while it is well. Outside systemd there is no socket and
 * every call is a no-op. */
#ifndef HOST_NOTIFY_H
#define HOST_NOTIFY_H

/* Send state ("READY=1", "WATCHDOG=1", "STATUS=..." lines): 1 sent, 0 no
 * $NOTIFY_SOCKET (not under systemd), -1 it could not be sent. */
int host_notify(const char *state);

/* The watchdog's period in seconds from $WATCHDOG_USEC, when $WATCHDOG_PID
 * is unset or this process; 0 when there is none. */
double host_watchdog_s(void);

#endif
