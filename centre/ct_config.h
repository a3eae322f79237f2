/* SPDX-License-Identifier: MIT */
/* smamid-centre's configuration (docs/centre.md, Configuration): INI, every
 * error as FILE:LINE, the same reader as the gateway's. */
#ifndef CT_CONFIG_H
#define CT_CONFIG_H

#include <stddef.h>

#include "host_mqtt_auth.h"

/* The sites this centre keeps, each with the gateways that may speak for it
 * ([site NAME] gateways = ID ...): a message of any other is rejected. None
 * given: every site is taken (a warning at start). */
#define CT_MAX_SITES 256
#define CT_SITE_GATEWAYS 16
#define CT_SITE_NAME 64
struct ct_site {
    char name[CT_SITE_NAME];
    char gateway[CT_SITE_GATEWAYS][CT_SITE_NAME];
    int ngateways;
    int line; /* where the section began, for "gateways missing" */
};

/* Where a unit is, and what a tilt of it means on the ground ([unit
 * SITE/UNIT]): its position (WGS84 or a local grid), the azimuth a positive
 * change moves its top towards, the lever whose top moves (displacement
 * L sin θ) and, in a borehole, its chain and depth. A site with unit
 * sections takes results of those units only. */
#define CT_MAX_UNITS 1024
struct ct_place {
    char site[CT_SITE_NAME], unit[CT_SITE_NAME];
    int have_latlon, have_grid, have_elevation, have_azimuth;
    double lat_deg, lon_deg, east_m, north_m, elevation_m;
    double azimuth_deg, lever_m, depth_m; /* lever_m 0: not given; depth_m < 0: none */
    char chain[CT_SITE_NAME];
    int line;
};

struct ct_config {
    char path[512];
    /* [centre] */
    char id[64];
    int use_syslog, log_level;
    int status_interval_s; /* the status topic's period */
    int stale_s;           /* a unit or gateway silent this long is stale */
    int max_ahead_s;       /* a message timed further ahead of our clock is refused */
    int rollup_interval_s; /* the hourly rollups brought up to date this often */
    int journal;           /* messages journaled (fdatasync) before the acknowledgement,
                              then committed batch messages to a transaction */
    int batch;
    int keep_months;    /* results older than this many months dropped, a month at a time;
                           0: kept */
    int payload;        /* each result's message kept whole beside its columns */
    int payload_months; /* and only this many months; 0: as long as the result */
    /* [mqtt] */
    char mqtt_uri[256], client_id[128], share_group[64], topic[256], state_dir[512];
    int keepalive_s;
    struct host_mqtt_auth auth; /* TLS and credentials, as the gateway's */
    /* [database] */
    char conninfo[1024];
    /* [gaps] */
    int settle_s;
    /* [site NAME] */
    struct ct_site site[CT_MAX_SITES];
    int nsites;
    /* [unit SITE/UNIT] */
    struct ct_place place[CT_MAX_UNITS];
    int nplaces;
};

/* 0, or -1 with "FILE:LINE: [section] key = value: what is allowed" in err. */
int ct_config_load(const char *path, struct ct_config *c, char *err, size_t n);

/* What the ingest subscribes to: topic, or $share/GROUP/topic. */
void ct_config_filter(const struct ct_config *c, char *buf, size_t n);

#endif
