/* SPDX-License-Identifier: MIT */
/* What a message from a gateway is, before it goes into the database: its
 * kind from the topic (docs/gateway.md, MQTT), and the checks of its
 * schema (docs/schemas/) that a monitoring centre relies on: the types, the
 * ranges and units of the numbers it stores in columns, and that the
 * message says the site and unit its topic says. No database, no MQTT:
 * tests/unit/test_ct_ingest.c checks it alone. */
#ifndef CT_INGEST_H
#define CT_INGEST_H

#include <stddef.h>
#include <stdint.h>

enum ct_kind {
    CT_RESULT,         /* smamid/v1/SITE/UNIT/tilt */
    CT_ALARM_EVENT,    /* smamid/v1/SITE/UNIT/alarm/event */
    CT_ALARM_STATE,    /* smamid/v1/SITE/UNIT/alarm (retained) */
    CT_UNIT_STATUS,    /* smamid/v1/SITE/UNIT/status (retained) */
    CT_GATEWAY_STATUS, /* smamid/v1/SITE/gateway/ID/status (retained) */
    CT_IGNORED         /* raw samples, command events, anything else of smamid/v1 */
};

#define CT_NAME_MAX 64
#define CT_COLS 24    /* a row's columns beside the site, unit and payload, at most */
#define CT_POOL 4096  /* their text, together */

struct ct_msg {
    enum ct_kind kind;
    char site[CT_NAME_MAX], unit[CT_NAME_MAX]; /* unit: the gateway's id for CT_GATEWAY_STATUS */
    int64_t seq;                               /* results and alarm events; 0 otherwise */
    int64_t time_ms;                           /* when the gateway made it */
    char gateway[CT_NAME_MAX];                 /* the gateway it names ("" none) */
    /* The row's columns as the database takes them, text in the order of its
     * kind's statement (ct_db.c, which names them): read once here, from the
     * tree the checks parsed, so that PostgreSQL does not parse the payload
     * again for each column. col[i] is an offset into pool, or -1 for NULL. */
    int ncol;
    int col[CT_COLS];
    char pool[CT_POOL];
    size_t used;
};

/* Column i's text, or NULL for SQL's NULL. */
const char *ct_col(const struct ct_msg *m, int i);

/* The topic's kind, site and unit: 0, or -1 with why (not smamid/v1, a
 * name no gateway gives). */
int ct_topic(const char *topic, struct ct_msg *m, char *why, size_t n);

/* The topic and the payload checked together: 0 with m filled, or -1 with
 * why ("angle.gon: a number in [-400, 400]"): such a message is kept apart
 * (rejected), never stored as a result. An ignored kind is 0 unchecked. */
int ct_check(const char *topic, const char *payload, size_t len, struct ct_msg *m, char *why,
             size_t n);

/* Whom the centre believes (docs/centre.md, Whom the centre believes): with
 * [site NAME] sections, only those sites, each from its own gateways; and
 * at any time, nothing timed more than max_ahead_s ahead of now_ms (a state
 * stamped in the far future would stand against every later one). 0, or -1
 * with why. The broker's ACL keeps each gateway's login to its own site;
 * this keeps the centre to the sites it was told of. */
struct ct_config;
int ct_accept(const struct ct_config *c, const struct ct_msg *m, int64_t now_ms, char *why,
              size_t n);

#endif
