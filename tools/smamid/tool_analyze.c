/* SPDX-License-Identifier: MIT */
/*
 * smamid analyze: the paper's variometric analysis of a recording. Finds the
 * still plateaus, averages them, computes the change of tilt of each against
 * the first by each method and, given the imposed angles, the residuals and
 * their mean and maximum per method; --plot draws the paper's figures with
 * gnuplot (measured against imposed, residuals, and the time series with the
 * plateaus shaded).
 */
#define _POSIX_C_SOURCE 200809L
#include <signal.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "host_ini.h"
#include "host_window.h"
#include "tool.h"

#define MAX_PLATEAUS 1024
#define MAX_METHODS 5

static const struct {
    const char *name, *label;
    enum smamid_tilt_method m;
    enum smamid_ref_mode mode;
} method_table[] = {
    /* the paper's offset method for its three; a difference of angles for the others */
    {"x", "x (eq.6)", SMAMID_TILT_UNI_H1, SMAMID_REF_OFFSET},
    {"z", "z (eq.8)", SMAMID_TILT_UNI_V, SMAMID_REF_OFFSET},
    {"biaxial", "bi-axial (eq.9)", SMAMID_TILT_BI_H1, SMAMID_REF_OFFSET},
    {"triaxial", "tri-axial", SMAMID_TILT_PITCH, SMAMID_REF_ANGLE},
    {"y", "y", SMAMID_TILT_UNI_H2, SMAMID_REF_OFFSET},
};

struct analysis {
    size_t n;                              /* plateaus */
    struct smamid_static_interval iv[MAX_PLATEAUS];
    int nm, method[MAX_METHODS];
    double change[MAX_PLATEAUS][MAX_METHODS], sigma[MAX_PLATEAUS][MAX_METHODS];
    int ok[MAX_PLATEAUS][MAX_METHODS];
    double pitch[MAX_PLATEAUS];            /* each plateau's own tri-axial pitch, gon */
    int nexp;
    double imposed[MAX_PLATEAUS];          /* change of plateau j, gon */
    uint32_t noise_ug_q8[3];               /* the part's, for the σ (0 unknown) */
    int calibrated;                        /* samples no longer on the code grid */
};

static int parse_methods(const char *s, struct analysis *a)
{
    char buf[128], *save = NULL, *tok;
    size_t k;

    snprintf(buf, sizeof(buf), "%s", s);
    a->nm = 0;
    for (tok = strtok_r(buf, ",", &save); tok != NULL; tok = strtok_r(NULL, ",", &save)) {
        for (k = 0; k < sizeof(method_table) / sizeof(method_table[0]); k++)
            if (strcmp(tok, method_table[k].name) == 0)
                break;
        if (k == sizeof(method_table) / sizeof(method_table[0]) || a->nm == MAX_METHODS) {
            fprintf(stderr, "smamid analyze: --method %s: a list of x, y, z, biaxial, triaxial\n",
                    s);
            return -1;
        }
        a->method[a->nm++] = (int)k;
    }
    return a->nm > 0 ? 0 : -1;
}

/* "FIRST:LAST:STEP" (gon): the imposed angles of the plateaus, in order. */
static int parse_expected(const char *s, int zenith, struct analysis *a)
{
    double first, last, step;
    char tail;
    int j;

    if (sscanf(s, "%lf:%lf:%lf%c", &first, &last, &step, &tail) != 3 || step == 0 ||
        (last - first) / step < 0 || (last - first) / step >= MAX_PLATEAUS) {
        fprintf(stderr, "smamid analyze: --expected %s: FIRST:LAST:STEP in gon, e.g. 300:284:-1\n",
                s);
        return -1;
    }
    a->nexp = (int)floor((last - first) / step + 1e-9) + 1;
    for (j = 0; j < a->nexp; j++) {
        double angle = first + j * step;

        /* a theodolite's zenith falls as the unit tilts towards +x */
        a->imposed[j] = zenith ? first - angle : angle - first;
    }
    return 0;
}

/* A plateau as the library estimates it (smamid_mean_estimate): on the
 * file's code grid, de-quantized when the part's noise is known; samples
 * given in g are not quantized (σ = s/√n), and calibrated ones are off the
 * grid (the mean stands, with the rounding of a count counted). */
static void acc_of(const struct analysis *a, const struct smamid_static_interval *iv,
                   const struct tool_series *r, struct smamid_acc3 *acc)
{
    int i;

    for (i = 0; i < 3; i++) {
        const struct smamid_stats_result *s = &iv->axis[i];
        struct smamid_conv conv;
        struct smamid_mean_est e = {s->mean_ug, 0, 0};

        if (r->sens[i] != 0 && smamid_conv_init(&conv, r->sens[i]) == SMAMID_OK)
            smamid_mean_estimate(&conv, s->mean_ug, s->std_ug_q8, s->count,
                                 a->calibrated ? 0u : a->noise_ug_q8[i], &e);
        else
            smamid_sem_quantized(s->std_ug_q8, s->count, 0, &e.sigma_ug_q8);
        acc->ug[i] = e.mean_ug;
        acc->sigma_ug_q8[i] = e.sigma_ug_q8;
        acc->flat_ug_q8[i] = e.flat_ug_q8;
    }
}

/* The noise the σ takes: --noise-mg, or where the file's own noise
 * dithers the converter (0.6 count and more) Sheppard's √(s² − q²/12) of it;
 * below, a window's s cannot tell the part's noise: unknown. */
static void noise_of(struct analysis *a, const struct tool_series *r,
                     const struct tool_still_info *info, int given)
{
    int i, hint = 0;

    for (i = 0; i < 3 && !given; i++) {
        double q = r->step_ug[i], s = info->noise_ug[i];

        a->noise_ug_q8[i] =
            q > 0 && s >= 0.6 * q ? (uint32_t)lround(256 * sqrt(s * s - q * q / 12)) : 0u;
    }
    if (a->calibrated) {
        printf("uncertainty: the plateau means as they are (calibrated samples are off the code "
               "grid)\n");
        return;
    }
    printf("uncertainty from the noise per sample:");
    for (i = 0; i < 3; i++) {
        if (r->sens[i] == 0)
            printf("  %c not quantized", 'x' + i);
        else if (a->noise_ug_q8[i] != 0)
            printf("  %c %.3f mg (%s)", 'x' + i, a->noise_ug_q8[i] / 256e3,
                   given ? "given" : "the recording's");
        else {
            printf("  %c unknown", 'x' + i);
            hint = 1;
        }
    }
    printf("%s\n", hint ? "\n  (below 0.6 count a plateau cannot tell the part's noise: "
                          "--noise-mg N de-quantizes the means)"
                        : "");
}

/* A plateau's start, seconds from the first sample (the clock, not the index). */
static double t_of(const struct tool_series *r, size_t k)
{
    return r->t_s[k] - r->t_s[0];
}

static void print_table(const struct analysis *a, const struct tool_series *r)
{
    size_t j;
    int k;

    printf("plateau     t_s     pitch  %s", a->nexp ? "imposed |" : "");
    for (k = 0; k < a->nm; k++)
        printf(" %18s%s |", method_table[a->method[k]].label, a->nexp ? "   resid" : "");
    printf("\n");
    for (j = 0; j < a->n; j++) {
        int have_exp = (int)j < a->nexp;

        printf("%7zu %7.1f %9.4f  ", j, t_of(r, a->iv[j].start), a->pitch[j]);
        if (a->nexp)
            printf(have_exp ? "%7.3f |" : "        |", have_exp ? a->imposed[j] : 0.0);
        for (k = 0; k < a->nm; k++) {
            if (!a->ok[j][k]) {
                printf(" %18s%s |", "-", a->nexp ? "        " : "");
                continue;
            }
            printf(" %9.4f ± %6.4f", a->change[j][k], a->sigma[j][k]);
            if (a->nexp)
                printf(have_exp ? " %+7.4f" : "        ",
                       have_exp ? a->change[j][k] - a->imposed[j] : 0.0);
            printf(" |");
        }
        printf("\n");
    }
}

static void compute(struct analysis *a, const struct tool_series *r)
{
    const struct smamid_mount mount = {SMAMID_AXIS_Z, 1};
    struct smamid_acc3 ref;
    size_t j;
    int k;

    acc_of(a, &a->iv[0], r, &ref);
    for (j = 0; j < a->n; j++) {
        struct smamid_acc3 cur;

        acc_of(a, &a->iv[j], r, &cur);
        {
            int32_t p;

            a->pitch[j] = smamid_tilt(&mount, SMAMID_TILT_PITCH, &cur, &p, NULL) == SMAMID_OK
                              ? p / 1e6
                              : NAN;
        }
        for (k = 0; k < a->nm; k++) {
            int32_t d;
            uint32_t s;

            a->ok[j][k] = smamid_tilt_change(&mount, method_table[a->method[k]].m,
                                             method_table[a->method[k]].mode, &ref, &cur, &d,
                                             &s) == SMAMID_OK;
            a->change[j][k] = d / 1e6;
            a->sigma[j][k] = s == UINT32_MAX ? INFINITY : s / 1e6;
        }
    }
}

/* One plateau (a unit on a level table, to check a calibration): its mean
 * acceleration with σ, |a| against 1 g, and every tilt with its σ. There is
 * nothing to compare it with, but everything to look at. */
static void single(struct analysis *a, const struct tool_series *r)
{
    static const struct {
        const char *name;
        enum smamid_tilt_method m;
    } tilt[] = {{"x (eq.6, about h1)", SMAMID_TILT_UNI_H1},
                {"y (about h2)", SMAMID_TILT_UNI_H2},
                {"z (eq.8)", SMAMID_TILT_UNI_V},
                {"bi-axial (eq.9, about h1)", SMAMID_TILT_BI_H1},
                {"bi-axial (about h2)", SMAMID_TILT_BI_H2},
                {"pitch (tri-axial, about h1)", SMAMID_TILT_PITCH},
                {"roll (tri-axial, about h2)", SMAMID_TILT_TRI_H2}};
    const struct smamid_mount mount = {SMAMID_AXIS_Z, 1};
    const struct smamid_static_interval *iv = &a->iv[0];
    struct smamid_acc3 acc;
    double norm = 0;
    size_t k;
    int i;

    acc_of(a, iv, r, &acc);
    printf("one plateau, t = %.1f..%.1f s (%.1f s), %s:\n", r->t_s[iv->start] - r->t_s[0],
           r->t_s[iv->end - 1] - r->t_s[0], r->t_s[iv->end - 1] - r->t_s[iv->start],
           a->calibrated ? "calibrated" : "as recorded");
    for (i = 0; i < 3; i++) {
        printf("  %c  %+10.4f mg ± %.4f\n", 'x' + i, acc.ug[i] / 1000.0,
               acc.sigma_ug_q8[i] / 256000.0);
        norm += (double)acc.ug[i] * acc.ug[i];
    }
    printf("  |a| %.4f mg, %+.4f mg from 1 g\n", sqrt(norm) / 1000, sqrt(norm) / 1000 - 1000);
    for (k = 0; k < sizeof(tilt) / sizeof(tilt[0]); k++) {
        int32_t ugon;
        uint32_t sg;
        int rc = smamid_tilt(&mount, tilt[k].m, &acc, &ugon, &sg);

        if (rc == SMAMID_OK && sg == UINT32_MAX) /* e.g. z at level: no sensitivity */
            printf("  %-28s %+10.4f gon ± inf\n", tilt[k].name, ugon / 1e6);
        else if (rc == SMAMID_OK)
            printf("  %-28s %+10.4f gon ± %.4f\n", tilt[k].name, ugon / 1e6, sg / 1e6);
        else
            printf("  %-28s          - (%s)\n", tilt[k].name, smamid_strerror(rc));
    }
}

static void summary(const struct analysis *a)
{
    size_t j, n = a->n < (size_t)a->nexp ? a->n : (size_t)a->nexp;
    int k;

    if (a->nexp == 0)
        return;
    if (a->n != (size_t)a->nexp)
        printf("\nnote: %zu plateaus found, %d imposed angles: the first %zu compared\n", a->n,
               a->nexp, n);
    printf("\nmean and maximum |measured - imposed| over plateaus 1..%zu (the first is the "
           "reference)\n", n - 1);
    for (k = 0; k < a->nm; k++) {
        double sum = 0, max = 0;
        int cnt = 0;

        for (j = 1; j < n; j++) {
            double d = fabs(a->change[j][k] - a->imposed[j]);

            if (!a->ok[j][k])
                continue;
            sum += d;
            max = d > max ? d : max;
            cnt++;
        }
        printf("  %-18s mean %.4f gon  max %.4f gon  (%d angles)\n",
               method_table[a->method[k]].label, cnt ? sum / cnt : NAN, max, cnt);
    }
}

static int on_path(const char *prog)
{
    const char *path = getenv("PATH");
    char dir[4096];

    while (path != NULL && *path != '\0') {
        size_t n = strcspn(path, ":");

        snprintf(dir, sizeof(dir), "%.*s/%s", (int)n, path, prog);
        if (access(dir, X_OK) == 0)
            return 1;
        path += n + (path[n] == ':');
    }
    return 0;
}

/* The figure's title: the unit, the dates the recording spans (from its
 * "# start_utc") and the file: what a report's reader asks first. */
static void figure_title(const struct tool_series *r, const char *path, char *out, size_t n)
{
    const char *base = strrchr(path, '/');
    char when[96] = "dates not in the recording (no # start_utc)";
    size_t len;

    if (r->has_start) {
        time_t t0 = (time_t)r->start_unix,
               t1 = (time_t)(r->start_unix + (long long)ceil(r->t_s[r->n - 1] - r->t_s[0]));
        struct tm a, b;
        char from[32], to[32];

        if (gmtime_r(&t0, &a) != NULL && gmtime_r(&t1, &b) != NULL) {
            strftime(from, sizeof(from), "%Y-%m-%d %H:%M:%S", &a);
            /* the end's date only when it is another day */
            strftime(to, sizeof(to),
                     a.tm_yday == b.tm_yday && a.tm_year == b.tm_year ? "%H:%M:%S"
                                                                      : "%Y-%m-%d %H:%M:%S",
                     &b);
            snprintf(when, sizeof(when), "%s to %s UTC", from, to);
        }
    }
    len = (size_t)snprintf(out, n, "unit %s", r->unit_name[0] ? r->unit_name : "unnamed");
    if (r->has_serial && r->address > 0 && len < n)
        len += (size_t)snprintf(out + len, n - len, " (address %d)", r->address);
    base = base != NULL ? base + 1 : path;
    if (len < n) /* gnuplot has the title in quotes: a name with them is left out */
        snprintf(out + len, n - len, ", %s%s%s", when, strpbrk(base, "'\"\n\\") ? "" : ", ",
                 strpbrk(base, "'\"\n\\") ? "" : base);
}

/* --plot's name: 1 PNG, 0 SVG, -1 neither (or quotes gnuplot would see) */
static int plot_format(const char *out)
{
    size_t n = strlen(out);

    if (strpbrk(out, "'\"\n\\") != NULL || n < 5)
        return -1;
    return strcmp(out + n - 4, ".png") == 0 ? 1 : strcmp(out + n - 4, ".svg") == 0 ? 0 : -1;
}

/* The figures with gnuplot, the data inline, the script on its stdin (no
 * shell sees a user's string: the paths are checked and quoted for gnuplot):
 * SVG or PNG by the name's end. A figure for a report: its title says the
 * unit, serial and dates; every change carries its ±2σ bar; each method's
 * residuals have a panel and a scale of their own (the z method's, tens of
 * mgon near level, would flatten the others'); every axis says its unit. */
static int plot(const struct analysis *a, const struct tool_series *r, const char *path,
                const char *out)
{
    FILE *g;
    size_t j, step = r->n / 20000 + 1;
    int k, rc, panels, png = plot_format(out) == 1;
    char title[256];

    if (!on_path("gnuplot")) {
        fprintf(stderr, "smamid analyze: --plot needs gnuplot (apt-get install gnuplot-nox)\n");
        return TOOL_FAILED;
    }
    figure_title(r, path, title, sizeof(title));
    signal(SIGPIPE, SIG_IGN); /* a gnuplot that dies is reported by pclose */
    g = popen("gnuplot", "w");
    if (g == NULL) {
        fprintf(stderr, "smamid analyze: cannot run gnuplot (apt-get install gnuplot-nox)\n");
        return TOOL_FAILED;
    }
    /* per plateau: its index, the imposed change, and per method the
     * measured change (gon), its residual (mgon) and its σ (gon) */
    fprintf(g, "$plateaus << EOD\n");
    for (j = 0; j < a->n; j++) {
        fprintf(g, "%zu %.4f", j, (int)j < a->nexp ? a->imposed[j] : NAN);
        for (k = 0; k < a->nm; k++)
            fprintf(g, " %.6f %.4f %.6f", a->ok[j][k] ? a->change[j][k] : NAN,
                    a->ok[j][k] && (int)j < a->nexp ? 1e3 * (a->change[j][k] - a->imposed[j])
                                                    : NAN,
                    a->ok[j][k] && isfinite(a->sigma[j][k]) ? a->sigma[j][k] : NAN);
        fprintf(g, "\n");
    }
    fprintf(g, "EOD\n$series << EOD\n");
    for (j = 0; j < r->n; j += step)
        fprintf(g, "%.3f %.6f %.6f %.6f\n", t_of(r, j), r->ug[j][0] / 1e6, r->ug[j][1] / 1e6,
                r->ug[j][2] / 1e6);
    fprintf(g, "EOD\n");
    panels = 1 + (a->nexp > 0 ? a->nm : 0) + 1;
    fprintf(g, "set encoding utf8\n");
    if (png)
        fprintf(g, "set terminal pngcairo size 1100,%d enhanced font 'sans,10'\n",
                260 * panels + 60);
    else
        fprintf(g, "set terminal svg size 1100,%d dynamic enhanced font 'sans,11' "
                   "background '#ffffff'\n", 260 * panels + 60);
    fprintf(g, "set output '%s'\nset datafile missing NaN\nset key outside right\n"
               "set grid\nset bars small\nset lmargin 12\nset rmargin 24\n"
               "set multiplot layout %d,1 title '%s' noenhanced font 'sans,13'\n",
            out, panels, title);
    if (a->nexp > 0) {
        fprintf(g, "set title 'measured against imposed change of tilt (bars ±2σ)'\n"
                   "set xlabel 'imposed change of tilt (gon)'\n"
                   "set ylabel 'measured change of tilt (gon)'\nplot x title "
                   "'measured = imposed' lw 1 lc rgb '#999999'");
        for (k = 0; k < a->nm; k++)
            fprintf(g, ", $plateaus using 2:%d:(2*$%d) with yerrorlines pt %d lc %d title '%s'",
                    3 + 3 * k, 5 + 3 * k, 5 + 2 * k, k + 1, method_table[a->method[k]].label);
        fprintf(g, "\n");
        for (k = 0; k < a->nm; k++)
            fprintf(g, "set title 'residuals: %s (bars ±2σ)'\n"
                       "set ylabel 'measured − imposed (mgon)'\n"
                       "plot 0 notitle lc rgb '#999999', $plateaus using 2:%d:(2000*$%d) "
                       "with yerrorbars pt %d lc %d title '%s'\n",
                    method_table[a->method[k]].label, 4 + 3 * k, 5 + 3 * k, 5 + 2 * k, k + 1,
                    method_table[a->method[k]].label);
    } else {
        fprintf(g, "set title 'change of tilt of each plateau from the first (bars ±2σ)'\n"
                   "set xlabel 'plateau (its order in the recording)'\n"
                   "set ylabel 'change of tilt (gon)'\nplot");
        for (k = 0; k < a->nm; k++)
            fprintf(g, "%s $plateaus using 1:%d:(2*$%d) with yerrorlines lc %d title '%s'",
                    k ? "," : "", 3 + 3 * k, 5 + 3 * k, k + 1, method_table[a->method[k]].label);
        fprintf(g, "\n");
    }
    for (j = 0; j < a->n; j++)
        fprintf(g, "set object %zu rect from %.3f, graph 0 to %.3f, graph 1 fc rgb '#cfe3ff' "
                   "fs solid 0.6 noborder behind\n",
                j + 1, t_of(r, a->iv[j].start), t_of(r, a->iv[j].end - 1));
    fprintf(g, "set title 'the recording, plateaus shaded'\n"
               "set xlabel 'time from the first sample (s)'\nset autoscale xfix\n"
               "set ylabel 'acceleration (g)'\n"
               "plot $series using 1:2 with lines title 'x', '' using 1:3 with lines title 'y', "
               "'' using 1:4 with lines title 'z'\nunset multiplot\n");
    rc = pclose(g);
    if (rc != 0) {
        fprintf(stderr, "smamid analyze: gnuplot failed (status %d)%s\n", rc,
                rc == 127 << 8 ? ": apt-get install gnuplot-nox" : "");
        return TOOL_FAILED;
    }
    printf("\nwrote %s\n", out);
    return TOOL_OK;
}

static const struct host_opt analyze_opts[] = {
    {'e', "expected", "A:B:S",
     "imposed zenith angles (gon) of the plateaus, in\n"
     "order: change j is A - angle j"},
    {'t', "expected-tilt", "A:B:S", "imposed tilt angles: change j is angle j - A"},
    {'m', "method", "LIST",
     "x (eq.6), z (eq.8), biaxial (eq.9), triaxial, y\n"
     "(default x,z,biaxial,triaxial)"},
    {'o', "plot", "OUT.svg", "the figures for a report, drawn by gnuplot:\n"
                             "SVG, or PNG for a name ending in .png"},
    {'s', "min-still-s", "S", "shortest plateau (default 5)"},
    {'k', "still-k", "K",
     "a plateau's variance stays under K x the\n"
     "sensor's own noise (default 6)"},
    {'c', "cal", "FILE", "apply this calibration file first"},
    {'N', "noise-mg", "N",
     "the part's noise per sample, mg (or \"X Y Z\"):\n"
     "plateau means below a count of noise are\n"
     "de-quantized and their σ holds\n"
     "(docs/calibration.md, Uncertainty)"},
    HOST_OPT_HELP,
    HOST_OPT_END};

/* What analyze's options say */
struct analyze_args {
    struct tool_still_cfg still;
    const char *plot_out, *cal_path;
    int noise_given;
};

/* One option: TOOL_OK, or an exit status (the help printed: TOOL_OK with
 * *done set). */
static int analyze_option(struct analyze_args *o, struct analysis *a, int opt, int *done)
{
    switch (opt) {
    case 'c':
        o->cal_path = optarg;
        return TOOL_OK;
    case 'N':
        if (host_parse_noise(optarg, a->noise_ug_q8) != 0) {
            fprintf(stderr,
                    "smamid analyze: --noise-mg %s: mg per sample, one number or "
                    "\"X Y Z\", each 0 to 1000\n",
                    optarg);
            return TOOL_USAGE;
        }
        o->noise_given = 1;
        return TOOL_OK;
    case 'e':
    case 't':
        return parse_expected(optarg, opt == 'e', a) != 0 ? TOOL_USAGE : TOOL_OK;
    case 'm':
        return parse_methods(optarg, a) != 0 ? TOOL_USAGE : TOOL_OK;
    case 'o':
        o->plot_out = optarg;
        if (plot_format(o->plot_out) < 0) {
            fprintf(stderr, "smamid analyze: --plot %s: a name ending in .svg or .png, "
                    "without quotes or backslashes\n", o->plot_out);
            return TOOL_USAGE;
        }
        return TOOL_OK;
    case 's':
    case 'k':
        return tool_still_option("smamid analyze", &o->still,
                                 opt == 'k' ? "still-k" : "min-still-s", optarg) != 0
                   ? TOOL_USAGE
                   : TOOL_OK;
    case 'h':
        host_usage(stdout,
                   "usage: smamid analyze FILE.csv [--expected 300:284:-1] [--method x,z,...]\n"
                   "                      [--plot OUT.svg]\n"
                   "The paper's variometric analysis of a recording (smamid record, or\n"
                   "another logger's file: docs/recording-csv.md): finds the still plateaus,\n"
                   "averages them, and computes the change of tilt of each against the first\n"
                   "by each method, with its predicted uncertainty (and each plateau's own\n"
                   "tri-axial pitch, as smamid read shows it live). Times come from t_s or\n"
                   "seq; lost samples are reported.\n\n",
                   analyze_opts, NULL);
        *done = 1;
        return TOOL_OK;
    default:
        fprintf(stderr, "smamid analyze: see smamid analyze --help\n");
        return TOOL_USAGE;
    }
}

/* The recording, calibrated with --cal's file when given: TOOL_OK or
 * TOOL_USAGE said (nothing left to free). */
static int load_recording(const char *path, const char *cal_path, struct tool_series *rec,
                          struct analysis *a)
{
    struct smamid_cal cal;
    char err[512];
    int rc;

    if (tool_series_read(path, rec, err, sizeof(err)) != 0) {
        fprintf(stderr, "smamid analyze: %s\n", err);
        return TOOL_USAGE;
    }
    tool_series_report("smamid analyze", path, rec);
    if (cal_path == NULL)
        return TOOL_OK;
    if (host_calfile_load(cal_path, &cal, err, sizeof(err)) != 0) {
        fprintf(stderr, "smamid analyze: %s\n", err);
        tool_series_free(rec);
        return TOOL_USAGE;
    }
    rc = tool_series_calibrate(rec, &cal);
    if (rc != SMAMID_OK) {
        fprintf(stderr, "smamid analyze: %s: %s\n", cal_path, smamid_strerror(rc));
        tool_series_free(rec);
        return TOOL_USAGE;
    }
    printf("calibrated with %s\n", cal_path);
    a->calibrated = 1;
    return TOOL_OK;
}

/* A single still stretch is a reading to check (a calibration on a level
 * table); with imposed angles to compare, still no result. */
static int one_plateau(struct analysis *a, const struct tool_series *rec,
                       const struct tool_still_info *info, const struct analyze_args *o,
                       const char *path)
{
    noise_of(a, rec, info, o->noise_given);
    single(a, rec);
    if (o->plot_out != NULL)
        fprintf(stderr, "smamid analyze: --plot %s: one plateau, no change to draw: "
                        "nothing written\n", o->plot_out);
    if (a->nexp > 0) {
        fprintf(stderr, "smamid analyze: %s: only one plateau of %.1f s: nothing to compare "
                        "with --expected\n",
                path, o->still.min_s);
        return TOOL_NO_RESULT;
    }
    return TOOL_OK;
}

int tool_analyze(int argc, char **argv)
{
    static struct host_getopt g;
    static struct analysis a;
    struct analyze_args o = {{TOOL_STILL_K_DEFAULT, 5}, NULL, NULL, 0};
    struct tool_still_info info;
    struct tool_series rec;
    const char *path;
    int opt, rc, ex = TOOL_OK, done = 0;

    memset(&a, 0, sizeof(a));
    parse_methods("x,z,biaxial,triaxial", &a);
    while ((opt = host_getopt(&g, analyze_opts, argc, argv)) != -1)
        if ((ex = analyze_option(&o, &a, opt, &done)) != TOOL_OK || done)
            return ex;
    if (optind != argc - 1) {
        fprintf(stderr, "smamid analyze: one recording (FILE.csv) is required\n");
        return TOOL_USAGE;
    }
    path = argv[optind];
    if ((ex = load_recording(path, o.cal_path, &rec, &a)) != TOOL_OK)
        return ex;
    rc = tool_still_find(&rec, &o.still, a.iv, MAX_PLATEAUS, &a.n, &info);
    if (rc != SMAMID_OK) {
        fprintf(stderr, "smamid analyze: %s: %s\n", path,
                rc == SMAMID_ETOOFEW ? "too short to find plateaus (under 3 s)"
                                     : smamid_strerror(rc));
        tool_series_free(&rec);
        return TOOL_NO_RESULT;
    }
    if (info.found > MAX_PLATEAUS)
        fprintf(stderr, "smamid analyze: %zu plateaus: the first %d analysed\n", info.found,
                MAX_PLATEAUS);
    if (a.n == 1) {
        ex = one_plateau(&a, &rec, &info, &o, path);
        tool_series_free(&rec);
        return ex;
    }
    if (a.n < 2) {
        fprintf(stderr, "smamid analyze: %s: no plateau of %.1f s: nothing to compare\n", path,
                o.still.min_s);
        tool_still_explain("smamid analyze", path, &o.still, &info);
        tool_series_free(&rec);
        return TOOL_NO_RESULT;
    }
    printf("%zu plateaus (noise %.3f / %.3f / %.3f mg, still under %.3f mg per axis)\n\n", a.n,
           info.noise_ug[0] / 1000, info.noise_ug[1] / 1000, info.noise_ug[2] / 1000,
           info.thr_std_ug / 1000);
    noise_of(&a, &rec, &info, o.noise_given);
    compute(&a, &rec);
    print_table(&a, &rec);
    summary(&a);
    if (o.plot_out != NULL)
        ex = plot(&a, &rec, path, o.plot_out);
    tool_series_free(&rec);
    return ex;
}
