/* SPDX-License-Identifier: MIT */
/*
 * The centre's journal (centre/ct_journal.c) on a real file: what is
 * appended (and synced) is read back byte for byte after the file is closed
 * and opened again; a record a crash cut in the middle (never acknowledged)
 * is cut off at the next start and the records before it stay; a corrupt
 * record among synced ones is an error, not a silent stop; a journal
 * started again is empty, in the next generation, and a file that is not a
 * journal is refused.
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
#include <unistd.h>

#include <cmocka.h>

#include "ct_journal.h"

#define N 200

struct seen {
    int n;
    uint64_t end[N + 1];
    int bad;
};

static void payload_of(int i, char *buf, size_t n, size_t *len)
{
    /* sizes from 0 to a few kB, bytes of every value (a payload is not text) */
    size_t k, l = (size_t)(i * 37) % 3000;

    for (k = 0; k < l && k < n; k++)
        buf[k] = (char)((i + k * 7) & 0xFF);
    *len = l;
}

static int check(void *ctx, const struct ct_journal_rec *r)
{
    struct seen *s = ctx;
    char topic[64], want[4096];
    size_t len;

    snprintf(topic, sizeof(topic), "smamid/v1/site/unit%d/tilt", s->n);
    payload_of(s->n, want, sizeof(want), &len);
    if (strcmp(r->topic, topic) != 0 || r->payload_len != len ||
        memcmp(r->payload, want, len) != 0 || r->arrival_ms != 1700000000000 + s->n)
        s->bad++;
    s->end[++s->n] = r->end;
    return 0;
}

static char dir[64], path[128];

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof(dir), "/tmp/test_ct_journal.XXXXXX");
    if (mkdtemp(dir) == NULL)
        return -1;
    snprintf(path, sizeof(path), "%s/journal", dir);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    unlink(path);
    rmdir(dir);
    return 0;
}

static void fill(struct ct_journal *j, uint64_t *ends)
{
    char err[256], buf[4096], topic[64];
    int i;

    for (i = 0; i < N; i++) {
        size_t len;

        snprintf(topic, sizeof(topic), "smamid/v1/site/unit%d/tilt", i);
        payload_of(i, buf, sizeof(buf), &len);
        assert_int_equal(ct_journal_append(j, 1700000000000 + i, topic, buf, len, &ends[i], err,
                                           sizeof(err)),
                         0);
    }
}

static void round_trip(void **state)
{
    struct ct_journal j;
    struct seen s = {0};
    uint64_t ends[N];
    char err[256];
    int i;

    (void)state;
    unlink(path);
    assert_int_equal(ct_journal_open(&j, path, 7, err, sizeof(err)), 0);
    assert_int_equal((int)j.gen, 7);
    assert_int_equal((int)j.end, CT_JOURNAL_HEADER);
    fill(&j, ends);
    ct_journal_close(&j);

    /* opened again with another first generation: the file's stands */
    assert_int_equal(ct_journal_open(&j, path, 99, err, sizeof(err)), 0);
    assert_int_equal((int)j.gen, 7);
    assert_int_equal(ct_journal_read(&j, CT_JOURNAL_HEADER, UINT64_MAX, 1, check, &s, err,
                                     sizeof(err)),
                     0);
    assert_int_equal(s.n, N);
    assert_int_equal(s.bad, 0);
    for (i = 0; i < N; i++)
        assert_true(s.end[i + 1] == ends[i]);
    assert_true(j.end == ends[N - 1]);

    /* from a record's end, up to another's: exactly those between */
    memset(&s, 0, sizeof(s));
    s.n = 50;
    assert_int_equal(ct_journal_read(&j, ends[49], ends[99], 0, check, &s, err, sizeof(err)), 0);
    assert_int_equal(s.n, 100);
    assert_int_equal(s.bad, 0);

    /* started again: empty, the next generation, and appends go on */
    assert_int_equal(ct_journal_restart(&j, err, sizeof(err)), 0);
    assert_int_equal((int)j.gen, 8);
    assert_int_equal((int)j.end, CT_JOURNAL_HEADER);
    ct_journal_close(&j);
    assert_int_equal(ct_journal_open(&j, path, 1, err, sizeof(err)), 0);
    assert_int_equal((int)j.gen, 8);
    memset(&s, 0, sizeof(s));
    assert_int_equal(ct_journal_read(&j, CT_JOURNAL_HEADER, UINT64_MAX, 1, check, &s, err,
                                     sizeof(err)),
                     0);
    assert_int_equal(s.n, 0);
    ct_journal_close(&j);
}

/* A crash in the middle of an append: the last record half written */
static void torn_tail(void **state)
{
    struct ct_journal j;
    struct seen s = {0};
    uint64_t ends[N];
    char err[256];
    struct stat st;
    int cut;

    (void)state;
    unlink(path);
    assert_int_equal(ct_journal_open(&j, path, 1, err, sizeof(err)), 0);
    fill(&j, ends);
    ct_journal_close(&j);
    for (cut = 1; cut <= 2; cut++) {
        /* 1: the file ends inside the last record; 2: its bytes are wrong */
        if (cut == 1) {
            assert_int_equal(truncate(path, (off_t)(ends[N - 1] - 5)), 0);
        } else {
            FILE *f = fopen(path, "r+b");

            assert_non_null(f);
            assert_int_equal(fseek(f, (long)ends[N - 3] - 3, SEEK_SET), 0);
            fputc(0x55, f);
            fclose(f);
        }
        assert_int_equal(ct_journal_open(&j, path, 1, err, sizeof(err)), 0);
        memset(&s, 0, sizeof(s));
        assert_int_equal(ct_journal_read(&j, CT_JOURNAL_HEADER, UINT64_MAX, 1, check, &s, err,
                                         sizeof(err)),
                         1);
        assert_non_null(strstr(err, "cut back"));
        assert_int_equal(s.n, cut == 1 ? N - 1 : N - 3);
        assert_int_equal(s.bad, 0);
        assert_true(j.end == ends[s.n - 1]);
        assert_int_equal(stat(path, &st), 0);
        assert_true((uint64_t)st.st_size == ends[s.n - 1]);
        ct_journal_close(&j);
    }
    /* a corrupt record among synced ones, read while running: an error */
    {
        FILE *f = fopen(path, "r+b");

        assert_non_null(f);
        assert_int_equal(fseek(f, (long)ends[10] + 20, SEEK_SET), 0);
        fputc(0xAA, f);
        fclose(f);
    }
    assert_int_equal(ct_journal_open(&j, path, 1, err, sizeof(err)), 0);
    memset(&s, 0, sizeof(s));
    assert_int_equal(ct_journal_read(&j, CT_JOURNAL_HEADER, ends[50], 0, check, &s, err,
                                     sizeof(err)),
                     -1);
    assert_non_null(strstr(err, "corrupt"));
    assert_int_equal(s.n, 11);
    ct_journal_close(&j);
}

static void not_a_journal(void **state)
{
    struct ct_journal j;
    char err[256];
    FILE *f;

    (void)state;
    f = fopen(path, "wb");
    assert_non_null(f);
    fputs("this is somebody's file, not a journal\n", f);
    fclose(f);
    assert_int_equal(ct_journal_open(&j, path, 1, err, sizeof(err)), -1);
    assert_non_null(strstr(err, "not a smamid-centre journal"));
    /* a file cut inside its header (a crash as it was made): a new one */
    assert_int_equal(truncate(path, 5), 0);
    assert_int_equal(ct_journal_open(&j, path, 3, err, sizeof(err)), 0);
    assert_int_equal((int)j.gen, 3);
    ct_journal_close(&j);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(round_trip),
        cmocka_unit_test(torn_tail),
        cmocka_unit_test(not_a_journal),
    };

    return cmocka_run_group_tests(tests, setup, teardown);
}
