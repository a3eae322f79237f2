/* SPDX-License-Identifier: MIT */
/* What every message of a unit starts with (docs/schemas/): the one place
 * the results, the statuses and the alarms take their common fields from. */
#ifndef GW_JSON_H
#define GW_JSON_H

#include <cjson/cJSON.h>
#include <stdint.h>

struct gw_unit_rt;

/* A message's common head: schema, site, gateway, unit, time_ms, time;
 * NULL when memory runs out. */
cJSON *gw_json_head(const char *schema, const struct gw_unit_rt *u, int64_t now_ms);

#endif
