/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "gw_wake.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

static int wake_fd[2] = {-1, -1};

int gw_wake_open(void)
{
    int i;

    if (pipe(wake_fd) != 0)
        return -1;
    for (i = 0; i < 2; i++)
        if (fcntl(wake_fd[i], F_SETFL, O_NONBLOCK) != 0 ||
            fcntl(wake_fd[i], F_SETFD, FD_CLOEXEC) != 0) /* not into the alarm actions */
            return -1;
    return 0;
}

void gw_wake(void)
{
    int saved = errno; /* a signal handler must leave errno as it found it */
    ssize_t rc;

    if (wake_fd[1] >= 0)
        rc = write(wake_fd[1], "", 1); /* a full pipe already wakes the reader */
    (void)rc;
    errno = saved;
}

void gw_wake_wait(double timeout_s)
{
    struct pollfd p = {wake_fd[0], POLLIN, 0};
    char buf[256];
    int ms = timeout_s <= 0 ? 0 : timeout_s > 60 ? 60000 : (int)(timeout_s * 1000 + 0.999);

    if (poll(&p, 1, ms) > 0)
        while (read(wake_fd[0], buf, sizeof(buf)) > 0)
            ;
}
