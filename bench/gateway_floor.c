/* SPDX-License-Identifier: MIT */
/* What the gateway's work costs at the least on this machine, each part
 * alone (scripts/bench-gateway prints it beside the gateway's figure):
 *
 *   smamid-gateway-floor modbus DEVICE BAUD UNITS SECONDS
 *       every second, the gateway's one request per unit (the window block)
 *       through the gateway's own port code, and nothing else;
 *   smamid-gateway-floor mqtt HOST PORT RATE SECONDS
 *       RATE messages a second of a result's size at QoS 1 through paho's
 *       asynchronous client, as the gateway publishes them, in one burst a
 *       second, each waited for until its PUBACK, and nothing else.
 *   smamid-gateway-floor libraries HOST PORT DIR
 *       the libraries the gateway links, each used once as the gateway uses
 *       it (an SQLite file in WAL mode with one committed row, a cJSON
 *       message, a Modbus RTU context, one QoS 1 message through paho), then
 *       the process's RSS: what they map before the gateway holds anything.
 *
 * The first two print the CPU of the whole process (every thread, user +
 * system, getrusage) over the run as % of one core. Their sum is a floor
 * under the gateway's CPU: no store, no calibration, no JSON, no alarms. */
#define _POSIX_C_SOURCE 200809L
#include <cjson/cJSON.h>
#include <modbus.h>
#include <sqlite3.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#include "host_clock.h"
#include "host_modbus.h"
#include "host_mqtt.h"
#include "smamid/regmap.h"

static double cpu_s(void)
{
    struct rusage ru;

    getrusage(RUSAGE_SELF, &ru);
    return (double)ru.ru_utime.tv_sec + (double)ru.ru_utime.tv_usec / 1e6 +
           (double)ru.ru_stime.tv_sec + (double)ru.ru_stime.tv_usec / 1e6;
}

static void sleep_until(double t)
{
    double left = t - host_mono();

    if (left > 0) {
        struct timespec ts = {(time_t)left, (long)((left - (double)(time_t)left) * 1e9)};

        nanosleep(&ts, NULL);
    }
}

static void report(const char *what, double c0, double t0, long done, long asked)
{
    double c = cpu_s() - c0, t = host_mono() - t0;

    printf("floor_%s_cpu_percent_of_one_core: %.3f (%ld of %ld done in %.0f s)\n", what,
           100 * c / t, done, asked, t);
}

static int modbus_floor(const char *dev, int baud, int units, int seconds)
{
    struct host_bus_cfg b;
    struct host_port *p;
    char err[256];
    uint16_t regs[SMAMID_IREG_WINDOW_COUNT];
    long ok = 0, asked = 0;
    double c0, t0, next;
    int s, a, detail;

    host_bus_defaults(&b, "floor");
    snprintf(b.device, sizeof(b.device), "%s", dev);
    b.baud = baud;
    b.parity = 'N';
    b.stop_bits = 2;
    p = host_port_open(&b, err, sizeof(err));
    if (p == NULL) {
        fprintf(stderr, "smamid-gateway-floor: %s\n", err);
        return 1;
    }
    c0 = cpu_s();
    t0 = next = host_mono();
    for (s = 0; s < seconds; s++) {
        for (a = 1; a <= units; a++, asked++)
            ok += host_port_read_input(p, a, SMAMID_IREG_WINDOW, SMAMID_IREG_WINDOW_COUNT, regs,
                                       &detail) == HOST_IO_OK;
        next += 1;
        sleep_until(next);
    }
    report("modbus", c0, t0, ok, asked);
    host_port_close(p);
    return ok == asked ? 0 : 1;
}

static atomic_long acked;
/* the gateway's client, loaded as it loads it (host_mqtt.h) */
static const struct host_paho *paho;

static void on_delivered(void *ctx, MQTTAsync_token token)
{
    (void)ctx;
    (void)token;
    atomic_fetch_add(&acked, 1);
}

static int on_arrived(void *ctx, char *topic, int len, MQTTAsync_message *m)
{
    (void)ctx;
    (void)len;
    paho->freeMessage(&m);
    paho->free(topic);
    return 1;
}

static int mqtt_connect(MQTTAsync *c, const char *host, const char *port)
{
    MQTTAsync_connectOptions co = MQTTAsync_connectOptions_initializer;
    char uri[256], err[300];
    int i;

    snprintf(uri, sizeof(uri), "tcp://%s:%s", host, port);
    if (paho == NULL && (paho = host_paho_load(uri, err, sizeof(err))) == NULL) {
        fprintf(stderr, "smamid-gateway-floor: %s\n", err);
        return -1;
    }
    if (paho->create(c, uri, "smamid-floor", MQTTCLIENT_PERSISTENCE_NONE, NULL) !=
            MQTTASYNC_SUCCESS ||
        paho->setCallbacks(*c, NULL, NULL, on_arrived, on_delivered) != MQTTASYNC_SUCCESS)
        return -1;
    co.keepAliveInterval = 30;
    co.cleansession = 1;
    if (paho->connect(*c, &co) != MQTTASYNC_SUCCESS)
        return -1;
    for (i = 0; i < 100 && !paho->isConnected(*c); i++)
        sleep_until(host_mono() + 0.05);
    if (!paho->isConnected(*c)) {
        fprintf(stderr, "smamid-gateway-floor: no connection to %s\n", uri);
        return -1;
    }
    return 0;
}

/* Wait (5 s at most) until n messages have had their PUBACK. */
static long wait_acked(long n)
{
    double end = host_mono() + 5;

    while (atomic_load(&acked) < n && host_mono() < end)
        sleep_until(host_mono() + 0.01);
    return atomic_load(&acked);
}

static int mqtt_floor(const char *host, const char *port, int rate, int seconds)
{
    MQTTAsync c;
    char payload[700];
    long sent = 0, i;
    double c0, t0, next;

    /* a result's size (a tilt message is about 680 bytes) */
    memset(payload, 'x', sizeof(payload));
    if (mqtt_connect(&c, host, port) != 0)
        return 1;
    c0 = cpu_s();
    t0 = next = host_mono();
    /* a second's messages at once, the cheapest way to hand them to paho
     * (its threads wake once for the lot): the gateway's own bursts, one per
     * commit, are smaller */
    for (i = 0; i < seconds; i++) {
        int k;

        for (k = 0; k < rate; k++) {
            MQTTAsync_responseOptions ro = MQTTAsync_responseOptions_initializer;

            if (paho->send(c, "smamid/v1/floor/gw/u/tilt", (int)sizeof(payload), payload, 1, 0,
                               &ro) == MQTTASYNC_SUCCESS)
                sent++;
        }
        next += 1;
        sleep_until(next);
    }
    report("mqtt", c0, t0, wait_acked(sent), (long)seconds * rate);
    paho->disconnect(c, NULL);
    paho->destroy(&c);
    return atomic_load(&acked) == sent ? 0 : 1;
}

static void print_rss(void)
{
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];

    while (f != NULL && fgets(line, sizeof(line), f) != NULL)
        if (strncmp(line, "VmRSS:", 6) == 0 || strncmp(line, "RssAnon:", 8) == 0 ||
            strncmp(line, "RssFile:", 8) == 0)
            printf("floor_libraries_%.*s_kib: %ld\n", (int)(strchr(line, ':') - line), line,
                   strtol(strchr(line, ':') + 1, NULL, 10));
    if (f != NULL)
        fclose(f);
}

static int libraries_floor(const char *host, const char *port, const char *dir)
{
    MQTTAsync_responseOptions ro = MQTTAsync_responseOptions_initializer;
    char path[512], *text;
    sqlite3 *db;
    cJSON *o = cJSON_CreateObject();
    modbus_t *mb = modbus_new_rtu("/dev/null", 115200, 'N', 8, 2);
    MQTTAsync c = NULL;
    int ok;

    snprintf(path, sizeof(path), "%s/floor.sqlite", dir);
    ok = sqlite3_open(path, &db) == SQLITE_OK &&
         sqlite3_exec(db,
                      "PRAGMA journal_mode=WAL; PRAGMA synchronous=FULL;"
                      "CREATE TABLE IF NOT EXISTS m (id INTEGER PRIMARY KEY, body TEXT);"
                      "BEGIN; INSERT INTO m (body) VALUES ('x'); COMMIT;",
                      NULL, NULL, NULL) == SQLITE_OK;
    cJSON_AddNumberToObject(o, "seq", 1);
    text = cJSON_PrintUnformatted(o);
    ok = ok && text != NULL && mb != NULL && mqtt_connect(&c, host, port) == 0 &&
         paho->send(c, "smamid/v1/floor/gw/u/tilt", (int)strlen(text), text, 1, 0, &ro) ==
             MQTTASYNC_SUCCESS &&
         wait_acked(1) == 1;
    if (ok)
        print_rss();
    else
        fprintf(stderr, "smamid-gateway-floor: a library failed (%s)\n", sqlite3_errmsg(db));
    if (ok) {
        paho->disconnect(c, NULL);
        paho->destroy(&c);
    }
    cJSON_free(text);
    cJSON_Delete(o);
    if (mb != NULL)
        modbus_free(mb);
    sqlite3_close(db);
    return ok ? 0 : 1;
}

int main(int argc, char **argv)
{
    if (argc == 6 && strcmp(argv[1], "modbus") == 0)
        return modbus_floor(argv[2], atoi(argv[3]), atoi(argv[4]), atoi(argv[5]));
    if (argc == 6 && strcmp(argv[1], "mqtt") == 0)
        return mqtt_floor(argv[2], argv[3], atoi(argv[4]), atoi(argv[5]));
    if (argc == 5 && strcmp(argv[1], "libraries") == 0)
        return libraries_floor(argv[2], argv[3], argv[4]);
    fprintf(stderr, "usage: smamid-gateway-floor modbus DEVICE BAUD UNITS SECONDS\n"
                    "       smamid-gateway-floor mqtt HOST PORT RATE SECONDS\n"
                    "       smamid-gateway-floor libraries HOST PORT DIR\n");
    return 2;
}
