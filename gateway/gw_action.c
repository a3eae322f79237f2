/* SPDX-License-Identifier: MIT */
/*
 * Alarm actions: a siren relay, an SMS modem script. Each event is run as
 * `program args...` (split on blanks when the config was read; no shell, so
 * nothing in an event can become a command) with the event's JSON on its
 * standard input. One thread owns every child: the poll threads only queue,
 * so a program that hangs never holds up polling; it is killed, with its
 * process group, after the timeout.
 */
#define _GNU_SOURCE /* posix_spawn_file_actions_addclosefrom_np */
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "gw_action.h"
#include "host_clock.h"
#include "host_log.h"

extern char **environ;

#define QUEUE_MAX 64
#define RUNNING_MAX 4

struct job {
    char action[GW_ACTION_MAX_LEN];
    char unit[GW_ACTION_UNIT_MAX];
    char *json;
    double timeout_s;
};

struct child {
    pid_t pid;
    double started, deadline;
    int killed;
    char unit[GW_ACTION_UNIT_MAX], program[GW_ACTION_MAX_LEN];
};

struct gw_actions {
    pthread_t thread;
    pthread_mutex_t lock;
    pthread_cond_t wake;
    int stop;
    struct job queue[QUEUE_MAX];
    int head, n;
};

void gw_action_submit(struct gw_actions *R, const char *action, double timeout_s,
                      const char *unit, const char *json)
{
    struct job *j;

    if (R == NULL) {
        host_log(LOG_ERR, "unit %s: alarm action not run: actions are not running", unit);
        return;
    }
    pthread_mutex_lock(&R->lock);
    if (R->n == QUEUE_MAX) {
        pthread_mutex_unlock(&R->lock);
        host_log(LOG_ERR, "unit %s: alarm action not run: 64 actions already waiting", unit);
        return;
    }
    j = &R->queue[(R->head + R->n) % QUEUE_MAX];
    snprintf(j->action, sizeof(j->action), "%s", action);
    snprintf(j->unit, sizeof(j->unit), "%s", unit);
    j->json = strdup(json);
    j->timeout_s = timeout_s;
    if (j->json == NULL) {
        pthread_mutex_unlock(&R->lock);
        host_log(LOG_ERR, "unit %s: alarm action not run: out of memory", unit);
        return;
    }
    R->n++;
    pthread_cond_signal(&R->wake);
    pthread_mutex_unlock(&R->lock);
}

/* Start one: 0 with *c filled, or -1 (reported). */
static int spawn(const struct job *j, struct child *c)
{
    char buf[GW_ACTION_MAX_LEN], *argv[GW_ACTION_MAX_ARGS + 1];
    posix_spawn_file_actions_t fa;
    posix_spawnattr_t attr;
    sigset_t none, dflt;
    int fd[2], rc;

    if (gw_action_argv(j->action, buf, sizeof(buf), argv, GW_ACTION_MAX_ARGS) < 0)
        return -1; /* checked when the config was read */
    if (pipe(fd) != 0) {
        host_log(LOG_ERR, "unit %s: alarm action %s: pipe: %s", j->unit, argv[0], strerror(errno));
        return -1;
    }
    fcntl(fd[1], F_SETFD, FD_CLOEXEC);
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, fd[0], 0);
    /* none of the gateway's ports, sockets or database handles */
    posix_spawn_file_actions_addclosefrom_np(&fa, 3);
    posix_spawnattr_init(&attr);
    sigemptyset(&none);
    sigemptyset(&dflt);
    sigaddset(&dflt, SIGPIPE); /* ignored here; the child should see it */
    sigaddset(&dflt, SIGTERM);
    sigaddset(&dflt, SIGHUP);
    sigaddset(&dflt, SIGINT);
    posix_spawnattr_setsigmask(&attr, &none);
    posix_spawnattr_setsigdefault(&attr, &dflt);
    /* its own process group, so a timeout kills what it started too */
    posix_spawnattr_setpgroup(&attr, 0);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGMASK |
                                        POSIX_SPAWN_SETSIGDEF);
    rc = posix_spawn(&c->pid, argv[0], &fa, &attr, argv, environ);
    posix_spawn_file_actions_destroy(&fa);
    posix_spawnattr_destroy(&attr);
    close(fd[0]);
    if (rc != 0) {
        close(fd[1]);
        host_log(LOG_ERR, "unit %s: alarm action %s cannot start: %s", j->unit, argv[0],
                 strerror(rc));
        return -1;
    }
    /* an event is far smaller than a pipe's buffer: this never waits, and a
     * program that does not read its input only loses the input */
    fcntl(fd[1], F_SETFL, O_NONBLOCK);
    if (write(fd[1], j->json, strlen(j->json)) < 0 || write(fd[1], "\n", 1) < 0)
        host_log(LOG_WARNING, "unit %s: alarm action %s: its input: %s", j->unit, argv[0],
                 strerror(errno));
    close(fd[1]);
    c->started = host_mono();
    c->deadline = c->started + j->timeout_s;
    c->killed = 0;
    snprintf(c->unit, sizeof(c->unit), "%s", j->unit);
    snprintf(c->program, sizeof(c->program), "%s", argv[0]);
    host_log(LOG_INFO, "unit %s: alarm action %s started (pid %ld)", c->unit, c->program,
             (long)c->pid);
    return 0;
}

/* 1 when the child is gone (reaped and reported). */
static int reap(struct child *c)
{
    int status;
    pid_t r = waitpid(c->pid, &status, WNOHANG);

    if (r == 0) {
        if (!c->killed && host_mono() > c->deadline) {
            kill(-c->pid, SIGKILL);
            c->killed = 1;
            host_log(LOG_ERR, "unit %s: alarm action %s did not finish in %.1f s: killed", c->unit,
                     c->program, c->deadline - c->started);
        }
        return 0;
    }
    if (r < 0 && errno == EINTR)
        return 0;
    if (c->killed)
        return 1;
    if (r > 0 && WIFEXITED(status) && WEXITSTATUS(status) == 0) {
        host_log(LOG_INFO, "unit %s: alarm action %s done in %.2f s", c->unit, c->program,
                 host_mono() - c->started);
    } else {
        if (r > 0 && WIFEXITED(status))
            host_log(LOG_ERR, "unit %s: alarm action %s failed: exit status %d", c->unit,
                     c->program, WEXITSTATUS(status));
        else if (r > 0 && WIFSIGNALED(status))
            host_log(LOG_ERR, "unit %s: alarm action %s failed: killed by signal %d", c->unit,
                     c->program, WTERMSIG(status));
        else
            host_log(LOG_ERR, "unit %s: alarm action %s: lost track of it: %s", c->unit, c->program,
                     strerror(errno));
    }
    return 1;
}

static void *runner(void *arg)
{
    struct gw_actions *R = arg;
    struct child kids[RUNNING_MAX];
    int nk = 0, i;

    for (;;) {
        struct job j;
        int have = 0;

        pthread_mutex_lock(&R->lock);
        while (R->n == 0 && nk == 0 && !R->stop)
            pthread_cond_wait(&R->wake, &R->lock);
        if (R->n > 0 && nk < RUNNING_MAX) {
            j = R->queue[R->head];
            R->head = (R->head + 1) % QUEUE_MAX;
            R->n--;
            have = 1;
        } else if (R->stop && R->n == 0 && nk == 0) {
            pthread_mutex_unlock(&R->lock);
            return NULL;
        }
        pthread_mutex_unlock(&R->lock);
        if (have) {
            if (spawn(&j, &kids[nk]) == 0)
                nk++;
            free(j.json);
            continue;
        }
        for (i = 0; i < nk;) {
            if (reap(&kids[i]))
                kids[i] = kids[--nk];
            else
                i++;
        }
        if (nk > 0) {
            struct timespec ts = {0, 20000000L};

            nanosleep(&ts, NULL);
        }
    }
}

struct gw_actions *gw_action_start(void)
{
    struct gw_actions *R = calloc(1, sizeof(*R));

    if (R == NULL || pthread_mutex_init(&R->lock, NULL) != 0) {
        free(R);
        host_log(LOG_ERR, "alarm actions: out of memory");
        return NULL;
    }
    pthread_cond_init(&R->wake, NULL);
    if (pthread_create(&R->thread, NULL, runner, R) != 0) {
        host_log(LOG_ERR, "alarm actions: cannot start their thread");
        pthread_cond_destroy(&R->wake);
        pthread_mutex_destroy(&R->lock);
        free(R);
        return NULL;
    }
    return R;
}

void gw_action_stop(struct gw_actions *R)
{
    if (R == NULL)
        return;
    pthread_mutex_lock(&R->lock);
    R->stop = 1;
    pthread_cond_signal(&R->wake);
    pthread_mutex_unlock(&R->lock);
    pthread_join(R->thread, NULL);
    pthread_cond_destroy(&R->wake);
    pthread_mutex_destroy(&R->lock);
    free(R);
}

int gw_action_argv(const char *action, char *buf, size_t buflen, char **argv, int max)
{
    char *save = NULL, *tok;
    int n = 0;

    if (strlen(action) >= buflen)
        return -1;
    snprintf(buf, buflen, "%s", action);
    for (tok = strtok_r(buf, " \t", &save); tok != NULL; tok = strtok_r(NULL, " \t", &save)) {
        if (n == max)
            return -1;
        argv[n++] = tok;
    }
    argv[n] = NULL;
    return n > 0 ? n : -1;
}
