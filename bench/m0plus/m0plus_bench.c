/* SPDX-License-Identifier: MIT */
/* The M0+ side of the instruction counter (bench/m0count.c): no C runtime, no
 * main. The first words of flash tell the counter where things are: the stack
 * top, the setup to call once, the kernel table and its length. */
#include "kernels.h"

extern uint32_t _stack_top;

__attribute__((section(".vectors"), used)) static const void *const header[4] = {
    &_stack_top, (const void *)m0_setup, m0_kernels, &m0_nkernels};
