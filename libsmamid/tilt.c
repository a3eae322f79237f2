/* SPDX-License-Identifier: MIT */
#include "smamid/tilt.h"

#include "angle_core.h"
#include "internal.h"
#include "smamid/angle.h"
#include "smamid/error.h"

/* µgon per radian, 2e8/π, as an xf: 273426110230572636 = round(2e8/π · 2^32)
 * from long double. */
#define UGON_PER_RAD_X2_32 UINT64_C(273426110230572636)

struct frame {
    int64_t h1, h2, v;
    struct smamid_xf s1, s2, sv; /* standard uncertainties in µg */
    struct smamid_xf f1, f2, fv; /* of which flat, half-widths in µg (smamid_acc3) */
};

/* An angle's error as the propagation finds it: its RMS and Σ t⁴ of its
 * flat parts' half-widths t (the fourth cumulant, up to −2/15). */
struct sig {
    struct smamid_xf rms, flat4;
};

typedef struct smamid_xf xf;

static uint64_t mag(int64_t v)
{
    return v < 0 ? 0u - (uint64_t)v : (uint64_t)v;
}

static xf X(int64_t v)
{
    return smamid__xf_from_u64(mag(v));
}

static xf sq(xf a)
{
    return smamid__xf_mul(a, a);
}

int smamid_mount_check(const struct smamid_mount *mount)
{
    if (mount == NULL)
        return SMAMID_ENULL;
    if (mount->vertical_axis > SMAMID_AXIS_Z ||
        (mount->vertical_sign != 1 && mount->vertical_sign != -1))
        return SMAMID_EINVAL;
    return SMAMID_OK;
}

/* Kept apart from to_frame() so the angle-only path does not link it. */
static xf q8(uint32_t v)
{
    return smamid__xf_shl(smamid__xf_from_u64(v), -8);
}

static void sigmas_to_frame(const struct smamid_mount *mount, const struct smamid_acc3 *acc,
                            struct frame *f)
{
    static const uint8_t next[3] = {1, 2, 0}, after[3] = {2, 0, 1};
    unsigned va = mount->vertical_axis, a1 = next[va], a2 = after[va];

    f->s1 = q8(acc->sigma_ug_q8[a1]);
    f->s2 = q8(acc->sigma_ug_q8[a2]);
    f->sv = q8(acc->sigma_ug_q8[va]);
    f->f1 = q8(acc->flat_ug_q8[a1]);
    f->f2 = q8(acc->flat_ug_q8[a2]);
    f->fv = q8(acc->flat_ug_q8[va]);
}

static void to_frame(const struct smamid_mount *mount, const int32_t ug[3], struct frame *f)
{
    /* (va + 1) mod 3 and (va + 2) mod 3 by table: no division on a part without one */
    static const uint8_t next[3] = {1, 2, 0}, after[3] = {2, 0, 1};
    unsigned va = mount->vertical_axis;
    unsigned a1 = next[va], a2 = after[va];
    int flip = mount->vertical_sign < 0;

    /* A 180° turn about h1 flips v and h2 together, keeping the frame right-handed
     * (a negation, not a 64-bit multiply by ±1: that is a libgcc call on an M0+). */
    f->h1 = ug[a1];
    f->h2 = flip ? -(int64_t)ug[a2] : ug[a2];
    f->v = flip ? -(int64_t)ug[va] : ug[va];
}

static int32_t atan2_64(int64_t y, int64_t x)
{
    int32_t a = smamid__atan2_quadrant(mag(y), mag(x));

    if (x < 0)
        a = SMAMID_UGON_HALF - a;
    return y < 0 && a != SMAMID_UGON_HALF ? -a : a; /* (−200, 200], as smamid_atan2_ugon */
}

static uint64_t sumsq2(int64_t a, int64_t b)
{
    /* |a|, |b| ≤ 2^31 so the sum ≤ 2^63 */
    uint32_t ma = (uint32_t)mag(a), mb = (uint32_t)mag(b);

    return smamid__umul32(ma, ma) + smamid__umul32(mb, mb);
}

/* σ of asin(a/g) or acos(a/g): σa / √(g² − a²). */
static xf sigma_uni(int64_t a, xf sa)
{
    uint64_t g = SMAMID_G_UG, m = mag(a);
    xf den;

    if (m >= g)
        return smamid__xf_from_u64(UINT64_MAX);
    den = smamid__xf_sqrt(smamid__xf_from_u64((g - m) * (g + m)));
    return smamid__xf_div(sa, den);
}

/* σ of atan2(h, v): √(v²σh² + h²σv²) / (h² + v²). */
static xf sigma_bi(int64_t h, int64_t v, xf sh, xf sv)
{
    xf num = smamid__xf_add(smamid__xf_mul(sq(X(v)), sq(sh)), smamid__xf_mul(sq(X(h)), sq(sv)));
    xf den = smamid__xf_add(sq(X(h)), sq(X(v)));

    return smamid__xf_div(smamid__xf_sqrt(num), den);
}

/* σ of atan2(a, √(b² + c²)):
 * σ² = [ρ²σa² + (a²/ρ²)(b²σb² + c²σc²)] / r⁴, ρ² = b² + c², r² = a² + ρ². */
static xf sigma_tri(int64_t a, int64_t b, int64_t c, xf sa, xf sb, xf sc)
{
    xf rho2 = smamid__xf_add(sq(X(b)), sq(X(c)));
    xf r2 = smamid__xf_add(sq(X(a)), rho2);
    xf num;

    if (smamid__xf_is_zero(rho2)) {
        /* a along gravity: only the magnitude of (b, c) moves the angle. */
        return smamid__xf_div(smamid__xf_sqrt(smamid__xf_add(sq(sb), sq(sc))), X(a));
    }
    num = smamid__xf_add(smamid__xf_mul(sq(X(b)), sq(sb)), smamid__xf_mul(sq(X(c)), sq(sc)));
    num = smamid__xf_div(smamid__xf_mul(sq(X(a)), num), rho2);
    num = smamid__xf_add(smamid__xf_mul(rho2, sq(sa)), num);
    return smamid__xf_div(smamid__xf_sqrt(num), r2);
}

/* σ of atan2(√(a² + b²), c):
 * σ² = [(c²/ρ²)(a²σa² + b²σb²) + ρ²σc²] / r⁴, ρ² = a² + b². */
static xf sigma_incl(int64_t a, int64_t b, int64_t c, xf sa, xf sb, xf sc)
{
    xf rho2 = smamid__xf_add(sq(X(a)), sq(X(b)));
    xf r2 = smamid__xf_add(sq(X(c)), rho2);
    xf num;

    if (smamid__xf_is_zero(rho2)) {
        /* Exactly vertical: the RMS of the two horizontal sigmas over |c|. */
        return smamid__xf_div(smamid__xf_sqrt(smamid__xf_shl(smamid__xf_add(sq(sa), sq(sb)), -1)),
                              X(c));
    }
    num = smamid__xf_add(smamid__xf_mul(sq(X(a)), sq(sa)), smamid__xf_mul(sq(X(b)), sq(sb)));
    num = smamid__xf_div(smamid__xf_mul(sq(X(c)), num), rho2);
    num = smamid__xf_add(num, smamid__xf_mul(rho2, sq(sc)));
    return smamid__xf_div(smamid__xf_sqrt(num), r2);
}

/* Every method is an atan2 of one component n against the root of a sum of
 * squares u (or the other way round), or a plain atan2 (bi-axial); one path
 * serves them all, which keeps a firmware that links one method small. */
static int angle_frame(const struct frame *f, enum smamid_tilt_method method, int32_t *ret_ugon)
{
    const uint64_t g = SMAMID_G_UG;
    uint64_t u, ns, root;
    int64_t n;
    int root_over_n = 0;
    int32_t a;

    if (f->h1 == 0 && f->h2 == 0 && f->v == 0)
        return SMAMID_EDOMAIN;
    switch (method) {
    case SMAMID_TILT_UNI_H1: /* asin(n / g) = atan2(n, √(g² − n²)) */
    case SMAMID_TILT_UNI_H2:
    case SMAMID_TILT_UNI_V:  /* acos(v / g) = atan2(√(g² − v²), v) */
        n = method == SMAMID_TILT_UNI_H1 ? f->h1 : (method == SMAMID_TILT_UNI_H2 ? f->h2 : f->v);
        if (mag(n) > g)
            return SMAMID_EDOMAIN;
        u = smamid__umul32((uint32_t)(g - mag(n)), (uint32_t)(g + mag(n)));
        root_over_n = method == SMAMID_TILT_UNI_V;
        break;
    case SMAMID_TILT_BI_H1:
    case SMAMID_TILT_BI_H2: {
        int64_t h = method == SMAMID_TILT_BI_H1 ? f->h1 : f->h2;

        if (h == 0 && f->v == 0)
            return SMAMID_EDOMAIN;
        *ret_ugon = atan2_64(h, f->v);
        return SMAMID_OK;
    }
    case SMAMID_TILT_PITCH:
        n = f->h1;
        u = sumsq2(f->h2, f->v);
        break;
    case SMAMID_TILT_TRI_H2:
        n = f->h2;
        u = sumsq2(f->h1, f->v);
        break;
    case SMAMID_TILT_INCLINATION:
        n = f->v;
        u = sumsq2(f->h1, f->h2);
        root_over_n = 1;
        break;
    default:
        return SMAMID_EINVAL;
    }
    smamid__root_leg(u, mag(n), &ns, &root);
    if (root_over_n) {
        a = smamid__atan2_quadrant(root, ns);
        if (n < 0)
            a = SMAMID_UGON_HALF - a;
        if (method == SMAMID_TILT_UNI_V && f->h1 < 0)
            a = -a;
    } else {
        a = smamid__atan2_quadrant(ns, root);
        if (n < 0)
            a = -a;
    }
    *ret_ugon = a;
    return SMAMID_OK;
}

/* The predicted σ in rad; method and frame already validated by angle_frame(). */
static xf sigma_frame(const struct frame *f, enum smamid_tilt_method method)
{
    switch (method) {
    case SMAMID_TILT_UNI_H1:
        return sigma_uni(f->h1, f->s1);
    case SMAMID_TILT_UNI_H2:
        return sigma_uni(f->h2, f->s2);
    case SMAMID_TILT_UNI_V:
        return sigma_uni(f->v, f->sv);
    case SMAMID_TILT_BI_H1:
        return sigma_bi(f->h1, f->v, f->s1, f->sv);
    case SMAMID_TILT_BI_H2:
        return sigma_bi(f->h2, f->v, f->s2, f->sv);
    case SMAMID_TILT_PITCH:
        return sigma_tri(f->h1, f->h2, f->v, f->s1, f->s2, f->sv);
    case SMAMID_TILT_TRI_H2:
        return sigma_tri(f->h2, f->h1, f->v, f->s2, f->s1, f->sv);
    default:
        return sigma_incl(f->h1, f->h2, f->v, f->s1, f->s2, f->sv);
    }
}

/* The RMS by the first-order propagation, and each axis's flat part carried
 * alone through the same weights (a frame holding only that part as σ). */
static struct sig sig_frame(const struct frame *f, enum smamid_tilt_method method)
{
    struct sig s;
    const xf zero = {0, 0};
    const xf *flat[3] = {&f->f1, &f->f2, &f->fv};
    int k;

    s.rms = sigma_frame(f, method);
    s.flat4 = zero;
    for (k = 0; k < 3; k++) {
        struct frame g = *f;
        xf t;

        if (smamid__xf_is_zero(*flat[k]))
            continue;
        g.s1 = k == 0 ? f->f1 : zero;
        g.s2 = k == 1 ? f->f2 : zero;
        g.sv = k == 2 ? f->fv : zero;
        t = sigma_frame(&g, method);
        s.flat4 = smamid__xf_add(s.flat4, sq(sq(t)));
    }
    return s;
}

static int tilt_frame(const struct frame *f, enum smamid_tilt_method method, int32_t *ret_ugon,
                      struct sig *ret_sig)
{
    int rc = angle_frame(f, method, ret_ugon);

    if (rc == SMAMID_OK && ret_sig != NULL)
        *ret_sig = sig_frame(f, method);
    return rc;
}

/* What is reported: the σ of a Gaussian with the same 95 % interval. */
static xf sig_final(struct sig s)
{
    return smamid__sigma95(s.rms, s.flat4);
}

static uint32_t rad_to_ugon(xf s)
{
    xf k = smamid__xf_shl(smamid__xf_from_u64(UGON_PER_RAD_X2_32), -32);

    return smamid__xf_to_u32(smamid__xf_mul(s, k));
}

static int check_args(const struct smamid_mount *mount, const struct smamid_acc3 *acc,
                      const int32_t *ret_ugon)
{
    if (mount == NULL || acc == NULL || ret_ugon == NULL)
        return SMAMID_ENULL;
    return smamid_mount_check(mount);
}

int smamid_tilt_angle(const struct smamid_mount *mount, enum smamid_tilt_method method,
                      const int32_t ug[3], int32_t *ret_ugon)
{
    struct frame f;
    int rc;

    if (mount == NULL || ug == NULL || ret_ugon == NULL)
        return SMAMID_ENULL;
    rc = smamid_mount_check(mount);
    if (rc != SMAMID_OK)
        return rc;
    to_frame(mount, ug, &f);
    return angle_frame(&f, method, ret_ugon);
}

static int tilt_parts(const struct smamid_mount *mount, enum smamid_tilt_method method,
                      const struct smamid_acc3 *acc, int32_t *ret_ugon, struct sig *ret_sig)
{
    struct frame f;
    int32_t a;
    int rc;

    to_frame(mount, acc->ug, &f);
    if (ret_sig != NULL)
        sigmas_to_frame(mount, acc, &f);
    rc = tilt_frame(&f, method, &a, ret_sig);
    if (rc == SMAMID_OK)
        *ret_ugon = a;
    return rc;
}

int smamid_tilt(const struct smamid_mount *mount, enum smamid_tilt_method method,
                const struct smamid_acc3 *acc, int32_t *ret_ugon, uint32_t *ret_sigma_ugon)
{
    struct sig s;
    int rc = check_args(mount, acc, ret_ugon);

    if (rc == SMAMID_OK)
        rc = tilt_parts(mount, method, acc, ret_ugon, ret_sigma_ugon != NULL ? &s : NULL);
    if (rc == SMAMID_OK && ret_sigma_ugon != NULL)
        *ret_sigma_ugon = rad_to_ugon(sig_final(s));
    return rc;
}

int smamid_tilt_auto(const struct smamid_mount *mount, enum smamid_tilt_axis axis,
                     const struct smamid_acc3 *acc, enum smamid_tilt_method *ret_method,
                     int32_t *ret_ugon, uint32_t *ret_sigma_ugon)
{
    static const enum smamid_tilt_method about_h1[] = {SMAMID_TILT_UNI_H1, SMAMID_TILT_UNI_V,
                                                      SMAMID_TILT_BI_H1, SMAMID_TILT_PITCH};
    static const enum smamid_tilt_method about_h2[] = {SMAMID_TILT_UNI_H2, SMAMID_TILT_BI_H2,
                                                      SMAMID_TILT_TRI_H2};
    const enum smamid_tilt_method *cand;
    unsigned n, i;
    struct frame f;
    int found = 0;
    enum smamid_tilt_method best_m = SMAMID_TILT_UNI_H1;
    int32_t best_a = 0;
    uint32_t best_s = 0;
    int rc = check_args(mount, acc, ret_ugon);

    if (rc != SMAMID_OK)
        return rc;
    if (ret_method == NULL)
        return SMAMID_ENULL;
    if (axis == SMAMID_TILT_ABOUT_H1) {
        cand = about_h1;
        n = sizeof(about_h1) / sizeof(about_h1[0]);
    } else if (axis == SMAMID_TILT_ABOUT_H2) {
        cand = about_h2;
        n = sizeof(about_h2) / sizeof(about_h2[0]);
    } else {
        return SMAMID_EINVAL;
    }
    to_frame(mount, acc->ug, &f);
    sigmas_to_frame(mount, acc, &f);
    for (i = 0; i < n; i++) {
        int32_t a;
        struct sig s;
        uint32_t su;

        if (tilt_frame(&f, cand[i], &a, &s) != SMAMID_OK)
            continue;
        su = rad_to_ugon(sig_final(s));
        if (!found || su < best_s) {
            found = 1;
            best_m = cand[i];
            best_a = a;
            best_s = su;
        }
    }
    if (!found)
        return SMAMID_EDOMAIN;
    *ret_method = best_m;
    *ret_ugon = best_a;
    if (ret_sigma_ugon != NULL)
        *ret_sigma_ugon = best_s;
    return SMAMID_OK;
}

static uint32_t rss_u32(uint32_t a, uint32_t b)
{
    /* √(a² + b²) without overflowing 64 bits */
    return smamid__xf_to_u32(smamid__xf_sqrt(smamid__xf_add(sq(smamid__xf_from_u64(a)),
                                                            sq(smamid__xf_from_u64(b)))));
}

int smamid_tilt_change(const struct smamid_mount *mount, enum smamid_tilt_method method,
                       enum smamid_ref_mode mode, const struct smamid_acc3 *ref,
                       const struct smamid_acc3 *cur, int32_t *ret_dugon,
                       uint32_t *ret_sigma_ugon)
{
    int rc = check_args(mount, cur, ret_dugon);
    struct sig s_cur, s_ref;
    int32_t a_cur, a_ref;

    if (rc != SMAMID_OK)
        return rc;
    if (ref == NULL)
        return SMAMID_ENULL;

    if (mode == SMAMID_REF_ANGLE) {
        rc = tilt_parts(mount, method, cur, &a_cur, ret_sigma_ugon != NULL ? &s_cur : NULL);
        if (rc == SMAMID_OK)
            rc = tilt_parts(mount, method, ref, &a_ref, ret_sigma_ugon != NULL ? &s_ref : NULL);
        if (rc != SMAMID_OK)
            return rc;
        *ret_dugon = smamid_ugon_wrap((int64_t)a_cur - a_ref);
        if (ret_sigma_ugon != NULL) {
            /* two independent errors: their variances add, and so do their
             * fourth cumulants */
            struct sig d;

            d.rms = smamid__xf_sqrt(smamid__xf_add(sq(s_cur.rms), sq(s_ref.rms)));
            d.flat4 = smamid__xf_add(s_cur.flat4, s_ref.flat4);
            *ret_sigma_ugon = rad_to_ugon(sig_final(d));
        }
        return SMAMID_OK;
    }
    if (mode == SMAMID_REF_OFFSET) {
        struct smamid_acc3 c;
        int i;

        for (i = 0; i < 3; i++) {
            int64_t level = i == mount->vertical_axis ? (int64_t)mount->vertical_sign * SMAMID_G_UG : 0;
            int64_t v = (int64_t)cur->ug[i] - ref->ug[i] + level;

            if (v > INT32_MAX || v < INT32_MIN)
                return SMAMID_EDOMAIN;
            c.ug[i] = (int32_t)v;
            c.sigma_ug_q8[i] = rss_u32(cur->sigma_ug_q8[i], ref->sigma_ug_q8[i]);
            /* the flat half-width with the two axes' fourth cumulants summed */
            c.flat_ug_q8[i] = smamid__xf_to_u32(smamid__xf_sqrt(
                smamid__xf_sqrt(smamid__xf_add(sq(sq(smamid__xf_from_u64(cur->flat_ug_q8[i]))),
                                               sq(sq(smamid__xf_from_u64(ref->flat_ug_q8[i])))))));
        }
        return smamid_tilt(mount, method, &c, ret_dugon, ret_sigma_ugon);
    }
    return SMAMID_EINVAL;
}

int smamid_tilt_between(const int32_t ref_ug[3], const int32_t cur_ug[3], int32_t *ret_ugon)
{
    int64_t r[3], c[3], cross[3], dot = 0;
    uint64_t top;
    unsigned i, sh;

    if (ref_ug == NULL || cur_ug == NULL || ret_ugon == NULL)
        return SMAMID_ENULL;
    for (i = 0; i < 3; i++) {
        r[i] = ref_ug[i];
        c[i] = cur_ug[i];
        if (mag(r[i]) > (1u << 28) || mag(c[i]) > (1u << 28))
            return SMAMID_EINVAL;
        dot += r[i] * c[i];
    }
    if ((r[0] | r[1] | r[2]) == 0 || (c[0] | c[1] | c[2]) == 0)
        return SMAMID_EDOMAIN;
    /* products below 2^57: scale all four down together below 2^30, which
     * keeps the sum of the squares of the cross product within 64 bits */
    cross[0] = r[1] * c[2] - r[2] * c[1];
    cross[1] = r[2] * c[0] - r[0] * c[2];
    cross[2] = r[0] * c[1] - r[1] * c[0];
    top = mag(dot);
    for (i = 0; i < 3; i++)
        top = mag(cross[i]) > top ? mag(cross[i]) : top;
    sh = smamid__bitlen64(top) > 30 ? smamid__bitlen64(top) - 30 : 0;
    if (sh > 0) {
        dot = smamid__round_shift(dot, sh);
        for (i = 0; i < 3; i++)
            cross[i] = smamid__round_shift(cross[i], sh);
    }
    top = mag(cross[0]) * mag(cross[0]) + mag(cross[1]) * mag(cross[1]) +
          mag(cross[2]) * mag(cross[2]);
    *ret_ugon = atan2_64((int64_t)smamid__isqrt64(top), dot);
    return SMAMID_OK;
}
