/* SPDX-License-Identifier: MIT */
#include "smamid/convert.h"

#include <stddef.h>

#include "internal.h"
#include "smamid/error.h"

int smamid_raw_decode(uint16_t reg, enum smamid_raw_format fmt, int32_t *ret_counts,
                      bool *ret_saturated)
{
    int32_t counts;
    bool sat;

    if (ret_counts == NULL)
        return SMAMID_ENULL;

    switch (fmt) {
    case SMAMID_RAW_S12_RIGHT:
        /* Sign-extend bit 11 without relying on implementation-defined shifts. */
        counts = (int32_t)(reg & 0x0FFFu);
        if (counts >= 2048)
            counts -= 4096;
        sat = counts == -2048 || counts == 2047;
        break;
    case SMAMID_RAW_S12_LEFT:
        counts = (int32_t)(reg >> 4);
        if (counts >= 2048)
            counts -= 4096;
        sat = counts == -2048 || counts == 2047;
        break;
    case SMAMID_RAW_S16:
        counts = reg >= 0x8000u ? (int32_t)reg - 65536 : (int32_t)reg;
        sat = counts == -32768 || counts == 32767;
        break;
    case SMAMID_RAW_U16_OFFSET:
        counts = (int32_t)reg - 32768;
        sat = counts == -32768 || counts == 32767;
        break;
    default:
        return SMAMID_EINVAL;
    }

    *ret_counts = counts;
    if (ret_saturated != NULL)
        *ret_saturated = sat;
    return SMAMID_OK;
}

int smamid_conv_init(struct smamid_conv *ret_conv, uint32_t sens_lsb_per_g)
{
    uint64_t num;

    if (ret_conv == NULL)
        return SMAMID_ENULL;
    if (sens_lsb_per_g < SMAMID_SENS_MIN_LSB_PER_G || sens_lsb_per_g > SMAMID_SENS_MAX_LSB_PER_G)
        return SMAMID_ESENSITIVITY;

    /* 10^6 · 2^32 < 2^52: the exact numerator fits, one rounding division.
     * The gain's error is at most 2^-33 µg/count, so over 32768 counts the
     * product is off by < 4e-6 µg, less than the 1/(2·65535) µg by which a
     * non-halfway exact value can come near a rounding boundary. */
    num = (uint64_t)1000000u << 32;
    ret_conv->gain_ug_q32 = smamid__udiv64(num + sens_lsb_per_g / 2u, sens_lsb_per_g);
    ret_conv->sens_lsb_per_g = sens_lsb_per_g;
    return SMAMID_OK;
}

static int32_t counts_to_ug(const struct smamid_conv *conv, int32_t counts)
{
    /* round(|counts| · gain / 2^32) with |counts| ≤ 2^15 and gain < 10^4 · 2^32,
     * exactly; on an ARMv6-M part in 16 × 16-bit products, without the 64-bit
     * multiply that is a libgcc call there (the same bits: bench/m0count.c) */
    uint32_t m = counts < 0 ? 0u - (uint32_t)counts : (uint32_t)counts;
#if !defined(__ARM_ARCH_6M__)
    uint32_t ug = (uint32_t)((m * conv->gain_ug_q32 + (UINT64_C(1) << 31)) >> 32);
#else
    uint32_t lo = (uint32_t)conv->gain_ug_q32, hi = (uint32_t)(conv->gain_ug_q32 >> 32);
    uint32_t p0 = m * (lo & 0xFFFFu), p1 = m * (lo >> 16); /* each < 2^31 */
    uint32_t low = (p1 << 16) + p0, half = low + UINT32_C(0x80000000);
    uint32_t ug = m * hi + (p1 >> 16) + (low < p0) + (half < low);
#endif

    return counts < 0 ? -(int32_t)ug : (int32_t)ug;
}

int smamid_counts_to_ug(const struct smamid_conv *conv, int32_t counts, int32_t *ret_ug)
{
    if (conv == NULL || ret_ug == NULL)
        return SMAMID_ENULL;
    if (counts < -SMAMID_COUNTS_MAX || counts > SMAMID_COUNTS_MAX)
        return SMAMID_EINVAL;
    *ret_ug = counts_to_ug(conv, counts);
    return SMAMID_OK;
}

int smamid_counts3_to_ug(const struct smamid_conv conv[3], const int32_t counts[3],
                         int32_t ret_ug[3])
{
    int i;

    if (conv == NULL || counts == NULL || ret_ug == NULL)
        return SMAMID_ENULL;
    for (i = 0; i < 3; i++) {
        if (counts[i] < -SMAMID_COUNTS_MAX || counts[i] > SMAMID_COUNTS_MAX)
            return SMAMID_EINVAL;
    }
    for (i = 0; i < 3; i++)
        ret_ug[i] = counts_to_ug(&conv[i], counts[i]);
    return SMAMID_OK;
}

uint32_t smamid_conv_step_ug_q8(const struct smamid_conv *conv)
{
    /* gain is µg per count in Q32: Q8 is 24 bits less, rounded */
    return conv == NULL ? 0u : (uint32_t)((conv->gain_ug_q32 + (UINT64_C(1) << 23)) >> 24);
}
