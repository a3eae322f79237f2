/* SPDX-License-Identifier: MIT */
#include "host_window.h"

#include <math.h>

#include "host_ini.h"

void host_convs_of(const uint16_t sens_lsb_per_g[3], struct smamid_conv ret_conv[3])
{
    int i;

    for (i = 0; i < 3; i++)
        if (smamid_conv_init(&ret_conv[i], sens_lsb_per_g[i]) != SMAMID_OK)
            smamid_conv_init(&ret_conv[i], 1024u);
}

void host_window_acc(const struct smamid_reg_window *w, const struct smamid_conv conv[3],
                     const uint32_t noise_ug_q8[3], struct smamid_acc3 *ret_acc)
{
    int i;

    for (i = 0; i < 3; i++) {
        struct smamid_mean_est e = {w->mean_ug[i], UINT32_MAX, 0};

        /* a window of no sample (a unit's bug) keeps its mean with σ ∞ */
        uint32_t u = noise_ug_q8 != NULL ? noise_ug_q8[i] : 0u;

        if (w->flags & SMAMID_WIN_HALVES)
            smamid_mean_estimate_halves(&conv[i], w->mean_ug[i], w->std_ug_q8[i], w->count,
                                        w->half_diff_ug[i], u, &e);
        else
            smamid_mean_estimate(&conv[i], w->mean_ug[i], w->std_ug_q8[i], w->count, u, &e);
        ret_acc->ug[i] = e.mean_ug;
        ret_acc->sigma_ug_q8[i] = e.sigma_ug_q8;
        ret_acc->flat_ug_q8[i] = e.flat_ug_q8;
    }
}

int host_parse_noise(const char *s, uint32_t ret_noise_ug_q8[3])
{
    double v[3];
    int n = host_parse_numbers(s, v, 1, 2, NULL), i;

    if (n != 1 && n != 3)
        return -1;
    for (i = 0; i < 3; i++) {
        double x = v[n == 1 ? 0 : i];

        if (!(x >= 0 && x <= 1000))
            return -1;
        ret_noise_ug_q8[i] = (uint32_t)lround(x * 1000 * 256);
    }
    return 0;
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
