/* SPDX-License-Identifier: MIT */
/* One logger for the programs: levels, to stderr or syslog; never a secret. */
#ifndef HOST_LOG_H
#define HOST_LOG_H

#include <syslog.h>

/* Levels are syslog's: LOG_ERR, LOG_WARNING, LOG_NOTICE, LOG_INFO, LOG_DEBUG. */
void host_log_open(const char *ident, int use_syslog, int max_level);
void host_log(int level, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

#endif
