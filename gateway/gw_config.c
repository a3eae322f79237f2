/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "gw_config.h"

#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <syslog.h>
#include <unistd.h>

#include "gw_action.h"
#include "host_ini.h"
#include "host_window.h"

static int copy(struct host_ini *ini, char *dst, size_t n, const char *section, const char *name,
                const char *value)
{
    if (strlen(value) == 0 || strlen(value) >= n)
        return host_ini_fail(ini, "[%s] %s: 1..%zu characters", section, name, n - 1);
    snprintf(dst, n, "%s", value);
    return 1;
}

/* --- the simple sections, as tables (one line per key) --------------------- */

#define CFG(field) HOST_KEY_AT(struct gw_config, field)
#define BUS(field) HOST_KEY_AT(struct host_bus_cfg, field)
#define UNIT(field) HOST_KEY_AT(struct gw_unit_cfg, field)

static const char *const log_words[] = {"stderr", "syslog", NULL};

static const struct host_key gateway_keys[] = {
    {"site", HOST_KEY_NAME, CFG(site), 0, 0, NULL, NULL, NULL},
    {"id", HOST_KEY_NAME, CFG(id), 0, 0, NULL, NULL, NULL},
    {"log", HOST_KEY_WORD, CFG(use_syslog), 0, 0, log_words, NULL, NULL},
    {"log_level", HOST_KEY_LOG_LEVEL, CFG(log_level), 0, 0, NULL, NULL, NULL},
    {"poll_interval_s", HOST_KEY_DOUBLE, CFG(poll_interval_s), 0.05, 3600, NULL, NULL,
     "seconds, 0.05..3600"},
};

static int key_uri(struct host_ini *ini, void *base, const char *section, const char *name,
                   const char *value)
{
    struct gw_config *c = base;

    if (host_mqtt_uri_scheme(value) != 0)
        return copy(ini, c->mqtt_uri, sizeof(c->mqtt_uri), section, name, value);
    return host_ini_fail(ini, "[%s] %s = %s: tcp://, mqtt://, ssl:// or mqtts://HOST:PORT",
                         section, name, value);
}

static const struct host_key mqtt_keys[] = {
    {"uri", HOST_KEY_FUNC, CFG(mqtt_uri), 0, 0, NULL, key_uri, NULL},
    {"client_id", HOST_KEY_NAME, CFG(client_id), 0, 0, NULL, NULL, NULL},
    {"commands", HOST_KEY_YESNO, CFG(commands), 0, 0, NULL, NULL, "yes or no"},
    {"keepalive_s", HOST_KEY_INT, CFG(keepalive_s), 5, 30, NULL, NULL, NULL},
    {"qos", HOST_KEY_INT, CFG(qos), 0, 1, NULL, NULL, NULL},
};

static const struct host_key store_keys[] = {
    {"path", HOST_KEY_TEXT, CFG(store_path), 0, 0, NULL, NULL, NULL},
    {"max_mb", HOST_KEY_LONG, CFG(store_max_mb), 1, 1048576, NULL, NULL, NULL},
    {"retention_days", HOST_KEY_INT, CFG(retention_days), 1, 3650, NULL, NULL, NULL},
    {"commit_wait_ms", HOST_KEY_INT, CFG(commit_wait_ms), 0, 10000, NULL, NULL, NULL},
};

static int key_baud(struct host_ini *ini, void *base, const char *section, const char *name,
                    const char *value)
{
    if (host_parse_baud(value, &((struct host_bus_cfg *)base)->baud) != 0)
        return host_ini_fail(ini, "[%s] %s = %s: " HOST_BAUDS_ALLOWED, section, name, value);
    return 1;
}

static int key_parity(struct host_ini *ini, void *base, const char *section, const char *name,
                      const char *value)
{
    if (host_parse_parity(value, &((struct host_bus_cfg *)base)->parity) != 0)
        return host_ini_fail(ini, "[%s] %s = %s: " HOST_PARITY_ALLOWED, section, name, value);
    return 1;
}

static const struct host_key bus_keys[] = {
    {"device", HOST_KEY_TEXT, BUS(device), 0, 0, NULL, NULL, NULL},
    {"baud", HOST_KEY_FUNC, BUS(baud), 0, 0, NULL, key_baud, NULL},
    {"parity", HOST_KEY_FUNC, BUS(parity), 0, 0, NULL, key_parity, NULL},
    {"stop_bits", HOST_KEY_INT, BUS(stop_bits), 1, 2, NULL, NULL, NULL},
    {"rs485", HOST_KEY_YESNO, BUS(rs485), 0, 0, NULL, NULL, "yes or no"},
    {"response_timeout_ms", HOST_KEY_INT, BUS(response_timeout_ms), 10, 10000, NULL, NULL, NULL},
    {"frame_delay_ms", HOST_KEY_INT, BUS(frame_delay_ms), 0, 1000, NULL, NULL, NULL},
};

static struct host_bus_cfg *bus_of(struct host_ini *ini, struct gw_config *c, const char *bname)
{
    int i;

    for (i = 0; i < c->nbus; i++)
        if (strcmp(c->bus[i].name, bname) == 0)
            return &c->bus[i];
    if (c->nbus == GW_MAX_BUSES) {
        host_ini_fail(ini, "more than %d buses", GW_MAX_BUSES);
        return NULL;
    }
    {
        struct host_bus_cfg *b = &c->bus[c->nbus++];

        host_bus_defaults(b, bname);
        b->line = ini->line;
        return b;
    }
}

#define TABLE_KEY(keys, base) HOST_INI_TABLE(ini, keys, base, section, name, value)

/* --- alarms ---------------------------------------------------------------- */

#define MAX_HOLD_S (7 * 86400.0)

/* "T[/H[/RAISE_HOLD[/CLEAR_HOLD]]] ..." separated by blanks or commas. */
static int level_spec(struct host_ini *ini, struct gw_level_spec *sp, const char *section,
                      const char *name, const char *value, const char *unit, double max)
{
    char buf[256], *save = NULL, *tok;

    memset(sp, 0, sizeof(*sp));
    snprintf(buf, sizeof(buf), "%s", value);
    for (tok = strtok_r(buf, " \t,", &save); tok != NULL; tok = strtok_r(NULL, " \t,", &save)) {
        char *part[4] = {NULL, NULL, NULL, NULL}, *p = tok;
        double v[4] = {0, -1, -1, -1};
        int k, np = 0;

        if (sp->n == SMAMID_ALARM_MAX_LEVELS)
            return host_ini_fail(ini, "[%s] %s: at most %d levels", section, name,
                                 SMAMID_ALARM_MAX_LEVELS);
        while (np < 4 && p != NULL) {
            part[np++] = p;
            p = strchr(p, '/');
            if (p != NULL)
                *p++ = '\0';
        }
        if (p != NULL)
            np = 5;
        for (k = 0; k < np && np <= 4; k++)
            if (host_parse_double(part[k], 0, k < 2 ? max : MAX_HOLD_S, &v[k]) != 0)
                np = 5;
        if (np > 4 || v[0] <= 0 || v[1] >= v[0])
            return host_ini_fail(ini,
                                 "[%s] %s = %s: up to %d levels THRESHOLD[/HYSTERESIS[/RAISE_HOLD_S"
                                 "[/CLEAR_HOLD_S]]], %s, 0 < hysteresis < threshold ≤ %g",
                                 section, name, value, SMAMID_ALARM_MAX_LEVELS, unit, max);
        if (sp->n > 0 && v[0] <= sp->raise[sp->n - 1])
            return host_ini_fail(ini, "[%s] %s = %s: thresholds must rise from level to level",
                                 section, name, value);
        /* hysteresis by default a tenth of the threshold */
        if (sp->n > 0 && v[0] - (v[1] >= 0 ? v[1] : v[0] / 10) <= sp->raise[sp->n - 1])
            return host_ini_fail(ini,
                                 "[%s] %s = %s: level %d clears at or below level %d's threshold: "
                                 "give it a smaller hysteresis",
                                 section, name, value, sp->n + 1, sp->n);
        sp->raise[sp->n] = v[0];
        sp->hyst[sp->n] = v[1];
        sp->raise_hold_s[sp->n] = v[2];
        sp->clear_hold_s[sp->n] = v[3];
        sp->n++;
    }
    if (sp->n == 0)
        return host_ini_fail(ini, "[%s] %s: at least one threshold", section, name);
    return 1;
}

static const struct host_key alarm_keys[GW_AK_COUNT];

/* change_x_sigma = 5 6 7: each level's threshold in σ too, lowest first
 * (0: that level in its unit alone); the levels' count is its quantity's. */
static int key_sigma(struct host_ini *ini, void *base, const char *section, const char *name,
                     const char *value)
{
    struct gw_alarm_keys *k = base;
    double v[SMAMID_ALARM_MAX_LEVELS] = {0};
    int q = strncmp(name, "change_x", 8) == 0   ? 0
            : strncmp(name, "change_y", 8) == 0 ? 1
            : strncmp(name, "change_t", 8) == 0 ? 2
                                                : 3,
        n = host_parse_numbers(value, v, 1, SMAMID_ALARM_MAX_LEVELS - 1, NULL), i;

    for (i = 0; i < n; i++)
        if (v[i] < 0 || v[i] > 100 || (i > 0 && v[i] > 0 && v[i] <= v[i - 1]))
            n = -1;
    if (n < 1)
        return host_ini_fail(ini,
                             "[%s] %s = %s: up to %d multiples of σ, one per level, rising "
                             "(0..100; 0: that level in its own unit alone)",
                             section, name, value, SMAMID_ALARM_MAX_LEVELS);
    memcpy(k->sigma[q], v, sizeof(v));
    return 1;
}

/* The field a level key of alarm_keys names */
static struct gw_level_spec *level_of(void *base, const char *name)
{
    size_t i;

    for (i = 0; i < GW_AK_COUNT && strcmp(alarm_keys[i].name, name) != 0; i++)
        ;
    return (struct gw_level_spec *)(void *)((char *)base + alarm_keys[i].off);
}

static int key_levels_gon(struct host_ini *ini, void *base, const char *section, const char *name,
                          const char *value)
{
    return level_spec(ini, level_of(base, name), section, name, value, "gon", 200);
}

static int key_levels_rate(struct host_ini *ini, void *base, const char *section, const char *name,
                           const char *value)
{
    return level_spec(ini, level_of(base, name), section, name, value, "gon/h", 10000);
}

static int key_levels_mg(struct host_ini *ini, void *base, const char *section, const char *name,
                         const char *value)
{
    return level_spec(ini, level_of(base, name), section, name, value, "mg", 2000);
}

static int key_temperature(struct host_ini *ini, void *base, const char *section, const char *name,
                           const char *value)
{
    struct gw_temp_range *t = &((struct gw_alarm_keys *)base)->temp;

    t->from_cal = strcmp(value, "calibration") == 0;
    if (!t->from_cal && (host_parse_doubles(value, t->c, 2) != 0 || t->c[0] >= t->c[1] ||
                         t->c[0] < -100 || t->c[1] > 200))
        return host_ini_fail(ini,
                             "[%s] %s = %s: MIN MAX in °C (−100..200, MIN < MAX) or "
                             "calibration (the calibration file's range)",
                             section, name, value);
    return 1;
}

#define AK(field) HOST_KEY_AT(struct gw_alarm_keys, field)
static const char *const rate_of_words[] = {"x", "y", "total", NULL};

/* The alarm keys of [alarms] and of a unit (with its "alarm_" prefix), in
 * the order of enum gw_alarm_key: bit i of gw_alarm_keys.set is key i, and a
 * unit's key replaces [alarms]' by its field (unit_alarms). */
static const struct host_key alarm_keys[GW_AK_COUNT] = {
    {"change_x", HOST_KEY_FUNC, AK(change[0]), 0, 0, NULL, key_levels_gon, NULL},
    {"change_y", HOST_KEY_FUNC, AK(change[1]), 0, 0, NULL, key_levels_gon, NULL},
    {"change_total", HOST_KEY_FUNC, AK(change[2]), 0, 0, NULL, key_levels_gon, NULL},
    {"rate", HOST_KEY_FUNC, AK(rate), 0, 0, NULL, key_levels_rate, NULL},
    {"raise_hold_s", HOST_KEY_DOUBLE, AK(raise_hold_s), 0, MAX_HOLD_S, NULL, NULL,
     "seconds, 0..604800"},
    {"clear_hold_s", HOST_KEY_DOUBLE, AK(clear_hold_s), 0, MAX_HOLD_S, NULL, NULL,
     "seconds, 0..604800"},
    {"rate_window_s", HOST_KEY_DOUBLE, AK(rate_window_s), 10, 7 * 86400, NULL, NULL,
     "seconds, 10..604800"},
    {"rate_of", HOST_KEY_WORD, AK(rate_of), 0, 0, rate_of_words, NULL, NULL},
    {"offline_s", HOST_KEY_DOUBLE, AK(offline_s), 0, MAX_HOLD_S, NULL, NULL, "seconds, 0..604800"},
    {"saturation", HOST_KEY_YESNO, AK(saturation), 0, 0, NULL, NULL, NULL},
    {"norm_mg", HOST_KEY_FUNC, AK(norm), 0, 0, NULL, key_levels_mg, NULL},
    {"temperature_c", HOST_KEY_FUNC, AK(temp), 0, 0, NULL, key_temperature, NULL},
    {"forecast", HOST_KEY_YESNO, AK(forecast), 0, 0, NULL, NULL, NULL},
    {"forecast_min_rate", HOST_KEY_DOUBLE, AK(forecast_min_rate), 0.0001, 10000, NULL, NULL,
     "gon/h, 0.0001..10000"},
    {"forecast_window_s", HOST_KEY_DOUBLE, AK(forecast_window_s), 60, 24 * 86400, NULL, NULL,
     "seconds, 60..2073600"},
    {"change_x_sigma", HOST_KEY_FUNC, AK(sigma[0]), 0, 0, NULL, key_sigma, NULL},
    {"change_y_sigma", HOST_KEY_FUNC, AK(sigma[1]), 0, 0, NULL, key_sigma, NULL},
    {"change_total_sigma", HOST_KEY_FUNC, AK(sigma[2]), 0, 0, NULL, key_sigma, NULL},
    {"rate_sigma", HOST_KEY_FUNC, AK(sigma[3]), 0, 0, NULL, key_sigma, NULL},
};

/* One alarm key (without the unit's "alarm_" prefix); 1 ok, 0 error, -1 not an alarm key. */
static int alarm_key(struct host_ini *ini, struct gw_alarm_keys *k, const char *section,
                     const char *name, const char *value)
{
    size_t i;
    int rc;

    for (i = 0; i < GW_AK_COUNT && strcmp(name, alarm_keys[i].name) != 0; i++)
        ;
    if (i == GW_AK_COUNT)
        return -1;
    rc = host_ini_key(ini, &alarm_keys[i], 1, k, section, name, value);
    if (rc == 1)
        k->set |= 1u << i;
    return rc;
}

static int key_level_names(struct host_ini *ini, void *base, const char *section, const char *name,
                           const char *value)
{
    struct gw_config *c = base;
    char buf[256], *save = NULL, *tok;
    int n = 0;

    (void)name;
    snprintf(buf, sizeof(buf), "%s", value);
    for (tok = strtok_r(buf, " \t,", &save); tok != NULL; tok = strtok_r(NULL, " \t,", &save)) {
        if (n == SMAMID_ALARM_MAX_LEVELS || !host_name_ok(tok) ||
            strlen(tok) >= sizeof(c->level_name[0]))
            return host_ini_fail(ini,
                                 "[%s] levels = %s: up to %d names (letters, digits, "
                                 "'-', '_', '.'), lowest first",
                                 section, value, SMAMID_ALARM_MAX_LEVELS);
        snprintf(c->level_name[++n], sizeof(c->level_name[0]), "%s", tok);
    }
    return n > 0 ? 1 : host_ini_fail(ini, "[%s] levels: at least one name", section);
}

static int key_action(struct host_ini *ini, void *base, const char *section, const char *name,
                      const char *value)
{
    struct gw_config *c = base;
    char buf[GW_PATH_MAX], *argv[GW_ACTION_MAX_ARGS + 1];

    if (!copy(ini, c->action, sizeof(c->action), section, name, value))
        return 0;
    if (gw_action_argv(c->action, buf, sizeof(buf), argv, GW_ACTION_MAX_ARGS) < 0 ||
        argv[0][0] != '/')
        return host_ini_fail(ini,
                             "[%s] action = %s: an absolute program path and up to %d "
                             "arguments, separated by blanks (no shell, no quoting)",
                             section, value, GW_ACTION_MAX_ARGS - 1);
    if (access(argv[0], X_OK) != 0)
        return host_ini_fail(ini, "[%s] action = %s: %s: %s", section, value, argv[0],
                             strerror(errno));
    return 1;
}

/* [alarms]' own keys, besides the alarm keys a unit may give too */
static const struct host_key alarms_only_keys[] = {
    {"levels", HOST_KEY_FUNC, CFG(level_name), 0, 0, NULL, key_level_names, NULL},
    {"action", HOST_KEY_FUNC, CFG(action), 0, 0, NULL, key_action, NULL},
    {"action_timeout_s", HOST_KEY_DOUBLE, CFG(action_timeout_s), 0.1, 3600, NULL, NULL,
     "seconds, 0.1..3600"},
    {"action_min_level", HOST_KEY_INT, CFG(action_min_level), 1, SMAMID_ALARM_MAX_LEVELS, NULL,
     NULL, NULL},
};

static int alarms_section_key(struct host_ini *ini, struct gw_config *c, const char *section,
                              const char *name, const char *value)
{
    const size_t n = sizeof(alarms_only_keys) / sizeof(alarms_only_keys[0]);
    char more[256];
    size_t i, len = 0;
    int rc = alarm_key(ini, &c->alarm_keys, section, name, value);

    if (c->alarms_line == 0)
        c->alarms_line = ini->line;
    if (rc < 0)
        rc = host_ini_key(ini, alarms_only_keys, n, c, section, name, value);
    if (rc >= 0)
        return rc;
    for (i = 0; i < n && len < sizeof(more); i++)
        len += (size_t)snprintf(more + len, sizeof(more) - len, "%s%s", i ? ", " : "",
                                alarms_only_keys[i].name);
    return host_ini_unknown(ini, alarm_keys, GW_AK_COUNT, section, name, more);
}

static void levels_to_cfg(const struct gw_level_spec *sp, double scale, double hold_r,
                          double hold_c, struct smamid_alarm_cfg *q)
{
    int k;

    memset(q, 0, sizeof(*q));
    q->nlevels = (uint8_t)sp->n;
    q->flags = SMAMID_ALARM_ABS;
    for (k = 0; k < sp->n; k++) {
        double h = sp->hyst[k] >= 0 ? sp->hyst[k] : sp->raise[k] / 10;

        q->level[k].raise = (int32_t)llround(sp->raise[k] * scale);
        q->level[k].clear = (int32_t)llround((sp->raise[k] - h) * scale);
        q->level[k].raise_hold_ms =
            (uint32_t)llround((sp->raise_hold_s[k] >= 0 ? sp->raise_hold_s[k] : hold_r) * 1000);
        q->level[k].clear_hold_ms =
            (uint32_t)llround((sp->clear_hold_s[k] >= 0 ? sp->clear_hold_s[k] : hold_c) * 1000);
    }
}

static void one_level(struct smamid_alarm_cfg *q, int32_t raise, int32_t clear, double hold_s)
{
    memset(q, 0, sizeof(*q));
    q->nlevels = 1;
    q->level[0].raise = raise;
    q->level[0].clear = clear;
    q->level[0].raise_hold_ms = (uint32_t)llround(hold_s * 1000);
}

/* The unit's keys over [alarms], then into the library's units. */
static int unit_alarms(const struct gw_config *c, struct gw_unit_cfg *u, char *err, size_t errlen)
{
    struct gw_alarm_keys k = c->alarm_keys;
    const struct gw_alarm_keys *uk = &u->alarm_keys;
    struct smamid_unit_alarm_cfg *a = &u->alarm;
    int i, q;

    for (i = 0; i < GW_AK_COUNT; i++)
        if (uk->set & (1u << i)) {
            memcpy((char *)&k + alarm_keys[i].off, (const char *)uk + alarm_keys[i].off,
                   alarm_keys[i].size);
            k.set |= 1u << i;
        }
    memset(a, 0, sizeof(*a));
    for (q = 0; q < 3; q++)
        if (k.set & (1u << (GW_AK_CHANGE_X + q)))
            levels_to_cfg(&k.change[q], 1e6, k.raise_hold_s, k.clear_hold_s, &a->q[q]);
    if (k.set & (1u << GW_AK_RATE))
        levels_to_cfg(&k.rate, 1e6, k.raise_hold_s, k.clear_hold_s, &a->q[SMAMID_AQ_RATE]);
    if (k.set & (1u << GW_AK_NORM))
        levels_to_cfg(&k.norm, 1e3, 0, 0, &a->q[SMAMID_AQ_NORM]);
    if (k.offline_s > 0)
        one_level(&a->q[SMAMID_AQ_OFFLINE], 1, 1, k.offline_s);
    if (k.saturation)
        one_level(&a->q[SMAMID_AQ_SATURATION], 1, 1, 0);
    if (k.set & (1u << GW_AK_TEMPERATURE)) {
        /* raised half a degree outside the range, cleared back inside */
        one_level(&a->q[SMAMID_AQ_TEMPERATURE], 500, 1, 0);
        if (k.temp.from_cal) {
            a->temp_min_mdegc = u->cal.temp_min_mdegc;
            a->temp_max_mdegc = u->cal.temp_max_mdegc;
        } else {
            a->temp_min_mdegc = (int32_t)llround(k.temp.c[0] * 1000);
            a->temp_max_mdegc = (int32_t)llround(k.temp.c[1] * 1000);
        }
    }
    memset(&u->alarm_sigma, 0, sizeof(u->alarm_sigma));
    for (q = 0; q < 4; q++)
        if (k.set & (1u << (GW_AK_CHANGE_X_SIGMA + q))) {
            int l;

            for (l = 0; l < SMAMID_ALARM_MAX_LEVELS; l++)
                u->alarm_sigma.times_q4[q][l] = (uint16_t)llround(k.sigma[q][l] * 16);
        }
    a->rate_of = (uint8_t)(k.set & (1u << GW_AK_RATE_OF) ? k.rate_of : u->axis);
    a->rate_window_ms = (uint32_t)llround(k.rate_window_s * 1000);
    a->rate_min_span_ms = a->rate_window_ms / 2;
    if (k.forecast) {
        a->forecast_min_rate_ugon_h = (int32_t)llround(k.forecast_min_rate * 1e6);
        a->forecast_min_points = 8;
        a->forecast_window_ms = (uint32_t)llround(k.forecast_window_s * 1000);
    }
    u->alarms = k.forecast != 0;
    for (q = 0; q < SMAMID_AQ_COUNT; q++)
        if (a->q[q].nlevels > 0)
            u->alarms = 1;
    if (u->alarms && smamid_unit_alarm_check(a) != SMAMID_OK) {
        snprintf(err, errlen, "%s:%d: [unit %s]: inconsistent alarm limits", c->path, u->line,
                 u->name);
        return -1;
    }
    return 0;
}

static int key_unit_bus(struct host_ini *ini, void *base, const char *section, const char *name,
                        const char *value)
{
    const struct gw_config *c = ini->user;
    int i;

    for (i = 0; i < c->nbus; i++)
        if (strcmp(c->bus[i].name, value) == 0) {
            ((struct gw_unit_cfg *)base)->bus = i;
            return 1;
        }
    return host_ini_fail(ini, "[%s] %s = %s: no [bus %s] section above", section, name, value,
                         value);
}

static int key_address(struct host_ini *ini, void *base, const char *section, const char *name,
                       const char *value)
{
    struct gw_unit_cfg *u = base;
    long v;

    u->address_line = ini->line; /* for the duplicate check after the file */
    if (host_parse_long(value, 1, 247, &v) != 0)
        return host_ini_fail(ini, "[%s] %s = %s: an integer 1..247", section, name, value);
    u->address = (int)v;
    return 1;
}

static int key_calibration(struct host_ini *ini, void *base, const char *section,
                           const char *name, const char *value)
{
    struct gw_unit_cfg *u = base;
    char err[512];

    if (!copy(ini, u->calibration, sizeof(u->calibration), section, name, value))
        return 0;
    if (host_calfile_load(value, &u->cal, err, sizeof(err)) != 0)
        return host_ini_fail(ini, "[%s] %s: %s", section, name, err);
    u->has_cal = 1;
    return 1;
}

static int key_mounting(struct host_ini *ini, void *base, const char *section, const char *name,
                        const char *value)
{
    struct gw_unit_cfg *u = base;

    /* the unit axis that is vertical when level, and its sign: z+, x-, ... */
    if (strlen(value) != 2 || strchr("xyz", value[0]) == NULL || strchr("+-", value[1]) == NULL)
        return host_ini_fail(ini, "[%s] %s = %s: x+, x-, y+, y-, z+ or z-", section, name, value);
    u->mount.vertical_axis = (uint8_t)(value[0] - 'x');
    u->mount.vertical_sign = (int8_t)(value[1] == '+' ? 1 : -1);
    return 1;
}

static int key_noise(struct host_ini *ini, void *base, const char *section, const char *name,
                     const char *value)
{
    struct gw_unit_cfg *u = base;

    if (host_parse_noise(value, u->noise_ug_q8) != 0)
        return host_ini_fail(ini,
                             "[%s] %s = %s: the part's noise per sample in mg, one number "
                             "or x y z, each 0 (unknown) to 1000",
                             section, name, value);
    return 1;
}

static int key_method(struct host_ini *ini, void *base, const char *section, const char *name,
                      const char *value)
{
    static const char *const m[] = {"auto", "x", "y", "z", "biaxial", "triaxial"};
    struct gw_unit_cfg *u = base;
    int i;

    for (i = 0; i < 6; i++)
        if (strcmp(value, m[i]) == 0) {
            u->method = (enum gw_method)i;
            if (u->method == GW_METHOD_Y)
                u->axis = 1;
            return 1;
        }
    return host_ini_fail(ini, "[%s] %s = %s: auto, x, y, z, biaxial or triaxial", section, name,
                         value);
}

static int key_baseline(struct host_ini *ini, void *base, const char *section, const char *name,
                        const char *value)
{
    struct gw_unit_cfg *u = base;

    if (host_parse_double(value, -200, 200, &u->baseline_gon) != 0)
        return host_ini_fail(ini, "[%s] %s = %s: −200..200 gon", section, name, value);
    u->baseline_set = 1;
    return 1;
}

static const char *const axis_words[] = {"x", "y", NULL};

static const struct host_key unit_keys[] = {
    {"bus", HOST_KEY_FUNC, UNIT(bus), 0, 0, NULL, key_unit_bus, NULL},
    {"address", HOST_KEY_FUNC, UNIT(address), 0, 0, NULL, key_address, NULL},
    {"calibration", HOST_KEY_FUNC, UNIT(calibration), 0, 0, NULL, key_calibration, NULL},
    {"mounting", HOST_KEY_FUNC, UNIT(mount), 0, 0, NULL, key_mounting, NULL},
    {"method", HOST_KEY_FUNC, UNIT(method), 0, 0, NULL, key_method, NULL},
    {"axis", HOST_KEY_WORD, UNIT(axis), 0, 0, axis_words, NULL,
     "x or y (the horizontal axis the slope tilts)"},
    {"average", HOST_KEY_INT, UNIT(average), 1, 3600, NULL, NULL, NULL},
    {"publish_interval_s", HOST_KEY_DOUBLE, UNIT(publish_interval_s), 0, 86400, NULL, NULL,
     "seconds, 0..86400 (0: every result)"},
    {"raw", HOST_KEY_YESNO, UNIT(raw), 0, 0, NULL, NULL, "yes or no"},
    {"baseline_gon", HOST_KEY_FUNC, UNIT(baseline_gon), 0, 0, NULL, key_baseline, NULL},
    {"noise_mg", HOST_KEY_FUNC, UNIT(noise_ug_q8), 0, 0, NULL, key_noise, NULL},
    {"thermal_fit_days", HOST_KEY_DOUBLE, UNIT(thermal_fit_days), 0, 365, NULL, NULL,
     "days, 0..365 (0: no in-place thermal fit)"},
    {"thermal_min_range_c", HOST_KEY_DOUBLE, UNIT(thermal_min_range_c), 0.5, 100, NULL, NULL,
     "degC, 0.5..100"},
    {"thermal_max_trend", HOST_KEY_DOUBLE, UNIT(thermal_max_trend), 0, 10, NULL, NULL,
     "gon/day, 0..10"},
};

static int unit_key(struct host_ini *ini, struct gw_unit_cfg *u, const char *section,
                    const char *name, const char *value)
{
    int rc;

    if (strncmp(name, "alarm_", 6) == 0) {
        rc = alarm_key(ini, &u->alarm_keys, section, name + 6, value);
        if (rc >= 0)
            return rc;
    }
    rc = host_ini_key(ini, unit_keys, sizeof(unit_keys) / sizeof(unit_keys[0]), u, section, name,
                      value);
    return rc >= 0 ? rc
                   : host_ini_unknown(ini, unit_keys, sizeof(unit_keys) / sizeof(unit_keys[0]),
                                      section, name, "alarm_KEY with a key of [alarms]");
}

static int handler(struct host_ini *ini, const char *section, const char *name, const char *value)
{
    struct gw_config *c = ini->user;

    if (strcmp(section, "gateway") == 0)
        return TABLE_KEY(gateway_keys, c);
    if (strcmp(section, "mqtt") == 0)
        return host_mqtt_section_key(ini, mqtt_keys, sizeof(mqtt_keys) / sizeof(mqtt_keys[0]), c,
                                     &c->auth, section, name, value);
    if (strcmp(section, "store") == 0)
        return TABLE_KEY(store_keys, c);
    if (strcmp(section, "alarms") == 0)
        return alarms_section_key(ini, c, section, name, value);
    if (strncmp(section, "bus ", 4) == 0) {
        struct host_bus_cfg *b;

        if (!host_name_ok(section + 4) || strlen(section + 4) == 0 ||
            strlen(section + 4) >= GW_NAME_MAX)
            return host_ini_fail(ini, "[%s]: a bus name of letters, digits, '-', '_', '.'",
                                 section);
        b = bus_of(ini, c, section + 4);
        return b == NULL ? 0 : TABLE_KEY(bus_keys, b);
    }
    if (strncmp(section, "unit ", 5) == 0) {
        const char *uname = section + 5;
        struct gw_unit_cfg *u = c->nunits > 0 ? &c->unit[c->nunits - 1] : NULL;

        if (u == NULL || strcmp(u->name, uname) != 0) {
            int i;

            if (!host_name_ok(uname) || strlen(uname) == 0 || strlen(uname) >= GW_NAME_MAX)
                return host_ini_fail(ini, "[%s]: a unit name of letters, digits, '-', '_', '.'",
                                     section);
            /* smamid/v1/SITE/gateway/... are the gateway's own topics: a unit of
             * that name would be read as it (docs/gateway.md, MQTT) */
            if (strcmp(uname, "gateway") == 0)
                return host_ini_fail(ini,
                                     "[%s]: \"gateway\" names the gateway's own topics; "
                                     "another unit name",
                                     section);
            for (i = 0; i < c->nunits; i++)
                if (strcmp(c->unit[i].name, uname) == 0)
                    return host_ini_fail(ini, "[%s]: a second section for this unit", section);
            if (c->nunits == GW_MAX_UNITS)
                return host_ini_fail(ini, "more than %d units", GW_MAX_UNITS);
            u = &c->unit[c->nunits++];
            memset(u, 0, sizeof(*u));
            snprintf(u->name, sizeof(u->name), "%s", uname);
            u->bus = -1;
            smamid_cal_identity(&u->cal);
            u->mount.vertical_axis = SMAMID_AXIS_Z;
            u->mount.vertical_sign = 1;
            u->average = 1;
            /* a week of the unit's own heat and cold; refused under 3 degC of it,
             * or when the slope moved 0.02 gon/day meanwhile (docs/calibration.md) */
            u->thermal_fit_days = 7;
            u->thermal_min_range_c = 3;
            u->thermal_max_trend = 0.02;
            u->line = ini->line;
        }
        return unit_key(ini, u, section, name, value);
    }
    return host_ini_fail(
        ini, "[%s]: unknown section (gateway, mqtt, store, alarms, bus NAME, unit NAME)", section);
}

int gw_config_load(const char *path, struct gw_config *cfg, char *err, size_t errlen)
{
    int i, j;

    /* All but the units, each zeroed when its section starts: the 247 of
     * them are 456 kB, which a whole memset would make resident for a
     * gateway of 32 (issue 14); nothing reads a unit past nunits. */
    memset(cfg, 0, offsetof(struct gw_config, unit));
    memset(&cfg->nunits, 0, sizeof(*cfg) - offsetof(struct gw_config, nunits));
    snprintf(cfg->path, sizeof(cfg->path), "%s", path);
    snprintf(cfg->site, sizeof(cfg->site), "site");
    snprintf(cfg->id, sizeof(cfg->id), "gateway");
    cfg->log_level = LOG_INFO;
    cfg->poll_interval_s = 1.0;
    snprintf(cfg->mqtt_uri, sizeof(cfg->mqtt_uri), "tcp://127.0.0.1:1883");
    cfg->keepalive_s = 20;
    cfg->qos = 1;
    snprintf(cfg->store_path, sizeof(cfg->store_path), "/var/lib/smamid/outbox.sqlite");
    cfg->store_max_mb = 1024;
    cfg->retention_days = 30;
    cfg->commit_wait_ms = 50;
    {
        static const char *const names[] = {"normal", "attention", "pre-alarm", "alarm",
                                            "emergency"};

        for (i = 0; i <= SMAMID_ALARM_MAX_LEVELS; i++)
            snprintf(cfg->level_name[i], sizeof(cfg->level_name[i]), "%s", names[i]);
    }
    cfg->alarm_keys.rate_window_s = 1800;
    cfg->alarm_keys.forecast_min_rate = 0.05;
    cfg->alarm_keys.forecast_window_s = 6 * 3600; /* the onset leaves the fit within hours */
    cfg->action_timeout_s = 10;
    cfg->action_min_level = 1;

    if (host_ini_parse(path, handler, cfg, err, errlen) != 0)
        return -1;
    if (cfg->client_id[0] == '\0')
        snprintf(cfg->client_id, sizeof(cfg->client_id), "smamid-%s-%s", cfg->site, cfg->id);
    for (i = 0; i < cfg->nbus; i++)
        if (cfg->bus[i].device[0] == '\0') {
            snprintf(err, errlen, "%s:%d: [bus %s]: device is required", path, cfg->bus[i].line,
                     cfg->bus[i].name);
            return -1;
        }
    if (cfg->nunits == 0) {
        snprintf(err, errlen, "%s: no [unit NAME] section: nothing to poll", path);
        return -1;
    }
    for (i = 0; i < cfg->nunits; i++) {
        struct gw_unit_cfg *u = &cfg->unit[i];

        if (u->bus < 0 || u->address == 0) {
            snprintf(err, errlen, "%s:%d: [unit %s]: bus and address are required", path, u->line,
                     u->name);
            return -1;
        }
        for (j = 0; j < i; j++)
            if (cfg->unit[j].bus == u->bus && cfg->unit[j].address == u->address) {
                snprintf(err, errlen, "%s:%d: [unit %s]: address %d on bus %s is unit %s's", path,
                         u->address_line, u->name, u->address, cfg->bus[u->bus].name, cfg->unit[j].name);
                return -1;
            }
    }
    for (i = 0; i < cfg->nunits; i++)
        if (unit_alarms(cfg, &cfg->unit[i], err, errlen) != 0)
            return -1;
    return host_mqtt_auth_check(&cfg->auth, cfg->mqtt_uri, path, err, errlen);
}

const char *gw_config_fixed_change(const struct gw_config *run, const struct gw_config *next)
{
    /* the keys that a running gateway has built into its connection, its
     * topics or its open store, in the order of docs/gateway.md */
    static const struct {
        const char *name;
        size_t off;
    } strs[] = {
        {"[gateway] site", offsetof(struct gw_config, site)},
        {"[gateway] id", offsetof(struct gw_config, id)},
        {"[mqtt] uri", offsetof(struct gw_config, mqtt_uri)},
        {"[mqtt] client_id", offsetof(struct gw_config, client_id)},
        {"[mqtt] ca_file", offsetof(struct gw_config, auth.ca_file)},
        {"[mqtt] cert_file", offsetof(struct gw_config, auth.cert_file)},
        {"[mqtt] key_file", offsetof(struct gw_config, auth.key_file)},
        {"[mqtt] username", offsetof(struct gw_config, auth.username)},
        {"[mqtt] password_file", offsetof(struct gw_config, auth.password_file)},
        {"[store] path", offsetof(struct gw_config, store_path)},
    };
    size_t i;

    for (i = 0; i < sizeof(strs) / sizeof(strs[0]); i++)
        if (strcmp((const char *)run + strs[i].off, (const char *)next + strs[i].off) != 0)
            return strs[i].name;
    if (run->keepalive_s != next->keepalive_s)
        return "[mqtt] keepalive_s";
    if (run->commands != next->commands)
        return "[mqtt] commands";
    if (run->auth.allow_insecure_credentials != next->auth.allow_insecure_credentials)
        return "[mqtt] allow_insecure_credentials";
    if (run->store_max_mb != next->store_max_mb)
        return "[store] max_mb";
    return NULL;
}

unsigned long gw_config_hash(const char *path)
{
    /* FNV-1a: stable across runs and machines */
    unsigned long h = 2166136261ul;
    FILE *f = fopen(path, "rb");
    int ch;

    if (f == NULL)
        return 0;
    while ((ch = fgetc(f)) != EOF)
        h = ((h ^ (unsigned long)ch) * 16777619ul) & 0xFFFFFFFFul;
    fclose(f);
    return h;
}
