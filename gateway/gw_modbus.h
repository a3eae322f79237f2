/* SPDX-License-Identifier: MIT */
/* libmodbus behind one small interface; its errors translated here. */
#ifndef GW_MODBUS_H
#define GW_MODBUS_H

#include <stdint.h>

#include "gw_config.h"

struct gw_port;

enum gw_io_result {
    GW_IO_OK = 0,
    GW_IO_TIMEOUT,   /* no reply */
    GW_IO_CRC,       /* a garbled reply */
    GW_IO_EXCEPTION, /* a Modbus exception */
    GW_IO_PROTOCOL,  /* a reply that makes no sense (wrong address, length) */
    GW_IO_INCOMPLETE, /* part of a reply by the deadline (a unit dripping, a cut frame) */
    GW_IO_PORT       /* the port itself failed (an unplugged adapter): reopen it */
};

/* What the last exchange saw on the line, for putting the line time a
 * misbehaving unit costs where it belongs. */
struct gw_io_info {
    int other;          /* the address of a whole, good frame from another unit, else -1 */
    unsigned stray;     /* bytes that broke the silence before the request, dropped */
    int stray_after;    /* the address asked before them, whose reply they trail, or -1 */
    double stray_s;     /* the time they kept the line busy, s */
    unsigned got, want; /* bytes of the reply received and expected */
    unsigned dropped;   /* bytes dropped after a failure, waiting for the line to fall quiet */
    double line_s;      /* from the request to a quiet line again, s */
    double allowed_s;   /* the deadline: what a unit that does not answer costs, s */
};

struct gw_port *gw_port_open(const struct gw_bus_cfg *b, char *err, size_t errlen);
void gw_port_close(struct gw_port *p);
/* Read n input registers of a unit; *detail gets the exception code or errno. */
enum gw_io_result gw_port_read_input(struct gw_port *p, int address, int start, int n,
                                     uint16_t *regs, int *detail);
/* Write n holding registers (function 16). */
enum gw_io_result gw_port_write_holding(struct gw_port *p, int address, int start, int n,
                                        const uint16_t *regs, int *detail);
/* Read n holding registers (function 03). */
enum gw_io_result gw_port_read_holding(struct gw_port *p, int address, int start, int n,
                                       uint16_t *regs, int *detail);
const char *gw_io_name(enum gw_io_result r);
/* What a reply of len bytes (maybe cut short) to request req (address,
 * function 3, 4 or 16, ...) says; the nregs registers into regs on success
 * (function 3, 4); *other the address of a whole, good frame from another
 * unit, else -1. No I/O: the part of the poll path the fuzzer feeds. */
enum gw_io_result gw_reply_check(const uint8_t *req, int nregs, const uint8_t *rsp, int len,
                                 uint16_t *regs, int *detail, int *other);
/* What the last request of this port saw (valid until the next request). */
const struct gw_io_info *gw_port_info(const struct gw_port *p);

#endif
