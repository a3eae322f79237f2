/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "host_mqtt_auth.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#define AUTH(field) HOST_KEY_AT(struct host_mqtt_auth, field)

int host_mqtt_uri_scheme(const char *uri)
{
    static const char *const schemes[] = {"tcp://", "mqtt://", "ssl://", "mqtts://"};
    size_t i;

    for (i = 0; i < sizeof(schemes) / sizeof(schemes[0]); i++)
        if (strncmp(uri, schemes[i], strlen(schemes[i])) == 0)
            return i < 2 ? 1 : 2;
    return 0;
}

static int key_ca_file(struct host_ini *ini, void *base, const char *section, const char *name,
                       const char *value)
{
    struct host_mqtt_auth *a = base;

    if (strlen(value) >= sizeof(a->ca_file))
        return host_ini_fail(ini, "[%s] %s: at most %zu characters", section, name,
                             sizeof(a->ca_file) - 1);
    a->ca_line = ini->line; /* where it was given, for the checks after the file */
    snprintf(a->ca_file, sizeof(a->ca_file), "%s", value);
    return 1;
}

/* A secret (a password, a TLS private key): the program's own, nobody
 * else's to read, and there. 1, or 0 with the reason. */
static int secret_ok(struct host_ini *ini, const char *section, const char *name,
                     const char *value, size_t size)
{
    struct stat st;

    if (stat(value, &st) != 0)
        return host_ini_fail(ini, "[%s] %s = %s: %s", section, name, value, strerror(errno));
    if (!S_ISREG(st.st_mode) || st.st_size == 0)
        return host_ini_fail(ini, "[%s] %s = %s: %s", section, name, value,
                             S_ISREG(st.st_mode) ? "empty" : "not a regular file");
    if (st.st_mode & 077)
        return host_ini_fail(ini,
                             "[%s] %s = %s: readable by others (mode %04o): "
                             "chmod 600 it, owned by the user the program runs as",
                             section, name, value, (unsigned)(st.st_mode & 07777));
    if (strlen(value) >= size)
        return host_ini_fail(ini, "[%s] %s: at most %zu characters", section, name, size - 1);
    return 1;
}

static int key_password_file(struct host_ini *ini, void *base, const char *section,
                             const char *name, const char *value)
{
    struct host_mqtt_auth *a = base;

    if (!secret_ok(ini, section, name, value, sizeof(a->password_file)))
        return 0;
    a->password_line = ini->line;
    snprintf(a->password_file, sizeof(a->password_file), "%s", value);
    return 1;
}

/* the TLS client's private key: a secret as much as a password (it was
 * taken at any mode) */
static int key_key_file(struct host_ini *ini, void *base, const char *section, const char *name,
                        const char *value)
{
    struct host_mqtt_auth *a = base;

    if (!secret_ok(ini, section, name, value, sizeof(a->key_file)))
        return 0;
    snprintf(a->key_file, sizeof(a->key_file), "%s", value);
    return 1;
}

static int key_password(struct host_ini *ini, void *base, const char *section, const char *name,
                        const char *value)
{
    (void)base;
    (void)value;
    return host_ini_fail(ini, "[%s] %s: not in the config file; use password_file", section, name);
}

static const struct host_key auth_keys[] = {
    {"ca_file", HOST_KEY_FUNC, AUTH(ca_file), 0, 0, NULL, key_ca_file, NULL},
    {"cert_file", HOST_KEY_TEXT, AUTH(cert_file), 0, 0, NULL, NULL, NULL},
    {"key_file", HOST_KEY_FUNC, AUTH(key_file), 0, 0, NULL, key_key_file, NULL},
    {"username", HOST_KEY_TEXT, AUTH(username), 0, 0, NULL, NULL, NULL},
    {"password_file", HOST_KEY_FUNC, AUTH(password_file), 0, 0, NULL, key_password_file, NULL},
    {"password", HOST_KEY_FUNC, 0, 0, 0, 0, NULL, key_password, NULL},
    {"allow_insecure_credentials", HOST_KEY_YESNO, AUTH(allow_insecure_credentials), 0, 0, NULL,
     NULL, NULL},
};

int host_mqtt_auth_key(struct host_ini *ini, struct host_mqtt_auth *a, const char *section,
                       const char *name, const char *value)
{
    return host_ini_key(ini, auth_keys, sizeof(auth_keys) / sizeof(auth_keys[0]), a, section, name,
                        value);
}

int host_mqtt_section_key(struct host_ini *ini, const struct host_key *keys, size_t n, void *base,
                          struct host_mqtt_auth *a, const char *section, const char *name,
                          const char *value)
{
    int rc = host_ini_key(ini, keys, n, base, section, name, value);

    if (rc < 0)
        rc = host_mqtt_auth_key(ini, a, section, name, value);
    return rc >= 0 ? rc : host_ini_unknown(ini, keys, n, section, name, HOST_MQTT_AUTH_KEYS);
}

int host_mqtt_auth_check(const struct host_mqtt_auth *a, const char *uri, const char *path,
                         char *err, size_t n)
{
    if (host_mqtt_uri_scheme(uri) == 2) {
        if (a->ca_file[0] == '\0') {
            snprintf(err, n, "%s: [mqtt] uri %s needs ca_file to verify the broker", path, uri);
            return -1;
        }
        return 0;
    }
    /* a password over plain TCP can be read by anyone on the path; a CA with
     * it means someone believed the link was encrypted */
    if (a->password_file[0] != '\0' && !a->allow_insecure_credentials) {
        snprintf(err, n,
                 "%s:%d: [mqtt] password_file over %s would send the password in clear: use "
                 "ssl:// with ca_file (or allow_insecure_credentials = true, on a trusted link)",
                 path, a->password_line, uri);
        return -1;
    }
    if (a->ca_file[0] != '\0') {
        snprintf(err, n,
                 "%s:%d: [mqtt] ca_file with uri %s: that link is not encrypted; "
                 "use ssl://HOST:8883",
                 path, a->ca_line, uri);
        return -1;
    }
    return 0;
}

int host_mqtt_password(const struct host_mqtt_auth *a, char *buf, size_t n)
{
    FILE *f;
    size_t len;

    buf[0] = '\0';
    if (a->password_file[0] == '\0')
        return 0;
    f = fopen(a->password_file, "r");
    if (f == NULL || fgets(buf, (int)n, f) == NULL) {
        int e = f == NULL ? errno : EIO;

        if (f != NULL)
            fclose(f);
        buf[0] = '\0';
        errno = e;
        return -1;
    }
    fclose(f);
    len = strlen(buf);
    while (len > 0 && (buf[len - 1] == '\n' || buf[len - 1] == '\r'))
        buf[--len] = '\0';
    return 0;
}

const char *host_mqtt_connect_hint(const char *uri, const char *cert_file, int code)
{
    /* MQTT 3.1.1's CONNACK 4 (bad user name or password) and 5 (not
     * authorized), as paho passes them on */
    if (code == 4 || code == 5)
        return "; the broker refused the login: check [mqtt] username and password_file "
               "(and the broker's password file and ACL)";
    if (host_mqtt_uri_scheme(uri) != 2)
        return "";
    if (cert_file == NULL || cert_file[0] == '\0')
        return "; over TLS: did ca_file sign the broker's certificate, and does the broker "
               "require a client certificate (cert_file, key_file)?";
    return "; over TLS: did ca_file sign the broker's certificate, and does the broker trust "
           "the CA that signed cert_file?";
}
