/* SPDX-License-Identifier: MIT */
/*
 * Integer helpers shared by the modules: 128-bit arithmetic (C99 has no
 * portable __int128, and 32-bit ARM has none at all), integer square roots,
 * and a tiny unsigned floating format for uncertainty propagation, where
 * 31 significant bits are ample and fixed point would overflow.
 * Not part of the public API.
 */
#ifndef SMAMID_INTERNAL_H
#define SMAMID_INTERNAL_H

#include <assert.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

struct smamid_u128 {
    uint64_t hi;
    uint64_t lo;
};

struct smamid_u128 smamid__u128_mul64(uint64_t a, uint64_t b);
struct smamid_u128 smamid__u128_add(struct smamid_u128 a, struct smamid_u128 b);
struct smamid_u128 smamid__u128_sub(struct smamid_u128 a, struct smamid_u128 b);
int smamid__u128_cmp(struct smamid_u128 a, struct smamid_u128 b);
/* Quotient of a / d (d != 0); *rem gets the remainder when rem != NULL. */
struct smamid_u128 smamid__u128_div64(struct smamid_u128 a, uint64_t d, uint64_t *rem);
uint64_t smamid__isqrt64(uint64_t v);
/* a·b exactly; on an ARMv6-M part (Cortex-M0/M0+, no 32 × 32 → 64
 * instruction, where a 64-bit multiply is a slow libgcc call) from four
 * 16 × 16-bit products. Exact either way: the same bits on every target
 * (bench/m0count.c checks the M0+ against the host). */
uint64_t smamid__umul32(uint32_t a, uint32_t b);
int64_t smamid__smul32(int32_t a, int32_t b);
unsigned smamid__bitlen32(uint32_t v);
unsigned smamid__bitlen64(uint64_t v);
/* Round-half-away-from-zero division of a signed value by d > 0. */
int64_t smamid__div_round(int64_t n, int64_t d);
/* The same by 2^s, 1 ≤ s < 63, with a shift. */
int64_t smamid__round_shift(int64_t v, unsigned s);
/* n / d, d != 0, without libgcc's 64-bit division. */
uint64_t smamid__udiv64(uint64_t n, uint64_t d);

/*
 * Unsigned value m · 2^e with m normalized to [2^31, 2^32) (or m == 0):
 * enough for propagating standard deviations, never for the angles themselves.
 */
struct smamid_xf {
    uint32_t m;
    int32_t e;
};

struct smamid_xf smamid__xf_from_u64(uint64_t v);
struct smamid_xf smamid__xf_mul(struct smamid_xf a, struct smamid_xf b);
/* b must be non-zero. */
struct smamid_xf smamid__xf_div(struct smamid_xf a, struct smamid_xf b);
struct smamid_xf smamid__xf_add(struct smamid_xf a, struct smamid_xf b);
/* a − b, a ≥ b */
struct smamid_xf smamid__xf_sub(struct smamid_xf a, struct smamid_xf b);
struct smamid_xf smamid__xf_sqrt(struct smamid_xf a);
struct smamid_xf smamid__xf_shl(struct smamid_xf a, int32_t n);
bool smamid__xf_is_zero(struct smamid_xf a);
/* round(a), saturated to UINT32_MAX. */
uint32_t smamid__xf_to_u32(struct smamid_xf a);
/* round(a), saturated to UINT64_MAX. */
uint64_t smamid__xf_to_u64(struct smamid_xf a);

/* round(a · b / d), halves away from zero, d > 0, saturated to int64. */
int64_t smamid__muldiv(int64_t a, int64_t b, int64_t d);

struct smamid_stats;
/* Exact mean in µg Q16 and sample variance in µg² Q16 (saturated); count ≥ 1
 * (the variance is 0 for one sample). */
void smamid__stats_moments(const struct smamid_stats *st, int64_t *ret_mean_q16,
                           uint64_t *ret_var_q16);
/* The same, with the variance's integer part too (saturated, not limited to 2^48). */
void smamid__stats_moments3(const struct smamid_stats *st, int64_t *ret_mean_q16,
                            uint64_t *ret_var_q16, uint64_t *ret_var);

struct smamid_xf smamid__xf_from_u128(struct smamid_u128 v);
/* −1, 0 or 1 as a <, ==, > b */
int smamid__xf_cmp(struct smamid_xf a, struct smamid_xf b);

/* σ · k95(γ)/1.96, γ = −(2/15) flat4 / σ⁴ the excess kurtosis of an error
 * whose flat parts have half-widths h_i, flat4 = Σ h_i⁴ (quant.c): the σ
 * of a Gaussian with the same 95 % interval. */
struct smamid_xf smamid__sigma95(struct smamid_xf sigma, struct smamid_xf flat4);

#endif /* SMAMID_INTERNAL_H */
