/* SPDX-License-Identifier: MIT */
/*
 * What waits in memory to be written to the outbox (gw_store.c): whole
 * put calls, copied (the caller's buffers are gone by the flush), oldest
 * first, at most `max` bytes. Beyond that room is made by the cap's
 * priority (docs/gateway.md, Durability): raw first, then status, then the
 * oldest results, and only what is worth no more than the newcomer; alarms
 * never. No SQLite here: the policy is testable on its own (test_gw_pending).
 */
#ifndef GW_PENDING_H
#define GW_PENDING_H

#include <stddef.h>

#include "gw_store.h"

/* One put call kept, in one allocation with its messages, their topics and
 * payloads, the unit's name and its learned noise. */
struct gw_pending_call {
    struct gw_pending_call *next;
    size_t bytes; /* what it counts in the queue's bytes */
    int n;
    struct gw_put *msgs;
    char *unit; /* NULL: no unit state */
    struct gw_unit_persist state;
};

struct gw_pending {
    struct gw_pending_call *head, **tail;
    size_t bytes, max;
    unsigned long dropped[GW_KIND_RAW + 1]; /* messages dropped to make room, by kind */
};

void gw_pending_init(struct gw_pending *q, size_t max);
/* What a call counts: its copy's size. */
size_t gw_pending_size(const struct gw_put *msgs, int n, const char *unit,
                       const struct gw_unit_persist *state);
/* Copy a call in at the end, making room by priority when it would pass
 * max. A call dropped for room keeps its unit state (a later call
 * supersedes it). 0, or -1 when nothing may make room for it (or memory
 * runs out: said in the log). */
int gw_pending_add(struct gw_pending *q, const struct gw_put *msgs, int n, const char *unit,
                   const struct gw_unit_persist *state);
/* Free the calls from the head up to (not including) stop: written. */
void gw_pending_take(struct gw_pending *q, const struct gw_pending_call *stop);

#endif
