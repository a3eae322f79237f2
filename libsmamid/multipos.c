/* SPDX-License-Identifier: MIT */
/* Host only: double and libm are allowed here and nowhere else in the library. */
#include "smamid/multipos.h"

#include <math.h>

#include "smamid/error.h"

#define NP 9
#define MAX_ITER 200

static void unpack(const double p[NP], struct smamid_multipos_model *m)
{
    m->mis_yz = p[0];
    m->mis_zy = p[1];
    m->mis_zx = p[2];
    m->scale[0] = p[3];
    m->scale[1] = p[4];
    m->scale[2] = p[5];
    m->bias[0] = p[6];
    m->bias[1] = p[7];
    m->bias[2] = p[8];
}

static void pack(const struct smamid_multipos_model *m, double p[NP])
{
    p[0] = m->mis_yz;
    p[1] = m->mis_zy;
    p[2] = m->mis_zx;
    p[3] = m->scale[0];
    p[4] = m->scale[1];
    p[5] = m->scale[2];
    p[6] = m->bias[0];
    p[7] = m->bias[1];
    p[8] = m->bias[2];
}

/* Residual r = g − |T K (x − B)| and, when jac != NULL, ∂r/∂p. */
static double residual(const double p[NP], const double x[3], double g, double jac[NP])
{
    double a = p[0], b = p[1], c = p[2];
    double u0 = x[0] - p[6], u1 = x[1] - p[7], u2 = x[2] - p[8];
    double w0 = p[3] * u0, w1 = p[4] * u1, w2 = p[5] * u2;
    double y0 = w0 - a * w1 + b * w2, y1 = w1 - c * w2, y2 = w2;
    double n = sqrt(y0 * y0 + y1 * y1 + y2 * y2);

    if (jac != NULL) {
        /* ∂r/∂p = −(y · ∂y/∂p) / |y| */
        double q0 = -y0 / n, q1 = -y1 / n, q2 = -y2 / n;

        jac[0] = q0 * -w1;
        jac[1] = q0 * w2;
        jac[2] = q1 * -w2;
        jac[3] = q0 * u0;
        jac[4] = q0 * -a * u1 + q1 * u1;
        jac[5] = q0 * b * u2 + q1 * -c * u2 + q2 * u2;
        jac[6] = -p[3] * q0;
        jac[7] = -p[4] * (q0 * -a + q1);
        jac[8] = -p[5] * (q0 * b + q1 * -c + q2);
    }
    return g - n;
}

static double cost_of(const double p[NP], const double (*x)[3], size_t n, double g)
{
    double s = 0;
    size_t i;

    for (i = 0; i < n; i++) {
        double r = residual(p, x[i], g, NULL);

        s += r * r;
    }
    return 0.5 * s;
}

/* Solve A δ = b for symmetric positive definite A (Cholesky); 0 on success. */
static int cholesky_solve(double A[NP][NP], const double b[NP], double out[NP])
{
    double L[NP][NP] = {{0}};
    double y[NP];
    int i, j, k;

    for (i = 0; i < NP; i++) {
        for (j = 0; j <= i; j++) {
            double s = A[i][j];

            for (k = 0; k < j; k++)
                s -= L[i][k] * L[j][k];
            if (i == j) {
                if (!(s > 0))
                    return -1;
                L[i][i] = sqrt(s);
            } else {
                L[i][j] = s / L[j][j];
            }
        }
    }
    for (i = 0; i < NP; i++) {
        double s = b[i];

        for (k = 0; k < i; k++)
            s -= L[i][k] * y[k];
        y[i] = s / L[i][i];
    }
    for (i = NP - 1; i >= 0; i--) {
        double s = y[i];

        for (k = i + 1; k < NP; k++)
            s -= L[k][i] * out[k];
        out[i] = s / L[i][i];
    }
    return 0;
}

/* Condition number of a symmetric matrix by cyclic Jacobi rotations. */
static double condition_number(double A[NP][NP])
{
    double M[NP][NP], lo, hi;
    int i, j, k, sweep;

    for (i = 0; i < NP; i++)
        for (j = 0; j < NP; j++)
            M[i][j] = A[i][j];
    for (sweep = 0; sweep < 60; sweep++) {
        double off = 0;

        for (i = 0; i < NP; i++)
            for (j = i + 1; j < NP; j++)
                off += M[i][j] * M[i][j];
        if (off < 1e-30)
            break;
        for (i = 0; i < NP; i++) {
            for (j = i + 1; j < NP; j++) {
                double theta, t, cs, sn;

                if (fabs(M[i][j]) < 1e-300)
                    continue;
                theta = (M[j][j] - M[i][i]) / (2 * M[i][j]);
                t = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1));
                cs = 1 / sqrt(t * t + 1);
                sn = t * cs;
                for (k = 0; k < NP; k++) {
                    double mki = M[k][i], mkj = M[k][j];

                    M[k][i] = cs * mki - sn * mkj;
                    M[k][j] = sn * mki + cs * mkj;
                }
                for (k = 0; k < NP; k++) {
                    double mik = M[i][k], mjk = M[j][k];

                    M[i][k] = cs * mik - sn * mjk;
                    M[j][k] = sn * mik + cs * mjk;
                }
            }
        }
    }
    lo = hi = fabs(M[0][0]);
    for (i = 1; i < NP; i++) {
        double e = fabs(M[i][i]);

        if (e < lo)
            lo = e;
        if (e > hi)
            hi = e;
    }
    return lo > 0 ? hi / lo : INFINITY;
}

/* JᵀJ and Jᵀr at p. */
static void normal_equations(const double p[NP], const double (*x)[3], size_t n, double g,
                             double A[NP][NP], double b[NP])
{
    size_t s;
    int i, j;

    for (i = 0; i < NP; i++) {
        b[i] = 0;
        for (j = 0; j < NP; j++)
            A[i][j] = 0;
    }
    for (s = 0; s < n; s++) {
        double jac[NP];
        double r = residual(p, x[s], g, jac);

        for (i = 0; i < NP; i++) {
            b[i] += jac[i] * r;
            for (j = 0; j <= i; j++)
                A[i][j] += jac[i] * jac[j];
        }
    }
    for (i = 0; i < NP; i++)
        for (j = i + 1; j < NP; j++)
            A[i][j] = A[j][i];
}

static void default_init(const double (*x)[3], size_t n, double g, double p[NP])
{
    int ax;
    size_t s;

    p[0] = p[1] = p[2] = 0;
    for (ax = 0; ax < 3; ax++) {
        double lo = x[0][ax], hi = x[0][ax];

        for (s = 1; s < n; s++) {
            if (x[s][ax] < lo)
                lo = x[s][ax];
            if (x[s][ax] > hi)
                hi = x[s][ax];
        }
        p[6 + ax] = 0.5 * (lo + hi);
        p[3 + ax] = hi > lo ? g / (0.5 * (hi - lo)) : 1.0;
    }
}

int smamid_multipos_fit(const double (*x)[3], size_t n, double g,
                        const struct smamid_multipos_model *init,
                        struct smamid_multipos_result *ret)
{
    double p[NP], A[NP][NP], b[NP], cost, lambda = 1e-3;
    double S[NP][NP], d[NP];
    unsigned it;
    size_t s;
    int i, j, converged = 0;

    if (x == NULL || ret == NULL)
        return SMAMID_ENULL;
    if (!(g > 0) || !isfinite(g))
        return SMAMID_EINVAL;
    if (n < NP)
        return SMAMID_ETOOFEW;
    for (s = 0; s < n; s++)
        for (i = 0; i < 3; i++)
            if (!isfinite(x[s][i]))
                return SMAMID_EINVAL;

    if (init != NULL)
        pack(init, p);
    else
        default_init(x, n, g, p);
    cost = cost_of(p, x, n, g);

    for (it = 0; it < MAX_ITER && !converged; it++) {
        double delta[NP], trial[NP], tcost, step = 0, scale = 0;

        normal_equations(p, x, n, g, A, b);
        /* Marquardt's damping on the diagonal keeps the step invariant to the
         * parameters' very different scales (K ~ 1e-3, B ~ 3e4 counts). */
        for (;;) {
            double M[NP][NP], rhs[NP];

            for (i = 0; i < NP; i++) {
                for (j = 0; j < NP; j++)
                    M[i][j] = A[i][j];
                M[i][i] += lambda * A[i][i];
                rhs[i] = -b[i];
            }
            if (cholesky_solve(M, rhs, delta) != 0) {
                lambda *= 10;
                if (lambda > 1e12)
                    return SMAMID_EDEGENERATE;
                continue;
            }
            for (i = 0; i < NP; i++)
                trial[i] = p[i] + delta[i];
            tcost = cost_of(trial, x, n, g);
            if (tcost <= cost)
                break;
            lambda *= 10;
            if (lambda > 1e12) {
                converged = 1; /* no step reduces the cost: a minimum */
                break;
            }
        }
        if (converged)
            break;
        for (i = 0; i < NP; i++) {
            step += delta[i] * delta[i] / (A[i][i] > 0 ? 1.0 / A[i][i] : 1.0);
            scale += fabs(p[i]);
        }
        if (cost - tcost <= 1e-14 * cost)
            converged = 1;
        for (i = 0; i < NP; i++)
            p[i] = trial[i];
        cost = tcost;
        lambda = lambda / 10 < 1e-12 ? 1e-12 : lambda / 10;
        (void)step;
        (void)scale;
    }
    if (!converged)
        return SMAMID_EDEGENERATE;

    /* Identifiability: the normal matrix in physical units, each parameter
     * scaled by its own size (misalignments as they are, K relative to
     * itself, B in counts per g of its axis), so that a direction the
     * orientations leave free shows as a tiny eigenvalue. Normalising the
     * columns to unit length instead would blow measurement noise on a free
     * axis up into a seemingly well-constrained direction. */
    normal_equations(p, x, n, g, A, b);
    for (i = 0; i < NP; i++)
        d[i] = i < 3 ? 1.0 : (i < 6 ? p[i] : g / p[i - 3]);
    for (i = 0; i < NP; i++)
        for (j = 0; j < NP; j++)
            S[i][j] = A[i][j] * d[i] * d[j] / (g * g);
    {
        double cond = condition_number(S);

        if (!(cond <= SMAMID_MULTIPOS_MAX_COND))
            return SMAMID_EDEGENERATE;
        unpack(p, &ret->model);
        ret->cost = cost;
        ret->rms_residual = sqrt(2 * cost / (double)n);
        ret->condition = cond;
        ret->iterations = it;
    }
    return SMAMID_OK;
}

int smamid_multipos_to_cal(const struct smamid_multipos_model *m, double g,
                           const double offset_counts[3], const uint32_t sens_lsb_per_g[3],
                           int32_t temp_mdegc, struct smamid_cal *ret_cal)
{
    struct smamid_cal c;
    double t[3][3];
    int i, j, rc;

    if (m == NULL || ret_cal == NULL || offset_counts == NULL || sens_lsb_per_g == NULL)
        return SMAMID_ENULL;
    if (!(g > 0) || sens_lsb_per_g[0] == 0 || sens_lsb_per_g[1] == 0 || sens_lsb_per_g[2] == 0)
        return SMAMID_EINVAL;
    smamid_cal_identity(&c);
    /* a/g = T · (K·sens/g) · (r − b) with r the reading in g from the nominal
     * sensitivity and b = (B − offset)/sens, so 1/(1 + s) = K·sens/g. */
    for (i = 0; i < 3; i++) {
        double bias_ug = (m->bias[i] - offset_counts[i]) * 1e6 / sens_lsb_per_g[i];
        double s_ppb = (g / (m->scale[i] * sens_lsb_per_g[i]) - 1.0) * 1e9;

        if (!(fabs(bias_ug) < 2e9) || !(fabs(s_ppb) < 5e8))
            return SMAMID_EINVAL;
        c.axis[i].bias_ug = (int32_t)lround(bias_ug);
        c.axis[i].scale_ppb = (int32_t)lround(s_ppb);
    }
    t[0][0] = 1;
    t[0][1] = -m->mis_yz;
    t[0][2] = m->mis_zy;
    t[1][0] = 0;
    t[1][1] = 1;
    t[1][2] = -m->mis_zx;
    t[2][0] = t[2][1] = 0;
    t[2][2] = 1;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            if (!(fabs(t[i][j]) < 2.0))
                return SMAMID_EINVAL;
            c.cross_q30[i][j] = (int32_t)lround(t[i][j] * SMAMID_Q30_ONE);
        }
    c.flags |= SMAMID_CAL_HAS_CROSS;
    c.ref_temp_mdegc = temp_mdegc;
    c.temp_min_mdegc = temp_mdegc;
    c.temp_max_mdegc = temp_mdegc;
    rc = smamid_cal_check(&c);
    if (rc != SMAMID_OK)
        return rc;
    *ret_cal = c;
    return SMAMID_OK;
}
