/* SPDX-License-Identifier: MIT */
/* inih with line numbers: the handler of every config-like file here needs
 * the line of the key it is looking at, which inih does not pass. */
#ifndef HOST_INI_H
#define HOST_INI_H

#include <stddef.h>

struct host_ini_seen;

struct host_ini {
    const char *path;
    int line;  /* line of the key being handled */
    char *err; /* first error, "FILE:LINE: message" */
    size_t errlen;
    int failed;
    void *user;
    /* the sections and keys met so far (host_ini_parse): a key given twice
     * in a section, or a section given twice, is an error, not "the last
     * wins" or two sections merged */
    struct host_ini_seen *seen;
    size_t nseen, seen_cap;
    const char *const *repeatable; /* keys that may be given again (NULL-ended) */
};

/* The largest file taken as a configuration, a scenario or a calibration */
#define HOST_INI_MAX_BYTES (1L << 20)

typedef int (*host_ini_handler)(struct host_ini *ini, const char *section, const char *name,
                                const char *value);

/* Parse path, a regular file of at most HOST_INI_MAX_BYTES (a device, a
 * FIFO or /dev/zero is refused, not read for ever); returns 0, or -1 with
 * err filled (the first error only). A key given twice in a section and a
 * section given twice are errors ("FILE:LINE: ... (first on line N)"). */
int host_ini_parse(const char *path, host_ini_handler handler, void *user, char *err,
                   size_t errlen);
/* The same, where the keys of repeatable (NULL-ended) may come again: lines
 * that add to a list (a schedule's steps). */
int host_ini_parse_list(const char *path, host_ini_handler handler, void *user,
                        const char *const *repeatable, char *err, size_t errlen);
/* Record an error at the current line; returns 0 (what inih handlers return on error). */
int host_ini_fail(struct host_ini *ini, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* A section's keys as a table, one line per key: what the key is called,
 * what it holds, where in the struct it goes and what is allowed. */
enum host_key_type {
    HOST_KEY_INT,       /* int: an integer in [lo, hi] */
    HOST_KEY_LONG,      /* long: an integer in [lo, hi] */
    HOST_KEY_DOUBLE,    /* double in [lo, hi] */
    HOST_KEY_TEXT,      /* char[size]: 1..size-1 characters */
    HOST_KEY_NAME,      /* char[size]: the same, of host_name_ok()'s characters only */
    HOST_KEY_YESNO,     /* int: yes (or true) 1, no (or false) 0: every boolean key */
    HOST_KEY_WORD,      /* int: the index of the value in words (NULL-terminated) */
    HOST_KEY_LOG_LEVEL, /* int: error, warning, notice, info, debug as syslog's LOG_ERR.. */
    HOST_KEY_FUNC       /* func handles it (a key that is more than a value) */
};

struct host_key {
    const char *name;
    enum host_key_type type;
    size_t off, size; /* the field within the struct given to host_ini_key */
    double lo, hi;
    const char *const *words;
    /* HOST_KEY_FUNC: 1 taken, 0 a bad value (reported with host_ini_fail) */
    int (*func)(struct host_ini *ini, void *base, const char *section, const char *name,
                const char *value);
    const char *allowed; /* what the error says is allowed; NULL: from lo, hi or words */
};

#define HOST_KEY_AT(type, field) offsetof(type, field), sizeof(((type *)0)->field)

/* The key name of section into base by the table: 1 taken, 0 a bad value
 * ("FILE:LINE: [section] key = value: what is allowed"), -1 not in it. */
int host_ini_key(struct host_ini *ini, const struct host_key *keys, size_t n, void *base,
                 const char *section, const char *name, const char *value);
/* "[section] unknown key "name" (every key of the table, then more)"; 0. */
int host_ini_unknown(struct host_ini *ini, const struct host_key *keys, size_t n,
                     const char *section, const char *name, const char *more);
/* A section that is one table: host_ini_key, and host_ini_unknown for a key
 * not in it. 1 taken, 0 an error. */
int host_ini_table(struct host_ini *ini, const struct host_key *keys, size_t n, void *base,
                   const char *section, const char *name, const char *value, const char *more);
#define HOST_INI_TABLE(ini, keys, base, section, name, value)                                      \
    host_ini_table(ini, keys, sizeof(keys) / sizeof(keys[0]), base, section, name, value, NULL)

/* 1 if s is letters, digits, '-', '_' and '.' only: a name that goes into
 * MQTT topics and file names (no wildcards, separators or spaces). */
int host_name_ok(const char *s);

/* Strict number parsing: the whole string, in [lo, hi]. 0 on success. */
int host_parse_long(const char *s, long lo, long hi, long *out);
int host_parse_double(const char *s, double lo, double hi, double *out);
/* n numbers separated by blanks. */
int host_parse_doubles(const char *s, double *out, int n);
/* n numbers and up to n_opt more, separated by blanks; a lone "-" stands for
 * *dash where dash is not NULL. Returns how many were read, or -1. */
int host_parse_numbers(const char *s, double *out, int n, int n_opt, const double *dash);

#endif
