/* SPDX-License-Identifier: MIT */
/* The poll thread of one bus: asks each unit in turn, keeps its line fair,
 * and hands each new window to the results (docs/gateway.md, Polling). */
#ifndef GW_POLL_H
#define GW_POLL_H

#include <stddef.h>
#include <stdint.h>

struct smamid_reg_window;
struct gw_stop;

/* The poll threads' stop: set up once, then cleared before the threads start
 * and requested to end them (they wake at once, not at their next deadline). */
int gw_stop_init(struct gw_stop *s);
void gw_stop_clear(struct gw_stop *s);
void gw_stop_request(struct gw_stop *s);

/* The thread's body; arg is its struct gw_bus_rt. */
void *gw_poll_thread(void *arg);
/* A window no sensor of a unit of this range can give: 1 with the reason in
 * why, else 0. */
int gw_window_implausible(uint16_t full_scale_g, const struct smamid_reg_window *w, char *why,
                          size_t n);

#endif
