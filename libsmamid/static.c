/* SPDX-License-Identifier: MIT */
#include "smamid/static.h"

#include "internal.h"
#include "smamid/error.h"

typedef struct smamid_xf xf;

static uint64_t mag64(int64_t v)
{
    return v < 0 ? 0u - (uint64_t)v : (uint64_t)v;
}

int smamid_static_threshold(const struct smamid_stats ref[3], uint32_t k_q8,
                            uint64_t *ret_threshold_q16)
{
    xf norm2 = {0, 0}, thr;
    uint64_t t;
    int i;

    if (ref == NULL || ret_threshold_q16 == NULL)
        return SMAMID_ENULL;
    if (k_q8 == 0)
        return SMAMID_EINVAL;
    for (i = 0; i < 3; i++) {
        int64_t mean_q16;
        uint64_t var_q16;
        xf v;

        if (ref[i].count < 2)
            return SMAMID_ETOOFEW;
        smamid__stats_moments(&ref[i], &mean_q16, &var_q16);
        v = smamid__xf_from_u64(var_q16);
        norm2 = smamid__xf_add(norm2, smamid__xf_mul(v, v));
    }
    thr = smamid__xf_mul(smamid__xf_sqrt(norm2), smamid__xf_shl(smamid__xf_from_u64(k_q8), -8));
    /* thr is in Q16 already; saturate into 64 bits */
    if (thr.e >= 32)
        t = UINT64_MAX;
    else if (thr.e >= 0)
        t = (uint64_t)thr.m << thr.e;
    else
        t = smamid__xf_to_u32(thr);
    if (t == 0)
        return SMAMID_EINVAL;
    *ret_threshold_q16 = t;
    return SMAMID_OK;
}

int smamid_static_init(struct smamid_static *det, const struct smamid_static_cfg *cfg,
                       int32_t (*ring)[3], size_t ring_len)
{
    int i;

    if (det == NULL || cfg == NULL || ring == NULL)
        return SMAMID_ENULL;
    if (cfg->window < 3 || cfg->window > SMAMID_STATIC_MAX_WINDOW || cfg->window % 2u == 0 ||
        cfg->threshold_q16 == 0 || cfg->min_samples == 0 || cfg->trim > cfg->window / 2u)
        return SMAMID_EINVAL;
    if (ring_len < cfg->window)
        return SMAMID_ENOSPACE;
    det->cfg = *cfg;
    det->ring = ring;
    det->n = 0;
    det->start = 0;
    det->still = 0;
    for (i = 0; i < 3; i++) {
        det->ref[i] = 0;
        det->sum[i] = 0;
        det->sumsq_hi[i] = 0;
        det->sumsq_lo[i] = 0;
        smamid_stats_reset(&det->acc[i]);
    }
    return SMAMID_OK;
}

static void window_update(struct smamid_static *det, int axis, int64_t d, int add)
{
    struct smamid_u128 s = {det->sumsq_hi[axis], det->sumsq_lo[axis]};
    struct smamid_u128 sq = smamid__u128_mul64(mag64(d), mag64(d));

    s = add ? smamid__u128_add(s, sq) : smamid__u128_sub(s, sq);
    det->sumsq_hi[axis] = s.hi;
    det->sumsq_lo[axis] = s.lo;
    det->sum[axis] += add ? d : -d;
}

/* Is the window's variance norm below the threshold?
 * σ² = (W·Σd² − (Σd)²) / (W(W − 1)) per axis; compared as
 * Σ(σ²)² < thr², in the xf format: 31 significant bits. */
static int window_still(const struct smamid_static *det)
{
    uint64_t w = det->cfg.window;
    xf norm2 = {0, 0}, den = smamid__xf_from_u64(w * (w - 1u)), thr;
    int i;

    for (i = 0; i < 3; i++) {
        struct smamid_u128 s = {det->sumsq_hi[i], det->sumsq_lo[i]};
        struct smamid_u128 num = smamid__u128_mul64(s.lo, w);
        xf v;

        num.hi += s.hi * w;
        num = smamid__u128_sub(num, smamid__u128_mul64(mag64(det->sum[i]), mag64(det->sum[i])));
        v = smamid__xf_div(smamid__xf_from_u128(num), den);
        norm2 = smamid__xf_add(norm2, smamid__xf_mul(v, v));
    }
    thr = smamid__xf_shl(smamid__xf_from_u64(det->cfg.threshold_q16), -16);
    return smamid__xf_cmp(norm2, smamid__xf_mul(thr, thr)) < 0;
}

static int close_run(struct smamid_static *det, uint32_t end_centre,
                     struct smamid_static_interval *ret)
{
    struct smamid_static_interval r;
    uint32_t trim = det->cfg.trim;
    int i, ok = 0;

    det->still = 0;
    if (det->acc[0].count >= det->cfg.min_samples) { /* min_samples ≥ 1 */
        r.start = det->start + trim;
        r.end = end_centre - trim;
        for (i = 0; i < 3; i++)
            smamid_stats_get(&det->acc[i], &r.axis[i]);
        *ret = r;
        ok = 1;
    }
    for (i = 0; i < 3; i++)
        smamid_stats_reset(&det->acc[i]);
    return ok;
}

int smamid_static_push(struct smamid_static *det, const int32_t x[3],
                       struct smamid_static_interval *ret_interval)
{
    uint32_t w, slot, half, centre;
    int i, rc = 0;

    if (det == NULL || x == NULL || ret_interval == NULL)
        return SMAMID_ENULL;
    if (det->n == UINT32_MAX)
        return SMAMID_EOVERFLOW;
    w = det->cfg.window;
    half = w / 2u;
    if (det->n == 0) {
        for (i = 0; i < 3; i++)
            det->ref[i] = x[i];
    }
    slot = det->n % w;
    for (i = 0; i < 3; i++) {
        if (det->n >= w)
            window_update(det, i, (int64_t)det->ring[slot][i] - det->ref[i], 0);
        det->ring[slot][i] = x[i];
        window_update(det, i, (int64_t)x[i] - det->ref[i], 1);
    }
    det->n++;
    if (det->n < w)
        return 0;

    centre = det->n - 1u - half;
    if (window_still(det)) {
        if (!det->still) {
            det->still = 1;
            det->start = centre;
        }
        /* Accumulate `trim` samples behind the centre, so the last `trim`
         * still samples are never added; they are still in the ring. */
        if (centre - det->start >= 2u * det->cfg.trim) {
            const int32_t *s = det->ring[(centre - det->cfg.trim) % w];

            for (i = 0; i < 3; i++)
                smamid_stats_add(&det->acc[i], s[i]);
        }
    } else if (det->still) {
        rc = close_run(det, centre, ret_interval);
    }
    return rc;
}

int smamid_static_flush(struct smamid_static *det, struct smamid_static_interval *ret_interval)
{
    if (det == NULL || ret_interval == NULL)
        return SMAMID_ENULL;
    if (!det->still)
        return 0;
    /* The last centre decided is n − 1 − window/2. */
    return close_run(det, det->n - det->cfg.window / 2u, ret_interval);
}

int smamid_static_find(const int32_t (*xyz)[3], size_t n, const struct smamid_static_cfg *cfg,
                       int32_t (*ring)[3], size_t ring_len, struct smamid_static_interval *out,
                       size_t max_out, size_t *ret_count)
{
    struct smamid_static det;
    struct smamid_static_interval iv;
    size_t k, count = 0;
    int rc;

    if (xyz == NULL || out == NULL || ret_count == NULL)
        return SMAMID_ENULL;
    rc = smamid_static_init(&det, cfg, ring, ring_len);
    if (rc != SMAMID_OK)
        return rc;
    for (k = 0; k <= n; k++) {
        rc = k < n ? smamid_static_push(&det, xyz[k], &iv) : smamid_static_flush(&det, &iv);
        if (rc < 0)
            return rc;
        if (rc == 1) {
            if (count == max_out) {
                *ret_count = count;
                return SMAMID_ENOSPACE;
            }
            out[count++] = iv;
        }
    }
    *ret_count = count;
    return SMAMID_OK;
}
