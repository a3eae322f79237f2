/* SPDX-License-Identifier: MIT */
/* One option table gives getopt_long's tables and the --help lines: what a
 * program accepts and what its help says come from the same entries. */
#define _POSIX_C_SOURCE 200809L
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "host_opt.h"

enum { OPT_CHECK = HOST_OPT_LONG, OPT_ROOT };

static const struct host_opt opts[] = {
    {'c', "config", "FILE", "configuration"},
    {OPT_CHECK, "check-config", NULL, "check and exit"},
    {'f', "foreground", NULL, "in the foreground\nthe only mode"},
    {OPT_ROOT, "allow-root", NULL, "as root"},
    HOST_OPT_HELP,
    HOST_OPT_END};

/* Every option of argv, as keys and their arguments in one string. */
static void parse(const struct host_opt *t, int argc, char **argv, char *out, size_t n)
{
    struct host_getopt g;
    int c;

    memset(&g, 0, sizeof(g));
    out[0] = '\0';
    optind = 0; /* glibc: a full restart, as in a fresh process */
    opterr = 0;
    while ((c = host_getopt(&g, t, argc, argv)) != -1) {
        size_t len = strlen(out);

        snprintf(out + len, n - len, "[%d%s%s]", c, optarg ? "=" : "", optarg ? optarg : "");
    }
}

static void test_short_long_and_long_only(void **state)
{
    char *argv[] = {"prog",           "-c",           "a.ini",
                    "--check-config", "--foreground", "--allow-root",
                    "--config=b.ini", "rest",         NULL};
    char got[256], want[256];

    (void)state;
    parse(opts, 8, argv, got, sizeof(got));
    snprintf(want, sizeof(want), "[%d=a.ini][%d][%d][%d][%d=b.ini]", 'c', OPT_CHECK, 'f', OPT_ROOT,
             'c');
    assert_string_equal(got, want);
    assert_int_equal(optind, 7);
    assert_string_equal(argv[optind], "rest");
}

static void test_unknown_and_missing_argument(void **state)
{
    char *unknown[] = {"prog", "-x", NULL};
    char *missing[] = {"prog", "--config", NULL};
    /* a long-only option has no letter: -R, its old letter, is unknown now */
    char *letter[] = {"prog", "-R", NULL};
    char got[64], want[64];

    (void)state;
    snprintf(want, sizeof(want), "[%d]", '?');
    parse(opts, 2, unknown, got, sizeof(got));
    assert_string_equal(got, want);
    parse(opts, 2, missing, got, sizeof(got));
    assert_string_equal(got, want);
    parse(opts, 2, letter, got, sizeof(got));
    assert_string_equal(got, want);
}

/* host_opt_help's text for t, compared with want */
static void expect_help(const struct host_opt *t, const char *want)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);

    assert_non_null(f);
    host_opt_help(f, t);
    fclose(f);
    assert_string_equal(buf, want);
    free(buf);
}

static void test_help_is_aligned(void **state)
{
    (void)state;
    /* the column is the widest left part ("      --check-config") + 2 */
    expect_help(opts, "  -c, --config FILE   configuration\n"
                      "      --check-config  check and exit\n"
                      "  -f, --foreground    in the foreground\n"
                      "                      the only mode\n"
                      "      --allow-root    as root\n"
                      "  -h, --help          this help\n");
}

static void test_a_long_left_part_does_not_push_the_column(void **state)
{
    static const struct host_opt t[] = {{'o', "output", "FILE", "out"},
                                        {'R', "temp-range-of-the-calibration", "LO,HI", "range"},
                                        {0, NULL, NULL, NULL}};

    (void)state;
    expect_help(t, "  -o, --output FILE  out\n"
                   "  -R, --temp-range-of-the-calibration LO,HI  range\n");
}

static void test_too_many_options_is_refused(void **state)
{
    static struct host_opt t[HOST_OPT_MAX + 2];
    static char names[HOST_OPT_MAX + 1][8];
    char *argv[] = {"prog", "--o0", NULL};
    char got[64], want[64];
    int i;

    (void)state;
    for (i = 0; i <= HOST_OPT_MAX; i++) {
        snprintf(names[i], sizeof(names[i]), "o%d", i);
        t[i] = (struct host_opt){HOST_OPT_LONG + i, names[i], NULL, "x"};
    }
    /* '?' once, then the end: a loop that goes on after '?' stops */
    snprintf(want, sizeof(want), "[%d]", '?');
    parse(t, 2, argv, got, sizeof(got));
    assert_string_equal(got, want);
    /* one fewer is accepted */
    t[HOST_OPT_MAX] = (struct host_opt){0, NULL, NULL, NULL};
    parse(t, 2, argv, got, sizeof(got));
    snprintf(want, sizeof(want), "[%d]", HOST_OPT_LONG);
    assert_string_equal(got, want);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_short_long_and_long_only),
        cmocka_unit_test(test_unknown_and_missing_argument),
        cmocka_unit_test(test_help_is_aligned),
        cmocka_unit_test(test_a_long_left_part_does_not_push_the_column),
        cmocka_unit_test(test_too_many_options_is_refused),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
