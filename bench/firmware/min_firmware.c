/* SPDX-License-Identifier: MIT */
/*
 * Minimal firmware: read three raw registers, convert to µg, apply the
 * calibration kept in flash as a blob, compute the pitch. The "sensor" is a
 * volatile register block so nothing is optimised away.
 */
#include <stdint.h>

#include "smamid/smamid.h"

extern uint32_t _stack_top;
void reset_handler(void);
int main(void);

__attribute__((section(".vectors"), used)) static void *const vectors[2] = {
    &_stack_top, (void *)reset_handler};

static volatile uint16_t *const sensor = (volatile uint16_t *)0x40000000u;
static volatile int32_t *const result = (volatile int32_t *)0x40001000u;

/* libgcc's helpers may call these; nothing else of a C library is linked. */
void *memcpy(void *dst, const void *src, unsigned n);
void *memset(void *dst, int c, unsigned n);

void *memcpy(void *dst, const void *src, unsigned n)
{
    uint8_t *d = dst;
    const uint8_t *s = src;

    while (n--)
        *d++ = *s++;
    return dst;
}

void *memset(void *dst, int c, unsigned n)
{
    uint8_t *d = dst;

    while (n--)
        *d++ = (uint8_t)c;
    return dst;
}

int main(void)
{
    struct smamid_conv conv[3];
    struct smamid_cal cal;
    struct smamid_cal_prep prep;
    struct smamid_acc3 acc = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    const struct smamid_mount mount = {SMAMID_AXIS_Z, 1};
    int32_t counts[3], ug[3], pitch;
    uint8_t blob[SMAMID_CAL_BLOB_SIZE];
    int i;

    for (i = 0; i < 3; i++) {
        smamid_conv_init(&conv[i], 1024);
    }
    for (i = 0; i < (int)SMAMID_CAL_BLOB_SIZE; i++)
        blob[i] = (uint8_t)sensor[0x100 + i];
    if (smamid_cal_unpack(blob, sizeof(blob), &cal) != SMAMID_OK)
        smamid_cal_identity(&cal);
    smamid_cal_prepare(&cal, (int32_t)sensor[3] * 10, &prep);
    for (;;) {
        for (i = 0; i < 3; i++)
            smamid_raw_decode(sensor[i], SMAMID_RAW_S12_LEFT, &counts[i], 0);
        smamid_counts3_to_ug(conv, counts, ug);
        smamid_cal_apply(&prep, ug, acc.ug);
        if (smamid_tilt_angle(&mount, SMAMID_TILT_PITCH, acc.ug, &pitch) == SMAMID_OK)
            *result = pitch;
    }
}

void reset_handler(void)
{
    main();
}
