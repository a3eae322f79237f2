/* SPDX-License-Identifier: MIT */
/*
 * The MQTT adapter (host/host_mqtt.c): the client library loaded by the
 * URI's scheme (the plain build for tcp://, as docs/packaging.md says: no
 * libssl for a broker beside the gateway), the connect options every
 * program builds from its [mqtt] keys (docs/gateway.md, Security: TLS
 * verifies the broker against ca_file, a client certificate only when
 * given, a login only when given), and the seam a test uses to give its own
 * client (host_paho_use), through which the gateway's client is driven.
 */
#define _POSIX_C_SOURCE 200809L
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <cmocka.h>

#include "gw_mqtt.h"
#include "host_clock.h"
#include "host_log.h"
#include "host_mqtt.h"

static void test_plain_uri_loads_the_plain_client(void **state)
{
    const struct host_paho *p;
    char err[300] = "";

    (void)state;
    p = host_paho_load("tcp://127.0.0.1:1883", err, sizeof(err));
    if (p == NULL)
        fail_msg("%s", err);
    assert_string_equal(p->name, "libpaho-mqtt3a.so.1");
    assert_non_null(p->connect);
    assert_non_null(p->waitForCompletion);
    /* once per process: a second call gives the same client */
    assert_ptr_equal(host_paho_load("tcp://other:1883", err, sizeof(err)), p);
}

static void test_options_over_tcp(void **state)
{
    struct host_mqtt_auth auth;
    struct host_mqtt_conn c;

    (void)state;
    memset(&auth, 0, sizeof(auth));
    snprintf(auth.username, sizeof(auth.username), "gw1");
    host_mqtt_conn_init(&c, "tcp://broker:1883", &auth, "secret", 30);
    assert_memory_equal(c.co.struct_id, "MQTC", 4); /* paho's initializer */
    assert_int_equal(c.co.keepAliveInterval, 30);
    assert_string_equal(c.co.username, "gw1");
    assert_string_equal(c.co.password, "secret");
    assert_null(c.co.ssl); /* no TLS over tcp:// */
    /* no login given: none sent */
    memset(&auth, 0, sizeof(auth));
    host_mqtt_conn_init(&c, "mqtt://broker", &auth, "", 20);
    assert_null(c.co.username);
    assert_null(c.co.password);
    host_mqtt_conn_init(&c, "tcp://broker", NULL, NULL, 20);
    assert_null(c.co.username);
    assert_null(c.co.ssl);
}

static void test_options_over_tls(void **state)
{
    struct host_mqtt_auth auth;
    struct host_mqtt_conn c;

    (void)state;
    memset(&auth, 0, sizeof(auth));
    snprintf(auth.ca_file, sizeof(auth.ca_file), "/etc/smamid/ca.pem");
    host_mqtt_conn_init(&c, "ssl://broker:8883", &auth, NULL, 30);
    assert_ptr_equal(c.co.ssl, &c.ssl);
    assert_memory_equal(c.ssl.struct_id, "MQTS", 4);
    assert_string_equal(c.ssl.trustStore, "/etc/smamid/ca.pem");
    assert_int_equal(c.ssl.enableServerCertAuth, 1); /* the broker's certificate */
    assert_int_equal(c.ssl.verify, 1);               /* and its name */
    assert_null(c.ssl.keyStore);                     /* no client certificate given */
    assert_null(c.ssl.privateKey);
    snprintf(auth.cert_file, sizeof(auth.cert_file), "/etc/smamid/gw.crt");
    snprintf(auth.key_file, sizeof(auth.key_file), "/etc/smamid/gw.key");
    host_mqtt_conn_init(&c, "mqtts://broker", &auth, NULL, 30);
    assert_string_equal(c.ssl.keyStore, "/etc/smamid/gw.crt");
    assert_string_equal(c.ssl.privateKey, "/etc/smamid/gw.key");
}

/* A client of the test's own: what the gateway asks of it. */
static struct {
    int connects, created;
    char uri[128], will_topic[128], will[256], trust[128];
    int clean, reconnect, will_qos, will_retained, tls;
    void *context;
    void (*on_failure)(void *, MQTTAsync_failureData *);
} seen;

static int fake_create(MQTTAsync *h, const char *uri, const char *id, int type, void *ctx,
                       MQTTAsync_createOptions *o)
{
    (void)id;
    (void)type;
    (void)ctx;
    (void)o;
    snprintf(seen.uri, sizeof(seen.uri), "%s", uri);
    seen.created++;
    *h = &seen;
    return MQTTASYNC_SUCCESS;
}

static int fake_callbacks(MQTTAsync h, void *ctx, MQTTAsync_connectionLost *cl,
                          MQTTAsync_messageArrived *ma, MQTTAsync_deliveryComplete *dc)
{
    (void)h;
    (void)ctx;
    (void)cl;
    (void)ma;
    (void)dc;
    return MQTTASYNC_SUCCESS;
}

static int fake_connect(MQTTAsync h, const MQTTAsync_connectOptions *o)
{
    (void)h;
    seen.connects++;
    seen.clean = o->cleansession;
    seen.reconnect = o->automaticReconnect;
    seen.tls = o->ssl != NULL;
    snprintf(seen.trust, sizeof(seen.trust), "%s",
             o->ssl != NULL && o->ssl->trustStore ? o->ssl->trustStore : "");
    if (o->will != NULL) {
        snprintf(seen.will_topic, sizeof(seen.will_topic), "%s", o->will->topicName);
        snprintf(seen.will, sizeof(seen.will), "%s", o->will->message);
        seen.will_qos = o->will->qos;
        seen.will_retained = o->will->retained;
    }
    seen.context = o->context;
    seen.on_failure = o->onFailure;
    return MQTTASYNC_SUCCESS;
}

static int fake_is_connected(MQTTAsync h)
{
    (void)h;
    return 0;
}

static int fake_disconnect(MQTTAsync h, const MQTTAsync_disconnectOptions *o)
{
    (void)h;
    (void)o;
    return MQTTASYNC_SUCCESS;
}

static void fake_destroy(MQTTAsync *h)
{
    *h = NULL;
}

static const char *fake_strerror(int code)
{
    (void)code;
    return "fake";
}

static char *will_of(void *ctx, unsigned connection)
{
    char buf[64];

    (void)ctx;
    snprintf(buf, sizeof(buf), "{\"online\":false,\"connection\":%u}", connection);
    return strdup(buf);
}

/* The gateway's client through the seam: over TLS it verifies the broker
 * against ca_file; a clean session and its own reconnect; each attempt's
 * will retained at QoS 1 on the status topic, naming its connection; after
 * a failure the next attempt waits 1 s, then 2 s (docs/gateway.md, MQTT). */
static void test_gateway_client_through_the_seam(void **state)
{
    static struct host_paho fake;
    struct host_mqtt_auth auth;
    struct gw_mqtt_cfg cfg;
    struct gw_mqtt *m = NULL;
    MQTTAsync_failureData fail;
    double wait, t0;

    (void)state;
    memset(&fake, 0, sizeof(fake));
    fake.name = "the test's";
    fake.createWithOptions = fake_create;
    fake.setCallbacks = fake_callbacks;
    fake.connect = fake_connect;
    fake.isConnected = fake_is_connected;
    fake.disconnect = fake_disconnect;
    fake.destroy = fake_destroy;
    fake.strerror = fake_strerror;
    host_paho_use(&fake);

    memset(&auth, 0, sizeof(auth));
    snprintf(auth.ca_file, sizeof(auth.ca_file), "/etc/smamid/ca.pem");
    memset(&cfg, 0, sizeof(cfg));
    cfg.uri = "ssl://broker:8883";
    cfg.client_id = "smamid-s1-gw1";
    cfg.auth = &auth;
    cfg.keepalive_s = 30;
    cfg.will_topic = "smamid/v1/s1/gw/gw1/status";
    cfg.will = will_of;
    assert_int_equal(gw_mqtt_start(&cfg, &m), 0);
    memset(&auth, 0, sizeof(auth)); /* the client keeps its own copies */
    assert_int_equal(seen.created, 1);
    assert_string_equal(seen.uri, "ssl://broker:8883");
    assert_int_equal(seen.connects, 1); /* the first attempt at once */
    assert_int_equal(seen.tls, 1);
    assert_string_equal(seen.trust, "/etc/smamid/ca.pem");
    assert_int_equal(seen.clean, 1);
    assert_int_equal(seen.reconnect, 0);
    assert_string_equal(seen.will_topic, "smamid/v1/s1/gw/gw1/status");
    assert_string_equal(seen.will, "{\"online\":false,\"connection\":1}");
    assert_int_equal(seen.will_qos, 1);
    assert_int_equal(seen.will_retained, 1);

    memset(&fail, 0, sizeof(fail));
    fail.code = -1;
    /* the retry is due 1 s after the failure, which came between t0 and
     * the reading: the wait is within that span of 1 s, whatever the pace */
    t0 = host_mono();
    seen.on_failure(seen.context, &fail);
    wait = gw_mqtt_next_tick_s(m);
    assert_true(wait <= 1.0 && wait >= 1.0 - (host_mono() - t0));
    gw_mqtt_tick(m);
    if (host_mono() - t0 < 1.0) /* the tick came before the retry was due: none */
        assert_int_equal(seen.connects, 1);
    {
        struct timespec ts = {1, 50000000};

        nanosleep(&ts, NULL);
    }
    gw_mqtt_tick(m);
    assert_int_equal(seen.connects, 2);
    assert_string_equal(seen.will, "{\"online\":false,\"connection\":2}");
    t0 = host_mono();
    seen.on_failure(seen.context, &fail);
    wait = gw_mqtt_next_tick_s(m);
    assert_true(wait <= 2.0 && wait >= 2.0 - (host_mono() - t0)); /* doubled */
    gw_mqtt_stop(m, NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_plain_uri_loads_the_plain_client),
        cmocka_unit_test(test_options_over_tcp),
        cmocka_unit_test(test_options_over_tls),
        cmocka_unit_test(test_gateway_client_through_the_seam),
    };

    host_log_open("test", 0, LOG_ERR);
    return cmocka_run_group_tests(tests, NULL, NULL);
}
