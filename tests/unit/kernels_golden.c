/* SPDX-License-Identifier: MIT */
/*
 * The integer library's results on this target, hashed: for each exact
 * kernel of bench/m0plus/kernels.c (the M0+ counter's, which checks the
 * M0+ against the host), an FNV-1a hash of its results on all its inputs,
 * one "name hash" line each. The library promises the same bits on every
 * target (x86-64, i386, arm64, armhf, the M0+): ctest kernels_golden runs
 * it on each build, also the cross builds under qemu, against the stored
 * hashes of tests/unit/kernels_golden.txt.
 *   test_kernels_golden              print the hashes
 *   test_kernels_golden GOLDEN.txt   compare with the file ('#' lines are
 *                                    comments); exit 1 on a difference
 * A change that means to change a result changes the file with it.
 */
#include <stdio.h>
#include <string.h>

#include "m0plus/kernels.h"

int main(int argc, char **argv)
{
    char got[64][96], line[160];
    int k, i, n = 0, bad = 0, seen = 0;
    FILE *f;

    if (argc > 2) {
        fprintf(stderr, "usage: test_kernels_golden [GOLDEN.txt]\n");
        return 2;
    }
    m0_setup();
    for (k = 0; k < m0_nkernels && n < 64; k++) {
        const struct m0_kernel *kh = &m0_kernels[k];
        uint32_t h = 2166136261u;

        if (!kh->exact)
            continue; /* the float twins: not the library's */
        for (i = 0; i < (kh->exact == 2 ? M0_GOLDEN_PARTS : M0_CALLS); i++)
            h = (h ^ (uint32_t)kh->fn(i)) * 16777619u;
        snprintf(got[n++], sizeof(got[0]), "%s %08lx", kh->name, (unsigned long)h);
    }
    if (argc == 1) {
        for (i = 0; i < n; i++)
            printf("%s\n", got[i]);
        return 0;
    }
    f = fopen(argv[1], "r");
    if (f == NULL) {
        perror(argv[1]);
        return 2;
    }
    while (fgets(line, sizeof(line), f) != NULL) {
        line[strcspn(line, "\r\n")] = '\0';
        if (line[0] == '#' || line[0] == '\0')
            continue;
        if (seen >= n || strcmp(line, got[seen]) != 0) {
            fprintf(stderr, "test_kernels_golden: %s has \"%s\", this target \"%s\"\n", argv[1],
                    line, seen < n ? got[seen] : "(nothing)");
            bad = 1;
        }
        seen++;
    }
    fclose(f);
    for (i = seen; i < n; i++) {
        fprintf(stderr, "test_kernels_golden: %s lacks \"%s\"\n", argv[1], got[i]);
        bad = 1;
    }
    if (!bad)
        printf("test_kernels_golden: the %d kernels' results are %s's\n", n, argv[1]);
    return bad;
}
