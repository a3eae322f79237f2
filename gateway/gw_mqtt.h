/* SPDX-License-Identifier: MIT */
/* The gateway's broker client over host_mqtt.h (paho-mqtt-c's async API):
 * connect with a last will, reconnect with backoff, publish, and report
 * PUBACKs by message id. */
#ifndef GW_MQTT_H
#define GW_MQTT_H

#include <stddef.h>
#include <stdint.h>

struct gw_mqtt;
struct host_mqtt_auth;

struct gw_mqtt_cfg {
    const char *uri, *client_id;
    const struct host_mqtt_auth *auth; /* the login and TLS ([mqtt]); NULL: none */
    const char *password;              /* read from its file, never logged; NULL: none */
    int keepalive_s;
    const char *will_topic; /* the last will's, retained */
    /* The last will of one connection: called before each attempt with the
     * number it will have (1, 2, ... as gw_mqtt_connected's generation), a
     * string of malloc's the client frees. A will names the connection it
     * ends, so a centre never takes one connection's will for another's. */
    char *(*will)(void *ctx, unsigned connection);
    void *will_ctx;
    const char *command_topic;             /* subscribed; may be NULL */
    void (*notify)(void); /* called from paho's thread when there is news: a PUBACK, a
                           * command, a connection made, lost or failed; may be NULL */
};

int gw_mqtt_start(const struct gw_mqtt_cfg *cfg, struct gw_mqtt **ret);
/* Publish; on PUBACK (or at once for QoS 0) `id` shows up in gw_mqtt_acks().
 * Returns 0, or -1 when not connected or the client refuses. */
int gw_mqtt_publish(struct gw_mqtt *m, const char *topic, const char *payload, size_t len, int qos,
                    int retain, int64_t id);
/* Acknowledged ids since the last call (up to max). */
int gw_mqtt_acks(struct gw_mqtt *m, int64_t *ids, int max);
/* 1 if connected. *generation is the connection's number (the attempt that
 * made it: it grows with each one), so a caller can tell a new connection
 * from the old one and resend what was in flight. */
int gw_mqtt_connected(struct gw_mqtt *m, unsigned *generation);
/* Call from the main loop: (re)connects when it is time to. */
void gw_mqtt_tick(struct gw_mqtt *m);
/* Seconds until gw_mqtt_tick has something to do (a reconnection due); a
 * large number when connected or connecting. */
double gw_mqtt_next_tick_s(struct gw_mqtt *m);
/* Drop the connection and make a new one (a half-open link). */
void gw_mqtt_reconnect(struct gw_mqtt *m);
/* A command received on the command topic, or 0 if none (buf NUL-terminated). */
int gw_mqtt_command(struct gw_mqtt *m, char *buf, size_t len);
/* Publish `offline` (retained) on the will topic, disconnect and free. */
void gw_mqtt_stop(struct gw_mqtt *m, const char *offline_payload);

#endif
