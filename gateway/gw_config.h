/* SPDX-License-Identifier: MIT */
/* The gateway's configuration: one INI file, every key in docs/gateway.md. */
#ifndef GW_CONFIG_H
#define GW_CONFIG_H

#include <stddef.h>

#include "gw_action.h"
#include "host_calfile.h"
#include "host_modbus.h"
#include "host_mqtt_auth.h"
#include "smamid/smamid.h"

#define GW_MAX_BUSES 8
#define GW_MAX_UNITS 247
#define GW_NAME_MAX 32
#define GW_PATH_MAX 256

enum gw_method {
    GW_METHOD_AUTO,
    GW_METHOD_X,       /* uni-axial on the horizontal axis (paper eq. 6) */
    GW_METHOD_Y,
    GW_METHOD_Z,       /* uni-axial on the vertical axis (paper eq. 8) */
    GW_METHOD_BIAXIAL, /* paper eq. 9 */
    GW_METHOD_TRIAXIAL /* pitch / tri-axial */
};

/* Alarm limits as written: in [alarms] (every unit) or as a unit's alarm_*
 * keys (that unit, key by key); docs/gateway.md. A negative part of a level
 * takes the default. */
struct gw_level_spec {
    int n;
    double raise[SMAMID_ALARM_MAX_LEVELS], hyst[SMAMID_ALARM_MAX_LEVELS];
    double raise_hold_s[SMAMID_ALARM_MAX_LEVELS], clear_hold_s[SMAMID_ALARM_MAX_LEVELS];
};

enum gw_alarm_key {
    GW_AK_CHANGE_X, GW_AK_CHANGE_Y, GW_AK_CHANGE_TOTAL, GW_AK_RATE, GW_AK_RAISE_HOLD,
    GW_AK_CLEAR_HOLD, GW_AK_RATE_WINDOW, GW_AK_RATE_OF, GW_AK_OFFLINE, GW_AK_SATURATION,
    GW_AK_NORM, GW_AK_TEMPERATURE, GW_AK_FORECAST, GW_AK_FORECAST_MIN_RATE,
    GW_AK_FORECAST_WINDOW, GW_AK_CHANGE_X_SIGMA, GW_AK_CHANGE_Y_SIGMA, GW_AK_CHANGE_TOTAL_SIGMA,
    GW_AK_RATE_SIGMA, GW_AK_COUNT
};

struct gw_temp_range {
    int from_cal; /* the calibration file's range, not c */
    double c[2];  /* MIN MAX, °C */
};

/* One field per alarm key (gw_config.c, alarm_keys): a unit's key replaces
 * [alarms]' by copying its field. */
struct gw_alarm_keys {
    unsigned set; /* bit per enum gw_alarm_key given */
    struct gw_level_spec change[3], rate;
    struct gw_level_spec norm; /* mg */
    double raise_hold_s, clear_hold_s, rate_window_s, offline_s;
    int rate_of, saturation, forecast; /* rate_of: 0 x, 1 y, 2 total */
    struct gw_temp_range temp;
    double forecast_min_rate, forecast_window_s;
    /* change_x_sigma .. rate_sigma: each level's threshold in σ as well (0: its unit alone) */
    double sigma[4][SMAMID_ALARM_MAX_LEVELS];
};

struct gw_unit_cfg {
    char name[GW_NAME_MAX];
    int bus;     /* index into buses */
    int address; /* 1..247 */
    char calibration[GW_PATH_MAX];
    struct smamid_cal cal; /* identity when no file */
    int has_cal;
    struct smamid_mount mount;
    enum gw_method method;
    int axis; /* 0: about h1 (x), 1: about h2 (y) */
    int average;           /* unit windows merged per result */
    double publish_interval_s; /* at most one result per interval: windows merged (0: off) */
    int raw;               /* also poll the raw ring and publish its samples */
    uint32_t noise_ug_q8[3]; /* the part's noise per axis, one sample's σ (0: unknown) */
    double thermal_fit_days;    /* the in-place thermal fit's learning period (0: off) */
    double thermal_min_range_c; /* refused below this temperature swing in it */
    double thermal_max_trend;   /* refused beyond this trend in it, gon/day (and 3 σ) */
    int baseline_set;      /* baseline given in the config */
    double baseline_gon;
    struct gw_alarm_keys alarm_keys; /* this unit's alarm_* keys */
    int alarms;                      /* anything watched */
    struct smamid_unit_alarm_cfg alarm; /* the merged limits, in library units */
    struct smamid_alarm_sigma alarm_sigma; /* their σ multiples (the σ are the runtime's) */
    int line;         /* first key of the section */
    int address_line; /* the address key */
};

struct gw_config {
    char path[GW_PATH_MAX];
    char site[GW_NAME_MAX], id[GW_NAME_MAX];
    int use_syslog, log_level;
    double poll_interval_s;
    char mqtt_uri[GW_PATH_MAX], client_id[80];
    struct host_mqtt_auth auth;       /* TLS and credentials (host_mqtt_auth.h) */
    int commands;                     /* take commands from the command topic (default no) */
    int keepalive_s, qos;
    char store_path[GW_PATH_MAX];
    long store_max_mb;
    int retention_days;
    int commit_wait_ms; /* a stored result waits at most this for the rest of its cycle */
    struct host_bus_cfg bus[GW_MAX_BUSES];
    int nbus;
    struct gw_unit_cfg unit[GW_MAX_UNITS];
    int nunits;
    /* [alarms] */
    struct gw_alarm_keys alarm_keys;
    char level_name[SMAMID_ALARM_MAX_LEVELS + 1][24]; /* [0] is "normal" */
    char action[GW_ACTION_MAX_LEN]; /* program and arguments, split on blanks, no shell */
    double action_timeout_s;
    int action_min_level;
    int alarms_line;
};

/* Load and check the whole file (and every unit's calibration file).
 * Returns 0, or -1 with "FILE:LINE: [section] key: what is allowed" in err. */
int gw_config_load(const char *path, struct gw_config *cfg, char *err, size_t errlen);

/* The first key whose change a reload cannot apply ("[store] path"), or NULL
 * when next can replace run. What reloads: the buses, the units, [alarms],
 * poll_interval_s, log and log_level, qos, retention_days and commit_wait_ms; the rest (the
 * broker connection, the topics' site and id, the store) needs a restart, and
 * a reload that changes them is refused whole (docs/gateway.md, Reload). */
const char *gw_config_fixed_change(const struct gw_config *run, const struct gw_config *next);

/* A short stable hash of the file's bytes, for the birth message. */
unsigned long gw_config_hash(const char *path);

#endif
