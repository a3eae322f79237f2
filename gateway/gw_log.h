/* SPDX-License-Identifier: MIT */
/* One logger for the gateway: levels, to stderr or syslog; never a secret. */
#ifndef GW_LOG_H
#define GW_LOG_H

#include <syslog.h>

/* Levels are syslog's: LOG_ERR, LOG_WARNING, LOG_NOTICE, LOG_INFO, LOG_DEBUG. */
void gw_log_open(const char *ident, int use_syslog, int max_level);
void gw_log(int level, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

#endif
