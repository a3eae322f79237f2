/* SPDX-License-Identifier: MIT */
/* The command topic's messages (docs/gateway.md, Commands): parsed here, with
 * no I/O, so the fuzzer can feed them (tests/fuzz/fuzz_command.c). */
#include "gw_command.h"

#include <cjson/cJSON.h>
#include <string.h>

#include "gw_json.h"
#include "host_clock.h"
#include "host_log.h"

/* Every accepted command is told to the centre, in the outbox with the
 * alarms (first, never dropped): a baseline reset clears raised alarms, and
 * the operator at 3 a.m. must see why. MQTT 3.1.1 does not say who published;
 * the broker's ACL decides who may (docs/gateway.md), and a command may name
 * its sender in "by". */
static char *command_event(const struct gw_config *cfg, const cJSON *cmd, const char *action,
                           const char *unit, cJSON *units, int64_t now_ms)
{
    cJSON *o = cJSON_CreateObject(), *by = cJSON_GetObjectItemCaseSensitive(cmd, "by");
    char when[40], *json;

    if (o == NULL) {
        cJSON_Delete(units);
        return NULL;
    }
    host_iso8601(now_ms, when, sizeof(when));
    cJSON_AddStringToObject(o, "schema", "smamid/v1/command-event");
    cJSON_AddStringToObject(o, "site", cfg->site);
    cJSON_AddStringToObject(o, "gateway", cfg->id);
    gw_json_int(o, "time_ms", now_ms);
    cJSON_AddStringToObject(o, "time", when);
    cJSON_AddStringToObject(o, "action", action);
    cJSON_AddStringToObject(o, "unit", unit);
    cJSON_AddItemToObject(o, "units", units);
    if (cJSON_IsString(by) && strlen(by->valuestring) <= 64)
        cJSON_AddStringToObject(o, "by", by->valuestring);
    else
        cJSON_AddNullToObject(o, "by");
    json = cJSON_PrintUnformatted(o);
    cJSON_Delete(o);
    return json;
}

int gw_command_apply(const struct gw_config *cfg, struct gw_unit_rt *units, const char *text,
                     int64_t now_ms, char **event_json)
{
    cJSON *o = cJSON_Parse(text), *unit, *action, *names;
    int i, n = 0;

    *event_json = NULL;
    unit = cJSON_GetObjectItemCaseSensitive(o, "unit");
    action = cJSON_GetObjectItemCaseSensitive(o, "action");
    if (!cJSON_IsString(unit) || !cJSON_IsString(action) ||
        strcmp(action->valuestring, "reset_baseline") != 0) {
        host_log(LOG_WARNING, "command ignored: expected {\"unit\": NAME, \"action\": "
                              "\"reset_baseline\"}");
        cJSON_Delete(o);
        return -1;
    }
    names = cJSON_CreateArray();
    for (i = 0; i < cfg->nunits; i++)
        if (strcmp(cfg->unit[i].name, unit->valuestring) == 0 ||
            strcmp(unit->valuestring, "*") == 0) {
            units[i].reset_baseline = 1;
            cJSON_AddItemToArray(names, cJSON_CreateString(cfg->unit[i].name));
            n++;
        }
    host_log(LOG_NOTICE, "command reset_baseline for %.64s: %d unit(s)", unit->valuestring, n);
    *event_json = command_event(cfg, o, action->valuestring, unit->valuestring, names, now_ms);
    if (*event_json == NULL)
        host_log(LOG_ERR, "command reset_baseline for %.64s: out of memory for its event",
                 unit->valuestring);
    cJSON_Delete(o);
    return n;
}
