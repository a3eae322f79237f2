/* SPDX-License-Identifier: MIT */
/* The poll thread of one bus: asks each unit in turn, keeps its line fair,
 * and hands each new window to the results (docs/gateway.md, Polling). */
#ifndef GW_POLL_H
#define GW_POLL_H

#include <stddef.h>
#include <stdint.h>

struct smamid_reg_window;
struct gw_stop;
struct gw_bus_rt;
struct gw_unit_rt;
struct host_io_info;

/* The poll threads' stop: set up once, then cleared before the threads start
 * and requested to end them (they wake at once, not at their next deadline). */
int gw_stop_init(struct gw_stop *s);
void gw_stop_clear(struct gw_stop *s);
void gw_stop_request(struct gw_stop *s);

/* The thread's body; arg is its struct gw_bus_rt. */
void *gw_poll_thread(void *arg);
/* The line time an exchange with asked lost to the bus's other units
 * (host_io_info), as gw_blame() reads it; the poll thread applies it. */
struct gw_blame {
    /* bytes that broke the silence before the request, trailing this unit's
     * reply (NULL: nobody's on the bus), and whether they kept the line so
     * long (over 50 ms) that it is held off for them; drips: it had stopped
     * that reply short and goes on a byte at a time */
    struct gw_unit_rt *stray_unit;
    unsigned stray;
    double stray_s;
    int hold_stray, drips;
    /* a unit that timed out just before and whose whole reply came during
     * this exchange: late, not the asked unit's fault; the exchange's line
     * time is held against it (NULL: none) */
    struct gw_unit_rt *late_unit;
    double late_s;
};

/* What the exchange's line time says of the others; no effect on anything.
 * Returns 1 when the asked unit heard another's late reply (so its own
 * failure is not held against it), else 0. */
int gw_blame(const struct gw_bus_rt *bus, const struct gw_unit_rt *asked,
             const struct host_io_info *in, struct gw_blame *b);

/* A window no sensor of a unit of this range can give: 1 with the reason in
 * why, else 0. */
int gw_window_implausible(uint16_t full_scale_g, const struct smamid_reg_window *w, char *why,
                          size_t n);

#endif
