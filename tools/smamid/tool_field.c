/* SPDX-License-Identifier: MIT */
/*
 * smamid calibrate field: the gateway's in-place thermal fit (host_thermal,
 * docs/calibration.md, The field fit), the same code, run offline on a
 * unit's results as the centre exports them (smamid-centre export results):
 * what the fit finds (apparent tilt per °C, its lag, the trend), or why it
 * refuses, for each learning period in the file, and what it leaves of the
 * daily swing on the results after the first fit. For a site whose gateway
 * ran without the fit, a unit whose fit is in doubt, or a period the
 * operator picks after the fact.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "host_ini.h"
#include "host_thermal.h"
#include "tool.h"

#define PI 3.14159265358979323846
#define DAY_S 86400.0
#define MAX_COLS 64

/* the columns this reads, by the export's header names */
enum { C_UNIT, C_TIME_MS, C_TEMP, C_CHANGE, C_CHANGE_RAW, C_N };
static const char *const col_name[C_N] = {"unit", "time_ms", "temperature_c", "change_gon",
                                          "change_raw_gon"};

/* The 24-hour component's amplitude (half its peak to peak) of x over t:
 * what a daily heat leaves, as scripts/bench-field measures it. */
struct daily {
    double n, sx, sc, ss;
};

static void daily_add(struct daily *d, double t_s, double x)
{
    double w = 2 * PI * t_s / DAY_S;

    d->n += 1;
    d->sx += x;
    d->sc += x * cos(w);
    d->ss += x * sin(w);
}

static double daily_amplitude(const struct daily *d)
{
    /* the mean is not removed from the sums: over whole days it cancels, and
     * the caller asks for at least two */
    return d->n > 0 ? 2 * hypot(d->sc, d->ss) / d->n : 0;
}

/* Split a CSV line in place (the export's fields are names and numbers: a
 * quoted one is not of an export). Returns the field count, -1 on a quote. */
static int split(char *line, char **f, int max)
{
    int n = 0;
    char *p = line;

    line[strcspn(line, "\r\n")] = '\0';
    for (;;) {
        if (n == max)
            return n;
        f[n++] = p;
        p += strcspn(p, ",\"");
        if (*p == '"')
            return -1;
        if (*p == '\0')
            return n;
        *p++ = '\0';
    }
}

static int number(const char *s, double *v)
{
    char *end;

    if (*s == '\0')
        return 0;
    errno = 0;
    *v = strtod(s, &end);
    return *end == '\0' && errno == 0 && isfinite(*v) ? 1 : -1;
}

struct opts {
    const char *unit;
    double days, min_range_c, max_trend;
};

/* The header line's columns: TOOL_OK, or TOOL_USAGE said. */
static int header_columns(FILE *f, const char *path, int col[C_N])
{
    char line[4096], *fld[MAX_COLS];
    int nf, i;

    if (fgets(line, sizeof(line), f) == NULL || (nf = split(line, fld, MAX_COLS)) < 0) {
        fprintf(stderr, "smamid calibrate field: %s: no header line (an export of "
                        "smamid-centre export results)\n", path);
        return TOOL_USAGE;
    }
    for (i = 0; i < C_N; i++) {
        int k;

        col[i] = -1;
        for (k = 0; k < nf; k++)
            if (strcmp(fld[k], col_name[i]) == 0)
                col[i] = k;
        if (col[i] < 0 && i != C_CHANGE_RAW) {
            fprintf(stderr, "smamid calibrate field: %s:1: no column %s (an export of "
                            "smamid-centre export results has unit, time_ms, temperature_c and "
                            "change_gon)\n", path, col_name[i]);
            return TOOL_USAGE;
        }
    }
    return TOOL_OK;
}

/* One row of the export: 1 a result with a change (time, temperature and
 * the change before any fit), 0 one to pass over (another unit, one before
 * the baseline), -1 an error said. The first unit met is the one fitted
 * unless --unit names it. */
static int read_row(char *line, const char *path, int lineno, const int col[C_N],
                    const struct opts *o, char first_unit[128], double *t_ms, double *temp,
                    double *change)
{
    char *fld[MAX_COLS];
    int which = col[C_CHANGE_RAW] >= 0 ? C_CHANGE_RAW : C_CHANGE, nf, i, rc;

    nf = split(line, fld, MAX_COLS);
    if (nf < 0) {
        fprintf(stderr, "smamid calibrate field: %s:%d: a quoted field: not an export of "
                        "smamid-centre\n", path, lineno);
        return -1;
    }
    for (i = 0; i < C_N; i++)
        if (col[i] >= nf) {
            fprintf(stderr, "smamid calibrate field: %s:%d: %d fields, the header has more\n",
                    path, lineno, nf);
            return -1;
        }
    if (o->unit != NULL ? strcmp(fld[col[C_UNIT]], o->unit) != 0
                        : (first_unit[0] != '\0' && strcmp(fld[col[C_UNIT]], first_unit) != 0)) {
        if (o->unit != NULL)
            return 0;
        fprintf(stderr, "smamid calibrate field: %s:%d: unit %s after unit %s: say which "
                        "with --unit NAME\n", path, lineno, fld[col[C_UNIT]], first_unit);
        return -1;
    }
    if (first_unit[0] == '\0')
        snprintf(first_unit, 128, "%s", fld[col[C_UNIT]]);
    /* a result before the unit's baseline has no change: it teaches nothing */
    rc = number(fld[col[which]], change);
    if (rc == 0 && which == C_CHANGE_RAW)
        rc = number(fld[col[C_CHANGE]], change);
    if (rc == 0)
        return 0;
    if (rc < 0 || number(fld[col[C_TIME_MS]], t_ms) != 1 || number(fld[col[C_TEMP]], temp) != 1) {
        fprintf(stderr, "smamid calibrate field: %s:%d: time_ms, temperature_c and %s must "
                        "be numbers\n", path, lineno, col_name[which]);
        return -1;
    }
    return 1;
}

/* What the rows gave: the fit, or why none; and the daily amplitude of the
 * change after it, as measured and as compensated. */
static int fit_summary(const char *unit, int rows, double last_t, int raw, int fits, int periods,
                       double fit_end, const struct daily *before, const struct daily *after)
{
    printf("unit %s: %d results with a change over %.2f days (%s)\n", unit[0] ? unit : "-",
           rows, rows ? last_t / DAY_S : 0,
           raw ? "change_raw_gon: the change before any fit the gateway made"
               : "change_gon: as the gateway published it");
    if (fits == 0) {
        printf("no fit: %s\n",
               periods == 0 ? "the results span less than one learning period (--days)"
                            : "every period was refused (above)");
        return TOOL_NO_RESULT;
    }
    if (last_t - fit_end >= 2 * DAY_S)
        printf("after the fit, %.2f days: daily amplitude of the change %.4f gon as measured, "
               "%.4f compensated (ratio %.3f)\n", (last_t - fit_end) / DAY_S,
               daily_amplitude(before), daily_amplitude(after),
               daily_amplitude(before) > 0 ? daily_amplitude(after) / daily_amplitude(before)
                                           : 0);
    else
        printf("after the fit: under two days of results, no daily amplitude\n");
    return TOOL_OK;
}

static int fit_file(const char *path, const struct opts *o)
{
    FILE *f = fopen(path, "r");
    char line[4096], first_unit[128] = "";
    int col[C_N], lineno = 1, fits = 0, periods = 0, rows = 0, got;
    double t0 = NAN, last_t = -INFINITY, fit_end = NAN;
    static struct host_thermal th;
    struct daily before = {0}, after = {0};

    if (f == NULL) {
        fprintf(stderr, "smamid calibrate field: %s: %s\n", path, strerror(errno));
        return TOOL_USAGE;
    }
    if (header_columns(f, path, col) != TOOL_OK) {
        fclose(f);
        return TOOL_USAGE;
    }
    host_thermal_start(&th, o->days * DAY_S, o->min_range_c, o->max_trend);
    while (fgets(line, sizeof(line), f) != NULL) {
        double t_ms, temp, change, raw[2] = {0, 0}, comp[2], t_s;

        lineno++;
        got = read_row(line, path, lineno, col, o, first_unit, &t_ms, &temp, &change);
        if (got < 0) {
            fclose(f);
            return TOOL_USAGE;
        }
        if (got == 0)
            continue;
        if (isnan(t0))
            t0 = t_ms;
        t_s = (t_ms - t0) / 1000;
        if (t_s <= last_t) {
            fprintf(stderr, "smamid calibrate field: %s:%d: time_ms goes back (the export is by "
                            "seq: a gateway's clock was set back?)\n", path, lineno);
            fclose(f);
            return TOOL_USAGE;
        }
        last_t = t_s;
        rows++;
        raw[0] = change;
        if (host_thermal_update(&th, t_s, temp, raw, comp, NULL)) {
            periods++;
            if (th.valid) {
                printf("days %.2f-%.2f: fitted: %+.5f gon/degC (+- %.5f), lag %.2f h, trend "
                       "%+.4f gon/day (+- %.4f), temperature range %.1f degC, residual %.4f gon\n",
                       (t_s - o->days * DAY_S) / DAY_S, t_s / DAY_S, th.k_gon_per_c[0],
                       th.sigma_k[0], host_thermal_tau_s(&th) / 3600, th.trend_gon_day[0],
                       th.sigma_trend[0], th.range_c, th.resid_gon[0]);
                if (fits++ == 0)
                    fit_end = t_s;
                /* one fit, as the gateway keeps it; what follows is judged by it */
                continue;
            }
            printf("days %.2f-%.2f: refused: %s\n", (t_s - o->days * DAY_S) / DAY_S,
                   t_s / DAY_S, th.why);
            continue;
        }
        if (fits > 0 && t_s > fit_end) {
            daily_add(&before, t_s, change);
            daily_add(&after, t_s, comp[0]);
        }
    }
    fclose(f);
    return fit_summary(first_unit, rows, last_t, col[C_CHANGE_RAW] >= 0, fits, periods, fit_end,
                       &before, &after);
}

/* optarg as a number within [lo, hi], or said by the option's name */
static int number_opt(const char *name, double lo, double hi, double *v)
{
    if (host_parse_double(optarg, lo, hi, v) == 0)
        return 0;
    fprintf(stderr, "smamid calibrate field: --%s %s: %g..%g\n", name, optarg, lo, hi);
    return -1;
}

int tool_calibrate_field(int argc, char **argv)
{
    static const struct host_opt opts[] = {
        {'u', "unit", "NAME", "the unit's results (an export may hold several)"},
        {'d', "days", "D", "the learning period (default 7, the gateway's thermal_fit_days)"},
        {'r', "min-range-c", "C", "refused below this swing of temperature (default 3)"},
        {'T', "max-trend", "G",
         "refused beyond this trend, gon/day, and 3 of its\n"
         "standard errors (default 0.02)"},
        HOST_OPT_HELP,
        HOST_OPT_END};
    static const char head[] =
        "usage: smamid calibrate field [--unit NAME] [--days D] RESULTS.csv\n\n"
        "The gateway's in-place thermal fit (docs/calibration.md, The field fit) on a\n"
        "unit's results as smamid-centre export results writes them: for each\n"
        "learning period, the apparent tilt per degC, its lag and the trend, or why it\n"
        "is refused; then what the first fit leaves of the daily swing on the results\n"
        "after it. Exit 5 when no period gives a fit.\n\n";
    static struct host_getopt g;
    struct opts o = {NULL, 7, 3, 0.02};
    int c;

    while ((c = host_getopt(&g, opts, argc, argv)) != -1) {
        switch (c) {
        case 'u':
            o.unit = optarg;
            break;
        case 'd':
            if (number_opt("days", 0.5, 365, &o.days) != 0)
                return TOOL_USAGE;
            break;
        case 'r':
            if (number_opt("min-range-c", 0, 100, &o.min_range_c) != 0)
                return TOOL_USAGE;
            break;
        case 'T':
            if (number_opt("max-trend", 0, 100, &o.max_trend) != 0)
                return TOOL_USAGE;
            break;
        case 'h':
            host_usage(stdout, head, opts, NULL);
            return TOOL_OK;
        default:
            host_usage(stderr, head, opts, NULL);
            return TOOL_USAGE;
        }
    }
    if (optind != argc - 1) {
        host_usage(stderr, head, opts, NULL);
        return TOOL_USAGE;
    }
    return fit_file(argv[optind], &o);
}
