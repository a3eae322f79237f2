/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "gw_ini.h"

#include <errno.h>
#include <ini.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct ctx {
    struct gw_ini ini;
    gw_ini_handler handler;
    FILE *f;
};

static char *reader(char *str, int num, void *stream)
{
    struct ctx *c = stream;
    char *r = fgets(str, num, c->f);
    size_t len;

    if (r == NULL)
        return NULL;
    c->ini.line++;
    /* inih reads a line in pieces of its buffer: the tail of a longer line
     * would be parsed as a line of its own, and every later line number would
     * be off. Such a line is an error of its own line. */
    len = strlen(r);
    if (len > 0 && r[len - 1] != '\n' && !feof(c->f)) {
        gw_ini_fail(&c->ini, "a line of %d characters or more (the limit is %d)", num - 1,
                    num - 2);
        return NULL;
    }
    return r;
}

static int trampoline(void *user, const char *section, const char *name, const char *value)
{
    struct ctx *c = user;

    return c->handler(&c->ini, section, name, value);
}

int gw_ini_fail(struct gw_ini *ini, const char *fmt, ...)
{
    if (!ini->failed) {
        char msg[512];
        va_list ap;

        va_start(ap, fmt);
        vsnprintf(msg, sizeof(msg), fmt, ap);
        va_end(ap);
        snprintf(ini->err, ini->errlen, "%s:%d: %s", ini->path, ini->line, msg);
        ini->failed = 1;
    }
    return 0;
}

int gw_ini_parse(const char *path, gw_ini_handler handler, void *user, char *err, size_t errlen)
{
    struct ctx c;
    int rc;

    memset(&c, 0, sizeof(c));
    c.ini.path = path;
    c.ini.err = err;
    c.ini.errlen = errlen;
    c.ini.user = user;
    c.handler = handler;
    c.f = fopen(path, "r");
    if (c.f == NULL) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        return -1;
    }
    rc = ini_parse_stream(reader, &c, trampoline, &c);
    fclose(c.f);
    if (c.ini.failed)
        return -1;
    if (rc != 0) {
        snprintf(err, errlen, "%s:%d: not a \"key = value\" line or a [section]", path, rc);
        return -1;
    }
    return 0;
}

int gw_parse_long(const char *s, long lo, long hi, long *out)
{
    char *end;
    long v;

    errno = 0;
    v = strtol(s, &end, 10);
    if (end == s || *end != '\0' || errno != 0 || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

int gw_parse_double(const char *s, double lo, double hi, double *out)
{
    char *end;
    double v;

    errno = 0;
    v = strtod(s, &end);
    if (end == s || *end != '\0' || errno != 0 || !isfinite(v) || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

int gw_parse_doubles(const char *s, double *out, int n)
{
    int k;

    for (k = 0; k < n; k++) {
        char *end;

        errno = 0;
        out[k] = strtod(s, &end);
        if (end == s || errno != 0 || !isfinite(out[k]))
            return -1;
        s = end;
    }
    while (*s == ' ' || *s == '\t')
        s++;
    return *s == '\0' ? 0 : -1;
}
