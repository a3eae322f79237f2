/* SPDX-License-Identifier: MIT */
/* A unit's window as the gateway publishes it and the field tool prints it:
 * the library's one rule (smamid_mean_estimate), one count being the unit's
 * own sensitivity and the noise the part's (docs/calibration.md,
 * Uncertainty). */
#ifndef HOST_WINDOW_H
#define HOST_WINDOW_H

#include <stdint.h>

#include "smamid/smamid.h"

/* Each axis's conversion, from the sensitivities a unit reports (once, at
 * its identity read: not per window); an impossible one is the nominal
 * 12-bit 1024 LSb/g. Its step is the unit's own quantization. */
void host_convs_of(const uint16_t sens_lsb_per_g[3], struct smamid_conv ret_conv[3]);
/* A window's three axes as the library estimates them (smamid_mean_estimate):
 * the means, de-quantized when the part's noise is known (noise_ug_q8 per
 * axis, µg Q8, 0 unknown; NULL: all unknown), with their σ and flat parts.
 * Uncalibrated: the code grid is the unit's raw one. */
void host_window_acc(const struct smamid_reg_window *w, const struct smamid_conv conv[3],
                     const uint32_t noise_ug_q8[3], struct smamid_acc3 *ret_acc);
/* "NOISE" or "X Y Z", mg, each 0 (unknown) to 1000: the part's noise, one
 * sample's σ per axis (as the simulator's scenarios give it), into µg Q8.
 * 0, or -1 for a bad value. */
int host_parse_noise(const char *s, uint32_t ret_noise_ug_q8[3]);

/* The library's names of the tilt methods, as the gateway publishes them and
 * the field tool prints them ("x", "biaxial", ...). */
const char *host_method_name(enum smamid_tilt_method m);
/* ... and as a person reads them, with the paper's equation: "x bi-axial (eq.9)". */
const char *host_method_label(enum smamid_tilt_method m);

#endif
