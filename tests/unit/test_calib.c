/* SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdlib.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "smamid/calib.h"
#include "smamid/error.h"

static struct smamid_cal sample_cal(void)
{
    struct smamid_cal c;

    smamid_cal_identity(&c);
    c.axis[0] = (struct smamid_cal_axis){1000, 1000000, 100000, -450000};
    c.axis[1] = (struct smamid_cal_axis){-2500, -800000, -30000, -450000};
    c.axis[2] = (struct smamid_cal_axis){700, 1500000, 0, -400000};
    c.cross_q30[0][1] = -(int32_t)(0.0033593 * SMAMID_Q30_ONE);
    c.cross_q30[0][2] = (int32_t)(0.00890639 * SMAMID_Q30_ONE);
    c.cross_q30[1][2] = -(int32_t)(0.0213341 * SMAMID_Q30_ONE);
    c.flags = SMAMID_CAL_HAS_CROSS | SMAMID_CAL_HAS_THERMAL;
    c.ref_temp_mdegc = 20000;
    c.temp_min_mdegc = 0;
    c.temp_max_mdegc = 40000;
    return c;
}

/* Forward error model in long double: r = (1 + s(T)) · u + b(T), u = M⁻¹ a. */
static void forward(const struct smamid_cal *c, long double temp_c, const long double a[3],
                    int32_t r[3])
{
    long double m[3][3], inv[3][3], det, u[3];
    long double dt = temp_c - c->ref_temp_mdegc / 1000.0L;
    int i, j;

    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++)
            m[i][j] = c->cross_q30[i][j] / (long double)SMAMID_Q30_ONE;
    det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
          m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
          m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    inv[0][0] = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) / det;
    inv[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) / det;
    inv[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) / det;
    inv[1][0] = (m[1][2] * m[2][0] - m[1][0] * m[2][2]) / det;
    inv[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det;
    inv[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) / det;
    inv[2][0] = (m[1][0] * m[2][1] - m[1][1] * m[2][0]) / det;
    inv[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) / det;
    inv[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) / det;
    for (i = 0; i < 3; i++) {
        u[i] = 0;
        for (j = 0; j < 3; j++)
            u[i] += inv[i][j] * a[j];
    }
    for (i = 0; i < 3; i++) {
        long double b = c->axis[i].bias_ug + c->axis[i].bias_tc_ng_per_degc * 1e-3L * dt;
        long double s = (c->axis[i].scale_ppb + c->axis[i].scale_tc_ppb_per_degc * dt) * 1e-9L;

        r[i] = (int32_t)lroundl((1 + s) * u[i] + b);
    }
}

static void test_cal_identity_is_a_no_op(void **state)
{
    struct smamid_cal c;
    struct smamid_cal_prep p;
    const int32_t in[3] = {-1000000, 12345, 2000000};
    int32_t out[3];

    (void)state;
    assert_int_equal(smamid_cal_identity(&c), 0);
    assert_int_equal(smamid_cal_prepare(&c, 25000, &p), 0);
    assert_true(p.flags & SMAMID_CAL_PREP_DIAGONAL);
    assert_int_equal(smamid_cal_apply(&p, in, out), 0);
    assert_memory_equal(in, out, sizeof(in));
}

static void test_cal_apply_inverts_the_model_with_temperature_and_cross_axis(void **state)
{
    struct smamid_cal c = sample_cal();
    static const long double temps[] = {0, 7.5, 20, 33.3, 40};
    uint32_t seed = 9;
    size_t t;
    int k, i;

    (void)state;
    for (t = 0; t < sizeof(temps) / sizeof(temps[0]); t++) {
        struct smamid_cal_prep p;

        assert_int_equal(smamid_cal_prepare(&c, (int32_t)lroundl(temps[t] * 1000), &p), 0);
        assert_int_equal(p.flags & SMAMID_CAL_PREP_CLAMPED, 0);
        for (k = 0; k < 2000; k++) {
            long double a[3];
            int32_t r[3], out[3];

            for (i = 0; i < 3; i++) {
                seed = seed * 1664525u + 1013904223u;
                a[i] = (seed / 4294967296.0L) * 4e6L - 2e6L; /* ±2 g */
            }
            forward(&c, temps[t], a, r);
            assert_int_equal(smamid_cal_apply(&p, r, out), 0);
            for (i = 0; i < 3; i++) {
                /* ½ µg from rounding r, amplified by the gain, plus Q30 rounding */
                if (fabsl(out[i] - a[i]) > 1.6L)
                    fail_msg("T %.1Lf axis %d: %d vs %.2Lf", temps[t], i, out[i], a[i]);
            }
        }
    }
}

static void test_cal_clamps_outside_calibrated_range(void **state)
{
    struct smamid_cal c = sample_cal();
    struct smamid_cal_prep hot, edge, cold, cold_edge;

    (void)state;
    assert_int_equal(smamid_cal_prepare(&c, 55000, &hot), 0);
    assert_int_equal(smamid_cal_prepare(&c, 40000, &edge), 0);
    assert_true(hot.flags & SMAMID_CAL_PREP_CLAMPED);
    assert_false(edge.flags & SMAMID_CAL_PREP_CLAMPED);
    assert_memory_equal(hot.bias_ug, edge.bias_ug, sizeof(hot.bias_ug));
    assert_memory_equal(hot.gain_q30, edge.gain_q30, sizeof(hot.gain_q30));
    assert_int_equal(smamid_cal_prepare(&c, -30000, &cold), 0);
    assert_int_equal(smamid_cal_prepare(&c, 0, &cold_edge), 0);
    assert_true(cold.flags & SMAMID_CAL_PREP_CLAMPED);
    assert_memory_equal(cold.bias_ug, cold_edge.bias_ug, sizeof(cold.bias_ug));
    /* +20 °C from T_ref: bias of x moves by 100 µg/°C · 20 = 2000 µg */
    assert_int_equal(edge.bias_ug[0], 1000 + 2000);
}

/* round(Σ clamp(raw − bias, ±2^30) · gain / 2^30), halves up, saturated to
 * int32: the documented apply, in plain 64-bit arithmetic */
static int32_t apply_reference(const struct smamid_cal_prep *p, const int32_t raw[3], int row)
{
    int64_t sum = 0, q;
    int j;

    for (j = 0; j < 3; j++) {
        int64_t d = (int64_t)raw[j] - p->bias_ug[j];

        d = d > (INT64_C(1) << 30) ? INT64_C(1) << 30 : d;
        d = d < -(INT64_C(1) << 30) ? -(INT64_C(1) << 30) : d;
        if (!(p->flags & SMAMID_CAL_PREP_DIAGONAL) || j == row)
            sum += d * p->gain_q30[row][j];
    }
    sum += INT64_C(1) << 29;
    q = sum / (INT64_C(1) << 30);
    if (q * (INT64_C(1) << 30) > sum)
        q--; /* the floor of a negative quotient */
    return q > INT32_MAX ? INT32_MAX : (q < INT32_MIN ? INT32_MIN : (int32_t)q);
}

static void test_cal_apply_extreme_inputs_and_biases(void **state)
{
    /* every sign and side of the clamp and of int32's ends, as input and as
     * bias: the difference wraps a 32-bit subtraction in some of them */
    static const int32_t v[] = {INT32_MIN,
                                INT32_MIN + 1,
                                -(INT32_C(1) << 30) - 1,
                                -(INT32_C(1) << 30),
                                -1000000,
                                -1,
                                0,
                                1,
                                1000000,
                                INT32_C(1) << 30,
                                (INT32_C(1) << 30) + 1,
                                INT32_MAX - 1,
                                INT32_MAX};
    const size_t n = sizeof(v) / sizeof(v[0]);
    struct smamid_cal c = sample_cal();
    struct smamid_cal_prep p;
    size_t a, b, k;
    int pass, i;

    (void)state;
    for (pass = 0; pass < 2; pass++) {
        assert_int_equal(smamid_cal_prepare(&c, 25000, &p), 0);
        if (pass == 1)
            p.flags |= SMAMID_CAL_PREP_DIAGONAL; /* the diagonal's own path */
        for (a = 0; a < n; a++)
            for (b = 0; b < n; b++) {
                int32_t raw[3], out[3];

                for (k = 0; k < 3; k++) {
                    raw[k] = v[(a + k) % n];
                    p.bias_ug[k] = v[(b + 2 * k) % n];
                }
                assert_int_equal(smamid_cal_apply(&p, raw, out), 0);
                for (i = 0; i < 3; i++)
                    assert_int_equal(out[i], apply_reference(&p, raw, i));
            }
    }
}

static void test_cal_blob_round_trip(void **state)
{
    struct smamid_cal c = sample_cal(), back;
    uint8_t blob[SMAMID_CAL_BLOB_SIZE];

    (void)state;
    assert_int_equal(smamid_cal_pack(&c, blob, sizeof(blob)), 0);
    assert_int_equal(smamid_cal_unpack(blob, sizeof(blob), &back), 0);
    assert_memory_equal(&c, &back, sizeof(c));
    assert_int_equal(blob[0], SMAMID_CAL_BLOB_VERSION);
    assert_int_equal(blob[2] | (blob[3] << 8), SMAMID_CAL_BLOB_SIZE);
}

static void test_cal_blob_every_bit_flip_is_rejected(void **state)
{
    struct smamid_cal c = sample_cal(), out;
    uint8_t blob[SMAMID_CAL_BLOB_SIZE];
    size_t byte;
    int bit;

    (void)state;
    smamid_cal_pack(&c, blob, sizeof(blob));
    memset(&out, 0x5A, sizeof(out));
    for (byte = 0; byte < sizeof(blob); byte++) {
        for (bit = 0; bit < 8; bit++) {
            uint8_t bad[SMAMID_CAL_BLOB_SIZE];
            int rc, want;
            struct smamid_cal untouched;

            memcpy(bad, blob, sizeof(bad));
            bad[byte] ^= (uint8_t)(1u << bit);
            memcpy(&untouched, &out, sizeof(out));
            rc = smamid_cal_unpack(bad, sizeof(bad), &out);
            want = byte == 0 ? SMAMID_EBLOB_VERSION
                   : (byte == 2 || byte == 3) ? SMAMID_EBLOB_LENGTH
                                               : SMAMID_EBLOB_CRC;
            assert_int_equal(rc, want);
            assert_memory_equal(&out, &untouched, sizeof(out));
        }
    }
}

static void test_cal_blob_errors(void **state)
{
    struct smamid_cal c = sample_cal(), out;
    uint8_t blob[SMAMID_CAL_BLOB_SIZE + 1];

    (void)state;
    memset(&out, 0x11, sizeof(out));
    assert_int_equal(smamid_cal_pack(&c, blob, SMAMID_CAL_BLOB_SIZE - 1), SMAMID_ENOSPACE);
    assert_int_equal(smamid_cal_pack(&c, blob, sizeof(blob)), 0);
    assert_int_equal(smamid_cal_unpack(blob, SMAMID_CAL_BLOB_SIZE - 1, &out), SMAMID_EBLOB_LENGTH);
    assert_int_equal(smamid_cal_unpack(blob, SMAMID_CAL_BLOB_SIZE + 1, &out), SMAMID_EBLOB_LENGTH);
    blob[0] = 2;
    assert_int_equal(smamid_cal_unpack(blob, SMAMID_CAL_BLOB_SIZE, &out), SMAMID_EBLOB_VERSION);
    assert_int_equal(smamid_cal_unpack(NULL, SMAMID_CAL_BLOB_SIZE, &out), SMAMID_ENULL);
    {
        struct smamid_cal ref;

        memset(&ref, 0x11, sizeof(ref));
        assert_memory_equal(&out, &ref, sizeof(out));
    }
    c.axis[1].scale_ppb = -600000000; /* gain above 2: rejected before packing */
    assert_int_equal(smamid_cal_pack(&c, blob, sizeof(blob)), SMAMID_EINVAL);
    c = sample_cal();
    c.cross_q30[2][0] = SMAMID_Q30_ONE / 2;
    assert_int_equal(smamid_cal_check(&c), SMAMID_EINVAL);
    c = sample_cal();
    c.temp_min_mdegc = 50000;
    assert_int_equal(smamid_cal_check(&c), SMAMID_EINVAL);
    c = sample_cal();
    c.flags |= 0x80;
    assert_int_equal(smamid_cal_check(&c), SMAMID_EINVAL);
    assert_int_equal(smamid_cal_check(NULL), SMAMID_ENULL);
}

/* Feed n samples alternating value ± dev into an accumulator. */
static void face(struct smamid_stats *st, int32_t value, int32_t dev, int n)
{
    int i;

    smamid_stats_reset(st);
    for (i = 0; i < n; i++)
        smamid_stats_add(st, value + ((i & 1) ? dev : -dev));
}

static void test_sixpos_paper_equations_worked_by_hand(void **state)
{
    /* Paper eq. 2 with b = 2 mg and s = 1e-3 (the paper's order of magnitude):
     *   z_up = −g + b − s·g = −1 000 000 + 2000 − 1000 =  −999 000 µg
     *   z_dw =  g + b + s·g =  1 000 000 + 2000 + 1000 = 1 003 000 µg
     * eq. 3: b = (−999 000 + 1 003 000)/2 = 2000 µg;
     *        s = (1 003 000 + 999 000 − 2 000 000)/2 000 000 = 0.001 = 1 000 000 ppb.
     * Noise: 4 samples per face at ±100 µg about the mean; the eq. 4 residuals are
     * ±100, so σ² = 8 · 100² / (8 − 2) = 13 333.3 µg², σ = 115.47 µg (29 560 in Q8).
     * σ_b = σ/2 · √(1/4 + 1/4) = 40.82 µg; σ_s = σ/2g · √½ = 40.82e-6 = 40 825 ppb. */
    struct smamid_stats up[3], dw[3];
    struct smamid_sixpos_result r;
    int i;

    (void)state;
    for (i = 0; i < 3; i++) {
        face(&up[i], -999000, 100, 4);
        face(&dw[i], 1003000, 100, 4);
    }
    assert_int_equal(smamid_sixpos_solve(up, dw, SMAMID_SIXPOS_PAPER, NULL, &r), 0);
    for (i = 0; i < 3; i++) {
        assert_int_equal(r.bias_ug[i], 2000);
        assert_int_equal(r.scale_ppb[i], 1000000);
        assert_true(29559 <= r.noise_ug_q8[i] && r.noise_ug_q8[i] <= 29561);
        assert_true(abs((int)r.bias_sigma_ug_q8[i] - (int)lround(40.8248 * 256)) <= 2);
        assert_true(abs((int)r.scale_sigma_ppb[i] - 40825) <= 5);
    }
}

static void test_sixpos_specific_force_convention(void **state)
{
    /* The same unit seen as most MEMS parts report it: the axis up reads
     * +g + s·g + b = 1 003 000, down reads −g − s·g + b = −999 000. */
    struct smamid_stats up[3], dw[3];
    struct smamid_sixpos_result r;
    struct smamid_cal c;
    int i;

    (void)state;
    for (i = 0; i < 3; i++) {
        face(&up[i], 1003000 - 1000 * i, 50, 1000);
        face(&dw[i], -999000 - 1000 * i, 50, 1000);
    }
    assert_int_equal(smamid_sixpos_solve(up, dw, SMAMID_SIXPOS_SPECIFIC_FORCE, NULL, &r), 0);
    for (i = 0; i < 3; i++) {
        assert_int_equal(r.bias_ug[i], 2000 - 1000 * i);
        assert_int_equal(r.scale_ppb[i], 1000000);
    }
    /* and the paper's convention refuses those faces: they are the wrong way up */
    assert_int_equal(smamid_sixpos_solve(up, dw, SMAMID_SIXPOS_PAPER, NULL, &r),
                     SMAMID_EWRONGFACE);

    assert_int_equal(smamid_sixpos_to_cal(&r, 21500, &c), 0);
    assert_int_equal(c.axis[1].bias_ug, 1000);
    assert_int_equal(c.ref_temp_mdegc, 21500);
    {
        struct smamid_cal_prep p;
        const int32_t reading[3] = {1003000, 1002000, 1001000};
        int32_t out[3];

        smamid_cal_prepare(&c, 21500, &p);
        smamid_cal_apply(&p, reading, out);
        for (i = 0; i < 3; i++)
            assert_int_equal(out[i], 1000000);
    }
}

static void test_sixpos_errors(void **state)
{
    struct smamid_stats up[3], dw[3];
    struct smamid_sixpos_result r;
    int i;

    (void)state;
    for (i = 0; i < 3; i++) {
        face(&up[i], 1000000, 10, 10);
        face(&dw[i], -1000000, 10, 10);
    }
    memset(&r, 0x33, sizeof(r));
    face(&dw[2], -1000000, 10, 1);
    assert_int_equal(smamid_sixpos_solve(up, dw, SMAMID_SIXPOS_SPECIFIC_FORCE, NULL, &r),
                     SMAMID_ETOOFEW);
    face(&dw[2], 30000, 10, 10); /* axis lying flat, not pointing down */
    assert_int_equal(smamid_sixpos_solve(up, dw, SMAMID_SIXPOS_SPECIFIC_FORCE, NULL, &r),
                     SMAMID_EWRONGFACE);
    assert_int_equal(smamid_sixpos_solve(up, dw, (enum smamid_sixpos_convention)4, NULL, &r),
                     SMAMID_EINVAL);
    assert_int_equal(smamid_sixpos_solve(NULL, dw, SMAMID_SIXPOS_PAPER, NULL, &r), SMAMID_ENULL);
    {
        struct smamid_sixpos_result ref;

        memset(&ref, 0x33, sizeof(ref));
        assert_memory_equal(&r, &ref, sizeof(r));
    }
}

static void test_thermal_fit_least_squares_worked_by_hand(void **state)
{
    /* Bias of x at 0, 10, 20, 30 °C: 0, 12, 18, 30 µg. T̄ = 15, b̄ = 15,
     * Σ(T−T̄)(b−b̄) = 225 + 15 + 15 + 225 = 480, Σ(T−T̄)² = 500:
     * slope 0.96 µg/°C = 960 ng/°C, value at 15 °C 15 µg.
     * Scale of every axis falls 0.045 %/°C exactly: −450 000 ppb/°C. */
    static const int32_t temps[4] = {0, 10000, 20000, 30000};
    static const int32_t bias_x[4] = {0, 12, 18, 30};
    struct smamid_cal cals[4], fit;
    int k, i;

    (void)state;
    for (k = 0; k < 4; k++) {
        smamid_cal_identity(&cals[k]);
        cals[k].axis[0].bias_ug = bias_x[k];
        for (i = 0; i < 3; i++)
            cals[k].axis[i].scale_ppb = 2000000 - 450000 * (temps[k] / 1000);
        cals[k].axis[1].bias_ug = 500;
    }
    assert_int_equal(smamid_thermal_fit(cals, temps, 4, &fit), 0);
    assert_int_equal(fit.ref_temp_mdegc, 15000);
    assert_int_equal(fit.temp_min_mdegc, 0);
    assert_int_equal(fit.temp_max_mdegc, 30000);
    assert_int_equal(fit.axis[0].bias_ug, 15);
    assert_int_equal(fit.axis[0].bias_tc_ng_per_degc, 960);
    assert_int_equal(fit.axis[1].bias_ug, 500);
    assert_int_equal(fit.axis[1].bias_tc_ng_per_degc, 0);
    for (i = 0; i < 3; i++) {
        assert_int_equal(fit.axis[i].scale_tc_ppb_per_degc, -450000);
        assert_int_equal(fit.axis[i].scale_ppb, 2000000 - 450000 * 15);
    }
    assert_true(fit.flags & SMAMID_CAL_HAS_THERMAL);
}

static void test_thermal_fit_errors(void **state)
{
    static const int32_t same[3] = {20000, 20000, 20000};
    static const int32_t hot[2] = {20000, 250000};
    struct smamid_cal cals[3], fit;

    (void)state;
    smamid_cal_identity(&cals[0]);
    cals[1] = cals[2] = cals[0];
    memset(&fit, 0x44, sizeof(fit));
    assert_int_equal(smamid_thermal_fit(cals, same, 3, &fit), SMAMID_EDEGENERATE);
    assert_int_equal(smamid_thermal_fit(cals, same, 1, &fit), SMAMID_ETOOFEW);
    assert_int_equal(smamid_thermal_fit(cals, hot, 2, &fit), SMAMID_EINVAL);
    assert_int_equal(smamid_thermal_fit(cals, same, SMAMID_THERMAL_MAX_POINTS + 1, &fit),
                     SMAMID_EINVAL);
    assert_int_equal(smamid_thermal_fit(NULL, same, 3, &fit), SMAMID_ENULL);
    {
        struct smamid_cal ref;

        memset(&ref, 0x44, sizeof(ref));
        assert_memory_equal(&fit, &ref, sizeof(fit));
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cal_identity_is_a_no_op),
        cmocka_unit_test(test_cal_apply_inverts_the_model_with_temperature_and_cross_axis),
        cmocka_unit_test(test_cal_clamps_outside_calibrated_range),
        cmocka_unit_test(test_cal_apply_extreme_inputs_and_biases),
        cmocka_unit_test(test_cal_blob_round_trip),
        cmocka_unit_test(test_cal_blob_every_bit_flip_is_rejected),
        cmocka_unit_test(test_cal_blob_errors),
        cmocka_unit_test(test_sixpos_paper_equations_worked_by_hand),
        cmocka_unit_test(test_sixpos_specific_force_convention),
        cmocka_unit_test(test_sixpos_errors),
        cmocka_unit_test(test_thermal_fit_least_squares_worked_by_hand),
        cmocka_unit_test(test_thermal_fit_errors),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
