/* SPDX-License-Identifier: MIT */
/* Commands from the centre (docs/gateway.md, Commands). */
#ifndef GW_COMMAND_H
#define GW_COMMAND_H

#include <stdint.h>

#include "gw_config.h"
#include "gw_gateway.h"

/* Apply the command in text (JSON) to the configured units (units[i] is
 * cfg->unit[i]'s): the number of units it names, with the command event to
 * store (smamid/v1/command-event, malloc'd, in *event_json; NULL when out of
 * memory), or -1 for a text that is no command (logged, nothing done). */
int gw_command_apply(const struct gw_config *cfg, struct gw_unit_rt *units, const char *text,
                     int64_t now_ms, char **event_json);

#endif
