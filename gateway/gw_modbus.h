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
    GW_IO_PORT       /* the port itself failed (an unplugged adapter): reopen it */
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
/* The reply timeout from now on, ms. */
void gw_port_set_timeout_ms(struct gw_port *p, int ms);
/* The time a request and its reply of n registers take on the wire at baud
 * (11 bits a character in 8E1, 8O1 and 8N2), ms, rounded up. */
int gw_wire_ms(int baud, int nregs);

#endif
