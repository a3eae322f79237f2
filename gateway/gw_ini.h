/* SPDX-License-Identifier: MIT */
/* inih with line numbers: the handler of every config-like file here needs
 * the line of the key it is looking at, which inih does not pass. */
#ifndef GW_INI_H
#define GW_INI_H

#include <stddef.h>

struct gw_ini {
    const char *path;
    int line;      /* line of the key being handled */
    char *err;     /* first error, "FILE:LINE: message" */
    size_t errlen;
    int failed;
    void *user;
};

typedef int (*gw_ini_handler)(struct gw_ini *ini, const char *section, const char *name,
                              const char *value);

/* Parse path; returns 0, or -1 with ini->err filled (the first error only). */
int gw_ini_parse(const char *path, gw_ini_handler handler, void *user, char *err, size_t errlen);
/* Record an error at the current line; returns 0 (what inih handlers return on error). */
int gw_ini_fail(struct gw_ini *ini, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Strict number parsing: the whole string, in [lo, hi]. 0 on success. */
int gw_parse_long(const char *s, long lo, long hi, long *out);
int gw_parse_double(const char *s, double lo, double hi, double *out);
/* n numbers separated by blanks. */
int gw_parse_doubles(const char *s, double *out, int n);

#endif
