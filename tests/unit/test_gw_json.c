/* SPDX-License-Identifier: MIT */
/* The gateway's numbers in JSON (gw_json.c): v / 10^d written exactly. The
 * reference is the exact rational itself: with v and 10^d exact in long
 * double (v below 2^LDBL_MANT_DIG: 64 bits on x86, 113 on arm64, 53 on armhf
 * where long double is double; 10^d for d <= 18 since 5^18 < 2^53),
 * (long double)v / 10^d and strtold of an exact decimal of it are the same
 * correctly rounded value; and a consumer's parse (cJSON, strtod) gives the
 * double nearest to v / 10^d. */
#include <float.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "gw_json.h"

static long double pow10l_exact(unsigned d)
{
    long double p = 1;

    while (d-- > 0)
        p *= 10;
    return p;
}

/* xorshift64*: the same inputs on every run */
static uint64_t rng = 0x9e3779b97f4a7c15u;
static uint64_t next(void)
{
    rng ^= rng >> 12;
    rng ^= rng << 25;
    rng ^= rng >> 27;
    return rng * 2685821657736338717u;
}

/* Well formed as JSON numbers are (RFC 8259 §6) and no longer than needed:
 * no trailing zero in a fraction, no point without digits after it. */
static void assert_shape(const char *t)
{
    const char *dot = strchr(t, '.');
    size_t n = strlen(t);

    assert_true(n > 0 && n < GW_JSON_NUM_MAX);
    if (*t == '-')
        t++;
    assert_true(*t >= '0' && *t <= '9');
    assert_false(t[0] == '0' && t[1] >= '0' && t[1] <= '9'); /* no leading zero */
    if (dot != NULL) {
        assert_true(dot[1] != '\0');
        assert_true(t[strlen(t) - 1] != '0');
    }
}

static void exact_over_random_values(void **state)
{
    int i;

    (void)state;
    for (i = 0; i < 200000; i++) {
        unsigned d = (unsigned)(next() % 19);
        /* every magnitude, not only the large ones a uniform draw gives, each
         * exact in long double */
        unsigned bits = LDBL_MANT_DIG < 63 ? LDBL_MANT_DIG : 63;
        int64_t v = (int64_t)((next() >> (64 - bits)) >> (next() % bits));
        char text[GW_JSON_NUM_MAX];

        if (next() & 1)
            v = -v;
        gw_json_format_fixed(text, v, d);
        assert_shape(text);
        assert_true(strtold(text, NULL) == (long double)v / pow10l_exact(d));
    }
}

static void edges(void **state)
{
    char text[GW_JSON_NUM_MAX], ref[GW_JSON_NUM_MAX];

    (void)state;
    /* the integers against libc's own */
    snprintf(ref, sizeof(ref), "%lld", (long long)INT64_MIN);
    assert_string_equal(gw_json_format_fixed(text, INT64_MIN, 0), ref);
    snprintf(ref, sizeof(ref), "%lld", (long long)INT64_MAX);
    assert_string_equal(gw_json_format_fixed(text, INT64_MAX, 0), ref);
    assert_string_equal(gw_json_format_fixed(text, 0, 6), "0");
    /* below one: the zero before the point, the sign kept */
    assert_string_equal(gw_json_format_fixed(text, -5, 1), "-0.5");
    assert_string_equal(gw_json_format_fixed(text, 7, 6), "0.000007");
    assert_string_equal(gw_json_format_fixed(text, 1550000, 6), "1.55");
    assert_string_equal(gw_json_format_fixed(text, 25000, 3), "25");
    /* 18 places: the most an int64 has */
    assert_string_equal(gw_json_format_fixed(text, INT64_MIN, 18), "-9.223372036854775808");
}

/* Through cJSON and back, as a consumer reads it. */
static void parsed_back_by_cjson(void **state)
{
    cJSON *o = cJSON_CreateObject(), *back;
    char *text, key[16];
    int64_t v[64];
    unsigned d[64];
    int i;

    (void)state;
    for (i = 0; i < 64; i++) {
        v[i] = (int64_t)(next() >> 11) - ((int64_t)1 << 52); /* |v| < 2^53: exact in a double */
        d[i] = (unsigned)(i % 10);
        snprintf(key, sizeof(key), "k%d", i);
        assert_non_null(gw_json_fixed(o, key, v[i], d[i]));
    }
    assert_non_null(gw_json_real(o, "nan", NAN, 6));
    assert_non_null(gw_json_real(o, "big", 1.5e10, 6));
    assert_non_null(gw_json_real(o, "r", -2.0 / 3.0, 6));
    text = cJSON_PrintUnformatted(o);
    back = cJSON_Parse(text);
    assert_non_null(back);
    for (i = 0; i < 64; i++) {
        cJSON *n;

        snprintf(key, sizeof(key), "k%d", i);
        n = cJSON_GetObjectItemCaseSensitive(back, key);
        assert_true(cJSON_IsNumber(n));
        /* both correctly rounded from the same rational: 10^d <= 1e9 is exact */
        assert_true(n->valuedouble == (double)v[i] / (double)pow10l_exact(d[i]));
    }
    assert_true(cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(back, "nan")));
    assert_true(cJSON_GetObjectItemCaseSensitive(back, "big")->valuedouble == 1.5e10);
    /* rounded half away from zero at the sixth place */
    assert_true(strstr(text, "\"r\":-0.666667") != NULL);
    cJSON_Delete(back);
    cJSON_Delete(o);
    free(text);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(exact_over_random_values),
        cmocka_unit_test(edges),
        cmocka_unit_test(parsed_back_by_cjson),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
