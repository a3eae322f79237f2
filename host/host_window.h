/* SPDX-License-Identifier: MIT */
/* The uncertainty of a unit's window, as the gateway publishes it and the
 * field tool prints it: the library's one rule (smamid_sem_quantized), one
 * count being the unit's own sensitivity (docs/gateway.md, Processing). */
#ifndef HOST_WINDOW_H
#define HOST_WINDOW_H

#include <stdint.h>

#include "smamid/smamid.h"

/* One count of each axis, µg Q8, from the sensitivities a unit reports
 * (once, at its identity read: not per window). */
void host_steps_of(const uint16_t sens_lsb_per_g[3], uint32_t ret_step_ug_q8[3]);
/* The standard uncertainty of each axis's window mean, µg Q8. */
void host_window_sigma(const struct smamid_reg_window *w, const uint32_t step_ug_q8[3],
                       uint32_t ret_sigma_ug_q8[3]);

/* The library's names of the tilt methods, as the gateway publishes them and
 * the field tool prints them ("x", "biaxial", ...). */
const char *host_method_name(enum smamid_tilt_method m);
/* ... and as a person reads them, with the paper's equation: "x bi-axial (eq.9)". */
const char *host_method_label(enum smamid_tilt_method m);

#endif
