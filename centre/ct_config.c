/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "ct_config.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#include <syslog.h>

#include "host_ini.h"
#include "host_mqtt_auth.h"

#define CFG(field) HOST_KEY_AT(struct ct_config, field)

static const char *const log_words[] = {"stderr", "syslog", NULL};

static const struct host_key centre_keys[] = {
    {"id", HOST_KEY_NAME, CFG(id), 0, 0, NULL, NULL, NULL},
    {"log", HOST_KEY_WORD, CFG(use_syslog), 0, 0, log_words, NULL, NULL},
    {"log_level", HOST_KEY_LOG_LEVEL, CFG(log_level), 0, 0, NULL, NULL, NULL},
    {"status_interval_s", HOST_KEY_INT, CFG(status_interval_s), 1, 86400, NULL, NULL, NULL},
    {"stale_s", HOST_KEY_INT, CFG(stale_s), 2, 7 * 86400, NULL, NULL, NULL},
    {"max_ahead_s", HOST_KEY_INT, CFG(max_ahead_s), 1, 86400, NULL, NULL, NULL},
    {"rollup_interval_s", HOST_KEY_INT, CFG(rollup_interval_s), 1, 3600, NULL, NULL, NULL},
    {"journal", HOST_KEY_YESNO, CFG(journal), 0, 0, NULL, NULL, NULL},
    {"batch", HOST_KEY_INT, CFG(batch), 1, 1000, NULL, NULL, NULL},
    {"keep_months", HOST_KEY_INT, CFG(keep_months), 0, 1200, NULL, NULL, NULL},
    {"payload", HOST_KEY_YESNO, CFG(payload), 0, 0, NULL, NULL, NULL},
    {"payload_months", HOST_KEY_INT, CFG(payload_months), 0, 1200, NULL, NULL, NULL},
};

static int key_uri(struct host_ini *ini, void *base, const char *section, const char *name,
                   const char *value)
{
    struct ct_config *c = base;

    if (host_mqtt_uri_scheme(value) == 0 || strlen(value) >= sizeof(c->mqtt_uri))
        return host_ini_fail(ini, "[%s] %s = %s: tcp://, mqtt://, ssl:// or mqtts://HOST:PORT",
                             section, name, value);
    snprintf(c->mqtt_uri, sizeof(c->mqtt_uri), "%s", value);
    return 1;
}

/* a filter of smamid/v1's topics: what the ingest understands */
static int key_topic(struct host_ini *ini, void *base, const char *section, const char *name,
                     const char *value)
{
    struct ct_config *c = base;

    if (strncmp(value, "smamid/v1/", 10) != 0 || strlen(value) >= sizeof(c->topic))
        return host_ini_fail(ini, "[%s] %s = %s: a filter under smamid/v1/ (smamid/v1/#)", section,
                             name, value);
    snprintf(c->topic, sizeof(c->topic), "%s", value);
    return 1;
}

/* A share group's name, or empty for none: docs/centre.md says to leave it
 * empty for one ingest, and an empty value was refused as a bad name. */
static int key_share_group(struct host_ini *ini, void *base, const char *section, const char *name,
                           const char *value)
{
    struct ct_config *c = base;

    if (strlen(value) >= sizeof(c->share_group) || !host_name_ok(value))
        return host_ini_fail(ini,
                             "[%s] %s = %s: empty (no shared subscription) or up to %zu letters, "
                             "digits, '-', '_' and '.'",
                             section, name, value, sizeof(c->share_group) - 1);
    snprintf(c->share_group, sizeof(c->share_group), "%s", value);
    return 1;
}

static const struct host_key mqtt_keys[] = {
    {"uri", HOST_KEY_FUNC, CFG(mqtt_uri), 0, 0, NULL, key_uri, NULL},
    {"client_id", HOST_KEY_NAME, CFG(client_id), 0, 0, NULL, NULL, NULL},
    {"share_group", HOST_KEY_FUNC, CFG(share_group), 0, 0, NULL, key_share_group, NULL},
    {"topic", HOST_KEY_FUNC, CFG(topic), 0, 0, NULL, key_topic, NULL},
    {"keepalive_s", HOST_KEY_INT, CFG(keepalive_s), 5, 300, NULL, NULL, NULL},
    {"state_dir", HOST_KEY_TEXT, CFG(state_dir), 0, 0, NULL, NULL, NULL},
};

static const struct host_key database_keys[] = {
    {"conninfo", HOST_KEY_TEXT, CFG(conninfo), 0, 0, NULL, NULL, NULL},
};

static const struct host_key gaps_keys[] = {
    {"settle_s", HOST_KEY_INT, CFG(settle_s), 1, 7 * 86400, NULL, NULL, NULL},
};

/* [site NAME]: gateways = ID ... (host_ini refuses the section given twice) */
static int site_key(struct host_ini *ini, struct ct_config *c, const char *section,
                    const char *name, const char *value)
{
    const char *site = section + 5;
    struct ct_site *s;
    char word[CT_SITE_NAME];
    const char *p = value;

    if (!host_name_ok(site) || strlen(site) >= CT_SITE_NAME)
        return host_ini_fail(ini, "[%s]: a site's name is 1..%d letters, digits, '-', '_', '.'",
                             section, CT_SITE_NAME - 1);
    if (c->nsites == 0 || strcmp(c->site[c->nsites - 1].name, site) != 0) {
        if (c->nsites == CT_MAX_SITES)
            return host_ini_fail(ini, "[%s]: more than %d sites", section, CT_MAX_SITES);
        s = &c->site[c->nsites++];
        snprintf(s->name, sizeof(s->name), "%s", site);
        s->line = ini->line;
    }
    s = &c->site[c->nsites - 1];
    if (strcmp(name, "gateways") != 0)
        return host_ini_fail(ini, "[%s] %s: unknown key (gateways)", section, name);
    while (*p != '\0') {
        size_t len = strcspn(p, " \t");

        if (len > 0) {
            if (len >= sizeof(word) || s->ngateways == CT_SITE_GATEWAYS)
                return host_ini_fail(ini, "[%s] gateways = %s: 1..%d gateway ids of up to %d "
                                     "characters", section, value, CT_SITE_GATEWAYS,
                                     CT_SITE_NAME - 1);
            memcpy(word, p, len);
            word[len] = '\0';
            if (!host_name_ok(word))
                return host_ini_fail(ini, "[%s] gateways = %s: \"%s\" is not a gateway id "
                                     "(letters, digits, '-', '_', '.')", section, value, word);
            memcpy(s->gateway[s->ngateways++], word, len + 1);
        }
        p += len;
        p += strspn(p, " \t");
    }
    if (s->ngateways == 0)
        return host_ini_fail(ini, "[%s] gateways = : at least one gateway id", section);
    return 1;
}

/* N numbers, n_opt more optional: how many were read, or -1 */
static int numbers(const char *value, double *v, int n, int n_opt)
{
    return host_parse_numbers(value, v, n, n_opt, NULL);
}

/* [unit SITE/UNIT]: where it is and what its tilt moves on the ground */
static int place_key(struct host_ini *ini, struct ct_config *c, const char *section,
                     const char *name, const char *value)
{
    const char *id = section + 5, *slash = strchr(id, '/');
    size_t slen = slash != NULL ? (size_t)(slash - id) : 0;
    struct ct_place *p;
    double v[3];
    int got;

    if (slash == NULL || slen == 0 || slen >= CT_SITE_NAME || strlen(slash + 1) >= CT_SITE_NAME ||
        strchr(slash + 1, '/') != NULL)
        return host_ini_fail(ini, "[%s]: [unit SITE/UNIT], each a name of up to %d characters",
                             section, CT_SITE_NAME - 1);
    p = c->nplaces > 0 ? &c->place[c->nplaces - 1] : NULL;
    if (p == NULL || strlen(p->site) != slen || strncmp(p->site, id, slen) != 0 ||
        strcmp(p->unit, slash + 1) != 0) {
        if (c->nplaces == CT_MAX_UNITS)
            return host_ini_fail(ini, "[%s]: more than %d units", section, CT_MAX_UNITS);
        p = &c->place[c->nplaces++];
        memcpy(p->site, id, slen);
        p->site[slen] = '\0';
        snprintf(p->unit, sizeof(p->unit), "%s", slash + 1);
        if (!host_name_ok(p->site) || !host_name_ok(p->unit))
            return host_ini_fail(ini, "[%s]: a site's and a unit's names are letters, digits, "
                                 "'-', '_', '.'", section);
        p->depth_m = -1;
        p->line = ini->line;
    }
    if (strcmp(name, "position") == 0) {
        got = numbers(value, v, 2, 1);
        if (got < 2 || !(fabs(v[0]) <= 90) || !(fabs(v[1]) <= 180))
            return host_ini_fail(ini, "[%s] position = %s: LATITUDE LONGITUDE [ELEVATION_M], "
                                 "WGS84 degrees (-90..90, -180..180)", section, value);
        p->have_latlon = 1;
        p->lat_deg = v[0];
        p->lon_deg = v[1];
    } else if (strcmp(name, "grid") == 0) {
        got = numbers(value, v, 2, 1);
        if (got < 2 || !(fabs(v[0]) < 1e8) || !(fabs(v[1]) < 1e8))
            return host_ini_fail(ini, "[%s] grid = %s: EAST_M NORTH_M [ELEVATION_M] on the site's "
                                 "grid", section, value);
        p->have_grid = 1;
        p->east_m = v[0];
        p->north_m = v[1];
    } else if (strcmp(name, "azimuth_deg") == 0) {
        if (numbers(value, v, 1, 0) != 1 || !(v[0] >= 0 && v[0] < 360))
            return host_ini_fail(ini, "[%s] azimuth_deg = %s: 0..360, clockwise from north: where "
                                 "a positive change moves the unit's top", section, value);
        p->have_azimuth = 1;
        p->azimuth_deg = v[0];
        return 1;
    } else if (strcmp(name, "lever_m") == 0) {
        if (numbers(value, v, 1, 0) != 1 || !(v[0] > 0 && v[0] <= 1000))
            return host_ini_fail(ini, "[%s] lever_m = %s: above 0, at most 1000: the length "
                                 "whose top the tilt moves", section, value);
        p->lever_m = v[0];
        return 1;
    } else if (strcmp(name, "chain") == 0) {
        if (!host_name_ok(value) || strlen(value) >= sizeof(p->chain))
            return host_ini_fail(ini, "[%s] chain = %s: a name (letters, digits, '-', '_', '.')",
                                 section, value);
        snprintf(p->chain, sizeof(p->chain), "%s", value);
        return 1;
    } else if (strcmp(name, "depth_m") == 0) {
        if (numbers(value, v, 1, 0) != 1 || !(v[0] >= 0 && v[0] <= 10000))
            return host_ini_fail(ini, "[%s] depth_m = %s: 0..10000 below the chain's top",
                                 section, value);
        p->depth_m = v[0];
        return 1;
    } else {
        return host_ini_fail(ini, "[%s] %s: unknown key (position, grid, azimuth_deg, lever_m, "
                             "chain, depth_m)", section, name);
    }
    if (got == 3) {
        p->have_elevation = 1;
        p->elevation_m = v[2];
    }
    return 1;
}

static int handler(struct host_ini *ini, const char *section, const char *name, const char *value)
{
    struct ct_config *c = ini->user;

    if (strncmp(section, "unit ", 5) == 0)
        return place_key(ini, c, section, name, value);
    if (strncmp(section, "site ", 5) == 0)
        return site_key(ini, c, section, name, value);
    if (strcmp(section, "centre") == 0)
        return HOST_INI_TABLE(ini, centre_keys, c, section, name, value);
    if (strcmp(section, "mqtt") == 0)
        return host_mqtt_section_key(ini, mqtt_keys, sizeof(mqtt_keys) / sizeof(mqtt_keys[0]), c,
                                     &c->auth, section, name, value);
    if (strcmp(section, "database") == 0)
        return HOST_INI_TABLE(ini, database_keys, c, section, name, value);
    if (strcmp(section, "gaps") == 0)
        return HOST_INI_TABLE(ini, gaps_keys, c, section, name, value);
    return host_ini_fail(ini, "[%s]: unknown section (centre, mqtt, database, gaps, site NAME, "
                         "unit SITE/UNIT)", section);
}

int ct_config_load(const char *path, struct ct_config *c, char *err, size_t n)
{
    int i;

    memset(c, 0, sizeof(*c));
    snprintf(c->path, sizeof(c->path), "%s", path);
    snprintf(c->id, sizeof(c->id), "centre");
    c->log_level = LOG_INFO;
    c->status_interval_s = 60;
    c->stale_s = 300;
    c->max_ahead_s = 600;
    c->rollup_interval_s = 60;
    c->journal = 1;
    c->batch = 100;
    c->payload = 1;
    snprintf(c->mqtt_uri, sizeof(c->mqtt_uri), "tcp://127.0.0.1:1883");
    snprintf(c->topic, sizeof(c->topic), "smamid/v1/#");
    snprintf(c->state_dir, sizeof(c->state_dir), "/var/lib/smamid-centre");
    c->keepalive_s = 20;
    snprintf(c->conninfo, sizeof(c->conninfo), "dbname=smamid");
    c->settle_s = 600;
    if (host_ini_parse(path, handler, c, err, n) != 0 ||
        host_mqtt_auth_check(&c->auth, c->mqtt_uri, path, err, n) != 0)
        return -1;
    for (i = 0; i < c->nsites; i++)
        if (c->site[i].ngateways == 0) {
            snprintf(err, n, "%s:%d: [site %s]: gateways = ID ... missing (the gateways that may "
                     "speak for the site)", path, c->site[i].line, c->site[i].name);
            return -1;
        }
    for (i = 0; i < c->nplaces; i++) {
        const struct ct_place *p = &c->place[i];
        const char *why = NULL;
        int k, site = -1;

        for (k = 0; k < c->nsites; k++)
            if (strcmp(c->site[k].name, p->site) == 0)
                site = k;
        if (site < 0)
            why = "no [site] section names its site";
        else if (p->have_latlon && p->have_grid)
            why = "position and grid: give one";
        else if ((p->chain[0] != '\0') != (p->depth_m >= 0))
            why = "chain and depth_m go together";
        else if (p->chain[0] != '\0' && p->lever_m <= 0)
            why = "a unit of a chain needs its lever_m (the segment it measures)";
        if (why != NULL) {
            snprintf(err, n, "%s:%d: [unit %s/%s]: %s", path, p->line, p->site, p->unit, why);
            return -1;
        }
    }
    /* a fixed client id: the broker keeps the session (and what arrives
     * meanwhile) while the ingest is away */
    if (c->client_id[0] == '\0')
        snprintf(c->client_id, sizeof(c->client_id), "smamid-centre-%s", c->id);
    return 0;
}

void ct_config_filter(const struct ct_config *c, char *buf, size_t n)
{
    if (c->share_group[0] != '\0')
        snprintf(buf, n, "$share/%s/%s", c->share_group, c->topic);
    else
        snprintf(buf, n, "%s", c->topic);
}
