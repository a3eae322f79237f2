/* SPDX-License-Identifier: MIT */
/*
 * The configuration reader every program shares (host/host_ini.c): a table
 * of keys filled from a file, each type's values and limits, and each
 * error with the file, the line and what is allowed; a key or a section
 * given twice; a file that is not a regular one, or too big to be a
 * configuration; the strict number parsers.
 */
#define _POSIX_C_SOURCE 200809L
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <syslog.h>
#include <unistd.h>
#include <cmocka.h>

#include "textfile.h"

#include "host_ini.h"

struct conf {
    int count, on, mode, level;
    double ratio;
    char name[16], text[32];
    int steps;
};

static const char *const modes[] = {"slow", "fast", NULL};

static int step(struct host_ini *ini, void *base, const char *section, const char *name,
                const char *value)
{
    (void)ini;
    (void)section;
    (void)name;
    (void)value;
    ((struct conf *)base)->steps++;
    return 1;
}

static const struct host_key keys[] = {
    {"count", HOST_KEY_INT, HOST_KEY_AT(struct conf, count), 0, 10, NULL, NULL, NULL},
    {"ratio", HOST_KEY_DOUBLE, HOST_KEY_AT(struct conf, ratio), 0, 1, NULL, NULL, NULL},
    {"name", HOST_KEY_NAME, HOST_KEY_AT(struct conf, name), 0, 0, NULL, NULL, NULL},
    {"on", HOST_KEY_YESNO, HOST_KEY_AT(struct conf, on), 0, 0, NULL, NULL, NULL},
    {"mode", HOST_KEY_WORD, HOST_KEY_AT(struct conf, mode), 0, 0, modes, NULL, NULL},
    {"level", HOST_KEY_LOG_LEVEL, HOST_KEY_AT(struct conf, level), 0, 0, NULL, NULL, NULL},
    {"text", HOST_KEY_TEXT, HOST_KEY_AT(struct conf, text), 0, 0, NULL, NULL, NULL},
    {"step", HOST_KEY_FUNC, 0, 0, 0, 0, NULL, step, "anything"},
};

static int handler(struct host_ini *ini, const char *section, const char *name, const char *value)
{
    return HOST_INI_TABLE(ini, keys, ini->user, section, name, value);
}

static char path[TEXTFILE_PATH_MAX];

static const char *write_file(const char *text)
{
    return textfile_write(path, "/tmp/smamid-ini", text);
}

static int parse(const char *text, struct conf *c, char *err, size_t n)
{
    static const char *const repeatable[] = {"step", NULL};
    int rc;

    memset(c, 0, sizeof(*c));
    rc = host_ini_parse_list(write_file(text), handler, c, repeatable, err, n);
    unlink(path);
    return rc;
}

static void test_every_type(void **state)
{
    struct conf c;
    char err[512] = "";

    (void)state;
    assert_int_equal(parse("; a comment\n[s]\ncount = 7\nratio = 0.25\nname = fu-28.a\n"
                           "on = yes\nmode = fast\nlevel = notice\ntext = hello world\n"
                           "step = 1\nstep = 2\nstep = 3\n",
                           &c, err, sizeof(err)),
                     0);
    assert_int_equal(c.count, 7);
    assert_true(c.ratio == 0.25);
    assert_string_equal(c.name, "fu-28.a");
    assert_int_equal(c.on, 1);
    assert_int_equal(c.mode, 1);
    assert_int_equal(c.level, LOG_NOTICE);
    assert_string_equal(c.text, "hello world");
    assert_int_equal(c.steps, 3); /* a repeatable key, given three times */
}

/* One rule for every boolean key: yes/no, and true/false as written in the field. */
static void test_booleans_one_rule(void **state)
{
    static const struct {
        const char *value;
        int want;
    } words[] = {{"yes", 1}, {"no", 0}, {"true", 1}, {"false", 0}};
    size_t k;

    (void)state;
    for (k = 0; k < sizeof(words) / sizeof(words[0]); k++) {
        struct conf c;
        char text[64], err[512] = "";

        snprintf(text, sizeof(text), "[s]\non = %s\n", words[k].value);
        assert_int_equal(parse(text, &c, err, sizeof(err)), 0);
        assert_int_equal(c.on, words[k].want);
    }
}

static void test_errors_say_where_and_what(void **state)
{
    static const struct {
        const char *text, *want;
    } bad[] = {
        {"[s]\ncount = 11\n", ":2: [s] count = 11: an integer 0..10"},
        {"[s]\ncount = 7.5\n", ":2: [s] count = 7.5: an integer 0..10"},
        {"[s]\nratio = 2\n", ":2: [s] ratio = 2: 0..1"},
        {"[s]\nname = a/b\n", ":2: [s] name = a/b: 1..15 letters, digits, '-', '_' and '.' only"},
        {"[s]\non = maybe\n", ":2: [s] on = maybe: yes or no (or true, false)"},
        {"[s]\nmode = medium\n", ":2: [s] mode = medium: slow or fast"},
        {"[s]\nlevel = loud\n", ":2: [s] level = loud: error, warning, notice, info or debug"},
        {"[s]\ntext = 0123456789012345678901234567890123\n", ":2: [s] text = "},
        {"[s]\ncount = 1\nratio = 0.5\ncount = 2\n",
         ":4: [s] count given a second time (first on line 2)"},
        /* (the first is said by its first key's line: inih passes no line for
         * a section's own) */
        {"[s]\ncount = 1\n[t]\nratio = 0.5\n[s]\non = no\n",
         ":6: [s] given a second time (first on line 2)"},
        {"[s]\ncolour = red\n",
         ":2: [s] unknown key \"colour\" (count, ratio, name, on, mode, level, text, step)"},
        {"[s]\nthis line has no equals sign\n", ":2: not a \"key = value\" line or a [section]"},
    };
    size_t k;

    (void)state;
    for (k = 0; k < sizeof(bad) / sizeof(bad[0]); k++) {
        struct conf c;
        char err[512] = "";

        assert_int_equal(parse(bad[k].text, &c, err, sizeof(err)), -1);
        if (strncmp(err, "/tmp/smamid-ini.", 16) != 0 || strstr(err, bad[k].want) == NULL)
            fail_msg("case %zu: \"%s\", want \"%s\"", k, err, bad[k].want);
    }
}

/* a FIFO would be read for ever, and a huge file is no configuration */
static void test_only_regular_small_files(void **state)
{
    char err[512] = "", fifo[64];
    struct conf c;
    FILE *f;
    long i;

    (void)state;
    snprintf(fifo, sizeof(fifo), "/tmp/smamid-ini-fifo.%ld", (long)getpid());
    assert_int_equal(mkfifo(fifo, 0600), 0);
    assert_int_equal(host_ini_parse(fifo, handler, &c, err, sizeof(err)), -1);
    unlink(fifo);
    assert_non_null(strstr(err, "not a regular file"));
    f = fopen(write_file(""), "w");
    assert_non_null(f);
    fputs("[s]\n", f);
    for (i = 0; i < HOST_INI_MAX_BYTES / 10 + 1; i++)
        fputs("; fillers\n", f); /* 10 bytes a line */
    assert_int_equal(fclose(f), 0);
    assert_int_equal(host_ini_parse(path, handler, &c, err, sizeof(err)), -1);
    unlink(path);
    assert_non_null(strstr(err, "more than a file of this kind"));
}

static void test_numbers(void **state)
{
    double v[4], dash = 9;
    long l;

    (void)state;
    assert_int_equal(host_parse_numbers("1 - 3", v, 3, 0, &dash), 3);
    assert_true(v[0] == 1 && v[1] == 9 && v[2] == 3);
    assert_int_equal(host_parse_numbers("1 2", v, 2, 2, NULL), 2);
    assert_int_equal(host_parse_numbers("1 2 3 4 5", v, 2, 2, NULL), -1); /* too many */
    assert_int_equal(host_parse_numbers("1,2", v, 2, 0, NULL), -1);
    assert_int_equal(host_parse_numbers("3x", v, 1, 0, NULL), -1);
    assert_int_equal(host_parse_numbers("nan", v, 1, 0, NULL), -1);
    assert_int_equal(host_parse_long("42", 0, 100, &l), 0);
    assert_int_equal(l, 42);
    assert_int_not_equal(host_parse_long("101", 0, 100, &l), 0);
    assert_int_not_equal(host_parse_long("4 2", 0, 100, &l), 0);
    assert_int_not_equal(host_parse_long("", 0, 100, &l), 0);
    assert_int_not_equal(host_parse_double("1e400", -1e300, 1e300, &v[0]), 0);
    assert_int_equal(host_name_ok("FU28_a-1.b"), 1);
    assert_int_equal(host_name_ok("site/1"), 0);
    assert_int_equal(host_name_ok("a+b"), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_type),
        cmocka_unit_test(test_booleans_one_rule),
        cmocka_unit_test(test_errors_say_where_and_what),
        cmocka_unit_test(test_only_regular_small_files),
        cmocka_unit_test(test_numbers),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
