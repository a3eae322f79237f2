/* SPDX-License-Identifier: MIT */
/* The README's "ten lines of firmware" (pitch_of, extracted from README.md
 * at configure time into readme_firmware.c) compiled as the library's users
 * would, and run: a unit lying level reads a pitch of 0, one pitched by 30°
 * (counts 512, 0, 887 of 1024 LSb/g: sin 30° = 0.5, cos 30° = 0.866) reads
 * what those counts give. */
#include <smamid/smamid.h>

#include <stdio.h>
#include <stdlib.h>

int pitch_of(const int32_t counts[3], const struct smamid_cal *cal, int32_t temp_mdegc,
             int32_t *pitch_ugon);

int main(void)
{
    struct smamid_cal cal;
    const int32_t level[3] = {0, 0, 1024}, pitched[3] = {512, 0, 887};
    int32_t p0, p30;

    if (smamid_cal_identity(&cal) != 0 || pitch_of(level, &cal, 20000, &p0) != 0 ||
        pitch_of(pitched, &cal, 20000, &p30) != 0) {
        fprintf(stderr, "readme_firmware: pitch_of failed\n");
        return 1;
    }
    /* atan2(512/1024, 887/1024) in double (python3: math.atan2(0.5, 0.8662109375) * 200 / pi)
     * = 33.327428561 gon: 887 counts is cos 29.9947°, not quite cos 30° */
    printf("level: %d ugon, pitched 30 degrees: %d ugon\n", (int)p0, (int)p30);
    return p0 == 0 && labs((long)p30 - 33327429L) <= 2 ? 0 : 1;
}
