/* SPDX-License-Identifier: MIT */
/* What every message of a unit starts with (docs/schemas/): the one place
 * the results, the statuses and the alarms take their common fields from;
 * and the numbers in them. */
#ifndef GW_JSON_H
#define GW_JSON_H

#include <cjson/cJSON.h>
#include <stddef.h>
#include <stdint.h>

struct gw_unit_rt;

/* A message's common head: schema, site, gateway, unit, time_ms, time;
 * NULL when memory runs out. */
cJSON *gw_json_head(const char *schema, const struct gw_unit_rt *u, int64_t now_ms);

/* Numbers as the gateway has them: fixed-point integers (µgon, µg, ms,
 * m°C). cJSON prints a double with "%1.15g", reads it back with sscanf and
 * prints it again with "%1.17g" when it differs: three stdio calls a number,
 * 45 % of the gateway's instructions at 32 units (callgrind, issue 14). The
 * decimal of v / 10^decimals is exact, so it is written as such, trailing
 * zeros dropped (1550000, 6 -> 1.55). */

/* key: v / 10^decimals (decimals <= 18), exactly; NULL without memory. */
cJSON *gw_json_fixed(cJSON *o, const char *key, int64_t v, unsigned decimals);
/* key: an integer. */
cJSON *gw_json_int(cJSON *o, const char *key, int64_t v);
/* key: v rounded to `decimals` places (<= 9); null when it is not finite,
 * cJSON's own form beyond ±9e9 (where a 64-bit integer no longer holds it). */
cJSON *gw_json_real(cJSON *o, const char *key, double v, unsigned decimals);
/* The text of v / 10^decimals into buf (at least GW_JSON_NUM_MAX bytes). */
#define GW_JSON_NUM_MAX 48
char *gw_json_format_fixed(char *buf, int64_t v, unsigned decimals);

#endif
