/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "host_signal.h"

#include <signal.h>
#include <string.h>

int host_catch_signals(void (*handler)(int), const int *sigs)
{
    struct sigaction sa;

    memset(&sa, 0, sizeof(sa));
    sa.sa_handler = handler;
    sigemptyset(&sa.sa_mask);
    for (; *sigs != 0; sigs++)
        if (sigaction(*sigs, &sa, NULL) != 0)
            return -1;
    return 0;
}
