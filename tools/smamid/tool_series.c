/* SPDX-License-Identifier: MIT */
/*
 * Reading a recording (docs/recording-csv.md): smamid record's files, and
 * other loggers' files given a few header lines (samples in counts, g or
 * m/s², any column order, no temperature, jittery timestamps, lost samples).
 * Every analysis takes time from t_s or seq, never from the sample index.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "host_ini.h"
#include "tool.h"

#define STANDARD_GRAVITY 9.80665 /* m/s², CGPM 1901: the default for m/s² input */
#define MAX_RATE_HZ 100000.0
#define MAX_G 2000.0 /* µg in int32_t reach 2147 g */

enum col { COL_SEQ, COL_T, COL_X, COL_Y, COL_Z, COL_TEMP, COL_OTHER };
enum unit { UNIT_COUNTS, UNIT_G, UNIT_MPS2 };

struct reader {
    const char *path;
    char *err;
    size_t errlen;
    int lineno;
    enum unit unit;
    double g_mps2, offset[3], sens_d[3];
    int have_sens, have_rate;
    int ncol;
    enum col cols[32];
    struct smamid_conv conv[3];
    uint32_t seq0, last_seq;
};

static int fail(struct reader *rd, const char *fmt, const char *a, const char *b)
{
    char msg[256];

    snprintf(msg, sizeof(msg), fmt, a, b);
    if (rd->lineno > 0)
        snprintf(rd->err, rd->errlen, "%s:%d: %s", rd->path, rd->lineno, msg);
    else
        snprintf(rd->err, rd->errlen, "%s: %s", rd->path, msg);
    return -1;
}

/* One value or three, blank-separated (the same for every axis when one). */
static int one_or_three(const char *v, double out[3])
{
    if (host_parse_doubles(v, out, 3) == 0)
        return 0;
    if (host_parse_double(v, -1e300, 1e300, &out[0]) != 0)
        return -1;
    out[1] = out[2] = out[0];
    return 0;
}

static char *trim(char *s)
{
    char *e;

    while (*s == ' ' || *s == '\t')
        s++;
    e = s + strlen(s);
    while (e > s && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\r' || e[-1] == '\n'))
        *--e = '\0';
    return s;
}

/* Days from 1970-01-01 to a date of the proleptic Gregorian calendar (H.
 * Hinnant's days_from_civil): timegm is not POSIX, and mktime is local. */
static long long days_from_civil(int y, int m, int d)
{
    long long era, yoe, doy;

    y -= m <= 2;
    era = (y >= 0 ? y : y - 399) / 400;
    yoe = y - era * 400;
    doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
    return era * 146097 + yoe * 365 + yoe / 4 - yoe / 100 + doy - 719468;
}

/* "# key = value": known keys are checked, anything else is a comment. */
static int header_line(struct reader *rd, struct tool_series *s, char *line)
{
    char *eq = strchr(line, '='), *key, *val;
    long l;
    double d[3];
    int i;

    if (eq == NULL)
        return 0;
    *eq = '\0';
    key = trim(line + 1);
    val = trim(eq + 1);
    if (strcmp(key, "sample_rate_hz") == 0) {
        if (host_parse_double(val, 1e-6, MAX_RATE_HZ, &s->rate_hz) != 0)
            return fail(rd, "sample_rate_hz = %s: a rate in Hz, above 0 and at most 100000", val,
                        "");
        rd->have_rate = 1;
    } else if (strcmp(key, "sens_lsb_per_g") == 0) {
        if (one_or_three(val, d) != 0)
            return fail(rd, "sens_lsb_per_g = %s: one or three sensitivities (counts per g)", val,
                        "");
        for (i = 0; i < 3; i++) {
            if (d[i] != floor(d[i]) || d[i] < SMAMID_SENS_MIN_LSB_PER_G ||
                d[i] > SMAMID_SENS_MAX_LSB_PER_G)
                return fail(rd, "sens_lsb_per_g = %s: whole counts per g, 100..65535 (for other "
                                "sensitivities give the samples in g: # unit = g)", val, "");
            rd->sens_d[i] = d[i];
        }
        rd->have_sens = 1;
    } else if (strcmp(key, "unit") == 0) {
        if (strcmp(val, "counts") == 0)
            rd->unit = UNIT_COUNTS;
        else if (strcmp(val, "g") == 0)
            rd->unit = UNIT_G;
        else if (strcmp(val, "m/s2") == 0 || strcmp(val, "m/s^2") == 0)
            rd->unit = UNIT_MPS2;
        else
            return fail(rd, "unit = %s: counts, g or m/s2", val, "");
    } else if (strcmp(key, "g_mps2") == 0) {
        if (host_parse_double(val, 9.7, 9.9, &rd->g_mps2) != 0)
            return fail(rd, "g_mps2 = %s: the local gravity, 9.7..9.9 m/s²", val, "");
    } else if (strcmp(key, "offset_counts") == 0) {
        if (one_or_three(val, rd->offset) != 0 || fabs(rd->offset[0]) > 65536 ||
            fabs(rd->offset[1]) > 65536 || fabs(rd->offset[2]) > 65536)
            return fail(rd, "offset_counts = %s: one or three zeros in counts (32768 for "
                            "unsigned 16-bit data)", val, "");
    } else if (strcmp(key, "cut") == 0) {
        snprintf(s->cut, sizeof(s->cut), "%s", val);
    } else if (strcmp(key, "address") == 0) {
        if (host_parse_long(val, 0, 255, &l) != 0)
            return fail(rd, "address = %s: 0..255", val, "");
        s->address = (int)l;
    } else if (strcmp(key, "start_utc") == 0) {
        int y, mo, day, h, mi, sec;
        char z = 0, tail;

        if (sscanf(val, "%4d-%2d-%2dT%2d:%2d:%2d%c%c", &y, &mo, &day, &h, &mi, &sec, &z, &tail) !=
                7 || z != 'Z' || y < 1970 || mo < 1 || mo > 12 || day < 1 || day > 31 || h > 23 ||
            mi > 59 || sec > 60 || h < 0 || mi < 0 || sec < 0)
            return fail(rd, "start_utc = %s: the first sample's time, UTC, as "
                        "2026-12-24T10:30:00Z", val, "");
        s->start_unix = days_from_civil(y, mo, day) * 86400LL + h * 3600 + mi * 60 + sec;
        s->has_start = 1;
    } else if (strcmp(key, "serial") == 0) {
        double v; /* 32 bits do not fit a long on a 32-bit target */

        if (host_parse_double(val, 0, 4294967295.0, &v) != 0 || v != floor(v))
            return fail(rd, "serial = %s: 0..4294967295", val, "");
        s->serial = (uint32_t)v;
        s->has_serial = 1;
    }
    return 0;
}

static int columns_line(struct reader *rd, struct tool_series *s, char *line)
{
    static const char *const names[] = {"seq", "t_s", "x", "y", "z", "temp_c"};
    char *save = NULL, *tok;
    int seen[COL_OTHER] = {0}, k;

    rd->ncol = 0;
    for (tok = strtok_r(line, ",", &save); tok != NULL; tok = strtok_r(NULL, ",", &save)) {
        char *name = trim(tok);
        enum col c = COL_OTHER;

        if (rd->ncol == (int)(sizeof(rd->cols) / sizeof(rd->cols[0])))
            return fail(rd, "more than 32 columns", "", "");
        for (k = 0; k < COL_OTHER; k++)
            if (strcmp(name, names[k]) == 0)
                c = (enum col)k;
        if (c != COL_OTHER && seen[c]++)
            return fail(rd, "column %s twice", name, "");
        rd->cols[rd->ncol++] = c;
    }
    if (!seen[COL_X] || !seen[COL_Y] || !seen[COL_Z])
        return fail(rd, "the column line names x, y and z (and any of seq, t_s, temp_c; "
                        "other columns are ignored)", "", "");
    s->has_seq = seen[COL_SEQ];
    s->has_t = seen[COL_T];
    s->has_temp = seen[COL_TEMP];
    if (!s->has_t && !s->has_seq && !rd->have_rate)
        return fail(rd, "no t_s or seq column and no # sample_rate_hz: the samples' times are "
                        "unknown", "", "");
    if ((s->has_seq || !s->has_t) && !rd->have_rate)
        return fail(rd, "a seq column, or no t_s, needs # sample_rate_hz", "", "");
    if (rd->unit == UNIT_COUNTS && !rd->have_sens)
        return fail(rd, "samples in counts need # sens_lsb_per_g (or give them in g: # unit = g)",
                    "", "");
    for (k = 0; k < 3; k++) {
        if (rd->unit == UNIT_COUNTS) {
            s->sens[k] = (unsigned)rd->sens_d[k];
            smamid_conv_init(&rd->conv[k], s->sens[k]);
            s->step_ug[k] = 1e6 / rd->sens_d[k];
        }
        s->offset_counts[k] = rd->unit == UNIT_COUNTS ? rd->offset[k] : 0;
    }
    return 0;
}

static int grow(struct tool_series *s)
{
    size_t cap = s->cap ? s->cap * 2 : 65536;
    double *t = realloc(s->t_s, cap * sizeof(*t));
    int32_t(*u)[3] = t ? realloc(s->ug, cap * sizeof(*u)) : NULL;
    int32_t *tc = u ? realloc(s->temp_mdegc, cap * sizeof(*tc)) : NULL;
    uint32_t *q = tc ? realloc(s->seq, cap * sizeof(*q)) : NULL;

    if (t)
        s->t_s = t;
    if (u)
        s->ug = u;
    if (tc)
        s->temp_mdegc = tc;
    if (q == NULL)
        return -1;
    s->seq = q;
    s->cap = cap;
    return 0;
}

static int sample_line(struct reader *rd, struct tool_series *s, char *line)
{
    char *save = NULL, *tok;
    double v[COL_OTHER] = {0};
    int k = 0, a;

    for (tok = strtok_r(line, ",", &save); tok != NULL; tok = strtok_r(NULL, ",", &save), k++) {
        char *f = trim(tok), *end;
        double d;

        if (k >= rd->ncol)
            return fail(rd, "more values than columns", "", "");
        if (rd->cols[k] == COL_OTHER)
            continue;
        errno = 0;
        d = strtod(f, &end);
        if (end == f || *end != '\0' || errno != 0 || !isfinite(d))
            return fail(rd, "\"%s\" is not a number", f, "");
        v[rd->cols[k]] = d;
    }
    if (k != rd->ncol)
        return fail(rd, "fewer values than columns", "", "");
    if (s->n == s->cap && grow(s) != 0)
        return fail(rd, "out of memory", "", "");
    for (a = 0; a < 3; a++) {
        double x = v[COL_X + a];
        char what[2] = {(char)('x' + a), '\0'};

        if (rd->unit == UNIT_COUNTS) {
            double c = x - rd->offset[a];
            int32_t ug;

            if (c != floor(c) || fabs(c) > SMAMID_COUNTS_MAX)
                return fail(rd, "%s: whole counts within ±32768 of offset_counts", what, "");
            smamid_counts_to_ug(&rd->conv[a], (int32_t)c, &ug);
            s->ug[s->n][a] = ug;
        } else {
            double g = rd->unit == UNIT_G ? x : x / rd->g_mps2;

            if (!(fabs(g) <= MAX_G))
                return fail(rd, "%s: beyond ±2000 g", what, "");
            s->ug[s->n][a] = (int32_t)lround(g * 1e6);
        }
    }
    if (s->has_temp) {
        if (!(fabs(v[COL_TEMP]) < 1000))
            return fail(rd, "temp_c beyond ±1000 °C", "", "");
        s->temp_mdegc[s->n] = (int32_t)lround(v[COL_TEMP] * 1000);
    } else {
        s->temp_mdegc[s->n] = 0;
    }
    if (s->has_seq) {
        if (v[COL_SEQ] != floor(v[COL_SEQ]) || v[COL_SEQ] < 0 || v[COL_SEQ] > 4294967295.0)
            return fail(rd, "seq: a whole number 0..4294967295", "", "");
        s->seq[s->n] = (uint32_t)v[COL_SEQ];
        if (s->n > 0 && s->seq[s->n] <= s->seq[s->n - 1])
            return fail(rd, "seq does not increase (a restart of the unit: split the file there)",
                        "", "");
    } else {
        s->seq[s->n] = (uint32_t)s->n;
    }
    if (s->has_t) {
        s->t_s[s->n] = v[COL_T];
        if (s->n > 0 && s->t_s[s->n] < s->t_s[s->n - 1])
            return fail(rd, "t_s goes back in time", "", "");
    } else {
        s->t_s[s->n] = s->has_seq ? (s->seq[s->n] - s->seq[0]) / s->rate_hz
                                  : (double)s->n / s->rate_hz;
    }
    s->n++;
    return 0;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;

    return (x > y) - (x < y);
}

/* A logger's clock that stamps samples in bursts (read by the host a few at
 * a time: steps of a fraction of the period, then one of several) has a
 * median step far below the period: taken as the rate, it read a 99.3 Hz
 * recording at 460-490 Hz and called 80 % of it lost. Real gaps are rare
 * steps on an even clock, and each one puts the samples behind a line at
 * the mean rate for good; bursts keep them within a few periods of it. So:
 * when many steps look like gaps (more than one in ten) and the samples
 * stay within BURST_MAX_PERIODS of the mean rate's line, the clock is
 * bursty and the rate is the file's mean. */
#define BURST_GAP_SHARE 0.1
#define BURST_MAX_PERIODS 50.0

static int bursty(const struct tool_series *s, double median_rate)
{
    double span = s->t_s[s->n - 1] - s->t_s[0], mean_rate, worst = 0;
    size_t i, gaps = 0;

    if (!(span > 0))
        return 0;
    mean_rate = (double)(s->n - 1) / span;
    for (i = 1; i < s->n; i++)
        gaps += (s->t_s[i] - s->t_s[i - 1]) * median_rate >= 1.5;
    if ((double)gaps < BURST_GAP_SHARE * (double)(s->n - 1) || mean_rate * 1.5 > median_rate)
        return 0;
    for (i = 0; i < s->n; i++) {
        double off = fabs(s->t_s[i] - s->t_s[0] - (double)i / mean_rate) * mean_rate;

        worst = off > worst ? off : worst;
    }
    return worst <= BURST_MAX_PERIODS;
}

/* The rate from the timestamps (their median step: jitter and gaps do not
 * move it; the mean one of a bursty clock), then the samples lost: seq
 * jumps, or steps of an even clock well over one period. */
static int timing(struct reader *rd, struct tool_series *s)
{
    size_t i;

    if (!rd->have_rate) {
        double *dt;

        if (s->n < 3)
            return fail(rd, "too few samples to measure the rate from t_s (give # sample_rate_hz)",
                        "", "");
        dt = malloc((s->n - 1) * sizeof(*dt));
        if (dt == NULL)
            return fail(rd, "out of memory", "", "");
        for (i = 1; i < s->n; i++)
            dt[i - 1] = s->t_s[i] - s->t_s[i - 1];
        qsort(dt, s->n - 1, sizeof(*dt), cmp_double);
        s->median_step_s = dt[(s->n - 1) / 2];
        s->rate_hz = s->median_step_s > 0 ? 1.0 / s->median_step_s : 0;
        free(dt);
        if (s->rate_hz > 0 && bursty(s, s->rate_hz)) {
            s->burst_clock = 1;
            s->rate_hz = (double)(s->n - 1) / (s->t_s[s->n - 1] - s->t_s[0]);
        }
        if (!(s->rate_hz > 0 && s->rate_hz <= MAX_RATE_HZ))
            return fail(rd, "t_s does not give a rate (the median step is 0): give "
                            "# sample_rate_hz", "", "");
        s->rate_from_t = 1;
    }
    for (i = 1; i < s->n; i++) {
        double jump = s->has_seq ? (double)(s->seq[i] - s->seq[i - 1])
                                 : (s->t_s[i] - s->t_s[i - 1]) * s->rate_hz;

        if (jump >= 1.5 && (s->has_seq || !s->burst_clock)) {
            s->lost += (unsigned long)llround(jump) - 1;
            s->gaps++;
        }
    }
    return 0;
}

int tool_series_read(const char *path, struct tool_series *s, char *err, size_t errlen)
{
    struct reader rd;
    FILE *f;
    char *line = NULL;
    size_t cap = 0;
    ssize_t len;
    int rc = 0, have_cols = 0;

    memset(s, 0, sizeof(*s));
    memset(&rd, 0, sizeof(rd));
    rd.path = path;
    rd.err = err;
    rd.errlen = errlen;
    rd.g_mps2 = STANDARD_GRAVITY;
    f = fopen(path, "r");
    if (f == NULL) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        return -1;
    }
    while (rc == 0 && (len = getline(&line, &cap, f)) != -1) {
        char *l;

        rd.lineno++;
        if ((size_t)len != strlen(line)) {
            rc = fail(&rd, "a NUL byte: not a text file", "", "");
            break;
        }
        l = trim(line);
        if (*l == '\0')
            continue;
        if (*l == '#')
            rc = have_cols ? 0 : header_line(&rd, s, l);
        else if (!have_cols) {
            rc = columns_line(&rd, s, l);
            have_cols = 1;
        } else
            rc = sample_line(&rd, s, l);
    }
    free(line);
    if (rc == 0 && ferror(f))
        rc = fail(&rd, "%s", strerror(errno), "");
    fclose(f);
    rd.lineno = 0;
    if (rc == 0 && !have_cols)
        rc = fail(&rd, "no column line (e.g. seq,t_s,x,y,z,temp_c)", "", "");
    if (rc == 0 && s->n == 0)
        rc = fail(&rd, "no samples", "", "");
    if (rc == 0)
        rc = timing(&rd, s);
    if (rc != 0) {
        tool_series_free(s);
        return -1;
    }
    if (s->has_serial)
        snprintf(s->unit_name, sizeof(s->unit_name), "serial-%lu", (unsigned long)s->serial);
    else if (s->address > 0)
        snprintf(s->unit_name, sizeof(s->unit_name), "address-%d", s->address);
    return 0;
}

void tool_series_free(struct tool_series *s)
{
    free(s->t_s);
    free(s->ug);
    free(s->temp_mdegc);
    free(s->seq);
    memset(s, 0, sizeof(*s));
}

int tool_series_calibrate(struct tool_series *s, const struct smamid_cal *cal)
{
    struct smamid_cal_prep prep;
    int32_t prepared_for = 0;
    size_t k;
    int have = 0;

    for (k = 0; k < s->n; k++) {
        int32_t t = s->has_temp ? s->temp_mdegc[k] : cal->ref_temp_mdegc, out[3];

        if (!have || t != prepared_for) {
            int rc = smamid_cal_prepare(cal, t, &prep);

            if (rc < 0)
                return rc;
            prepared_for = t;
            have = 1;
        }
        smamid_cal_apply(&prep, s->ug[k], out);
        memcpy(s->ug[k], out, sizeof(out));
    }
    return SMAMID_OK;
}

void tool_series_report(const char *prog, const char *path, const struct tool_series *s)
{
    double span = s->n ? s->t_s[s->n - 1] - s->t_s[0] : 0;

    printf("%s: %zu samples at %.6g Hz%s over %.1f s%s\n", path, s->n, s->rate_hz,
           s->rate_from_t ? " (from t_s)" : "", span, s->has_temp ? "" : ", no temperature");
    if (s->burst_clock)
        fprintf(stderr,
                "%s: NOTE: %s: t_s comes in bursts (median step %.3g ms, mean rate %.6g Hz): "
                "the rate is the mean over the file, and short and long steps are the "
                "logger's reads, not lost samples (give # sample_rate_hz to say otherwise)\n",
                prog, path, s->median_step_s * 1000, s->rate_hz);
    if (s->cut[0] != '\0')
        fprintf(stderr, "%s: WARNING: %s: the recording was cut: %s\n", prog, path, s->cut);
    if (s->lost > 0)
        fprintf(stderr,
                "%s: WARNING: %s: %lu samples lost in %lu gaps (%.1f %% of the recording); "
                "times are taken from %s, so plateaus keep their real times and lengths\n",
                prog, path, s->lost, s->gaps, 100.0 * (double)s->lost / (double)(s->lost + s->n),
                s->has_seq ? "seq" : "t_s");
}
