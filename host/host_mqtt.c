/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "host_mqtt.h"

#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>

static struct host_paho loaded;
static const struct host_paho *table;
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;

void host_paho_use(const struct host_paho *t)
{
    pthread_mutex_lock(&lock);
    table = t;
    pthread_mutex_unlock(&lock);
}

static int load(const char *so, char *err, size_t n)
{
    static const struct {
        const char *name;
        size_t off;
    } fns[] = {
#define FN(f) {"MQTTAsync_" #f, offsetof(struct host_paho, f)}
        FN(connect),     FN(create),        FN(createWithOptions), FN(destroy),
        FN(disconnect),  FN(free),          FN(freeMessage),       FN(isConnected),
        FN(send),        FN(sendMessage),   FN(setCallbacks),      FN(setConnected),
        FN(strerror),    FN(subscribe),     FN(subscribeMany),     FN(waitForCompletion),
#undef FN
    };
    void *lib = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    size_t i;

    if (lib == NULL) {
        snprintf(err, n, "cannot load %s (libpaho-mqtt1.3): %s", so, dlerror());
        return -1;
    }
    for (i = 0; i < sizeof(fns) / sizeof(fns[0]); i++) {
        void *f = dlsym(lib, fns[i].name);

        if (f == NULL) {
            snprintf(err, n, "%s has no %s", so, fns[i].name);
            dlclose(lib);
            return -1;
        }
        /* POSIX: a function's address through void * (dlsym's own idiom) */
        memcpy((char *)&loaded + fns[i].off, &f, sizeof(f));
    }
    loaded.name = so;
    return 0;
}

const struct host_paho *host_paho_load(const char *uri, char *err, size_t n)
{
    const struct host_paho *t;

    pthread_mutex_lock(&lock);
    if (table == NULL &&
        load(host_mqtt_uri_scheme(uri) == 2 ? "libpaho-mqtt3as.so.1" : "libpaho-mqtt3a.so.1", err,
             n) == 0)
        table = &loaded;
    t = table;
    pthread_mutex_unlock(&lock);
    return t;
}

void host_mqtt_conn_init(struct host_mqtt_conn *c, const char *uri,
                         const struct host_mqtt_auth *auth, const char *password, int keepalive_s)
{
    const MQTTAsync_connectOptions co = MQTTAsync_connectOptions_initializer;
    const MQTTAsync_SSLOptions ssl = MQTTAsync_SSLOptions_initializer;

    c->co = co;
    c->ssl = ssl;
    c->co.keepAliveInterval = keepalive_s;
    c->co.connectTimeout = 10;
    if (auth != NULL && auth->username[0] != '\0')
        c->co.username = auth->username;
    c->co.password = password != NULL && password[0] != '\0' ? password : NULL;
    if (host_mqtt_uri_scheme(uri) == 2) {
        /* the broker's certificate verified against ca_file, its name too */
        c->ssl.trustStore = auth != NULL && auth->ca_file[0] ? auth->ca_file : NULL;
        c->ssl.keyStore = auth != NULL && auth->cert_file[0] ? auth->cert_file : NULL;
        c->ssl.privateKey = auth != NULL && auth->key_file[0] ? auth->key_file : NULL;
        c->ssl.enableServerCertAuth = 1;
        c->ssl.verify = 1;
        c->co.ssl = &c->ssl;
    }
}
