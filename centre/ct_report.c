/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "ct_report.h"

#include "ct_export.h"

#include <libpq-fe.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* The plots: 960 by 150 px inside their margins, a page's width in print */
#define W 960.0
#define H 150.0
#define ML 72.0 /* left margin: the y labels */
#define MR 12.0
#define MT 8.0
#define MB 22.0 /* the time labels */
/* Above this many rows (about one a pixel of the plot) a series is drawn as
 * the means of bins, each bin's band its least and greatest: a year of a
 * unit at one a minute is 525 600 rows, more points than a screen has
 * pixels. The plot says both numbers. 32 units x 30 days: 4 MB, drawn by
 * Chromium in 2 s (scripts/bench-report). */
#define MAX_DRAWN 1000

/* --- text ------------------------------------------------------------------- */

static void esc(FILE *o, const char *s)
{
    for (; s != NULL && *s != '\0'; s++) {
        switch (*s) {
        case '<': fputs("&lt;", o); break;
        case '>': fputs("&gt;", o); break;
        case '&': fputs("&amp;", o); break;
        case '"': fputs("&quot;", o); break;
        default: fputc(*s, o);
        }
    }
}

static void utc(char *buf, size_t n, double t_ms, const char *fmt)
{
    time_t t = (time_t)floor(t_ms / 1000);
    struct tm tm;

    gmtime_r(&t, &tm);
    strftime(buf, n, fmt, &tm);
}

/* --- queries ------------------------------------------------------------------ */

static PGresult *query(PGconn *c, const char *sql, int np, const char *const *p, char *err,
                       size_t n)
{
    PGresult *r = PQexecParams(c, sql, np, NULL, p, NULL, NULL, 0);

    if (PQresultStatus(r) != PGRES_TUPLES_OK) {
        snprintf(err, n, "%s", PQresultErrorMessage(r));
        err[strcspn(err, "\n")] = '\0';
        PQclear(r);
        return NULL;
    }
    return r;
}

static double num(const PGresult *r, int row, int col)
{
    return PQgetisnull(r, row, col) ? NAN : strtod(PQgetvalue(r, row, col), NULL);
}

/* --- a plot ------------------------------------------------------------------- */

struct axis {
    double t0, t1; /* ms */
    double lo, hi; /* the quantity's */
};

static double px(const struct axis *a, double t)
{
    return ML + (t - a->t0) / (a->t1 - a->t0) * (W - ML - MR);
}

static double py(const struct axis *a, double v)
{
    return MT + (a->hi - v) / (a->hi - a->lo) * (H - MT - MB);
}

/* A tick step of 1, 2 or 5 times a power of ten giving about n ticks */
static double nice_step(double span, int n)
{
    double raw = span / n, p = pow(10, floor(log10(raw))), f = raw / p;

    return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * p;
}

static void axes(FILE *o, const struct axis *a, const char *unit)
{
    double step = nice_step(a->hi - a->lo, 4), v, t_step, t;
    double span_s = (a->t1 - a->t0) / 1000.0;
    /* whole seconds, minutes, hours or days of UTC */
    static const double steps[] = {1,    2,    5,     10,    15,    30,     60,     120,   300,
                                   600,  900,  1800,  3600,  7200,  10800,  21600,  43200, 86400,
                                   172800, 345600, 604800, 1209600, 2419200, 7776000};
    size_t i;
    char label[32];
    int decimals = step >= 1 ? 0 : (int)ceil(-log10(step) - 1e-9);

    fprintf(o, "<rect class=\"frame\" x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\"/>\n",
            ML, MT, W - ML - MR, H - MT - MB);
    for (v = ceil(a->lo / step) * step; v <= a->hi + step * 1e-9; v += step) {
        fprintf(o, "<line class=\"grid\" x1=\"%.1f\" x2=\"%.1f\" y1=\"%.1f\" y2=\"%.1f\"/>"
                   "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"end\">%.*f</text>\n",
                ML, W - MR, py(a, v), py(a, v), ML - 4, py(a, v) + 3, decimals,
                fabs(v) < step * 1e-9 ? 0.0 : v);
    }
    fprintf(o, "<text x=\"4\" y=\"%.1f\">%s</text>\n", MT + 10, unit);
    /* time: about eight labels */
    for (i = 0; i + 1 < sizeof(steps) / sizeof(steps[0]) && span_s / steps[i] > 8; i++)
        ;
    t_step = steps[i] * 1000.0;
    for (t = ceil(a->t0 / t_step) * t_step; t <= a->t1; t += t_step) {
        utc(label, sizeof(label), t,
            steps[i] >= 86400 ? "%m-%d" : (steps[i] >= 60 ? "%m-%d %H:%M" : "%H:%M:%S"));
        fprintf(o, "<line class=\"grid\" x1=\"%.1f\" x2=\"%.1f\" y1=\"%.1f\" y2=\"%.1f\"/>"
                   "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\">%s</text>\n",
                px(a, t), px(a, t), MT, H - MB, px(a, t), H - 6, label);
    }
}

/* One quantity of a unit's rows: value column vc, its σ column sc (-1 none;
 * the band is ±2σ), or the band's ends in loc and hic (the hourly rollups',
 * -1 none), each row standing for wc results (-1: one). Bins above MAX_DRAWN
 * rows, each bin's mean weighted by the results it holds. */
struct series {
    const PGresult *r;
    int tc, vc, sc, loc, hic, wc;
    const char *name, *unit, *caption;
};

struct marks {
    const PGresult *ev; /* time_ms, quantity, kind, to_level, to_name, value */
    const double (*gap)[2];
    int ngaps;
};

/* A series' rows in bins of per (all of them when per is 1): each bin's
 * time and value means weighted by the results it holds, and its band's
 * ends. */
struct bins {
    double *t, *v, *lo, *hi, *n;
    int drawn, per;
};

static void bins_free(struct bins *b)
{
    free(b->t);
    free(b->v);
    free(b->lo);
    free(b->hi);
    free(b->n);
}

/* 0, or -1 out of memory (nothing to free) */
static int bins_fill(const struct series *s, int n, struct bins *b)
{
    int rows = PQntuples(s->r), i, drawn = 0;
    size_t nb;

    b->per = (n + MAX_DRAWN - 1) / MAX_DRAWN;
    nb = (size_t)(n / b->per + 2);
    b->t = calloc(nb, sizeof(double));
    b->v = calloc(nb, sizeof(double));
    b->lo = calloc(nb, sizeof(double));
    b->hi = calloc(nb, sizeof(double));
    b->n = calloc(nb, sizeof(double));
    if (b->t == NULL || b->v == NULL || b->lo == NULL || b->hi == NULL || b->n == NULL) {
        bins_free(b);
        return -1;
    }
    for (i = 0; i < rows; i++) {
        double v = num(s->r, i, s->vc), sg = s->sc >= 0 ? num(s->r, i, s->sc) : 0;
        double lo = s->loc >= 0 ? num(s->r, i, s->loc) : NAN;
        double hi = s->hic >= 0 ? num(s->r, i, s->hic) : NAN;
        double w = s->wc >= 0 ? num(s->r, i, s->wc) : 1;
        int k;

        if (isnan(v) || !(w > 0))
            continue;
        if (isnan(sg))
            sg = 0;
        k = drawn / b->per;
        if (b->n[k] == 0) {
            b->lo[k] = INFINITY;
            b->hi[k] = -INFINITY;
        }
        b->t[k] += w * num(s->r, i, s->tc);
        b->v[k] += w * v;
        b->lo[k] = fmin(b->lo[k], isnan(lo) ? v - 2 * sg : lo);
        b->hi[k] = fmax(b->hi[k], isnan(hi) ? v + 2 * sg : hi);
        b->n[k] += w;
        drawn++;
    }
    b->drawn = (drawn + b->per - 1) / b->per;
    for (i = 0; i < b->drawn; i++) {
        b->t[i] /= b->n[i];
        b->v[i] /= b->n[i];
    }
    return 0;
}

/* The value axis: the bins' bands with 5 % about them, or a little about a
 * constant. */
static void value_range(struct axis *a, const struct bins *b)
{
    int i;

    for (i = 0; i < b->drawn; i++) {
        a->lo = fmin(a->lo, b->lo[i]);
        a->hi = fmax(a->hi, b->hi[i]);
    }
    if (!(a->hi - a->lo > 1e-9 * fmax(1, fabs(a->hi)))) {
        double d = fmax(1e-3, fabs(a->hi) * 1e-3);

        a->lo -= d;
        a->hi += d;
    } else {
        double pad = (a->hi - a->lo) * 0.05;

        a->lo -= pad;
        a->hi += pad;
    }
}

/* Grey where no result is, a line at each alarm event in the range. */
static void draw_marks(FILE *o, const struct axis *a, const struct marks *m, double t0,
                       double t1)
{
    int i;

    for (i = 0; i < m->ngaps; i++) {
        double x0 = px(a, fmax(m->gap[i][0], t0)), x1 = px(a, fmin(m->gap[i][1], t1));

        fprintf(o, "<rect class=\"gap\" x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\">"
                   "<title>no result</title></rect>\n",
                x0, MT, fmax(x1 - x0, 1), H - MT - MB);
    }
    for (i = 0; m->ev != NULL && i < PQntuples(m->ev); i++) {
        double t = num(m->ev, i, 0), x = px(a, t);
        int raise = strcmp(PQgetvalue(m->ev, i, 2), "raise") == 0;

        if (t < t0 || t > t1)
            continue;
        fprintf(o, "<line class=\"event %s\" x1=\"%.1f\" x2=\"%.1f\" y1=\"%.1f\" y2=\"%.1f\">"
                   "<title>", raise ? "raise" : "clear", x, x, MT, H - MB);
        esc(o, PQgetvalue(m->ev, i, 1));
        fprintf(o, " %s to ", PQgetvalue(m->ev, i, 2));
        esc(o, PQgetvalue(m->ev, i, 4));
        fputs("</title></line>\n", o);
    }
}

static void plot(FILE *o, const char *unit_name, const struct series *s, const struct marks *m,
                 double t0, double t1)
{
    int rows = PQntuples(s->r), i, n = 0;
    struct axis a = {t0, t1, INFINITY, -INFINITY};
    struct bins b;
    double results = 0;

    for (i = 0; i < rows; i++)
        if (!PQgetisnull(s->r, i, s->vc)) {
            n++;
            results += s->wc >= 0 ? num(s->r, i, s->wc) : 1;
        }
    fprintf(o, "<figure><figcaption>%s</figcaption>\n", s->caption);
    if (n == 0) {
        fprintf(o, "<svg class=\"plot\" data-unit=\"");
        esc(o, unit_name);
        fprintf(o, "\" data-quantity=\"%s\" data-rows=\"0\" width=\"%.0f\" height=\"30\">"
                   "<text x=\"%.0f\" y=\"18\">no %s in the range</text></svg></figure>\n",
                s->name, W, ML, s->name);
        return;
    }
    if (bins_fill(s, n, &b) != 0) {
        fprintf(o, "<p>out of memory for %s</p></figure>\n", s->name);
        return;
    }
    value_range(&a, &b);
    fprintf(o, "<svg class=\"plot\" data-unit=\"");
    esc(o, unit_name);
    fprintf(o, "\" data-quantity=\"%s\" data-rows=\"%d\" data-drawn=\"%d\" width=\"%.0f\" "
               "height=\"%.0f\" viewBox=\"0 0 %.0f %.0f\">\n",
            s->name, (int)results, b.drawn, W, H, W, H);
    axes(o, &a, s->unit);
    draw_marks(o, &a, &(struct marks){NULL, m->gap, m->ngaps}, t0, t1);
    if (s->sc >= 0 || s->loc >= 0 || b.per > 1) {
        /* the band: up along the upper edge, back along the lower */
        fputs("<polygon class=\"band\" points=\"", o);
        for (i = 0; i < b.drawn; i++)
            fprintf(o, "%.1f,%.1f ", px(&a, b.t[i]), py(&a, b.hi[i]));
        for (i = b.drawn - 1; i >= 0; i--)
            fprintf(o, "%.1f,%.1f ", px(&a, b.t[i]), py(&a, b.lo[i]));
        fputs("\"/>\n", o);
    }
    fprintf(o, "<polyline class=\"series\" data-points=\"%d\" points=\"", b.drawn);
    for (i = 0; i < b.drawn; i++)
        fprintf(o, "%s%.1f,%.1f", i ? " " : "", px(&a, b.t[i]), py(&a, b.v[i]));
    fputs("\"/>\n", o);
    /* the events over the series and its band */
    draw_marks(o, &a, &(struct marks){m->ev, NULL, 0}, t0, t1);
    fputs("</svg>", o);
    if (b.per > 1)
        fprintf(o, "<p class=\"note\">%d results drawn as the means of %d bins of %d (the band "
                   "their range)</p>", n, b.drawn, b.per);
    fputs("</figure>\n", o);
    bins_free(&b);
}

/* --- where the units are ------------------------------------------------------ */

#define PW 480.0 /* the plan and a profile: a square-ish figure each */
#define PH 360.0
#define PM 36.0

/* A unit's place in metres: the site's grid (east, north), or WGS84 as
 * metres, equirectangular about the units' mean latitude (a site is small). */
static void place_xy(const PGresult *r, int i, int grid, double lat0, double *x, double *y)
{
    *x = grid ? num(r, i, 1) : num(r, i, 4) * 111320 * cos(lat0 * 3.14159265358979 / 180);
    *y = grid ? num(r, i, 2) : num(r, i, 3) * 110540;
}

/* The plan's extents (x0 > x1: no unit has a position) and the longest
 * displacement, mm. */
struct extent {
    double x0, x1, y0, y1, dmax;
};

static void plan_extent(const PGresult *r, int grid, double lat0, struct extent *e)
{
    int i;

    e->x0 = e->y0 = INFINITY;
    e->x1 = e->y1 = -INFINITY;
    e->dmax = 0;
    for (i = 0; i < PQntuples(r); i++) {
        double x, y;

        place_xy(r, i, grid, lat0, &x, &y);
        if (isnan(x) || isnan(y))
            continue;
        e->x0 = fmin(e->x0, x);
        e->x1 = fmax(e->x1, x);
        e->y0 = fmin(e->y0, y);
        e->y1 = fmax(e->y1, y);
        if (!isnan(num(r, i, 5)))
            e->dmax = fmax(e->dmax, hypot(num(r, i, 5), num(r, i, 6)));
    }
}

/* The plan itself: each unit placed, its arrow scaled so the longest is
 * 60 px. Returns how many arrows were drawn. */
static int plan_svg(FILE *o, const PGresult *r, int grid, double lat0, const struct extent *e)
{
    double span = fmax(fmax(e->x1 - e->x0, e->y1 - e->y0), 1), s = (fmin(PW, PH) - 2 * PM) / span;
    double cx = (e->x0 + e->x1) / 2, cy = (e->y0 + e->y1) / 2;
    double k = e->dmax > 0 ? 60 / e->dmax : 0; /* px per mm */
    int i, drawn = 0;

    fprintf(o, "<svg class=\"plan\" width=\"%.0f\" height=\"%.0f\" viewBox=\"0 0 %.0f %.0f\">"
               "<rect class=\"frame\" x=\"0.5\" y=\"0.5\" width=\"%.0f\" height=\"%.0f\"/>"
               "<text x=\"%.0f\" y=\"14\" text-anchor=\"middle\">N</text>\n",
            PW, PH, PW, PH, PW - 1, PH - 1, PW - 14);
    for (i = 0; i < PQntuples(r); i++) {
        double x, y, sx, sy, dn = num(r, i, 5), de = num(r, i, 6);

        place_xy(r, i, grid, lat0, &x, &y);
        if (isnan(x) || isnan(y))
            continue;
        sx = PW / 2 + (x - cx) * s;
        sy = PH / 2 - (y - cy) * s;
        fprintf(o, "<g class=\"place\" data-unit=\"");
        esc(o, PQgetvalue(r, i, 0));
        fprintf(o, "\"><circle cx=\"%.1f\" cy=\"%.1f\" r=\"4\"/>"
                   "<text x=\"%.1f\" y=\"%.1f\">", sx, sy, sx + 6, sy - 6);
        esc(o, PQgetvalue(r, i, 0));
        fputs("</text>", o);
        if (!isnan(dn)) {
            fprintf(o, "<line class=\"arrow\" x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\""
                       " data-north-mm=\"%.3f\" data-east-mm=\"%.3f\"><title>%.2f mm ± %.2f"
                       "</title></line>", sx, sy, sx + de * k, sy - dn * k, dn, de,
                    hypot(dn, de), num(r, i, 7));
            drawn++;
        }
        fputs("</g>\n", o);
    }
    if (e->dmax > 0)
        fprintf(o, "<line class=\"arrow\" x1=\"12\" y1=\"%.0f\" x2=\"72\" y2=\"%.0f\"/>"
                   "<text x=\"12\" y=\"%.0f\">%.3g mm</text>\n", PH - 12, PH - 12, PH - 18,
                e->dmax);
    fputs("</svg>\n", o);
    return drawn;
}

/* The site plan: each unit at its place (the site's grid where units have
 * one, else WGS84 as metres about their mean), an arrow of its last
 * displacement by t1 (north and east), scaled so the longest is 60 px. */
static int site_plan(FILE *o, PGconn *c, const char *site, double t1, char *err, size_t n)
{
    char b[32];
    const char *p[2] = {site, b};
    PGresult *r;
    int i, rows, grid = 0, drawn, nlat = 0;
    double lat0 = 0;
    struct extent e;

    /* up to and including the range's last result (to_timestamp of ms is exact to 1 µs) */
    snprintf(b, sizeof(b), "%.0f", t1 + 1);
    r = query(c, "SELECT p.unit, p.east_m, p.north_m, p.lat_deg, p.lon_deg, d.north_mm,"
                 " d.east_mm, d.sigma_mm, p.lever_m, p.azimuth_deg FROM unit_place p"
                 " LEFT JOIN LATERAL (SELECT * FROM displacement x WHERE x.site = p.site"
                 "  AND x.unit = p.unit AND x.time <= to_timestamp($2::float8 / 1000)"
                 "  ORDER BY x.time DESC LIMIT 1) d ON true"
                 " WHERE p.site = $1 ORDER BY p.unit", 2, p, err, n);
    if (r == NULL)
        return -1;
    rows = PQntuples(r);
    if (rows == 0) {
        PQclear(r);
        return 0;
    }
    for (i = 0; i < rows; i++) {
        grid |= !PQgetisnull(r, i, 1);
        if (!isnan(num(r, i, 3))) { /* the mean over the units that have a latitude */
            lat0 += num(r, i, 3);
            nlat++;
        }
    }
    lat0 = nlat > 0 ? lat0 / nlat : 0;
    plan_extent(r, grid, lat0, &e);
    fprintf(o, "<h2>Where the units are</h2><p>Each unit's last displacement of its top, "
               "Δ = L sin θ (its lever L, its change θ), north up%s.</p>\n",
            grid ? ", on the site's grid" : " (WGS84, as metres)");
    if (!(e.x1 >= e.x0)) {
        fputs("<p>No unit has a position.</p>\n", o);
        PQclear(r);
        return 0;
    }
    drawn = plan_svg(o, r, grid, lat0, &e);
    if (drawn < rows) {
        int first = 1;

        fputs("<p class=\"note\">Not on the plan (no position of the plan's kind, or no "
              "displacement by the range's end):", o);
        for (i = 0; i < rows; i++) {
            double x = grid ? num(r, i, 1) : num(r, i, 4);

            if (!isnan(x) && !isnan(num(r, i, 5)))
                continue;
            fputs(first ? " " : ", ", o);
            esc(o, PQgetvalue(r, i, 0));
            first = 0;
        }
        fputs("</p>\n", o);
    }
    PQclear(r);
    return 0;
}

/* Each chain's profile: the cumulative displacement from the deepest unit
 * up, at the range's start and end (chain_profile). */
static int chains(FILE *o, PGconn *c, const char *site, double t0, double t1, char *err,
                  size_t n)
{
    const char *p[1] = {site};
    PGresult *ch = query(c, "SELECT DISTINCT chain FROM unit_place WHERE site = $1 AND chain IS"
                            " NOT NULL ORDER BY chain", 1, p, err, n);
    int i, j, w;

    if (ch == NULL)
        return -1;
    for (i = 0; i < PQntuples(ch); i++) {
        PGresult *prof[2];
        double ts[2] = {t0, t1}, dmin = 0, dmax = 0, zmax = 0, sx, sz;
        char b[2][32];

        for (w = 0; w < 2; w++) {
            const char *q[3] = {site, PQgetvalue(ch, i, 0), b[w]};

            snprintf(b[w], sizeof(b[w]), "%.0f", ts[w] + 1); /* inclusive, as the plan */
            prof[w] = query(c, "SELECT unit, depth_m, cumulative_mm, cumulative_sigma_mm,"
                               " cumulative_north_mm, cumulative_east_mm FROM chain_profile($1,"
                               " $2, to_timestamp($3::float8 / 1000))", 3, q, err, n);
            if (prof[w] == NULL) {
                if (w)
                    PQclear(prof[0]);
                PQclear(ch);
                return -1;
            }
            for (j = 0; j < PQntuples(prof[w]); j++) {
                double d = num(prof[w], j, 2), s = num(prof[w], j, 3);

                dmin = fmin(dmin, d - 2 * s);
                dmax = fmax(dmax, d + 2 * s);
                zmax = fmax(zmax, num(prof[w], j, 1));
            }
        }
        if (dmax - dmin <= 0)
            dmax = dmin + 1;
        zmax = zmax > 0 ? zmax * 1.05 : 1;
        sx = (PW - 2 * PM) / (dmax - dmin);
        sz = (PH - 2 * PM) / zmax;
        fputs("<h2>Chain ", o);
        esc(o, PQgetvalue(ch, i, 0));
        fputs("</h2><p>Cumulative displacement from the deepest unit up (its foot taken as "
              "fixed), mm, ±2σ; grey at the range's start, blue at its end.</p>\n", o);
        fprintf(o, "<svg class=\"profile\" data-chain=\"");
        esc(o, PQgetvalue(ch, i, 0));
        fprintf(o, "\" width=\"%.0f\" height=\"%.0f\"><rect class=\"frame\" x=\"%.0f\" y=\"%.0f\" "
                   "width=\"%.0f\" height=\"%.0f\"/>"
                   "<text x=\"%.0f\" y=\"%.0f\" text-anchor=\"middle\">%.3g mm</text>"
                   "<text x=\"%.0f\" y=\"%.0f\" text-anchor=\"middle\">%.3g mm</text>"
                   "<text x=\"4\" y=\"%.0f\">0 m</text><text x=\"4\" y=\"%.0f\">%.3g m</text>\n",
                PW, PH, PM, PM, PW - 2 * PM, PH - 2 * PM, PM, PH - PM + 14, dmin, PW - PM,
                PH - PM + 14, dmax, PM + 4, PH - PM, zmax);
        for (w = 0; w < 2; w++) {
            fprintf(o, "<polyline class=\"%s\" data-points=\"%d\" points=\"",
                    w ? "series" : "before", PQntuples(prof[w]));
            for (j = 0; j < PQntuples(prof[w]); j++)
                fprintf(o, "%s%.1f,%.1f", j ? " " : "", PM + (num(prof[w], j, 2) - dmin) * sx,
                        PM + num(prof[w], j, 1) * sz);
            fputs("\"/>\n", o);
        }
        for (j = 0; j < PQntuples(prof[1]); j++) {
            double d = num(prof[1], j, 2), s = num(prof[1], j, 3), z = PM + num(prof[1], j, 1) * sz;

            fprintf(o, "<line class=\"band-line\" x1=\"%.1f\" x2=\"%.1f\" y1=\"%.1f\" y2=\"%.1f\"/>"
                       "<circle class=\"profile-point\" cx=\"%.1f\" cy=\"%.1f\" r=\"3\" "
                       "data-unit=\"", PM + (d - 2 * s - dmin) * sx, PM + (d + 2 * s - dmin) * sx,
                    z, z, PM + (d - dmin) * sx, z);
            esc(o, PQgetvalue(prof[1], j, 0));
            fprintf(o, "\" data-cumulative-mm=\"%.4f\"><title>", d);
            esc(o, PQgetvalue(prof[1], j, 0));
            fprintf(o, " at %.1f m: %.2f mm ± %.2f (N %.2f, E %.2f)</title></circle>\n",
                    num(prof[1], j, 1), d, s, num(prof[1], j, 4), num(prof[1], j, 5));
        }
        fputs("</svg>\n", o);
        PQclear(prof[0]);
        PQclear(prof[1]);
    }
    PQclear(ch);
    return 0;
}

/* What the centre refused of the site, by the field the reason names (the
 * reasons' words up to their first colon: seq, time_ms, gateway, unit, ...),
 * with the latest of each. The topic names the site; the payload may not. */
static int rejected(FILE *o, PGconn *c, const char *site, char *err, size_t n)
{
    const char *p[1] = {site};
    PGresult *r = query(c, "SELECT split_part(reason, ':', 1) AS field, count(*),"
                           " to_char(max(received) AT TIME ZONE 'UTC', 'YYYY-MM-DD HH24:MI:SS'),"
                           " (array_agg(reason ORDER BY id DESC))[1]"
                           " FROM rejected WHERE starts_with(topic, 'smamid/v1/' || $1 || '/')"
                           " GROUP BY 1 ORDER BY 2 DESC", 1, p, err, n);
    int i;

    if (r == NULL)
        return -1;
    fprintf(o, "<h2>Rejected</h2><p>%s</p>\n",
            PQntuples(r) == 0 ? "The centre refused no message of this site."
                              : "Messages of this site the centre refused (kept in the table "
                                "rejected), by what their reason names:");
    if (PQntuples(r) > 0) {
        fputs("<table class=\"rejected\"><tr><th class=\"l\">field</th><th>messages</th>"
              "<th class=\"l\">last (UTC)</th><th class=\"l\">its reason</th></tr>\n", o);
        for (i = 0; i < PQntuples(r); i++) {
            fputs("<tr><td class=\"l\">", o);
            esc(o, PQgetvalue(r, i, 0));
            fprintf(o, "</td><td>%s</td><td class=\"l\">%s</td><td class=\"l\">",
                    PQgetvalue(r, i, 1), PQgetvalue(r, i, 2));
            esc(o, PQgetvalue(r, i, 3));
            fputs("</td></tr>\n", o);
        }
        fputs("</table>\n", o);
    }
    PQclear(r);
    return 0;
}

/* --- the page ------------------------------------------------------------------- */

static const char style[] =
    "body{font:13px/1.4 sans-serif;margin:16px;color:#222;max-width:1000px}"
    "h1{font-size:20px;margin:0 0 4px}h2{font-size:16px;margin:18px 0 4px}"
    "table{border-collapse:collapse;margin:6px 0}td,th{border:1px solid #bbb;padding:2px 6px;"
    "text-align:right}th{background:#eee}td.l,th.l{text-align:left}"
    ".lvl1{background:#fff1a8}.lvl2{background:#ffc87a}.lvl3,.bad{background:#ff8f80}"
    ".ok{background:#d8f5d0}figure{margin:4px 0}figcaption{font-weight:bold;margin-top:6px}"
    "svg text{font:10px sans-serif;fill:#333}.frame{fill:none;stroke:#888}"
    ".grid{stroke:#e4e4e4}.band{fill:#9cc3ee;fill-opacity:.45;stroke:none}"
    ".series{fill:none;stroke:#1a4f9c;stroke-width:1.2}.gap{fill:#999;fill-opacity:.35}"
    ".event{stroke-width:1.5}.raise{stroke:#d0301e}.clear{stroke:#2e9b3a}"
    ".note{color:#666;font-size:11px;margin:0}section{break-inside:avoid}"
    ".place circle{fill:#1a4f9c}.arrow{stroke:#d0301e;stroke-width:2}"
    ".before{fill:none;stroke:#999;stroke-dasharray:4 3}.band-line{stroke:#9cc3ee;stroke-width:3}"
    ".profile-point{fill:#1a4f9c}.profile .series{stroke-width:2}"
    "@media print{body{margin:0}section{break-before:auto}}";

static const char *state_class(const char *state)
{
    return strcmp(state, "online") == 0 ? "ok" : "bad";
}

/* Above this many results in the range, a unit's section is drawn from its
 * hourly rollups (results_hourly), not its rows: a year at one a second is
 * 31 million rows to read and bin, and 8 760 hours (issue 27). An hour that
 * is partly in the range is drawn whole. */
#define ROLLUP_FROM 50000

/* One unit's section; returns 0, or -1 with err. */
/* The gaps: a seq missing between two rows, from the one before to the
 * one after; from the rollups, an hour whose seq range holds more than its
 * results, and between two hours a seq missing, each as its hours. NULL
 * (no gap drawn) when out of memory. */
static double (*gaps_of(PGresult *rows, int rollup, int *ngaps))[2]
{
    double (*gaps)[2] = calloc(2 * (size_t)PQntuples(rows) + 1, sizeof(*gaps));
    int i;

    *ngaps = 0;
    for (i = 0; gaps != NULL && i < PQntuples(rows); i++) {
        if (rollup && num(rows, i, 2) - num(rows, i, 1) + 1 > num(rows, i, 3)) {
            gaps[*ngaps][0] = num(rows, i, 0) - 1800000;
            gaps[*ngaps][1] = num(rows, i, 0) + 1800000;
            (*ngaps)++;
        }
        if (i > 0 && num(rows, i, 1) - num(rows, i - 1, rollup ? 2 : 1) > 1) {
            gaps[*ngaps][0] = num(rows, i - 1, 0);
            gaps[*ngaps][1] = num(rows, i, 0);
            (*ngaps)++;
        }
    }
    return gaps;
}

/* The unit's four figures: from its rows, or from its hourly rollups */
static void unit_plots(FILE *o, const char *unit, PGresult *rows, int rollup,
                       const struct marks *m, double t0, double t1)
{
    const struct series raw[] = {
        {rows, 0, 2, 3, -1, -1, -1, "change", "gon", "Change since the baseline (gon), ±2σ"},
        {rows, 0, 4, 5, -1, -1, -1, "angle", "gon", "Tilt (gon), ±2σ"},
        {rows, 0, 6, 7, -1, -1, -1, "velocity", "gon/h", "Velocity (gon/h), ±2σ"},
        {rows, 0, 8, -1, -1, -1, -1, "temperature", "°C", "Temperature (°C)"},
    };
    const struct series hours[] = {
        {rows, 0, 4, -1, 5, 6, 7, "change", "gon",
         "Change since the baseline (gon): hourly means, the band from the least − 2σ to "
         "the greatest + 2σ"},
        {rows, 0, 8, -1, 9, 10, 11, "angle", "gon",
         "Tilt (gon): hourly means, the band from the least − 2σ to the greatest + 2σ"},
        {rows, 0, 12, -1, 13, 14, 15, "velocity", "gon/h",
         "Velocity (gon/h): hourly means, the band from the least − 2σ to the "
         "greatest + 2σ"},
        {rows, 0, 16, -1, 17, 18, 19, "temperature", "°C",
         "Temperature (°C): hourly means, the band from the least to the greatest"},
    };

    int i;

    for (i = 0; i < 4; i++)
        plot(o, unit, rollup ? &hours[i] : &raw[i], m, t0, t1);
}

static void event_table(FILE *o, PGresult *ev)
{
    int i;

    if (PQntuples(ev) == 0)
        return;
    fputs("<table><tr><th class=\"l\">time (UTC)</th><th class=\"l\">quantity</th>"
          "<th class=\"l\">event</th><th>value</th><th>threshold</th></tr>\n", o);
    for (i = 0; i < PQntuples(ev); i++) {
        char when[32];

        utc(when, sizeof(when), num(ev, i, 0), "%Y-%m-%d %H:%M:%S");
        fprintf(o, "<tr class=\"lvl%s\"><td class=\"l\">%s</td><td class=\"l\">",
                PQgetvalue(ev, i, 3), when);
        esc(o, PQgetvalue(ev, i, 1));
        fprintf(o, "</td><td class=\"l\">%s to ", PQgetvalue(ev, i, 2));
        esc(o, PQgetvalue(ev, i, 4));
        fputs("</td><td>", o);
        esc(o, PQgetvalue(ev, i, 5));
        fputs(" ", o);
        esc(o, PQgetvalue(ev, i, 7));
        fputs("</td><td>", o);
        esc(o, PQgetvalue(ev, i, 6));
        fputs("</td></tr>\n", o);
    }
    fputs("</table>\n", o);
}

static int unit_section(FILE *o, PGconn *c, const char *site, const char *unit, double t0,
                        double t1, char *err, size_t n)
{
    char a[32], b[32];
    const char *p[4] = {site, unit, a, b};
    PGresult *rows, *ev;
    double (*gaps)[2];
    int ngaps, rollup;
    struct marks m;
    static const char *const cols =
        "SELECT time_ms, seq, change_gon, sigma_change_gon, angle_gon, sigma_gon,"
        " velocity_gon_h, sigma_velocity_gon_h,"
        " temperature_c FROM results WHERE site = $1 AND unit = $2"
        " AND time >= to_timestamp($3::bigint / 1000.0)"
        " AND time <= to_timestamp($4::bigint / 1000.0)"
        " ORDER BY seq";
#define HOURS_IN_RANGE                                                                            \
    " FROM results_hourly WHERE site = $1 AND unit = $2"                                          \
    " AND hour >= date_trunc('hour', to_timestamp($3::bigint / 1000.0), 'UTC')"                   \
    " AND hour <= to_timestamp($4::bigint / 1000.0)"
    /* each hour at its middle: the mean, the band's ends and the results of
     * each quantity, after its seq range and count */
    static const char *const hourly =
        "SELECT extract(epoch FROM hour) * 1000 + 1800000, seq_min, seq_max, n,"
        " change_sum / nullif(change_n, 0), change_lo, change_hi, change_n,"
        " angle_sum / nullif(angle_n, 0), angle_lo, angle_hi, angle_n,"
        " velocity_sum / nullif(velocity_n, 0), velocity_lo, velocity_hi, velocity_n,"
        " temperature_sum / nullif(temperature_n, 0), temperature_min, temperature_max,"
        " temperature_n" HOURS_IN_RANGE " ORDER BY hour";
    double results;

    snprintf(a, sizeof(a), "%.0f", t0);
    snprintf(b, sizeof(b), "%.0f", t1);
    rows = query(c, "SELECT coalesce(sum(n), 0)" HOURS_IN_RANGE, 4, p, err, n);
    if (rows == NULL)
        return -1;
    results = num(rows, 0, 0);
    rollup = results > ROLLUP_FROM;
    PQclear(rows);
    rows = query(c, rollup ? hourly : cols, 4, p, err, n);
    if (rows == NULL)
        return -1;
    ev = query(c, "SELECT time_ms, quantity, kind, to_level, coalesce(to_name, to_level::text),"
                  " value, threshold, units FROM alarm_events WHERE site = $1 AND unit = $2"
                  " AND time_ms >= $3::bigint AND time_ms <= $4::bigint ORDER BY time_ms, seq",
               4, p, err, n);
    if (ev == NULL) {
        PQclear(rows);
        return -1;
    }
    gaps = gaps_of(rows, rollup, &ngaps);
    m.ev = ev;
    m.gap = (const double(*)[2])gaps;
    m.ngaps = ngaps;
    fputs("<section id=\"unit-", o);
    esc(o, unit);
    fputs("\"><h2>", o);
    esc(o, unit);
    if (rollup)
        fprintf(o, "</h2><p>%.0f results, drawn from %d hourly rollups; %d gaps (at an hour's "
                   "resolution), %d alarm events in the range.</p>\n",
                results, PQntuples(rows), ngaps, PQntuples(ev));
    else
        fprintf(o, "</h2><p>%d results, %d gaps, %d alarm events in the range.</p>\n",
                PQntuples(rows), ngaps, PQntuples(ev));
    unit_plots(o, unit, rows, rollup, &m, t0, t1);
    event_table(o, ev);
    fputs("</section>\n", o);
    free(gaps);
    PQclear(rows);
    PQclear(ev);
    return 0;
}

/* The range: as asked, or the site's first and last result in it (each
 * unit's by two probes of (site, unit, time): a scan of the site's rows for
 * them took seconds at a million rows); one result or none, a day about it
 * or about now. 0, or -1 with err set. */
static int report_span(PGconn *c, const struct ct_report_req *r, double *t0, double *t1,
                       char *err, size_t n)
{
    const char *p[3] = {r->site, r->from, r->to};
    PGresult *span;

    span = query(c, "SELECT coalesce(extract(epoch FROM $2::timestamptz) * 1000, min(f)),"
                    " coalesce(extract(epoch FROM $3::timestamptz) * 1000, max(l))"
                    /* the units of the rollups, and those with a status: a
                     * unit's first results wait up to a pass for their rollup */
                    " FROM (SELECT unit FROM results_hourly WHERE site = $1"
                    "  UNION SELECT unit FROM unit_status WHERE site = $1) u,"
                    " LATERAL (SELECT (SELECT time_ms FROM results r WHERE r.site = $1"
                    "   AND r.unit = u.unit"
                    "   AND ($2::timestamptz IS NULL OR time >= $2::timestamptz)"
                    "   AND ($3::timestamptz IS NULL OR time < $3::timestamptz)"
                    "   ORDER BY time LIMIT 1) f,"
                    "  (SELECT time_ms FROM results r WHERE r.site = $1 AND r.unit = u.unit"
                    "   AND ($2::timestamptz IS NULL OR time >= $2::timestamptz)"
                    "   AND ($3::timestamptz IS NULL OR time < $3::timestamptz)"
                    "   ORDER BY time DESC LIMIT 1) l) x",
                 3, p, err, n);
    if (span == NULL)
        return -1;
    *t0 = num(span, 0, 0);
    *t1 = num(span, 0, 1);
    PQclear(span);
    if (isnan(*t0) || isnan(*t1) || !(*t1 > *t0)) {
        double mid = isnan(*t0) ? (double)time(NULL) * 1000 : *t0;

        *t0 = mid - 43200000.0;
        *t1 = mid + 43200000.0;
    }
    return 0;
}

/* Each unit of the site with results in the range or a status, with its
 * state now, its count and seq span in the range, its last result and its
 * alarm: NULL with err set when the query fails. */
static PGresult *unit_rows(PGconn *c, const char *site, double t0, double t1, char *err,
                           size_t n)
{
    char a[32], b[32];
    const char *q[3] = {site, a, b};
    PGresult *units;

    snprintf(a, sizeof(a), "%.0f", t0);
    snprintf(b, sizeof(b), "%.0f", t1);
    units = query(c,
                  /* the units from the rollups (a unit with results in the
                   * range has its hours there, a pass later) and the
                   * statuses. Each unit's count and seq span from its
                   * hourly rollups for the whole hours in the range that
                   * a rollup pass has surely seen (ended 10 minutes before
                   * its last: ct_db_rollup's slack), and from its rows for
                   * the rest, the range's two ends: exact, and a unit-year
                   * at one result a second is 8 760 rollup rows and at
                   * most a few hours of its own, not 31 million */
                  "WITH u AS (SELECT DISTINCT unit FROM results_hourly WHERE site = $1"
                  "  AND hour >= date_trunc('hour', to_timestamp($2::bigint / 1000.0), 'UTC')"
                  "  AND hour <= to_timestamp($3::bigint / 1000.0)"
                  "  UNION SELECT unit FROM unit_status WHERE site = $1),"
                  " b AS (SELECT t0, t1, a, greatest(a, date_trunc('hour', least(t1,"
                  "   (SELECT value::timestamptz FROM settings WHERE key = 'rollup_at')"
                  "   - interval '10 minutes'), 'UTC')) AS z"
                  "  FROM (SELECT to_timestamp($2::bigint / 1000.0) AS t0,"
                  "   to_timestamp($3::bigint / 1000.0) AS t1, date_trunc('hour',"
                  "   to_timestamp($2::bigint / 1000.0) + interval '1 hour'"
                  "   - interval '1 microsecond', 'UTC') AS a) x)"
                  " SELECT u.unit, coalesce(h.state, 'no status'), coalesce(h.gateway, ''),"
                  "  coalesce(w.n, 0) + e1.n + e2.n,"
                  "  greatest(w.hi, e1.hi, e2.hi) - least(w.lo, e1.lo, e2.lo) + 1,"
                  "  l.time_ms, l.change_gon, l.sigma_change_gon, l.alarm_level,"
                  "  coalesce(a.name, 'level ' || l.alarm_level, '')"
                  " FROM u CROSS JOIN b"
                  " CROSS JOIN LATERAL (SELECT sum(n) AS n, min(seq_min) AS lo,"
                  "  max(seq_max) AS hi FROM results_hourly r WHERE r.site = $1"
                  "  AND r.unit = u.unit AND r.hour >= b.a"
                  "  AND r.hour + interval '1 hour' <= b.z) w"
                  " CROSS JOIN LATERAL (SELECT count(*) AS n, min(seq) AS lo, max(seq) AS hi"
                  "  FROM results r WHERE r.site = $1 AND r.unit = u.unit"
                  "  AND r.time >= b.t0 AND r.time < b.a AND r.time <= b.t1) e1"
                  " CROSS JOIN LATERAL (SELECT count(*) AS n, min(seq) AS lo, max(seq) AS hi"
                  "  FROM results r WHERE r.site = $1 AND r.unit = u.unit"
                  "  AND r.time >= b.z AND r.time <= b.t1) e2"
                  " LEFT JOIN unit_health h ON h.site = $1 AND h.unit = u.unit"
                  " LEFT JOIN LATERAL (SELECT * FROM results r WHERE r.site = $1"
                  "  AND r.unit = u.unit ORDER BY r.seq DESC LIMIT 1) l ON true"
                  " LEFT JOIN alarm_state a ON a.site = $1 AND a.unit = u.unit"
                  " ORDER BY u.unit",
                  3, q, err, n);
    return units;
}

static void gateway_table(FILE *out, PGresult *gws)
{
    int i;

    fputs("<h2>Gateways</h2><table><tr><th class=\"l\">gateway</th><th class=\"l\">state</th>"
          "<th class=\"l\">last heard (UTC)</th></tr>\n", out);
    for (i = 0; i < PQntuples(gws); i++) {
        fprintf(out, "<tr><td class=\"l\">");
        esc(out, PQgetvalue(gws, i, 0));
        fprintf(out, "</td><td class=\"l %s\">", state_class(PQgetvalue(gws, i, 1)));
        esc(out, PQgetvalue(gws, i, 1));
        fputs("</td><td class=\"l\">", out);
        esc(out, PQgetvalue(gws, i, 2));
        fputs("</td></tr>\n", out);
    }
}

static void unit_table(FILE *out, PGresult *units)
{
    int i;

    fputs("</table>\n<h2>Units</h2><table><tr><th class=\"l\">unit</th><th class=\"l\">state"
          "</th><th class=\"l\">gateway</th><th class=\"l\">last result (UTC)</th>"
          "<th>change, gon</th><th>±2σ</th><th class=\"l\">alarm</th><th>results</th>"
          "<th>complete</th></tr>\n", out);
    for (i = 0; i < PQntuples(units); i++) {
        double got = num(units, i, 3), want = num(units, i, 4), last = num(units, i, 5);
        char when[32] = "none";

        if (!isnan(last))
            utc(when, sizeof(when), last, "%Y-%m-%d %H:%M:%S");
        fputs("<tr><td class=\"l\"><a href=\"#unit-", out);
        esc(out, PQgetvalue(units, i, 0));
        fputs("\">", out);
        esc(out, PQgetvalue(units, i, 0));
        fprintf(out, "</a></td><td class=\"l %s\">", state_class(PQgetvalue(units, i, 1)));
        esc(out, PQgetvalue(units, i, 1));
        fputs("</td><td class=\"l\">", out);
        esc(out, PQgetvalue(units, i, 2));
        fprintf(out, "</td><td class=\"l\">%s</td><td>", when);
        if (!isnan(num(units, i, 6)))
            fprintf(out, "%+.4f</td><td>%.4f", num(units, i, 6), 2 * num(units, i, 7));
        else
            fputs("</td><td>", out);
        fprintf(out, "</td><td class=\"l lvl%s\">", PQgetvalue(units, i, 8));
        esc(out, PQgetvalue(units, i, 9));
        /* complete: the share of the seqs the range spans that are here */
        if (want > 0)
            fprintf(out, "</td><td>%.0f</td><td class=\"%s\">%.1f %%</td></tr>\n", got,
                    got < want ? "lvl1" : "ok", 100 * got / want);
        else
            fputs("</td><td>0</td><td>-</td></tr>\n", out);
    }
    fputs("</table>\n", out);
}

long ct_report(const char *conninfo, const struct ct_report_req *r, FILE *out, char *err,
               size_t n)
{
    int bad_time, i;
    PGconn *c = ct_connect_query(conninfo, r->from, r->to, err, n, &bad_time);
    const char *q[1] = {r->site};
    PGresult *units = NULL, *gws = NULL;
    double t0, t1;
    char from[32], to[32], now[32];
    long drawn = -1;

    if (c == NULL)
        return bad_time ? -2 : -1;
    if (report_span(c, r, &t0, &t1, err, n) != 0 ||
        (units = unit_rows(c, r->site, t0, t1, err, n)) == NULL ||
        (gws = query(c, "SELECT gateway, state, to_char(last_seen AT TIME ZONE 'UTC',"
                        " 'YYYY-MM-DD HH24:MI:SS') FROM gateway_health WHERE site = $1"
                        " ORDER BY gateway", 1, q, err, n)) == NULL)
        goto done;
    utc(from, sizeof(from), t0, "%Y-%m-%d %H:%M:%S");
    utc(to, sizeof(to), t1, "%Y-%m-%d %H:%M:%S");
    utc(now, sizeof(now), (double)time(NULL) * 1000, "%Y-%m-%d %H:%M:%S");
    fputs("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
          "<meta name=\"generator\" content=\"smamid-centre report\"><title>smamid: ", out);
    esc(out, r->site);
    fprintf(out, " %s to %s UTC</title><style>%s</style></head><body>\n<h1>Site ", from, to,
            style);
    esc(out, r->site);
    fprintf(out, "</h1><p>%s to %s (UTC), made %s UTC from the centre's database. Bands are "
                 "±2σ; grey: no result (a gap in the sequence); red and green lines: alarm "
                 "levels raised and cleared.</p>\n", from, to, now);
    gateway_table(out, gws);
    unit_table(out, units);
    if (rejected(out, c, r->site, err, n) != 0 || site_plan(out, c, r->site, t1, err, n) != 0 ||
        chains(out, c, r->site, t0, t1, err, n) != 0)
        goto done;
    for (i = 0; i < PQntuples(units); i++)
        if (unit_section(out, c, r->site, PQgetvalue(units, i, 0), t0, t1, err, n) != 0)
            goto done;
    fputs("</body></html>\n", out);
    drawn = PQntuples(units);
done:
    PQclear(units);
    PQclear(gws);
    PQfinish(c);
    return drawn;
}
