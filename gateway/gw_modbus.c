/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "gw_modbus.h"

#include <errno.h>
#include <modbus.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

struct gw_port {
    modbus_t *ctx;
    int frame_delay_ms;
};

struct gw_port *gw_port_open(const struct gw_bus_cfg *b, char *err, size_t errlen)
{
    struct gw_port *p = calloc(1, sizeof(*p));

    if (p == NULL) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    p->ctx = modbus_new_rtu(b->device, b->baud, b->parity, 8, b->stop_bits);
    if (p->ctx == NULL) {
        snprintf(err, errlen, "%s: %s", b->device, modbus_strerror(errno));
        free(p);
        return NULL;
    }
    if (modbus_connect(p->ctx) != 0) {
        snprintf(err, errlen, "%s: %s%s", b->device, modbus_strerror(errno),
                 errno == EACCES ? " (join the dialout group)" : "");
        modbus_free(p->ctx);
        free(p);
        return NULL;
    }
    if (b->rs485 && modbus_rtu_set_serial_mode(p->ctx, MODBUS_RTU_RS485) != 0) {
        snprintf(err, errlen, "%s: RS485 mode: %s", b->device, modbus_strerror(errno));
        gw_port_close(p);
        return NULL;
    }
    /* what arrived before we opened (a reply to another master, noise at
     * plug-in) is not the answer to our first request */
    modbus_flush(p->ctx);
    modbus_set_response_timeout(p->ctx, (uint32_t)(b->response_timeout_ms / 1000),
                                (uint32_t)(b->response_timeout_ms % 1000) * 1000);
    p->frame_delay_ms = b->frame_delay_ms;
    return p;
}

void gw_port_close(struct gw_port *p)
{
    if (p == NULL)
        return;
    modbus_close(p->ctx);
    modbus_free(p->ctx);
    free(p);
}

/* What a libmodbus call that did not do its n registers means. */
static enum gw_io_result outcome(struct gw_port *p, int rc, int n, int *detail)
{
    *detail = errno;
    if (rc == n)
        return GW_IO_OK;
    if (rc >= 0) {
        /* a reply of the wrong length may be another's, late: what follows it
         * is dropped too, so the next request does not read its tail */
        modbus_flush(p->ctx);
        return GW_IO_PROTOCOL;
    }
    /* after any error, drop what may still arrive so the next reply is not misread */
    modbus_flush(p->ctx);
    if (errno == ETIMEDOUT)
        return GW_IO_TIMEOUT;
    if (errno == EMBBADCRC)
        return GW_IO_CRC;
    if (errno > MODBUS_ENOBASE && errno < MODBUS_ENOBASE + MODBUS_EXCEPTION_MAX) {
        *detail = errno - MODBUS_ENOBASE;
        return GW_IO_EXCEPTION;
    }
    if (errno == EMBBADSLAVE || errno == EMBBADDATA || errno == EMBMDATA || errno == EMBBADEXC ||
        errno == EMBUNKEXC)
        return GW_IO_PROTOCOL;
    return GW_IO_PORT;
}

static void before_request(struct gw_port *p, int address)
{
    if (p->frame_delay_ms > 0) {
        /* tv_nsec must stay under 10^9: 1000 ms is one second, not none */
        struct timespec ts = {p->frame_delay_ms / 1000,
                              (long)(p->frame_delay_ms % 1000) * 1000000L};

        nanosleep(&ts, NULL);
    }
    modbus_set_slave(p->ctx, address);
}

enum gw_io_result gw_port_read_input(struct gw_port *p, int address, int start, int n,
                                     uint16_t *regs, int *detail)
{
    before_request(p, address);
    return outcome(p, modbus_read_input_registers(p->ctx, start, n, regs), n, detail);
}

enum gw_io_result gw_port_read_holding(struct gw_port *p, int address, int start, int n,
                                       uint16_t *regs, int *detail)
{
    before_request(p, address);
    return outcome(p, modbus_read_registers(p->ctx, start, n, regs), n, detail);
}

enum gw_io_result gw_port_write_holding(struct gw_port *p, int address, int start, int n,
                                        const uint16_t *regs, int *detail)
{
    before_request(p, address);
    return outcome(p, modbus_write_registers(p->ctx, start, n, regs), n, detail);
}

void gw_port_set_timeout_ms(struct gw_port *p, int ms)
{
    modbus_set_response_timeout(p->ctx, (uint32_t)(ms / 1000), (uint32_t)(ms % 1000) * 1000);
}

int gw_wire_ms(int baud, int nregs)
{
    /* a read request is 8 bytes; its reply 5 + 2n */
    long bits = (8L + 5 + 2L * nregs) * 11;

    return (int)((bits * 1000 + baud - 1) / baud);
}

const char *gw_io_name(enum gw_io_result r)
{
    static const char *const n[] = {"ok", "timeout", "bad CRC", "exception", "protocol error",
                                    "port error"};

    return n[r];
}
