/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "host_opt.h"

#include <string.h>

/* The help column: wider left parts push their help two spaces after them. */
#define HELP_COL_MAX 28

static int build(struct host_getopt *g, const struct host_opt *opts)
{
    size_t n, len = 0;

    memset(g, 0, sizeof(*g));
    for (n = 0; opts[n].name != NULL; n++) {
        if (n == HOST_OPT_MAX) {
            fprintf(stderr, "--%s: over HOST_OPT_MAX (%d) options\n", opts[n].name, HOST_OPT_MAX);
            return -1;
        }
        g->lo[n].name = opts[n].name;
        g->lo[n].has_arg = opts[n].arg != NULL ? required_argument : no_argument;
        g->lo[n].val = opts[n].key;
        if (opts[n].key < HOST_OPT_LONG) {
            g->so[len++] = (char)opts[n].key;
            if (opts[n].arg != NULL)
                g->so[len++] = ':';
        }
    }
    g->opts = opts;
    return 0;
}

int host_getopt(struct host_getopt *g, const struct host_opt *opts, int argc, char **argv)
{
    if (g->opts != opts && build(g, opts) != 0) {
        /* once: a loop that goes on after '?' then ends */
        g->opts = opts;
        g->bad = 1;
        return '?';
    }
    if (g->bad)
        return -1;
    return getopt_long(argc, argv, g->so, g->lo, NULL);
}

/* "  -p, --port DEV" or "      --first N": its length, written to buf */
static int left_part(const struct host_opt *o, char *buf, size_t n)
{
    char shrt[8] = "    ";

    if (o->key < HOST_OPT_LONG)
        snprintf(shrt, sizeof(shrt), "-%c, ", o->key);
    return snprintf(buf, n, "  %s--%s%s%s", shrt, o->name, o->arg ? " " : "", o->arg ? o->arg : "");
}

void host_opt_help(FILE *f, const struct host_opt *opts)
{
    char left[96];
    int col = 0, len;
    size_t i;

    for (i = 0; opts[i].name != NULL; i++) {
        len = left_part(&opts[i], left, sizeof(left)) + 2;
        if (len > col && len <= HELP_COL_MAX)
            col = len;
    }
    for (i = 0; opts[i].name != NULL; i++) {
        const char *h = opts[i].help, *nl;

        len = left_part(&opts[i], left, sizeof(left));
        fprintf(f, "%s%*s", left, len + 2 > col ? 2 : col - len, "");
        while ((nl = strchr(h, '\n')) != NULL) {
            fprintf(f, "%.*s\n%*s", (int)(nl - h), h, col, "");
            h = nl + 1;
        }
        fprintf(f, "%s\n", h);
    }
}

void host_usage(FILE *f, const char *head, const struct host_opt *opts, const char *tail)
{
    fputs(head, f);
    host_opt_help(f, opts);
    if (tail != NULL)
        fprintf(f, "\n%s", tail);
}
