/* SPDX-License-Identifier: MIT */
/*
 * The integer library's results on this target, hashed: for each exact
 * kernel of bench/m0plus/kernels.c (the M0+ counter's, which checks the M0+
 * against the host), an FNV-1a hash of its results on all its inputs (the
 * counter's 200 and the golden parts' thousands), one "name hash" line each.
 * The library promises the same bits on every target: scripts/check-cross
 * runs this on the host and, under qemu, on arm64 and armhf and compares the
 * lines (bench/m0count.c does the same for the M0+); under the sanitizers
 * (ctest kernels_sanitized) it runs every kernel on every input, where
 * undefined behaviour fails it.
 *   test_kernels_golden    print the hashes
 */
#include <stdio.h>

#include "m0plus/kernels.h"

int main(int argc, char **argv)
{
    int k, i;

    if (argc != 1) {
        fprintf(stderr, "usage: %s (no arguments: prints a hash per kernel)\n", argv[0]);
        return 2;
    }
    m0_setup();
    for (k = 0; k < m0_nkernels; k++) {
        const struct m0_kernel *kh = &m0_kernels[k];
        uint32_t h = 2166136261u;

        if (!kh->exact)
            continue; /* the float twins: not the library's */
        for (i = 0; i < (kh->exact == 2 ? M0_GOLDEN_PARTS : M0_CALLS); i++)
            h = (h ^ (uint32_t)kh->fn(i)) * 16777619u;
        printf("%s %08lx\n", kh->name, (unsigned long)h);
    }
    return 0;
}
