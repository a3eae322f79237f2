/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "scenario.h"

#include "host_ini.h"

#include <errno.h>
#include <stddef.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

struct parse {
    struct scenario *sc;
    struct unit_spec *cur;
    struct host_ini *ini;
};

/* the first error only, as "FILE:LINE: message"; 0 for inih */
#define fail(p, ...) host_ini_fail((p)->ini, __VA_ARGS__)

/* Exactly n numbers (n_opt more optional); "-" stands for "until the end"
 * (-1) where a time is asked. Returns how many were read, or -1. */
static int numbers(const char *s, double *out, int n, int n_opt)
{
    static const double until_end = -1;

    return host_parse_numbers(s, out, n, n_opt, &until_end);
}

static int in_range(double v, double lo, double hi)
{
    return v >= lo && v <= hi;
}

/* A fault's parameter when its line gives none. */
static double default_param(enum fault_kind k)
{
    switch (k) {
    case FAULT_EXCEPTION:
        return 6; /* server busy */
    case FAULT_LATE:
        return 300;
    case FAULT_TRAILING:
        return 12;
    case FAULT_DRIP:
        return 100;
    case FAULT_GARBAGE:
        return 20;
    default:
        return 0;
    }
}

static void unit_defaults(struct unit_spec *u, int address)
{
    int i;

    memset(u, 0, sizeof(*u));
    u->address = address;
    snprintf(u->name, sizeof(u->name), "unit%d", address);
    u->serial = 0x534D0000u + (uint32_t)address;
    for (i = 0; i < 3; i++) {
        /* the paper's unit: bias and scale about 1e-3, scale −0.045 %/°C */
        u->bias_mg[i] = 1.0;
        u->scale_ppm[i] = 1000;
        u->scale_tc_ppm_per_c[i] = -450;
        u->sens_lsb_per_g[i] = 1024;
    }
    u->temp_ref_c = 20;
    u->temp_mean_c = 15; /* a field profile's mean, when one is given */
    u->noise_mg = 0.1;
    u->sample_rate_hz = 40;
    u->full_scale_g = 2;
    u->window_samples = 40;
}

static int orientation_ok(struct parse *p, double pitch, double roll, const char *name)
{
    if (!in_range(pitch, -100, 100))
        return fail(p, "%s: pitch %g gon is not an orientation (allowed −100..100)", name, pitch);
    if (!in_range(roll, -400, 400))
        return fail(p, "%s: roll %g gon out of range (−400..400)", name, roll);
    return 1;
}

/* The keys that are numbers into a unit's fields: one line each. A value
 * is n blank-separated numbers, each within its [lo, hi] (and an integer, or
 * one of `only`, where asked); the message says what was expected. */
enum field_type { F_DOUBLE, F_U16 };

struct number_key {
    const char *key;
    int n;
    enum field_type type;
    size_t off;
    double lo[6], hi[6];
    int integer;
    double only[3]; /* the values allowed, when not 0 */
    const char *expect;
};

#define D3(lo, hi) {lo, lo, lo}, {hi, hi, hi}
#define D6(lo, hi) {lo, lo, lo, lo, lo, lo}, {hi, hi, hi, hi, hi, hi}
#define AT(f) offsetof(struct unit_spec, f)
static const struct number_key number_keys[] = {
    {"bias_mg", 3, F_DOUBLE, AT(bias_mg), D3(-500, 500), 0, {0}, "three numbers within -500..500"},
    {"scale_ppm", 3, F_DOUBLE, AT(scale_ppm), D3(-100000, 100000), 0, {0},
     "three numbers within -100000..100000"},
    {"bias_tc_mg_per_c", 3, F_DOUBLE, AT(bias_tc_mg_per_c), D3(-50, 50), 0, {0},
     "three numbers within -50..50"},
    {"scale_tc_ppm_per_c", 3, F_DOUBLE, AT(scale_tc_ppm_per_c), D3(-10000, 10000), 0, {0},
     "three numbers within -10000..10000"},
    {"cross_ppm", 6, F_DOUBLE, AT(cross_ppm), D6(-100000, 100000), 0, {0},
     "six numbers XY XZ YX YZ ZX ZY, each within -100000..100000"},
    {"mount_gon", 3, F_DOUBLE, AT(mount_gon), {-200, -20, -20}, {200, 20, 20}, 0, {0},
     "YAW (±200) PITCH ROLL (±20) in gon"},
    {"sensitivity", 3, F_U16, AT(sens_lsb_per_g), D3(974, 1074), 1, {0},
     "three integers 974..1074 (LSb/g at ±2 g)"},
    {"noise_mg", 1, F_DOUBLE, AT(noise_mg), {0}, {100}, 0, {0}, "0..100"},
    {"map_version", 1, F_U16, AT(map_version), {1}, {65535}, 1, {0}, "1..65535"},
    {"temp_ref_c", 1, F_DOUBLE, AT(temp_ref_c), {-40}, {85}, 0, {0}, "−40..85 °C"},
    {"sample_rate_hz", 1, F_U16, AT(sample_rate_hz), {40}, {640}, 1, {40, 160, 640},
     "40, 160 or 640"},
    {"full_scale_g", 1, F_U16, AT(full_scale_g), {2}, {6}, 1, {2, 6}, "2 or 6"},
    {"window_samples", 1, F_U16, AT(window_samples), {2}, {65535}, 1, {0},
     "an integer 2..65535"},
    /* the open field: host_field's model (docs/unit-sim.md, The open field) */
    {"temp_mean_c", 1, F_DOUBLE, AT(temp_mean_c), {-30}, {40}, 0, {0}, "−30..40 °C"},
    {"daily_swing_c", 1, F_DOUBLE, AT(daily_swing_c), {0}, {40}, 0, {0},
     "0..40 °C peak to peak"},
    {"sun_c", 1, F_DOUBLE, AT(sun_c), {0}, {20}, 0, {0}, "0..20 °C"},
    {"front_c", 1, F_DOUBLE, AT(front_c), {0}, {20}, 0, {0}, "0..20 °C"},
    {"season_c", 1, F_DOUBLE, AT(season_c), {0}, {30}, 0, {0}, "0..30 °C"},
    {"thermal_lag_h", 1, F_DOUBLE, AT(thermal_lag_h), {0}, {12}, 0, {0}, "0..12 hours"},
    {"flicker_mg", 1, F_DOUBLE, AT(flicker_mg), {0}, {10}, 0, {0}, "0..10 mg"},
    {"random_walk_mg", 1, F_DOUBLE, AT(random_walk_mg), {0}, {10}, 0, {0},
     "0..10 mg per square root of a day"},
};
#undef D3
#undef D6
#undef AT

static int allowed(const struct number_key *k, int i, double v)
{
    size_t j;

    if (!in_range(v, k->lo[i], k->hi[i]) || (k->integer && v != floor(v)))
        return 0;
    if (k->only[0] == 0)
        return 1;
    for (j = 0; j < sizeof(k->only) / sizeof(k->only[0]); j++)
        if (v == k->only[j])
            return 1;
    return 0;
}

/* 1 taken, 0 a bad value (reported), -1 not one of these keys. */
static int number_key(struct parse *p, struct unit_spec *u, const char *name, const char *value)
{
    size_t k;
    double v[6];
    int i;

    for (k = 0; k < sizeof(number_keys) / sizeof(number_keys[0]); k++) {
        const struct number_key *nk = &number_keys[k];

        if (strcmp(name, nk->key) != 0)
            continue;
        if (numbers(value, v, nk->n, 0) != nk->n)
            return fail(p, "%s = %s: expected %s", name, value, nk->expect);
        for (i = 0; i < nk->n; i++)
            if (!allowed(nk, i, v[i]))
                return fail(p, "%s = %s: expected %s", name, value, nk->expect);
        for (i = 0; i < nk->n; i++) {
            char *f = (char *)u + nk->off;

            if (nk->type == F_DOUBLE)
                ((double *)(void *)f)[i] = v[i];
            else
                ((uint16_t *)(void *)f)[i] = (uint16_t)v[i];
        }
        return 1;
    }
    return -1;
}

static int key_warmup(struct parse *p, struct unit_spec *u, const char *name, const char *value)
{
    double v[8];

    (void)name; /* the message names its one key */
    if (numbers(value, v, 2, 0) != 2 || !in_range(v[0], -20, 20) || !(v[1] > 0))
        return fail(p, "warmup = %s: expected DELTA_C (±20) TAU_S (> 0)", value);
    u->warmup_c = v[0];
    u->warmup_tau_s = v[1];
    return 1;
}

static int key_settle(struct parse *p, struct unit_spec *u, const char *name, const char *value)
{
    double v[8];

    (void)name; /* the message names its one key */
    if (numbers(value, v, 2, 0) != 2 || !in_range(v[0], 0, 10) || !(v[1] > 0))
        return fail(p, "settle = %s: expected GON (0..10) TAU_S (> 0)", value);
    u->settle_gon = v[0];
    u->settle_tau_s = v[1];
    return 1;
}

static int key_name(struct parse *p, struct unit_spec *u, const char *name, const char *value)
{
    (void)name; /* the message names its one key */
    if (strlen(value) == 0 || strlen(value) >= sizeof(u->name))
        return fail(p, "name = %s: 1..31 characters", value);
    snprintf(u->name, sizeof(u->name), "%s", value);
    return 1;
}

static int key_start(struct parse *p, struct unit_spec *u, const char *name, const char *value)
{
    double v[8];

    if (numbers(value, v, 2, 0) != 2)
        return fail(p, "start = %s: expected PITCH ROLL in gon", value);
    if (!orientation_ok(p, v[0], v[1], name))
        return 0;
    u->start_pitch_gon = v[0];
    u->start_roll_gon = v[1];
    return 1;
}

static int key_loop(struct parse *p, struct unit_spec *u, const char *name, const char *value)
{
    (void)name; /* the message names its one key */
    if (strcmp(value, "yes") != 0 && strcmp(value, "no") != 0)
        return fail(p, "loop = %s: expected yes or no", value);
    u->loop = strcmp(value, "yes") == 0;
    return 1;
}

static int key_schedule(struct parse *p, struct unit_spec *u, const char *name, const char *value)
{
    double v[8];
    int n;

    struct segment *s;

    if (u->nseg == SIM_MAX_SEGMENTS)
        return fail(p, "more than %d schedule entries", SIM_MAX_SEGMENTS);
    s = &u->seg[u->nseg];
    memset(s, 0, sizeof(*s));
    if (strcmp(name, "hold") == 0) {
        if (numbers(value, v, 1, 0) != 1 || !(v[0] > 0))
            return fail(p, "hold = %s: expected SECONDS > 0", value);
        s->kind = SEG_HOLD;
    } else if (strcmp(name, "turn") == 0) {
        n = numbers(value, v, 3, 1);
        if (n < 0 || !(v[0] > 0))
            return fail(p, "turn = %s: expected SECONDS PITCH ROLL [KNOCK_MG]", value);
        if (!orientation_ok(p, v[1], v[2], name))
            return 0;
        s->kind = SEG_TURN;
        s->pitch_gon = v[1];
        s->roll_gon = v[2];
        s->knock_mg = n == 4 ? v[3] : 0;
        if (!in_range(s->knock_mg, 0, 2000))
            return fail(p, "turn = %s: knock 0..2000 mg", value);
    } else if (strcmp(name, "failure") == 0) {
        if (numbers(value, v, 4, 0) != 4 || !(v[0] > 0) || !(v[1] > v[0]) ||
            !in_range(v[2], -1000, 1000) || !in_range(v[3], -1000, 1000))
            return fail(p,
                        "failure = %s: expected SECONDS TIME_TO_FAILURE_S (> SECONDS) "
                        "PITCH_GON_PER_H ROLL_GON_PER_H",
                        value);
        s->kind = SEG_FAILURE;
        s->ttf_s = v[1];
        s->pitch_gon = v[2];
        s->roll_gon = v[3];
    } else {
        if (numbers(value, v, 3, 0) != 3 || !(v[0] > 0) || !in_range(v[1], -1000, 1000) ||
            !in_range(v[2], -1000, 1000))
            return fail(p, "creep = %s: expected SECONDS PITCH_GON_PER_H ROLL_GON_PER_H", value);
        s->kind = SEG_CREEP;
        s->pitch_gon = v[1];
        s->roll_gon = v[2];
    }
    s->duration_s = v[0];
    u->nseg++;
    return 1;
}

static int key_temperature(struct parse *p, struct unit_spec *u, const char *name,
                           const char *value)
{
    /* T:C pairs, times increasing */
    const char *q = value;

    (void)name; /* the message names its one key */
    while (*q != '\0') {
        double t, c;
        char *end;

        while (*q == ' ')
            q++;
        if (*q == '\0')
            break;
        t = strtod(q, &end);
        if (end == q || *end != ':')
            return fail(p, "temperature = %s: expected SECONDS:CELSIUS pairs", value);
        q = end + 1;
        c = strtod(q, &end);
        if (end == q || !in_range(c, -40, 85) || !(t >= 0))
            return fail(p, "temperature = %s: times ≥ 0 s, temperatures −40..85 °C", value);
        q = end;
        if (u->ntemp == SIM_MAX_TEMPS)
            return fail(p, "more than %d temperature points", SIM_MAX_TEMPS);
        if (u->ntemp > 0 && !(t > u->temp[u->ntemp - 1].t_s))
            return fail(p, "temperature = %s: times must increase", value);
        u->temp[u->ntemp].t_s = t;
        u->temp[u->ntemp].temp_c = c;
        u->ntemp++;
    }
    return 1;
}

static int key_fault(struct parse *p, struct unit_spec *u, const char *name, const char *value)
{
    static const char *const kinds[] = {"dead",        "late",     "crc",        "wrong_address",
                                        "exception",   "stuck",    "saturation", "restart",
                                        "implausible", "trailing", "drip",       "garbage",
                                        "wrong_count"};
    double v[8];
    int n;
    char kind[32];
    const char *rest = value;
    struct fault *fl;
    size_t k;

    (void)name; /* the message names its one key */
    for (k = 0; rest[k] != '\0' && rest[k] != ' ' && k + 1 < sizeof(kind); k++)
        kind[k] = rest[k];
    kind[k] = '\0';
    rest += k;
    if (u->nfault == SIM_MAX_FAULTS)
        return fail(p, "more than %d faults", SIM_MAX_FAULTS);
    fl = &u->fault[u->nfault];
    for (k = 0; k < sizeof(kinds) / sizeof(kinds[0]); k++)
        if (strcmp(kind, kinds[k]) == 0)
            break;
    if (k == sizeof(kinds) / sizeof(kinds[0]))
        return fail(p,
                    "fault = %s: unknown kind (dead, late, crc, wrong_address, exception, "
                    "stuck, saturation, restart, implausible, trailing, drip, garbage, "
                    "wrong_count)",
                    value);
    fl->kind = (enum fault_kind)k;
    n = numbers(rest, v, fl->kind == FAULT_RESTART ? 1 : 2, 1);
    if (n < 0 || !(v[0] >= 0))
        return fail(p, "fault = %s: expected KIND START_S END_S|- [PARAM] (restart: START_S)",
                    value);
    fl->start_s = v[0];
    fl->end_s = fl->kind == FAULT_RESTART ? v[0] : v[1];
    fl->param = n == 3 ? v[2] : default_param(fl->kind);
    if (fl->end_s >= 0 && fl->end_s < fl->start_s)
        return fail(p, "fault = %s: ends before it starts", value);
    if ((fl->kind == FAULT_EXCEPTION && !in_range(fl->param, 1, 11)) ||
        ((fl->kind == FAULT_LATE || fl->kind == FAULT_DRIP) && !in_range(fl->param, 1, 60000)) ||
        ((fl->kind == FAULT_TRAILING || fl->kind == FAULT_GARBAGE) && !in_range(fl->param, 1, 256)))
        return fail(p,
                    "fault = %s: parameter out of range (exception 1..11, late and drip "
                    "1..60000 ms, trailing and garbage 1..256 bytes)",
                    value);
    u->nfault++;
    return 1;
}

/* The keys with more than numbers in them, one function each. */
static const struct struct_key {
    const char *key;
    int (*func)(struct parse *p, struct unit_spec *u, const char *name, const char *value);
} struct_keys[] = {
    {"warmup", key_warmup},    {"settle", key_settle},
    {"name", key_name},        {"start", key_start},
    {"loop", key_loop},        {"hold", key_schedule},
    {"turn", key_schedule},    {"creep", key_schedule},
    {"failure", key_schedule}, {"temperature", key_temperature},
    {"fault", key_fault},
};

/* "unknown key", and every key there is */
static int unknown_key(struct parse *p, const char *name, const char *section)
{
    char list[1024];
    size_t k, len = 0;

    for (k = 0; k < sizeof(number_keys) / sizeof(number_keys[0]) && len < sizeof(list); k++)
        len += (size_t)snprintf(list + len, sizeof(list) - len, "%s%s", k ? ", " : "",
                                number_keys[k].key);
    for (k = 0; k < sizeof(struct_keys) / sizeof(struct_keys[0]) && len < sizeof(list); k++)
        len += (size_t)snprintf(list + len, sizeof(list) - len, ", %s", struct_keys[k].key);
    return fail(p, "unknown key \"%s\" in [%s] (%s)", name, section, list);
}

static int handler(struct host_ini *ini, const char *section, const char *name, const char *value)
{
    struct parse *p = ini->user;
    struct unit_spec *u;
    int i, rc;

    p->ini = ini;
    if (strncmp(section, "unit ", 5) != 0)
        return fail(p, "section [%s]: expected [unit ADDRESS]", section);
    {
        char *end;
        long addr = strtol(section + 5, &end, 10);

        if (*end != '\0' || addr < 1 || addr > 247)
            return fail(p, "section [%s]: the address must be 1..247", section);
        if (p->cur == NULL || p->cur->address != addr) {
            for (i = 0; i < p->sc->nunits; i++)
                if (p->sc->unit[i].address == addr)
                    return fail(p, "section [%s] appears twice", section);
            if (p->sc->nunits == SIM_MAX_UNITS)
                return fail(p, "more than %d units", SIM_MAX_UNITS);
            p->cur = &p->sc->unit[p->sc->nunits++];
            unit_defaults(p->cur, (int)addr);
        }
    }
    u = p->cur;

    rc = number_key(p, u, name, value);
    if (rc > 0 && (strcmp(name, "temp_mean_c") == 0 || strcmp(name, "daily_swing_c") == 0 ||
                   strcmp(name, "sun_c") == 0 || strcmp(name, "front_c") == 0 ||
                   strcmp(name, "season_c") == 0)) {
        if (u->ntemp > 0)
            return fail(p, "%s: [%s] has temperature = points already: give them or the "
                           "field profile, not both", name, section);
        u->field_profile = 1;
    }
    if (rc >= 0)
        return rc;
    if (strcmp(name, "temperature") == 0 && u->field_profile)
        return fail(p, "temperature: [%s] has a field profile already (temp_mean_c, "
                       "daily_swing_c, sun_c, front_c, season_c): give it or the points, not both",
                    section);
    for (i = 0; i < (int)(sizeof(struct_keys) / sizeof(struct_keys[0])); i++)
        if (strcmp(name, struct_keys[i].key) == 0)
            return struct_keys[i].func(p, u, name, value);
    return unknown_key(p, name, section);
}

int scenario_load(const char *path, struct scenario *sc, char *err, size_t errlen)
{
    /* the schedule's steps and the faults are lists: their keys come again */
    static const char *const lists[] = {"hold", "turn", "creep", "failure", "fault", NULL};
    struct parse p;

    memset(sc, 0, sizeof(*sc));
    memset(&p, 0, sizeof(p));
    p.sc = sc;
    if (host_ini_parse_list(path, handler, &p, lists, err, errlen) != 0)
        return -1;
    if (sc->nunits == 0) {
        snprintf(err, errlen, "%s: no [unit ADDRESS] section", path);
        return -1;
    }
    return 0;
}

/* How far a segment has moved the unit τ s into it, in hours at its (initial)
 * rate: τ/3600 for a steady creep; for tertiary creep to failure at T,
 * v = v0 T / (T − τ) (Fukuzono 1985), so T/3600 · ln(T / (T − τ)). */
static double creep_hours(const struct segment *s, double tau)
{
    if (s->kind == SEG_FAILURE)
        return s->ttf_s / 3600 * log(s->ttf_s / (s->ttf_s - tau));
    return tau / 3600;
}

/* Where the schedule is at t: start orientation of the segment and its index. */
void scenario_attitude(const struct unit_spec *u, double t_s, double *pitch_gon, double *roll_gon,
                       double *knock_g)
{
    double p = u->start_pitch_gon, r = u->start_roll_gon, t0 = 0, total = 0;
    double dp = 0, dr = 0; /* what the last turn left to creep (settle) */
    int i;

    *knock_g = 0;
    for (i = 0; i < u->nseg; i++)
        total += u->seg[i].duration_s;
    if (u->loop && total > 0)
        t_s = fmod(t_s, total);
    for (i = 0; i < u->nseg; i++) {
        const struct segment *s = &u->seg[i];
        double f = (t_s - t0) / s->duration_s;

        if (t_s < t0 + s->duration_s) {
            if (s->kind == SEG_TURN) {
                /* a turn stops short by settle_gon of its direction: the rest
                 * comes as a slow creep in what follows */
                double len = hypot(s->pitch_gon - p, s->roll_gon - r);
                double k = len > 0 ? 1 - (u->settle_gon < len ? u->settle_gon : len) / len : 1;

                *pitch_gon = p + (s->pitch_gon - p) * k * f;
                *roll_gon = r + (s->roll_gon - r) * k * f;
                if (t_s - t0 < 0.5)
                    *knock_g = s->knock_mg / 1000;
            } else if (s->kind == SEG_CREEP || s->kind == SEG_FAILURE) {
                *pitch_gon = p + s->pitch_gon * creep_hours(s, t_s - t0);
                *roll_gon = r + s->roll_gon * creep_hours(s, t_s - t0);
            } else {
                double e = u->settle_tau_s > 0 ? exp(-(t_s - t0) / u->settle_tau_s) : 0;

                *pitch_gon = p - dp * e;
                *roll_gon = r - dr * e;
            }
            return;
        }
        dp = dr = 0;
        if (s->kind == SEG_TURN) {
            double len = hypot(s->pitch_gon - p, s->roll_gon - r);
            double k = len > 0 ? (u->settle_gon < len ? u->settle_gon : len) / len : 0;

            dp = (s->pitch_gon - p) * k;
            dr = (s->roll_gon - r) * k;
            p = s->pitch_gon;
            r = s->roll_gon;
        } else if (s->kind == SEG_CREEP || s->kind == SEG_FAILURE) {
            p += s->pitch_gon * creep_hours(s, s->duration_s);
            r += s->roll_gon * creep_hours(s, s->duration_s);
        }
        t0 += s->duration_s;
    }
    *pitch_gon = p;
    *roll_gon = r;
}

/* The ambient temperature of the profile. */
static double ambient(const struct unit_spec *u, double t_s)
{
    int i;

    if (u->ntemp == 0)
        return u->temp_ref_c;
    if (t_s <= u->temp[0].t_s)
        return u->temp[0].temp_c;
    for (i = 1; i < u->ntemp; i++) {
        const struct temp_point *a = &u->temp[i - 1], *b = &u->temp[i];

        if (t_s < b->t_s)
            return a->temp_c + (b->temp_c - a->temp_c) * (t_s - a->t_s) / (b->t_s - a->t_s);
    }
    return u->temp[u->ntemp - 1].temp_c;
}

double scenario_temperature(const struct unit_spec *u, double t_s)
{
    /* the paper: "each sensor tends to get overheated" once powered */
    double heat = u->warmup_tau_s > 0 ? u->warmup_c * (1 - exp(-t_s / u->warmup_tau_s)) : 0;

    return ambient(u, t_s) + heat;
}

const struct fault *scenario_fault(const struct unit_spec *u, enum fault_kind kind, double t_s)
{
    int i;

    for (i = 0; i < u->nfault; i++) {
        const struct fault *f = &u->fault[i];

        if (f->kind == kind && t_s >= f->start_s && (f->end_s < 0 || t_s < f->end_s))
            return f;
    }
    return NULL;
}
