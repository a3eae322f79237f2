/* SPDX-License-Identifier: MIT */
/* The first-quadrant atan2 shared by angle.c and tilt.c (not public). */
#ifndef SMAMID_ANGLE_CORE_H
#define SMAMID_ANGLE_CORE_H

#include <stdint.h>

/* atan2(y, x) in µgon for y, x ≥ 0, not both zero; any magnitudes. */
int32_t smamid__atan2_quadrant(uint64_t y, uint64_t x);

/* For u < 2^64 and n < 2^32: *ret_n = n · 2^m and *ret_root = floor(√(u · 4^m)),
 * with m chosen so the root has 31 or more bits (m = 0 when u == 0).
 * The pair has the direction of (n, √u) at full precision. */
void smamid__root_leg(uint64_t u, uint64_t n, uint64_t *ret_n, uint64_t *ret_root);

#endif
