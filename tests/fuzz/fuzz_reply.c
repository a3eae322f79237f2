/* SPDX-License-Identifier: MIT */
/* The poll path fed hostile replies: whatever bytes a unit (or noise) puts on
 * the line, the reply check must not crash or read past them, a reply it
 * accepts must be a whole, good frame from the unit asked, and a window it
 * yields goes through the decoder, the plausibility check and the σ as in
 * gw_poll.c. The first byte picks the request (window, identity or ring
 * read, or a write), the rest is the reply. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gw_poll.h"
#include "host_window.h"
#include "host_modbus.h"
#include "smamid/smamid.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const struct {
        uint8_t fn;
        uint16_t start, n;
    } asks[] = {{4, SMAMID_IREG_WINDOW, SMAMID_IREG_WINDOW_COUNT},
                {4, SMAMID_IREG_IDENTITY, SMAMID_IREG_IDENTITY_COUNT},
                {4, SMAMID_IREG_RING, SMAMID_IREG_RING_COUNT},
                {16, SMAMID_HREG_CONFIG, 2}};
    uint16_t regs[SMAMID_IREG_RING_COUNT];
    uint8_t req[6];
    int k, detail = 0, other, len;
    enum host_io_result r;

    if (size < 1)
        return 0;
    k = data[0] % 4;
    req[0] = (uint8_t)(1 + (data[0] >> 2) % 247);
    req[1] = asks[k].fn;
    req[2] = (uint8_t)(asks[k].start >> 8);
    req[3] = (uint8_t)asks[k].start;
    req[4] = (uint8_t)(asks[k].n >> 8);
    req[5] = (uint8_t)asks[k].n;
    len = size - 1 > 260 ? 260 : (int)(size - 1);
    /* a copy of exactly len bytes: ASan sees any read past what came */
    {
        uint8_t *rsp = malloc(len ? (size_t)len : 1u);

        memcpy(rsp, data + 1, (size_t)len);
        r = host_reply_check(req, asks[k].n, rsp, len, regs, &detail, &other);
        if (r == HOST_IO_OK &&
            (rsp[0] != req[0] || (rsp[1] != asks[k].fn) ||
             smamid_crc16_modbus(rsp, (size_t)(asks[k].fn == 16 ? 6 : 3 + 2 * asks[k].n)) !=
                 (uint16_t)(rsp[asks[k].fn == 16 ? 6 : 3 + 2 * asks[k].n] |
                            rsp[asks[k].fn == 16 ? 7 : 4 + 2 * asks[k].n] << 8)))
            abort(); /* accepted what is not a good reply from the unit asked */
        if (other >= 0 && (r != HOST_IO_PROTOCOL || other == req[0]))
            abort();
        free(rsp);
    }
    if (r == HOST_IO_OK && k == 0) {
        struct smamid_reg_window w;
        struct smamid_conv conv[3];
        struct smamid_acc3 acc;
        uint16_t sens[3] = {1024, 1024, 1024};
        /* the noise unknown, and the paper's 0.1 mg (de-quantized): any
         * mean, std and count a unit may send */
        const uint32_t noise[3] = {25600, 25600, 25600};
        char why[160];

        if (smamid_reg_window_decode(regs, SMAMID_IREG_WINDOW_COUNT, &w) == 0 &&
            !gw_window_implausible(2, &w, why, sizeof(why))) {
            host_convs_of(sens, conv);
            host_window_acc(&w, conv, NULL, &acc);
            host_window_acc(&w, conv, noise, &acc);
        }
    }
    if (r == HOST_IO_OK && k == 1) {
        struct smamid_reg_identity id;

        if (smamid_reg_identity_decode(regs, SMAMID_IREG_IDENTITY_COUNT, &id) == 0) {
            struct smamid_conv conv[3];

            host_convs_of(id.sens_lsb_per_g, conv);
        }
    }
    if (r == HOST_IO_OK && k == 2) {
        struct smamid_reg_ring_header h;
        int16_t samples[SMAMID_RING_SAMPLES][3];

        smamid_reg_ring_decode(regs, SMAMID_IREG_RING_COUNT, &h, samples);
    }
    (void)host_io_name(r);
    return 0;
}
