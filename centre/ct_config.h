/* SPDX-License-Identifier: MIT */
/* smamid-centre's configuration (docs/centre.md, Configuration): INI, every
 * error as FILE:LINE, the same reader as the gateway's. */
#ifndef CT_CONFIG_H
#define CT_CONFIG_H

#include <stddef.h>

#include "host_mqtt_auth.h"

struct ct_config {
    char path[512];
    /* [centre] */
    char id[64];
    int use_syslog, log_level;
    int status_interval_s; /* the status topic's period */
    int stale_s;           /* a unit or gateway silent this long is stale */
    /* [mqtt] */
    char mqtt_uri[256], client_id[128], share_group[64], topic[256], state_dir[512];
    int keepalive_s;
    struct host_mqtt_auth auth; /* TLS and credentials, as the gateway's */
    /* [database] */
    char conninfo[1024];
    /* [gaps] */
    int settle_s;
};

/* 0, or -1 with "FILE:LINE: [section] key = value: what is allowed" in err. */
int ct_config_load(const char *path, struct ct_config *c, char *err, size_t n);

/* What the ingest subscribes to: topic, or $share/GROUP/topic. */
void ct_config_filter(const struct ct_config *c, char *buf, size_t n);

#endif
