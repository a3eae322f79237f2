/* SPDX-License-Identifier: MIT */
/* Command-line options as one table: getopt_long's long options, its short
 * option string and the --help lines all come from it, so an option and its
 * help cannot disagree and a new option is one line. */
#ifndef HOST_OPT_H
#define HOST_OPT_H

#include <getopt.h>
#include <stdio.h>

/* Options of one command, at the most (the calibration has 16). */
#ifndef HOST_OPT_MAX
#define HOST_OPT_MAX 32
#endif

/* A key above every character: an option with only a long name. */
#define HOST_OPT_LONG 256

struct host_opt {
    int key;          /* what host_getopt returns: 'x' for -x, or HOST_OPT_LONG + n */
    const char *name; /* the long name, without "--" */
    const char *arg;  /* the argument as the help names it; NULL: a flag */
    const char *help; /* one line; '\n' starts an indented continuation */
};

struct host_getopt {
    const struct host_opt *opts;
    struct option lo[HOST_OPT_MAX + 1];
    char so[2 * HOST_OPT_MAX + 1];
    int bad; /* the table has too many entries */
};

/* The next option's key, as getopt_long returns it: '?' for an unknown one
 * or a missing argument (getopt_long has named it on stderr), -1 at the end;
 * optarg and optind as it leaves them. The first call builds getopt_long's
 * tables from opts (ended by an entry with name NULL) into g; a table of
 * over HOST_OPT_MAX entries, a programming error, is said on stderr and
 * gives '?', then -1. */
int host_getopt(struct host_getopt *g, const struct host_opt *opts, int argc, char **argv);

/* The table's last entry, and the one every program has. */
/* clang-format off */
#define HOST_OPT_END  {0, NULL, NULL, NULL}
#define HOST_OPT_HELP {'h', "help", NULL, "this help"}
/* clang-format on */

/* A program's --help: head (its usage line and what it does), the options,
 * then tail (NULL: none) after an empty line. */
void host_usage(FILE *f, const char *head, const struct host_opt *opts, const char *tail);

/* The options' help, one per line, aligned:
 *   "  -p, --port DEV       the serial port ..." */
void host_opt_help(FILE *f, const struct host_opt *opts);

#endif
