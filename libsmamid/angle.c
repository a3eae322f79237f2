/* SPDX-License-Identifier: MIT */
#include "smamid/angle.h"

#include "angle_core.h"
#include "internal.h"
#include "smamid/error.h"

#define CORDIC_STEPS 32

/* atan(2^-i) in µgon Q24 (1 µgon == 2^24), rounded to nearest, for the
 * first TABLE_STEPS steps: made by llroundl(atanl(ldexpl(1, -i)) * 2e8L / pi
 * * 2^24) with long double. From step 18 on, atan(2^-i) = 2^-i (1 − 2^-2i/3 …)
 * differs from 2^-i by less than 0.02 of a Q24 unit, so those entries are the
 * µgon-per-radian constant shifted down (floor: within one Q24 unit, 6e-8 µgon)
 * and need no flash. With 32 steps the
 * vectoring residual is below atan(2^-31) = 0.03 µgon. */
#define TABLE_STEPS 18
#define UGON_PER_RAD_Q24 INT64_C(1068070743088174) /* 2e8/π · 2^24 */
static const int64_t atan_tab_ugon_q24[TABLE_STEPS] = {
    INT64_C(838860800000000), INT64_C(495208446276546), INT64_C(261654542766657),
    INT64_C(132819931432285), INT64_C(66667704775062),  INT64_C(33366352105817),
    INT64_C(16687247437481),  INT64_C(8344132921320),   INT64_C(4172130119723),
    INT64_C(2086073017518),   INT64_C(1043037503474),   INT64_C(521518876077),
    INT64_C(260759453581),    INT64_C(130379728733),    INT64_C(65189864609),
    INT64_C(32594932335),     INT64_C(16297466171),     INT64_C(8148733086),
};

/* Floor shift of a signed value; C99 leaves >> of a negative value to the
 * implementation, so do it on the one's complement. */
static int64_t asr64(int64_t v, unsigned n)
{
    return v >= 0 ? (int64_t)((uint64_t)v >> n) : ~(int64_t)((uint64_t)~v >> n);
}

/* One vectoring step: turn (x, y) by ∓atan(2^-i) towards y = 0; true when
 * the turn was clockwise (the angle accumulator then grows). */
static int rotate(int64_t *x, int64_t *y, unsigned i)
{
    int64_t xs = asr64(*x, i);
    int64_t ys = asr64(*y, i);

    if (*y > 0) {
        *x += ys;
        *y -= xs;
        return 1;
    }
    *x -= ys;
    *y += xs;
    return 0;
}

/* atan(y / x) in µgon Q24, for 0 < y < x. */
static int64_t atan_octant_q24(uint64_t y, uint64_t x)
{
    unsigned len = smamid__bitlen64(x);
    int64_t xi, yi, z = 0, tail = UGON_PER_RAD_Q24 >> TABLE_STEPS;
    unsigned i;

    assert(y > 0 && y < x);
    /* x in [2^59, 2^60): the CORDIC gain (1.65) times √2 stays below 2^62. */
    if (len > 60) {
        x >>= len - 60;
        y >>= len - 60;
    } else {
        x <<= 60 - len;
        y <<= 60 - len;
    }
    xi = (int64_t)x;
    yi = (int64_t)y;
    for (i = 0; i < TABLE_STEPS; i++)
        z += rotate(&xi, &yi, i) ? atan_tab_ugon_q24[i] : -atan_tab_ugon_q24[i];
    /* halving K >> i step by step gives floor(K / 2^i) exactly */
    for (; i < CORDIC_STEPS; i++, tail >>= 1)
        z += rotate(&xi, &yi, i) ? tail : -tail;
    return z;
}

int32_t smamid__atan2_quadrant(uint64_t y, uint64_t x)
{
    int64_t z;

    assert(x != 0 || y != 0);
    if (y == 0)
        return 0;
    if (x == 0)
        return SMAMID_UGON_RIGHT;
    if (y == x)
        return SMAMID_UGON_RIGHT / 2;
    if (y < x) {
        z = atan_octant_q24(y, x);
        return (int32_t)smamid__round_shift(z, 24);
    }
    z = atan_octant_q24(x, y);
    return SMAMID_UGON_RIGHT - (int32_t)smamid__round_shift(z, 24);
}

static uint64_t mag32(int32_t v)
{
    return v < 0 ? (uint64_t)(-(int64_t)v) : (uint64_t)v;
}

int smamid_atan2_ugon(int32_t y, int32_t x, int32_t *ret_ugon)
{
    int32_t a;

    if (ret_ugon == NULL)
        return SMAMID_ENULL;
    if (x == 0 && y == 0)
        return SMAMID_EDOMAIN;
    a = smamid__atan2_quadrant(mag32(y), mag32(x));
    if (x < 0)
        a = SMAMID_UGON_HALF - a;
    /* y < 0 just below the negative x axis rounds to the half turn: that is
     * +200 gon in the documented (−200, 200] */
    if (y < 0 && a != SMAMID_UGON_HALF)
        a = -a;
    *ret_ugon = a;
    return SMAMID_OK;
}

void smamid__root_leg(uint64_t u, uint64_t n, uint64_t *ret_n, uint64_t *ret_root)
{
    unsigned m;

    assert(n <= UINT32_MAX);
    if (u == 0) {
        *ret_n = n;
        *ret_root = 0;
        return;
    }
    /* Scale by 2^m so the root keeps 31 or more significant bits: an
     * unscaled isqrt would be off by up to 1 µg, 64 µgon at 1 g. */
    m = (64u - smamid__bitlen64(u)) / 2u;
    *ret_n = n << m;
    *ret_root = smamid__isqrt64(u << (2u * m));
}

/* asin (want_acos = 0) or acos of num/den: both are an atan2 of the legs
 * (num, √(den² − num²)), taken one way round or the other. */
static int asin_acos(int32_t num, int32_t den, int want_acos, int32_t *ret_ugon)
{
    uint64_t n = mag32(num), opp, adj;
    int32_t a;

    if (ret_ugon == NULL)
        return SMAMID_ENULL;
    if (den <= 0 || n > (uint64_t)den)
        return SMAMID_EDOMAIN;
    /* den ≤ 2^31 so (den − n)(den + n) < 2^63, exact */
    smamid__root_leg(((uint64_t)den - n) * ((uint64_t)den + n), n, &opp, &adj);
    if (want_acos) {
        /* acos(c) = atan2(√(1 − c²), c) */
        a = smamid__atan2_quadrant(adj, opp);
        *ret_ugon = num < 0 ? SMAMID_UGON_HALF - a : a;
    } else {
        a = smamid__atan2_quadrant(opp, adj);
        *ret_ugon = num < 0 ? -a : a;
    }
    return SMAMID_OK;
}

int smamid_asin_ugon(int32_t num, int32_t den, int32_t *ret_ugon)
{
    return asin_acos(num, den, 0, ret_ugon);
}

int smamid_acos_ugon(int32_t num, int32_t den, int32_t *ret_ugon)
{
    return asin_acos(num, den, 1, ret_ugon);
}

int32_t smamid_ugon_to_udeg(int32_t ugon)
{
    return (int32_t)smamid__div_round((int64_t)ugon * 9, 10);
}

int32_t smamid_udeg_to_ugon(int32_t udeg)
{
    int64_t v = smamid__div_round((int64_t)udeg * 10, 9);

    if (v > INT32_MAX)
        return INT32_MAX;
    if (v < INT32_MIN)
        return INT32_MIN;
    return (int32_t)v;
}

int32_t smamid_ugon_wrap(int64_t ugon)
{
    int64_t v = ugon % SMAMID_UGON_TURN;

    if (v > SMAMID_UGON_HALF)
        v -= SMAMID_UGON_TURN;
    else if (v <= -SMAMID_UGON_HALF)
        v += SMAMID_UGON_TURN;
    return (int32_t)v;
}
