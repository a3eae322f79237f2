/* SPDX-License-Identifier: MIT */
/* Every register-map decoder and the calibration blob on hostile registers:
 * none may crash, and whatever decodes encodes back to the same registers. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "smamid/smamid.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    uint16_t regs[SMAMID_IREG_RING_COUNT + 8], back[SMAMID_IREG_RING_COUNT + 8];
    size_t n = size / 2 > SMAMID_IREG_RING_COUNT + 8 ? SMAMID_IREG_RING_COUNT + 8 : size / 2;
    struct smamid_reg_identity id;
    struct smamid_reg_window w;
    struct smamid_reg_ring_header h;
    struct smamid_reg_config c;
    struct smamid_cal cal;
    int16_t samples[SMAMID_RING_SAMPLES][3];
    uint8_t blob[SMAMID_CAL_BLOB_SIZE], blob2[SMAMID_CAL_BLOB_SIZE];

    memcpy(regs, data, n * 2);
    if (smamid_reg_identity_decode(regs, n, &id) == 0) {
        /* the reserved word need not survive a round trip; every value must */
        struct smamid_reg_identity id2;

        if (smamid_reg_identity_encode(&id, back, n) != 0 ||
            smamid_reg_identity_decode(back, n, &id2) != 0 || id2.serial != id.serial ||
            id2.uptime_s != id.uptime_s || id2.status != id.status)
            abort();
    }
    if (smamid_reg_window_decode(regs, n, &w) == 0) {
        /* a version 1 block (22 to 27 registers) decodes without the halves:
         * what it decoded to encodes whole and decodes the same */
        struct smamid_reg_window w2;

        if ((n < SMAMID_IREG_WINDOW_COUNT &&
             ((w.flags & SMAMID_WIN_HALVES) || w.half_diff_ug[0] || w.half_diff_ug[1] ||
              w.half_diff_ug[2])) ||
            smamid_reg_window_encode(&w, back, SMAMID_IREG_WINDOW_COUNT) != 0 ||
            smamid_reg_window_decode(back, SMAMID_IREG_WINDOW_COUNT, &w2) != 0 ||
            w2.seq != w.seq || w2.count != w.count || w2.flags != w.flags ||
            memcmp(w2.mean_ug, w.mean_ug, sizeof(w.mean_ug)) != 0 ||
            memcmp(w2.half_diff_ug, w.half_diff_ug, sizeof(w.half_diff_ug)) != 0)
            abort();
    }
    if (smamid_reg_ring_decode(regs, n, &h, samples) == 0 && h.count > SMAMID_RING_SAMPLES)
        abort();
    if (smamid_reg_config_decode(regs, n, &c) == 0 && smamid_reg_config_check(&c) != 0)
        abort();
    if (smamid_reg_cal_to_blob(regs, n, blob, sizeof(blob)) == 0 &&
        smamid_cal_unpack(blob, sizeof(blob), &cal) == 0) {
        if (smamid_cal_pack(&cal, blob2, sizeof(blob2)) != 0 || memcmp(blob, blob2, sizeof(blob)))
            abort();
    }
    /* the blob straight from the bytes, any length */
    if (smamid_cal_unpack(data, size, &cal) == 0 && smamid_cal_check(&cal) != 0)
        abort();
    return 0;
}
