/* SPDX-License-Identifier: MIT */
/*
 * smamid-bench-field: the decision "this slope moves" measured in the open
 * field (issue 28; scripts/bench-field runs it). Units drawn from the field
 * set (host_field.h: daily cycles, sun and shade, fronts, seasons, a lagging
 * sensor whose bias and scale follow its temperature unknown to the gateway,
 * white, flicker and random-walk noise, missed windows and restarts) go
 * through what a real one does: each sample through the unit firmware's
 * window, each window through the gateway's own pipeline (gw_pipeline_window)
 * and alarms (gw_alarm_input, libsmamid), with the gateway's configuration
 * read by the gateway's own loader from the shipped [alarms]. Time is
 * simulated: a unit-year in about a second.
 *
 * Figures, as field_<figure>: value lines: false alarms per unit-year at
 * each level on stable units; for each creep rate, the delay from its start
 * to each level (median, 90th percentile); the apparent daily tilt swing
 * the alarms see (after compensation / before); the coverage of the σ of a
 * change over 1 h, 1 day and 7 days for each kind of noise.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "firmware.h"
#include "gw_alarm.h"
#include "gw_config.h"
#include "gw_pipeline.h"
#include "host_field.h"
#include "host_window.h"
#include "smamid/smamid.h"

#define DAY_S 86400.0
#define LEVELS 3
#define RATES 5
#define SPANS 3

static const double rates_gon_day[RATES] = {0.01, 0.02, 0.05, 0.1, 0.2};
static const double spans_s[SPANS] = {3600, DAY_S, 7 * DAY_S};
static const char *const span_name[SPANS] = {"1h", "1d", "7d"};

static struct {
    double cadence_s;   /* one result per this */
    int window;         /* samples per window, at 40 Hz */
    double years;       /* each unit's time */
    int stable, creep, kind_units;
    double kind_years;
    uint64_t seed;
    const char *alarms; /* the gateway.ini whose [alarms] the units take */
    double fit_days;    /* the in-place thermal fit's learning period (0: none) */
    int verbose;        /* each stable unit's drawing and outcome on stderr */
    double rate_window_s; /* replaces [alarms] rate_window_s (0: as shipped) */
} opt = {600, 40, 1, 60, 20, 12, 0.25, 1, "examples/open-field.ini", 7, 0, 0};

/* The gateway's configuration of one unit, by the gateway's own loader: the
 * shipped [alarms] as they stand, one unit as gateway/gateway.ini's FU28
 * (mounting z+, method auto, axis x) with the part's noise declared. */
static struct gw_config cfg;

static int load_unit_config(double noise_mg)
{
    char path[] = "/tmp/smamid-bench-field.XXXXXX", line[512], err[1024];
    FILE *src = fopen(opt.alarms, "r"), *ini;
    int fd = mkstemp(path), in_alarms = 0, rc;

    if (src == NULL || fd < 0 || (ini = fdopen(fd, "w")) == NULL) {
        fprintf(stderr, "smamid-bench-field: %s: cannot read or make the configuration\n",
                opt.alarms);
        exit(1);
    }
    fprintf(ini, "[gateway]\nsite = field\nid = gw1\n[store]\npath = %s.sqlite\n"
                 "[bus b]\ndevice = /dev/null\n",
            path);
    while (fgets(line, sizeof(line), src) != NULL) {
        if (line[0] == '[')
            in_alarms = strncmp(line, "[alarms]", 8) == 0;
        /* the velocity's window in results, not seconds: the shipped 30 min
         * is 1800 results of a 1 Hz unit, and 3 of one every 10 minutes */
        if (in_alarms && strncmp(line, "rate_window_s", 13) == 0 && opt.rate_window_s > 0)
            fprintf(ini, "rate_window_s = %.0f\n", opt.rate_window_s);
        else if (in_alarms)
            fputs(line, ini);
    }
    fclose(src);
    fprintf(ini, "[unit U]\nbus = b\naddress = 1\nmounting = z+\nmethod = auto\naxis = x\n"
                 "noise_mg = %.3f\n",
            noise_mg);
    fclose(ini);
    rc = gw_config_load(path, &cfg, err, sizeof(err));
    unlink(path);
    if (rc != 0) {
        fprintf(stderr, "smamid-bench-field: %s\n", err);
        exit(1);
    }
    return 0;
}

/* What one unit's run gives. */
struct outcome {
    double years;
    int false_alarms[LEVELS]; /* rises to >= level before any creep */
    int rises[SMAMID_AQ_RATE + 1]; /* from level 0, by quantity */
    double delay_s[LEVELS];   /* creep start to level, INFINITY if never */
    double swing_sum_gon;     /* the daily swings of the change the alarms see */
    double raw_swing_sum_gon; /* ... and of the raw change */
    int refusals, fitted;     /* thermal fits refused; one made */
    double tau_h, k[2];       /* the fit's */
    long swing_days;
    double amp_sum_gon[2]; /* the days' 24-hour amplitudes: raw, compensated */
    long amp_days;
    long covered[SPANS], pairs[SPANS];
    int baseline; /* the gateway took one: without it no change, no change alarm */
};

/* A result slot: the change about x and its window's angle σ (NAN: none). */
struct slot {
    float change_gon, sigma_gon, raw_gon;
    float slow_gon[3]; /* the gateway's slow σ of a change over each span, learned so far */
};

static struct slot *slots;
static FILE *dump; /* FIELD_DUMP=FILE: the first stable unit's results, for a look */
static long nslots;

static struct smamid_series_point rate_buf[SMAMID_SERIES_MAX_POINTS];
static struct smamid_series_point inv_buf[SMAMID_SERIES_MAX_POINTS];

static void alarms_start(struct smamid_unit_alarms *ua, const struct gw_unit_cfg *c,
                         const uint8_t levels[SMAMID_AQ_COUNT])
{
    int q;

    smamid_unit_alarms_init(ua, &c->alarm, rate_buf, SMAMID_SERIES_MAX_POINTS, inv_buf,
                            SMAMID_SERIES_MAX_POINTS);
    for (q = 0; q < SMAMID_AQ_COUNT; q++) /* as gw_alarm_start after a restart */
        smamid_alarm_restore(&c->alarm.q[q], &ua->st[q], levels[q]);
}

static int tilt_level(const struct smamid_unit_alarms *ua)
{
    int q, top = 0;

    for (q = 0; q <= SMAMID_AQ_RATE; q++)
        if (ua->st[q].level > top)
            top = ua->st[q].level;
    return top;
}

static void run_unit(struct host_field_unit *fu, struct outcome *o, double years)
{
    struct fw_identity id = {1, 0x0100, {1024, 1024, 1024}, 1, 40, 2, 0};
    static struct fw_unit fw;
    struct smamid_unit_alarms ua;
    struct gw_baseline base = {0};
    struct host_thermal th;
    static struct gw_noise nz, saved_nz;
    double saved_at = -1;
    uint8_t levels[SMAMID_AQ_COUNT] = {0};
    const struct gw_unit_cfg *c;
    double t, end = years * 365.25 * DAY_S, outage_until = -1, day_lo = INFINITY,
              day_hi = -INFINITY, rday_lo = INFINITY, rday_hi = -INFINITY, dft_re[2] = {0, 0},
              dft_im[2] = {0, 0}, dft_n = 0;
    long day = 0, k;
    int top = 0, i, q;

    memset(o, 0, sizeof(*o));
    o->years = years;
    for (i = 0; i < LEVELS; i++)
        o->delay_s[i] = INFINITY;
    load_unit_config(fu->white_mg);
    c = &cfg.unit[0];
    id.window_samples = (uint16_t)opt.window;
    fw_init(&fw, &id);
    alarms_start(&ua, c, levels);
    if (opt.fit_days > 0)
        host_thermal_start(&th, opt.fit_days * DAY_S, 3, 0.02);
    gw_noise_start(&nz, 0, (uint32_t)llround(opt.cadence_s * 1000), c->alarm.rate_window_ms);
    saved_nz = nz;
    nslots = (long)(end / opt.cadence_s) + 1;
    for (k = 0; k < nslots; k++)
        slots[k].change_gon = slots[k].sigma_gon = NAN;
    for (k = 0, t = 0; t < end; k++, t = (double)k * opt.cadence_s) {
        struct smamid_reg_window w;
        struct smamid_alarm_input in;
        struct smamid_alarm_event ev[SMAMID_AQ_COUNT];
        struct gw_tilt tl;
        int16_t counts[3];
        int n, closed = 0;

        host_field_advance(fu, t);
        /* a site's life: an outage of 1-24 h four times a year, a window
         * lost now and then, and the gateway restarted twice a year (the
         * levels resume from its store, the velocity's series start again) */
        if (host_field_uniform(&fu->rng) < 4 * opt.cadence_s / (365.25 * DAY_S))
            outage_until = t + 3600 * (1 + 23 * host_field_uniform(&fu->rng));
        if (t < outage_until || host_field_uniform(&fu->rng) < 0.01)
            continue;
        if (host_field_uniform(&fu->rng) < 2 * opt.cadence_s / (365.25 * DAY_S)) {
            for (q = 0; q < SMAMID_AQ_COUNT; q++)
                levels[q] = ua.st[q].level;
            /* as the gateway's start: the thermal fit and the learned noise
             * are kept in its store (the noise as of its last hourly save) */
            alarms_start(&ua, c, levels);
            nz = saved_nz;
        }
        for (i = 0; i < opt.window && !closed; i++) {
            host_field_sample(fu, counts);
            closed = fw_sample(&fw, counts, (int32_t)lround(host_field_air_c(fu) * 1000),
                               (uint32_t)((int64_t)(t * 1000) + i * 25));
        }
        if (!closed)
            continue;
        w = fw.window;
        if (gw_pipeline_window(c, c->noise_ug_q8, &base, fw.conv, &w, &tl) != SMAMID_OK)
            continue;
        if (tl.new_baseline)
            gw_baseline_take(&tl, &base);
        o->baseline |= base.have;
        {
            int ended = opt.fit_days > 0 && gw_pipeline_thermal(c, &th, t, &w, &tl);

            o->refusals += ended && !th.valid;
            gw_pipeline_noise(&nz, (int64_t)(t * 1000), ended && th.valid, &tl);
            if (saved_at < 0 || t - saved_at >= GW_NOISE_SAVE_MS / 1000.0) {
                saved_nz = nz;
                saved_at = t;
            }
        }
        gw_alarm_input(&tl.obs, (int64_t)(t * 1000), &in);
        n = gw_alarm_update(&ua, &c->alarm, &c->alarm_sigma, &nz.rate, &tl.obs, &in, ev,
                            SMAMID_AQ_COUNT);
        for (i = 0; i < n; i++) /* first-level rises by quantity, before any creep */
            if (ev[i].quantity <= SMAMID_AQ_RATE && ev[i].from == 0 && ev[i].to > 0 &&
                t < fu->creep_start_s) {
                o->rises[ev[i].quantity]++;
                if (getenv("FIELD_WHY") != NULL)
                    fprintf(stderr, "rise q%d t %.1f d value %d thr %d rate_sigma %u sigx %u\n",
                            ev[i].quantity, t / DAY_S, ev[i].value, ev[i].threshold,
                            gw_alarm_rate_sigma(&nz.rate), tl.obs.sigma_change_ugon[0]);
            }
        {
            int now = tilt_level(&ua);

            for (i = 0; i < LEVELS; i++) {
                if (now > i && top <= i && t < fu->creep_start_s)
                    o->false_alarms[i]++;
                if (now > i && t >= fu->creep_start_s && isinf(o->delay_s[i]))
                    o->delay_s[i] = t - fu->creep_start_s;
            }
            top = now;
        }
        if (getenv("FIELD_TRACE") != NULL && t > fu->creep_start_s - DAY_S &&
            t < fu->creep_start_s + 6 * DAY_S && k % 6 == 0)
            fprintf(stderr, "trace %.2f d: change %d sig %u rate %d (have %d span %.1f h) "
                            "rate_sigma %u n %u level %d/%d still %d\n",
                    (t - fu->creep_start_s) / DAY_S, tl.obs.change_ugon[0],
                    tl.obs.sigma_change_ugon[0], ua.rate_fit.slope_per_h, ua.have_rate,
                    ua.rate_fit.span_ms / 3.6e6, gw_alarm_rate_sigma(&nz.rate), nz.rate.n,
                    ua.st[SMAMID_AQ_CHANGE_H1].level, ua.st[SMAMID_AQ_RATE].level, tl.still);
        if (!tl.obs.have_change)
            continue;
        slots[k].change_gon = (float)(tl.obs.change_ugon[0] / 1e6);
        slots[k].raw_gon = (float)(tl.raw_change_ugon / 1e6);
        slots[k].sigma_gon = (float)(tl.sigma_ugon / 1e6);
        /* what the gateway knows of the slow noise now, over each span */
        for (i = 0; i < SPANS; i++) {
            double v = gw_noise_slow_ugon(&nz, spans_s[i]);

            slots[k].slow_gon[i] = v < 0 ? 0 : (float)(v / 1e6);
        }
        o->fitted |= opt.fit_days > 0 && th.valid;
        if (dump != NULL)
            fprintf(dump, "%.0f %.5f %.5f %.3f %.3f %d\n", t, slots[k].raw_gon, slots[k].change_gon,
                    w.temp_mdegc / 1000.0, fu->sensor_temp_c, top);
        /* the day's swing of what the alarms see, on stable units */
        if ((long)(t / DAY_S) != day) {
            if (day_hi > day_lo && rday_hi > rday_lo) {
                o->swing_sum_gon += day_hi - day_lo;
                o->raw_swing_sum_gon += rday_hi - rday_lo;
                o->swing_days++;
            }
            /* the day's 24-hour component (one DFT bin), of a day mostly there */
            if (dft_n > 0.8 * DAY_S / opt.cadence_s) {
                for (i = 0; i < 2; i++)
                    o->amp_sum_gon[i] += 2 / dft_n * hypot(dft_re[i], dft_im[i]);
                o->amp_days++;
            }
            dft_n = 0;
            memset(dft_re, 0, sizeof(dft_re));
            memset(dft_im, 0, sizeof(dft_im));
            day = (long)(t / DAY_S);
            day_lo = rday_lo = INFINITY;
            day_hi = rday_hi = -INFINITY;
        }
        if (t < fu->creep_start_s) {
            double v = slots[k].change_gon, r = slots[k].raw_gon;

            day_lo = v < day_lo ? v : day_lo;
            day_hi = v > day_hi ? v : day_hi;
            rday_lo = r < rday_lo ? r : rday_lo;
            rday_hi = r > rday_hi ? r : rday_hi;
            for (i = 0; i < 2; i++) {
                double x = i == 0 ? r : v, ph = 2 * 3.14159265358979323846 * t / DAY_S;

                dft_re[i] += x * cos(ph);
                dft_im[i] += x * sin(ph);
            }
            dft_n++;
        }
    }
    if (getenv("FIELD_WHY") != NULL && !isinf(fu->creep_start_s))
        fprintf(stderr, "creep %.2f from %.1f d: delay %.2f d, fits refused %d, fitted %d, "
                        "white %.2f mg rw %.3f\n",
                fu->creep_gon_day, fu->creep_start_s / DAY_S, o->delay_s[0] / DAY_S,
                o->refusals, opt.fit_days > 0 && th.valid, fu->white_mg,
                fu->rw_mg_per_sqrt_day);
    if (opt.fit_days > 0 && th.valid) {
        o->tau_h = host_thermal_tau_s(&th) / 3600;
        o->k[0] = th.k_gon_per_c[0];
        o->k[1] = th.k_gon_per_c[1];
    }
    /* the σ of a change between two results span apart, on a stable slope:
     * the true change is 0, so |Δ| ≤ 2σ should hold 95 % of the time. The σ
     * is the two results' own and the slow noise the gateway had learned by
     * the later one (smamid/noise.h) */
    for (i = 0; i < SPANS; i++) {
        long d = lround(spans_s[i] / opt.cadence_s);

        for (k = 0; k + d < nslots; k++) {
            const struct slot *a = &slots[k], *b = &slots[k + d];
            double s;

            if (isnan(a->change_gon) || isnan(b->change_gon) ||
                (double)(k + d) * opt.cadence_s >= fu->creep_start_s)
                continue;
            s = sqrt((double)a->sigma_gon * a->sigma_gon + (double)b->sigma_gon * b->sigma_gon +
                     (double)b->slow_gon[i] * b->slow_gon[i]);
            o->pairs[i]++;
            o->covered[i] += fabs((double)b->change_gon - a->change_gon) <= 2 * s;
        }
    }
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;

    return (x > y) - (x < y);
}

static double quantile(double *v, int n, double p)
{
    int i;

    qsort(v, (size_t)n, sizeof(*v), cmp_double);
    i = (int)ceil(p * n) - 1;
    return v[i < 0 ? 0 : (i >= n ? n - 1 : i)];
}

static void print_days(const char *name, double s)
{
    if (isinf(s))
        printf("%s: inf\n", name);
    else
        printf("%s: %.2f\n", name, s / DAY_S);
}

static void usage(void)
{
    printf("usage: smamid-bench-field [-a GATEWAY_INI] [-s STABLE] [-c CREEP] [-y YEARS]\n"
           "                          [-k KIND_UNITS] [-r CADENCE_S] [-w WINDOW] [-S SEED]\n"
           "The gateway's processing over simulated unit-years in the open field\n"
           "(docs/benchmarks.md, The open field); prints field_<figure>: value lines.\n"
           "  -a FILE  the [alarms] of this file (default examples/open-field.ini)\n"
           "  -s N     stable units of the field set (default 60)\n"
           "  -c N     creeping units per rate (default 20)\n"
           "  -y Y     years of each (default 1)\n"
           "  -k N     units of each noise kind for the σ coverage (default 12, 0.25 years)\n"
           "  -r S     one result every S seconds (default 600)\n"
           "  -w N     samples per window at 40 Hz (default 40)\n"
           "  -S N     the seed (default 1)\n"
           "  -f DAYS  the in-place thermal fit's learning period (default 7; 0: none)\n"
           "  -R S     the velocity's window instead of [alarms] rate_window_s (default 0:\n"
           "           as in the file; gateway/gateway.ini's 30 min is meant for a result\n"
           "           a second, -R 86400 gives its units a day)\n"
           "  -v       each stable unit's drawing and outcome on stderr\n"
           "Diagnostics on stderr: FIELD_WHY=1 each false rise and each creeping unit's\n"
           "delay; FIELD_ONLY=J*100+I only creeping unit I of rate J; FIELD_TRACE=1 its\n"
           "results around the creep's start; FIELD_DUMP=FILE the first stable unit's.\n");
}

int main(int argc, char **argv)
{
    static const char *const kinds[] = {"white", "flicker", "rw", "field"};
    struct host_field_ranges field, r;
    struct outcome o;
    double fa[LEVELS] = {0}, years = 0, swing = 0, raw_swing = 0, cov_min = 100, cov_max = 0;
    int no_baseline = 0, refusals = 0, fitted = 0;
    double rises[SMAMID_AQ_RATE + 1] = {0};
    static const char *const qname[] = {"change_x", "change_y", "change_total", "rate"};
    double *delays;
    long swing_days = 0, amp_days = 0;
    double amp[2] = {0, 0};
    int ch, i, j, l;
    struct timespec t0, t1;

    while ((ch = getopt(argc, argv, "a:s:c:y:k:r:w:S:f:R:vh")) != -1) {
        switch (ch) {
        case 'a': opt.alarms = optarg; break;
        case 's': opt.stable = atoi(optarg); break;
        case 'c': opt.creep = atoi(optarg); break;
        case 'y': opt.years = atof(optarg); break;
        case 'k': opt.kind_units = atoi(optarg); break;
        case 'r': opt.cadence_s = atof(optarg); break;
        case 'w': opt.window = atoi(optarg); break;
        case 'S': opt.seed = strtoull(optarg, NULL, 10); break;
        case 'f': opt.fit_days = atof(optarg); break;
        case 'v': opt.verbose = 1; break;
        case 'R': opt.rate_window_s = atof(optarg); break;
        case 'h': usage(); return 0;
        default: usage(); return 2;
        }
    }
    if (opt.stable < 1 || opt.creep < 1 || opt.years <= 0 || opt.cadence_s < 1 ||
        opt.window < 2 || opt.window > 65535) {
        usage();
        return 2;
    }
    clock_gettime(CLOCK_MONOTONIC, &t0);
    slots = malloc(sizeof(*slots) * ((size_t)(opt.years * 365.25 * DAY_S / opt.cadence_s) + 2));
    delays = malloc(sizeof(*delays) * (size_t)opt.creep * LEVELS);
    if (slots == NULL || delays == NULL)
        return 1;
    host_field_defaults(&field);
    printf("field_cadence_s: %.0f\nfield_window_samples: %d\nfield_rate_window_s: %.0f\n",
           opt.cadence_s, opt.window, opt.rate_window_s);

    /* stable units of the field set: false alarms, the daily swing, σ */
    for (i = 0; i < opt.stable; i++) {
        struct host_field_unit u;

        host_field_draw(&u, &field, opt.seed * 1000003 + (uint64_t)i);
        if (i == 0 && getenv("FIELD_DUMP") != NULL)
            dump = fopen(getenv("FIELD_DUMP"), "w");
        run_unit(&u, &o, opt.years);
        if (dump != NULL) {
            fclose(dump);
            dump = NULL;
        }
        if (opt.verbose)
            fprintf(stderr,
                    "unit %d: white %.2f mg, lag %.2f h, swing %.1f C, sun %.1f C, bias/C %.2f "
                    "%.2f %.2f mg, scale/C %.0f ppm, rw %.3f, flicker %.3f: false %d %d %d, "
                    "swing %.3f -> %.3f gon, last fit tau %.1f h k %.5f %.5f gon/C\n",
                    i, u.white_mg, u.lag_s / 3600, u.daily_swing_c, u.sun_c, u.bias_mg_per_c[0],
                    u.bias_mg_per_c[1], u.bias_mg_per_c[2], u.scale_ppm_per_c[0],
                    u.rw_mg_per_sqrt_day, u.flicker_mg, o.false_alarms[0], o.false_alarms[1],
                    o.false_alarms[2], o.raw_swing_sum_gon / (double)(o.swing_days ? o.swing_days : 1),
                    o.swing_sum_gon / (double)(o.swing_days ? o.swing_days : 1), o.tau_h, o.k[0], o.k[1]);
        years += o.years;
        for (l = 0; l < LEVELS; l++)
            fa[l] += o.false_alarms[l];
        for (l = 0; l <= SMAMID_AQ_RATE; l++)
            rises[l] += o.rises[l];
        swing += o.swing_sum_gon;
        raw_swing += o.raw_swing_sum_gon;
        swing_days += o.swing_days;
        amp[0] += o.amp_sum_gon[0];
        amp[1] += o.amp_sum_gon[1];
        amp_days += o.amp_days;
        no_baseline += !o.baseline;
        refusals += o.refusals;
        fitted += o.fitted;
    }
    printf("field_unit_years_stable: %.1f\n", years);
    printf("field_units_without_baseline_percent: %.1f\n", 100.0 * no_baseline / opt.stable);
    for (l = 0; l < LEVELS; l++)
        printf("field_false_alarms_per_unit_year_level%d: %.2f\n", l + 1, fa[l] / years);
    for (l = 0; l <= SMAMID_AQ_RATE; l++)
        printf("field_false_rises_per_unit_year_%s: %.2f\n", qname[l], rises[l] / years);
    printf("field_thermal_fit_days: %g\n", opt.fit_days);
    printf("field_units_fitted_percent: %.1f\n", 100.0 * fitted / opt.stable);
    printf("field_fits_refused_per_unit: %.2f\n", (double)refusals / opt.stable);
    printf("field_daily_swing_gon_before: %.4f\n", raw_swing / (double)swing_days);
    printf("field_daily_swing_gon_after: %.4f\n", swing / (double)swing_days);
    printf("field_daily_amplitude_gon_before: %.4f\n", amp[0] / (double)amp_days);
    printf("field_daily_amplitude_gon_after: %.4f\n", amp[1] / (double)amp_days);
    printf("field_residual_daily_amplitude_ratio: %.3f\n", amp[1] / amp[0]);

    /* creep from a random day between 30 and 240, to the end of the year */
    for (j = 0; j < RATES; j++) {
        char name[96];

        for (i = 0; i < opt.creep; i++) {
            struct host_field_unit u;

            if (getenv("FIELD_ONLY") != NULL && atoi(getenv("FIELD_ONLY")) != j * 100 + i) {
                for (l = 0; l < LEVELS; l++)
                    delays[l * opt.creep + i] = INFINITY;
                continue;
            }
            host_field_draw(&u, &field, opt.seed * 7000003 + (uint64_t)(j * 10000 + i));
            u.creep_gon_day = rates_gon_day[j];
            u.creep_start_s = DAY_S * (30 + 210 * host_field_uniform(&u.rng));
            run_unit(&u, &o, opt.years);
            for (l = 0; l < LEVELS; l++)
                delays[l * opt.creep + i] = o.delay_s[l];
        }
        for (l = 0; l < LEVELS; l++) {
            const char *sfx = l == 0 ? "" : (l == 1 ? "_level2" : "_level3");

            snprintf(name, sizeof(name), "field_delay_days_median_%g%s", rates_gon_day[j], sfx);
            print_days(name, quantile(delays + l * opt.creep, opt.creep, 0.5));
            snprintf(name, sizeof(name), "field_delay_days_p90_%g%s", rates_gon_day[j], sfx);
            print_days(name, quantile(delays + l * opt.creep, opt.creep, 0.9));
        }
    }

    /* the σ of a change, by kind of noise: white only, with flicker, with a
     * random walk (each without thermal terms), and the whole field set */
    for (j = 0; j < 4; j++) {
        long cov[SPANS] = {0}, pairs[SPANS] = {0};

        r = field;
        if (j < 3) {
            r.bias_mg_per_c[0] = r.bias_mg_per_c[1] = 0;
            r.scale_ppm_per_c[0] = r.scale_ppm_per_c[1] = 0;
            if (j != 1)
                r.flicker_mg[0] = r.flicker_mg[1] = 0;
            if (j != 2)
                r.rw_mg_per_sqrt_day[0] = r.rw_mg_per_sqrt_day[1] = 0;
        }
        for (i = 0; i < opt.kind_units; i++) {
            struct host_field_unit u;

            host_field_draw(&u, &r, opt.seed * 9000011 + (uint64_t)(j * 10000 + i));
            run_unit(&u, &o, opt.kind_years);
            for (l = 0; l < SPANS; l++) {
                cov[l] += o.covered[l];
                pairs[l] += o.pairs[l];
            }
        }
        for (l = 0; l < SPANS; l++) {
            double pct = pairs[l] ? 100.0 * (double)cov[l] / (double)pairs[l] : NAN;

            printf("field_sigma_coverage_%s_%s: %.1f\n", kinds[j], span_name[l], pct);
            cov_min = pct < cov_min ? pct : cov_min;
            cov_max = pct > cov_max ? pct : cov_max;
        }
    }
    printf("field_sigma_coverage_min: %.1f\nfield_sigma_coverage_max: %.1f\n", cov_min, cov_max);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("field_run_s: %.1f\n", (double)(t1.tv_sec - t0.tv_sec) +
                                      (double)(t1.tv_nsec - t0.tv_nsec) / 1e9);
    free(slots);
    free(delays);
    return 0;
}
