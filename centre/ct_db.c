/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "ct_db.h"

#include "ct_config.h"

#include <cjson/cJSON.h>
#include <libpq-fe.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "host_clock.h"
#include "host_log.h"

#define CT_DB_BATCH_MAX 1000 /* [centre] batch's most */

struct ct_db {
    PGconn *pg;
    char conninfo[1024];
    int settle_s, stale_s;
    int keep_months, payload, payload_months; /* [centre] keep_months, payload, payload_months */
    double next_try; /* host_mono() of the next reconnection */
    int down_told;
    char err[512], state[6];
    /* the gateways' states the last report saw, to log each change once */
    struct seen {
        char key[2 * CT_NAME_MAX + 1], state[24];
    } seen[256];
    int nseen;
    /* a batch in pipeline mode (ct_db_batch_begin): the statements sent, to
     * read their outcomes in order at its end */
    int piped, npend;
    unsigned char pend[CT_DB_BATCH_MAX];
    /* the results' months (year * 12 + month) known to be there, each with
     * its statement ("r" and its id: ensure_month); those of ids from
     * batch_id on were made by the batch under way */
    struct month {
        int month;
        unsigned id;
    } month[64];
    int nmonths;
    unsigned next_id, batch_id;
};

/* The rollups' columns of a quantity with a σ (results_hourly), its sums
 * over a set of results (v its value, sv its σ), the hourly rows merged into
 * a day, and the means, spreads (sample σ) and extremes of the views. The
 * sums of squares are of values of a few hundred gon at most, whose spread
 * is a thousandth of one: float8 keeps σ² to 1e-11 gon² */
#define ROLLUP_COLUMNS(q)                                                                         \
    " " q "_n bigint NOT NULL, " q "_sum float8 NOT NULL, " q "_sumsq float8 NOT NULL, " q        \
    "_min float8, " q "_max float8, " q "_lo float8, " q "_hi float8,"
#define ROLLUP_SUMS(v, sv)                                                                        \
    "  count(" v "), coalesce(sum(" v "), 0), coalesce(sum((" v ") ^ 2), 0), min(" v "),"        \
    " max(" v "), min(" v " - 2 * coalesce(" sv ", 0)), max(" v " + 2 * coalesce(" sv ", 0)),"
#define ROLLUP_MERGE(q)                                                                           \
    "  sum(" q "_n) AS " q "_n, sum(" q "_sum) AS " q "_sum, sum(" q "_sumsq) AS " q "_sumsq,"   \
    "  min(" q "_min) AS " q "_min, max(" q "_max) AS " q "_max, min(" q "_lo) AS " q "_lo,"     \
    "  max(" q "_hi) AS " q "_hi,"
#define ROLLUP_MEAN(q)                                                                            \
    "  " q "_n, " q "_sum / nullif(" q "_n, 0) AS " q "_mean,"                                    \
    "  sqrt(greatest(" q "_sumsq - " q "_sum ^ 2 / nullif(" q "_n, 0), 0) / nullif(" q            \
    "_n - 1, 0)) AS " q "_sigma, " q "_min, " q "_max"
#define ROLLUP_STATS(q) ROLLUP_MEAN(q) ", " q "_lo, " q "_hi,"
/* An hour's row replaced by its results' sums, recomputed (ct_db_rollup) */
#define ROLLUP_SET(q)                                                                             \
    " " q "_n = EXCLUDED." q "_n, " q "_sum = EXCLUDED." q "_sum, " q "_sumsq = EXCLUDED." q      \
    "_sumsq, " q "_min = EXCLUDED." q "_min, " q "_max = EXCLUDED." q "_max,"
/* An hour's sums of a set of results, in results_hourly's order after the
 * hour */
#define ROLLUP_AGG                                                                                \
    " count(*) AS n, min(seq), max(seq)," ROLLUP_SUMS("change_gon", "sigma_change_gon")           \
    ROLLUP_SUMS("angle_gon", "sigma_gon")                                                         \
    ROLLUP_SUMS("velocity_gon_h", "sigma_velocity_gon_h")                                         \
    "  count(temperature_c), coalesce(sum(temperature_c), 0),"                                    \
    "  coalesce(sum(temperature_c ^ 2), 0), min(temperature_c), max(temperature_c)"
/* and replacing what the hour's row had */
#define ROLLUP_UPSERT                                                                             \
    " ON CONFLICT (site, unit, hour) DO UPDATE SET n = EXCLUDED.n,"                               \
    "  seq_min = EXCLUDED.seq_min, seq_max = EXCLUDED.seq_max," ROLLUP_SET("change")              \
    " change_lo = EXCLUDED.change_lo, change_hi = EXCLUDED.change_hi," ROLLUP_SET("angle")        \
    " angle_lo = EXCLUDED.angle_lo, angle_hi = EXCLUDED.angle_hi," ROLLUP_SET("velocity")         \
    " velocity_lo = EXCLUDED.velocity_lo, velocity_hi = EXCLUDED.velocity_hi,"                    \
    " temperature_n = EXCLUDED.temperature_n, temperature_sum = EXCLUDED.temperature_sum,"        \
    " temperature_sumsq = EXCLUDED.temperature_sumsq,"                                            \
    " temperature_min = EXCLUDED.temperature_min, temperature_max = EXCLUDED.temperature_max;"

/* Results and alarm events are rows keyed by (site, unit, seq): a QoS 1
 * repeat, a backlog sent again after a gateway restart or a second ingest's
 * copy is a no-op. The states are one row per unit, replaced only by a newer
 * message (a retained state delivered after a live one never goes back). */
static const char schema[] =
    /* A database made before the partitions (issue 27): its results table is
     * set aside here and moved into the months below, once */
    "DO $$BEGIN IF EXISTS (SELECT 1 FROM pg_class WHERE oid = to_regclass('results')"
    "  AND relkind = 'r') THEN"
    "  ALTER TABLE results RENAME TO results_unpartitioned;"
    "  ALTER INDEX IF EXISTS results_pkey RENAME TO results_unpartitioned_pkey;"
    "  DROP INDEX IF EXISTS results_time; DROP INDEX IF EXISTS results_received;"
    " END IF; END$$;"
    /* The results by month of their time (PostgreSQL's declarative
     * partitions): a year of a site is twelve tables whose indexes stay the
     * size of a month, and the months past what is kept go whole (DROP, not
     * DELETE: smamid_retain). A key unique over every partition must hold
     * the time: (site, unit, time, seq), what a range of a unit's times
     * reads. Each month also has its own unique (site, unit, seq)
     * (smamid_month), what a result is stored against: a repeat (the same
     * bytes sent again) changes nothing, another message with a seq stored
     * that month is refused. digest is the message's
     * (md5 of its jsonb text): what tells a repeat from a forgery once the
     * payload is no longer kept ([centre] payload, payload_months). */
    "CREATE TABLE IF NOT EXISTS results ("
    " site text NOT NULL, unit text NOT NULL, seq bigint NOT NULL,"
    " time_ms bigint NOT NULL, time timestamptz NOT NULL,"
    " received timestamptz NOT NULL DEFAULT now(),"
    " late boolean NOT NULL DEFAULT false,"
    " gateway text, unit_window_seq bigint, method text,"
    " angle_gon float8, angle_deg float8, sigma_gon float8,"
    " change_gon float8, sigma_change_gon float8,"
    " acc_x_g float8, acc_y_g float8, acc_z_g float8, temperature_c float8,"
    " still boolean, saturated boolean, alarm_level integer,"
    " change_raw_gon float8, velocity_gon_h float8, sigma_velocity_gon_h float8,"
    " digest uuid NOT NULL, payload jsonb,"
    " PRIMARY KEY (site, unit, time, seq)) PARTITION BY RANGE (time);"
    /* the status report looks at the last two days only (ct_db_report) */
    "CREATE INDEX IF NOT EXISTS results_received ON results (received);"
    /* The month of a time, made if missing (by one ingest at a time), with
     * its unique seqs; its name. UTC months, whatever the session's zone. */
    "CREATE OR REPLACE FUNCTION smamid_month(at timestamptz) RETURNS text LANGUAGE plpgsql AS $$"
    " DECLARE m timestamptz := date_trunc('month', at, 'UTC');"
    "  n text := 'results_' || to_char(m AT TIME ZONE 'UTC', 'YYYY_MM');"
    " BEGIN"
    "  IF to_regclass(n) IS NULL THEN"
    "   PERFORM pg_advisory_xact_lock(580122);"
    "   IF to_regclass(n) IS NULL THEN"
    "    EXECUTE format('CREATE TABLE %I PARTITION OF results FOR VALUES FROM (%L) TO (%L)', n,"
    "     m, date_trunc('month', m + interval '32 days', 'UTC'));"
    "    EXECUTE format('CREATE UNIQUE INDEX %I ON %I (site, unit, seq)', n || '_seq', n);"
    "   END IF;"
    "  END IF;"
    "  RETURN n;"
    " END $$;"
    /* A result whose month is missing (ct_db_store): its month made, unless
     * it is past what is kept, before 2000 (a Raspberry Pi without a clock
     * starts at 1970: each of its months would become a table, and so would a
     * forger's) or further ahead than the months made ahead (then the result
     * is refused, SQLSTATE 22023, with why) */
    "CREATE OR REPLACE FUNCTION smamid_month_for(at timestamptz, prev boolean) RETURNS text"
    " LANGUAGE plpgsql AS $$ DECLARE keep int := coalesce((SELECT value::int FROM settings"
    "   WHERE key = 'keep_months'), 0);"
    "  m timestamptz := date_trunc('month', at, 'UTC');"
    " BEGIN"
    "  IF keep > 0 AND at < date_trunc('month', now(), 'UTC') - make_interval(months => keep)"
    "  THEN RAISE EXCEPTION USING ERRCODE = '22023', MESSAGE = format('time: %s is older than"
    " the months the centre keeps ([centre] keep_months = %s)', at, keep);"
    "  END IF;"
    "  IF at < '2000-01-01 00:00:00+00' THEN"
    "   RAISE EXCEPTION USING ERRCODE = '22023', MESSAGE = format('time: %s is before 2000:"
    " the gateway''s clock was not set (a box without a clock starts at 1970)', at);"
    "  END IF;"
    "  IF at >= now() + interval '62 days' THEN"
    "   RAISE EXCEPTION USING ERRCODE = '22023', MESSAGE = format('time: %s is more than two"
    " months ahead of the centre''s clock', at);"
    "  END IF;"
    /* and the months beside it, which its statement reads (ensure_month) */
    "  PERFORM smamid_month(m + interval '32 days');"
    "  IF prev THEN PERFORM smamid_month(m - interval '1 day'); END IF;"
    "  RETURN smamid_month(at);"
    " END $$;"
    /* this month and the next two made ahead, at each start and each
     * rollup pass: a result never waits for a CREATE */
    "SELECT smamid_month(now()), smamid_month(now() + interval '31 days'),"
    " smamid_month(now() + interval '62 days');"
    "CREATE TABLE IF NOT EXISTS alarm_events ("
    " site text NOT NULL, unit text NOT NULL, seq bigint NOT NULL,"
    " time_ms bigint NOT NULL, time timestamptz NOT NULL,"
    " received timestamptz NOT NULL DEFAULT now(),"
    " quantity text, kind text, from_level integer, to_level integer,"
    " value float8, threshold float8, units text,"
    " payload jsonb NOT NULL, PRIMARY KEY (site, unit, seq));"
    "CREATE TABLE IF NOT EXISTS alarm_state ("
    " site text NOT NULL, unit text NOT NULL, time_ms bigint NOT NULL,"
    " received timestamptz NOT NULL DEFAULT now(), level integer, name text,"
    " payload jsonb NOT NULL, PRIMARY KEY (site, unit));"
    "CREATE TABLE IF NOT EXISTS unit_status ("
    " site text NOT NULL, unit text NOT NULL, time_ms bigint NOT NULL,"
    " received timestamptz NOT NULL DEFAULT now(), status text, reason text,"
    " payload jsonb NOT NULL, PRIMARY KEY (site, unit));"
    "CREATE TABLE IF NOT EXISTS gateway_status ("
    " site text NOT NULL, gateway text NOT NULL, time_ms bigint NOT NULL,"
    " received timestamptz NOT NULL DEFAULT now(), status text,"
    " payload jsonb NOT NULL, PRIMARY KEY (site, gateway));"
    /* a database made before the incarnations (gateway-status boot_ms, connection) */
    "ALTER TABLE gateway_status ADD COLUMN IF NOT EXISTS boot_ms bigint,"
    " ADD COLUMN IF NOT EXISTS connection integer;"
    /* the states' own time as a timestamptz (a dashboard's time column), and
     * the events' level names beside their numbers: consumers asked for both;
     * a database made before gets them here, empty until the next message */
    "ALTER TABLE alarm_state ADD COLUMN IF NOT EXISTS time timestamptz;"
    "ALTER TABLE unit_status ADD COLUMN IF NOT EXISTS time timestamptz;"
    "ALTER TABLE gateway_status ADD COLUMN IF NOT EXISTS time timestamptz;"
    "ALTER TABLE alarm_events ADD COLUMN IF NOT EXISTS from_name text,"
    " ADD COLUMN IF NOT EXISTS to_name text;"
    "CREATE TABLE IF NOT EXISTS rejected ("
    " id bigserial PRIMARY KEY, received timestamptz NOT NULL DEFAULT now(),"
    " topic text NOT NULL, payload bytea NOT NULL, reason text NOT NULL);"
    "CREATE TABLE IF NOT EXISTS settings (key text PRIMARY KEY, value text NOT NULL);"
    /* the set-aside results of a database made before the partitions moved
     * into their months, with the columns read from their payloads since
     * (and the views on the old table, made again below) */
    "DO $$DECLARE m timestamptz; BEGIN IF to_regclass('results_unpartitioned') IS NOT NULL THEN"
    "  FOR m IN SELECT DISTINCT date_trunc('month', time, 'UTC') FROM results_unpartitioned"
    "  LOOP PERFORM smamid_month(m); END LOOP;"
    "  INSERT INTO results (site, unit, seq, time_ms, time, received, late, gateway,"
    "   unit_window_seq, method, angle_gon, angle_deg, sigma_gon, change_gon, sigma_change_gon,"
    "   acc_x_g, acc_y_g, acc_z_g, temperature_c, still, saturated, alarm_level,"
    "   change_raw_gon, velocity_gon_h, sigma_velocity_gon_h, digest, payload)"
    "  SELECT site, unit, seq, time_ms, time, received, late, gateway,"
    "   unit_window_seq, method, angle_gon, angle_deg, sigma_gon, change_gon, sigma_change_gon,"
    "   acc_x_g, acc_y_g, acc_z_g, temperature_c, still, saturated, alarm_level,"
    "   (payload->'thermal'->'change_raw'->>'gon')::float8,"
    "   (payload->'velocity'->>'gon_h')::float8, (payload->'velocity'->>'sigma_gon_h')::float8,"
    "   md5(payload::text)::uuid, payload FROM results_unpartitioned;"
    "  DROP TABLE results_unpartitioned CASCADE;"
    " END IF; END$$;"
    /* Retention, at each rollup pass: the months older than [centre]
     * keep_months dropped whole; in the months older than payload_months,
     * the payloads cleared, a unit at a time (one statement each, not one
     * for a month of a site), one month a pass. The rollups stay. */
    "CREATE OR REPLACE FUNCTION smamid_retain() RETURNS text LANGUAGE plpgsql AS $$"
    " DECLARE keep int := coalesce((SELECT value::int FROM settings WHERE key = 'keep_months'), 0);"
    "  pk int := coalesce((SELECT value::int FROM settings WHERE key = 'payload_months'), 0);"
    "  now_m timestamptz := date_trunc('month', now(), 'UTC'); p record; u record;"
    "  done text := '';"
    " BEGIN"
    "  FOR p IN SELECT c.relname AS n,"
    "    to_date(substr(c.relname, 9), 'YYYY_MM')::timestamp AT TIME ZONE 'UTC' AS m"
    "   FROM pg_inherits i JOIN pg_class c ON c.oid = i.inhrelid"
    "   WHERE i.inhparent = 'results'::regclass AND c.relname ~ '^results_[0-9]{4}_[0-9]{2}$'"
    "   ORDER BY 2 LOOP"
    "   IF keep > 0 AND p.m < now_m - make_interval(months => keep) THEN"
    "    EXECUTE format('DROP TABLE %I', p.n); done := done || ' dropped ' || p.n;"
    "   ELSIF pk > 0 AND p.m < now_m - make_interval(months => pk) AND NOT EXISTS ("
    "    SELECT 1 FROM settings WHERE key = 'payload cleared ' || p.n) THEN"
    "    FOR u IN SELECT DISTINCT site, unit FROM results_hourly"
    "     WHERE hour >= p.m AND hour < p.m + interval '32 days' LOOP"
    "     EXECUTE format('UPDATE %I SET payload = NULL WHERE site = $1 AND unit = $2"
    " AND payload IS NOT NULL', p.n) USING u.site, u.unit;"
    "    END LOOP;"
    "    INSERT INTO settings VALUES ('payload cleared ' || p.n, now()::text);"
    "    RETURN done || ' payload cleared ' || p.n;"
    "   END IF;"
    "  END LOOP;"
    "  RETURN done;"
    " END $$;"
    /* Each unit's results an hour at a time (ct_db_rollup: every hour with a
     * result received since the last time, recomputed from its results), so
     * that a year of a unit is 8 760 rows to read, not 31 million (issue 27).
     * Per quantity: how many, their sum and sum of squares (the mean and
     * the spread), least and greatest, and for those with a σ the band's
     * ends (least v − 2σ, greatest v + 2σ: what a plot draws). seq_min,
     * seq_max and n give the missing results, within an hour and between
     * two, as exactly as the results do. A row is rewritten each time its
     * hour gets a result: half of each page left free keeps those updates on
     * their page (HOT), with no index entry to add. */
    "CREATE TABLE IF NOT EXISTS results_hourly ("
    " site text NOT NULL, unit text NOT NULL, hour timestamptz NOT NULL,"
    " n bigint NOT NULL, seq_min bigint NOT NULL, seq_max bigint NOT NULL,"
    ROLLUP_COLUMNS("change") ROLLUP_COLUMNS("angle") ROLLUP_COLUMNS("velocity")
    " temperature_n bigint NOT NULL, temperature_sum float8 NOT NULL,"
    " temperature_sumsq float8 NOT NULL, temperature_min float8, temperature_max float8,"
    " PRIMARY KEY (site, unit, hour)) WITH (fillfactor = 50);"
    /* a database made before the rollups: every hour of its results, once
     * (the schema is made under an advisory lock: ingests starting together
     * do not both), and from then on the hours ct_db_rollup finds */
    "INSERT INTO results_hourly SELECT site, unit, date_trunc('hour', time, 'UTC')," ROLLUP_AGG
    " FROM results WHERE NOT EXISTS (SELECT 1 FROM settings WHERE key = 'rollup_at')"
    " GROUP BY 1, 2, 3" ROLLUP_UPSERT
    "INSERT INTO settings VALUES ('rollup_at', now()::text) ON CONFLICT DO NOTHING;"
    /* the means and spreads, by the hour and by the day (UTC) */
    "CREATE OR REPLACE VIEW rollup_hourly AS SELECT site, unit, hour AS time, n,"
    "  seq_min, seq_max, seq_max - seq_min + 1 - n AS missing_within," ROLLUP_STATS("change")
    ROLLUP_STATS("angle") ROLLUP_STATS("velocity") ROLLUP_MEAN("temperature")
    " FROM results_hourly;"
    "CREATE OR REPLACE VIEW rollup_daily AS SELECT site, unit, day AS time, n,"
    "  seq_min, seq_max, seq_max - seq_min + 1 - n AS missing_within," ROLLUP_STATS("change")
    ROLLUP_STATS("angle") ROLLUP_STATS("velocity") ROLLUP_MEAN("temperature")
    " FROM (SELECT site, unit, date_trunc('day', hour, 'UTC') AS day, sum(n) AS n,"
    "  min(seq_min) AS seq_min, max(seq_max) AS seq_max," ROLLUP_MERGE("change")
    ROLLUP_MERGE("angle") ROLLUP_MERGE("velocity")
    "  sum(temperature_n) AS temperature_n, sum(temperature_sum) AS temperature_sum,"
    "  sum(temperature_sumsq) AS temperature_sumsq, min(temperature_min) AS temperature_min,"
    "  max(temperature_max) AS temperature_max"
    "  FROM results_hourly GROUP BY 1, 2, 3) d;"
    /* a message the database itself refuses, with the reason (SQLSTATE 22023:
     * the ingest keeps it in rejected, ct_db_store) */
    "CREATE OR REPLACE FUNCTION smamid_refuse(why text) RETURNS boolean LANGUAGE plpgsql AS"
    " $$BEGIN RAISE EXCEPTION USING ERRCODE = '22023', MESSAGE = why; END$$;"
    /* a missing run of sequence numbers, seen once the result after it came */
    "CREATE OR REPLACE VIEW gaps AS"
    " SELECT site, unit, prev + 1 AS first_missing, seq - 1 AS last_missing,"
    "  seq - prev - 1 AS missing, received AS seen_after FROM ("
    "  SELECT site, unit, seq, received,"
    "   lag(seq) OVER (PARTITION BY site, unit ORDER BY seq) AS prev FROM results) s"
    " WHERE seq - prev > 1;"
    /* the backlog follows live results after an outage: a gap is real only
     * when it is still open settle_s after it was seen */
    "CREATE OR REPLACE VIEW real_gaps AS"
    " SELECT g.* FROM gaps g WHERE g.seen_after < now() - make_interval(secs =>"
    "  coalesce((SELECT value::float8 FROM settings WHERE key = 'settle_s'), 600));"
    /* where each unit is and what its tilt moves on the ground: the
     * configuration's [unit SITE/UNIT] sections, written at each start
     * (ct_db_places) */
    "CREATE TABLE IF NOT EXISTS unit_place ("
    " site text NOT NULL, unit text NOT NULL, lat_deg float8, lon_deg float8,"
    " east_m float8, north_m float8, elevation_m float8, azimuth_deg float8, lever_m float8,"
    " chain text, depth_m float8, PRIMARY KEY (site, unit));"
    /* The displacement of a unit's top, Δ = L sin θ with θ its change since
     * the baseline, in mm, and its σ = L cos θ σ_θ; its north and east
     * components along the azimuth a positive change moves it towards. */
    "CREATE OR REPLACE VIEW displacement AS"
    " SELECT r.site, r.unit, r.seq, r.time, r.change_gon, r.sigma_change_gon, p.lever_m,"
    "  p.azimuth_deg, p.chain, p.depth_m,"
    "  1000 * p.lever_m * sin(r.change_gon * pi() / 200) AS displacement_mm,"
    "  1000 * p.lever_m * cos(r.change_gon * pi() / 200) * r.sigma_change_gon * pi() / 200"
    "   AS sigma_mm,"
    "  1000 * p.lever_m * sin(r.change_gon * pi() / 200) * cos(radians(p.azimuth_deg))"
    "   AS north_mm,"
    "  1000 * p.lever_m * sin(r.change_gon * pi() / 200) * sin(radians(p.azimuth_deg))"
    "   AS east_mm"
    " FROM results r JOIN unit_place p ON p.site = r.site AND p.unit = r.unit"
    " WHERE r.change_gon IS NOT NULL AND p.lever_m IS NOT NULL;"
    /* A chain's profile at a time: each unit's last displacement then, summed
     * from the deepest up (the foot of the borehole taken as fixed), north
     * and east apart, with the σ of each sum (independent units). */
    "CREATE OR REPLACE FUNCTION chain_profile(p_site text, p_chain text, p_at timestamptz)"
    " RETURNS TABLE (unit text, depth_m float8, \"time\" timestamptz, displacement_mm float8,"
    "  sigma_mm float8, cumulative_north_mm float8, cumulative_east_mm float8,"
    "  cumulative_mm float8, cumulative_sigma_mm float8) LANGUAGE sql STABLE AS $$"
    " WITH last AS (SELECT p.unit, p.depth_m, d.time, d.displacement_mm, d.sigma_mm,"
    "   d.north_mm, d.east_mm FROM unit_place p CROSS JOIN LATERAL (SELECT * FROM displacement x"
    "   WHERE x.site = p.site AND x.unit = p.unit AND x.time <= p_at"
    "   ORDER BY x.time DESC LIMIT 1) d WHERE p.site = p_site AND p.chain = p_chain),"
    " s AS (SELECT *, sum(north_mm) OVER w AS n, sum(east_mm) OVER w AS e,"
    "   sqrt(sum(sigma_mm ^ 2) OVER w) AS sg FROM last"
    "   WINDOW w AS (ORDER BY depth_m DESC ROWS UNBOUNDED PRECEDING))"
    " SELECT unit, depth_m, time, displacement_mm, sigma_mm, n, e, sqrt(n ^ 2 + e ^ 2), sg"
    " FROM s ORDER BY depth_m DESC $$;"
    "CREATE OR REPLACE VIEW last_tilt AS"
    " SELECT DISTINCT ON (site, unit) * FROM results ORDER BY site, unit, seq DESC;"
    /* What is true now, on the centre's own clock: a unit whose gateway said
     * offline (its last will: a power cut, a cut link) is not "online" for
     * having said so before; one that sent no result for stale_s is stale,
     * whatever its last status said. Each unit's newest result is one probe
     * of the primary key. */
    "CREATE OR REPLACE VIEW unit_health AS"
    " SELECT u.site, u.unit, u.payload->>'gateway' AS gateway, u.status AS unit_status,"
    "  l.seq AS last_seq, l.time AS last_time, l.received AS last_received,"
    "  g.status AS gateway_status,"
    "  CASE WHEN g.status = 'offline' THEN 'gateway offline'"
    "   WHEN u.status IS DISTINCT FROM 'online' THEN u.status"
    "   WHEN l.received IS NULL OR l.received < now() - make_interval(secs => st.s) THEN 'stale'"
    "   ELSE 'online' END AS state"
    " FROM unit_status u"
    " CROSS JOIN (SELECT coalesce((SELECT value::float8 FROM settings WHERE key = 'stale_s'),"
    "  300) AS s) st"
    " LEFT JOIN LATERAL (SELECT r.seq, r.time, r.received FROM results r"
    "  WHERE r.site = u.site AND r.unit = u.unit ORDER BY r.seq DESC LIMIT 1) l ON true"
    " LEFT JOIN gateway_status g ON g.site = u.site AND g.gateway = u.payload->>'gateway';"
    /* a gateway is stale when neither its status nor any of its units'
     * results came for stale_s: alive to the broker, silent to the centre */
    "CREATE OR REPLACE VIEW gateway_health AS"
    " SELECT g.site, g.gateway, g.status, g.boot_ms, g.connection,"
    "  greatest(g.received, h.last_received) AS last_seen,"
    "  CASE WHEN g.status = 'offline' THEN 'offline'"
    "   WHEN greatest(g.received, h.last_received) < now() - make_interval(secs => st.s)"
    "   THEN 'stale' ELSE g.status END AS state"
    " FROM gateway_status g"
    " CROSS JOIN (SELECT coalesce((SELECT value::float8 FROM settings WHERE key = 'stale_s'),"
    "  300) AS s) st"
    " LEFT JOIN LATERAL (SELECT max(u.last_received) AS last_received FROM unit_health u"
    "  WHERE u.site = g.site AND u.gateway = g.gateway) h ON true;";

enum { ST_RESULT, ST_EVENT, ST_ALARM, ST_STATUS, ST_GATEWAY, ST_REJECT, ST_COUNT };
enum { ST_MONTH = ST_COUNT }; /* a batch's months and their statements (ensure_month) */

/* A row keyed (site, unit, seq) that was there already: a repeat (QoS 1, a
 * backlog sent again: the gateway sends the bytes it stored) is the same
 * message, and changes nothing (0 rows). A different message with that seq
 * is not a repeat: one of the two is forged or broken (issue 29: a forged
 * seq ahead of the unit's made the real result with it a silent repeat).
 * The first stays; this one is refused (SQLSTATE 22023, into rejected) with
 * the reason: nothing is dropped without a word. In the statement itself, so
 * that a batch's outcomes are its statements' (ct_db_batch_end), and only a
 * repeat pays for the look (the row it locks). CASE keeps the refusal from
 * being evaluated for a repeat. */
#define CONFLICT(table, key, same) CONFLICT_(table, key, same, "%")
/* the same in a template for snprintf (the results' statement, by month) */
#define CONFLICT_TEMPLATE(table, key, same) CONFLICT_(table, key, same, "%%")
#define CONFLICT_(table, key, same, P)                                                            \
    " ON CONFLICT (" key ") DO UPDATE SET seq = EXCLUDED.seq"                                     \
    " WHERE CASE WHEN " table "." same " = EXCLUDED." same " THEN false"                          \
    "  ELSE smamid_refuse(format('seq: " P "s of " P "s/" P "s: a different message with this"   \
    " seq was stored first (received " P "s); one of the two is forged or broken', EXCLUDED.seq," \
    "  EXCLUDED.site, EXCLUDED.unit,"                                                              \
    "  to_char(" table ".received, 'YYYY-MM-DD\"T\"HH24:MI:SS.MSOF'))) END"

/* Each takes $1 the payload (jsonb), $2 the site, $3 the unit or gateway,
 * then the columns ct_check read from the payload, in its order
 * (ct_ingest.c, cols_*): bound as parameters, the payload is parsed once, in
 * C, not once per column in SQL. */
static const struct {
    int nparams;
    const char *sql;
} statement[ST_COUNT] = {
    /* A result: a template (ensure_month), %1$s the probes of the unit's
     * highest seq in its month and those beside it, %2$s its
     * month's table. Into the month itself, not through results: under
     * PostgreSQL 15 a cached generic plan on the partitioned table locks
     * every month at each execution, and a seq looked up without a time reads
     * the top of every month's index, so each insert would cost more with
     * each month kept (issue 27).
     *
     * The unit's highest result so far (one probe of each month's (site,
     * unit, seq) index: an EXISTS (... seq > $4) under the cached generic
     * plan is a sequential scan that reads every row when none matches,
     * issue 27) gives two things. late: a newer result was here first (the
     * backlog after an outage, within a month of its own: one from before
     * that, after two months away, is stored but not called late). And a
     * seq no unit can have reached: more than
     * 10 past the highest and one per 20 ms since the highest's time (the
     * gateway makes at most one result of a unit a poll, and polls at most
     * every 50 ms, poll_interval_s; 20 leaves room for a late poll and a
     * clock set back). Such a seq would make every real result after it late
     * and open a gap of its size (issue 29): refused, into rejected. */
    {24, "WITH top AS (SELECT t.seq, t.time_ms FROM (%1$s) t ORDER BY t.seq DESC LIMIT 1),"
         " j AS (SELECT $1::jsonb AS p)"
         " INSERT INTO %2$s AS x (site, unit, digest, payload, seq, time_ms, time, gateway,"
         " unit_window_seq, method, angle_gon, angle_deg, sigma_gon, change_gon, sigma_change_gon,"
         " acc_x_g, acc_y_g, acc_z_g, temperature_c, still, saturated, alarm_level, change_raw_gon,"
         " velocity_gon_h, sigma_velocity_gon_h, late)"
         " SELECT $2, $3, md5(j.p::text)::uuid, CASE WHEN $24::boolean THEN j.p END,"
         "  $4::bigint, $5::bigint, to_timestamp($5::bigint / 1000.0),"
         "  $6, $7::bigint, $8, $9::float8, $10::float8, $11::float8, $12::float8, $13::float8,"
         "  $14::float8, $15::float8, $16::float8, $17::float8, $18::boolean, $19::boolean,"
         "  $20::integer, $21::float8, $22::float8, $23::float8,"
         "  CASE WHEN t.seq IS NULL THEN false"
         "   WHEN $4::bigint - t.seq > 10 + greatest($5::bigint - t.time_ms, 0) / 20"
         "   THEN smamid_refuse(format('seq: %%s is %%s past the unit''s highest, %%s, whose time"
         " is %%s ms earlier: more than 10 and one per 20 ms', $4::bigint,"
         "    $4::bigint - t.seq, t.seq, $5::bigint - t.time_ms))"
         "   ELSE t.seq > $4::bigint END"
         " FROM j LEFT JOIN top t ON true" CONFLICT_TEMPLATE("x", "site, unit, seq", "digest")},
    {14, "INSERT INTO alarm_events (site, unit, payload, seq, time_ms, time, quantity, kind,"
         " from_level, to_level, value, threshold, units, from_name, to_name)"
         " VALUES ($2, $3, $1::jsonb, $4::bigint, $5::bigint, to_timestamp($5::bigint / 1000.0),"
         "  $6, $7, $8::integer, $9::integer, $10::float8, $11::float8, $12, $13, $14)"
         CONFLICT("alarm_events", "site, unit, seq", "payload")},
    {6, "INSERT INTO alarm_state AS a (site, unit, payload, time_ms, time, level, name)"
        " VALUES ($2, $3, $1::jsonb, $4::bigint, to_timestamp($4::bigint / 1000.0),"
        "  $5::integer, $6)"
        " ON CONFLICT (site, unit) DO UPDATE SET time_ms = EXCLUDED.time_ms, time = EXCLUDED.time,"
        " level = EXCLUDED.level, name = EXCLUDED.name, payload = EXCLUDED.payload,"
        " received = now() WHERE a.time_ms <= EXCLUDED.time_ms"},
    {6, "INSERT INTO unit_status AS u (site, unit, payload, time_ms, time, status, reason)"
        " VALUES ($2, $3, $1::jsonb, $4::bigint, to_timestamp($4::bigint / 1000.0), $5, $6)"
        " ON CONFLICT (site, unit) DO UPDATE SET time_ms = EXCLUDED.time_ms, time = EXCLUDED.time,"
        " status = EXCLUDED.status, reason = EXCLUDED.reason, payload = EXCLUDED.payload,"
        " received = now() WHERE u.time_ms <= EXCLUDED.time_ms"},
    /* A gateway's status is ordered by the connection it is about, never by
     * its time: a last will is built before its connection's online, so by
     * time the will of a dead gateway would lose to the online it ends
     * (issue 26). Newer incarnation, then newer connection, then offline
     * after online within one connection; a repeat changes nothing. */
    {7, "INSERT INTO gateway_status AS g (site, gateway, payload, time_ms, time, status, boot_ms,"
        " connection) VALUES ($2, $3, $1::jsonb, $4::bigint, to_timestamp($4::bigint / 1000.0),"
        "  $5, $6::bigint, $7::integer)"
        " ON CONFLICT (site, gateway) DO UPDATE SET time_ms = EXCLUDED.time_ms, time = EXCLUDED.time,"
        " status = EXCLUDED.status, boot_ms = EXCLUDED.boot_ms, connection = EXCLUDED.connection,"
        " payload = EXCLUDED.payload, received = now()"
        " WHERE (EXCLUDED.boot_ms, EXCLUDED.connection, EXCLUDED.status = 'offline') >"
        "  (coalesce(g.boot_ms, g.time_ms), coalesce(g.connection, 0),"
        "   coalesce(g.status = 'offline', false))"},
    {3, "INSERT INTO rejected (topic, payload, reason) VALUES ($1, $2, $3)"}};

static void note(struct ct_db *db, const char *what)
{
    snprintf(db->err, sizeof(db->err), "%s: %s", what,
             db->pg != NULL ? PQerrorMessage(db->pg) : "no connection");
    db->err[strcspn(db->err, "\n")] = '\0';
}

/* 0, or -1 with db->err and the SQLSTATE in db->state */
static int run(struct ct_db *db, const char *sql)
{
    PGresult *r = PQexec(db->pg, sql);
    int ok = PQresultStatus(r) == PGRES_COMMAND_OK || PQresultStatus(r) == PGRES_TUPLES_OK;

    db->state[0] = '\0';
    if (!ok) {
        note(db, "database");
        if (PQresultErrorField(r, PG_DIAG_SQLSTATE) != NULL)
            snprintf(db->state, sizeof(db->state), "%s", PQresultErrorField(r, PG_DIAG_SQLSTATE));
    }
    PQclear(r);
    return ok ? 0 : -1;
}

/* PostgreSQL's notices ("relation already exists, skipping" at every
 * start) are not the operator's business; its errors come back as results. */
static void quiet(void *arg, const char *message)
{
    (void)arg;
    (void)message;
}

/* connect_db's steps; a failure leaves the connection to it */
static int connect_steps(struct ct_db *db)
{
    char sql[512], name[8];
    int i, tries;

    if (db->pg != NULL)
        PQfinish(db->pg);
    db->pg = PQconnectdb(db->conninfo);
    if (PQstatus(db->pg) != CONNECTION_OK) {
        note(db, "cannot connect");
        return -1;
    }
    PQsetNoticeProcessor(db->pg, quiet, NULL);
    /* two ingests starting together must not race on CREATE: one at a time.
     * The schema replaces the views and looks at the tables' columns (ALTER
     * ... IF NOT EXISTS locks the table whole): a running ingest's status
     * report reading them can deadlock with it (40P01: seen with four
     * ingests started beside two running, one of which then stopped). The
     * database undoes one of the two: the schema is tried again. */
    snprintf(sql, sizeof(sql),
             "INSERT INTO settings VALUES ('settle_s', '%d'), ('stale_s', '%d'), "
             "('keep_months', '%d'), ('payload_months', '%d') "
             "ON CONFLICT (key) DO UPDATE SET value = EXCLUDED.value",
             db->settle_s, db->stale_s, db->keep_months, db->payload_months);
    for (tries = 1;; tries++) {
        struct timespec pause = {0, 100000000L * tries};

        if (run(db, "BEGIN") == 0 && run(db, "SELECT pg_advisory_xact_lock(580120)") == 0 &&
            run(db, schema) == 0 && run(db, sql) == 0 && run(db, "COMMIT") == 0)
            break;
        if (tries == 10 || (strcmp(db->state, "40P01") != 0 && strcmp(db->state, "40001") != 0))
            return -1;
        host_log(LOG_NOTICE, "%s (another session had what the schema needed): trying again",
                 db->err);
        PQclear(PQexec(db->pg, "ROLLBACK"));
        nanosleep(&pause, NULL);
    }
    /* a store's transaction is done within a minute, or undone (and the
     * message is offered again): what ct_db_rollup's slack relies on. After
     * the schema, whose first rollups of an old database may take longer */
    if (run(db, "SET statement_timeout = '60s'") != 0)
        return -1;
    /* No JIT: with the months of years, a query on results (the rollup
     * pass, the status report) costs past jit_above_cost and compiled its
     * expressions for every month: 6.9 s for a pass that takes 39 ms
     * without (122 months, 40 000 new results). Nothing here runs long
     * enough to repay a compile. */
    if (run(db, "SET jit = off") != 0)
        return -1;
    /* a result's statement is its month's (ensure_month) */
    for (i = ST_RESULT + 1; i < ST_COUNT; i++) {
        PGresult *r;

        snprintf(name, sizeof(name), "s%d", i);
        r = PQprepare(db->pg, name, statement[i].sql, statement[i].nparams, NULL);
        if (PQresultStatus(r) != PGRES_COMMAND_OK) {
            note(db, "prepare");
            PQclear(r);
            return -1;
        }
        PQclear(r);
    }
    return 0;
}

/* Connect, create what is missing, prepare the statements: 0, or -1 with
 * db->err and no connection (one half set up would look usable). */
static int connect_db(struct ct_db *db)
{
    if (connect_steps(db) == 0)
        return 0;
    PQfinish(db->pg);
    db->pg = NULL;
    return -1;
}

struct ct_db *ct_db_open(const struct ct_config *c, char *err, size_t n)
{
    struct ct_db *db = calloc(1, sizeof(*db));

    if (db == NULL) {
        snprintf(err, n, "out of memory");
        return NULL;
    }
    snprintf(db->conninfo, sizeof(db->conninfo), "%s", c->conninfo);
    db->settle_s = c->settle_s;
    db->stale_s = c->stale_s;
    db->keep_months = c->keep_months;
    db->payload = c->payload;
    db->payload_months = c->payload_months;
    if (connect_db(db) != 0) {
        snprintf(err, n, "%s", db->err);
        ct_db_close(db);
        return NULL;
    }
    return db;
}

void ct_db_close(struct ct_db *db)
{
    if (db == NULL)
        return;
    PQfinish(db->pg);
    free(db);
}

const char *ct_db_error(const struct ct_db *db)
{
    return db->err;
}

/* The connection given up (a failure that is the database's, not a
 * message's): the next use opens another. */
static void drop(struct ct_db *db)
{
    PQfinish(db->pg);
    db->pg = NULL;
    db->piped = 0;
    db->npend = 0;
    db->nmonths = 0;
}

/* A connection that failed is opened again at most once a second; the
 * caller keeps what it could not store meanwhile. */
static int usable(struct ct_db *db)
{
    if (db->pg != NULL && PQstatus(db->pg) == CONNECTION_OK)
        return 1;
    if (host_mono() < db->next_try)
        return 0;
    db->next_try = host_mono() + 1;
    if (connect_db(db) != 0) {
        if (!db->down_told)
            host_log(LOG_ERR, "database: %s (retrying every second; messages wait)", db->err);
        db->down_told = 1;
        return 0;
    }
    if (db->down_told)
        host_log(LOG_NOTICE, "database: connected again");
    db->down_told = 0;
    return 1;
}

/* A store's failure: its SQLSTATE into state (a copy: the field is the
 * result's, freed with it; ASan saw it read after PQclear once the database
 * refused messages itself), and the database's reason into db->err, without
 * "ERROR:" and the statement around it. */
static void store_failed(struct ct_db *db, const PGresult *r, char state[6])
{
    state[0] = '\0';
    if (PQresultErrorField(r, PG_DIAG_SQLSTATE) != NULL)
        snprintf(state, 6, "%s", PQresultErrorField(r, PG_DIAG_SQLSTATE));
    note(db, "store");
    if (PQresultErrorField(r, PG_DIAG_MESSAGE_PRIMARY) != NULL)
        snprintf(db->err, sizeof(db->err), "%s", PQresultErrorField(r, PG_DIAG_MESSAGE_PRIMARY));
}

/* statement st (its name: "s" and st, or the result's month's) */
static enum ct_stored exec_prepared(struct ct_db *db, int st, const char *name,
                                    const char *const *values, const int *lengths,
                                    const int *formats)
{
    char own[8];
    PGresult *r;
    enum ct_stored rc;

    if (name == NULL) {
        snprintf(own, sizeof(own), "s%d", st);
        name = own;
    }
    if (db->piped) {
        /* in a batch: sent now, its outcome read at the batch's end */
        if (db->npend >= CT_DB_BATCH_MAX ||
            !PQsendQueryPrepared(db->pg, name, statement[st].nparams, values, lengths, formats,
                                 0)) {
            note(db, "store");
            drop(db);
            return CT_DB_DOWN;
        }
        db->pend[db->npend++] = (unsigned char)st;
        return CT_STORED;
    }
    if (!usable(db))
        return CT_DB_DOWN;
    /* autocommit: the row is durable when this returns (synchronous_commit
     * as the database has it) */
    r = PQexecPrepared(db->pg, name, statement[st].nparams, values, lengths, formats, 0);
    if (PQresultStatus(r) != PGRES_COMMAND_OK) {
        char state[6];

        store_failed(db, r, state);
        PQclear(r);
        /* The database refusing this message (a value jsonb cannot hold, a
         * number out of its type's range: SQLSTATE classes 22, 23) would
         * refuse it again: the caller keeps it apart. Anything else (the
         * connection, a shutdown, a full disk) is the database's state, not
         * the message's: it waits, on a fresh connection. */
        if (PQstatus(db->pg) == CONNECTION_OK &&
            (strncmp(state, "22", 2) == 0 || strncmp(state, "23", 2) == 0))
            return CT_REFUSED;
        host_log(LOG_WARNING, "database: %s", db->err);
        drop(db);
        return CT_DB_DOWN;
    }
    rc = strcmp(PQcmdTuples(r), "0") == 0 ? CT_DUPLICATE : CT_STORED;
    PQclear(r);
    return rc;
}

/* A month's table: months are numbered year * 12 + month (0 to 11) */
static void month_table(int month, char *out, size_t n)
{
    snprintf(out, n, "results_%04d_%02d", month / 12, month % 12 + 1);
}

/* The months' statements from id from on given up (DEALLOCATE: a statement
 * outlives the transaction that made its months), outside a pipeline */
static void forget_months(struct ct_db *db, unsigned from)
{
    char sql[32];
    int i, k = 0;

    for (i = 0; i < db->nmonths; i++) {
        if (db->month[i].id < from) {
            db->month[k++] = db->month[i];
        } else if (db->pg != NULL && !db->piped) {
            snprintf(sql, sizeof(sql), "DEALLOCATE r%u", db->month[i].id);
            PQclear(PQexec(db->pg, sql));
        }
    }
    db->nmonths = k;
}

/* One statement more in the batch's pipeline, its outcome read at the
 * batch's end (ct_db_batch_end): 0, or -1 with the connection given up */
static int pipe_send(struct ct_db *db, const char *sql, int n, const char *const *values)
{
    if (db->npend >= CT_DB_BATCH_MAX || !PQsendQueryParams(db->pg, sql, n, NULL, values, NULL,
                                                           NULL, 0)) {
        note(db, "store");
        drop(db);
        return -1;
    }
    db->pend[db->npend++] = ST_MONTH;
    return 0;
}

/* A result's statement (its name into name): its month's, prepared before
 * the month's first result on this connection. The month is made first
 * (smamid_month_for, which refuses a time past what is kept or too far
 * ahead, SQLSTATE 22023, with why), with the next one and, unless it is
 * past what is kept, the one before: the statement looks for the unit's
 * highest seq in all three. In the same pipeline or transaction as the
 * result; the months known since the connection opened cost nothing more.
 * A statement whose months another ingest's retention dropped fails (42P01,
 * the database's state): the connection is opened again and the month
 * asked again, or refused. */
static enum ct_stored ensure_month(struct ct_db *db, int64_t time_ms, char name[16])
{
    static const char month_for[] =
        "SELECT smamid_month_for(to_timestamp($1::bigint / 1000.0), $2::boolean)";
    time_t t = (time_t)(time_ms >= 0 ? time_ms / 1000 : (time_ms - 999) / 1000), now = time(NULL);
    char ms[24], table[32], probes[512], sql[4096];
    const char *v[2] = {ms, "t"};
    struct tm tm;
    int month, current, i, m, prev;
    size_t len = 0;
    PGresult *r;

    if (gmtime_r(&t, &tm) == NULL)
        return CT_DB_DOWN; /* ct_check bounds the times */
    month = (tm.tm_year + 1900) * 12 + tm.tm_mon;
    for (i = 0; i < db->nmonths; i++)
        if (db->month[i].month == month) {
            snprintf(name, 16, "r%u", db->month[i].id);
            return CT_STORED;
        }
    if (gmtime_r(&now, &tm) == NULL)
        return CT_DB_DOWN;
    current = (tm.tm_year + 1900) * 12 + tm.tm_mon;
    prev = db->keep_months == 0 || month - 1 >= current - db->keep_months;
    v[1] = prev ? "t" : "f";
    for (m = month - prev; m <= month + 1; m++) {
        month_table(m, table, sizeof(table));
        len += (size_t)snprintf(probes + len, sizeof(probes) - len,
                                "%s(SELECT r.seq, r.time_ms FROM %s r WHERE r.site = $2 AND"
                                " r.unit = $3 ORDER BY r.seq DESC LIMIT 1)",
                                m > month - prev ? " UNION ALL " : "", table);
    }
    month_table(month, table, sizeof(table));
    snprintf(sql, sizeof(sql), statement[ST_RESULT].sql, probes, table);
    snprintf(ms, sizeof(ms), "%lld", (long long)time_ms);
    if (db->nmonths == (int)(sizeof(db->month) / sizeof(db->month[0]))) {
        /* a site's backlog over years: the oldest statement goes */
        char dealloc[32];

        snprintf(dealloc, sizeof(dealloc), "DEALLOCATE r%u", db->month[0].id);
        if (db->piped) {
            if (pipe_send(db, dealloc, 0, NULL) != 0)
                return CT_DB_DOWN;
        } else if (usable(db)) {
            PQclear(PQexec(db->pg, dealloc));
        }
        memmove(db->month, db->month + 1, (size_t)--db->nmonths * sizeof(db->month[0]));
    }
    snprintf(name, 16, "r%u", db->next_id);
    if (db->piped) {
        if (pipe_send(db, month_for, 2, v) != 0)
            return CT_DB_DOWN;
        if (db->npend >= CT_DB_BATCH_MAX || !PQsendPrepare(db->pg, name, sql, 24, NULL)) {
            note(db, "store");
            drop(db);
            return CT_DB_DOWN;
        }
        db->pend[db->npend++] = ST_MONTH;
    } else {
        char state[6];

        if (!usable(db))
            return CT_DB_DOWN;
        r = PQexecParams(db->pg, month_for, 2, NULL, v, NULL, NULL, 0);
        if (PQresultStatus(r) != PGRES_TUPLES_OK) {
            store_failed(db, r, state);
            PQclear(r);
            if (PQstatus(db->pg) == CONNECTION_OK && strcmp(state, "22023") == 0)
                return CT_REFUSED;
            host_log(LOG_WARNING, "database: %s", db->err);
            drop(db);
            return CT_DB_DOWN;
        }
        PQclear(r);
        r = PQprepare(db->pg, name, sql, 24, NULL);
        if (PQresultStatus(r) != PGRES_COMMAND_OK) {
            note(db, "prepare");
            PQclear(r);
            host_log(LOG_WARNING, "database: %s", db->err);
            drop(db);
            return CT_DB_DOWN;
        }
        PQclear(r);
    }
    db->month[db->nmonths].month = month;
    db->month[db->nmonths++].id = db->next_id++;
    return CT_STORED;
}

enum ct_stored ct_db_store(struct ct_db *db, const struct ct_msg *m, const char *payload,
                           size_t len)
{
    static const int kind_st[] = {ST_RESULT, ST_EVENT, ST_ALARM, ST_STATUS, ST_GATEWAY};
    const char *values[4 + CT_COLS];
    enum ct_stored rc;
    char *text, name[16];
    int i, st, ncol;

    if (m->kind >= CT_IGNORED)
        return CT_DUPLICATE; /* nothing of it has a table */
    st = kind_st[m->kind];
    /* a result's last parameter is whether its payload is kept */
    ncol = statement[st].nparams - 3 - (st == ST_RESULT);
    if (m->ncol != ncol) {
        snprintf(db->err, sizeof(db->err), "%d columns for a statement of %d (a bug)", m->ncol,
                 ncol);
        return CT_REFUSED;
    }
    /* libpq takes text NUL-terminated; paho's payload is not */
    text = malloc(len + 1);
    if (text == NULL)
        return CT_DB_DOWN; /* kept and tried again, as when the database is away */
    memcpy(text, payload, len);
    text[len] = '\0';
    values[0] = text;
    values[1] = m->site;
    values[2] = m->unit;
    for (i = 0; i < m->ncol; i++)
        values[3 + i] = ct_col(m, i);
    if (st == ST_RESULT)
        values[3 + ncol] = db->payload ? "t" : "f";
    rc = st == ST_RESULT ? ensure_month(db, m->time_ms, name) : CT_STORED;
    if (rc == CT_STORED)
        rc = exec_prepared(db, st, st == ST_RESULT ? name : NULL, values, NULL, NULL);
    free(text);
    return rc;
}

enum ct_stored ct_db_reject(struct ct_db *db, const char *topic, const char *payload, size_t len,
                            const char *why)
{
    const char *values[3] = {topic, payload, why};
    const int lengths[3] = {0, (int)len, 0}, formats[3] = {0, 1, 0}; /* the payload as bytes */

    return exec_prepared(db, ST_REJECT, NULL, values, lengths, formats);
}

/* A batch is one pipeline (libpq's pipeline mode): BEGIN, its statements,
 * the journal's mark and COMMIT go out without waiting for one another, and
 * one synchronisation reads every outcome. A round trip a message cost the
 * drain as much as PostgreSQL's work on it (issue 27). */
enum ct_stored ct_db_batch_begin(struct ct_db *db)
{
    if (!usable(db))
        return CT_DB_DOWN;
    if (!PQenterPipelineMode(db->pg) ||
        !PQsendQueryParams(db->pg, "BEGIN", 0, NULL, NULL, NULL, NULL, 0)) {
        note(db, "batch");
        drop(db);
        return CT_DB_DOWN;
    }
    db->piped = 1;
    db->npend = 0;
    db->batch_id = db->next_id;
    return CT_STORED;
}

void ct_db_batch_abort(struct ct_db *db)
{
    if (db->pg == NULL)
        return;
    if (db->piped) {
        /* nothing was synchronised: the server has not run it; a fresh
         * connection is the simplest clean state */
        drop(db);
        return;
    }
    if (PQstatus(db->pg) == CONNECTION_OK)
        PQclear(PQexec(db->pg, "ROLLBACK"));
    forget_months(db, db->batch_id); /* the months the batch made are undone with it */
}

enum ct_stored ct_db_batch_end(struct ct_db *db, const char *journal, uint64_t gen, uint64_t end,
                               unsigned *ret_repeats)
{
    char key[300], value[48], state[6] = "";
    const char *values[2] = {key, value};
    int i, n, failed_at = -1;
    PGresult *r;

    *ret_repeats = 0;
    if (!db->piped)
        return CT_DB_DOWN;
    snprintf(key, sizeof(key), "journal %s", journal);
    snprintf(value, sizeof(value), "%llu %llu", (unsigned long long)gen, (unsigned long long)end);
    if (!PQsendQueryParams(db->pg,
                           "INSERT INTO settings VALUES ($1, $2)"
                           " ON CONFLICT (key) DO UPDATE SET value = EXCLUDED.value",
                           2, NULL, values, NULL, NULL, 0) ||
        !PQsendQueryParams(db->pg, "COMMIT", 0, NULL, NULL, NULL, NULL, 0) ||
        !PQpipelineSync(db->pg)) {
        note(db, "batch");
        drop(db);
        return CT_DB_DOWN;
    }
    /* BEGIN, the statements, the mark, COMMIT: each its result and a NULL */
    n = 1 + db->npend + 2;
    for (i = 0; i < n; i++) {
        ExecStatusType st;

        r = PQgetResult(db->pg);
        if (r == NULL) {
            note(db, "batch");
            drop(db);
            return CT_DB_DOWN;
        }
        st = PQresultStatus(r);
        if (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK) {
            if (i >= 1 && i <= db->npend && db->pend[i - 1] < ST_REJECT &&
                strcmp(PQcmdTuples(r), "0") == 0)
                ++*ret_repeats;
        } else if (st != PGRES_PIPELINE_ABORTED && failed_at < 0) {
            failed_at = i;
            store_failed(db, r, state);
        }
        PQclear(r);
        r = PQgetResult(db->pg); /* the NULL that ends each one's results */
        PQclear(r);
    }
    r = PQgetResult(db->pg);
    if (r == NULL || PQresultStatus(r) != PGRES_PIPELINE_SYNC) {
        PQclear(r);
        note(db, "batch");
        drop(db);
        return CT_DB_DOWN;
    }
    PQclear(r);
    db->piped = 0;
    if (!PQexitPipelineMode(db->pg)) {
        note(db, "batch");
        drop(db);
        return CT_DB_DOWN;
    }
    if (failed_at < 0)
        return CT_STORED;
    /* a statement of the batch failed: nothing of it is committed. A
     * message the database refuses (SQLSTATE classes 22, 23) would be
     * refused again: the caller takes the batch one at a time and rejects
     * it. Anything else is the database's state: the batch waits. */
    if (failed_at >= 1 && failed_at <= db->npend && PQstatus(db->pg) == CONNECTION_OK &&
        (strncmp(state, "22", 2) == 0 || strncmp(state, "23", 2) == 0)) {
        PQclear(PQexec(db->pg, "ROLLBACK"));
        forget_months(db, db->batch_id);
        return CT_REFUSED;
    }
    host_log(LOG_WARNING, "database: %s", db->err);
    drop(db);
    return CT_DB_DOWN;
}

int ct_db_journal_at(struct ct_db *db, const char *journal, uint64_t *ret_gen, uint64_t *ret_end)
{
    char key[300];
    const char *values[1] = {key};
    unsigned long long g, e;
    PGresult *r;
    int rc = 1;

    *ret_gen = *ret_end = 0;
    if (!usable(db))
        return -1;
    snprintf(key, sizeof(key), "journal %s", journal);
    r = PQexecParams(db->pg, "SELECT value FROM settings WHERE key = $1", 1, NULL, values, NULL,
                     NULL, 0);
    if (PQresultStatus(r) != PGRES_TUPLES_OK) {
        note(db, "journal");
        rc = -1;
    } else if (PQntuples(r) == 1 && sscanf(PQgetvalue(r, 0, 0), "%llu %llu", &g, &e) == 2) {
        *ret_gen = g;
        *ret_end = e;
        rc = 0;
    }
    PQclear(r);
    return rc;
}

/* The real gaps and the late arrivals of the last two days: what the
 * status topic says. The whole table's view (real_gaps) would scan every
 * result ever stored at each report. */
static const char report_gaps[] =
    "SELECT site, unit, prev + 1, seq - 1 FROM ("
    " SELECT site, unit, seq, received,"
    "  lag(seq) OVER (PARTITION BY site, unit ORDER BY seq) AS prev"
    " FROM results WHERE received > now() - interval '2 days') s"
    " WHERE seq - prev > 1 AND received < now() - make_interval(secs => $1::float8)"
    " ORDER BY site, unit, prev LIMIT 100";
static const char report_late[] =
    "SELECT site, unit, count(*) FROM results"
    " WHERE late AND received > now() - interval '2 days' GROUP BY site, unit ORDER BY 1, 2";

/* A report's rows, or NULL with db->err */
static PGresult *report_query(struct ct_db *db, const char *sql, int n, const char *const *values)
{
    PGresult *r = PQexecParams(db->pg, sql, n, NULL, values, NULL, NULL, 0);

    if (PQresultStatus(r) == PGRES_TUPLES_OK)
        return r;
    note(db, "report");
    PQclear(r);
    return NULL;
}

static int report_rows(struct ct_db *db, const char *sql, cJSON *arr, int gaps)
{
    char settle[16];
    const char *values[1] = {settle};
    PGresult *r;
    int i;

    snprintf(settle, sizeof(settle), "%d", db->settle_s);
    if ((r = report_query(db, sql, gaps ? 1 : 0, gaps ? values : NULL)) == NULL)
        return -1;
    for (i = 0; i < PQntuples(r); i++) {
        cJSON *o = cJSON_CreateObject();

        cJSON_AddStringToObject(o, "site", PQgetvalue(r, i, 0));
        cJSON_AddStringToObject(o, "unit", PQgetvalue(r, i, 1));
        if (gaps) {
            cJSON_AddRawToObject(o, "first_missing", PQgetvalue(r, i, 2));
            cJSON_AddRawToObject(o, "last_missing", PQgetvalue(r, i, 3));
        } else {
            cJSON_AddRawToObject(o, "late", PQgetvalue(r, i, 2));
        }
        cJSON_AddItemToArray(arr, o);
    }
    PQclear(r);
    return 0;
}

/* A gateway's state as the last report saw it, and a log line when it
 * changed: the operator hears of a dead gateway without a query. */
static void tell_change(struct ct_db *db, const char *site, const char *gw, const char *state,
                        const char *last_seen)
{
    char key[sizeof(db->seen[0].key)];
    int i;

    snprintf(key, sizeof(key), "%s/%s", site, gw);
    for (i = 0; i < db->nseen && strcmp(db->seen[i].key, key) != 0; i++)
        ;
    if (i < db->nseen && strcmp(db->seen[i].state, state) == 0)
        return;
    if (i == db->nseen) {
        if (db->nseen == (int)(sizeof(db->seen) / sizeof(db->seen[0])))
            return; /* the status topic still says it */
        db->nseen++;
        snprintf(db->seen[i].key, sizeof(db->seen[i].key), "%s", key);
        /* at the start, or a gateway new to it: only what needs a look */
        if (strcmp(state, "online") != 0)
            host_log(LOG_WARNING, "gateway %s of site %s: %s (last heard %s)", gw, site, state,
                     last_seen[0] ? last_seen : "never");
    } else {
        host_log(strcmp(state, "online") == 0 ? LOG_NOTICE : LOG_WARNING,
                 "gateway %s of site %s: %s (was %s; last heard %s)", gw, site, state,
                 db->seen[i].state, last_seen[0] ? last_seen : "never");
    }
    snprintf(db->seen[i].state, sizeof(db->seen[i].state), "%s", state);
}

static int report_gateways(struct ct_db *db, cJSON *arr)
{
    PGresult *r = report_query(db,
                               "SELECT site, gateway, state, coalesce(to_char(last_seen AT TIME"
                               " ZONE 'UTC', 'YYYY-MM-DD\"T\"HH24:MI:SS.MS\"Z\"'), '')"
                               " FROM gateway_health ORDER BY 1, 2 LIMIT 1000",
                               0, NULL);
    int i;

    if (r == NULL)
        return -1;
    for (i = 0; i < PQntuples(r); i++) {
        cJSON *o = cJSON_CreateObject();

        cJSON_AddStringToObject(o, "site", PQgetvalue(r, i, 0));
        cJSON_AddStringToObject(o, "gateway", PQgetvalue(r, i, 1));
        cJSON_AddStringToObject(o, "state", PQgetvalue(r, i, 2));
        if (PQgetvalue(r, i, 3)[0])
            cJSON_AddStringToObject(o, "last_seen", PQgetvalue(r, i, 3));
        else
            cJSON_AddNullToObject(o, "last_seen");
        cJSON_AddItemToArray(arr, o);
        tell_change(db, PQgetvalue(r, i, 0), PQgetvalue(r, i, 1), PQgetvalue(r, i, 2),
                    PQgetvalue(r, i, 3));
    }
    PQclear(r);
    return 0;
}

/* The rollups brought up to date: every hour (of every unit) with a result
 * received since the last time, less ROLLUP_SLACK, recomputed from its
 * results. A result is stored by a transaction that started at its
 * received (now()) and commits before ROLLUP_SLACK is out (statement_timeout,
 * ct_db_open), so each is in a recomputation after its commit: the rollups
 * are their results' exactly, at most one period late. Recomputed, not
 * added to: a repeat, a second ingest or a second pass changes nothing. One
 * ingest at a time (a try of an advisory lock: the others skip). */
#define ROLLUP_SLACK "10 minutes"

/* After a rollup pass, in a transaction of its own (a month dropped locks
 * the results whole until it commits): the next two months made ahead, and
 * what is past keep_months or payload_months gone (smamid_retain), said in
 * the log. */
static int retain(struct ct_db *db)
{
    PGresult *r;
    int ok;

    if (run(db, "BEGIN") != 0)
        return -1;
    if (run(db, "SET LOCAL statement_timeout = 0") != 0) {
        run(db, "ROLLBACK");
        return -1;
    }
    r = PQexec(db->pg, "SELECT smamid_month(now() + interval '31 days'),"
                       " smamid_month(now() + interval '62 days'), smamid_retain()");
    ok = PQresultStatus(r) == PGRES_TUPLES_OK && PQntuples(r) == 1;
    if (!ok)
        note(db, "retention");
    else if (PQgetvalue(r, 0, 2)[0] != '\0')
        host_log(LOG_NOTICE, "retention:%s", PQgetvalue(r, 0, 2));
    PQclear(r);
    if (!ok || run(db, "COMMIT") != 0) {
        run(db, "ROLLBACK");
        return -1;
    }
    return 0;
}

long ct_db_rollup(struct ct_db *db)
{
    static const char sql[] =
        /* the hours by the index on received; each hour's results by a range
         * of (site, unit, time), one hour at a time whatever the planner
         * thinks of the join (a hash of 10 000 hours against every row took
         * 83 s for a year of one unit) */
        "INSERT INTO results_hourly SELECT h.site, h.unit, h.hour, a.*"
        " FROM (SELECT DISTINCT site, unit, date_trunc('hour', time, 'UTC') AS hour"
        "  FROM results WHERE received >= $1::timestamptz - interval '" ROLLUP_SLACK "') h,"
        " LATERAL (SELECT" ROLLUP_AGG " FROM results r WHERE r.site = h.site AND r.unit = h.unit"
        "  AND r.time >= h.hour AND r.time < h.hour + interval '1 hour') a"
        " WHERE a.n > 0" ROLLUP_UPSERT;
    PGresult *r;
    long hours = -1;

    /* the stores' 60 s bound is not the pass's: after an outage it may
     * have a day of a site's hours to do */
    if (!usable(db) || run(db, "BEGIN") != 0)
        return -1;
    if (run(db, "SET LOCAL statement_timeout = 0") != 0) {
        run(db, "ROLLBACK");
        return -1;
    }
    r = PQexec(db->pg, "SELECT pg_try_advisory_xact_lock(580121)");
    if (PQresultStatus(r) != PGRES_TUPLES_OK || strcmp(PQgetvalue(r, 0, 0), "t") != 0) {
        PQclear(r);
        run(db, "ROLLBACK");
        return 0; /* another ingest's turn */
    }
    PQclear(r);
    /* the last pass's time as a value the planner sees: behind a subquery
     * it planned for a third of the table and read all of it, each pass
     * (10 million rows: PostgreSQL's CPU per result doubled) */
    r = PQexec(db->pg, "SELECT value FROM settings WHERE key = 'rollup_at'");
    if (PQresultStatus(r) == PGRES_TUPLES_OK && PQntuples(r) == 1) {
        const char *at = PQgetvalue(r, 0, 0);
        PGresult *w = PQexecParams(db->pg, sql, 1, NULL, &at, NULL, NULL, 0);

        if (PQresultStatus(w) == PGRES_COMMAND_OK)
            hours = strtol(PQcmdTuples(w), NULL, 10);
        else
            snprintf(db->err, sizeof(db->err), "%s", PQerrorMessage(db->pg));
        PQclear(w);
    } else {
        snprintf(db->err, sizeof(db->err), "rollups: no rollup_at in settings: %s",
                 PQerrorMessage(db->pg));
    }
    PQclear(r);
    if (hours < 0 ||
        run(db, "UPDATE settings SET value = now()::text WHERE key = 'rollup_at'") != 0 ||
        run(db, "COMMIT") != 0) {
        run(db, "ROLLBACK");
        return -1;
    }
    return retain(db) == 0 ? hours : -1;
}

int ct_db_report(struct ct_db *db, cJSON *o)
{
    if (!usable(db) ||
        report_rows(db, report_gaps, cJSON_AddArrayToObject(o, "real_gaps"), 1) != 0 ||
        report_rows(db, report_late, cJSON_AddArrayToObject(o, "late_2d"), 0) != 0 ||
        report_gateways(db, cJSON_AddArrayToObject(o, "gateways")) != 0) {
        cJSON_DeleteItemFromObject(o, "gateways");
        cJSON_DeleteItemFromObject(o, "real_gaps");
        cJSON_DeleteItemFromObject(o, "late_2d");
        cJSON_AddStringToObject(o, "database", "down");
        return -1;
    }
    cJSON_AddStringToObject(o, "database", "up");
    return 0;
}

void ct_conninfo_shown(const char *conninfo, char *buf, size_t n)
{
    PQconninfoOption *opts = PQconninfoParse(conninfo, NULL), *o;
    size_t len = 0;

    if (opts == NULL) {
        snprintf(buf, n, "%s", conninfo);
        return;
    }
    buf[0] = '\0';
    for (o = opts; o->keyword != NULL && len < n; o++) {
        if (o->val == NULL || o->val[0] == '\0' || strcmp(o->keyword, "password") == 0)
            continue;
        len += (size_t)snprintf(buf + len, n - len, "%s%s=%s", len ? " " : "", o->keyword, o->val);
    }
    PQconninfoFree(opts);
}

/* numbers as text PostgreSQL reads back to the same double, or NULL */
static const char *dtext(char *buf, size_t n, int have, double v)
{
    if (!have)
        return NULL;
    snprintf(buf, n, "%.17g", v);
    return buf;
}

int ct_db_places(struct ct_db *db, const struct ct_config *c)
{
    static const char ins[] =
        "INSERT INTO unit_place (site, unit, lat_deg, lon_deg, east_m, north_m, elevation_m,"
        " azimuth_deg, lever_m, chain, depth_m) VALUES ($1, $2, $3::float8, $4::float8,"
        " $5::float8, $6::float8, $7::float8, $8::float8, $9::float8, $10, $11::float8)";
    int i, ok;

    if (!usable(db))
        return -1;
    ok = run(db, "BEGIN") == 0 && run(db, "SELECT pg_advisory_xact_lock(580121)") == 0;
    /* the sites this configuration names are its own: their rows are replaced */
    for (i = 0; ok && i < c->nsites; i++) {
        const char *v[1] = {c->site[i].name};
        PGresult *r = PQexecParams(db->pg, "DELETE FROM unit_place WHERE site = $1", 1, NULL, v,
                                   NULL, NULL, 0);

        ok = PQresultStatus(r) == PGRES_COMMAND_OK;
        PQclear(r);
    }
    for (i = 0; ok && i < c->nplaces; i++) {
        const struct ct_place *p = &c->place[i];
        char b[8][32];
        const char *v[11] = {p->site,
                             p->unit,
                             dtext(b[0], sizeof(b[0]), p->have_latlon, p->lat_deg),
                             dtext(b[1], sizeof(b[1]), p->have_latlon, p->lon_deg),
                             dtext(b[2], sizeof(b[2]), p->have_grid, p->east_m),
                             dtext(b[3], sizeof(b[3]), p->have_grid, p->north_m),
                             dtext(b[4], sizeof(b[4]), p->have_elevation, p->elevation_m),
                             dtext(b[5], sizeof(b[5]), p->have_azimuth, p->azimuth_deg),
                             dtext(b[6], sizeof(b[6]), p->lever_m > 0, p->lever_m),
                             p->chain[0] != '\0' ? p->chain : NULL,
                             dtext(b[7], sizeof(b[7]), p->depth_m >= 0, p->depth_m)};
        PGresult *r = PQexecParams(db->pg, ins, 11, NULL, v, NULL, NULL, 0);

        ok = PQresultStatus(r) == PGRES_COMMAND_OK;
        PQclear(r);
    }
    if (ok && run(db, "COMMIT") == 0)
        return 0;
    note(db, "unit places");
    run(db, "ROLLBACK");
    return -1;
}
