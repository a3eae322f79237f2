/* SPDX-License-Identifier: MIT */
/* libmodbus behind one small interface; its errors translated here. */
#ifndef HOST_MODBUS_H
#define HOST_MODBUS_H

#include <stddef.h>
#include <stdint.h>

/* One RS485 line as the gateway's config and the field tool's options give it. */
#define HOST_BUS_NAME_MAX 32
#define HOST_BUS_PATH_MAX 256

struct host_bus_cfg {
    char name[HOST_BUS_NAME_MAX];
    char device[HOST_BUS_PATH_MAX];
    int baud;
    char parity; /* 'N', 'E', 'O' */
    int stop_bits;
    int rs485;
    int response_timeout_ms;
    int frame_delay_ms;
    int line; /* where the config gave it, for errors; 0 */
};

/* The units' factory setting, 19200 8E1, a 300 ms reply timeout and 2 ms of
 * silence before each request (at least 3.5 characters are kept anyway; the
 * Modbus serial-line spec fixes 1.75 ms above 19200 baud, and some adapters
 * need a little more to turn the line around). name may be NULL. */
void host_bus_defaults(struct host_bus_cfg *b, const char *name);

/* The serial line's settings as the gateway's config, the field tool and the
 * simulator all take them, one parser each: a standard baud rate (what
 * termios and USB adapters know, 1200 to 921600), and a parity E, O or N
 * (or even, odd, none). 0, or -1 for a bad value. */
#define HOST_BAUDS_ALLOWED                                                                         \
    "1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800 or 921600"
int host_parse_baud(const char *s, int *ret_baud);
#define HOST_PARITY_ALLOWED "none, even or odd (N, E or O)"
int host_parse_parity(const char *s, char *ret_parity);

struct host_port;

enum host_io_result {
    HOST_IO_OK = 0,
    HOST_IO_TIMEOUT,    /* no reply */
    HOST_IO_CRC,        /* a garbled reply */
    HOST_IO_EXCEPTION,  /* a Modbus exception */
    HOST_IO_PROTOCOL,   /* a reply that makes no sense (wrong address, length) */
    HOST_IO_INCOMPLETE, /* part of a reply by the deadline (a unit dripping, a cut frame) */
    HOST_IO_PORT,       /* the port itself failed (an unplugged adapter): reopen it */
    /* the line's, not this unit's: it never fell quiet (not sent), or the
     * reply was another unit's, begun late (info.talker, info.stray_after) */
    HOST_IO_BUSY
};

/* What the last exchange saw on the line, for putting the line time a
 * misbehaving unit costs where it belongs. */
struct host_io_info {
    int other;          /* the address of a whole, good frame from another unit, else -1 */
    unsigned stray;     /* bytes that broke the silence before the request, dropped */
    int stray_after;    /* the address asked before them, whose reply they trail, or -1 */
    double stray_s;     /* the time they kept the line busy, s */
    unsigned got, want; /* bytes of the reply received and expected */
    unsigned dropped;   /* bytes dropped after a failure, waiting for the line to fall quiet */
    double line_s;      /* from the request to a quiet line again, s */
    /* a unit whose reply stopped short and that may still be talking (it
     * drips: a byte every few hundred ms), to whom the bytes before this
     * request belong; -1 none */
    int talker;
    double allowed_s;   /* the deadline: what a unit that does not answer costs, s */
};

struct host_port *host_port_open(const struct host_bus_cfg *b, char *err, size_t errlen);
void host_port_close(struct host_port *p);
/* Read n input registers of a unit; *detail gets the exception code or errno. */
enum host_io_result host_port_read_input(struct host_port *p, int address, int start, int n,
                                         uint16_t *regs, int *detail);
/* Write n holding registers (function 16). */
enum host_io_result host_port_write_holding(struct host_port *p, int address, int start, int n,
                                            const uint16_t *regs, int *detail);
const char *host_io_name(enum host_io_result r);
/* What a reply of len bytes (maybe cut short) to request req (address,
 * function 3, 4 or 16, ...) says; the nregs registers into regs on success
 * (function 3, 4); *other the address of a whole, good frame from another
 * unit, else -1. No I/O: the part of the poll path the fuzzer feeds. */
enum host_io_result host_reply_check(const uint8_t *req, int nregs, const uint8_t *rsp, int len,
                                     uint16_t *regs, int *detail, int *other);
/* What the last request of this port saw (valid until the next request). */
const struct host_io_info *host_port_info(const struct host_port *p);

#endif
