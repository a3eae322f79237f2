/* SPDX-License-Identifier: MIT */
/**
 * @file alarm.h
 * @brief Alarms at the edge: level alarms with hysteresis and hold times,
 *        the tilt velocity from a least-squares slope, the data-quality
 *        alarms, and the inverse-velocity (Fukuzono) forecast of the time of
 *        failure. Pure fixed point; every state is the caller's.
 *
 * Time is a caller's clock in ms (int64, monotonic: the unit's uptime, or a
 * datalogger's tick); only differences matter. Values are int32 in the
 * quantity's unit: µgon for a change of tilt, µgon/h for a velocity, µg for
 * |a| − 1 g, m°C for a temperature excursion, 0/1 for a condition.
 *
 * A level alarm has up to four levels (e.g. attention, pre-alarm, alarm,
 * emergency). Level k is raised when the value has stayed at or above its
 * `raise` threshold for `raise_hold_ms`, and cleared when it has stayed below
 * its `clear` threshold (raise − hysteresis) for `clear_hold_ms`. Levels nest:
 * the current level L means levels 1..L are active; raising level k raises
 * every level below it and clearing level k clears every level above it, so
 * escalation (0 → 2 at once) and de-escalation (3 → 1) are single events.
 */
#ifndef SMAMID_ALARM_H
#define SMAMID_ALARM_H

#include <stdint.h>

#include "smamid/version.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Levels per quantity: SMAMID_CONFIG_ALARM_MAX_LEVELS (smamid/version.h) unless defined. */
#ifndef SMAMID_ALARM_MAX_LEVELS
#define SMAMID_ALARM_MAX_LEVELS SMAMID_CONFIG_ALARM_MAX_LEVELS
#endif
#if SMAMID_ALARM_MAX_LEVELS < 1 || SMAMID_ALARM_MAX_LEVELS > 15
#error "SMAMID_ALARM_MAX_LEVELS: 1 to 15"
#endif

/* The limit sizes the structs below (smamid_alarm_cfg, smamid_alarm,
 * smamid_alarm_sigma, smamid_unit_alarms), so the functions that take them
 * carry it in their link names (smamid_alarm_init is smamid_alarm_init_l4
 * for 4 levels): a program built with another SMAMID_ALARM_MAX_LEVELS than
 * the library's fails to link, instead of the two reading different
 * layouts (zlib checks sizeof(z_stream) in deflateInit for the same reason;
 * a link error comes before the first run). SMAMID_SERIES_MAX_POINTS sizes
 * no struct: a longer series than the library's limit is refused at
 * smamid_series_init(). */
#define SMAMID__LEVELS_NAME_(f, n) f##_l##n
#define SMAMID__LEVELS_NAME(f, n) SMAMID__LEVELS_NAME_(f, n)
#define smamid_alarm_check SMAMID__LEVELS_NAME(smamid_alarm_check, SMAMID_ALARM_MAX_LEVELS)
#define smamid_alarm_init SMAMID__LEVELS_NAME(smamid_alarm_init, SMAMID_ALARM_MAX_LEVELS)
#define smamid_alarm_restore SMAMID__LEVELS_NAME(smamid_alarm_restore, SMAMID_ALARM_MAX_LEVELS)
#define smamid_alarm_update SMAMID__LEVELS_NAME(smamid_alarm_update, SMAMID_ALARM_MAX_LEVELS)
#define smamid_unit_alarm_check                                                                   \
    SMAMID__LEVELS_NAME(smamid_unit_alarm_check, SMAMID_ALARM_MAX_LEVELS)
#define smamid_unit_alarms_init                                                                   \
    SMAMID__LEVELS_NAME(smamid_unit_alarms_init, SMAMID_ALARM_MAX_LEVELS)
#define smamid_unit_alarms_update                                                                 \
    SMAMID__LEVELS_NAME(smamid_unit_alarms_update, SMAMID_ALARM_MAX_LEVELS)
#define smamid_unit_alarms_update_sigma                                                           \
    SMAMID__LEVELS_NAME(smamid_unit_alarms_update_sigma, SMAMID_ALARM_MAX_LEVELS)
#define smamid_unit_alarms_room                                                                   \
    SMAMID__LEVELS_NAME(smamid_unit_alarms_room, SMAMID_ALARM_MAX_LEVELS)
#define smamid_unit_alarms_level                                                                  \
    SMAMID__LEVELS_NAME(smamid_unit_alarms_level, SMAMID_ALARM_MAX_LEVELS)

/** Compare |value| with the thresholds (a tilt change either way). */
#define SMAMID_ALARM_ABS 1u

struct smamid_alarm_level {
    int32_t raise;          /**< raised when value ≥ raise for raise_hold_ms */
    int32_t clear;          /**< cleared when value < clear for clear_hold_ms; clear ≤ raise */
    uint32_t raise_hold_ms; /**< 0: at the first value at or above `raise` */
    uint32_t clear_hold_ms; /**< 0: at the first value below `clear` */
};

struct smamid_alarm_cfg {
    uint8_t nlevels; /**< 0 (not watched) .. SMAMID_ALARM_MAX_LEVELS */
    uint8_t flags;   /**< SMAMID_ALARM_ABS */
    /** level k is level[k − 1]; `raise` strictly ascending, and every `clear`
     *  above the raise threshold of the level below */
    struct smamid_alarm_level level[SMAMID_ALARM_MAX_LEVELS];
};

/** The state of one level alarm. Zero it (or smamid_alarm_init) to start at level 0. */
struct smamid_alarm {
    int64_t since_ms[SMAMID_ALARM_MAX_LEVELS]; /**< start of each level's pending condition */
    int64_t last_ms; /**< time of the last update */
    uint8_t level;   /**< current level, 0 = normal */
    uint8_t pending; /**< bit k − 1: level k's raise (k > level) or clear (k ≤ level) pending */
    uint8_t started; /**< last_ms is valid */
};

/** One transition. */
struct smamid_alarm_event {
    int64_t time_ms;
    int32_t value;     /**< the value that caused it (|value| with SMAMID_ALARM_ABS) */
    int32_t threshold; /**< the raise threshold of the new level, or for a clear the clear
                            threshold of the lowest level cleared */
    uint8_t quantity;  /**< enum smamid_alarm_quantity (smamid_unit_alarms_update only) */
    uint8_t from;      /**< level before */
    uint8_t to;        /**< level after: > from is a raise, < from a clear */
};

/** @brief Check a configuration. @return 0, SMAMID_ENULL or SMAMID_EINVAL */
int smamid_alarm_check(const struct smamid_alarm_cfg *cfg);

/** @brief Start at level 0 with nothing pending. @return 0 or SMAMID_ENULL */
int smamid_alarm_init(struct smamid_alarm *st);

/**
 * @brief Resume at a level saved before a restart, without an event: the
 *        level stays raised while the value supports it and clears (with an
 *        event) when it no longer does. Hold timers start afresh.
 * @return 0, SMAMID_ENULL or SMAMID_EINVAL (level above cfg->nlevels)
 */
int smamid_alarm_restore(const struct smamid_alarm_cfg *cfg, struct smamid_alarm *st,
                         uint8_t level);

/**
 * @brief Feed one value.
 * @param[in] now_ms its time; never before the previous update's
 * @param[out] ret_ev the transition, written only when there is one (may be
 *             NULL if the caller only wants st->level)
 * @return 1 if the level changed, 0 if not, SMAMID_ENULL, SMAMID_EINVAL (a
 *         time before the last one; the state is unchanged)
 */
int smamid_alarm_update(const struct smamid_alarm_cfg *cfg, struct smamid_alarm *st,
                        int64_t now_ms, int32_t value, struct smamid_alarm_event *ret_ev);

/* --- a time series and its least-squares slope ----------------------------- */

struct smamid_series_point {
    int64_t t_ms;
    int32_t value;
};

/** The points of the last window_ms, in a ring the caller owns, and their
 *  sums, kept as points come and go so that a fit costs the same at 10 or
 *  65535 points. Only smamid_series_* touch the fields after buf, cap,
 *  head and n. */
struct smamid_series {
    struct smamid_series_point *buf;
    uint32_t window_ms;
    uint16_t cap, head, n; /**< head: index of the oldest point */
    int64_t t0;            /**< the sums are of x = t − t0 (ms) and y = value − v0 */
    int32_t v0;
    int64_t sx, sy;                  /**< Σx, Σy */
    uint64_t sxx[2], sxy[2], syy[2]; /**< Σx², Σxy (two's complement), Σy²: 128 bits, hi lo */
};

/** The longest series: SMAMID_CONFIG_SERIES_MAX_POINTS (smamid/version.h) unless defined. */
#ifndef SMAMID_SERIES_MAX_POINTS
#define SMAMID_SERIES_MAX_POINTS SMAMID_CONFIG_SERIES_MAX_POINTS
#endif
#if SMAMID_SERIES_MAX_POINTS < 3 || SMAMID_SERIES_MAX_POINTS > 65535
#error "SMAMID_SERIES_MAX_POINTS: 3 to 65535 (cap is 16 bits)"
#endif
#define SMAMID_SERIES_MAX_WINDOW_MS 2147483647u

/**
 * @param[in] buf room for cap points (3 ≤ cap ≤ SMAMID_SERIES_MAX_POINTS)
 * @param[in] window_ms how far back points are kept (1 .. SMAMID_SERIES_MAX_WINDOW_MS)
 * @return 0, SMAMID_ENULL or SMAMID_EINVAL
 */
int smamid_series_init(struct smamid_series *s, struct smamid_series_point *buf, uint16_t cap,
                       uint32_t window_ms);

/** @brief Forget every point. */
void smamid_series_clear(struct smamid_series *s);

/**
 * @brief Add a point; points older than t_ms − window_ms leave, and the
 *        oldest leaves when the ring is full (the window is then shorter).
 * @return 0, SMAMID_ENULL or SMAMID_EINVAL (t_ms before the newest point;
 *         nothing added)
 */
int smamid_series_add(struct smamid_series *s, int64_t t_ms, int32_t value);

/** A straight-line least-squares fit, value = intercept + slope · (t − t_newest). */
struct smamid_series_fit {
    int32_t slope_per_h;        /**< value units per hour, rounded, saturated */
    uint32_t sigma_slope_per_h; /**< its standard error from the residuals (n − 2 d.o.f.) */
    int64_t t_zero_ms;          /**< where the line crosses value 0 (INT64_MIN if slope 0) */
    uint32_t r2_q16;            /**< coefficient of determination, 65536 = 1 */
    int64_t t_mid_ms;           /**< the mean time of the points: where the slope is the
                                     velocity of a uniformly accelerating value */
    uint16_t points;
    uint32_t span_ms;           /**< newest − oldest time */
};

/**
 * @brief Fit a line through the points.
 * @param[in] min_span_ms fewer than 3 points, or points spanning less than
 *            this, give SMAMID_ETOOFEW
 * @return 0, SMAMID_ENULL, SMAMID_ETOOFEW, SMAMID_EDEGENERATE (every point at one time)
 */
int smamid_series_fit(const struct smamid_series *s, uint32_t min_span_ms,
                      struct smamid_series_fit *ret);

/* --- data quality ---------------------------------------------------------- */

/**
 * @brief | |a| − 1 g | in µg, saturated: a disturbance (a blow, a vibration) or
 *        a sensor fault when it is more than a few mg on a still unit.
 * @return 0 or SMAMID_ENULL
 */
int smamid_norm_departure_ug(const int32_t ug[3], int32_t *ret_ug);

/**
 * @brief How far a temperature lies outside [min, max], m°C (0 inside).
 * @return 0, SMAMID_ENULL or SMAMID_EINVAL (min > max)
 */
int smamid_temp_excursion_mdegc(int32_t temp_mdegc, int32_t min_mdegc, int32_t max_mdegc,
                                int32_t *ret_mdegc);

/* --- one unit's alarms ----------------------------------------------------- */

enum smamid_alarm_quantity {
    SMAMID_AQ_CHANGE_H1 = 0,    /**< change of tilt about h1 since the baseline, µgon */
    SMAMID_AQ_CHANGE_H2 = 1,    /**< about h2, µgon */
    SMAMID_AQ_CHANGE_TOTAL = 2, /**< angle between the baseline and current gravity, µgon */
    SMAMID_AQ_RATE = 3,         /**< tilt velocity, µgon/h (of cfg.rate_of) */
    SMAMID_AQ_OFFLINE = 4,      /**< the unit does not answer: 0/1 */
    SMAMID_AQ_SATURATION = 5,   /**< a saturated sample in the window: 0/1 */
    SMAMID_AQ_NORM = 6,         /**< | |a| − 1 g |, µg */
    SMAMID_AQ_TEMPERATURE = 7,  /**< outside [temp_min, temp_max], m°C */
    SMAMID_AQ_COUNT = 8
};

struct smamid_unit_alarm_cfg {
    struct smamid_alarm_cfg q[SMAMID_AQ_COUNT]; /**< nlevels 0: not watched */
    uint8_t rate_of;               /**< SMAMID_AQ_CHANGE_H1, _H2 or _TOTAL */
    uint32_t rate_window_ms;       /**< the velocity's least-squares window */
    uint32_t rate_min_span_ms;     /**< no velocity before the points span this */
    int32_t temp_min_mdegc, temp_max_mdegc; /**< e.g. the calibration's range */
    /** the forecast: off when 0; else velocities at or above this (µgon/h)
     *  feed the inverse-velocity series and a lower one restarts it */
    int32_t forecast_min_rate_ugon_h;
    uint16_t forecast_min_points;  /**< ≥ 3 */
    uint32_t forecast_window_ms;   /**< how much of the inverse-velocity history is fitted */
};

/** What one window says about a unit. */
struct smamid_alarm_input {
    int64_t time_ms;
    uint8_t online;      /**< 0: only OFFLINE is evaluated, every other level is held */
    uint8_t have_change; /**< change_ugon is meaningful; 0 holds the change and velocity
                              alarms (no baseline yet, or no angle from this window) */
    uint8_t new_baseline; /**< the baseline was (re)taken: the velocity and forecast
                               series start again (older changes are against another) */
    int32_t change_ugon[3]; /**< about h1, about h2, total */
    uint8_t saturated;
    int32_t acc_ug[3];   /**< calibrated mean acceleration */
    int32_t temp_mdegc;
};

/**
 * The inverse-velocity forecast (Fukuzono 1985; Voight 1988): before a
 * failure by tertiary creep 1/v falls about linearly with time and reaches 0
 * at the failure. Each velocity (placed at its window's mean time) adds a
 * point 1/v; a line fitted through them gives the time where 1/v = 0. It is
 * given only while 1/v falls by more than twice its standard error. The
 * velocities come from overlapping windows, so neighbouring points are
 * correlated and r2 flatters the fit; judge it with the points and the span.
 */
struct smamid_forecast {
    int64_t failure_ms;       /**< the predicted time of failure, on the input clock */
    uint32_t r2_q16;          /**< quality of the linear fit of 1/v, 65536 = 1 */
    uint16_t points;          /**< velocities fitted */
    int32_t inv_velocity;     /**< the newest 1/v, µh/gon (10⁻⁶ hour per gon) */
};

struct smamid_unit_alarms {
    struct smamid_alarm st[SMAMID_AQ_COUNT];
    struct smamid_series rate;  /**< the watched change over time */
    struct smamid_series inv;   /**< 1/velocity over time (forecast) */
    struct smamid_series_fit rate_fit;
    struct smamid_forecast forecast;
    uint8_t have_rate;     /**< rate_fit is current */
    uint8_t have_forecast; /**< forecast is current */
};

/** @brief Check a unit's configuration. @return 0, SMAMID_ENULL or SMAMID_EINVAL */
int smamid_unit_alarm_check(const struct smamid_unit_alarm_cfg *cfg);

/**
 * @brief Start a unit's alarms at level 0 with empty series.
 * @param[in] rate_buf,rate_cap the velocity window's points (one per update)
 * @param[in] inv_buf,inv_cap the forecast's points (may be NULL/0 when the forecast is off)
 * @return 0, SMAMID_ENULL or SMAMID_EINVAL
 */
int smamid_unit_alarms_init(struct smamid_unit_alarms *ua, const struct smamid_unit_alarm_cfg *cfg,
                            struct smamid_series_point *rate_buf, uint16_t rate_cap,
                            struct smamid_series_point *inv_buf, uint16_t inv_cap);

/**
 * @brief Evaluate every watched quantity on one window (or one missed poll,
 *        online = 0).
 * @param[out] events room for max events; one per watched quantity at most,
 *            so max ≥ smamid_unit_alarms_room(cfg) (SMAMID_AQ_COUNT always is)
 * @return the number of events written (0..SMAMID_AQ_COUNT), or SMAMID_ENULL,
 *         SMAMID_EINVAL (time before the last update), SMAMID_ENOSPACE (max
 *         below smamid_unit_alarms_room(cfg)). On an error nothing changes: no
 *         level moves without its event.
 */
int smamid_unit_alarms_update(struct smamid_unit_alarms *ua,
                              const struct smamid_unit_alarm_cfg *cfg,
                              const struct smamid_alarm_input *in,
                              struct smamid_alarm_event *events, unsigned max);

/** @brief The room smamid_unit_alarms_update needs: one event per watched quantity. */
unsigned smamid_unit_alarms_room(const struct smamid_unit_alarm_cfg *cfg);

/** @brief The highest current level over every quantity. */
uint8_t smamid_unit_alarms_level(const struct smamid_unit_alarms *ua);

/* --- levels stated in σ ---------------------------------------------------- */

/**
 * The change and velocity levels stated in σ as well as in their unit: level
 * k of quantity q is raised only when the value is at or above both its own
 * `raise` and times_q4[q][k − 1]/16 of this update's σ, and it clears below
 * that threshold less its hysteresis. With the σ of the noise that the
 * value really has (smamid/noise.h: the change's slow part, the velocity's
 * learned spread), k σ gives a false-alarm rate that follows from k, and
 * the level in gon can come down to what the quietest units can tell.
 * While a quantity's σ is not known (0) and any of its levels is stated in
 * σ, the quantity holds its level: neither raised nor cleared.
 */
struct smamid_alarm_sigma {
    /** per quantity (SMAMID_AQ_CHANGE_H1 .. SMAMID_AQ_RATE) and level: k·16; 0: its raise alone */
    uint16_t times_q4[SMAMID_AQ_RATE + 1][SMAMID_ALARM_MAX_LEVELS];
    /** this update's σ of each quantity, in its unit; 0: not known (still
     *  learned): a quantity with a level stated in σ then holds its level */
    uint32_t sigma[SMAMID_AQ_RATE + 1];
};

/**
 * @brief smamid_unit_alarms_update() with the thresholds of sg: each level's
 *        raise and clear moved up to times·σ where that is higher (and kept
 *        rising from level to level). The events carry the thresholds used.
 * @return as smamid_unit_alarms_update(); SMAMID_ENULL when sg is NULL
 */
int smamid_unit_alarms_update_sigma(struct smamid_unit_alarms *ua,
                                    const struct smamid_unit_alarm_cfg *cfg,
                                    const struct smamid_alarm_sigma *sg,
                                    const struct smamid_alarm_input *in,
                                    struct smamid_alarm_event *events, unsigned max);

#ifdef __cplusplus
}
#endif

#endif /* SMAMID_ALARM_H */
