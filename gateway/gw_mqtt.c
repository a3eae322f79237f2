/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#define _DEFAULT_SOURCE /* explicit_bzero */
#include "gw_mqtt.h"

#include <stddef.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "host_clock.h"
#include "host_log.h"
#include "host_mqtt.h"

#define ACKQ 4096
#define ACK_TELL 16 /* PUBACKs waiting that wake the main thread: a quarter of its window */
#define CMDQ 8

struct pub {
    struct gw_mqtt *m;
    int64_t id;
};

struct gw_mqtt {
    MQTTAsync client;
    struct gw_mqtt_cfg cfg;
    /* the client reads these at each reconnect: its own copies, so the
     * caller's configuration may be reloaded or freed at any time */
    struct host_mqtt_auth auth;
    char password[256];
    struct host_mqtt_conn conn;
    MQTTAsync_willOptions will;
    pthread_mutex_t lock;
    int connected, connecting;
    double retry_at, retry_s; /* our own backoff: 1 s doubling to 30 s */
    unsigned generation, attempt; /* the connection made; the last attempt's number */
    char *will_payload;           /* the last attempt's will, ours */
    int64_t acks[ACKQ];
    int nacks;
    char cmd[CMDQ][512];
    int ncmd;
};

/* The next attempt after a failure or a loss: 1 s, doubling, at most 30 s. */
static void schedule_retry(struct gw_mqtt *m)
{
    m->connected = 0;
    m->connecting = 0;
    m->retry_at = host_mono() + m->retry_s;
    m->retry_s = m->retry_s * 2 > 30 ? 30 : m->retry_s * 2;
}

/* paho, loaded at start (host_mqtt.h: the TLS build only for a TLS URI) */
static const struct host_paho *paho;

/* News for the main thread: it sleeps until there is some (gw_wake.h). */
static void tell(const struct gw_mqtt *m)
{
    if (m->cfg.notify != NULL)
        m->cfg.notify();
}

static void on_connected(void *context, MQTTAsync_successData *resp)
{
    struct gw_mqtt *m = context;
    MQTTAsync_responseOptions ro = MQTTAsync_responseOptions_initializer;

    (void)resp;
    pthread_mutex_lock(&m->lock);
    m->connected = 1;
    m->connecting = 0;
    m->retry_s = 1;
    m->generation = m->attempt; /* attempts are one at a time */
    pthread_mutex_unlock(&m->lock);
    host_log(LOG_NOTICE, "mqtt: connected to %s", m->cfg.uri);
    if (m->cfg.command_topic != NULL)
        paho->subscribe(m->client, m->cfg.command_topic, 1, &ro);
    tell(m);
}

static void on_lost(void *context, char *cause)
{
    struct gw_mqtt *m = context;

    pthread_mutex_lock(&m->lock);
    m->retry_s = 1;
    schedule_retry(m);
    pthread_mutex_unlock(&m->lock);
    host_log(LOG_WARNING, "mqtt: connection to %s lost (%s); reconnecting", m->cfg.uri,
             cause ? cause : "no reason given");
    tell(m);
}

static int on_message(void *context, char *topic, int topic_len, MQTTAsync_message *msg)
{
    struct gw_mqtt *m = context;

    (void)topic_len;
    pthread_mutex_lock(&m->lock);
    if (m->ncmd < CMDQ && msg->payloadlen < 511) {
        memcpy(m->cmd[m->ncmd], msg->payload, (size_t)msg->payloadlen);
        m->cmd[m->ncmd][msg->payloadlen] = '\0';
        m->ncmd++;
    } else {
        host_log(LOG_WARNING, "mqtt: command on %s dropped (too long or too many)", topic);
    }
    pthread_mutex_unlock(&m->lock);
    paho->freeMessage(&msg);
    paho->free(topic);
    tell(m);
    return 1;
}

static void on_connect_failure(void *context, MQTTAsync_failureData *resp)
{
    struct gw_mqtt *m = context;
    double in;

    pthread_mutex_lock(&m->lock);
    in = m->retry_s;
    schedule_retry(m);
    pthread_mutex_unlock(&m->lock);
    host_log(LOG_WARNING, "mqtt: cannot connect to %s: %s (again in %.0f s)%s", m->cfg.uri,
             resp && resp->message ? resp->message : paho->strerror(resp ? resp->code : -1), in,
             host_mqtt_connect_hint(m->cfg.uri, m->auth.cert_file, resp ? resp->code : -1));
    tell(m);
}

static void on_pub_ok(void *context, MQTTAsync_successData *resp)
{
    struct pub *p = context;
    struct gw_mqtt *m = p->m;
    int wake;

    (void)resp;
    pthread_mutex_lock(&m->lock);
    if (m->nacks < ACKQ)
        m->acks[m->nacks++] = p->id;
    wake = m->nacks == ACK_TELL;
    pthread_mutex_unlock(&m->lock);
    free(p);
    /* PUBACKs are taken at the next wake-up anyway (a commit, a second):
     * only a batch of them is news, when the in-flight window needs room */
    if (wake)
        tell(m);
}

static void on_pub_fail(void *context, MQTTAsync_failureData *resp)
{
    struct pub *p = context;

    /* the message stays in the outbox and goes again after the reconnect */
    host_log(LOG_DEBUG, "mqtt: message %lld not acknowledged (%d)", (long long)p->id,
             resp ? resp->code : 0);
    tell(p->m);
    free(p);
}

/* The client's strings, every one: the client keeps them for as long as it
 * lives (paho reads them at each reconnect), so it owns copies and the
 * caller's configuration may be reloaded or freed at any time. */
static const char **strings_of(struct gw_mqtt_cfg *c, int i)
{
    const char **f[] = {&c->uri, &c->client_id, &c->will_topic, &c->command_topic};

    return i < (int)(sizeof(f) / sizeof(f[0])) ? f[i] : NULL;
}

static void free_strings(struct gw_mqtt_cfg *c)
{
    const char **s;
    int i;

    for (i = 0; (s = strings_of(c, i)) != NULL; i++) {
        free((void *)*s);
        *s = NULL;
    }
}

static int own_strings(struct gw_mqtt_cfg *c)
{
    const char **s;
    int i, ok = 1;

    for (i = 0; (s = strings_of(c, i)) != NULL; i++) {
        if (!ok)
            *s = NULL; /* still the caller's: not ours to free */
        else if (*s != NULL && (*s = strdup(*s)) == NULL)
            ok = 0;
    }
    if (!ok)
        free_strings(c);
    return ok ? 0 : -1;
}

int gw_mqtt_start(const struct gw_mqtt_cfg *cfg, struct gw_mqtt **ret)
{
    struct gw_mqtt *m = calloc(1, sizeof(*m));
    MQTTAsync_createOptions co = MQTTAsync_createOptions_initializer;
    MQTTAsync_willOptions will = MQTTAsync_willOptions_initializer;
    char err[300];
    int rc;

    if (m == NULL)
        return -1;
    m->cfg = *cfg;
    if (own_strings(&m->cfg) != 0) {
        host_log(LOG_ERR, "mqtt: out of memory");
        free(m);
        return -1;
    }
    if (cfg->auth != NULL)
        m->auth = *cfg->auth;
    snprintf(m->password, sizeof(m->password), "%s", cfg->password ? cfg->password : "");
    m->cfg.auth = NULL; /* the copies only, from here on */
    m->cfg.password = NULL;
    cfg = &m->cfg;
    if ((paho = host_paho_load(cfg->uri, err, sizeof(err))) == NULL) {
        host_log(LOG_ERR, "mqtt: %s", err);
        free_strings(&m->cfg);
        free(m);
        return -1;
    }
    host_log(LOG_INFO, "mqtt: client %s", paho->name);
    pthread_mutex_init(&m->lock, NULL);
    /* The outbox is the persistence: paho's own file store has no fsync and
     * drops in-flight QoS 1 messages on a clean session. */
    co.sendWhileDisconnected = 0;
    rc = paho->createWithOptions(&m->client, cfg->uri, cfg->client_id,
                                     MQTTCLIENT_PERSISTENCE_NONE, NULL, &co);
    if (rc != MQTTASYNC_SUCCESS) {
        host_log(LOG_ERR, "mqtt: %s: %s", cfg->uri, paho->strerror(rc));
        free_strings(&m->cfg);
        pthread_mutex_destroy(&m->lock);
        free(m);
        return -1;
    }
    paho->setCallbacks(m->client, m, on_lost, on_message, NULL);

    host_mqtt_conn_init(&m->conn, cfg->uri, &m->auth, m->password, cfg->keepalive_s);
    m->will = will;
    /* Reconnecting is ours (gw_mqtt_tick): paho's automatic reconnect was seen
     * to wait far longer than its retry interval after a broker restart. */
    m->conn.co.cleansession = 1;
    m->conn.co.automaticReconnect = 0;
    m->conn.co.onSuccess = on_connected;
    m->conn.co.onFailure = on_connect_failure;
    m->conn.co.context = m;
    m->will.topicName = cfg->will_topic;
    m->will.retained = 1;
    m->will.qos = 1;
    m->retry_s = 1;
    m->retry_at = 0;
    *ret = m;
    gw_mqtt_tick(m);
    return 0;
}

double gw_mqtt_next_tick_s(struct gw_mqtt *m)
{
    double left = 1e9;

    pthread_mutex_lock(&m->lock);
    if (!m->connected && !m->connecting)
        left = m->retry_at - host_mono();
    pthread_mutex_unlock(&m->lock);
    return left;
}

void gw_mqtt_tick(struct gw_mqtt *m)
{
    unsigned attempt = 0;
    int go, rc;
    char *will;

    pthread_mutex_lock(&m->lock);
    go = !m->connected && !m->connecting && host_mono() >= m->retry_at;
    if (go) {
        m->connecting = 1;
        attempt = ++m->attempt;
    }
    pthread_mutex_unlock(&m->lock);
    if (!go)
        return;
    /* paho copies the will at connect: the last attempt's may go now */
    will = m->cfg.will != NULL ? m->cfg.will(m->cfg.will_ctx, attempt) : NULL;
    if (will != NULL) {
        free(m->will_payload);
        m->will_payload = will;
    }
    m->will.message = m->will_payload;
    m->conn.co.will = m->will_payload != NULL ? &m->will : NULL;
    rc = paho->connect(m->client, &m->conn.co);
    if (rc != MQTTASYNC_SUCCESS) {
        host_log(LOG_WARNING, "mqtt: connect %s: %s", m->cfg.uri, paho->strerror(rc));
        pthread_mutex_lock(&m->lock);
        schedule_retry(m);
        pthread_mutex_unlock(&m->lock);
    }
}

int gw_mqtt_publish(struct gw_mqtt *m, const char *topic, const char *payload, size_t len, int qos,
                    int retain, int64_t id)
{
    MQTTAsync_responseOptions ro = MQTTAsync_responseOptions_initializer;
    struct pub *p;
    int rc;

    if (!gw_mqtt_connected(m, NULL))
        return -1;
    p = malloc(sizeof(*p));
    if (p == NULL)
        return -1;
    p->m = m;
    p->id = id;
    ro.onSuccess = on_pub_ok;
    ro.onFailure = on_pub_fail;
    ro.context = p;
    rc = paho->send(m->client, topic, (int)len, payload, qos, retain, &ro);
    if (rc != MQTTASYNC_SUCCESS) {
        host_log(LOG_DEBUG, "mqtt: send %s: %s", topic, paho->strerror(rc));
        free(p);
        return -1;
    }
    return 0;
}

int gw_mqtt_acks(struct gw_mqtt *m, int64_t *ids, int max)
{
    int n;

    pthread_mutex_lock(&m->lock);
    n = m->nacks < max ? m->nacks : max;
    memcpy(ids, m->acks, (size_t)n * sizeof(*ids));
    memmove(m->acks, m->acks + n, (size_t)(m->nacks - n) * sizeof(*ids));
    m->nacks -= n;
    pthread_mutex_unlock(&m->lock);
    return n;
}

int gw_mqtt_connected(struct gw_mqtt *m, unsigned *generation)
{
    int c;

    pthread_mutex_lock(&m->lock);
    c = m->connected;
    if (generation != NULL)
        *generation = m->generation;
    pthread_mutex_unlock(&m->lock);
    /* Never call into paho holding our lock: paho calls our callbacks holding
     * its own, and the two orders would deadlock. */
    return c && paho->isConnected(m->client);
}

void gw_mqtt_reconnect(struct gw_mqtt *m)
{
    MQTTAsync_disconnectOptions d = MQTTAsync_disconnectOptions_initializer;

    host_log(LOG_WARNING, "mqtt: no acknowledgement for too long: reconnecting");
    d.timeout = 0;
    paho->disconnect(m->client, &d);
    pthread_mutex_lock(&m->lock);
    m->connected = 0;
    m->connecting = 0;
    m->retry_at = 0;
    pthread_mutex_unlock(&m->lock);
}

int gw_mqtt_command(struct gw_mqtt *m, char *buf, size_t len)
{
    int got = 0;

    pthread_mutex_lock(&m->lock);
    if (m->ncmd > 0) {
        snprintf(buf, len, "%s", m->cmd[0]);
        memmove(m->cmd[0], m->cmd[1], (size_t)(m->ncmd - 1) * sizeof(m->cmd[0]));
        m->ncmd--;
        got = 1;
    }
    pthread_mutex_unlock(&m->lock);
    return got;
}

void gw_mqtt_stop(struct gw_mqtt *m, const char *offline_payload)
{
    MQTTAsync_disconnectOptions d = MQTTAsync_disconnectOptions_initializer;
    int i;

    if (m == NULL)
        return;
    if (gw_mqtt_connected(m, NULL) && offline_payload != NULL) {
        MQTTAsync_responseOptions ro = MQTTAsync_responseOptions_initializer;
        MQTTAsync_token tok;

        if (paho->send(m->client, m->cfg.will_topic, (int)strlen(offline_payload),
                           offline_payload, 1, 1, &ro) == MQTTASYNC_SUCCESS) {
            tok = ro.token;
            paho->waitForCompletion(m->client, tok, 2000);
        }
    }
    d.timeout = 2000;
    paho->disconnect(m->client, &d);
    for (i = 0; i < 40 && paho->isConnected(m->client); i++) {
        struct timespec ts = {0, 50000000};

        nanosleep(&ts, NULL);
    }
    paho->destroy(&m->client);
    pthread_mutex_destroy(&m->lock);
    free_strings(&m->cfg);
    free(m->will_payload);
    explicit_bzero(m->password, sizeof(m->password));
    free(m);
}
