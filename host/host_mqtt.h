/* SPDX-License-Identifier: MIT */
/*
 * The one MQTT adapter of the programs here (the gateway, the centre,
 * smamid-watch, the gateway's floor benchmark): paho-mqtt-c's asynchronous
 * client, loaded at start, and the connect options every program builds
 * from its [mqtt] keys (host_mqtt_auth.h): keepalive, login, TLS. How each
 * reconnects stays its own (the gateway keeps its own backoff and a clean
 * session; the centre lets paho reconnect a persistent session; gw_mqtt.c
 * and smamid_centre.c say why).
 */
#ifndef HOST_MQTT_H
#define HOST_MQTT_H

#include <MQTTAsync.h>
#include <stddef.h>

#include "host_mqtt_auth.h"

/* paho comes in two builds with one API: libpaho-mqtt3as with OpenSSL,
 * libpaho-mqtt3a without. Linking the TLS one costs a program libssl and
 * libcrypto (3.4 MB of the gateway's 8.7 MB RSS) though most talk plain
 * TCP to a broker beside them; so the client is loaded, the TLS build only
 * for an ssl:// or mqtts:// URI. The table of its functions is also the
 * test seam: a test gives its own (host_paho_use). */
struct host_paho {
    const char *name; /* the library loaded */
    __typeof__(MQTTAsync_connect) *connect;
    __typeof__(MQTTAsync_create) *create;
    __typeof__(MQTTAsync_createWithOptions) *createWithOptions;
    __typeof__(MQTTAsync_destroy) *destroy;
    __typeof__(MQTTAsync_disconnect) *disconnect;
    __typeof__(MQTTAsync_free) *free;
    __typeof__(MQTTAsync_freeMessage) *freeMessage;
    __typeof__(MQTTAsync_isConnected) *isConnected;
    __typeof__(MQTTAsync_send) *send;
    __typeof__(MQTTAsync_sendMessage) *sendMessage;
    __typeof__(MQTTAsync_setCallbacks) *setCallbacks;
    __typeof__(MQTTAsync_setConnected) *setConnected;
    __typeof__(MQTTAsync_strerror) *strerror;
    __typeof__(MQTTAsync_subscribe) *subscribe;
    __typeof__(MQTTAsync_subscribeMany) *subscribeMany;
    __typeof__(MQTTAsync_waitForCompletion) *waitForCompletion;
};

/* The client for uri's scheme, loaded once per process (the URI of a
 * running program does not change); NULL with the reason in err. */
const struct host_paho *host_paho_load(const char *uri, char *err, size_t n);
/* From now on host_paho_load gives this table (a test's fakes). */
void host_paho_use(const struct host_paho *table);

/* The options of one connection: paho keeps pointers into them (and into
 * the strings given) for as long as the client lives and reads them again
 * at each reconnect, so they live beside the client. */
struct host_mqtt_conn {
    MQTTAsync_connectOptions co;
    MQTTAsync_SSLOptions ssl;
};

/* Fill c for uri: MQTT 3.1.1's defaults, the keepalive, the login (auth's
 * username and the password read from its password_file, NULL when none),
 * and for a TLS uri the broker's certificate verified against ca_file
 * (its name too) and the client's certificate when cert_file is given.
 * auth NULL: no login, the system's CAs. The callbacks, the session and
 * the reconnect are the caller's to set after. */
void host_mqtt_conn_init(struct host_mqtt_conn *c, const char *uri,
                         const struct host_mqtt_auth *auth, const char *password, int keepalive_s);

#endif
