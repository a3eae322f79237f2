/* SPDX-License-Identifier: MIT */
/* The alarm actions (docs/gateway.md, Actions): one thread running the
 * configured program per event, the event's JSON on its standard input,
 * killed after the timeout; no shell. */
#ifndef GW_ACTION_H
#define GW_ACTION_H

#include <stddef.h>

#define GW_ACTION_MAX_ARGS 16
#define GW_ACTION_MAX_LEN  256 /* the action line, as [alarms] action takes it */
#define GW_ACTION_UNIT_MAX 32

/* The runner: its thread and queue, made by the daemon and handed to the
 * buses (gw_bus_rt.actions). NULL when it cannot start (reported). */
struct gw_actions *gw_action_start(void);
/* Lets the queued and running actions finish (each within its timeout),
 * then frees it; NULL is nothing. */
void gw_action_stop(struct gw_actions *r);
/* Queue one run (never blocks: a full queue, or no runner, drops it,
 * reported). Every failure (a non-zero exit, a signal, the timeout, a
 * spawn error) is logged. */
void gw_action_submit(struct gw_actions *r, const char *action, double timeout_s,
                      const char *unit, const char *json);
/* Split an action line into argv (NULL-terminated, pointing into buf) on
 * blanks, as it will run: the config checks it with this at load. Returns
 * the number of words, or -1 (none, too many, too long). */
int gw_action_argv(const char *action, char *buf, size_t buflen, char **argv, int max);

#endif
