/* SPDX-License-Identifier: MIT */
/*
 * smamid-watch: a subscriber that prints each tilt as it arrives (unit,
 * angle in gon, change since the baseline, uncertainty) and each alarm event.
 *   smamid-watch [-u tcp://127.0.0.1:1883] [-s SITE]
 */
#define _POSIX_C_SOURCE 200809L
#include <cjson/cJSON.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "host_mqtt.h"
#include "host_opt.h"
#include "host_signal.h"

/* The client, given to paho's callbacks. */
struct watch {
    const struct host_paho *paho;
    MQTTAsync client;
};

static volatile sig_atomic_t stop;
static char tilt_filter[256], alarm_filter[256];

static void on_signal(int sig)
{
    (void)sig;
    stop = 1;
}

static double num(const cJSON *o, const char *a, const char *b)
{
    const cJSON *x = cJSON_GetObjectItemCaseSensitive(o, a);

    if (b != NULL)
        x = cJSON_GetObjectItemCaseSensitive(x, b);
    return cJSON_IsNumber(x) ? x->valuedouble : 0.0 / 0.0;
}

static const char *str(const cJSON *o, const char *a, const char *b)
{
    const cJSON *x = cJSON_GetObjectItemCaseSensitive(o, a);

    if (b != NULL)
        x = cJSON_GetObjectItemCaseSensitive(x, b);
    return cJSON_IsString(x) ? x->valuestring : "?";
}

static void print_alarm(const cJSON *o)
{
    const cJSON *value = cJSON_GetObjectItemCaseSensitive(o, "value");

    printf("%s  %-10s ALARM %-5s %-12s %s -> %s", str(o, "time", NULL), str(o, "unit", NULL),
           str(o, "kind", NULL), str(o, "quantity", NULL), str(o, "from", "name"),
           str(o, "to", "name"));
    if (cJSON_IsNumber(value))
        printf("  (%.4f %s, threshold %.4f)", value->valuedouble, str(o, "units", NULL),
               num(o, "threshold", NULL));
    printf("\n");
}

static int on_message(void *ctx, char *topic, int topic_len, MQTTAsync_message *m)
{
    cJSON *o = cJSON_ParseWithLength(m->payload, (size_t)m->payloadlen);
    const cJSON *unit = cJSON_GetObjectItemCaseSensitive(o, "unit");
    const cJSON *method = cJSON_GetObjectItemCaseSensitive(o, "method");
    const cJSON *time = cJSON_GetObjectItemCaseSensitive(o, "time");
    size_t tl = strlen(topic);
    const struct watch *w = ctx;

    (void)topic_len;
    if (cJSON_IsString(unit) && tl > 12 && strcmp(topic + tl - 12, "/alarm/event") == 0) {
        print_alarm(o);
        fflush(stdout);
    } else if (cJSON_IsString(unit)) {
        printf("%s  %-10s seq %6.0f  %-8s angle %9.4f gon  change %+8.4f gon  ± %.4f gon\n",
               cJSON_IsString(time) ? time->valuestring : "?", unit->valuestring,
               num(o, "seq", NULL), cJSON_IsString(method) ? method->valuestring : "?",
               num(o, "angle", "gon"), num(o, "change", "gon"), num(o, "change", "sigma_gon"));
        fflush(stdout);
    }
    cJSON_Delete(o);
    w->paho->freeMessage(&m);
    w->paho->free(topic);
    return 1;
}

static void on_connected(void *ctx, char *cause)
{
    const struct watch *w = ctx;
    MQTTAsync_responseOptions ro = MQTTAsync_responseOptions_initializer;
    char *const filters[2] = {tilt_filter, alarm_filter};
    int qos[2] = {1, 1};

    (void)cause;
    w->paho->subscribeMany(w->client, 2, filters, qos, &ro);
}

static const struct host_opt opts[] = {
    {'u', "uri", "URI", "the broker (default tcp://127.0.0.1:1883)"},
    {'s', "site", "SITE", "only this site's units (default: every site)"},
    HOST_OPT_HELP,
    HOST_OPT_END};

int main(int argc, char **argv)
{
    static struct host_getopt g;
    const char *uri = "tcp://127.0.0.1:1883", *site = "+";
    static struct watch w;
    static struct host_mqtt_conn conn; /* read again at each reconnect */
    char id[64], err[300];
    int c;

    while ((c = host_getopt(&g, opts, argc, argv)) != -1) {
        FILE *f = c == 'h' ? stdout : stderr;

        if (c == 'u') {
            uri = optarg;
        } else if (c == 's') {
            site = optarg;
        } else {
            host_usage(f,
                       "usage: smamid-watch [-u URI] [-s SITE]\n"
                       "Prints each tilt and each alarm event as it arrives.\n\n",
                       opts, NULL);
            return c == 'h' ? 0 : 2;
        }
    }
    snprintf(tilt_filter, sizeof(tilt_filter), "smamid/v1/%s/+/tilt", site);
    snprintf(alarm_filter, sizeof(alarm_filter), "smamid/v1/%s/+/alarm/event", site);
    snprintf(id, sizeof(id), "smamid-watch-%ld", (long)time(NULL));
    if ((w.paho = host_paho_load(uri, err, sizeof(err))) == NULL) {
        fprintf(stderr, "smamid-watch: %s\n", err);
        return 1;
    }
    if (w.paho->create(&w.client, uri, id, MQTTCLIENT_PERSISTENCE_NONE, NULL) !=
        MQTTASYNC_SUCCESS) {
        fprintf(stderr, "smamid-watch: %s: not a broker's URI\n", uri);
        return 1;
    }
    w.paho->setCallbacks(w.client, &w, NULL, on_message, NULL);
    w.paho->setConnected(w.client, &w, on_connected);
    /* no login; over ssl:// the broker's certificate is verified against
     * the system's CAs */
    host_mqtt_conn_init(&conn, uri, NULL, NULL, 20);
    conn.co.automaticReconnect = 1;
    if (w.paho->connect(w.client, &conn.co) != MQTTASYNC_SUCCESS) {
        fprintf(stderr, "smamid-watch: cannot connect to %s\n", uri);
        return 1;
    }
    {
        static const int sigs[] = {SIGINT, SIGTERM, 0};

        host_catch_signals(on_signal, sigs);
    }
    while (!stop) {
        struct timespec ts = {0, 100000000};

        nanosleep(&ts, NULL);
    }
    w.paho->destroy(&w.client);
    return 0;
}
