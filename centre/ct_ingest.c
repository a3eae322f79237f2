/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "ct_ingest.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "ct_config.h"
#include "host_ini.h"

static const char *const leaf_schema[] = {"smamid/v1/tilt", "smamid/v1/alarm-event",
                                          "smamid/v1/alarm-state", "smamid/v1/unit-status",
                                          "smamid/v1/gateway-status"};

static int fail(char *why, size_t n, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

static int fail(char *why, size_t n, const char *fmt, ...)
{
    va_list ap;

    va_start(ap, fmt);
    vsnprintf(why, n, fmt, ap);
    va_end(ap);
    return -1;
}

/* One level of a topic into dst: its length, or -1 when it is empty or too long. */
static int level(const char **p, char *dst, size_t n)
{
    size_t len = strcspn(*p, "/");

    if (len == 0 || len >= n)
        return -1;
    memcpy(dst, *p, len);
    dst[len] = '\0';
    *p += len + ((*p)[len] == '/');
    return (int)len;
}

int ct_topic(const char *topic, struct ct_msg *m, char *why, size_t n)
{
    const char *p = topic, *rest;
    char a[CT_NAME_MAX];

    memset(m, 0, sizeof(*m));
    if (strncmp(p, "smamid/v1/", 10) != 0)
        return fail(why, n, "not a smamid/v1 topic");
    p += 10;
    if (level(&p, m->site, sizeof(m->site)) < 0 || !host_name_ok(m->site) ||
        level(&p, m->unit, sizeof(m->unit)) < 0 || !host_name_ok(m->unit))
        return fail(why, n, "no site and unit (or gateway) in the topic");
    rest = p;
    if (strcmp(m->unit, "gateway") == 0) {
        /* smamid/v1/SITE/gateway/ID/...: the gateway's own topics */
        if (level(&p, a, sizeof(a)) < 0 || !host_name_ok(a))
            return fail(why, n, "no gateway id in the topic");
        snprintf(m->unit, sizeof(m->unit), "%s", a);
        m->kind = strcmp(p, "status") == 0 ? CT_GATEWAY_STATUS : CT_IGNORED;
        return 0;
    }
    if (strcmp(rest, "tilt") == 0)
        m->kind = CT_RESULT;
    else if (strcmp(rest, "alarm/event") == 0)
        m->kind = CT_ALARM_EVENT;
    else if (strcmp(rest, "alarm") == 0)
        m->kind = CT_ALARM_STATE;
    else if (strcmp(rest, "status") == 0)
        m->kind = CT_UNIT_STATUS;
    else
        m->kind = CT_IGNORED;
    return 0;
}

/* --- the checks: each names the field and what it must be ----------------- */

struct chk {
    const cJSON *root;
    char *why;
    size_t n;
    int bad;
    struct ct_msg *m; /* the row's columns go here once the checks pass */
};

/* "a.b": a member of a member */
static const cJSON *at(const struct chk *c, const char *path)
{
    char part[64];
    const cJSON *o = c->root;

    while (o != NULL && *path != '\0') {
        size_t len = strcspn(path, ".");

        if (len >= sizeof(part))
            return NULL;
        memcpy(part, path, len);
        part[len] = '\0';
        o = cJSON_GetObjectItemCaseSensitive(o, part);
        path += len + (path[len] == '.');
    }
    return o;
}

static void bad(struct chk *c, const char *path, const char *what)
{
    if (!c->bad)
        snprintf(c->why, c->n, "%s: %s", path, what);
    c->bad = 1;
}

static double number(struct chk *c, const char *path, double lo, double hi, const char *what)
{
    const cJSON *x = at(c, path);

    if (!cJSON_IsNumber(x) || !(x->valuedouble >= lo && x->valuedouble <= hi)) {
        bad(c, path, what);
        return 0;
    }
    return x->valuedouble;
}

/* an integer a double holds exactly (below 2^53) */
static int64_t integer(struct chk *c, const char *path, double lo, const char *what)
{
    double v = number(c, path, lo, 9007199254740991.0, what);

    if (!c->bad && v != floor(v))
        bad(c, path, what);
    return (int64_t)v;
}

static void text(struct chk *c, const char *path, const char *equal)
{
    const cJSON *x = at(c, path);

    if (!cJSON_IsString(x))
        bad(c, path, "a string");
    else if (equal != NULL && strcmp(x->valuestring, equal) != 0)
        bad(c, path, "not the topic's");
}

static void one_of(struct chk *c, const char *path, const char *const *words)
{
    const cJSON *x = at(c, path);

    for (; cJSON_IsString(x) && *words != NULL; words++)
        if (strcmp(x->valuestring, *words) == 0)
            return;
    bad(c, path, "not one of the schema's words");
}

static void boolean(struct chk *c, const char *path)
{
    if (!cJSON_IsBool(at(c, path)))
        bad(c, path, "true or false");
}

/* an angle object: gon, deg, sigma_gon (schema tilt, $defs angle) */
static void angle(struct chk *c, const char *name)
{
    char p[64];

    snprintf(p, sizeof(p), "%s.gon", name);
    number(c, p, -400, 400, "a number in [-400, 400] gon");
    snprintf(p, sizeof(p), "%s.deg", name);
    number(c, p, -360, 360, "a number in [-360, 360] degrees");
    snprintf(p, sizeof(p), "%s.sigma_gon", name);
    number(c, p, 0, 1e9, "a number >= 0 gon");
}

static void result(struct chk *c, struct ct_msg *m)
{
    static const char *const axes[] = {"x", "y", "z"};
    char p[32];
    int i;

    m->seq = integer(c, "seq", 1, "an integer >= 1");
    integer(c, "unit_window_seq", 0, "an integer >= 0");
    integer(c, "samples", 1, "an integer >= 1");
    for (i = 0; i < 3; i++) {
        /* the gateway publishes nothing beyond 1.5 x a unit's range, 16 g at most */
        snprintf(p, sizeof(p), "acc_g.%s", axes[i]);
        number(c, p, -24, 24, "a number in [-24, 24] g");
        snprintf(p, sizeof(p), "std_g.%s", axes[i]);
        number(c, p, 0, 24, "a number in [0, 24] g");
    }
    number(c, "temperature_c", -60, 150, "a number in [-60, 150] degC");
    text(c, "method", NULL);
    angle(c, "angle");
    if (!cJSON_IsNull(at(c, "change")))
        angle(c, "change");
    boolean(c, "quality.still");
    boolean(c, "quality.saturated");
    /* the level is a column: absent and null are no level, anything else an integer */
    if (at(c, "alarm") != NULL && !cJSON_IsNull(at(c, "alarm")))
        integer(c, "alarm.level", 0, "a level >= 0");
}

static void alarm_event(struct chk *c, struct ct_msg *m)
{
    static const char *const kinds[] = {"raise", "clear", NULL};
    const cJSON *v = at(c, "value"), *t = at(c, "threshold");

    m->seq = integer(c, "seq", 1, "an integer >= 1");
    text(c, "quantity", NULL);
    one_of(c, "kind", kinds);
    integer(c, "from.level", 0, "a level >= 0");
    integer(c, "to.level", 0, "a level >= 0");
    if (!cJSON_IsNumber(v) && !cJSON_IsBool(v))
        bad(c, "value", "a number, or true or false");
    if (!cJSON_IsNumber(t) && !cJSON_IsNull(t))
        bad(c, "threshold", "a number or null");
    text(c, "units", NULL);
}

/* --- the row's columns, in the statements' orders (ct_db.c) --------------- */

const char *ct_col(const struct ct_msg *m, int i)
{
    return i < m->ncol && m->col[i] >= 0 ? m->pool + m->col[i] : NULL;
}

static void col_text(struct chk *c, const char *v)
{
    struct ct_msg *m = c->m;
    size_t len = v != NULL ? strlen(v) : 0;

    if (m->ncol >= CT_COLS) {
        bad(c, "message", "more columns than its table has"); /* a bug here, not the sender's */
        return;
    }
    if (v == NULL) {
        m->col[m->ncol++] = -1;
        return;
    }
    if (len >= sizeof(m->pool) - m->used) {
        bad(c, "message", "its strings are longer than 4 kB together");
        return;
    }
    memcpy(m->pool + m->used, v, len + 1);
    m->col[m->ncol++] = (int)m->used;
    m->used += len + 1;
}

/* a number as text PostgreSQL reads back to the same double (17 digits) */
static void col_number(struct chk *c, const char *path)
{
    const cJSON *x = at(c, path);
    char t[32];

    if (!cJSON_IsNumber(x)) {
        col_text(c, NULL);
        return;
    }
    if (x->valuedouble == floor(x->valuedouble) && fabs(x->valuedouble) < 9007199254740992.0)
        snprintf(t, sizeof(t), "%.0f", x->valuedouble);
    else
        snprintf(t, sizeof(t), "%.17g", x->valuedouble);
    col_text(c, t);
}

static void col_string(struct chk *c, const char *path)
{
    const cJSON *x = at(c, path);

    col_text(c, cJSON_IsString(x) ? x->valuestring : NULL);
}

static void col_bool(struct chk *c, const char *path)
{
    const cJSON *x = at(c, path);

    col_text(c, cJSON_IsBool(x) ? (cJSON_IsTrue(x) ? "t" : "f") : NULL);
}

static void col_int(struct chk *c, int64_t v)
{
    char t[24];

    snprintf(t, sizeof(t), "%lld", (long long)v);
    col_text(c, t);
}

/* results: seq, time_ms, gateway, unit_window_seq, method, angle gon, deg,
 * sigma, change gon, sigma, acc x, y, z, temperature, still, saturated, alarm
 * level, the change before the thermal fit, the velocity and its sigma: what
 * the centre reads of a result, in columns (its payload may not be kept) */
static void cols_result(struct chk *c)
{
    col_int(c, c->m->seq);
    col_int(c, c->m->time_ms);
    col_string(c, "gateway");
    col_number(c, "unit_window_seq");
    col_string(c, "method");
    col_number(c, "angle.gon");
    col_number(c, "angle.deg");
    col_number(c, "angle.sigma_gon");
    col_number(c, "change.gon");
    col_number(c, "change.sigma_gon");
    col_number(c, "acc_g.x");
    col_number(c, "acc_g.y");
    col_number(c, "acc_g.z");
    col_number(c, "temperature_c");
    col_bool(c, "quality.still");
    col_bool(c, "quality.saturated");
    col_number(c, "alarm.level");
    col_number(c, "thermal.change_raw.gon");
    col_number(c, "velocity.gon_h");
    col_number(c, "velocity.sigma_gon_h");
}

/* alarm events: seq, time_ms, quantity, kind, from, to, value, threshold, units, and
 * the levels' names */
static void cols_event(struct chk *c)
{
    const cJSON *v = at(c, "value");

    col_int(c, c->m->seq);
    col_int(c, c->m->time_ms);
    col_string(c, "quantity");
    col_string(c, "kind");
    col_number(c, "from.level");
    col_number(c, "to.level");
    if (cJSON_IsBool(v))
        col_text(c, cJSON_IsTrue(v) ? "1" : "0");
    else
        col_number(c, "value");
    col_number(c, "threshold");
    col_string(c, "units");
    col_string(c, "from.name");
    col_string(c, "to.name");
}

/* the retained states of a unit: time_ms, then level and name, or status and reason */
static void cols_state(struct chk *c, const char *a, const char *b, int a_is_number)
{
    col_int(c, c->m->time_ms);
    if (a_is_number)
        col_number(c, a);
    else
        col_string(c, a);
    col_string(c, b);
}

/* A gateway's: time_ms, status, its incarnation and connection
 * (docs/schemas/gateway-status.schema.json); one made before those existed
 * had neither, and stands as its time with connection 0. */
static void gateway_status(struct chk *c)
{
    const cJSON *boot = at(c, "boot_ms");
    int64_t b = c->m->time_ms, conn = 0;

    text(c, "status", NULL);
    if (boot != NULL) {
        b = integer(c, "boot_ms", 0, "an integer >= 0 (ms since 1970)");
        conn = integer(c, "connection", 1, "an integer >= 1");
        /* the status orders by its incarnation: one that booted after it
         * spoke would stand against every real one (issue 29) */
        if (!c->bad && b > c->m->time_ms)
            bad(c, "boot_ms", "after the message's time_ms (a gateway speaks after it boots)");
    }
    if (c->bad)
        return;
    col_int(c, c->m->time_ms);
    col_string(c, "status");
    col_int(c, b);
    col_int(c, conn);
}

int ct_check(const char *topic, const char *payload, size_t len, struct ct_msg *m, char *why,
             size_t n)
{
    static const char *const unit_status[] = {"unknown", "online", "offline", "fault", NULL};
    struct chk c = {NULL, why, n, 0, m};
    cJSON *o;

    if (ct_topic(topic, m, why, n) != 0)
        return -1;
    if (m->kind == CT_IGNORED)
        return 0;
    o = cJSON_ParseWithLength(payload, len);
    if (!cJSON_IsObject(o)) {
        cJSON_Delete(o);
        return fail(why, n, "not a JSON object");
    }
    c.root = o;
    text(&c, "schema", leaf_schema[m->kind]);
    text(&c, "site", m->site);
    text(&c, m->kind == CT_GATEWAY_STATUS ? "gateway" : "unit", m->unit);
    m->time_ms = integer(&c, "time_ms", 0, "an integer >= 0 (ms since 1970)");
    if (m->kind == CT_GATEWAY_STATUS) {
        snprintf(m->gateway, sizeof(m->gateway), "%s", m->unit);
    } else {
        /* every schema names the gateway; the site's list (ct_accept) checks it */
        const cJSON *g = at(&c, "gateway");

        if (cJSON_IsString(g) && host_name_ok(g->valuestring) &&
            strlen(g->valuestring) < sizeof(m->gateway))
            snprintf(m->gateway, sizeof(m->gateway), "%s", g->valuestring);
        else if (g != NULL)
            bad(&c, "gateway", "a gateway id (letters, digits, '-', '_', '.')");
    }
    switch (m->kind) {
    case CT_RESULT:
        result(&c, m);
        if (!c.bad)
            cols_result(&c);
        break;
    case CT_ALARM_EVENT:
        alarm_event(&c, m);
        if (!c.bad)
            cols_event(&c);
        break;
    case CT_ALARM_STATE:
        integer(&c, "level", 0, "a level >= 0");
        text(&c, "name", NULL);
        if (!c.bad)
            cols_state(&c, "level", "name", 1);
        break;
    case CT_UNIT_STATUS:
        one_of(&c, "status", unit_status);
        text(&c, "reason", NULL);
        if (!c.bad)
            cols_state(&c, "status", "reason", 0);
        break;
    default: /* CT_GATEWAY_STATUS */
        gateway_status(&c);
        break;
    }
    cJSON_Delete(o);
    return c.bad ? -1 : 0;
}

/* A site with [unit SITE/UNIT] sections takes those units only */
static int unit_of_site(const struct ct_config *c, const struct ct_msg *m, char *why, size_t n)
{
    int i, any = 0;

    for (i = 0; i < c->nplaces; i++) {
        if (strcmp(c->place[i].site, m->site) != 0)
            continue;
        if (strcmp(c->place[i].unit, m->unit) == 0)
            return 0;
        any = 1;
    }
    return any ? fail(why, n, "unit: %s is not one of site %s's (its [unit %s/...] sections)",
                      m->unit, m->site, m->site)
               : 0;
}

int ct_accept(const struct ct_config *c, const struct ct_msg *m, int64_t now_ms, char *why,
              size_t n)
{
    int i, j;

    if (m->kind == CT_IGNORED)
        return 0;
    if (m->time_ms > now_ms + (int64_t)c->max_ahead_s * 1000)
        return fail(why, n,
                    "time_ms: %.0f s ahead of the centre's clock (at most [centre] max_ahead_s = "
                    "%d): a state stamped in the future would stand against every later one",
                    (double)(m->time_ms - now_ms) / 1000.0, c->max_ahead_s);
    if (c->nsites == 0)
        return 0;
    for (i = 0; i < c->nsites; i++) {
        const struct ct_site *s = &c->site[i];

        if (strcmp(s->name, m->site) != 0)
            continue;
        if (m->gateway[0] == '\0')
            return fail(why, n, "gateway: missing (site %s takes only its own gateways)", m->site);
        for (j = 0; j < s->ngateways && strcmp(s->gateway[j], m->gateway) != 0; j++)
            ;
        if (j == s->ngateways)
            return fail(why, n, "gateway: %s is not one of site %s's ([site %s] gateways = ...)",
                        m->gateway, m->site, m->site);
        return m->kind == CT_GATEWAY_STATUS ? 0 : unit_of_site(c, m, why, n);
    }
    return fail(why, n, "site: %s is not one of this centre's (its [site NAME] sections)",
                m->site);
}
