/* SPDX-License-Identifier: MIT */
/*
 * A real RS485 line for tests: a socat pseudo-terminal pair, the simulated
 * unit on one end, a libmodbus master on the other. Each test program starts
 * and stops its own processes in a temporary directory. Test code only.
 */
#ifndef SMAMID_TEST_BUS_HARNESS_H
#define SMAMID_TEST_BUS_HARNESS_H

#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <modbus.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

extern char **environ;

struct bus_harness {
    char dir[64];
    char sim_dev[96], master_dev[96], scenario[96], log[96];
    pid_t socat, sim;
    double started; /* when the simulator was started (harness_now()) */
};

static double harness_now(void)
{
    struct timespec ts;

    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec / 1e9;
}

static void harness_sleep(double s)
{
    struct timespec ts;

    ts.tv_sec = (time_t)s;
    ts.tv_nsec = (long)((s - (double)ts.tv_sec) * 1e9);
    nanosleep(&ts, NULL);
}

static void harness_stop(struct bus_harness *h)
{
    pid_t *p[2] = {&h->sim, &h->socat};
    int i;

    for (i = 0; i < 2; i++) {
        if (*p[i] > 0) {
            kill(*p[i], SIGTERM);
            waitpid(*p[i], NULL, 0);
            *p[i] = 0;
        }
    }
    if (h->dir[0] != '\0') {
        unlink(h->scenario);
        unlink(h->log);
        rmdir(h->dir);
        h->dir[0] = '\0';
    }
}

static int harness_spawn(pid_t *pid, char *const argv[], const char *log)
{
    posix_spawn_file_actions_t fa;
    int rc;

    posix_spawn_file_actions_init(&fa);
    if (log != NULL) {
        posix_spawn_file_actions_addopen(&fa, 2, log, O_WRONLY | O_CREAT | O_APPEND, 0644);
        posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    }
    rc = posix_spawnp(pid, argv[0], &fa, NULL, argv, environ);
    posix_spawn_file_actions_destroy(&fa);
    return rc;
}

/* Start socat and the simulated unit with this scenario; wait until unit
 * `probe_address` answers. Returns 0 or -1 (with a message on stderr). */
static int harness_start(struct bus_harness *h, const char *sim_path, const char *scenario_text,
                         const char *time_factor, int probe_address)
{
    char link_a[128], link_b[128];
    FILE *f;
    double t0;

    memset(h, 0, sizeof(*h));
    snprintf(h->dir, sizeof(h->dir), "/tmp/smamid-bus.XXXXXX");
    if (mkdtemp(h->dir) == NULL)
        return -1;
    snprintf(h->sim_dev, sizeof(h->sim_dev), "%s/unit", h->dir);
    snprintf(h->master_dev, sizeof(h->master_dev), "%s/master", h->dir);
    snprintf(h->scenario, sizeof(h->scenario), "%s/scenario.scn", h->dir);
    snprintf(h->log, sizeof(h->log), "%s/sim.log", h->dir);
    f = fopen(h->scenario, "w");
    if (f == NULL)
        return -1;
    fputs(scenario_text, f);
    fclose(f);

    snprintf(link_a, sizeof(link_a), "pty,raw,echo=0,link=%s", h->sim_dev);
    snprintf(link_b, sizeof(link_b), "pty,raw,echo=0,link=%s", h->master_dev);
    {
        char *argv[] = {"socat", link_a, link_b, NULL};

        if (harness_spawn(&h->socat, argv, "/dev/null") != 0) {
            fprintf(stderr, "harness: cannot run socat\n");
            return -1;
        }
    }
    for (t0 = harness_now(); access(h->sim_dev, F_OK) != 0 || access(h->master_dev, F_OK) != 0;) {
        if (harness_now() - t0 > 5) {
            fprintf(stderr, "harness: socat made no pseudo-terminals\n");
            return -1;
        }
        harness_sleep(0.02);
    }
    {
        char *argv[] = {(char *)sim_path, "-d", h->sim_dev, "-t", (char *)time_factor, "-v",
                        h->scenario, NULL};

        h->started = harness_now();
        if (harness_spawn(&h->sim, argv, h->log) != 0) {
            fprintf(stderr, "harness: cannot run %s\n", sim_path);
            return -1;
        }
    }
    /* the unit is up when it answers */
    for (t0 = harness_now(); harness_now() - t0 < 10;) {
        modbus_t *ctx = modbus_new_rtu(h->master_dev, 19200, 'E', 8, 1);
        uint16_t r[1];
        int ok = 0;

        if (ctx != NULL && modbus_connect(ctx) == 0) {
            modbus_set_slave(ctx, probe_address);
            modbus_set_response_timeout(ctx, 0, 200000);
            ok = modbus_read_input_registers(ctx, 0, 1, r) == 1;
            modbus_close(ctx);
        }
        modbus_free(ctx);
        if (ok)
            return 0;
        harness_sleep(0.1);
    }
    fprintf(stderr, "harness: the simulated unit never answered (log %s)\n", h->log);
    return -1;
}

/* A master on the line, for one unit. */
static modbus_t *harness_master(const struct bus_harness *h, int address, double timeout_s)
{
    modbus_t *ctx = modbus_new_rtu(h->master_dev, 19200, 'E', 8, 1);

    if (ctx == NULL)
        return NULL;
    if (modbus_connect(ctx) != 0) {
        modbus_free(ctx);
        return NULL;
    }
    modbus_set_slave(ctx, address);
    modbus_set_response_timeout(ctx, (uint32_t)timeout_s,
                                (uint32_t)((timeout_s - (uint32_t)timeout_s) * 1e6));
    return ctx;
}

static void harness_master_free(modbus_t *ctx)
{
    if (ctx != NULL) {
        modbus_close(ctx);
        modbus_free(ctx);
    }
}

#endif
