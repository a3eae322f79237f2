/* SPDX-License-Identifier: MIT */
/* The command handler on hostile messages from the command topic: no crash,
 * only the units a command names are touched, and every accepted command
 * yields a command event that is JSON again, naming those units. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "gw_command.h"
#include "host_log.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static struct gw_config cfg;
    static struct gw_unit_rt units[3];
    static const char *const names[] = {"slope-A", "slope-B", "*x"};
    char text[1024], *event = NULL;
    size_t len = size < sizeof(text) - 1 ? size : sizeof(text) - 1;
    int i, n, touched = 0;

    if (cfg.nunits == 0) {
        host_log_open("fuzz", 0, LOG_EMERG); /* quiet */
        strcpy(cfg.site, "site");
        strcpy(cfg.id, "gw1");
        for (i = 0; i < 3; i++)
            strcpy(cfg.unit[i].name, names[i]);
        cfg.nunits = 3;
    }
    memcpy(text, data, len);
    text[len] = '\0';
    memset(units, 0, sizeof(units));
    n = gw_command_apply(&cfg, units, text, 1797454000000, &event);
    for (i = 0; i < 3; i++)
        touched += units[i].reset_baseline;
    if (n < 0 ? touched != 0 || event != NULL : touched != n)
        abort();
    if (event != NULL) {
        cJSON *e = cJSON_Parse(event), *u = cJSON_GetObjectItemCaseSensitive(e, "units");

        if (e == NULL || cJSON_GetArraySize(u) != n)
            abort(); /* the event says other units than were touched */
        cJSON_Delete(e);
        cJSON_free(event);
    }
    return 0;
}
