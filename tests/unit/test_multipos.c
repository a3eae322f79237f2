/* SPDX-License-Identifier: MIT */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "smamid/calib.h"
#include "smamid/error.h"
#include "smamid/multipos.h"

#include "smamid/static.h"
#include "xsens.h"

/* Unit vectors of a spread of orientations (a Fibonacci sphere). */
static void orientation(int i, int n, double v[3])
{
    double z = 1 - (2.0 * i + 1) / n, r = sqrt(1 - z * z), phi = i * 2.399963229728653;

    v[0] = r * cos(phi);
    v[1] = r * sin(phi);
    v[2] = z;
}

/* Raw input that a model maps onto g exactly: x = (T K)⁻¹ a + B. */
static void invert_model(const struct smamid_multipos_model *m, const double a[3], double x[3])
{
    /* T is unit upper-triangular: back-substitute, then divide by K. */
    double w2 = a[2];
    double w1 = a[1] + m->mis_zx * w2;
    double w0 = a[0] + m->mis_yz * w1 - m->mis_zy * w2;

    x[0] = w0 / m->scale[0] + m->bias[0];
    x[1] = w1 / m->scale[1] + m->bias[1];
    x[2] = w2 / m->scale[2] + m->bias[2];
}

static void test_multipos_recovers_a_known_model(void **state)
{
    const struct smamid_multipos_model truth = {
        0.004, -0.007, 0.012, {0.00242, 0.00239, 0.00244}, {33100, 32500, 32900}};
    double x[40][3];
    struct smamid_multipos_result r;
    int i;

    (void)state;
    for (i = 0; i < 40; i++) {
        double a[3];

        orientation(i, 40, a);
        a[0] *= 9.81;
        a[1] *= 9.81;
        a[2] *= 9.81;
        invert_model(&truth, a, x[i]);
    }
    assert_int_equal(smamid_multipos_fit((const double(*)[3])x, 40, 9.81, NULL, &r), 0);
    assert_true(fabs(r.model.mis_yz - truth.mis_yz) < 1e-9);
    assert_true(fabs(r.model.mis_zy - truth.mis_zy) < 1e-9);
    assert_true(fabs(r.model.mis_zx - truth.mis_zx) < 1e-9);
    for (i = 0; i < 3; i++) {
        assert_true(fabs(r.model.scale[i] / truth.scale[i] - 1) < 1e-9);
        assert_true(fabs(r.model.bias[i] - truth.bias[i]) < 1e-5);
    }
    assert_true(r.cost < 1e-15);
}

static void test_multipos_refuses_unconstrained_orientations(void **state)
{
    /* Twenty readings all about one orientation: the model is not constrained. */
    double x[20][3];
    struct smamid_multipos_result r;
    int i;

    (void)state;
    memset(&r, 0x66, sizeof(r));
    for (i = 0; i < 20; i++) {
        x[i][0] = 32768 + (i % 3);
        x[i][1] = 32768 - (i % 2);
        x[i][2] = 36900 + (i % 5);
    }
    assert_int_equal(smamid_multipos_fit((const double(*)[3])x, 20, 9.81, NULL, &r),
                     SMAMID_EDEGENERATE);
    {
        /* Orientations on one great circle (turned about y only, like the
         * paper's theodolite test): the y axis's scale and bias are free. */
        static double c[200][3];
        uint32_t s = 1;

        for (i = 0; i < 200; i++) {
            double th = (i / 20) * 0.6;
            int k;

            c[i][0] = 33000 + 4060 * sin(th);
            c[i][1] = 33200;
            c[i][2] = 32400 + 4060 * cos(th);
            for (k = 0; k < 3; k++) {
                s = s * 1664525u + 1013904223u;
                c[i][k] += (s / 4294967296.0 - 0.5) * 4; /* ±2 counts of noise */
            }
        }
        assert_int_equal(smamid_multipos_fit((const double(*)[3])c, 200, 9.81, NULL, &r),
                         SMAMID_EDEGENERATE);
    }
    assert_int_equal(smamid_multipos_fit((const double(*)[3])x, 8, 9.81, NULL, &r),
                     SMAMID_ETOOFEW);
    assert_int_equal(smamid_multipos_fit((const double(*)[3])x, 20, -1, NULL, &r), SMAMID_EINVAL);
    assert_int_equal(smamid_multipos_fit(NULL, 20, 9.81, NULL, &r), SMAMID_ENULL);
    {
        struct smamid_multipos_result ref;

        memset(&ref, 0x66, sizeof(ref));
        assert_memory_equal(&r, &ref, sizeof(r));
    }
}

static void test_multipos_xsens_reproduces_imu_tk(void **state)
{
    /* Published IMU-TK result on this recording at k = 6 (README of
     * shared/data/imu_tk_xsens): 38 intervals, the first 100 samples of each
     * as residuals, g = 9.81744 m/s², final cost 0.120131. */
    static int32_t ring[101][3];
    static struct smamid_static_interval iv[64];
    static double in[64 * 100][3];
    struct xsens *x = xsens_load();
    int32_t(*q8)[3];
    struct smamid_stats ref[3];
    struct smamid_static_cfg cfg = {101, 0, 100, 0};
    struct smamid_multipos_result r;
    struct smamid_cal cal;
    size_t i, j, count, n = 0;
    int a;

    (void)state;
    /* the shared recording is part of the test setup: missing is a failure */
    if (x == NULL)
        fail_msg("%s not found (the shared data beside the repository)", XSENS_CSV);
    q8 = xsens_q8(x, ref);
    assert_non_null(q8);
    assert_int_equal(smamid_static_threshold(ref, 6 * 256, &cfg.threshold_q16), 0);
    assert_int_equal(smamid_static_find((const int32_t(*)[3])q8, x->n, &cfg, ring, 101, iv, 64,
                                        &count),
                     0);
    assert_int_equal(count, 38);
    for (i = 0; i < count; i++)
        for (j = iv[i].start; j < iv[i].start + 100; j++, n++)
            for (a = 0; a < 3; a++)
                in[n][a] = x->raw[j][a];

    assert_int_equal(smamid_multipos_fit((const double(*)[3])in, n, 9.81744, NULL, &r), 0);
    print_message("T: mis_yz %.7f mis_zy %.7f mis_zx %.7f\n", r.model.mis_yz, r.model.mis_zy,
                  r.model.mis_zx);
    print_message("K: %.8f %.8f %.8f\nB: %.2f %.2f %.2f\ncost %.6f rms %.5f cond %.3g it %u\n",
                  r.model.scale[0], r.model.scale[1], r.model.scale[2], r.model.bias[0],
                  r.model.bias[1], r.model.bias[2], r.cost, r.rms_residual, r.condition,
                  r.iterations);
    /* T's off-diagonal entries as the matrix holds them: T01 = −mis_yz,
     * T02 = mis_zy, T12 = −mis_zx */
    assert_true(fabs(-r.model.mis_yz - -0.0033593) <= 1e-4);
    assert_true(fabs(r.model.mis_zy - -0.00890639) <= 1e-4);
    assert_true(fabs(-r.model.mis_zx - -0.0213341) <= 1e-4);
    assert_true(fabs(r.model.scale[0] / 0.00241278 - 1) <= 1e-3);
    assert_true(fabs(r.model.scale[1] / 0.00242712 - 1) <= 1e-3);
    assert_true(fabs(r.model.scale[2] / 0.00241168 - 1) <= 1e-3);
    assert_true(fabs(r.model.bias[0] - 33124.2) <= 0.5);
    assert_true(fabs(r.model.bias[1] - 33275.2) <= 0.5);
    assert_true(fabs(r.model.bias[2] - 32364.4) <= 0.5);
    assert_true(fabs(r.cost / 0.120131 - 1) <= 1e-3);

    /* As a libsmamid calibration: the static means then have |a| = 1 g. The
     * same counts read with other nominal sensitivities per axis (a unit's
     * three differ) give the same physical calibration: each axis's bias and
     * scale are expressed with its own sensitivity. */
    {
        static const uint32_t uniform[3] = {4069, 4069, 4069}, mixed[3] = {4069, 4000, 4140};
        static const double zero[3] = {32768, 32768, 32768};
        struct smamid_cal cal_mixed;
        struct smamid_cal_prep p, pm;
        double worst = 0, worst_mixed = 0, worst_diff = 0;

        assert_int_equal(smamid_multipos_to_cal(&r.model, 9.81744, zero, uniform, 20000, &cal), 0);
        assert_int_equal(smamid_multipos_to_cal(&r.model, 9.81744, zero, mixed, 20000, &cal_mixed),
                         0);
        assert_int_equal(smamid_cal_prepare(&cal, 20000, &p), 0);
        assert_int_equal(smamid_cal_prepare(&cal_mixed, 20000, &pm), 0);
        for (i = 0; i < count; i++) {
            int32_t raw[3], raw_m[3], out[3], out_m[3];
            double norm = 0, norm_m = 0;

            for (a = 0; a < 3; a++) {
                raw[a] = (int32_t)lround(iv[i].axis[a].mean_ug / 256.0 * 1e6 / uniform[a]);
                raw_m[a] = (int32_t)lround(iv[i].axis[a].mean_ug / 256.0 * 1e6 / mixed[a]);
            }
            smamid_cal_apply(&p, raw, out);
            smamid_cal_apply(&pm, raw_m, out_m);
            for (a = 0; a < 3; a++) {
                norm += (double)out[a] * out[a];
                norm_m += (double)out_m[a] * out_m[a];
                if (fabs((double)out[a] - out_m[a]) > worst_diff)
                    worst_diff = fabs((double)out[a] - out_m[a]);
            }
            if (fabs(sqrt(norm) - 1e6) > worst)
                worst = fabs(sqrt(norm) - 1e6);
            if (fabs(sqrt(norm_m) - 1e6) > worst_mixed)
                worst_mixed = fabs(sqrt(norm_m) - 1e6);
        }
        /* The same bits on every target: the fit is double, compiled as ISO C99
         * without fused multiply-adds (libsmamid/CMakeLists.txt), so x86-64,
         * arm64 and armhf must agree to the last bit. The line printed here
         * (the FNV-1a hash of the model's and the cost's doubles, the CRC-32
         * of the calibration blob made from them) is compared between this
         * machine and the targets under qemu-user by scripts/check-cross, at
         * run time: the fit's correctness is the checks above and below
         * (a known model recovered, IMU-TK's published figures), not a stored
         * copy of its own output. */
        {
            uint8_t blob[SMAMID_CAL_BLOB_SIZE];
            const double d[10] = {r.model.mis_yz,   r.model.mis_zy,
                                  r.model.mis_zx,   r.model.scale[0],
                                  r.model.scale[1], r.model.scale[2],
                                  r.model.bias[0],  r.model.bias[1],
                                  r.model.bias[2],  r.cost};
            uint32_t crc, h = 2166136261u;
            int k, b;

            for (k = 0; k < 10; k++) {
                uint64_t u;

                memcpy(&u, &d[k], sizeof(u));
                for (b = 0; b < 8; b++)
                    h = (h ^ (uint32_t)((u >> (8 * b)) & 0xFFu)) * 16777619u;
            }
            assert_int_equal(smamid_cal_pack(&cal, blob, sizeof(blob)), 0);
            crc = (uint32_t)blob[sizeof(blob) - 4] | (uint32_t)blob[sizeof(blob) - 3] << 8 |
                  (uint32_t)blob[sizeof(blob) - 2] << 16 | (uint32_t)blob[sizeof(blob) - 1] << 24;
            print_message("fit bits: model hash 0x%08x, calibration blob CRC 0x%08x\n", h, crc);
        }
        print_message("worst | |a| - 1 g | of the 38 static means: %.0f ug (mixed sensitivities "
                      "%.0f ug; largest difference of an axis %.1f ug)\n",
                      worst, worst_mixed, worst_diff);
        assert_true(worst < 1500); /* the published spread is 0.0011 m/s², 112 µg (1σ) */
        assert_true(worst_mixed < 1500);
        /* µg rounding of the reading and of the bias: a few µg, not the 1.7 mg
         * (and 13 mg spread) of one sensitivity for all three axes */
        assert_true(worst_diff <= 3);
    }
    free(q8);
    free(x);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_multipos_recovers_a_known_model),
        cmocka_unit_test(test_multipos_refuses_unconstrained_orientations),
        cmocka_unit_test(test_multipos_xsens_reproduces_imu_tk),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
