/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "host_ini.h"

#include <errno.h>
#include <fcntl.h>
#include <ini.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <syslog.h>
#include <unistd.h>

struct ctx {
    struct host_ini ini;
    host_ini_handler handler;
    FILE *f;
    long bytes;        /* read so far: a file that grows is cut at the limit too */
    char section[200]; /* the one the last key was in */
};

/* A section (name "") or a key of one, and the line it was first on */
struct host_ini_seen {
    char *section, *name;
    int line;
};

static char *reader(char *str, int num, void *stream)
{
    struct ctx *c = stream;
    char *r = fgets(str, num, c->f);
    size_t len;

    if (r == NULL)
        return NULL;
    c->ini.line++;
    len = strlen(r);
    c->bytes += (long)len;
    if (c->bytes > HOST_INI_MAX_BYTES) {
        host_ini_fail(&c->ini, "more than %ld bytes: not a file of this kind",
                      (long)HOST_INI_MAX_BYTES);
        return NULL;
    }
    /* inih reads a line in pieces of its buffer: the tail of a longer line
     * would be parsed as a line of its own, and every later line number would
     * be off. Such a line is an error of its own line. */
    if (len > 0 && r[len - 1] != '\n' && !feof(c->f)) {
        host_ini_fail(&c->ini, "a line of %d characters or more (the limit is %d)", num - 1,
                      num - 2);
        return NULL;
    }
    return r;
}

/* The line (section, name) was first met on, or 0; then it is kept as met here. */
static int seen_before(struct host_ini *ini, const char *section, const char *name)
{
    struct host_ini_seen *e;
    size_t i;

    for (i = 0; i < ini->nseen; i++)
        if (strcmp(ini->seen[i].section, section) == 0 && strcmp(ini->seen[i].name, name) == 0)
            return ini->seen[i].line;
    if (ini->nseen == ini->seen_cap) {
        size_t cap = ini->seen_cap ? 2 * ini->seen_cap : 32;

        e = realloc(ini->seen, cap * sizeof(*e));
        if (e == NULL)
            return 0; /* unchecked rather than refused */
        ini->seen = e;
        ini->seen_cap = cap;
    }
    e = &ini->seen[ini->nseen];
    e->section = strdup(section);
    e->name = strdup(name);
    if (e->section == NULL || e->name == NULL) {
        free(e->section);
        free(e->name);
        return 0;
    }
    e->line = ini->line;
    ini->nseen++;
    return 0;
}

static int repeatable(const struct host_ini *ini, const char *name)
{
    const char *const *k;

    for (k = ini->repeatable; k != NULL && *k != NULL; k++)
        if (strcmp(*k, name) == 0)
            return 1;
    return 0;
}

static int trampoline(void *user, const char *section, const char *name, const char *value)
{
    struct ctx *c = user;
    int first;

    /* a section met again after others: its keys would merge with the first's */
    if (strcmp(section, c->section) != 0) {
        first = seen_before(&c->ini, section, "");
        if (first != 0)
            return host_ini_fail(&c->ini, "[%s] given a second time (first on line %d): one "
                                          "section each",
                                 section, first);
        snprintf(c->section, sizeof(c->section), "%s", section);
    }
    if (!repeatable(&c->ini, name) && (first = seen_before(&c->ini, section, name)) != 0)
        return host_ini_fail(&c->ini, "[%s] %s given a second time (first on line %d): one "
                                      "value each, the file says which",
                             section, name, first);
    return c->handler(&c->ini, section, name, value);
}

int host_ini_fail(struct host_ini *ini, const char *fmt, ...)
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

int host_ini_parse(const char *path, host_ini_handler handler, void *user, char *err, size_t errlen)
{
    return host_ini_parse_list(path, handler, user, NULL, err, errlen);
}

int host_ini_parse_list(const char *path, host_ini_handler handler, void *user,
                        const char *const *repeatable_keys, char *err, size_t errlen)
{
    struct ctx c;
    struct stat st;
    size_t i;
    int rc, fd;

    memset(&c, 0, sizeof(c));
    c.ini.path = path;
    c.ini.err = err;
    c.ini.errlen = errlen;
    c.ini.user = user;
    c.ini.repeatable = repeatable_keys;
    c.handler = handler;
    /* a device, a FIFO or a folder is read for ever, or blocks (a FIFO even
     * in fopen: hence O_NONBLOCK): a regular file only, of a configuration's
     * size */
    fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        return -1;
    }
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) || st.st_size > HOST_INI_MAX_BYTES) {
        if (S_ISREG(st.st_mode))
            snprintf(err, errlen, "%s: %lld bytes: more than a file of this kind (%ld at most)",
                     path, (long long)st.st_size, (long)HOST_INI_MAX_BYTES);
        else
            snprintf(err, errlen, "%s: not a regular file", path);
        close(fd);
        return -1;
    }
    c.f = fdopen(fd, "r");
    if (c.f == NULL) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        close(fd);
        return -1;
    }
    rc = ini_parse_stream(reader, &c, trampoline, &c);
    fclose(c.f);
    for (i = 0; i < c.ini.nseen; i++) {
        free(c.ini.seen[i].section);
        free(c.ini.seen[i].name);
    }
    free(c.ini.seen);
    if (c.ini.failed)
        return -1;
    if (rc != 0) {
        snprintf(err, errlen, "%s:%d: not a \"key = value\" line or a [section]", path, rc);
        return -1;
    }
    return 0;
}

int host_parse_long(const char *s, long lo, long hi, long *out)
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

int host_parse_double(const char *s, double lo, double hi, double *out)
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

int host_parse_numbers(const char *s, double *out, int n, int n_opt, const double *dash)
{
    int k = 0;
    char *end;

    while (*s != '\0') {
        while (*s == ' ' || *s == '\t')
            s++;
        if (*s == '\0')
            break;
        if (k == n + n_opt)
            return -1;
        if (dash != NULL && s[0] == '-' && (s[1] == '\0' || s[1] == ' ' || s[1] == '\t')) {
            out[k++] = *dash;
            s++;
            continue;
        }
        errno = 0;
        out[k] = strtod(s, &end);
        if (end == s || errno != 0 || !isfinite(out[k]))
            return -1;
        if (*end != '\0' && *end != ' ' && *end != '\t')
            return -1; /* "1,2" or "3x" */
        k++;
        s = end;
    }
    return k >= n ? k : -1;
}

int host_parse_doubles(const char *s, double *out, int n)
{
    return host_parse_numbers(s, out, n, 0, NULL) == n ? 0 : -1;
}

int host_name_ok(const char *s)
{
    for (; *s != '\0'; s++)
        if (!((*s >= 'a' && *s <= 'z') || (*s >= 'A' && *s <= 'Z') || (*s >= '0' && *s <= '9') ||
              *s == '-' || *s == '_' || *s == '.'))
            return 0;
    return 1;
}

/* true/false as well: both are written in the field (an index's low bit is the value) */
static const char *const yesno[] = {"no", "yes", "false", "true", NULL};
static const char *const log_levels[] = {"error", "warning", "notice", "info", "debug", NULL};

static int bad(struct host_ini *ini, const struct host_key *k, const char *section,
               const char *value)
{
    char allowed[256];

    if (k->allowed != NULL) {
        snprintf(allowed, sizeof(allowed), "%s", k->allowed);
    } else if (k->type == HOST_KEY_YESNO) {
        snprintf(allowed, sizeof(allowed), "yes or no (or true, false)");
    } else if (k->type == HOST_KEY_WORD || k->type == HOST_KEY_LOG_LEVEL) {
        const char *const *w = k->type == HOST_KEY_LOG_LEVEL ? log_levels : k->words;
        size_t len = 0;

        allowed[0] = '\0';
        for (; *w != NULL && len < sizeof(allowed); w++)
            len += (size_t)snprintf(allowed + len, sizeof(allowed) - len, "%s%s",
                                    len == 0 ? "" : w[1] == NULL ? " or " : ", ", *w);
    } else if (k->type == HOST_KEY_TEXT) {
        snprintf(allowed, sizeof(allowed), "1..%zu characters", k->size - 1);
    } else if (k->type == HOST_KEY_NAME) {
        snprintf(allowed, sizeof(allowed), "1..%zu letters, digits, '-', '_' and '.' only",
                 k->size - 1);
    } else if (k->type == HOST_KEY_DOUBLE) {
        snprintf(allowed, sizeof(allowed), "%g..%g", k->lo, k->hi);
    } else {
        snprintf(allowed, sizeof(allowed), "an integer %.0f..%.0f", k->lo, k->hi);
    }
    return host_ini_fail(ini, "[%s] %s = %s: %s", section, k->name, value, allowed);
}

int host_ini_key(struct host_ini *ini, const struct host_key *keys, size_t n, void *base,
                 const char *section, const char *name, const char *value)
{
    const struct host_key *k;
    char *f;
    size_t i;
    long l;
    double d;

    for (i = 0; i < n && strcmp(keys[i].name, name) != 0; i++)
        ;
    if (i == n)
        return -1;
    k = &keys[i];
    f = (char *)base + k->off;
    switch (k->type) {
    case HOST_KEY_INT:
    case HOST_KEY_LONG:
        if (host_parse_long(value, (long)k->lo, (long)k->hi, &l) != 0)
            return bad(ini, k, section, value);
        if (k->type == HOST_KEY_INT)
            *(int *)(void *)f = (int)l;
        else
            *(long *)(void *)f = l;
        return 1;
    case HOST_KEY_DOUBLE:
        if (host_parse_double(value, k->lo, k->hi, &d) != 0)
            return bad(ini, k, section, value);
        *(double *)(void *)f = d;
        return 1;
    case HOST_KEY_TEXT:
    case HOST_KEY_NAME:
        if (strlen(value) == 0 || strlen(value) >= k->size ||
            (k->type == HOST_KEY_NAME && !host_name_ok(value)))
            return bad(ini, k, section, value);
        memcpy(f, value, strlen(value) + 1);
        return 1;
    case HOST_KEY_YESNO:
    case HOST_KEY_WORD:
    case HOST_KEY_LOG_LEVEL: {
        const char *const *w = k->type == HOST_KEY_YESNO       ? yesno
                               : k->type == HOST_KEY_LOG_LEVEL ? log_levels
                                                               : k->words;
        int j;

        for (j = 0; w[j] != NULL; j++)
            if (strcmp(value, w[j]) == 0) {
                /* the words are syslog's levels in order, from LOG_ERR */
                *(int *)(void *)f = k->type == HOST_KEY_LOG_LEVEL ? LOG_ERR + j
                                    : k->type == HOST_KEY_YESNO   ? j & 1
                                                                  : j;
                return 1;
            }
        return bad(ini, k, section, value);
    }
    case HOST_KEY_FUNC:
        return k->func(ini, base, section, name, value) ? 1 : 0;
    }
    return -1;
}

int host_ini_unknown(struct host_ini *ini, const struct host_key *keys, size_t n,
                     const char *section, const char *name, const char *more)
{
    char list[512];
    size_t i, len = 0;

    list[0] = '\0';
    for (i = 0; i < n && len < sizeof(list); i++)
        len += (size_t)snprintf(list + len, sizeof(list) - len, "%s%s", i ? ", " : "",
                                keys[i].name);
    return host_ini_fail(ini, "[%s] unknown key \"%s\" (%s%s%s)", section, name, list,
                         more != NULL ? ", " : "", more != NULL ? more : "");
}

int host_ini_table(struct host_ini *ini, const struct host_key *keys, size_t n, void *base,
                   const char *section, const char *name, const char *value, const char *more)
{
    int rc = host_ini_key(ini, keys, n, base, section, name, value);

    return rc >= 0 ? rc : host_ini_unknown(ini, keys, n, section, name, more);
}
