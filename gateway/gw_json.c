/* SPDX-License-Identifier: MIT */
#include "gw_json.h"

#include "gw_gateway.h"
#include "host_clock.h"

cJSON *gw_json_head(const char *schema, const struct gw_unit_rt *u, int64_t now_ms)
{
    cJSON *o = cJSON_CreateObject();
    char when[40];

    host_iso8601(now_ms, when, sizeof(when));
    if (o == NULL || !cJSON_AddStringToObject(o, "schema", schema) ||
        !cJSON_AddStringToObject(o, "site", u->cfg->site) ||
        !cJSON_AddStringToObject(o, "gateway", u->cfg->id) ||
        !cJSON_AddStringToObject(o, "unit", u->ucfg->name) ||
        !cJSON_AddNumberToObject(o, "time_ms", (double)now_ms) ||
        !cJSON_AddStringToObject(o, "time", when)) {
        cJSON_Delete(o); /* out of memory: no message rather than half of one */
        return NULL;
    }
    return o;
}
