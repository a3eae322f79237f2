/* SPDX-License-Identifier: MIT */
#include "gw_json.h"

#include <math.h>
#include <string.h>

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
        !cJSON_AddStringToObject(o, "unit", u->ucfg->name) || !gw_json_int(o, "time_ms", now_ms) ||
        !cJSON_AddStringToObject(o, "time", when)) {
        cJSON_Delete(o); /* out of memory: no message rather than half of one */
        return NULL;
    }
    return o;
}

char *gw_json_format_fixed(char *buf, int64_t v, unsigned decimals)
{
    /* written backwards from the end: fraction, point, integer part, sign */
    char tmp[GW_JSON_NUM_MAX], *p = tmp + sizeof(tmp);
    uint64_t m = v < 0 ? 0 - (uint64_t)v : (uint64_t)v; /* INT64_MIN too */
    unsigned d;
    int fraction = 0;

    *--p = '\0';
    for (d = 0; d < decimals && d < 18; d++) {
        unsigned digit = (unsigned)(m % 10);

        m /= 10;
        if (digit != 0 || fraction) {
            *--p = (char)('0' + digit);
            fraction = 1;
        }
    }
    if (fraction)
        *--p = '.';
    do {
        *--p = (char)('0' + m % 10);
        m /= 10;
    } while (m != 0);
    if (v < 0)
        *--p = '-';
    return memcpy(buf, p, (size_t)(tmp + sizeof(tmp) - p));
}

cJSON *gw_json_fixed(cJSON *o, const char *key, int64_t v, unsigned decimals)
{
    char text[GW_JSON_NUM_MAX];

    return cJSON_AddRawToObject(o, key, gw_json_format_fixed(text, v, decimals));
}

cJSON *gw_json_int(cJSON *o, const char *key, int64_t v)
{
    return gw_json_fixed(o, key, v, 0);
}

cJSON *gw_json_real(cJSON *o, const char *key, double v, unsigned decimals)
{
    static const double pow10[] = {1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9};

    if (!isfinite(v))
        return cJSON_AddNullToObject(o, key);
    if (decimals > 9)
        decimals = 9;
    if (fabs(v) >= 9e9)
        return cJSON_AddNumberToObject(o, key, v);
    return gw_json_fixed(o, key, llround(v * pow10[decimals]), decimals);
}
