/* SPDX-License-Identifier: MIT */
/*
 * smamid calibrate: the guided six-position test (IEEE 517; the paper's
 * eq. 2-4), the same computation on a recording, the multi-position fit and
 * the thermal terms from calibrations made at several temperatures.
 */
#define _POSIX_C_SOURCE 200809L
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gw_ini.h"
#include "tool.h"

#define STILL_MG 2.0   /* every axis's std over 1 s below this: still */
#define MOVED_MG 10.0  /* a 1-s mean this far from the face's first: it moved */
#define FACE_G 0.7     /* the up axis reads at least this; the others under 0.3 g */

struct face {
    const char *name;
    int axis, sign;
};

/* +Z first: the unit's natural position */
static const struct face faces[6] = {{"+Z", 2, 1},  {"-Z", 2, -1}, {"+X", 0, 1},
                                     {"-X", 0, -1}, {"+Y", 1, 1},  {"-Y", 1, -1}};

/* The face a mean vector (µg) shows, or -1 when none clearly. */
static int face_of(const double m_ug[3])
{
    int i, k, best = 0;

    for (i = 1; i < 3; i++)
        if (fabs(m_ug[i]) > fabs(m_ug[best]))
            best = i;
    if (fabs(m_ug[best]) < FACE_G * 1e6)
        return -1;
    for (i = 0; i < 3; i++)
        if (i != best && fabs(m_ug[i]) > 0.3e6)
            return -1;
    for (k = 0; k < 6; k++)
        if (faces[k].axis == best && faces[k].sign == (m_ug[best] > 0 ? 1 : -1))
            return k;
    return -1;
}

struct sixpos {
    struct smamid_stats st[6][3]; /* per face, per axis */
    int64_t temp_sum_mdegc;
    uint64_t temp_n;
    int have[6];
};

static void face_mean(const struct sixpos *s, int f, double m[3])
{
    int i;

    for (i = 0; i < 3; i++) {
        struct smamid_stats_result r;

        smamid_stats_get(&s->st[f][i], &r);
        m[i] = r.mean_ug;
    }
}

/* Solve, print, write; returns an exit status. */
static int finish(const struct sixpos *s, const char *out, const char *unit_name,
                  struct smamid_cal *ret_cal)
{
    struct smamid_stats up[3], down[3];
    struct smamid_sixpos_result res;
    struct smamid_cal_prep prep;
    int i, f, rc;
    int32_t temp = s->temp_n ? (int32_t)(s->temp_sum_mdegc / (int64_t)s->temp_n) : 20000;
    char err[512];

    for (i = 0; i < 3; i++) {
        for (f = 0; f < 6; f++) {
            if (faces[f].axis == i && faces[f].sign > 0)
                up[i] = s->st[f][i];
            if (faces[f].axis == i && faces[f].sign < 0)
                down[i] = s->st[f][i];
        }
    }
    rc = smamid_sixpos_solve(up, down, SMAMID_SIXPOS_SPECIFIC_FORCE, &res);
    if (rc != SMAMID_OK) {
        fprintf(stderr, "smamid calibrate: the six faces give no calibration: %s\n",
                smamid_strerror(rc));
        return TOOL_NO_RESULT;
    }
    if (smamid_sixpos_to_cal(&res, temp, ret_cal) != SMAMID_OK) {
        fprintf(stderr, "smamid calibrate: the result is outside what a calibration may hold\n");
        return TOOL_NO_RESULT;
    }
    printf("\nsix-position result at %.2f °C (IEEE 517; paper eq. 3-4)\n", temp / 1000.0);
    printf("axis     bias mg      ± σ     scale ppm      ± σ    noise mg\n");
    for (i = 0; i < 3; i++)
        printf("  %c   %+9.4f  %7.4f   %+10.1f  %7.1f   %8.4f\n", 'x' + i,
               res.bias_ug[i] / 1000.0, res.bias_sigma_ug_q8[i] / 256.0 / 1000,
               res.scale_ppb[i] / 1000.0, res.scale_sigma_ppb[i] / 1000.0,
               res.noise_ug_q8[i] / 256.0 / 1000);
    smamid_cal_prepare(ret_cal, temp, &prep);
    printf("\n|g| on each face    raw          calibrated\n");
    for (f = 0; f < 6; f++) {
        double m[3];
        int32_t raw[3], cal[3];

        face_mean(s, f, m);
        for (i = 0; i < 3; i++)
            raw[i] = (int32_t)m[i];
        smamid_cal_apply(&prep, raw, cal);
        printf("  %s   %.6f g (%+7.3f mg)   %.6f g (%+7.3f mg)\n", faces[f].name,
               sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2]) / 1e6,
               (sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2]) - 1e6) / 1000,
               sqrt((double)cal[0] * cal[0] + (double)cal[1] * cal[1] + (double)cal[2] * cal[2]) /
                   1e6,
               (sqrt((double)cal[0] * cal[0] + (double)cal[1] * cal[1] + (double)cal[2] * cal[2]) -
                1e6) / 1000);
    }
    if (gw_calfile_write(out, ret_cal, unit_name, "six-position", err, sizeof(err)) != 0) {
        fprintf(stderr, "smamid calibrate: %s\n", err);
        return TOOL_FAILED;
    }
    printf("\nwrote %s\n", out);
    return TOOL_OK;
}

static void add_samples(struct sixpos *s, int f, const int32_t (*ug)[3], size_t from, size_t to,
                        const int32_t *temp)
{
    size_t k;
    int i;

    for (k = from; k < to; k++) {
        for (i = 0; i < 3; i++)
            smamid_stats_add(&s->st[f][i], ug[k][i]);
        s->temp_sum_mdegc += temp[k];
        s->temp_n++;
    }
}

/* --- from a recording ----------------------------------------------------------- */

/* The still stretches of a recording (µg), as the streaming detector finds them. */
static int plateaus(const struct tool_rec *r, const int32_t (*ug)[3], double min_s,
                    struct smamid_static_interval *iv, size_t max, size_t *ret_n)
{
    struct smamid_static_cfg cfg;
    int32_t(*ring)[3];
    int rc;

    cfg.window = r->sample_rate_hz | 1u; /* about 1 s, odd */
    if (cfg.window < 3)
        cfg.window = 3;
    /* an absolute limit: a still unit's noise is a fraction of this, a turn far more */
    cfg.threshold_q16 = (uint64_t)(STILL_MG * 1000 * STILL_MG * 1000) << 16;
    cfg.min_samples = (uint32_t)(min_s * r->sample_rate_hz);
    cfg.trim = cfg.window / 2;
    ring = malloc(cfg.window * sizeof(*ring));
    if (ring == NULL)
        return SMAMID_ENOSPACE;
    rc = smamid_static_find(ug, r->n, &cfg, ring, cfg.window, iv, max, ret_n);
    free(ring);
    return rc;
}

static int sixpos_from_csv(const char *path, const char *out, double min_s)
{
    static struct smamid_static_interval iv[256];
    struct tool_rec rec;
    struct sixpos s;
    struct smamid_cal cal;
    int32_t(*ug)[3];
    size_t n = 0, k, best[6] = {0};
    char err[512], name[32];
    int f, rc;

    if (tool_rec_read(path, &rec, err, sizeof(err)) != 0) {
        fprintf(stderr, "smamid calibrate: %s\n", err);
        return TOOL_USAGE;
    }
    ug = tool_rec_ug(&rec);
    memset(&s, 0, sizeof(s));
    rc = ug ? plateaus(&rec, (const int32_t(*)[3])ug, min_s, iv, 256, &n) : SMAMID_ENOSPACE;
    if (rc != SMAMID_OK && rc != SMAMID_ENOSPACE) {
        fprintf(stderr, "smamid calibrate: %s: %s\n", path, smamid_strerror(rc));
        free(ug);
        tool_rec_free(&rec);
        return TOOL_NO_RESULT;
    }
    /* the longest still stretch on each face */
    for (k = 0; k < n; k++) {
        double m[3] = {iv[k].axis[0].mean_ug, iv[k].axis[1].mean_ug, iv[k].axis[2].mean_ug};

        f = face_of(m);
        if (f >= 0 && (!s.have[f] || iv[k].end - iv[k].start > iv[best[f]].end - iv[best[f]].start)) {
            s.have[f] = 1;
            best[f] = k;
        }
    }
    printf("%s: %zu samples, %zu still stretches\n", path, rec.n, n);
    for (f = 0; f < 6; f++) {
        if (!s.have[f]) {
            fprintf(stderr, "smamid calibrate: %s: no still stretch of %.0f s with %s up\n", path,
                    min_s, faces[f].name);
            free(ug);
            tool_rec_free(&rec);
            return TOOL_NO_RESULT;
        }
        printf("  %s: samples %lu-%lu (%.1f s)\n", faces[f].name, (unsigned long)iv[best[f]].start,
               (unsigned long)iv[best[f]].end,
               (double)(iv[best[f]].end - iv[best[f]].start) / rec.sample_rate_hz);
        add_samples(&s, f, (const int32_t(*)[3])ug, iv[best[f]].start, iv[best[f]].end,
                    rec.temp_mdegc);
    }
    snprintf(name, sizeof(name), "address-%d", rec.address);
    rc = finish(&s, out, name, &cal);
    free(ug);
    tool_rec_free(&rec);
    return rc;
}

/* --- guided, on a live unit ------------------------------------------------------ */

struct live {
    struct gw_port *port;
    struct tool_bus *bus;
    struct smamid_reg_identity id;
    struct tool_ring ring;
    struct smamid_conv conv[3];
    struct tool_rec saved; /* every face's samples, for --save-csv */
};

/* The next `n` samples in µg (and temperature); 0, or an exit status. */
static int take(struct live *l, size_t n, int32_t (*ug)[3], int32_t *temp, double seconds_total,
                double done_before, int show)
{
    struct tool_rec got;
    size_t have = 0;

    tool_rec_init(&got, &l->id, l->bus->unit);
    while (have < n) {
        double t = tool_mono();
        size_t k;

        if (tool_stop)
            return TOOL_FAILED;
        if (tool_ring_poll(l->port, l->bus->unit, &l->ring, &got) != TOOL_OK) {
            fprintf(stderr, "smamid calibrate: the unit stopped answering\n");
            tool_rec_free(&got);
            return TOOL_FAILED;
        }
        for (k = have; k < got.n && k < n; k++) {
            const int32_t c[3] = {got.counts[k][0], got.counts[k][1], got.counts[k][2]};

            smamid_counts3_to_ug(l->conv, c, ug[k]);
            temp[k] = got.temp_mdegc[k];
        }
        have = got.n < n ? got.n : n;
        if (show)
            tool_progress("  recording", done_before + (double)have / l->id.sample_rate_hz,
                          seconds_total, NULL);
        tool_sleep(l->ring.poll_s - (tool_mono() - t));
    }
    /* what came beyond n belongs to the next call: step the ring back */
    l->ring.next -= (uint32_t)(got.n - n);
    tool_rec_free(&got);
    return 0;
}

static void block_stats(const int32_t (*ug)[3], size_t n, double mean[3], double *max_std)
{
    int i;

    *max_std = 0;
    for (i = 0; i < 3; i++) {
        struct smamid_stats st;
        struct smamid_stats_result r;
        size_t k;

        smamid_stats_reset(&st);
        for (k = 0; k < n; k++)
            smamid_stats_add(&st, ug[k][i]);
        smamid_stats_get(&st, &r);
        mean[i] = r.mean_ug;
        if (r.std_ug_q8 / 256.0 > *max_std)
            *max_std = r.std_ug_q8 / 256.0;
    }
}

/* Wait until 2 s in a row are still; 0, 1 when it never settles, or an exit status. */
static int wait_still(struct live *l, int32_t (*ug)[3], int32_t *temp)
{
    size_t block = l->id.sample_rate_hz;
    int still = 0, blocks;

    for (blocks = 0; blocks < 120; blocks++) {
        double mean[3], max_std;
        int rc = take(l, block, ug, temp, 0, 0, 0);

        if (rc != 0)
            return rc;
        block_stats((const int32_t(*)[3])ug, block, mean, &max_std);
        still = max_std < STILL_MG * 1000 ? still + 1 : 0;
        if (still == 2)
            return 0;
    }
    return -1;
}

static int read_enter(void)
{
    char line[256];

    fflush(stdout);
    return fgets(line, sizeof(line), stdin) != NULL;
}

static int sixpos_live(struct tool_bus *b, const char *out, double seconds, int write_unit,
                       const char *save_csv)
{
    struct live l;
    struct sixpos s;
    struct smamid_cal cal;
    int32_t(*ug)[3], *temp;
    size_t total, block;
    int ex, f, i;
    char err[512], name[32];

    memset(&l, 0, sizeof(l));
    l.bus = b;
    l.port = tool_open(b, &ex);
    if (l.port == NULL)
        return ex;
    ex = tool_identity(l.port, b, b->unit, &l.id, 0);
    if (ex != TOOL_OK) {
        gw_port_close(l.port);
        return ex;
    }
    for (i = 0; i < 3; i++)
        smamid_conv_init(&l.conv[i], l.id.sens_lsb_per_g[i]);
    tool_rec_init(&l.saved, &l.id, b->unit);
    tool_ring_init(&l.ring, &l.id);
    block = l.id.sample_rate_hz;
    total = (size_t)ceil(seconds * l.id.sample_rate_hz / (double)block) * block;
    ug = malloc(total * sizeof(*ug));
    temp = malloc(total * sizeof(*temp));
    if (ug == NULL || temp == NULL) {
        fprintf(stderr, "smamid calibrate: out of memory\n");
        return TOOL_FAILED;
    }
    memset(&s, 0, sizeof(s));
    printf("six-position calibration of unit %d (serial %lu): %.0f s on each face\n", b->unit,
           (unsigned long)l.id.serial, (double)total / l.id.sample_rate_hz);
    for (f = 0; f < 6 && ex == TOOL_OK;) {
        double first[3], mean[3], max_std, moved = 0, m[3];
        size_t k;
        int rc, got;

        printf("\nface %d of 6: turn the unit so that its %s axis points up, then press Enter ",
               f + 1, faces[f].name);
        if (!read_enter()) {
            fprintf(stderr, "\nsmamid calibrate: no operator (end of input): stopped\n");
            ex = TOOL_FAILED;
            break;
        }
        printf("  waiting for the unit to be still...\n");
        fflush(stdout);
        /* a fresh start: what the ring held belongs to the turn */
        l.ring.have = 0;
        l.ring.lost = 0;
        rc = wait_still(&l, ug, temp);
        if (rc > 0) {
            ex = rc;
            break;
        }
        if (rc < 0) {
            printf("  the unit does not settle (over 2 mg of noise for 2 minutes): put it on a "
                   "firm surface and press Enter\n");
            continue;
        }
        rc = 0;
        for (k = 0; k < total && rc == 0; k += block) {
            rc = take(&l, block, ug + k, temp + k, (double)total / l.id.sample_rate_hz,
                      (double)k / l.id.sample_rate_hz, 1);
            if (rc != 0)
                break;
            block_stats((const int32_t(*)[3])(ug + k), block, k == 0 ? first : mean, &max_std);
            if (k > 0)
                for (i = 0; i < 3; i++)
                    if (fabs(mean[i] - first[i]) > moved)
                        moved = fabs(mean[i] - first[i]);
            if (max_std > 5 * STILL_MG * 1000 && moved < MOVED_MG * 1000)
                moved = MOVED_MG * 1000 + 1; /* shaken */
            if (moved > MOVED_MG * 1000)
                break;
        }
        tool_progress_end();
        if (rc != 0) {
            ex = rc;
            break;
        }
        if (moved > MOVED_MG * 1000) {
            printf("  the unit moved during the recording (%.1f mg): face %s rejected; hold it "
                   "still and press Enter to record it again\n", moved / 1000, faces[f].name);
            continue;
        }
        block_stats((const int32_t(*)[3])ug, total, m, &max_std);
        got = face_of(m);
        if (got != f) {
            printf("  the unit reads x %+.3f, y %+.3f, z %+.3f g: that is %s%s, not %s up; "
                   "face rejected\n",
                   m[0] / 1e6, m[1] / 1e6, m[2] / 1e6, got >= 0 ? "face " : "no face",
                   got >= 0 ? faces[got].name : "", faces[f].name);
            continue;
        }
        add_samples(&s, f, (const int32_t(*)[3])ug, 0, total, temp);
        for (k = 0; save_csv != NULL && k < total; k++) {
            int16_t c[3];

            for (i = 0; i < 3; i++)
                c[i] = (int16_t)lround(ug[k][i] * (double)l.id.sens_lsb_per_g[i] / 1e6);
            tool_rec_push(&l.saved, (uint32_t)l.saved.n, c, temp[k]);
        }
        printf("  face %s: x %+.5f, y %+.5f, z %+.5f g, |g| %.5f: accepted\n", faces[f].name,
               m[0] / 1e6, m[1] / 1e6, m[2] / 1e6,
               sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2]) / 1e6);
        f++;
    }
    free(ug);
    free(temp);
    if (ex == TOOL_OK) {
        snprintf(name, sizeof(name), "address-%d", b->unit);
        ex = finish(&s, out, name, &cal);
    }
    if (ex == TOOL_OK && save_csv != NULL &&
        tool_rec_write(&l.saved, save_csv, err, sizeof(err)) != 0) {
        fprintf(stderr, "smamid calibrate: %s\n", err);
        ex = TOOL_FAILED;
    }
    if (ex == TOOL_OK && write_unit) {
        uint8_t blob[SMAMID_CAL_BLOB_SIZE];
        uint16_t regs[SMAMID_HREG_CAL_COUNT], cmd[1];
        struct smamid_reg_identity id2;
        int detail;

        smamid_cal_pack(&cal, blob, sizeof(blob));
        smamid_reg_cal_from_blob(blob, sizeof(blob), regs, SMAMID_HREG_CAL_COUNT);
        cmd[0] = SMAMID_CMD_APPLY_CAL;
        if (gw_port_write_holding(l.port, b->unit, SMAMID_HREG_CAL, SMAMID_HREG_CAL_COUNT, regs,
                                  &detail) != GW_IO_OK ||
            gw_port_write_holding(l.port, b->unit, SMAMID_HREG_COMMAND, 1, cmd, &detail) !=
                GW_IO_OK ||
            tool_identity(l.port, b, b->unit, &id2, 0) != TOOL_OK ||
            (id2.status & SMAMID_STATUS_CAL_VALID) == 0) {
            fprintf(stderr, "smamid calibrate: the unit did not take the calibration\n");
            ex = TOOL_FAILED;
        } else {
            cmd[0] = SMAMID_CMD_SAVE;
            if (gw_port_write_holding(l.port, b->unit, SMAMID_HREG_COMMAND, 1, cmd, &detail) !=
                GW_IO_OK) {
                fprintf(stderr, "smamid calibrate: the unit applied it but did not save it\n");
                ex = TOOL_FAILED;
            } else {
                printf("the unit applies and keeps the calibration\n");
            }
        }
    }
    tool_rec_free(&l.saved);
    gw_port_close(l.port);
    return ex;
}

/* --- multi-position and thermal ----------------------------------------------------- */

static int multipos(const char *path, const char *out, double min_s)
{
    static struct smamid_static_interval iv[4096];
    struct smamid_multipos_result res;
    struct tool_rec rec;
    struct smamid_cal cal;
    double(*x)[3];
    int32_t(*ug)[3];
    size_t n = 0, k;
    int64_t tsum = 0;
    char err[512], name[32];
    int rc, i;

    if (tool_rec_read(path, &rec, err, sizeof(err)) != 0) {
        fprintf(stderr, "smamid calibrate: %s\n", err);
        return TOOL_USAGE;
    }
    ug = tool_rec_ug(&rec);
    rc = ug ? plateaus(&rec, (const int32_t(*)[3])ug, min_s, iv, 4096, &n) : SMAMID_ENOSPACE;
    x = malloc((n ? n : 1) * sizeof(*x));
    if (rc != SMAMID_OK || x == NULL) {
        fprintf(stderr, "smamid calibrate: %s: %s\n", path, smamid_strerror(rc));
        free(ug);
        free(x);
        tool_rec_free(&rec);
        return TOOL_NO_RESULT;
    }
    /* the fit takes the means in counts (the readings before any conversion) */
    for (k = 0; k < n; k++)
        for (i = 0; i < 3; i++)
            x[k][i] = iv[k].axis[i].mean_ug * (double)rec.sens[i] / 1e6;
    for (k = 0; k < rec.n; k++)
        tsum += rec.temp_mdegc[k];
    printf("%s: %zu samples, %zu still orientations\n", path, rec.n, n);
    rc = smamid_multipos_fit((const double(*)[3])x, n, 1.0, NULL, &res);
    if (rc == SMAMID_OK)
        rc = smamid_multipos_to_cal(&res.model, 1.0, 0, rec.sens[0],
                                    (int32_t)(tsum / (int64_t)rec.n), &cal);
    free(x);
    free(ug);
    if (rc != SMAMID_OK) {
        fprintf(stderr, "smamid calibrate: the orientations give no calibration: %s%s\n",
                smamid_strerror(rc),
                rc == SMAMID_ETOOFEW ? " (at least 9 still orientations are needed)" : "");
        tool_rec_free(&rec);
        return TOOL_NO_RESULT;
    }
    printf("multi-position fit (9 parameters): rms residual %.3f mg, condition %.0f, "
           "%u iterations\n", res.rms_residual * 1000, res.condition, res.iterations);
    printf("  bias counts %.3f %.3f %.3f, scale g/count %.8f %.8f %.8f\n", res.model.bias[0],
           res.model.bias[1], res.model.bias[2], res.model.scale[0], res.model.scale[1],
           res.model.scale[2]);
    printf("  misalignment yz %.6f zy %.6f zx %.6f\n", res.model.mis_yz, res.model.mis_zy,
           res.model.mis_zx);
    snprintf(name, sizeof(name), "address-%d", rec.address);
    tool_rec_free(&rec);
    if (gw_calfile_write(out, &cal, name, "multi-position", err, sizeof(err)) != 0) {
        fprintf(stderr, "smamid calibrate: %s\n", err);
        return TOOL_FAILED;
    }
    printf("wrote %s\n", out);
    return TOOL_OK;
}

static int thermal(int n, char **paths, const char *out)
{
    struct smamid_cal cals[SMAMID_THERMAL_MAX_POINTS], fit;
    int32_t temps[SMAMID_THERMAL_MAX_POINTS];
    char err[512];
    int k, rc, i;

    if (n < 2 || n > (int)SMAMID_THERMAL_MAX_POINTS) {
        fprintf(stderr, "smamid calibrate thermal: 2..%u calibration files\n",
                SMAMID_THERMAL_MAX_POINTS);
        return TOOL_USAGE;
    }
    for (k = 0; k < n; k++) {
        if (gw_calfile_load(paths[k], &cals[k], err, sizeof(err)) != 0) {
            fprintf(stderr, "smamid calibrate: %s\n", err);
            return TOOL_USAGE;
        }
        temps[k] = cals[k].ref_temp_mdegc;
        printf("  %s at %.2f °C\n", paths[k], temps[k] / 1000.0);
    }
    rc = smamid_thermal_fit(cals, temps, (size_t)n, &fit);
    if (rc != SMAMID_OK) {
        fprintf(stderr, "smamid calibrate: no thermal terms: %s%s\n", smamid_strerror(rc),
                rc == SMAMID_EDEGENERATE ? " (the files were all made at one temperature)" : "");
        return TOOL_NO_RESULT;
    }
    printf("thermal fit over %.2f..%.2f °C, at %.2f °C:\n", fit.temp_min_mdegc / 1000.0,
           fit.temp_max_mdegc / 1000.0, fit.ref_temp_mdegc / 1000.0);
    for (i = 0; i < 3; i++)
        printf("  %c  bias %+9.4f mg %+9.3f µg/°C   scale %+9.1f ppm %+8.2f ppm/°C\n", 'x' + i,
               fit.axis[i].bias_ug / 1000.0, fit.axis[i].bias_tc_ng_per_degc / 1000.0,
               fit.axis[i].scale_ppb / 1000.0, fit.axis[i].scale_tc_ppb_per_degc / 1000.0);
    if (gw_calfile_write(out, &fit, NULL, "thermal", err, sizeof(err)) != 0) {
        fprintf(stderr, "smamid calibrate: %s\n", err);
        return TOOL_FAILED;
    }
    printf("wrote %s\n", out);
    return TOOL_OK;
}

int tool_calibrate(int argc, char **argv)
{
    static const struct option opts[] = {TOOL_BUS_LONGOPTS,
                                         {"output", required_argument, NULL, 'o'},
                                         {"seconds", required_argument, NULL, 's'},
                                         {"from-csv", required_argument, NULL, 'F'},
                                         {"write-unit", no_argument, NULL, 'w'},
                                         {"save-csv", required_argument, NULL, 'S'},
                                         {"min-still-s", required_argument, NULL, 'm'},
                                         {"help", no_argument, NULL, 'h'},
                                         {NULL, 0, NULL, 0}};
    struct tool_bus b;
    const char *kind = argc > 1 ? argv[1] : "", *out = NULL, *csv = NULL, *save = NULL;
    double seconds = 900, min_s = 10;
    int c, write_unit = 0;

    tool_bus_defaults(&b);
    if (strcmp(kind, "six-position") != 0 && strcmp(kind, "multi-position") != 0 &&
        strcmp(kind, "thermal") != 0) {
        FILE *f = strcmp(kind, "--help") == 0 || strcmp(kind, "-h") == 0 ? stdout : stderr;

        fprintf(f,
                "usage: smamid calibrate six-position --port DEV --unit N -o UNIT.cal\n"
                "              [--seconds S] [--write-unit] [--save-csv FILE.csv]\n"
                "       smamid calibrate six-position --from-csv FILE.csv -o UNIT.cal\n"
                "       smamid calibrate multi-position --from-csv FILE.csv -o UNIT.cal\n"
                "       smamid calibrate thermal A.cal B.cal ... -o UNIT.cal\n\n"
                "six-position: the guided IEEE 517 test. It names the face to turn up, waits\n"
                "for Enter and for the unit to be still, records each face (the paper: 15 min;\n"
                "shorter allowed), rejects a face that moved or is the wrong way up, then\n"
                "prints bias, scale factor and noise per axis and |g| on every face, and\n"
                "writes the calibration file (docs/calibration-file.md).\n"
                "multi-position: the still orientations of a recording, 9-parameter fit.\n"
                "thermal: calibrations made at different temperatures -> thermal terms.\n\n"
                "  -o, --output FILE    the calibration file to write\n" TOOL_BUS_HELP
                "  -u, --unit N         its address\n"
                "  -s, --seconds S      per face (default 900)\n"
                "  -w, --write-unit     also store it in the unit (applied and saved)\n"
                "  -S, --save-csv FILE  keep the faces' samples (for --from-csv)\n"
                "  -F, --from-csv FILE  the same on a recording (the longest still stretch\n"
                "                       of each face), without prompts\n"
                "  -m, --min-still-s S  shortest still stretch of a recording (default 10)\n");
        return f == stdout ? TOOL_OK : TOOL_USAGE;
    }
    argc--;
    argv++;
    while ((c = getopt_long(argc, argv, TOOL_BUS_SHORTOPTS "o:s:F:wS:m:h", opts, NULL)) != -1) {
        int rc = tool_bus_option(&b, c, optarg);

        if (rc < 0)
            return TOOL_USAGE;
        if (rc > 0)
            continue;
        switch (c) {
        case 'o':
            out = optarg;
            break;
        case 'F':
            csv = optarg;
            break;
        case 'S':
            save = optarg;
            break;
        case 'w':
            write_unit = 1;
            break;
        case 's':
            if (gw_parse_double(optarg, 2, 86400, &seconds) != 0) {
                fprintf(stderr, "smamid calibrate: --seconds %s: 2..86400\n", optarg);
                return TOOL_USAGE;
            }
            break;
        case 'm':
            if (gw_parse_double(optarg, 1, 86400, &min_s) != 0) {
                fprintf(stderr, "smamid calibrate: --min-still-s %s: 1..86400\n", optarg);
                return TOOL_USAGE;
            }
            break;
        case 'h':
            return tool_calibrate(2, (char *[]){"calibrate", "--help", NULL});
        default:
            fprintf(stderr, "smamid calibrate: see smamid calibrate --help\n");
            return TOOL_USAGE;
        }
    }
    if (out == NULL) {
        fprintf(stderr, "smamid calibrate: -o FILE is required\n");
        return TOOL_USAGE;
    }
    if (strcmp(kind, "thermal") == 0)
        return thermal(argc - optind, argv + optind, out);
    if (optind != argc) {
        fprintf(stderr, "smamid calibrate: unexpected %s\n", argv[optind]);
        return TOOL_USAGE;
    }
    if (strcmp(kind, "multi-position") == 0) {
        if (csv == NULL) {
            fprintf(stderr, "smamid calibrate multi-position: --from-csv FILE is required "
                            "(record one with smamid record)\n");
            return TOOL_USAGE;
        }
        return multipos(csv, out, min_s);
    }
    if (csv != NULL)
        return sixpos_from_csv(csv, out, min_s);
    if (b.unit == 0) {
        fprintf(stderr, "smamid calibrate six-position: --port and --unit, or --from-csv\n");
        return TOOL_USAGE;
    }
    return sixpos_live(&b, out, seconds, write_unit, save);
}
