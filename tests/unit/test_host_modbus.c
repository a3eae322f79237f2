/* SPDX-License-Identifier: MIT */
/* The port's reading of replies on a real pseudo-terminal, with a unit
 * played by a thread on the other side: a reply read whole in one read()
 * (issue 14) must still account for every byte of the line: what comes
 * after a shorter frame than asked for (an exception) trails that reply, and
 * the next request counts it as stray bytes after that unit, as it did when
 * the port read a frame's header first. */
#define _XOPEN_SOURCE 700
#include <fcntl.h>
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include <cmocka.h>

#include "host_modbus.h"
#include "smamid/crc.h"

#define NREGS 4

/* What the unit sends for one request: up to two writes, a pause between. */
struct step {
    uint8_t a[64], b[64];
    size_t na, nb;
    long pause_us;
};

struct unit {
    int fd;
    const struct step *steps;
    int nsteps;
};

static size_t frame(uint8_t *f, const uint8_t *body, size_t n)
{
    uint16_t crc = smamid_crc16_modbus(body, n);

    memcpy(f, body, n);
    f[n] = (uint8_t)crc;
    f[n + 1] = (uint8_t)(crc >> 8);
    return n + 2;
}

/* A read reply of NREGS registers 0x0101, 0x0202, ... from addr. */
static size_t read_reply(uint8_t *f, int addr)
{
    uint8_t body[3 + 2 * NREGS] = {(uint8_t)addr, 4, 2 * NREGS};
    int i;

    for (i = 0; i < NREGS; i++)
        body[3 + 2 * i] = body[4 + 2 * i] = (uint8_t)(i + 1);
    return frame(f, body, sizeof(body));
}

static void *play(void *arg)
{
    const struct unit *u = arg;
    int s;

    for (s = 0; s < u->nsteps; s++) {
        const struct step *st = &u->steps[s];
        uint8_t req[8];
        size_t got = 0;

        while (got < sizeof(req)) { /* a read-input request is 8 bytes */
            ssize_t r = read(u->fd, req + got, sizeof(req) - got);

            if (r <= 0)
                return NULL;
            got += (size_t)r;
        }
        if (write(u->fd, st->a, st->na) != (ssize_t)st->na)
            return NULL;
        if (st->nb) {
            struct timespec ts = {0, st->pause_us * 1000};

            nanosleep(&ts, NULL);
            if (write(u->fd, st->b, st->nb) != (ssize_t)st->nb)
                return NULL;
        }
    }
    return NULL;
}

static struct host_port *open_pair(int *master)
{
    struct host_bus_cfg b;
    struct host_port *p;
    char err[256];

    *master = posix_openpt(O_RDWR | O_NOCTTY);
    assert_true(*master >= 0);
    assert_int_equal(grantpt(*master), 0);
    assert_int_equal(unlockpt(*master), 0);
    host_bus_defaults(&b, "test");
    snprintf(b.device, sizeof(b.device), "%s", ptsname(*master));
    b.baud = 115200;
    b.parity = 'N';
    b.response_timeout_ms = 200;
    p = host_port_open(&b, err, sizeof(err));
    if (p == NULL)
        fail_msg("%s", err);
    return p;
}

static void run(const struct step *steps, int n, void (*check)(struct host_port *))
{
    struct unit u;
    pthread_t t;
    struct host_port *p = open_pair(&u.fd);

    u.steps = steps;
    u.nsteps = n;
    assert_int_equal(pthread_create(&t, NULL, play, &u), 0);
    check(p);
    pthread_join(t, NULL);
    host_port_close(p);
    close(u.fd);
}

static void expect_ok(struct host_port *p, int addr)
{
    uint16_t regs[NREGS] = {0};
    int detail = -1, i;

    assert_int_equal(host_port_read_input(p, addr, 0, NREGS, regs, &detail), HOST_IO_OK);
    for (i = 0; i < NREGS; i++)
        assert_int_equal(regs[i], (i + 1) * 0x0101);
    assert_int_equal(host_port_info(p)->got, 5 + 2 * NREGS);
}

static void check_whole(struct host_port *p)
{
    expect_ok(p, 7);
    assert_int_equal(host_port_info(p)->stray, 0);
}

/* the reply in one piece, and in two with a pause after the header */
static void test_whole_and_split_replies(void **state)
{
    struct step st[2];
    uint8_t whole[64];
    size_t n = read_reply(whole, 7);

    (void)state;
    memset(st, 0, sizeof(st));
    memcpy(st[0].a, whole, n);
    st[0].na = n;
    memcpy(st[1].a, whole, 3);
    st[1].na = 3;
    memcpy(st[1].b, whole + 3, n - 3);
    st[1].nb = n - 3;
    st[1].pause_us = 3000;
    run(st, 1, check_whole);
    run(st + 1, 1, check_whole);
}

static void check_exception_then_ok(struct host_port *p)
{
    uint16_t regs[NREGS];
    int detail = 0;

    assert_int_equal(host_port_read_input(p, 7, 0, NREGS, regs, &detail), HOST_IO_EXCEPTION);
    assert_int_equal(detail, 2);
    assert_int_equal(host_port_info(p)->got, 5); /* the frame, not what followed it */
    expect_ok(p, 9);
    /* the 3 bytes after unit 7's exception: stray, after unit 7 */
    assert_int_equal(host_port_info(p)->stray, 3);
    assert_int_equal(host_port_info(p)->stray_after, 7);
}

/* an exception (5 bytes, where 13 were asked for) with 3 bytes behind it in
 * the same write: one read() takes all 8 */
static void test_bytes_after_a_short_frame_are_stray(void **state)
{
    static const uint8_t exc[3] = {7, 0x84, 2};
    struct step st[2];

    (void)state;
    memset(st, 0, sizeof(st));
    st[0].na = frame(st[0].a, exc, sizeof(exc));
    memcpy(st[0].a + st[0].na, "\x11\x22\x33", 3);
    st[0].na += 3;
    st[1].na = read_reply(st[1].a, 9);
    run(st, 2, check_exception_then_ok);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_whole_and_split_replies),
        cmocka_unit_test(test_bytes_after_a_short_frame_are_stray),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
