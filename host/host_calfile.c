/* SPDX-License-Identifier: MIT */
/* The calibration text file (docs/calibration-file.md): what the field tool
 * writes and the gateway reads. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "host_calfile.h"
#include "host_ini.h"

struct calparse {
    struct smamid_cal cal;
    int have_format, have_bias, have_scale;
};

static int vec3_i32(struct host_ini *ini, const char *name, const char *value, int32_t out[3])
{
    double v[3];
    int i;

    if (host_parse_doubles(value, v, 3) != 0)
        return host_ini_fail(ini, "%s = %s: three numbers", name, value);
    for (i = 0; i < 3; i++) {
        if (!(fabs(v[i]) < 2e9) || v[i] != floor(v[i]))
            return host_ini_fail(ini, "%s = %s: three integers within ±2e9", name, value);
        out[i] = (int32_t)v[i];
    }
    return 1;
}

/* One of the four per-axis fields, for x, y and z. */
static int axis_field(struct host_ini *ini, struct smamid_cal *c, int field, const char *name,
                      const char *value)
{
    int32_t v[3];
    int i;

    if (!vec3_i32(ini, name, value, v))
        return 0;
    for (i = 0; i < 3; i++) {
        struct smamid_cal_axis *a = &c->axis[i];

        if (field == 0)
            a->bias_ug = v[i];
        else if (field == 1)
            a->scale_ppb = v[i];
        else if (field == 2)
            a->bias_tc_ng_per_degc = v[i];
        else
            a->scale_tc_ppb_per_degc = v[i];
    }
    return 1;
}

static int handler(struct host_ini *ini, const char *section, const char *name, const char *value)
{
    struct calparse *p = ini->user;
    struct smamid_cal *c = &p->cal;
    double v[9];
    int i, j;

    if (strcmp(section, "calibration") != 0)
        return host_ini_fail(ini, "[%s]: expected [calibration]", section);
    if (strcmp(name, "format") == 0) {
        if (strcmp(value, "1") != 0)
            return host_ini_fail(ini, "format = %s: this gateway reads format 1", value);
        p->have_format = 1;
        return 1;
    }
    if (strcmp(name, "unit") == 0 || strcmp(name, "created") == 0 || strcmp(name, "method") == 0)
        return 1; /* informative */
    if (strcmp(name, "ref_temp_c") == 0) {
        if (host_parse_double(value, -200, 200, &v[0]) != 0)
            return host_ini_fail(ini, "ref_temp_c = %s: °C, −200..200", value);
        c->ref_temp_mdegc = (int32_t)lround(v[0] * 1000);
        return 1;
    }
    if (strcmp(name, "temp_range_c") == 0) {
        if (host_parse_doubles(value, v, 2) != 0 || !(v[0] <= v[1]) || fabs(v[0]) > 200 ||
            fabs(v[1]) > 200)
            return host_ini_fail(ini, "temp_range_c = %s: MIN MAX in °C, MIN ≤ MAX", value);
        c->temp_min_mdegc = (int32_t)lround(v[0] * 1000);
        c->temp_max_mdegc = (int32_t)lround(v[1] * 1000);
        return 1;
    }
    if (strcmp(name, "bias_ug") == 0) {
        p->have_bias = 1;
        return axis_field(ini, c, 0, name, value);
    }
    if (strcmp(name, "scale_ppb") == 0) {
        p->have_scale = 1;
        return axis_field(ini, c, 1, name, value);
    }
    if (strcmp(name, "bias_tc_ng_per_c") == 0) {
        c->flags |= SMAMID_CAL_HAS_THERMAL;
        return axis_field(ini, c, 2, name, value);
    }
    if (strcmp(name, "scale_tc_ppb_per_c") == 0) {
        c->flags |= SMAMID_CAL_HAS_THERMAL;
        return axis_field(ini, c, 3, name, value);
    }
    if (strcmp(name, "cross") == 0) {
        if (host_parse_doubles(value, v, 9) != 0)
            return host_ini_fail(ini, "cross = %s: nine numbers, row-major", value);
        for (i = 0; i < 3; i++)
            for (j = 0; j < 3; j++) {
                if (!(fabs(v[3 * i + j]) < 1.9))
                    return host_ini_fail(ini, "cross = %s: entries within ±1.9", value);
                c->cross_q30[i][j] = (int32_t)lround(v[3 * i + j] * SMAMID_Q30_ONE);
            }
        c->flags |= SMAMID_CAL_HAS_CROSS;
        return 1;
    }
    return host_ini_fail(ini,
                         "unknown key \"%s\" (format, unit, ref_temp_c, temp_range_c, bias_ug, "
                         "scale_ppb, bias_tc_ng_per_c, scale_tc_ppb_per_c, cross)",
                         name);
}

int host_calfile_load(const char *path, struct smamid_cal *cal, char *err, size_t errlen)
{
    struct calparse p;
    int rc;

    memset(&p, 0, sizeof(p));
    smamid_cal_identity(&p.cal);
    if (host_ini_parse(path, handler, &p, err, errlen) != 0)
        return -1;
    if (!p.have_format || !p.have_bias || !p.have_scale) {
        snprintf(err, errlen, "%s: format, bias_ug and scale_ppb are required", path);
        return -1;
    }
    rc = smamid_cal_check(&p.cal);
    if (rc != SMAMID_OK) {
        snprintf(err, errlen, "%s: %s (scale above −5e8 and below 1e9 ppb, cross diagonal 0.5..1.5, "
                              "off-diagonal within ±0.25)",
                 path, smamid_strerror(rc));
        return -1;
    }
    *cal = p.cal;
    return 0;
}

int host_calfile_write(const char *path, const struct smamid_cal *cal, const char *unit,
                       const char *method, char *err, size_t errlen)
{
    char tmp[HOST_PATH_MAX + 8], when[32];
    time_t now = time(NULL);
    struct tm tm;
    FILE *f;
    int i, rc = smamid_cal_check(cal);

    if (rc != SMAMID_OK) {
        snprintf(err, errlen, "%s: the calibration fails its checks: %s", path,
                 smamid_strerror(rc));
        return -1;
    }
    gmtime_r(&now, &tm);
    strftime(when, sizeof(when), "%Y-%m-%dT%H:%M:%SZ", &tm);
    /* written aside and renamed: a reader never sees half a file */
    snprintf(tmp, sizeof(tmp), "%s.tmp", path);
    f = fopen(tmp, "w");
    if (f == NULL) {
        snprintf(err, errlen, "%s: %s", tmp, strerror(errno));
        return -1;
    }
    fprintf(f, "# smamid calibration file (docs/calibration-file.md)\n[calibration]\nformat = 1\n");
    if (unit != NULL)
        fprintf(f, "unit = %s\n", unit);
    fprintf(f, "created = %s\n", when);
    if (method != NULL)
        fprintf(f, "method = %s\n", method);
    fprintf(f, "ref_temp_c = %.3f\ntemp_range_c = %.3f %.3f\n", cal->ref_temp_mdegc / 1000.0,
            cal->temp_min_mdegc / 1000.0, cal->temp_max_mdegc / 1000.0);
    fprintf(f, "bias_ug = %ld %ld %ld\n", (long)cal->axis[0].bias_ug, (long)cal->axis[1].bias_ug,
            (long)cal->axis[2].bias_ug);
    fprintf(f, "scale_ppb = %ld %ld %ld\n", (long)cal->axis[0].scale_ppb,
            (long)cal->axis[1].scale_ppb, (long)cal->axis[2].scale_ppb);
    if (cal->flags & SMAMID_CAL_HAS_THERMAL) {
        fprintf(f, "bias_tc_ng_per_c = %ld %ld %ld\n", (long)cal->axis[0].bias_tc_ng_per_degc,
                (long)cal->axis[1].bias_tc_ng_per_degc, (long)cal->axis[2].bias_tc_ng_per_degc);
        fprintf(f, "scale_tc_ppb_per_c = %ld %ld %ld\n",
                (long)cal->axis[0].scale_tc_ppb_per_degc, (long)cal->axis[1].scale_tc_ppb_per_degc,
                (long)cal->axis[2].scale_tc_ppb_per_degc);
    }
    if (cal->flags & SMAMID_CAL_HAS_CROSS) {
        fprintf(f, "cross =");
        for (i = 0; i < 9; i++)
            fprintf(f, " %.9f", cal->cross_q30[i / 3][i % 3] / (double)SMAMID_Q30_ONE);
        fprintf(f, "\n");
    }
    if (fflush(f) != 0 || fsync(fileno(f)) != 0 || fclose(f) != 0 || rename(tmp, path) != 0) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        remove(tmp);
        return -1;
    }
    return 0;
}
