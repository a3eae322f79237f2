/* SPDX-License-Identifier: MIT */
/*
 * smamid calibrate: the guided six-position test (IEEE 517; the paper's
 * eq. 2-4), the same computation on a recording, the multi-position fit and
 * the thermal terms from calibrations made at several temperatures.
 */
#define _POSIX_C_SOURCE 200809L
#include <termios.h>
#include <unistd.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "host_ini.h"
#include "tool.h"

#define MOVED_MG 10.0  /* a 1-s mean this far from the face's first (at least): it moved */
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

/* What every calibration from a recording or a live unit takes. */
struct cal_opts {
    struct tool_still_cfg still;
    double temp_c;           /* the session's temperature when nothing measured it */
    double band_c;           /* valid range: the test temperature ± this ... */
    int have_range;          /* ... unless the operator declared one */
    double range_c[2];
    const char *cross_from;  /* a multi-position file whose cross-axis terms to keep */
};

/* The range a calibration made at one temperature is valid over: what the
 * operator declares, else a band around the test. A range of one point
 * would flag every later reading as clamped (and raise the temperature alarm
 * at +0.5 °C); a band wider than the terms' validity would hide the drift. */
static void set_range(const struct cal_opts *o, struct smamid_cal *cal)
{
    if (o->have_range) {
        cal->temp_min_mdegc = (int32_t)lround(o->range_c[0] * 1000);
        cal->temp_max_mdegc = (int32_t)lround(o->range_c[1] * 1000);
    } else {
        cal->temp_min_mdegc = cal->ref_temp_mdegc - (int32_t)lround(o->band_c * 1000);
        cal->temp_max_mdegc = cal->ref_temp_mdegc + (int32_t)lround(o->band_c * 1000);
    }
}

/* The range beside the temperatures the test itself saw, so that a band
 * narrower than the recording's own span is not written without a word
 * (issue 30: --temp-band-c 0 wrote a one-point range over a recording of
 * 25-30 °C). Readings like the test's own outside the range would be flagged
 * clamped by the gateway: said on stderr, with what to change. */
static void say_range(const struct cal_opts *o, const struct smamid_cal *cal, int have_temp,
                      int32_t lo_mdegc, int32_t hi_mdegc)
{
    printf("temperature: the calibration holds over %.1f..%.1f °C (%s)", cal->temp_min_mdegc / 1e3,
           cal->temp_max_mdegc / 1e3, o->have_range ? "declared, --temp-range-c" : "the test's ± --temp-band-c");
    if (!have_temp) {
        printf("; the recording has no temperature: the test taken at %.1f °C (--temp-c)\n",
               o->temp_c);
        return;
    }
    printf("; the test's readings spanned %.1f..%.1f °C\n", lo_mdegc / 1e3, hi_mdegc / 1e3);
    if (lo_mdegc < cal->temp_min_mdegc || hi_mdegc > cal->temp_max_mdegc)
        fprintf(stderr,
                "smamid calibrate: the test's own temperatures (%.1f..%.1f °C) reach outside "
                "the calibration's range (%.1f..%.1f °C): the gateway would flag readings like "
                "them as outside it; widen --temp-band-c or declare --temp-range-c LO,HI\n",
                lo_mdegc / 1e3, hi_mdegc / 1e3, cal->temp_min_mdegc / 1e3,
                cal->temp_max_mdegc / 1e3);
}

struct sixpos {
    struct smamid_stats st[6][3]; /* per face, per axis */
    uint32_t step_q8[3];          /* one count, µg Q8: the σ's rounding; 0 for data in g */
    int64_t temp_sum_mdegc;
    uint64_t temp_n;
    int32_t temp_min_mdegc, temp_max_mdegc; /* valid with temp_n */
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
                  const struct cal_opts *o, struct smamid_cal *ret_cal)
{
    struct smamid_stats up[3], down[3];
    struct smamid_sixpos_result res;
    struct smamid_cal_prep prep;
    int i, f, rc;
    int32_t temp = s->temp_n ? (int32_t)(s->temp_sum_mdegc / (int64_t)s->temp_n)
                             : (int32_t)lround(o->temp_c * 1000);
    char err[512];

    for (i = 0; i < 3; i++) {
        for (f = 0; f < 6; f++) {
            if (faces[f].axis == i && faces[f].sign > 0)
                up[i] = s->st[f][i];
            if (faces[f].axis == i && faces[f].sign < 0)
                down[i] = s->st[f][i];
        }
    }
    rc = smamid_sixpos_solve(up, down, SMAMID_SIXPOS_SPECIFIC_FORCE, s->step_q8, &res);
    if (rc != SMAMID_OK) {
        fprintf(stderr, "smamid calibrate: the six faces give no calibration: %s\n",
                smamid_strerror(rc));
        return TOOL_NO_RESULT;
    }
    if (smamid_sixpos_to_cal(&res, temp, ret_cal) != SMAMID_OK) {
        fprintf(stderr, "smamid calibrate: the result is outside what a calibration may hold\n");
        return TOOL_NO_RESULT;
    }
    set_range(o, ret_cal);
    say_range(o, ret_cal, s->temp_n > 0, s->temp_min_mdegc, s->temp_max_mdegc);
    if (o->cross_from != NULL) {
        /* The six faces fix bias and scale but cannot see the cross-axis
         * terms (on a real consumer part they left 1 gon of tilt at level):
         * a multi-position fit of the same unit supplies them. */
        struct smamid_cal mp;

        if (host_calfile_load(o->cross_from, &mp, err, sizeof(err)) != 0) {
            fprintf(stderr, "smamid calibrate: %s\n", err);
            return TOOL_USAGE;
        }
        if (!(mp.flags & SMAMID_CAL_HAS_CROSS)) {
            fprintf(stderr, "smamid calibrate: %s has no cross-axis terms (make it with "
                            "calibrate multi-position)\n", o->cross_from);
            return TOOL_USAGE;
        }
        memcpy(ret_cal->cross_q30, mp.cross_q30, sizeof(ret_cal->cross_q30));
        ret_cal->flags |= SMAMID_CAL_HAS_CROSS;
        printf("\ncross-axis terms from %s\n", o->cross_from);
    }
    if (smamid_cal_check(ret_cal) != SMAMID_OK) {
        fprintf(stderr, "smamid calibrate: --temp-range-c %.1f %.1f does not hold the test's "
                "%.2f °C\n", o->range_c[0], o->range_c[1], temp / 1000.0);
        return TOOL_USAGE;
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
    if (host_calfile_write(out, ret_cal, unit_name, "six-position", err, sizeof(err)) != 0) {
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
        if (temp != NULL) {
            if (s->temp_n == 0 || temp[k] < s->temp_min_mdegc)
                s->temp_min_mdegc = temp[k];
            if (s->temp_n == 0 || temp[k] > s->temp_max_mdegc)
                s->temp_max_mdegc = temp[k];
            s->temp_sum_mdegc += temp[k];
            s->temp_n++;
        }
    }
}

/* --- from a recording ----------------------------------------------------------- */

#define MAX_STILL 4096

/* Read a recording and find its still stretches; 0, or an exit status (reported). */
static int still_of(const char *path, const struct cal_opts *o, struct tool_series *rec,
                    struct smamid_static_interval *iv, size_t *ret_n,
                    struct tool_still_info *info)
{
    char err[512];
    int rc;

    if (tool_series_read(path, rec, err, sizeof(err)) != 0) {
        fprintf(stderr, "smamid calibrate: %s\n", err);
        return TOOL_USAGE;
    }
    tool_series_report("smamid calibrate", path, rec);
    if (!rec->has_temp)
        printf("  no temperature column: the calibration is for %.1f °C, as declared by "
               "--temp-c\n", o->temp_c);
    rc = tool_still_find(rec, &o->still, iv, MAX_STILL, ret_n, info);
    if (rc != SMAMID_OK) {
        fprintf(stderr, "smamid calibrate: %s: %s\n", path,
                rc == SMAMID_ETOOFEW ? "too short (under 3 s)" : smamid_strerror(rc));
        tool_series_free(rec);
        return TOOL_NO_RESULT;
    }
    if (info->found > MAX_STILL)
        fprintf(stderr, "smamid calibrate: %zu still stretches: the first %d used\n", info->found,
                MAX_STILL);
    if (info->always_moving)
        printf("  noise %.3f / %.3f / %.3f mg (x / y / z); moving throughout: no still "
               "stretch\n", info->noise_ug[0] / 1000, info->noise_ug[1] / 1000,
               info->noise_ug[2] / 1000);
    else
        printf("  noise %.3f / %.3f / %.3f mg (x / y / z); still under about %.3f mg per axis; "
               "%zu still stretches of %.1f s or more\n",
               info->noise_ug[0] / 1000, info->noise_ug[1] / 1000, info->noise_ug[2] / 1000,
               info->thr_std_ug / 1000, *ret_n, o->still.min_s);
    return TOOL_OK;
}

static double span_s(const struct tool_series *r, const struct smamid_static_interval *iv)
{
    return r->t_s[iv->end - 1] - r->t_s[iv->start];
}

static int sixpos_from_csv(const char *path, const char *out, const struct cal_opts *o)
{
    static struct smamid_static_interval iv[MAX_STILL];
    struct tool_still_info info;
    struct tool_series rec;
    struct smamid_cal cal;
    struct sixpos six, *s = &six;
    size_t n = 0, k, best[6] = {0};
    int f, rc;

    memset(s, 0, sizeof(*s));
    rc = still_of(path, o, &rec, iv, &n, &info);
    if (rc != TOOL_OK)
        return rc;
    for (f = 0; f < 3; f++)
        s->step_q8[f] = (uint32_t)lround(rec.step_ug[f] * 256);
    /* the longest still stretch on each face */
    for (k = 0; k < n; k++) {
        double m[3] = {iv[k].axis[0].mean_ug, iv[k].axis[1].mean_ug, iv[k].axis[2].mean_ug};

        f = face_of(m);
        if (f >= 0 && (!s->have[f] || span_s(&rec, &iv[k]) > span_s(&rec, &iv[best[f]]))) {
            s->have[f] = 1;
            best[f] = k;
        }
    }
    {
        /* every face missing at once, and said as what it is: with some faces
         * still for long enough, the others were not recorded (telling to
         * change --min-still-s beside a still stretch of minutes misled) */
        char missing[64] = "", found[160] = "";
        int nmiss = 0, nfound = 0;

        for (f = 0; f < 6; f++) {
            size_t used = strlen(missing), fu = strlen(found);

            if (!s->have[f]) {
                snprintf(missing + used, sizeof(missing) - used, "%s%s", nmiss ? " " : "",
                         faces[f].name);
                nmiss++;
            } else {
                snprintf(found + fu, sizeof(found) - fu, "%s%s %.1f s", nfound ? ", " : "",
                         faces[f].name, span_s(&rec, &iv[best[f]]));
                nfound++;
            }
        }
        if (nmiss > 0 && nfound > 0) {
            fprintf(stderr,
                    "smamid calibrate: %s: no still stretch of %.1f s with %s up; still with %s "
                    "up (%s): the recording does not hold every face. The six-position test "
                    "needs each of +Z -Z +X -X +Y -Y up and still for %.1f s or more\n",
                    path, o->still.min_s, missing, nfound == 1 ? "one face" : "others", found,
                    o->still.min_s);
            tool_series_free(&rec);
            return TOOL_NO_RESULT;
        }
        if (nmiss > 0) {
            fprintf(stderr, "smamid calibrate: %s: no still stretch of %.1f s with any face up\n",
                    path, o->still.min_s);
            tool_still_explain("smamid calibrate", path, &o->still, &info);
            tool_series_free(&rec);
            return TOOL_NO_RESULT;
        }
    }
    for (f = 0; f < 6; f++) {
        printf("  %s: t = %.1f..%.1f s (%.1f s)\n", faces[f].name,
               rec.t_s[iv[best[f]].start] - rec.t_s[0], rec.t_s[iv[best[f]].end - 1] - rec.t_s[0],
               span_s(&rec, &iv[best[f]]));
        add_samples(s, f, (const int32_t(*)[3])rec.ug, iv[best[f]].start, iv[best[f]].end,
                    rec.has_temp ? rec.temp_mdegc : NULL);
    }
    rc = finish(s, out, rec.unit_name[0] ? rec.unit_name : NULL, o, &cal);
    tool_series_free(&rec);
    return rc;
}

/* --- guided, on a live unit ------------------------------------------------------ */

struct live {
    struct host_port *port;
    struct tool_bus *bus;
    struct smamid_reg_identity id;
    struct tool_ring ring;
    struct smamid_conv conv[3];
    struct tool_rec saved; /* every face's samples, for --save-csv */
    const struct cal_opts *opts;
    double floor_norm;     /* the quietest 1-s variance norm seen (µg²), the unit's own noise */
    double qnorm;          /* the variance norm of one count's quantization */
};

/* The next `n` samples in µg (and temperature); 0, or an exit status. */
static int take(struct live *l, size_t n, int32_t (*ug)[3], int32_t *temp, double seconds_total,
                double done_before, int show)
{
    struct tool_rec got;
    size_t have = 0;

    tool_rec_init(&got, &l->id, l->bus->unit);
    while (have < n) {
        double t = host_mono();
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
        tool_sleep(l->ring.poll_s - (host_mono() - t));
    }
    /* what came beyond n belongs to the next call: step the ring back */
    l->ring.next -= (uint32_t)(got.n - n);
    tool_rec_free(&got);
    return 0;
}

/* Still, relative to the unit's own noise (the quietest second seen so far,
 * never below one count's quantization): a noisy consumer part settles as
 * surely as a quiet one. */
static int block_still(struct live *l, double norm)
{
    if (norm < l->floor_norm)
        l->floor_norm = norm > l->qnorm ? norm : l->qnorm;
    return norm <= l->opts->still.k * l->floor_norm;
}

/* How far apart two 1-s means may be on a still unit: 4.5 σ of their
 * difference, and at least MOVED_MG (a real turn is far more). */
static double moved_limit(const double var[3], size_t n)
{
    double worst = 0;
    int i;

    for (i = 0; i < 3; i++)
        worst = var[i] > worst ? var[i] : worst;
    worst = 4.5 * sqrt(2 * worst / (double)n);
    return worst > MOVED_MG * 1000 ? worst : MOVED_MG * 1000;
}

/* Wait until 2 s in a row are still and agree; 0, -1 when it never settles,
 * or an exit status. ug holds the last second. */
static int wait_still(struct live *l, int32_t (*ug)[3], int32_t *temp)
{
    size_t block = l->id.sample_rate_hz;
    double prev[3] = {0, 0, 0};
    int still = 0, blocks, i;

    for (blocks = 0; blocks < 120; blocks++) {
        double mean[3], var[3], norm;
        int rc = take(l, block, ug, temp, 0, 0, 0), agree = 1;

        if (rc != 0)
            return rc;
        norm = tool_block_stats((const int32_t(*)[3])ug, block, mean, var, NULL);
        for (i = 0; i < 3; i++)
            agree &= fabs(mean[i] - prev[i]) <= moved_limit(var, block);
        memcpy(prev, mean, sizeof(prev));
        still = block_still(l, norm) ? (still && agree ? 2 : 1) : 0;
        if (still == 2)
            return 0;
    }
    return -1;
}

static int read_enter(void)
{
    char line[256];

    fflush(stdout);
    /* an Enter typed ahead (while a face was recorded) is not this face's */
    if (isatty(STDIN_FILENO))
        tcflush(STDIN_FILENO, TCIFLUSH);
    return fgets(line, sizeof(line), stdin) != NULL;
}

static void wrong_face(const double m[3], int got, int f)
{
    printf("  the unit reads x %+.3f, y %+.3f, z %+.3f g: that is %s%s, not %s up; "
           "face rejected\n",
           m[0] / 1e6, m[1] / 1e6, m[2] / 1e6, got >= 0 ? "face " : "no face",
           got >= 0 ? faces[got].name : "", faces[f].name);
}

/* The unit opened for a live test: its port, identity, conversions, the
 * floor of its noise and the recording kept for --save-csv. */
static int live_open(struct live *l, struct tool_bus *b, const struct cal_opts *o)
{
    int ex, i;

    memset(l, 0, sizeof(*l));
    l->bus = b;
    l->port = tool_open(b, &ex);
    if (l->port == NULL)
        return ex;
    ex = tool_identity(l->port, b, b->unit, &l->id, 0);
    if (ex != TOOL_OK) {
        host_port_close(l->port);
        l->port = NULL;
        return ex;
    }
    l->opts = o;
    l->floor_norm = INFINITY;
    for (i = 0; i < 3; i++) {
        smamid_conv_init(&l->conv[i], l->id.sens_lsb_per_g[i]);
        l->qnorm += pow(pow(1e6 / l->id.sens_lsb_per_g[i], 2) / 12, 2);
    }
    l->qnorm = sqrt(l->qnorm);
    tool_rec_init(&l->saved, &l->id, b->unit);
    tool_ring_init(&l->ring, &l->id);
    return TOOL_OK;
}

/* A face's recording of total samples, a second (block) at a time, stopped
 * as soon as the unit moves (a mean off the first second's by more than its
 * noise allows) or is shaken. Returns TOOL_OK or an exit status; *moved over
 * *limit says the face is to be recorded again. */
static int record_face(struct live *l, int32_t (*ug)[3], int32_t *temp, size_t total,
                       size_t block, double *moved, double *limit)
{
    double first[3], mean[3], var[3];
    size_t k;
    int rc = 0, i;

    *moved = 0;
    *limit = MOVED_MG * 1000;
    for (k = 0; k < total; k += block) {
        double norm;

        rc = take(l, block, ug + k, temp + k, (double)total / l->id.sample_rate_hz,
                  (double)k / l->id.sample_rate_hz, 1);
        if (rc != 0)
            break;
        norm = tool_block_stats((const int32_t(*)[3])(ug + k), block, k == 0 ? first : mean, var,
                                NULL);
        if (k == 0)
            *limit = moved_limit(var, block);
        else
            for (i = 0; i < 3; i++)
                if (fabs(mean[i] - first[i]) > *moved)
                    *moved = fabs(mean[i] - first[i]);
        block_still(l, norm); /* the floor learns from every still second */
        if (norm > 4 * l->opts->still.k * l->floor_norm && *moved <= *limit)
            *moved = *limit + 1; /* shaken: over 4 k times the unit's noise */
        if (*moved > *limit)
            break;
    }
    tool_progress_end();
    return rc;
}

enum { FACE_ACCEPTED = -1, FACE_AGAIN = -2 }; /* beside TOOL_OK's exit statuses */

/* Face f, from the operator's Enter to its samples added to s (and to the
 * recording kept for --save-csv): FACE_ACCEPTED, FACE_AGAIN (the unit did
 * not settle, moved, or shows another face) or an exit status. */
static int take_face(struct live *l, struct sixpos *s, int f, int32_t (*ug)[3], int32_t *temp,
                     size_t total, size_t block, int save)
{
    double m[3], var[3], moved, limit;
    size_t k;
    int rc, got, i;

    printf("\nface %d of 6: turn the unit so that its %s axis points up, then press Enter ",
           f + 1, faces[f].name);
    if (!read_enter()) {
        fprintf(stderr, "\nsmamid calibrate: no operator (end of input): stopped\n");
        return TOOL_FAILED;
    }
    printf("  waiting for the unit to be still...\n");
    fflush(stdout);
    /* a fresh start: what the ring held belongs to the turn */
    l->ring.have = 0;
    l->ring.lost = 0;
    rc = wait_still(l, ug, temp);
    if (rc > 0)
        return rc;
    if (rc < 0) {
        printf("  the unit does not settle (no 2 s in a row within %.3g x its own noise "
               "in 2 minutes): put it on a firm surface and press Enter\n", l->opts->still.k);
        return FACE_AGAIN;
    }
    /* the face is known as soon as the unit is still: a wrong one is
     * rejected now, not after the whole recording */
    tool_block_stats((const int32_t(*)[3])ug, block, m, var, NULL);
    if ((got = face_of(m)) != f) {
        wrong_face(m, got, f);
        return FACE_AGAIN;
    }
    if ((rc = record_face(l, ug, temp, total, block, &moved, &limit)) != 0)
        return rc;
    if (moved > limit) {
        printf("  the unit moved during the recording (%.1f mg): face %s rejected; hold it "
               "still and press Enter to record it again\n", moved / 1000, faces[f].name);
        return FACE_AGAIN;
    }
    tool_block_stats((const int32_t(*)[3])ug, total, m, var, NULL);
    if ((got = face_of(m)) != f) {
        wrong_face(m, got, f);
        return FACE_AGAIN;
    }
    add_samples(s, f, (const int32_t(*)[3])ug, 0, total, temp);
    for (k = 0; save && k < total; k++) {
        int16_t c[3];

        for (i = 0; i < 3; i++)
            c[i] = (int16_t)lround(ug[k][i] * (double)l->id.sens_lsb_per_g[i] / 1e6);
        tool_rec_push(&l->saved, (uint32_t)l->saved.n, c, temp[k]);
    }
    printf("  face %s: x %+.5f, y %+.5f, z %+.5f g, |g| %.5f: accepted\n", faces[f].name,
           m[0] / 1e6, m[1] / 1e6, m[2] / 1e6, sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2]) / 1e6);
    return FACE_ACCEPTED;
}

/* The calibration written into the unit, applied, read back as valid and
 * saved to its flash. */
static int write_to_unit(struct live *l, const struct smamid_cal *cal)
{
    uint8_t blob[SMAMID_CAL_BLOB_SIZE];
    uint16_t regs[SMAMID_HREG_CAL_COUNT], cmd[1];
    struct smamid_reg_identity id2;
    int detail, unit = l->bus->unit;

    smamid_cal_pack(cal, blob, sizeof(blob));
    smamid_reg_cal_from_blob(blob, sizeof(blob), regs, SMAMID_HREG_CAL_COUNT);
    cmd[0] = SMAMID_CMD_APPLY_CAL;
    if (host_port_write_holding(l->port, unit, SMAMID_HREG_CAL, SMAMID_HREG_CAL_COUNT, regs,
                                &detail) != HOST_IO_OK ||
        host_port_write_holding(l->port, unit, SMAMID_HREG_COMMAND, 1, cmd, &detail) !=
            HOST_IO_OK ||
        tool_identity(l->port, l->bus, unit, &id2, 0) != TOOL_OK ||
        (id2.status & SMAMID_STATUS_CAL_VALID) == 0) {
        fprintf(stderr, "smamid calibrate: the unit did not take the calibration\n");
        return TOOL_FAILED;
    }
    cmd[0] = SMAMID_CMD_SAVE;
    if (host_port_write_holding(l->port, unit, SMAMID_HREG_COMMAND, 1, cmd, &detail) !=
        HOST_IO_OK) {
        fprintf(stderr, "smamid calibrate: the unit applied it but did not save it\n");
        return TOOL_FAILED;
    }
    printf("the unit applies and keeps the calibration\n");
    return TOOL_OK;
}

static int sixpos_live(struct tool_bus *b, const char *out, double seconds, int write_unit,
                       const char *save_csv, const struct cal_opts *o)
{
    struct live l;
    struct sixpos s;
    struct smamid_cal cal;
    int32_t(*ug)[3] = NULL, *temp = NULL;
    size_t total, block;
    int ex, f = 0, i, rc;
    char err[512], name[32];

    if ((ex = live_open(&l, b, o)) != TOOL_OK)
        return ex;
    block = l.id.sample_rate_hz;
    total = (size_t)ceil(seconds * l.id.sample_rate_hz / (double)block) * block;
    ug = malloc(total * sizeof(*ug));
    temp = malloc(total * sizeof(*temp));
    if (ug == NULL || temp == NULL) {
        fprintf(stderr, "smamid calibrate: out of memory\n");
        ex = TOOL_FAILED;
        goto out;
    }
    memset(&s, 0, sizeof(s));
    for (i = 0; i < 3; i++)
        s.step_q8[i] = smamid_conv_step_ug_q8(&l.conv[i]);
    printf("six-position calibration of unit %d (serial %lu): %.0f s on each face\n", b->unit,
           (unsigned long)l.id.serial, (double)total / l.id.sample_rate_hz);
    while (f < 6) {
        rc = take_face(&l, &s, f, ug, temp, total, block, save_csv != NULL);
        if (rc == FACE_ACCEPTED)
            f++;
        else if (rc != FACE_AGAIN) {
            ex = rc;
            break;
        }
    }
    if (tool_stop)
        fprintf(stderr, "\nsmamid calibrate: stopped (Ctrl-C) at face %d of 6: nothing written\n",
                f + 1);
    if (ex == TOOL_OK) {
        snprintf(name, sizeof(name), "serial-%lu", (unsigned long)l.id.serial);
        ex = finish(&s, out, name, o, &cal);
    }
    if (ex == TOOL_OK && save_csv != NULL &&
        tool_rec_write(&l.saved, save_csv, err, sizeof(err)) != 0) {
        fprintf(stderr, "smamid calibrate: %s\n", err);
        ex = TOOL_FAILED;
    }
    if (ex == TOOL_OK && write_unit)
        ex = write_to_unit(&l, &cal);
out: /* one cleanup for every way out (issue 31, point 6: the port was left open) */
    free(ug);
    free(temp);
    tool_rec_free(&l.saved);
    host_port_close(l.port);
    return ex;
}

/* --- multi-position and thermal ----------------------------------------------------- */

static int multipos(const char *path, const char *out, const struct cal_opts *o)
{
    static struct smamid_static_interval iv[MAX_STILL];
    static const double zero[3] = {0, 0, 0};
    struct tool_still_info info;
    struct smamid_multipos_result res;
    struct tool_series rec;
    struct smamid_cal cal;
    double(*x)[3];
    uint32_t sens[3];
    size_t n = 0, k;
    int64_t tsum = 0;
    int32_t tlo = 0, thi = 0;
    int32_t temp;
    char err[512];
    int rc, i;

    rc = still_of(path, o, &rec, iv, &n, &info);
    if (rc != TOOL_OK)
        return rc;
    if (n < 9) {
        fprintf(stderr, "smamid calibrate: %s: %zu still orientations of %.1f s or more; the fit "
                "needs at least 9\n", path, n, o->still.min_s);
        tool_still_explain("smamid calibrate", path, &o->still, &info);
        tool_series_free(&rec);
        return TOOL_NO_RESULT;
    }
    x = malloc(n * sizeof(*x));
    if (x == NULL) {
        fprintf(stderr, "smamid calibrate: out of memory\n");
        tool_series_free(&rec);
        return TOOL_FAILED;
    }
    /* The fit takes the means in each axis's own counts (the readings before
     * any conversion; samples given in g count as 10^6 per g), and the
     * calibration expresses each axis with its own sensitivity. */
    for (i = 0; i < 3; i++)
        sens[i] = rec.sens[i] ? rec.sens[i] : 1000000u;
    for (k = 0; k < n; k++)
        for (i = 0; i < 3; i++)
            x[k][i] = iv[k].axis[i].mean_ug * (double)sens[i] / 1e6;
    for (k = 0; k < rec.n; k++) {
        tsum += rec.temp_mdegc[k];
        if (k == 0 || rec.temp_mdegc[k] < tlo)
            tlo = rec.temp_mdegc[k];
        if (k == 0 || rec.temp_mdegc[k] > thi)
            thi = rec.temp_mdegc[k];
    }
    temp = rec.has_temp ? (int32_t)(tsum / (int64_t)rec.n) : (int32_t)lround(o->temp_c * 1000);
    rc = smamid_multipos_fit((const double(*)[3])x, n, 1.0, NULL, &res);
    if (rc == SMAMID_OK)
        rc = smamid_multipos_to_cal(&res.model, 1.0, zero, sens, temp, &cal);
    if (rc == SMAMID_OK) {
        set_range(o, &cal);
        rc = smamid_cal_check(&cal);
    }
    if (rc == SMAMID_OK)
        say_range(o, &cal, rec.has_temp, tlo, thi);
    free(x);
    if (rc != SMAMID_OK) {
        fprintf(stderr, "smamid calibrate: the %zu still orientations give no calibration: %s\n",
                n, smamid_strerror(rc));
        if (rc == SMAMID_EDEGENERATE)
            fprintf(stderr, "  they leave a direction free: turn the unit to more orientations, "
                            "spread over the sphere, and hold each one still\n");
        tool_series_free(&rec);
        return TOOL_NO_RESULT;
    }
    printf("multi-position fit (9 parameters) of %zu orientations: rms residual %.3f mg, "
           "condition %.0f, %u iterations\n", n, res.rms_residual * 1000, res.condition,
           res.iterations);
    if (rec.sens[0]) {
        printf("  bias B (the file's counts) %.3f %.3f %.3f\n",
               res.model.bias[0] + rec.offset_counts[0], res.model.bias[1] + rec.offset_counts[1],
               res.model.bias[2] + rec.offset_counts[2]);
        printf("  scale K (g per count) %.9g %.9g %.9g\n", res.model.scale[0], res.model.scale[1],
               res.model.scale[2]);
    } else {
        printf("  bias B (mg) %.4f %.4f %.4f\n", res.model.bias[0] / 1e3, res.model.bias[1] / 1e3,
               res.model.bias[2] / 1e3);
        printf("  scale K (g per g) %.9g %.9g %.9g\n", res.model.scale[0] * 1e6,
               res.model.scale[1] * 1e6, res.model.scale[2] * 1e6);
    }
    printf("  misalignment yz %.6f zy %.6f zx %.6f\n", res.model.mis_yz, res.model.mis_zy,
           res.model.mis_zx);
    if (host_calfile_write(out, &cal, rec.unit_name[0] ? rec.unit_name : NULL, "multi-position",
                           err, sizeof(err)) != 0) {
        fprintf(stderr, "smamid calibrate: %s\n", err);
        tool_series_free(&rec);
        return TOOL_FAILED;
    }
    tool_series_free(&rec);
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
        if (host_calfile_load(paths[k], &cals[k], err, sizeof(err)) != 0) {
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
    if (host_calfile_write(out, &fit, NULL, "thermal", err, sizeof(err)) != 0) {
        fprintf(stderr, "smamid calibrate: %s\n", err);
        return TOOL_FAILED;
    }
    printf("wrote %s\n", out);
    return TOOL_OK;
}

static const struct host_opt calibrate_opts[] = {
    {'o', "output", "FILE", "the calibration file to write"},
    TOOL_BUS_OPTS,
    {'s', "seconds", "S", "per face (default 900)"},
    {'w', "write-unit", NULL, "also store it in the unit (applied and saved)"},
    {'S', "save-csv", "FILE", "keep the faces' samples (for --from-csv)"},
    {'F', "from-csv", "FILE",
     "the same on a recording (the longest still stretch\n"
     "of each face), without prompts"},
    {'m', "min-still-s", "S",
     "shortest still stretch of a recording (default 5;\n"
     "multi-position 1)"},
    TOOL_STILL_K_OPT,
    {'t', "temp-c", "T",
     "the session's temperature when the recording has\n"
     "none (default 20)"},
    {'B', "temp-band-c", "B",
     "the calibration holds over the test temperature +- B\n"
     "(default 10; the gateway flags readings outside it)"},
    {'R', "temp-range-c", "LO,HI", "the range it holds over, declared instead"},
    {'X', "cross-from", "FILE",
     "six-position: keep the cross-axis terms of this\n"
     "multi-position calibration of the same unit"},
    HOST_OPT_HELP,
    HOST_OPT_END};

static const char calibrate_head[] =
    "usage: smamid calibrate six-position --port DEV --unit N -o UNIT.cal\n"
    "              [--seconds S] [--write-unit] [--save-csv FILE.csv]\n"
    "       smamid calibrate six-position --from-csv FILE.csv -o UNIT.cal\n"
    "       smamid calibrate multi-position --from-csv FILE.csv -o UNIT.cal\n"
    "       smamid calibrate thermal A.cal B.cal ... -o UNIT.cal\n"
    "       smamid calibrate field [--unit NAME] [--days D] RESULTS.csv\n\n"
    "six-position: the guided IEEE 517 test. It names the face to turn up, waits\n"
    "for Enter and for the unit to be still, records each face (the paper: 15 min;\n"
    "shorter allowed), rejects a face that moved or is the wrong way up, then\n"
    "prints bias, scale factor and noise per axis and |g| on every face, and\n"
    "writes the calibration file (docs/calibration-file.md).\n"
    "multi-position: the still orientations of a recording, 9-parameter fit.\n"
    "thermal: calibrations made at different temperatures -> thermal terms.\n"
    "field: the gateway's in-place thermal fit on a centre export (--help there).\n\n";

/* What calibrate's options say */
struct cal_args {
    const char *out, *csv, *save;
    double seconds;
    int write_unit;
    struct cal_opts o;
};

/* One option: TOOL_OK, or TOOL_USAGE said. */
static int calibrate_option(struct cal_args *a, int opt)
{
    switch (opt) {
    case 'o':
        a->out = optarg;
        return TOOL_OK;
    case 'F':
        a->csv = optarg;
        return TOOL_OK;
    case 'S':
        a->save = optarg;
        return TOOL_OK;
    case 'w':
        a->write_unit = 1;
        return TOOL_OK;
    case 's':
        if (host_parse_double(optarg, 2, 86400, &a->seconds) != 0) {
            fprintf(stderr, "smamid calibrate: --seconds %s: 2..86400\n", optarg);
            return TOOL_USAGE;
        }
        return TOOL_OK;
    case 'm':
    case 'k':
        if (tool_still_option("smamid calibrate", &a->o.still,
                              opt == 'k' ? "still-k" : "min-still-s", optarg) != 0)
            return TOOL_USAGE;
        return TOOL_OK;
    case 't':
        if (host_parse_double(optarg, -100, 200, &a->o.temp_c) != 0) {
            fprintf(stderr, "smamid calibrate: --temp-c %s: -100..200 °C\n", optarg);
            return TOOL_USAGE;
        }
        return TOOL_OK;
    case 'B':
        /* a band under half a degree is a range of about one point: every
         * later reading would be flagged clamped (set_range) */
        if (host_parse_double(optarg, 0.5, 200, &a->o.band_c) != 0) {
            fprintf(stderr,
                    "smamid calibrate: --temp-band-c %s: 0.5..200 °C (a narrower band "
                    "flags every later reading as outside the calibration; give "
                    "--temp-range-c LO,HI for a declared range)\n",
                    optarg);
            return TOOL_USAGE;
        }
        return TOOL_OK;
    case 'X':
        a->o.cross_from = optarg;
        return TOOL_OK;
    case 'R': {
        char tail;

        if (sscanf(optarg, "%lf,%lf%c", &a->o.range_c[0], &a->o.range_c[1], &tail) != 2 ||
            !(a->o.range_c[0] <= a->o.range_c[1]) || a->o.range_c[0] < -100 ||
            a->o.range_c[1] > 200) {
            fprintf(stderr, "smamid calibrate: --temp-range-c %s: LO,HI in °C, e.g. "
                            "-10,40\n", optarg);
            return TOOL_USAGE;
        }
        a->o.have_range = 1;
        return TOOL_OK;
    }
    default:
        fprintf(stderr, "smamid calibrate: see smamid calibrate --help\n");
        return TOOL_USAGE;
    }
}

int tool_calibrate(int argc, char **argv)
{
    static struct host_getopt g;
    struct tool_bus b;
    const char *kind = argc > 1 ? argv[1] : "";
    /* imu_tk keeps stretches of 1 s for its many orientations; a face of the
     * six-position test is held far longer */
    struct cal_args a = {NULL, NULL, NULL, 900, 0,
                         {{TOOL_STILL_K_DEFAULT, strcmp(kind, "multi-position") == 0 ? 1 : 5},
                          20, 10, 0, {0, 0}, NULL}};
    int opt;

    tool_bus_defaults(&b);
    if (strcmp(kind, "field") == 0)
        return tool_calibrate_field(argc - 1, argv + 1);
    if (strcmp(kind, "six-position") != 0 && strcmp(kind, "multi-position") != 0 &&
        strcmp(kind, "thermal") != 0) {
        if (strcmp(kind, "--help") == 0 || strcmp(kind, "-h") == 0) {
            host_usage(stdout, calibrate_head, calibrate_opts, NULL);
            return TOOL_OK;
        }
        host_usage(stderr, calibrate_head, calibrate_opts, NULL);
        return TOOL_USAGE;
    }
    argc--;
    argv++;
    while ((opt = tool_getopt(&g, calibrate_opts, &b, argc, argv)) != -1) {
        if (opt == 'h')
            return tool_calibrate(2, (char *[]){"calibrate", "--help", NULL});
        if (calibrate_option(&a, opt) != TOOL_OK)
            return TOOL_USAGE;
    }
    if (a.out == NULL) {
        fprintf(stderr, "smamid calibrate: -o FILE is required\n");
        return TOOL_USAGE;
    }
    if (strcmp(kind, "thermal") == 0)
        return thermal(argc - optind, argv + optind, a.out);
    if (optind != argc) {
        fprintf(stderr, "smamid calibrate: unexpected %s\n", argv[optind]);
        return TOOL_USAGE;
    }
    if (strcmp(kind, "multi-position") == 0) {
        if (a.csv == NULL) {
            fprintf(stderr, "smamid calibrate multi-position: --from-csv FILE is required "
                            "(record one with smamid record)\n");
            return TOOL_USAGE;
        }
        return multipos(a.csv, a.out, &a.o);
    }
    if (a.csv != NULL)
        return sixpos_from_csv(a.csv, a.out, &a.o);
    if (b.unit == 0) {
        fprintf(stderr, "smamid calibrate six-position: --port and --unit, or --from-csv\n");
        return TOOL_USAGE;
    }
    return sixpos_live(&b, a.out, a.seconds, a.write_unit, a.save, &a.o);
}
