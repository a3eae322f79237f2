/* SPDX-License-Identifier: MIT */
/* How a program here reaches a broker that wants TLS or a password: the
 * [mqtt] keys of both (the gateway's and the centre's configurations take
 * the same ones, docs/gateway.md, Security), the checks after the file, and
 * the password file. No MQTT client here: the programs give these to paho. */
#ifndef HOST_MQTT_AUTH_H
#define HOST_MQTT_AUTH_H

#include <stddef.h>

#include "host_ini.h"

#define HOST_MQTT_PATH_MAX 256

struct host_mqtt_auth {
    char ca_file[HOST_MQTT_PATH_MAX], cert_file[HOST_MQTT_PATH_MAX], key_file[HOST_MQTT_PATH_MAX];
    char username[64], password_file[HOST_MQTT_PATH_MAX];
    int password_line, ca_line;     /* where they were given, for errors */
    int allow_insecure_credentials; /* a password over plain TCP, by name only */
};

/* The keys host_mqtt_auth_key takes, for an unknown key's message. */
#define HOST_MQTT_AUTH_KEYS                                                                        \
    "ca_file, cert_file, key_file, username, password_file, allow_insecure_credentials"

/* 1 if uri is tcp://, mqtt://, ssl:// or mqtts:// something; 2 for the
 * last two (TLS); 0 otherwise. */
int host_mqtt_uri_scheme(const char *uri);

/* One of the keys above from an [mqtt] section into a: 1 taken, 0 a bad
 * value (a password_file others may read, a password in the file itself),
 * -1 not one of them. */
int host_mqtt_auth_key(struct host_ini *ini, struct host_mqtt_auth *a, const char *section,
                       const char *name, const char *value);

/* A key of an [mqtt] section: the program's own keys (a table into base),
 * then those of a; an unknown key's error lists both. 1 taken, 0 an error. */
int host_mqtt_section_key(struct host_ini *ini, const struct host_key *keys, size_t n, void *base,
                          struct host_mqtt_auth *a, const char *section, const char *name,
                          const char *value);

/* After the whole file, with the broker's uri: TLS needs ca_file to verify
 * the broker; plain TCP refuses ca_file (someone believed the link was
 * encrypted) and a password unless allow_insecure_credentials. 0, or -1
 * with "PATH[:LINE]: [mqtt] ..." in err. */
int host_mqtt_auth_check(const struct host_mqtt_auth *a, const char *uri, const char *path,
                         char *err, size_t n);

/* The password: the first line of a->password_file without its line end,
 * "" when there is none. 0, or -1 with errno. */
int host_mqtt_password(const struct host_mqtt_auth *a, char *buf, size_t n);

/* What to look at when a connection to uri failed with paho's code: words
 * to add to the error, "" when there is nothing to say. A refused login
 * (the broker's CONNACK 4 or 5) names the credentials; any other failure
 * over TLS names the certificates, by whether a client certificate
 * (cert_file: NULL or "" for none) was given: paho says only that the
 * handshake failed. */
const char *host_mqtt_connect_hint(const char *uri, const char *cert_file, int code);

#endif
