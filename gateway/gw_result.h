/* SPDX-License-Identifier: MIT */
/* From a unit's window to the messages a monitoring centre receives, stored
 * in the outbox: the tilt result, the raw samples, the unit's status. */
#ifndef GW_RESULT_H
#define GW_RESULT_H

#include <stdint.h>

struct gw_bus_rt;
struct gw_unit_rt;
struct smamid_reg_window;
struct smamid_reg_ring_header;

/* Each says its failures in the log (the rule: gw_gateway.h); the poller
 * only goes on.
 *
 * Build and store the tilt result of a window; 0 or -1 (the result is lost,
 * its sequence number and baseline are not taken). */
int gw_result_store(struct gw_bus_rt *bus, struct gw_unit_rt *u, const struct smamid_reg_window *w,
                    int64_t now_ms);
/* Store the raw samples of a ring read not stored before (de-duplicated by
 * sample sequence number); 0 or -1 (they are asked for again next cycle). */
int gw_raw_store(struct gw_bus_rt *bus, struct gw_unit_rt *u,
                 const struct smamid_reg_ring_header *h, const int16_t (*samples)[3],
                 int64_t now_ms);
/* The unit's in-place thermal fit at its start: learning, or the fit kept
 * in its saved state (u->persist.thermal); again from scratch when forget.
 * Its learned noise too, from store (NULL: none). */
struct gw_store;
void gw_thermal_start(struct gw_unit_rt *u, struct gw_store *store, int forget);
/* Store the unit's retained status message. One that cannot be (no memory,
 * a store that fails) is said in the log and marked (u->status_unsaved): the
 * poller stores it again 10 s later at the soonest, as a centre would
 * otherwise keep the status before for good. */
int gw_status_store(struct gw_bus_rt *bus, struct gw_unit_rt *u, int64_t now_ms);

#endif
