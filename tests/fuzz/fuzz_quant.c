/* SPDX-License-Identifier: MIT */
/* The window estimate (smamid_mean_estimate) and the tilt's flat parts on
 * any window a unit may report: none may crash or overflow, σ covers the
 * flat part it holds (σ ≥ h/√3), and a de-quantized mean stays within the
 * few codes its window spans. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "smamid/smamid.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const struct smamid_mount mount = {SMAMID_AXIS_Z, 1};
    struct smamid_acc3 acc;
    uint8_t b[3 * 18] = {0};
    int i, m;

    memcpy(b, data, size < sizeof(b) ? size : sizeof(b));
    for (i = 0; i < 3; i++) {
        const uint8_t *p = b + 18 * i;
        struct smamid_conv conv;
        struct smamid_mean_est e;
        int32_t mean;
        uint32_t std, n, noise, sens = (uint32_t)(p[0] | p[1] << 8);

        memcpy(&mean, p + 2, 4);
        memcpy(&std, p + 6, 4);
        memcpy(&n, p + 10, 4);
        memcpy(&noise, p + 14, 4);
        if (smamid_conv_init(&conv, sens) != SMAMID_OK)
            smamid_conv_init(&conv, 1024);
        if (smamid_mean_estimate(&conv, mean, std, n, noise, &e) != SMAMID_OK) {
            if (n != 0)
                abort();
            e.mean_ug = mean;
            e.sigma_ug_q8 = e.flat_ug_q8 = 0;
        }
        /* h²/3 ≤ σ², h ≤ √3 σ + 2 for the rounding of both */
        if ((uint64_t)e.flat_ug_q8 * e.flat_ug_q8 >
            3 * (uint64_t)e.sigma_ug_q8 * e.sigma_ug_q8 + 8 * (uint64_t)e.sigma_ug_q8 + 4)
            abort();
        {
            /* within 4 counts of the mean it was given (or saturated at int32) */
            int64_t d = (int64_t)e.mean_ug - mean,
                    lim = 4 * (int64_t)(1000000 / conv.sens_lsb_per_g) + 4;

            if ((d > lim || d < -lim) && e.mean_ug != INT32_MAX && e.mean_ug != INT32_MIN)
                abort();
        }
        smamid_sigma95_ug_q8(e.sigma_ug_q8, e.flat_ug_q8);
        acc.ug[i] = e.mean_ug;
        acc.sigma_ug_q8[i] = e.sigma_ug_q8;
        acc.flat_ug_q8[i] = e.flat_ug_q8;
    }
    for (m = 0; m < SMAMID_TILT_METHOD_COUNT; m++) {
        int32_t a, d;
        uint32_t s;

        smamid_tilt(&mount, (enum smamid_tilt_method)m, &acc, &a, &s);
        smamid_tilt_change(&mount, (enum smamid_tilt_method)m, SMAMID_REF_OFFSET, &acc, &acc, &d,
                           &s);
        smamid_tilt_change(&mount, (enum smamid_tilt_method)m, SMAMID_REF_ANGLE, &acc, &acc, &d,
                           &s);
    }
    return 0;
}
