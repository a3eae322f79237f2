/* SPDX-License-Identifier: MIT */
#define _DEFAULT_SOURCE /* vsyslog */
#define _POSIX_C_SOURCE 200809L
#include "host_log.h"

#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <sys/types.h>
#include <time.h>

/* The gateway's times and file sizes are 64-bit on every platform
 * (gateway/CMakeLists.txt): a build where they are not fails here. */
typedef char gw_time_t_has_64_bits[sizeof(time_t) >= 8 ? 1 : -1];
typedef char gw_off_t_has_64_bits[sizeof(off_t) >= 8 ? 1 : -1];

/* atomics: a reload opens the log again while other threads write to it */
static atomic_int log_syslog;
static atomic_int log_max = LOG_INFO;
static pthread_mutex_t log_lock = PTHREAD_MUTEX_INITIALIZER;

void host_log_open(const char *ident, int use_syslog, int max_level)
{
    if (use_syslog)
        openlog(ident, LOG_PID, LOG_DAEMON);
    if (atomic_exchange(&log_syslog, use_syslog) && !use_syslog)
        closelog();
    log_max = max_level;
}

void host_log(int level, const char *fmt, ...)
{
    static const char *const names[] = {"emerg", "alert", "crit", "error",
                                        "warning", "notice", "info", "debug"};
    va_list ap;

    if (level > log_max)
        return;
    va_start(ap, fmt);
    if (log_syslog) {
        vsyslog(level, fmt, ap);
    } else {
        struct timespec ts;
        struct tm tm;
        char when[32];

        clock_gettime(CLOCK_REALTIME, &ts);
        gmtime_r(&ts.tv_sec, &tm);
        strftime(when, sizeof(when), "%Y-%m-%dT%H:%M:%S", &tm);
        /* one line per message, even from several threads */
        pthread_mutex_lock(&log_lock);
        fprintf(stderr, "%s.%03ldZ %s: ", when, ts.tv_nsec / 1000000, names[level & 7]);
        vfprintf(stderr, fmt, ap);
        fputc('\n', stderr);
        pthread_mutex_unlock(&log_lock);
    }
    va_end(ap);
}
