/* SPDX-License-Identifier: MIT */
#include "host_window.h"

void host_steps_of(const uint16_t sens_lsb_per_g[3], uint32_t ret_step_ug_q8[3])
{
    int i;

    for (i = 0; i < 3; i++) {
        struct smamid_conv conv;

        /* a unit that reports an impossible sensitivity: its nominal 12-bit one */
        if (smamid_conv_init(&conv, sens_lsb_per_g[i]) != SMAMID_OK)
            smamid_conv_init(&conv, 1024u);
        ret_step_ug_q8[i] = smamid_conv_step_ug_q8(&conv);
    }
}

void host_window_sigma(const struct smamid_reg_window *w, const uint32_t step_ug_q8[3],
                       uint32_t ret_sigma_ug_q8[3])
{
    int i;

    for (i = 0; i < 3; i++)
        smamid_sem_quantized(w->std_ug_q8[i], w->count ? w->count : 1u, step_ug_q8[i],
                             &ret_sigma_ug_q8[i]);
}

const char *host_method_name(enum smamid_tilt_method m)
{
    /* the bi- and tri-axial pairs are one method about either axis */
    static const char *const names[SMAMID_TILT_METHOD_COUNT] = {
        "x", "y", "z", "biaxial", "biaxial", "triaxial", "triaxial", "inclination"};

    return (unsigned)m < SMAMID_TILT_METHOD_COUNT ? names[m] : "?";
}

const char *host_method_label(enum smamid_tilt_method m)
{
    static const char *const labels[SMAMID_TILT_METHOD_COUNT] = {
        "x uni-axial (eq.6)", "y uni-axial",         "z uni-axial (eq.8)", "x bi-axial (eq.9)",
        "y bi-axial (roll)",  "x tri-axial (pitch)", "y tri-axial",        "inclination"};

    return (unsigned)m < SMAMID_TILT_METHOD_COUNT ? labels[m] : "?";
}
