# SPDX-License-Identifier: MIT
"""smamid-centre end to end: a real Mosquitto, three gateways (three sites) with
simulated units on pseudo-terminal buses, a real PostgreSQL started here
(initdb, pg_ctl), and two ingests sharing one MQTT subscription. Through a
SIGKILL of an ingest, a minute without the broker and a PostgreSQL restart,
the database must hold every result exactly once, with no gap.

usage: test_centre_e2e.py BUILD_DIR [unittest args, e.g. Chaos]"""

import json
from html.parser import HTMLParser
import re
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from system import FreezingProxy, System, free_port, make_ca  # noqa: E402

BUILD = sys.argv.pop(1) if len(sys.argv) > 1 else "build/host"
STILL3 = "".join(f"\n[unit {a}]\nnoise_mg = 1\nstart = 5 0\n" for a in (1, 2, 3))
# docs/centre.md's settings that keep a centre's data (System's broker has persistence)
KEEP = ("autosave_interval 60\npersistent_client_expiration 14d\n"
        "max_queued_messages 2500000\nmax_queued_bytes 0\n")


class Postgres:
    """A PostgreSQL of its own (scripts/pg-scratch: a data directory and a
    socket in a temporary directory, no TCP, the database smamid)."""

    SCRATCH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts",
                           "pg-scratch")

    def __init__(self):
        # no server installed: pg-scratch says so and the test fails (never skips)
        self.dir = tempfile.mkdtemp(prefix="smamid-pg.")
        self.port = free_port()
        self.start()

    def start(self):
        subprocess.run(["sh", self.SCRATCH, "start", self.dir, str(self.port)], check=True,
                       stdout=subprocess.DEVNULL)

    def stop(self):
        subprocess.run(["sh", self.SCRATCH, "stop", self.dir], check=True)

    def conninfo(self):
        return f"host={self.dir} port={self.port} user=postgres dbname=smamid"

    def psql(self, sql, db="smamid"):
        """The rows of a query, each a list of its columns' text."""
        out = subprocess.run(["psql", "-h", self.dir, "-p", str(self.port), "-U", "postgres",
                              "-d", db, "-At", "-F", "|", "-v", "ON_ERROR_STOP=1", "-c", sql],
                             check=True, capture_output=True, text=True).stdout
        return [line.split("|") for line in out.splitlines() if line]

    def close(self):
        self.stop()
        if os.environ.get("SMAMID_KEEP_E2E"):
            print("kept", self.dir)
        else:
            shutil.rmtree(self.dir, ignore_errors=True)


class Centre:
    """smamid-centre processes against one System's broker and one Postgres."""

    def __init__(self, sysm, pg):
        self.sysm, self.pg = sysm, pg

    def write_config(self, name, share_group="ingest", settle_s=5, status_interval_s=60,
                     stale_s=300, rollup_interval_s=1, journal="yes", centre=""):
        path = self.sysm.path(f"{name}.ini")
        with open(path, "w") as f:
            f.write(f"[centre]\nid = {name}\nstatus_interval_s = {status_interval_s}\n"
                    f"stale_s = {stale_s}\nrollup_interval_s = {rollup_interval_s}\n"
                    f"journal = {journal}\n{centre}"
                    f"[mqtt]\nuri = tcp://127.0.0.1:{self.sysm.port}\n"                    + (f"share_group = {share_group}\n" if share_group else "") +
                    "keepalive_s = 5\n"
                    f"state_dir = {self.sysm.path(name + '-state')}\n"
                    f"[database]\nconninfo = {self.pg.conninfo()}\n"
                    f"[gaps]\nsettle_s = {settle_s}\n")
        return path

    def start(self, name, **kw):
        path = self.write_config(name, **kw)
        self.sysm._spawn(name, [os.path.join(BUILD, "bin", "smamid-centre"), "-c", path],
                         f"{name}.log")

    def start_subscribed(self, name, **kw):
        """An ingest with a subscription of its own, once the broker has it: what is
        published from then on is its."""
        self.start(name, share_group="", **kw)
        self.sysm.wait_for(lambda: "subscribed to smamid/v1/#" in self.sysm.log(f"{name}.log"),
                           30, "the ingest's subscription")


def seq_counts(pg):
    """Per (site, unit): (rows, lowest seq, highest seq)."""
    return {(r[0], r[1]): (int(r[2]), int(r[3]), int(r[4])) for r in pg.psql(
        "SELECT site, unit, count(*), min(seq), max(seq) FROM results GROUP BY site, unit")}


def assert_every_result_once(test, sysm, pg, units, least):
    """Every result of each of the units (site, unit) from seq 1 to the last one
    sysm's subscriber saw published, in the database once, with no gap."""
    def last_published():
        last = {}
        for m in sysm.tilts():
            key = (m["site"], m["unit"])
            last[key] = max(last.get(key, 0), m["seq"])
        return last

    def complete():
        # the database whole, and the subscriber's file caught up with it
        c, last = seq_counts(pg), last_published()
        return len(c) == units and all(lo == 1 and n == hi and last.get(k) == hi
                                       for k, (n, lo, hi) in c.items())
    try:
        sysm.wait_for(complete, 120, "every result in the database and at the subscriber")
    except AssertionError:
        for key, v in sorted(seq_counts(pg).items()):
            print(key, v, "published up to", last_published().get(key))
        print(pg.psql("SELECT * FROM gaps"))
        raise
    published = last_published()
    for key, (n, lo, hi) in sorted(seq_counts(pg).items()):
        print(f"{key[0]}/{key[1]}: {n} results, seq {lo}..{hi} (published up to "
              f"{published.get(key)})")
        test.assertEqual(hi, published[key], f"{key}: the last result missing")
        test.assertGreater(n, least)
    # exactly once: the key makes a repeat a no-op, and none slipped past it
    test.assertEqual(pg.psql("SELECT count(*) FROM (SELECT site, unit, seq FROM results"
                             " GROUP BY 1, 2, 3 HAVING count(*) > 1) d"), [["0"]])
    test.assertEqual(pg.psql("SELECT count(*) FROM gaps"), [["0"]])


def close_all(systems, pg, ingests=("c1", "c2")):
    for n in ingests:
        systems[0].stop(n)
    for s in systems:
        s.close()
    if pg is not None:
        pg.close()


def assert_rollups_exact(test, pg, sysm=None):
    """The hourly rollups (results_hourly, brought up to date by an ingest
    every rollup_interval_s) against the results they sum, recomputed from the
    rows: every hour of every unit, the same count and seq range exactly, the
    extremes exactly, the sums to float8 (added in another order); the daily
    view is the hours merged. Once a pass has begun a second after the last
    result was received (it was committed by then): a result a pass missed, or
    one counted twice, would show. Without sysm, at once (no ingest runs)."""
    if sysm is not None:
        sysm.wait_for(lambda: pg.psql(
            "SELECT (SELECT value::timestamptz FROM settings WHERE key = 'rollup_at')"
            " > max(received) + interval '1 second' FROM results") == [["t"]], 60,
            "a rollup pass after the last result")
    q = ("SELECT count(*) FROM (SELECT r.site, r.unit, date_trunc('hour', r.time, 'UTC') AS hour,"
         " count(*) AS n, min(seq) AS lo, max(seq) AS hi, count(change_gon) AS cn,"
         " coalesce(sum(change_gon), 0) AS cs, min(change_gon) AS cmin, max(angle_gon) AS amax,"
         " coalesce(sum(angle_gon), 0) AS asum, min(angle_gon - 2 * sigma_gon) AS alo,"
         " count(temperature_c) AS tn, coalesce(sum(temperature_c), 0) AS ts"
         " FROM results r GROUP BY 1, 2, 3) a FULL JOIN results_hourly h"
         " ON (h.site, h.unit, h.hour) = (a.site, a.unit, a.hour)"
         " WHERE h.n IS DISTINCT FROM a.n OR h.seq_min IS DISTINCT FROM a.lo"
         " OR h.seq_max IS DISTINCT FROM a.hi OR h.change_n IS DISTINCT FROM a.cn"
         " OR abs(h.change_sum - a.cs) > 1e-9 * (1 + abs(a.cs))"
         " OR h.change_min IS DISTINCT FROM a.cmin OR h.angle_max IS DISTINCT FROM a.amax"
         " OR abs(h.angle_sum - a.asum) > 1e-9 * (1 + abs(a.asum))"
         " OR abs(h.angle_lo - a.alo) > 1e-9 * (1 + abs(a.alo))"
         " OR h.temperature_n IS DISTINCT FROM a.tn"
         " OR abs(h.temperature_sum - a.ts) > 1e-9 * (1 + abs(a.ts))")
    test.assertEqual(pg.psql(q), [["0"]], "hours whose rollup is not their results'")
    hours = int(pg.psql("SELECT count(*) FROM results_hourly")[0][0])
    test.assertGreater(hours, 0)
    test.assertEqual(pg.psql("SELECT sum(n) FROM rollup_daily"),
                     pg.psql("SELECT count(*) FROM results"))
    print(f"rollups: {hours} hours, each its results' exactly")


class Chaos(unittest.TestCase):
    """Three gateways on one broker, two ingests on one shared subscription;
    one ingest killed, the broker stopped (frozen, SIGSTOP) for a minute,
    PostgreSQL restarted: every result once, no real gap. (A broker restart
    is Restart's: Mosquitto 2.0 does not keep shared subscriptions over one,
    docs/centre.md.)"""

    SITES = ("site1", "site2", "site3")

    def test_everything_once_through_failures(self):
        units = [("A", 1, []), ("B", 2, []), ("C", 3, [])]
        first = System(BUILD, STILL3, units, factor=4, poll_interval=0.1, broker_extra=KEEP,
                       site=self.SITES[0])
        # the other sites' gateways publish to the first one's broker
        systems = [first] + [System(BUILD, STILL3, units, factor=4, poll_interval=0.1,
                                    site=site, mqtt_uri=f"tcp://127.0.0.1:{first.port}")
                             for site in self.SITES[1:]]
        pg = None
        try:
            pg = Postgres()
            centre = Centre(first, pg)
            first.start_broker()
            first.start_subscriber()
            # the centre's sessions first: what is published before a session
            # exists is not kept for it (a centre subscribes once, for good)
            centre.start("c1")
            centre.start("c2")
            # each ingest made its tables (under one lock) and took its share
            for n in ("c1", "c2"):
                first.wait_for(lambda: "subscribed to $share/ingest/smamid/v1/#" in
                               first.log(f"{n}.log"), 30, f"{n}'s subscription")
            for s in systems:
                s.start_line()
                s.start_units()
                s.wait_for(lambda: "unit(s) on" in s.log("sim.log"), 20, "the units")
                s.start_gateway()
            first.wait_for(lambda: len(seq_counts(pg)) == 9 and
                           sum(n for n, _, _ in seq_counts(pg).values()) > 120, 60,
                           "the first results of every unit in the database")

            first.stop("c1", signal.SIGKILL)  # mid-stream, no goodbye
            time.sleep(3)
            centre.start("c1")
            time.sleep(3)
            # the broker stops answering for a minute (a hung host, a cut
            # link): every client's keepalive runs out, the gateways keep their
            # results, the sessions stay
            first.procs["broker"].send_signal(signal.SIGSTOP)
            time.sleep(60)
            first.procs["broker"].send_signal(signal.SIGCONT)
            time.sleep(3)
            pg.stop()  # the ingests find the database gone: messages wait
            time.sleep(5)
            pg.start()
            time.sleep(5)
            for s in systems:
                s.stop("sim")  # no more windows: everything drains
            for s in systems:
                s.wait_for(lambda: s.outbox_count() == 0, 120, "a gateway's outbox to drain")

            # the first broker's subscriber sees every site
            assert_every_result_once(self, first, pg, 9, 100)
            self.assertEqual(pg.psql("SELECT count(*) FROM rejected"), [["0"]])
            # the live results went first after the outage: the backlog came late
            late = int(pg.psql("SELECT count(*) FROM results WHERE late")[0][0])
            print(f"late arrivals (the backlog behind live results): {late}")
            # the statuses and the gateways' own, newest kept
            self.assertEqual(len(pg.psql("SELECT unit, status FROM unit_status")), 9)
            # each state's own time as a timestamptz, the message's time_ms
            for table in ("unit_status", "gateway_status"):
                self.assertEqual(pg.psql(f"SELECT count(*) FROM {table} WHERE time IS NULL OR "
                                         "time <> to_timestamp(time_ms / 1000.0)"), [["0"]], table)
            self.assertEqual(pg.psql("SELECT site, gateway FROM gateway_status ORDER BY site"),
                             [[site, "gw1"] for site in self.SITES])
            for n in ("c1", "c2"):
                self.assertEqual(first.stop(n), 0, n)
            # the database's outage was met, not missed: messages waited for it
            waits = sum(int(ln.rsplit("database waits ", 1)[1]) for n in ("c1", "c2")
                        for ln in first.log(f"{n}.log").splitlines() if "stopping:" in ln)
            print(f"messages held while the database was away: {waits}")
            self.assertGreater(waits, 0)
            # the counts: sent (the last seq of each unit: every one from 1), stored, the
            # repeats the key absorbed (the ingests that stopped cleanly say theirs), gaps
            sent = sum(max(m["seq"] for m in first.tilts() if (m["site"], m["unit"]) == k)
                       for k in seq_counts(pg))
            stored = int(pg.psql("SELECT count(*) FROM results")[0][0])
            repeats = sum(int(ln.split("repeats ", 1)[1].split(",", 1)[0]) for n in ("c1", "c2")
                          for ln in first.log(f"{n}.log").splitlines() if "stopping:" in ln)
            gaps = int(pg.psql("SELECT count(*) FROM gaps")[0][0])
            print(f"results sent {sent}, stored {stored}, repeats absorbed {repeats}, "
                  f"gaps {gaps}, real gaps "
                  f"{int(pg.psql('SELECT count(*) FROM real_gaps')[0][0])}")
            self.assertEqual((stored, gaps), (sent, 0))
            assert_rollups_exact(self, pg, first)
        finally:
            close_all(systems, pg)


class Restart(unittest.TestCase):
    """The broker restarted (persistence on) while an ingest with a plain
    persistent subscription is killed and started again: every result once."""

    def test_broker_restart_loses_nothing(self):
        sysm = System(BUILD, STILL3, [("A", 1, []), ("B", 2, []), ("C", 3, [])], factor=4,
                      poll_interval=0.1, broker_extra=KEEP)
        pg = None
        try:
            pg = Postgres()
            centre = Centre(sysm, pg)
            sysm.start_broker()
            sysm.start_subscriber()
            centre.start_subscribed("c1")
            sysm.start_line()
            sysm.start_units()
            sysm.wait_for(lambda: "unit(s) on" in sysm.log("sim.log"), 20, "the units")
            sysm.start_gateway()
            sysm.wait_for(lambda: sum(n for n, _, _ in seq_counts(pg).values()) > 60, 60,
                          "the first results in the database")
            sysm.stop("c1", signal.SIGKILL)
            time.sleep(3)
            sysm.stop("broker")  # saves the sessions and their queues
            time.sleep(20)
            sysm.start_broker()
            time.sleep(3)
            centre.start("c1", share_group="")
            time.sleep(5)
            sysm.stop("sim")
            sysm.wait_for(lambda: sysm.outbox_count() == 0, 120, "the gateway's outbox to drain")

            assert_every_result_once(self, sysm, pg, 3, 50)
            self.assertEqual(sysm.stop("c1"), 0)
        finally:
            close_all([sysm], pg)


def journal_tear(path):
    """A crash in the middle of an append: after the journal's last whole record
    (docs/centre.md: a length, a CRC-32, the body; zeros after the last), a
    record's length and part of its body, as a kill between the write and its
    sync leaves it. Returns the offset where the records end."""
    with open(path, "r+b") as f:
        data = f.read()
        off = 16
        while off + 8 <= len(data):
            length = int.from_bytes(data[off:off + 4], "little")
            if length == 0:
                break
            off += 8 + length
        f.seek(off)
        f.write((900).to_bytes(4, "little") + b"\x12\x34\x56\x78" + b"{\"schema\": \"smamid/v1/ti")
    return off


class Journal(unittest.TestCase):
    """What the ingest acknowledged while PostgreSQL was away is in its journal
    alone: the ingest killed then (SIGKILL), a torn record left at the journal's
    end as a crash mid-append would, PostgreSQL back, the ingest started again:
    it cuts the torn record off, takes the journal first, and the database
    holds every result once. The same with journal = no holds the messages at
    the broker instead: every result once too."""

    def run_case(self, journal):
        sysm = System(BUILD, STILL3, [("A", 1, []), ("B", 2, [])], factor=4, poll_interval=0.1,
                      broker_extra=KEEP)
        pg = None
        try:
            pg = Postgres()
            centre = Centre(sysm, pg)
            sysm.start_broker()
            sysm.start_subscriber()
            centre.start_subscribed("c1", journal=journal)
            sysm.start_line()
            sysm.start_units()
            sysm.wait_for(lambda: "unit(s) on" in sysm.log("sim.log"), 20, "the units")
            sysm.start_gateway()
            sysm.wait_for(lambda: sum(n for n, _, _ in seq_counts(pg).values()) > 40, 60,
                          "the first results in the database")
            stored_before = sum(n for n, _, _ in seq_counts(pg).values())
            pg.stop()
            # results go on arriving: with the journal they are acknowledged
            # into it; without, they wait at the broker
            time.sleep(8)
            sysm.stop("c1", signal.SIGKILL)
            path = os.path.join(sysm.path("c1-state"), "journal-smamid-centre-c1")
            if journal == "yes":
                journal_tear(path)
            pg.start()
            centre.start("c1", share_group="", journal=journal)
            time.sleep(5)
            sysm.stop("sim")
            sysm.wait_for(lambda: sysm.outbox_count() == 0, 120, "the gateway's outbox to drain")
            assert_every_result_once(self, sysm, pg, 2, 40)
            log = sysm.log("c1.log")
            if journal == "yes":
                taken = [ln for ln in log.splitlines() if "not yet in the database" in ln]
                print("after the kill:", [ln for ln in log.splitlines() if "journal" in ln])
                self.assertEqual(len(taken), 1, log)
                held = int(taken[0].split(": ")[-1].split(" bytes")[0])
                # 8 s of results of two units at 4x, about 1 kB each, were
                # acknowledged into the journal alone
                self.assertGreater(held, 10 * 900)
                self.assertIn("cut back from", log)
            else:
                self.assertFalse(os.path.exists(path))
            total = sum(n for n, _, _ in seq_counts(pg).values())
            print(f"results: {stored_before} before PostgreSQL stopped, {total} in all")
            self.assertEqual(pg.psql("SELECT count(*) FROM rejected"), [["0"]])
            self.assertEqual(sysm.stop("c1"), 0)
        finally:
            close_all([sysm], pg)

    def test_acknowledged_into_the_journal_then_killed(self):
        self.run_case("yes")

    def test_without_the_journal(self):
        self.run_case("no")


class Rejects(unittest.TestCase):
    """A message that breaks the schema's rules is kept apart, with the reason,
    and the ingest goes on."""

    def test_bad_messages_kept_apart(self):
        sysm = System(BUILD, STILL3, [("A", 1, [])], factor=4, poll_interval=0.1)
        pg = None
        try:
            pg = Postgres()
            centre = Centre(sysm, pg)
            sysm.start_broker()
            centre.start_subscribed("c1")
            good = ('{"schema":"smamid/v1/unit-status","site":"s","unit":"U","gateway":"g",'
                    '"bus":"b","address":1,"status":"online","reason":"","time_ms":1,'
                    '"time":"x","counters":{}}')
            bad = [
                ("smamid/v1/s/U/tilt", '{"schema":"smamid/v1/tilt"'),  # cut
                ("smamid/v1/s/U/tilt", '{"schema":"smamid/v1/tilt","site":"s","unit":"U",'
                 '"time_ms":1,"seq":0}'),  # seq 0
                ("smamid/v1/s/U/status", good.replace('"site":"s"', '"site":"t"')),
            ]
            for topic, payload in bad + [("smamid/v1/s/U/status", good)]:
                subprocess.run(["mosquitto_pub", "-h", "127.0.0.1", "-p", str(sysm.port),
                                "-q", "1", "-t", topic, "-m", payload], check=True)
            sysm.wait_for(lambda: pg.psql("SELECT count(*) FROM unit_status") == [["1"]], 20,
                          "the good status")
            sysm.wait_for(lambda: pg.psql("SELECT count(*) FROM rejected") == [["3"]], 20,
                          "the three rejects")
            reasons = [r[0] for r in pg.psql("SELECT reason FROM rejected ORDER BY id")]
            print("reasons:", reasons)
            self.assertEqual(reasons[0], "not a JSON object")
            self.assertTrue(reasons[1].startswith("seq:"), reasons[1])
            self.assertTrue(reasons[2].startswith("site:"), reasons[2])
            self.assertEqual(sysm.stop("c1"), 0)
        finally:
            close_all([sysm], pg)


class Config(unittest.TestCase):
    """A wrong line is named by file and line, and nothing starts; --check-config
    checks the file and the database."""

    def test_errors_name_the_line_and_check_config(self):
        exe = os.path.join(BUILD, "bin", "smamid-centre")
        d = tempfile.mkdtemp(prefix="smamid-centre-cfg.")
        pg = None
        try:
            cases = [
                ("[mqtt]\nuri = http://x:80\n", ":2: [mqtt] uri = http://x:80: tcp://, mqtt://, "
                 "ssl:// or mqtts://HOST:PORT"),
                ("[mqtt]\nuri = ssl://x:8883\n", ": [mqtt] uri ssl://x:8883 needs ca_file to "
                 "verify the broker"),
                ("[mqtt]\nusername = c1\npassword = secret\n", ":3: [mqtt] password: not in the "
                 "config file; use password_file"),
                ("[mqtt]\nca_file = /etc/ssl/certs/ca-certificates.crt\n", ":2: [mqtt] ca_file "
                 "with uri tcp://127.0.0.1:1883: that link is not encrypted"),
                ("[centre]\nid = c1\nlog_level = loud\n", ":3: [centre] log_level = loud: error, "
                 "warning, notice, info or debug"),
                ("[gaps]\nsettle_s = 0\n", ":2: [gaps] settle_s = 0: an integer 1..604800"),
                ("[mqtt]\ntopic = other/#\n", ":2: [mqtt] topic = other/#: a filter under"),
                ("[mqtt]\nshare_group = a/b\n", ":2: [mqtt] share_group = a/b: empty (no shared "
                 "subscription) or up to 63 letters"),
                # a key twice: refused, not "the last wins"
                ("[mqtt]\nkeepalive_s = 10\nkeepalive_s = 20\n", ":3: [mqtt] keepalive_s given a "
                 "second time (first on line 2)"),
                ("[database]\nconninfo_x = 1\n", ":2: [database] unknown key"),
                ("[mqtt]\nuser = c1\n", ":2: [mqtt] unknown key \"user\" (uri, client_id, "
                 "share_group, topic, keepalive_s, state_dir, ca_file, cert_file, key_file, "
                 "username, password_file, allow_insecure_credentials)"),
                ("[broker]\nhost = x\n", ":2: [broker]: unknown section"),
                # whom it believes (docs/centre.md, Whom the centre believes)
                ("[site a b]\ngateways = gw1\n", ":2: [site a b]: a site's name is 1..63 "
                 "letters"),
                ("[site s1]\ngateway = gw1\n", ":2: [site s1] gateway: unknown key (gateways)"),
                ("[site s1]\ngateways = gw1 g/2\n", ":2: [site s1] gateways = gw1 g/2: \"g/2\" "
                 "is not a gateway id"),
                ("[site s1]\ngateways = gw1\n[site s2]\ngateways = gw2\n[site s1]\n"
                 "gateways = gw3\n", ":6: [site s1] given a second time (first on line 2)"),
                ("[centre]\nmax_ahead_s = 0\n", ":2: [centre] max_ahead_s = 0: an integer "
                 "1..86400"),
                # where the units are (docs/centre.md, Where the units are)
                ("[unit s1]\nlever_m = 2\n", ":2: [unit s1]: [unit SITE/UNIT]"),
                ("[site s]\ngateways = g\n[unit s/U]\nlever = 2\n", ":4: [unit s/U] lever: "
                 "unknown key (position, grid, azimuth_deg, lever_m, chain, depth_m)"),
                ("[site s]\ngateways = g\n[unit s/U]\nchain = B\nlever_m = 2\n",
                 ":4: [unit s/U]: chain and depth_m go together"),
                ("[unit t/U]\nlever_m = 2\n", ":2: [unit t/U]: no [site] section names its site"),
                ("[site s]\ngateways = g\n[unit s/U]\nposition = 95 10\n",
                 ":4: [unit s/U] position = 95 10: LATITUDE LONGITUDE [ELEVATION_M]"),
            ]
            for text, want in cases:
                path = os.path.join(d, "bad.ini")
                with open(path, "w") as f:
                    f.write(text)
                r = subprocess.run([exe, "-c", path, "--check-config"], capture_output=True,
                                   text=True)
                self.assertEqual(r.returncode, 2, text)
                self.assertIn(path + want, r.stderr, text)
            # a database that is not there: said, its password not; and share_group left
            # empty, as docs/centre.md says for one ingest, is no error of its own
            path = os.path.join(d, "nodb.ini")
            with open(path, "w") as f:
                f.write(f"[database]\nconninfo = host={d} port=1 dbname=x password=hunter2\n"
                        "[mqtt]\nshare_group =\n")
            r = subprocess.run([exe, "-c", path, "--check-config"], capture_output=True, text=True)
            self.assertEqual(r.returncode, 2)
            self.assertNotIn("share_group", r.stderr)
            self.assertIn(f"database (dbname=x host={d} port=1)", r.stderr)  # libpq's order
            self.assertNotIn("hunter2", r.stderr)
            # a password others may read, and one over plain TCP
            pw = os.path.join(d, "c1.pw")
            with open(pw, "w") as f:
                f.write("secret\n")
            os.chmod(pw, 0o644)
            path = os.path.join(d, "bad.ini")
            with open(path, "w") as f:
                f.write(f"[mqtt]\nusername = c1\npassword_file = {pw}\n")
            r = subprocess.run([exe, "-c", path, "--check-config"], capture_output=True, text=True)
            self.assertEqual(r.returncode, 2)
            self.assertIn(f"{path}:3: [mqtt] password_file = {pw}: readable by others (mode 0644)",
                          r.stderr)
            os.chmod(pw, 0o600)
            r = subprocess.run([exe, "-c", path, "--check-config"], capture_output=True, text=True)
            self.assertEqual(r.returncode, 2)
            self.assertIn(f"{path}:3: [mqtt] password_file over tcp://127.0.0.1:1883 would send "
                          "the password in clear", r.stderr)
            pg = Postgres()
            path = os.path.join(d, "good.ini")
            with open(path, "w") as f:
                f.write(f"[database]\nconninfo = {pg.conninfo()}\n")
            r = subprocess.run([exe, "-c", path, "--check-config"], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("valid: subscribes to smamid/v1/# as smamid-centre-centre", r.stdout)
            # the tables are there
            self.assertEqual(pg.psql("SELECT count(*) FROM results"), [["0"]])
            # the commented example is a valid configuration (its database aside)
            example = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..",
                                   "centre", "centre.ini")
            with open(example) as f:
                text = f.read().replace("conninfo = dbname=smamid", f"conninfo = {pg.conninfo()}")
            self.assertIn(pg.conninfo(), text)
            with open(path, "w") as f:
                f.write(text)
            r = subprocess.run([exe, "-c", path, "--check-config"], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("subscribes to $share/ingest/smamid/v1/# as smamid-centre-centre1",
                          r.stdout)
        finally:
            shutil.rmtree(d, ignore_errors=True)
            if pg is not None:
                pg.close()


def tilt(site, unit, seq):
    """A result as the gateway writes it (docs/schemas/tilt.schema.json)."""
    return json.dumps({
        "schema": "smamid/v1/tilt", "site": site, "gateway": "gw", "unit": unit,
        "time_ms": 1734567890000 + 1000 * seq, "time": "t", "seq": seq,
        "unit_window_seq": seq, "acc_g": {"x": 0.012, "y": -0.004, "z": 0.99993},
        "std_g": {"x": 0.0001, "y": 0.0001, "z": 0.0001}, "samples": 40,
        "temperature_c": 21.5, "method": "tri-axial",
        "angle": {"gon": 0.764, "deg": 0.6876, "sigma_gon": 0.0021}, "change": None,
        "quality": {"still": True, "saturated": False}})


class Gaps(unittest.TestCase):
    """A unit's results 1, 2, 5, then 3: 3 is late, 4 a real gap once it has
    stayed open settle_s; the table, the view and the status topic say so."""

    def test_late_and_real_gap_reported(self):
        sysm = System(BUILD, STILL3, [("A", 1, [])])
        pg = None
        try:
            pg = Postgres()
            centre = Centre(sysm, pg)
            sysm.start_broker()
            centre.start_subscribed("c1", settle_s=2, status_interval_s=1)
            for seq in (1, 2, 5, 3):
                subprocess.run(["mosquitto_pub", "-h", "127.0.0.1", "-p", str(sysm.port),
                                "-q", "1", "-t", "smamid/v1/s/U/tilt", "-m", tilt("s", "U", seq)],
                               check=True)
            sysm.wait_for(lambda: pg.psql("SELECT count(*) FROM results") == [["4"]], 20,
                          "the four results")
            self.assertEqual(pg.psql("SELECT seq FROM results WHERE late"), [["3"]])
            self.assertEqual(pg.psql("SELECT first_missing, last_missing FROM gaps"),
                             [["4", "4"]])

            def status():
                out = subprocess.run(["mosquitto_sub", "-h", "127.0.0.1", "-p", str(sysm.port),
                                      "-t", "smamid-centre/c1/status", "-C", "1", "-W", "5"],
                                     capture_output=True, text=True).stdout
                return json.loads(out) if out.strip() else {}

            # real once open settle_s (2 s) after it was seen; the status is every second
            sysm.wait_for(lambda: status().get("real_gaps"), 30, "the real gap in the status")
            st = status()
            print("status:", json.dumps(st))
            # as a consumer reads it: docs/schemas/centre-status.schema.json
            import jsonschema
            with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..",
                                   "docs", "schemas", "centre-status.schema.json")) as f:
                schema = json.load(f)
            jsonschema.Draft202012Validator(
                schema, format_checker=jsonschema.FormatChecker()).validate(st)
            self.assertEqual(st["real_gaps"], [{"site": "s", "unit": "U", "first_missing": 4,
                                                "last_missing": 4}])
            self.assertEqual(st["late_2d"], [{"site": "s", "unit": "U", "late": 1}])
            self.assertEqual(st["database"], "up")
            self.assertEqual(st["counters"]["stored"], 4)
            self.assertEqual(pg.psql("SELECT first_missing FROM real_gaps"), [["4"]])
            # the hour's rollup, once a pass came after them: 4 results, seq 1
            # to 5, one missing within
            assert_rollups_exact(self, pg, sysm)
            self.assertEqual(pg.psql("SELECT n, seq_min, seq_max, missing_within FROM rollup_hourly"),
                             [["4", "1", "5", "1"]])
            self.assertEqual(sysm.stop("c1"), 0)
        finally:
            close_all([sysm], pg)


# The results table as centres made it before the months (5212ff3, centre/ct_db.c),
# with a view on it as they had
OLD_RESULTS = (
    "CREATE TABLE results (site text NOT NULL, unit text NOT NULL, seq bigint NOT NULL,"
    " time_ms bigint NOT NULL, time timestamptz NOT NULL,"
    " received timestamptz NOT NULL DEFAULT now(), late boolean NOT NULL DEFAULT false,"
    " gateway text, unit_window_seq bigint, method text, angle_gon float8, angle_deg float8,"
    " sigma_gon float8, change_gon float8, sigma_change_gon float8, acc_x_g float8,"
    " acc_y_g float8, acc_z_g float8, temperature_c float8, still boolean, saturated boolean,"
    " alarm_level integer, payload jsonb NOT NULL, PRIMARY KEY (site, unit, seq));"
    "CREATE INDEX results_time ON results (site, unit, time);"
    "CREATE INDEX results_received ON results (received);"
    "CREATE VIEW last_tilt AS SELECT DISTINCT ON (site, unit) * FROM results"
    " ORDER BY site, unit, seq DESC;")


def tilt_at(seq, time_ms, gon=0.764):
    """A result of s/U at a time of its own, with a velocity"""
    m = json.loads(tilt("s", "U", seq))
    m.update(time_ms=time_ms, angle={"gon": gon, "deg": gon * 0.9, "sigma_gon": 0.0021},
             velocity={"gon_h": 0.001 * seq, "sigma_gon_h": 0.0002})
    return json.dumps(m)


class Months(unittest.TestCase):
    """The results by month (issue 27, point 3): an older centre's table moved into
    its months at the first start, a month made when a result needs it, the
    payloads of the months past payload_months cleared, the months past
    keep_months dropped whole with their rollups kept, and a centre that keeps no
    payload still telling a repeat from a forgery."""

    def test_months_moved_made_cleared_and_dropped(self):
        sysm = System(BUILD, STILL3, [("A", 1, [])])
        pg = None
        day = 86400000
        now_ms = int(time.time() * 1000)
        t = {1: now_ms - 100 * day, 2: now_ms - 100 * day + 1000, 3: now_ms - 45 * day,
             4: now_ms}
        try:
            pg = Postgres()
            centre = Centre(sysm, pg)
            sysm.start_broker()

            def publish(payload):
                subprocess.run(["mosquitto_pub", "-h", "127.0.0.1", "-p", str(sysm.port),
                                "-q", "1", "-t", "smamid/v1/s/U/tilt", "-m", payload],
                               check=True)

            def rejected():
                return pg.psql("SELECT reason FROM rejected ORDER BY id")
            # an older centre's database, with two results 100 days old
            pg.psql(OLD_RESULTS)
            for seq in (1, 2):
                pg.psql(f"INSERT INTO results (site, unit, seq, time_ms, time, payload) VALUES"
                        f" ('s', 'U', {seq}, {t[seq]}, to_timestamp({t[seq]} / 1000.0),"
                        f" '{tilt_at(seq, t[seq])}')")
            centre.start_subscribed("c1")
            self.assertEqual(pg.psql("SELECT relkind FROM pg_class WHERE relname = 'results'"),
                             [["p"]])
            self.assertEqual(pg.psql("SELECT to_regclass('results_unpartitioned') IS NULL"),
                             [["t"]])
            # moved, in their month, with the velocity their payload had (0.001 a seq)
            month = time.strftime("results_%Y_%m", time.gmtime(t[1] / 1000))
            self.assertEqual(pg.psql("SELECT seq, tableoid::regclass, velocity_gon_h, digest IS"
                                     " NOT NULL FROM results ORDER BY seq"),
                             [["1", month, "0.001", "t"], ["2", month, "0.002", "t"]])
            self.assertEqual(pg.psql("SELECT seq FROM last_tilt"), [["2"]])
            # the bytes of a moved one again: a repeat, not a forgery; then a month
            # not made ahead (45 days back), made for its result; then now
            publish(tilt_at(2, t[2]))
            publish(tilt_at(3, t[3]))
            publish(tilt_at(4, t[4]))
            sysm.wait_for(lambda: pg.psql("SELECT count(*) FROM results") == [["4"]], 30,
                          "the results of now and of 45 days back")
            self.assertEqual(rejected(), [])
            # a gateway whose clock was never set (a Pi without one starts at 1970),
            # or a forger: refused with why, and no month is made for it
            publish(tilt_at(9, 86400000))
            sysm.wait_for(lambda: len(rejected()) == 1, 30, "the 1970 result's refusal")
            self.assertIn("is before 2000: the gateway's clock was not set", rejected()[0][0])
            self.assertEqual(pg.psql("SELECT count(*) FROM pg_class WHERE relname LIKE"
                                     " 'results\\_19%'"), [["0"]])
            pg.psql("DELETE FROM rejected")
            self.assertEqual(pg.psql("SELECT tableoid::regclass FROM results WHERE seq = 3"),
                             [[time.strftime("results_%Y_%m", time.gmtime(t[3] / 1000))]])
            assert_rollups_exact(self, pg, sysm)
            self.assertEqual(sysm.stop("c1"), 0)

            # the payloads of the months before the last one cleared, a month a pass
            def old_months(cutoff_months):
                return int(pg.psql(
                    "SELECT count(*) FROM pg_inherits i JOIN pg_class c ON c.oid = i.inhrelid"
                    " WHERE i.inhparent = 'results'::regclass AND to_date(substr(c.relname, 9),"
                    " 'YYYY_MM') < date_trunc('month', now() AT TIME ZONE 'UTC')"
                    f" - interval '{cutoff_months} months'")[0][0])
            n_old = old_months(1)
            self.assertGreaterEqual(n_old, 1)
            centre.start_subscribed("c1", centre="payload_months = 1\n")
            sysm.wait_for(lambda: int(pg.psql("SELECT count(*) FROM settings WHERE key LIKE"
                                              " 'payload cleared %'")[0][0]) == n_old, 30,
                          "the old months' payloads cleared")
            cut = "date_trunc('month', now(), 'UTC') - interval '1 month'"
            self.assertEqual(pg.psql(f"SELECT count(*) FROM results WHERE (payload IS NULL)"
                                     f" <> (time < {cut})"), [["0"]])
            # the two moved ones at least (100 days back); the last month's kept theirs
            self.assertGreaterEqual(int(pg.psql(f"SELECT count(*) FROM results WHERE time <"
                                                f" {cut}")[0][0]), 2)
            self.assertEqual(pg.psql("SELECT payload IS NULL FROM results WHERE seq = 4"),
                             [["f"]])
            self.assertEqual(sysm.stop("c1"), 0)

            # keep_months = 1: the months before the last one dropped whole; their
            # hours stay in the rollups; no gap from the seqs that went
            hours_before = pg.psql(f"SELECT count(*) FROM results_hourly WHERE hour < {cut}")
            centre.start_subscribed("c1", centre="keep_months = 1\npayload = no\n")
            sysm.wait_for(lambda: old_months(1) == 0, 30, "the old months dropped")
            # (the moved ones' month, and the months beside the results' months:
            # a result's statement reads them)
            self.assertIn(" dropped " + month, sysm.log("c1.log"))
            self.assertEqual(pg.psql(f"SELECT count(*) FROM results WHERE time < {cut}"),
                             [["0"]])
            self.assertEqual(pg.psql(f"SELECT count(*) FROM results_hourly WHERE hour < {cut}"),
                             hours_before)
            self.assertNotEqual(hours_before, [["0"]])
            self.assertEqual(pg.psql("SELECT count(*) FROM gaps"), [["0"]])
            # a result older than what is kept is refused with why; without payloads,
            # a repeat is still a repeat and a different message with a stored seq is
            # still refused, at the same time or another
            t5 = now_ms + 1000
            publish(tilt_at(5, t[1]))
            publish(tilt_at(6, t5))
            publish(tilt_at(6, t5))
            publish(tilt_at(6, t5, gon=12.345))
            publish(tilt_at(6, t5 + 1000, gon=12.345))
            publish(tilt_at(7, t5 + 2000))
            sysm.wait_for(lambda: pg.psql("SELECT max(seq) FROM results") == [["7"]], 30,
                          "seq 7")
            sysm.wait_for(lambda: len(rejected()) >= 3, 30, "three refusals")
            got = [r[0] for r in rejected()]
            print("rejected:", got)
            self.assertEqual(len(got), 3)
            self.assertTrue(got[0].startswith("time: ") and
                            "older than the months the centre keeps" in got[0], got[0])
            for why in got[1:]:
                self.assertTrue(why.startswith("seq: 6 of s/U: a different message with this"
                                               " seq was stored first (received "), why)
            self.assertEqual(pg.psql("SELECT seq, payload IS NULL, angle_gon FROM results"
                                     " WHERE seq >= 6 ORDER BY seq"),
                             [["6", "t", "0.764"], ["7", "t", "0.764"]])
            self.assertEqual(sysm.stop("c1"), 0)
        finally:
            close_all([sysm], pg, ingests=("c1",))


    def test_schema_deadlock_is_tried_again(self):
        # A session holding what the schema locks last while it waits for what the
        # schema locked first (a running ingest's status report reading the views,
        # while another ingest starts): PostgreSQL undoes one of the two. Made
        # certain here: the session reads gateway_status (the schema's ALTER waits
        # for it), then asks for results in a mode the schema's CREATE INDEX IF NOT
        # EXISTS holds against it; its own deadlock_timeout is 10 s, so the
        # ingest's (1 s) finds the cycle and is the one undone. It tries the
        # schema again instead of exiting (before: "deadlock detected", exit 1).
        sysm = System(BUILD, STILL3, [("A", 1, [])])
        pg = None
        x = None
        try:
            pg = Postgres()
            centre = Centre(sysm, pg)
            sysm.start_broker()
            centre.start_subscribed("c1")
            self.assertEqual(sysm.stop("c1"), 0)
            x = subprocess.Popen(["psql", "-h", pg.dir, "-p", str(pg.port), "-U", "postgres",
                                  "-d", "smamid", "-At", "-v", "ON_ERROR_STOP=1"],
                                 stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                 env=dict(os.environ, PGAPPNAME="holder"))
            x.stdin.write("BEGIN;\nSET LOCAL deadlock_timeout = '10s';\n"
                          "SELECT count(*) FROM gateway_status;\n")
            x.stdin.flush()

            def waits(mode, rel, granted):
                return pg.psql(f"SELECT count(*) FROM pg_locks WHERE relation = '{rel}'::regclass"
                               f" AND mode = '{mode}' AND granted = {granted}") != [["0"]]
            sysm.wait_for(lambda: waits("AccessShareLock", "gateway_status", "true"), 10,
                          "the session's lock on gateway_status")
            centre.start("c2", share_group="")
            sysm.wait_for(lambda: waits("AccessExclusiveLock", "gateway_status", "false"), 20,
                          "the schema waiting for gateway_status")
            x.stdin.write("LOCK TABLE results IN ROW EXCLUSIVE MODE;\nCOMMIT;\n")
            x.stdin.flush()
            sysm.wait_for(lambda: "subscribed to smamid/v1/#" in sysm.log("c2.log"), 30,
                          "the ingest subscribed after the deadlock")
            log = sysm.log("c2.log")
            print(log)
            self.assertIn("deadlock detected", log)
            self.assertIn("trying again", log)
            x.stdin.close()
            self.assertEqual(x.wait(10), 0)
            x = None
            self.assertEqual(sysm.stop("c2"), 0)
        finally:
            if x is not None:
                x.kill()
            close_all([sysm], pg, ingests=("c1", "c2"))


class Tls(unittest.TestCase):
    """The centre on a broker it must verify and log in to: TLS against the
    broker's CA, a user and a password file; with another CA, or a wrong
    password, nothing gets in and the log says what to check."""

    def test_tls_and_password(self):
        d = tempfile.mkdtemp(prefix="smamid-centre-tls.")
        pg = None
        sysm = None
        try:
            ca, _, crt, key = make_ca(d, "good")
            other_ca, _, _, _ = make_ca(d, "other")
            passwd = os.path.join(d, "passwd")
            for i, (user, password) in enumerate((("gw1", "gw-pass"), ("c1", "c1-pass"),
                                                  ("sub", "sub-pass"))):
                subprocess.run(["mosquitto_passwd", "-b"] + (["-c"] if i == 0 else []) +
                               [passwd, user, password], check=True, capture_output=True)
            os.chmod(passwd, 0o644)  # the broker runs as root here; it reads it
            pws = {}
            for user, password in (("gw1", "gw-pass"), ("c1", "c1-pass"), ("bad", "wrong")):
                pws[user] = os.path.join(d, f"{user}.pw")
                with open(pws[user], "w") as f:
                    f.write(password + "\n")
                os.chmod(pws[user], 0o600)
            tls_port = free_port()
            sysm = System(BUILD, STILL3, [("A", 1, [])], anonymous=False,
                          sub_auth=("sub", "sub-pass"), site="tls",
                          mqtt_extra=["username = gw1", f"password_file = {pws['gw1']}",
                                      "allow_insecure_credentials = true"],
                          broker_extra=(f"password_file {passwd}\n"
                                        f"listener {tls_port} 127.0.0.1\n"
                                        f"cafile {ca}\ncertfile {crt}\nkeyfile {key}\n"))
            pg = Postgres()
            sysm.start()
            exe = os.path.join(BUILD, "bin", "smamid-centre")

            def run(name, trusted, pwfile):
                path = sysm.path(f"{name}.ini")
                with open(path, "w") as f:
                    f.write(f"[centre]\nid = {name}\n"
                            f"[mqtt]\nuri = ssl://127.0.0.1:{tls_port}\nca_file = {trusted}\n"
                            f"username = c1\npassword_file = {pwfile}\n"
                            f"state_dir = {sysm.path(name + '-state')}\n"
                            f"[database]\nconninfo = {pg.conninfo()}\n")
                sysm._spawn(name, [exe, "-c", path], f"{name}.log")

            # another CA: the broker is not believed; a wrong password: refused
            run("c_other_ca", other_ca, pws["c1"])
            run("c_bad_pw", ca, pws["bad"])
            sysm.wait_for(lambda: "cannot connect" in sysm.log("c_other_ca.log") and
                          "cannot connect" in sysm.log("c_bad_pw.log"), 30, "the refusals")
            self.assertIn("did ca_file sign the broker's certificate", sysm.log("c_other_ca.log"))
            self.assertIn("the broker refused the login: check [mqtt] username and password_file",
                          sysm.log("c_bad_pw.log"))
            print("another CA:", [ln for ln in sysm.log("c_other_ca.log").splitlines()
                                  if "cannot connect" in ln][:1])
            print("wrong password:", [ln for ln in sysm.log("c_bad_pw.log").splitlines()
                                      if "cannot connect" in ln][:1])
            self.assertEqual(sysm.stop("c_other_ca"), 0)
            self.assertEqual(sysm.stop("c_bad_pw"), 0)
            self.assertEqual(pg.psql("SELECT count(*) FROM results"), [["0"]])
            # the broker's CA and the right password: the results arrive, every one
            # from the first after its subscription (no session before it)
            run("c1", ca, pws["c1"])
            sysm.wait_for(lambda: int(pg.psql("SELECT count(*) FROM results")[0][0]) >= 5, 60,
                          "five results over TLS")
            n, lo, hi = (int(v) for v in pg.psql(
                "SELECT count(*), min(seq), max(seq) FROM results WHERE site = 'tls'")[0])
            print(f"over TLS with a password: {n} results, seq {lo} to {hi}")
            self.assertEqual(n, hi - lo + 1)
            self.assertEqual(sysm.stop("c1"), 0)
        finally:
            if sysm is not None:
                close_all([sysm], pg, ingests=())
            elif pg is not None:
                pg.close()
            shutil.rmtree(d, ignore_errors=True)


class Noise(unittest.TestCase):
    """The gateway's results at real parts' noise (0.1, 20 and 60 mg: a
    laboratory part to a cheap one) and tilts from level to upside down, as
    the centre stores them: none rejected by its checks, each the one the
    subscriber saw (angle, sigma, acceleration, still), every seq once."""

    def test_real_noise_stored_as_published(self):
        scn = ("[unit 1]\nnoise_mg = 0.1\nstart = 1.5 0\n"
               "[unit 2]\nnoise_mg = 20\nstart = -60 30\n"
               "[unit 3]\nnoise_mg = 60\nstart = 95 -80\n")
        sysm = System(BUILD, scn, [("Q", 1, []), ("M", 2, []), ("N", 3, [])], factor=4,
                      poll_interval=0.1, site="noise")
        pg = None
        try:
            pg = Postgres()
            centre = Centre(sysm, pg)
            sysm.start_broker()
            centre.start_subscribed("c1")
            sysm.start_subscriber()
            sysm.start_line()
            sysm.start_units()
            sysm.wait_for(lambda: "unit(s) on" in sysm.log("sim.log"), 20, "the units")
            sysm.start_gateway()
            sysm.wait_for(lambda: len(seq_counts(pg)) == 3 and
                          min(n for n, _, _ in seq_counts(pg).values()) >= 20, 90,
                          "20 results of each unit in the database")
            sysm.stop("sim")
            sysm.wait_for(lambda: sysm.outbox_count() == 0, 60, "the gateway's outbox to drain")
            assert_every_result_once(self, sysm, pg, 3, 19)
            self.assertEqual(pg.psql("SELECT count(*) FROM rejected"), [["0"]])
            rows = {(r[0], int(r[1])): r[2:] for r in pg.psql(
                "SELECT unit, seq, angle_gon, sigma_gon, acc_x_g, acc_z_g, still FROM results")}
            sigmas = {}
            for m in sysm.tilts():
                got = rows[(m["unit"], m["seq"])]
                want = (m["angle"]["gon"], m["angle"]["sigma_gon"], m["acc_g"]["x"],
                        m["acc_g"]["z"])
                self.assertEqual(tuple(float(v) for v in got[:4]), want, m)
                self.assertEqual(got[4], "t" if m["quality"]["still"] else "f", m)
                sigmas.setdefault(m["unit"], []).append(m["angle"]["sigma_gon"])
            # the noise shows in the stored sigma: the 60 mg part's is the largest
            mean = {u: sum(v) / len(v) for u, v in sigmas.items()}
            print("mean sigma_gon per unit (0.1, 20, 60 mg):",
                  {u: round(mean[u], 5) for u in ("Q", "M", "N")})
            self.assertLess(mean["Q"], mean["M"])
            self.assertLess(mean["M"], mean["N"])
            self.assertEqual(sysm.stop("c1"), 0)
        finally:
            close_all([sysm], pg, ingests=())


def publish(sysm, topic, payload, retain=False):
    subprocess.run(["mosquitto_pub", "-h", "127.0.0.1", "-p", str(sysm.port), "-q", "1",
                    *(["-r"] if retain else []), "-t", topic, "-m", payload], check=True)


def gw_status(site, gw, status, boot_ms, connection, time_ms):
    """A gateway's status as the gateway writes it (docs/schemas/gateway-status.schema.json)."""
    return json.dumps({"schema": "smamid/v1/gateway-status", "gateway": gw, "site": site,
                       "status": status, "version": "x", "config_hash": "00000000", "units": 1,
                       "boot_ms": boot_ms, "connection": connection, "time_ms": time_ms,
                       "time": "t"})


def unit_status(site, gw, unit, status):
    return json.dumps({"schema": "smamid/v1/unit-status", "site": site, "unit": unit,
                       "gateway": gw, "bus": "b", "address": 1, "status": status, "reason": "",
                       "time_ms": int(time.time() * 1000), "time": "t", "counters": {}})


class DeadGateway(unittest.TestCase):
    """A gateway killed with SIGKILL (a power cut): its last will, built
    before the connection's online, must still end that connection at the
    centre, within keepalive x 1.5 (the broker's wait) + 10 s; its units are
    then "gateway offline", not "online"; and the gateway back is online
    again, its incarnation newer (issue 26, point 1)."""

    KEEPALIVE = 10

    def test_sigkill_shows_offline_and_back(self):
        sysm = System(BUILD, STILL3, [("A", 1, []), ("B", 2, [])], factor=4, poll_interval=0.2,
                      keepalive=self.KEEPALIVE, site="dead")
        proxy = FreezingProxy(sysm.port)
        sysm.set_mqtt_uri(f"tcp://127.0.0.1:{proxy.port}")
        self.offlines = 0
        pg = None
        try:
            pg = Postgres()
            centre = Centre(sysm, pg)
            sysm.start_broker()
            centre.start_subscribed("c1", status_interval_s=1)
            sysm.start_line()
            sysm.start_units()
            sysm.wait_for(lambda: "unit(s) on" in sysm.log("sim.log"), 20, "the units")
            sysm.start_gateway()

            def gateway():
                rows = pg.psql("SELECT status, boot_ms, connection FROM gateway_status"
                               " WHERE site = 'dead' AND gateway = 'gw1'")
                return (rows[0][0], int(rows[0][1]), int(rows[0][2])) if rows else None

            def states(view, key):
                return {r[0]: r[1] for r in pg.psql(f"SELECT {key}, state FROM {view}")}

            sysm.wait_for(lambda: gateway() is not None and gateway()[0] == "online" and
                          states("unit_health", "unit") == {"A": "online", "B": "online"}, 60,
                          "the gateway and both units online at the centre")
            _, boot1, conn1 = gateway()
            self.assertEqual(conn1, 1)
            self.assertEqual(states("gateway_health", "gateway"), {"gw1": "online"})

            # a power cut: the link goes silent (the proxy holds it open, no FIN
            # reaches the broker) and the gateway dies; the broker publishes the
            # will once 1.5 x keepalive pass without a packet
            proxy.freeze_all()
            sysm.stop("gateway", signal.SIGKILL)
            self.offline_in_time(sysm, pg, gateway, states, (boot1, conn1), "power cut")
            # back, straight to the broker this time
            sysm.set_mqtt_uri(f"tcp://127.0.0.1:{sysm.port}")
            boot = self.back_online(sysm, gateway, states, boot1)
            # a plain SIGKILL: the kernel closes the socket, the will goes at once
            sysm.stop("gateway", signal.SIGKILL)
            self.offline_in_time(sysm, pg, gateway, states, (boot, 1), "SIGKILL")
            self.back_online(sysm, gateway, states, boot)
            proxy.close()
            self.assertEqual(pg.psql("SELECT count(*) FROM rejected"), [["0"]])
            self.assertEqual(sysm.stop("c1"), 0)
        finally:
            close_all([sysm], pg, ingests=())

    def offline_in_time(self, sysm, pg, gateway, states, incarnation, how):
        t0 = time.monotonic()
        deadline = self.KEEPALIVE * 1.5 + 10
        sysm.wait_for(lambda: gateway()[0] == "offline", deadline,
                      f"offline at the centre within {deadline} s of the {how}")
        took = time.monotonic() - t0
        print(f"{how} to offline at the centre: {took:.1f} s (keepalive {self.KEEPALIVE} s, "
              f"limit {deadline:.0f} s)")
        # the will of the connection it ends, the same incarnation
        self.assertEqual(gateway(), ("offline",) + incarnation)
        self.assertEqual(states("gateway_health", "gateway"), {"gw1": "offline"})
        self.assertEqual(states("unit_health", "unit"),
                         {"A": "gateway offline", "B": "gateway offline"})
        sysm.wait_for(lambda: sysm.log("c1.log").count("gateway gw1 of site dead: offline (")
                      == self.offlines + 1, 10,
                      "the centre's log line")
        self.offlines += 1

    def back_online(self, sysm, gateway, states, boot_before):
        sysm.start_gateway()
        sysm.wait_for(lambda: gateway()[0] == "online", 30, "the gateway back online")
        _, boot, conn = gateway()
        print(f"incarnations: {boot_before} then {boot}")
        self.assertGreater(boot, boot_before)
        self.assertEqual(conn, 1)
        sysm.wait_for(lambda: states("unit_health", "unit") == {"A": "online", "B": "online"},
                      30, "both units online again")
        sysm.wait_for(lambda: sysm.log("c1.log").count("gateway gw1 of site dead: online (was "
                                                       "offline") == self.offlines, 10,
                      "the centre's log line of the return")
        return boot


class Incarnations(unittest.TestCase):
    """The order of a gateway's statuses at the centre is the connection's,
    whatever their times and arrival: a newer incarnation wins, then a newer
    connection, then offline after online within one; a replay of an older
    one changes nothing. And a unit silent for stale_s is stale on the
    centre's clock, its gateway too, until a result comes."""

    def test_order_by_incarnation_and_stale(self):
        sysm = System(BUILD, STILL3, [("A", 1, [])])
        pg = None
        try:
            pg = Postgres()
            centre = Centre(sysm, pg)
            sysm.start_broker()
            stale_s = 10
            centre.start_subscribed("c1", stale_s=stale_s, status_interval_s=1)
            topic = "smamid/v1/s/gateway/g/status"
            # (status, boot, connection, time_ms) sent in this order, and what the
            # centre must hold after each, by the rule above
            steps = [
                (("online", 100, 1, 5000), ("online", 100, 1)),
                # the will of connection 1, built at the start: older time, still ends it
                (("offline", 100, 1, 4000), ("offline", 100, 1)),
                (("online", 100, 2, 9000), ("online", 100, 2)),
                (("offline", 100, 1, 4000), ("online", 100, 2)),   # a replay: nothing
                (("online", 99, 7, 99000), ("online", 100, 2)),    # an older run: nothing
                (("offline", 100, 2, 4000), ("offline", 100, 2)),
                (("online", 200, 1, 3000), ("online", 200, 1)),    # a new run, clock behind
            ]
            for i, ((st, boot, conn, t), want) in enumerate(steps):
                publish(sysm, topic, gw_status("s", "g", st, boot, conn, t))
                # each message acknowledged before the next: the ingest has taken it
                sysm.wait_for(lambda: self._taken(sysm, i + 1), 20, f"step {i + 1} taken")
                self.assertEqual(pg.psql("SELECT count(*) FROM rejected"), [["0"]])
                got = pg.psql("SELECT status, boot_ms, connection FROM gateway_status")
                self.assertEqual([(r[0], int(r[1]), int(r[2])) for r in got], [want], i + 1)
            # staleness: a unit with a fresh result is online; silent stale_s, stale
            publish(sysm, "smamid/v1/s/U/status", unit_status("s", "g", "U", "online"))
            publish(sysm, "smamid/v1/s/U/tilt", tilt("s", "U", 1).replace('"gw"', '"g"'))
            sysm.wait_for(lambda: pg.psql("SELECT count(*) FROM results") == [["1"]], 20,
                          "the result")
            t0 = time.monotonic()
            health = lambda: pg.psql("SELECT state FROM unit_health WHERE unit = 'U'")
            self.assertEqual(health(), [["online"]])
            self.assertEqual(pg.psql("SELECT state FROM gateway_health"), [["online"]])
            sysm.wait_for(lambda: health() == [["stale"]], stale_s + 10, "the unit stale")
            self.assertGreaterEqual(time.monotonic() - t0, stale_s - 1)
            self.assertEqual(pg.psql("SELECT state FROM gateway_health"), [["stale"]])
            publish(sysm, "smamid/v1/s/U/tilt", tilt("s", "U", 2).replace('"gw"', '"g"'))
            sysm.wait_for(lambda: health() == [["online"]], 20, "the unit online again")
            self.assertEqual(pg.psql("SELECT state FROM gateway_health"), [["online"]])
            self.assertEqual(sysm.stop("c1"), 0)
        finally:
            close_all([sysm], pg, ingests=())

    @staticmethod
    def _taken(sysm, n):
        """n messages stored or repeated, by the ingest's counters on its status topic."""
        out = subprocess.run(["mosquitto_sub", "-h", "127.0.0.1", "-p", str(sysm.port),
                              "-t", "smamid-centre/c1/status", "-C", "1", "-W", "3"],
                             capture_output=True, text=True).stdout
        if not out.strip():
            return False
        c = json.loads(out)["counters"]
        return c["stored"] + c["repeats"] >= n


def alarm_event(site, unit, seq):
    """A raise as the gateway writes it (docs/schemas/alarm-event.schema.json)."""
    return json.dumps({
        "schema": "smamid/v1/alarm-event", "site": site, "gateway": "gw", "unit": unit,
        "time_ms": 1734567890000 + 1000 * seq, "time": "t", "seq": seq,
        "quantity": "change_x", "kind": "raise", "from": {"level": 0, "name": "normal"},
        "to": {"level": 1, "name": "attention"}, "value": 0.31, "threshold": 0.3,
        "units": "gon"})


def iso_utc(ms):
    """time_ms as the export writes it: ISO 8601, UTC, milliseconds."""
    t = time.gmtime(ms // 1000)
    return time.strftime("%Y-%m-%dT%H:%M:%S", t) + f".{ms % 1000:03d}Z"


class Export(unittest.TestCase):
    """smamid-centre export: the results, the alarm events and the real gaps the
    ingest stored, as CSV a spreadsheet reads, chosen by site, unit and time;
    a time PostgreSQL cannot read is refused by name and writes no file."""

    def test_results_alarms_and_gaps_as_csv(self):
        import csv
        import io

        sysm = System(BUILD, STILL3, [("A", 1, [])])
        pg = None
        exe = os.path.join(BUILD, "bin", "smamid-centre")
        try:
            pg = Postgres()
            centre = Centre(sysm, pg)
            sysm.start_broker()
            centre.start_subscribed("c1", settle_s=1)
            pubs = [("smamid/v1/s/U/tilt", tilt("s", "U", q)) for q in (1, 2, 3, 4, 7)]
            pubs += [("smamid/v1/s/V/tilt", tilt("s", "V", 1)),
                     ("smamid/v1/t/U/tilt", tilt("t", "U", 1)),
                     ("smamid/v1/s/U/alarm/event", alarm_event("s", "U", 1))]
            for topic, payload in pubs:
                subprocess.run(["mosquitto_pub", "-h", "127.0.0.1", "-p", str(sysm.port),
                                "-q", "1", "-t", topic, "-m", payload], check=True)
            sysm.wait_for(lambda: pg.psql("SELECT count(*) FROM results") == [["7"]] and
                          pg.psql("SELECT count(*) FROM alarm_events") == [["1"]], 20,
                          "the seven results and the event")
            # the levels' names beside their numbers
            self.assertEqual(pg.psql("SELECT from_level, from_name, to_level, to_name "
                                     "FROM alarm_events"), [["0", "normal", "1", "attention"]])
            cfg = centre.write_config("c1", share_group="", settle_s=1)

            def export(*args):
                r = subprocess.run([exe, "export", "-c", cfg, *args], capture_output=True,
                                   text=True)
                return r.returncode, list(csv.DictReader(io.StringIO(r.stdout))), r.stderr

            rc, rows, err = export("--site", "s", "--unit", "U")
            self.assertEqual(rc, 0, err)
            self.assertIn("5 rows", err)
            # the configuration before the word works as after it
            r = subprocess.run([exe, "-c", cfg, "export", "--site", "s", "--unit", "U"],
                               capture_output=True, text=True)
            self.assertEqual((r.returncode, r.stdout), (0, subprocess.run(
                [exe, "export", "-c", cfg, "--site", "s", "--unit", "U"], capture_output=True,
                text=True).stdout), r.stderr)
            self.assertEqual([int(r["seq"]) for r in rows], [1, 2, 3, 4, 7])
            first = json.loads(tilt("s", "U", 1))
            self.assertEqual(rows[0]["site"], "s")
            self.assertEqual(rows[0]["time"], iso_utc(first["time_ms"]))
            self.assertEqual(int(rows[0]["time_ms"]), first["time_ms"])
            self.assertEqual(float(rows[0]["angle_gon"]), first["angle"]["gon"])
            self.assertEqual(float(rows[0]["sigma_gon"]), first["angle"]["sigma_gon"])
            self.assertEqual(float(rows[0]["acc_z_g"]), first["acc_g"]["z"])
            self.assertEqual(rows[0]["change_gon"], "")  # no baseline: null, an empty cell
            # the change before a gateway's thermal fit, for smamid calibrate field: the
            # published one where the gateway made none (these tilts have no "thermal")
            self.assertEqual([r["change_raw_gon"] for r in rows], [r["change_gon"] for r in rows])
            out = sysm.path("u.csv")
            self.assertEqual(export("--site", "s", "--unit", "U", "-o", out)[0], 0)
            r = subprocess.run([os.path.join(BUILD, "bin", "smamid"), "calibrate", "field", out],
                               capture_output=True, text=True)
            print("calibrate field on the export:", r.stdout.strip().splitlines()[-1])
            self.assertEqual(r.returncode, 5, r.stderr)
            self.assertIn("less than one learning period", r.stdout)
            self.assertEqual((rows[0]["still"], rows[0]["late"]), ("true", "false"))
            # a time range: [seq 2's time, seq 4's time), no zone given: UTC
            t2 = iso_utc(json.loads(tilt("s", "U", 2))["time_ms"]).replace("T", " ")[:-1]
            t4 = iso_utc(json.loads(tilt("s", "U", 4))["time_ms"])
            rc, rows, err = export("-s", "s", "-u", "U", "--from", t2, "--to", t4)
            self.assertEqual(rc, 0, err)
            self.assertEqual([int(r["seq"]) for r in rows], [2, 3])
            # every site and unit, in order
            rc, rows, err = export()
            self.assertEqual([(r["site"], r["unit"], r["seq"]) for r in rows],
                             [("s", "U", "1"), ("s", "U", "2"), ("s", "U", "3"), ("s", "U", "4"),
                              ("s", "U", "7"), ("s", "V", "1"), ("t", "U", "1")])
            # a site with nothing: the header only
            rc, rows, err = export("--site", "nowhere")
            self.assertEqual((rc, rows), (0, []))
            self.assertIn("0 rows", err)
            # the alarm events
            rc, rows, err = export("--what", "alarms")
            self.assertEqual(rc, 0, err)
            self.assertEqual(len(rows), 1)
            self.assertEqual((rows[0]["kind"], rows[0]["quantity"], rows[0]["to_level"],
                              float(rows[0]["value"]), float(rows[0]["threshold"])),
                             ("raise", "change_x", "1", 0.31, 0.3))
            # the real gap 5..6 of (s, U), once settle_s (1 s) has passed
            sysm.wait_for(lambda: export("--what", "gaps")[1], 20, "the real gap")
            rc, rows, err = export("--what", "gaps")
            self.assertEqual([(r["site"], r["unit"], r["first_missing"], r["last_missing"])
                              for r in rows], [("s", "U", "5", "6")])
            # into a file, written whole then renamed
            out = sysm.path("report.csv")
            rc, _, err = export("-u", "V", "-o", out)
            self.assertEqual(rc, 0, err)
            with open(out) as f:
                self.assertEqual([r["unit"] for r in csv.DictReader(f)], ["V"])
            self.assertFalse(os.path.exists(out + ".part"))
            # a full disk (stdout on /dev/full): a failure that says so, not "7 rows"
            with open("/dev/full", "w") as full:
                r = subprocess.run([exe, "export", "-c", cfg], stdout=full, stderr=subprocess.PIPE,
                                   text=True)
            self.assertEqual(r.returncode, 1, r.stderr)
            self.assertIn("No space left on device", r.stderr)
            self.assertNotIn("rows", r.stderr)
            # a time PostgreSQL cannot read: refused by name, no file, no part
            bad = sysm.path("bad.csv")
            rc, _, err = export("--from", "the first of May", "-o", bad)
            self.assertEqual(rc, 2)
            self.assertIn("--from the first of May: invalid input syntax", err)
            self.assertFalse(os.path.exists(bad) or os.path.exists(bad + ".part"))
            rc, _, err = export("--what", "everything")
            self.assertEqual(rc, 2)
            self.assertIn("--what everything: results, alarms or gaps", err)
            self.assertEqual(sysm.stop("c1"), 0)
        finally:
            close_all([sysm], pg)


class Forged(unittest.TestCase):
    """Whom the centre believes (issue 29, point 2), on a real Mosquitto with the
    ACL of docs/gateway.md (Security) and two gateway logins: site e2e's gw1 (a
    real gateway) and site other's gw2. What another site's login publishes under
    e2e never reaches the centre (the broker drops it); what gw1's own login
    forges under its own site is refused by the centre, into rejected with the
    reason: a site it does not keep, a gateway the site does not have, a seq no
    unit can have reached, a state stamped in the future. The real results go on
    arriving, none late, no gap, and the states keep following the gateway."""

    def test_only_a_sites_own_gateway_is_believed(self):
        d = tempfile.mkdtemp(prefix="smamid-forged.")
        pg = sysm = None
        try:
            passwd, acl = os.path.join(d, "passwd"), os.path.join(d, "acl")
            logins = (("gw1", "gw1-pass"), ("gw2", "gw2-pass"), ("c1", "c1-pass"))
            for i, (user, password) in enumerate(logins):
                subprocess.run(["mosquitto_passwd", "-b"] + (["-c"] if i == 0 else []) +
                               [passwd, user, password], check=True, capture_output=True)
            os.chmod(passwd, 0o644)  # the broker runs as root here; it reads it
            pws = {}
            for user, password in logins:
                pws[user] = os.path.join(d, f"{user}.pw")
                with open(pws[user], "w") as f:
                    f.write(password + "\n")
                os.chmod(pws[user], 0o600)

            def gateway_acl(user, site):
                # docs/gateway.md, Security: each gateway its own site's topics only
                return (f"user {user}\n" + "".join(
                    f"topic write smamid/v1/{site}/{t}\n"
                    for t in ("+/tilt", "+/status", "+/raw", "+/alarm/#",
                              f"gateway/{user}/status", f"gateway/{user}/command/event")) +
                    f"topic read smamid/v1/{site}/gateway/{user}/command\n")
            with open(acl, "w") as f:
                f.write(gateway_acl("gw1", "e2e") + gateway_acl("gw2", "other") +
                        "user c1\ntopic read smamid/v1/#\n")
            sysm = System(BUILD, "[unit 1]\nnoise_mg = 1\nstart = 5 0\n", [("A", 1, [])],
                          factor=4, poll_interval=0.1, anonymous=False,
                          sub_auth=("c1", "c1-pass"),
                          mqtt_extra=["username = gw1", f"password_file = {pws['gw1']}",
                                      "allow_insecure_credentials = true"],
                          broker_extra=f"password_file {passwd}\nacl_file {acl}\n")
            pg = Postgres()
            sysm.start()
            path = sysm.path("c1.ini")
            with open(path, "w") as f:
                f.write(f"[centre]\nid = c1\n"
                        f"[mqtt]\nuri = tcp://127.0.0.1:{sysm.port}\nusername = c1\n"
                        f"password_file = {pws['c1']}\nallow_insecure_credentials = true\n"
                        f"state_dir = {sysm.path('c1-state')}\n"
                        f"[database]\nconninfo = {pg.conninfo()}\n[gaps]\nsettle_s = 2\n"
                        "[site e2e]\ngateways = gw1\n")
            sysm._spawn("c1", [os.path.join(BUILD, "bin", "smamid-centre"), "-c", path],
                        "c1.log")
            sysm.wait_for(lambda: "subscribed to" in sysm.log("c1.log"), 30, "the ingest")
            self.assertIn("believing 1 site(s)", sysm.log("c1.log"))

            def top():
                r = pg.psql("SELECT max(seq) FROM results WHERE site = 'e2e' AND unit = 'A'")
                return int(r[0][0]) if r and r[0][0] else 0
            sysm.wait_for(lambda: top() >= 5, 60, "five real results")
            sysm.wait_for(lambda: pg.psql("SELECT count(*) FROM unit_status") == [["1"]], 30,
                          "the unit's status")
            real = [m for m in sysm.tilts("A")][-1]
            now_ms = int(time.time() * 1000)

            def forged(**kw):
                m = dict(real)
                m.update(kw)
                return json.dumps(m)
            state = {"schema": "smamid/v1/alarm-state", "site": "e2e", "gateway": "gw1",
                     "unit": "A", "time_ms": 2 ** 53 - 1, "time": "x", "level": 0,
                     "name": "normal"}
            status = {"schema": "smamid/v1/unit-status", "site": "e2e", "gateway": "gw1",
                      "unit": "A", "bus": "line", "address": 1, "status": "offline",
                      "reason": "forged", "time_ms": 2 ** 53 - 1, "time": "x", "counters": {}}
            clear = {"schema": "smamid/v1/alarm-event", "site": "e2e", "gateway": "gw1",
                     "unit": "A", "seq": 1, "time_ms": now_ms, "time": "x",
                     "unit_window_seq": 1, "unit_uptime_s": 1, "quantity": "change_x",
                     "kind": "clear", "from": {"level": 1}, "to": {"level": 0}, "value": 0,
                     "threshold": 0.1, "units": "gon"}
            # (login, topic, payload, retained, what the centre must say of it: None when
            # the broker drops it)
            cases = [
                # the site's own login a little ahead of its gateway, within what a unit can
                # reach: nothing but the login tells it from the real one, so it stands (the
                # broker's ACL is what keeps other logins out); the real result with that seq
                # is then no silent repeat but a conflict, refused with the reason
                ("gw1", "smamid/v1/e2e/A/tilt",
                 forged(seq=real["seq"] + 10, angle={**real["angle"], "gon": 12.345}), False,
                 f"seq: {real['seq'] + 10} of e2e/A: a different message with this seq was "
                 "stored first"),
                # 40 ahead at the same time: no unit gets there
                ("gw1", "smamid/v1/e2e/A/tilt",
                 forged(seq=real["seq"] + 40, angle={**real["angle"], "gon": 12.345}), False,
                 f"seq: {real['seq'] + 40} is "),
                ("gw2", "smamid/v1/e2e/A/tilt",
                 forged(seq=real["seq"] + 40, angle={**real["angle"], "gon": 12.345},
                        gateway="gw2"), False, None),
                ("gw2", "smamid/v1/e2e/A/alarm/event", json.dumps(clear), False, None),
                ("gw2", "smamid/v1/e2e/A/alarm", json.dumps(state), True, None),
                ("gw2", "smamid/v1/other/A/tilt", forged(site="other", gateway="gw2"), False,
                 "site: other is not one of this centre's"),
                ("gw1", "smamid/v1/e2e/A/tilt", forged(seq=10 ** 9), False,
                 f"seq: {10 ** 9} is "),
                ("gw1", "smamid/v1/e2e/A/tilt", forged(seq=real["seq"] + 1, gateway="gw9"),
                 False, "gateway: gw9 is not one of site e2e's"),
                ("gw1", "smamid/v1/e2e/A/alarm", json.dumps(state), True,
                 "time_ms: "),
                ("gw1", "smamid/v1/e2e/A/status", json.dumps(status), True, "time_ms: "),
            ]
            for login, topic, payload, retain, _ in cases:
                subprocess.run(["mosquitto_pub", "-h", "127.0.0.1", "-p", str(sysm.port), "-q",
                                "1", "-u", login, "-P", dict(logins)[login], "-t", topic,
                                "-m", payload] + (["-r"] if retain else []), check=True)
            want = [(c[1], c[4]) for c in cases if c[4] is not None]
            sysm.wait_for(lambda: len(pg.psql("SELECT id FROM rejected")) >= len(want), 30,
                          "the forgeries refused")
            sysm.wait_for(lambda: top() >= real["seq"] + 20, 60, "the real results past them")
            rows = pg.psql("SELECT topic, reason, convert_from(payload, 'UTF8')::jsonb->'angle'"
                           "->>'gon' FROM rejected ORDER BY id")
            for topic, reason, _ in rows:
                print(f"rejected {topic}: {reason}")
            self.assertEqual(len(rows), len(want))
            for topic, w in want:
                self.assertEqual(len([r for r in rows if r[0] == topic and r[1].startswith(w)]),
                                 1, (topic, w))
            # the real one with the forged seq is kept apart, whole
            kept = [r for r in rows if "different message" in r[1]]
            self.assertNotEqual(kept[0][2], "12.345")
            # the real results: every one, none late, no gap; nothing from another site or
            # gateway; 12.345 gon only where the site's own login put it
            n, lo, hi = (int(v) for v in pg.psql(
                "SELECT count(*), min(seq), max(seq) FROM results WHERE site = 'e2e'")[0])
            print(f"real results: {n}, seq {lo} to {hi}")
            self.assertEqual(n, hi - lo + 1)
            # late: only the real results the stolen login's +10 overtook (at most 9)
            late = [int(r[0]) for r in pg.psql("SELECT seq FROM results WHERE late")]
            print(f"late: {late}")
            self.assertTrue(len(late) <= 9 and all(real["seq"] < q < real["seq"] + 10
                                                   for q in late), late)
            self.assertEqual(pg.psql("SELECT count(*) FROM results WHERE site <> 'e2e' OR "
                                     "gateway <> 'gw1'"), [["0"]])
            self.assertEqual(pg.psql("SELECT seq FROM results WHERE abs(angle_gon - 12.345) "
                                     "< 1e-6"), [[str(real["seq"] + 10)]])
            self.assertEqual(pg.psql("SELECT count(*) FROM gaps"), [["0"]])
            self.assertEqual(pg.psql("SELECT count(*) FROM alarm_events"), [["0"]])
            # a still unit's alarm state is never published: the forged one made none
            self.assertEqual(pg.psql("SELECT count(*) FROM alarm_state"), [["0"]])
            # the states still follow the gateway: not frozen at 2^53 - 1, not "offline"
            t_state = [int(r[0]) for r in pg.psql(
                "SELECT time_ms FROM alarm_state UNION ALL SELECT time_ms FROM unit_status")]
            print(f"states' time_ms: {t_state} (now {int(time.time() * 1000)})")
            self.assertTrue(all(t < int(time.time() * 1000) + 60000 for t in t_state))
            self.assertEqual(pg.psql("SELECT status FROM unit_status"), [["online"]])
            self.assertEqual(sysm.stop("c1"), 0)
        finally:
            close_all([sysm] if sysm else [], pg)
            shutil.rmtree(d, ignore_errors=True)


class ReportPlots(HTMLParser):
    """The plots of a report page as the browser has them: each svg.plot's
    unit, quantity and rows, its polyline's points, its gap marks and events."""

    def __init__(self):
        super().__init__()
        self.plots, self.cur = [], None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "svg" and "plot" in a.get("class", ""):
            self.cur = {"unit": a["data-unit"], "q": a["data-quantity"],
                        "rows": int(a["data-rows"]), "points": 0, "gaps": 0, "events": 0}
            self.plots.append(self.cur)
        elif self.cur is not None and tag == "polyline":
            self.cur["points"] = len(a["points"].split())
            self.cur["declared"] = int(a["data-points"])
        elif self.cur is not None and tag == "rect" and a.get("class") == "gap":
            self.cur["gaps"] += 1
        elif self.cur is not None and tag == "line" and "event" in a.get("class", ""):
            self.cur["events"] += 1

    def handle_endtag(self, tag):
        if tag == "svg":
            self.cur = None


class Report(unittest.TestCase):
    """smamid-centre report, read by a real browser: headless Chromium loads the
    page (no console error), takes a screenshot, and its DOM holds, for each
    unit and quantity, as many points as the database has rows; a gap made in
    the database is drawn, each alarm event is marked on each plot."""

    SCN = ("[unit 1]\nname = slope-A\nnoise_mg = 0.5\nstart = 0 0\nhold = 20\n"
           "creep = 600 30 0\n"
           "[unit 2]\nname = slope-B\nnoise_mg = 0.5\nstart = 2 1\n")

    @staticmethod
    def chromium(*args):
        # as root Chromium needs --no-sandbox; a profile of its own, no network
        return subprocess.run(["chromium", "--headless", "--no-sandbox", "--disable-gpu",
                               "--no-first-run", "--disable-extensions",
                               "--enable-logging=stderr", "--v=0", *args],
                              capture_output=True, text=True, timeout=120)

    def test_a_page_the_browser_draws_as_the_database_says(self):
        sysm = System(BUILD, self.SCN, [("A", 1, []), ("B", 2, [])], factor=10,
                      poll_interval=0.1,
                      extra_units="[alarms]\nchange_x = 0.2 0.5\nrate = 5/1\n"
                                  "rate_window_s = 60\n")
        pg = None
        try:
            pg = Postgres()
            centre = Centre(sysm, pg)
            sysm.start()
            centre.start_subscribed("c1")
            sysm.wait_for(lambda: int(pg.psql("SELECT count(*) FROM results WHERE unit = 'A'")
                                      [0][0]) >= 40 and
                          int(pg.psql("SELECT count(*) FROM alarm_events")[0][0]) >= 1, 120,
                          "40 results of A and an alarm event")
            sysm.stop("gateway")
            time.sleep(1)
            # a gap, made where the report can only have it from the database
            pg.psql("DELETE FROM results WHERE unit = 'A' AND seq BETWEEN 10 AND 12 "
                    "RETURNING seq")
            cfg = centre.write_config("c1", share_group="")
            out = sysm.path("report.html")
            r = subprocess.run([os.path.join(BUILD, "bin", "smamid-centre"), "report", "-c", cfg,
                                "--site", "e2e", "-o", out], capture_output=True, text=True)
            print(r.stderr.strip())
            self.assertEqual(r.returncode, 0, r.stderr)
            print(f"report: {os.path.getsize(out)} bytes")

            dom = self.chromium("--dump-dom", "file://" + out)
            self.assertEqual(dom.returncode, 0, dom.stderr[-2000:])
            console = [ln for ln in dom.stderr.splitlines() if "CONSOLE" in ln]
            self.assertEqual(console, [], "console messages")

            p = ReportPlots()
            p.feed(dom.stdout)
            column = {"change": "change_gon", "angle": "angle_gon",
                      "velocity": "(payload->'velocity'->>'gon_h')",
                      "temperature": "temperature_c"}
            self.assertEqual(len(p.plots), 8)
            for pl in p.plots:
                want = int(pg.psql(f"SELECT count(*) FROM results WHERE site = 'e2e' AND "
                                   f"unit = '{pl['unit']}' AND {column[pl['q']]} IS NOT NULL")
                           [0][0])
                events = int(pg.psql(f"SELECT count(*) FROM alarm_events WHERE unit = "
                                     f"'{pl['unit']}'")[0][0])
                print(f"{pl['unit']} {pl['q']}: {pl['points']} points in the browser, "
                      f"{want} rows; gaps {pl['gaps']}, events {pl['events']}")
                self.assertEqual(pl["rows"], want)
                if want:
                    self.assertEqual((pl["points"], pl["declared"]), (want, want))
                    self.assertEqual(pl["gaps"], 1 if pl["unit"] == "A" else 0)
                    self.assertEqual(pl["events"], events)
            shot = sysm.path("report.png")
            r = self.chromium(f"--screenshot={shot}", "--window-size=1040,2600",
                              "--hide-scrollbars", "file://" + out)
            self.assertEqual(r.returncode, 0, r.stderr[-2000:])
            with open(shot, "rb") as f:
                self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
            print(f"screenshot: {os.path.getsize(shot)} bytes")
            if os.environ.get("SMAMID_REPORT_SHOT"):
                shutil.copy(shot, os.environ["SMAMID_REPORT_SHOT"])
            self.grafana(pg)
        finally:
            close_all([sysm], pg)

    def grafana(self, pg):
        """Every panel's SQL of the shipped Grafana dashboard, and its variables',
        run against the same database with Grafana's macros as Grafana expands
        them: each returns the rows the database has for it."""
        here = os.path.dirname(os.path.abspath(__file__))
        with open(os.path.join(here, "..", "..", "centre", "grafana", "smamid-site.json")) as f:
            dash = json.load(f)

        long_range = ("'2000-01-01T00:00:00Z'", "'2100-01-01T00:00:00Z'")
        now = time.time()
        short_range = tuple(time.strftime("'%Y-%m-%dT%H:%M:%SZ'", time.gmtime(now + d))
                            for d in (-86400, 86400))

        def expand(sql, resolution="rows", rng=long_range):
            return (sql.replace("$site", "e2e").replace("$unit", "A")
                    .replace("$resolution", resolution)
                    .replace("$__timeFilter(time)", f"time BETWEEN {rng[0]} AND {rng[1]}")
                    .replace("$__timeFrom()", rng[0]).replace("$__timeTo()", rng[1]))
        one = "FROM results WHERE site = 'e2e' AND unit = 'A'"
        hours = ("SELECT count(DISTINCT date_trunc('hour', time, 'UTC')) FROM results"
                 " WHERE site = 'e2e' AND unit = 'A' AND {} IS NOT NULL")
        expected = {
            "Units now": 2, "Gateways now": 1,
            "Change since the baseline (gon), ±2σ": f"SELECT count(*) {one} AND change_gon IS "
                                                    "NOT NULL",
            "Tilt (gon), ±2σ": f"SELECT count(*) {one}",
            "Velocity (gon/h)": f"SELECT count(*) {one} AND payload->'velocity' <> 'null'",
            "Temperature (°C)": f"SELECT count(*) {one}",
            "Alarm events": "SELECT count(*) FROM alarm_events WHERE unit = 'A'",
            "Gaps (open settle_s after seen)": 1,  # seq 10-12, deleted above
            "Alarm level now": "SELECT count(*) FROM alarm_state WHERE unit = 'A'",
            "Change since the baseline, hourly (gon): months and years":
                hours.format("change_gon"),
        }
        # the panels with the resolution switch: their rows up to 3 days, their
        # hourly rollups beyond (auto), or as the variable says
        hourly = {
            "Change since the baseline (gon), ±2σ": hours.format("change_gon"),
            "Tilt (gon), ±2σ": hours.format("angle_gon"),
            "Velocity (gon/h)": hours.format("(payload->'velocity'->>'gon_h')::float8"),
            "Temperature (°C)": hours.format("temperature_c"),
        }
        self.assertEqual(sorted(p["title"] for p in dash["panels"]), sorted(expected))
        for p in dash["panels"]:
            want = expected[p["title"]]
            if isinstance(want, str):
                want = int(pg.psql(want)[0][0])
            for t in p["targets"]:
                rows = pg.psql(expand(t["rawSql"]))
                print(f"grafana panel {p['title']!r}: {len(rows)} rows (want {want})")
                self.assertEqual(len(rows), want, t["rawSql"])
                if p["title"] not in hourly:
                    continue
                want_h = int(pg.psql(hourly[p["title"]])[0][0])
                self.assertLess(want_h, want)  # the test's results span fewer hours than rows
                for res, rng, n in (("hourly", long_range, want_h), ("auto", long_range, want_h),
                                    ("auto", short_range, want)):
                    got = len(pg.psql(expand(t["rawSql"], res, rng)))
                    print(f"  resolution {res}, {rng[0]} to {rng[1]}: {got} (want {n})")
                    self.assertEqual(got, n, (res, rng, t["rawSql"]))
        var = {v["name"]: [r[0] for r in pg.psql(expand(v["query"]))]
               for v in dash["templating"]["list"] if v["type"] == "query"}
        self.assertEqual([v["query"] for v in dash["templating"]["list"]
                          if v["name"] == "resolution"], ["auto,rows,hourly"])
        print("grafana variables:", var)
        self.assertIn("e2e", var["site"])
        self.assertEqual(var["unit"], ["A", "B"])


    def test_a_year_drawn_from_the_rollups(self):
        """A unit-year of results, 60 000 at one every 10 minutes written as the
        ingest writes them, with results 30 001 to 30 004 missing, into a
        database made before the rollups: the next start makes them (the
        backfill), and the report draws the unit from them (above 50 000
        results), not from its rows. The browser has each plot standing for
        every result with the quantity, at most 1 000 points, the gap where the
        seq are missing; the rollups are the results' (assert_rollups_exact)."""
        d = tempfile.mkdtemp(prefix="smamid-e2e-year.")
        pg = None
        try:
            pg = Postgres()
            cfg = os.path.join(d, "centre.ini")
            with open(cfg, "w") as f:
                f.write(f"[database]\nconninfo = {pg.conninfo()}\n")
            centre = os.path.join(BUILD, "bin", "smamid-centre")
            subprocess.run([centre, "-c", cfg, "--check-config"], check=True,
                           capture_output=True)
            # on an hour: result i at minute 10 i, so hour k holds i = 6k .. 6k + 5
            # (10 001 hours, the first with 5 and the last with 1), and the missing
            # 30 001-30 004 are inside hour 5 000, which keeps 30 000 and 30 005
            t0 = (int(time.time()) // 3600 - 420 * 24) * 3600000
            # the months they span (the ingest makes one when its first result comes)
            pg.psql(f"SELECT count(smamid_month(m)) FROM generate_series(to_timestamp({t0}"
                    f" / 1000.0), to_timestamp({t0} / 1000.0) + interval '440 days',"
                    " interval '27 days') m")
            pg.psql("INSERT INTO results (site, unit, seq, time_ms, time, gateway, method,"
                    " angle_gon, angle_deg, sigma_gon, change_gon, sigma_change_gon,"
                    " temperature_c, still, saturated, alarm_level, digest, payload)"
                    f" SELECT 'yr', 'Y', i, {t0} + i * 600000::bigint,"
                    f" to_timestamp(({t0} + i * 600000::bigint) / 1000.0), 'gw1', 'x',"
                    " 3 + 0.001 * i / 144, 0, 0.002, 0.001 * i / 144, 0.003,"
                    " 12 + 8 * sin(i * 2 * pi() / 144), true, false, 0, md5(i::text)::uuid,"
                    " '{}'::jsonb"
                    " FROM generate_series(1, 60000) i WHERE i NOT BETWEEN 30001 AND 30004")
            pg.psql("DELETE FROM settings WHERE key = 'rollup_at'")  # as before the rollups
            subprocess.run([centre, "-c", cfg, "--check-config"], check=True,
                           capture_output=True)
            self.assertEqual(pg.psql("SELECT sum(n), count(*) FROM results_hourly"),
                             [["59996", "10001"]])
            out = os.path.join(d, "report.html")
            t = time.monotonic()
            r = subprocess.run([centre, "report", "-c", cfg, "--site", "yr", "-o", out],
                               capture_output=True, text=True)
            print(f"report of a unit-year from the rollups: {time.monotonic() - t:.2f} s, "
                  f"{os.path.getsize(out)} bytes")
            self.assertEqual(r.returncode, 0, r.stderr)
            with open(out) as f:
                page = f.read()
            self.assertIn("59996 results, drawn from 10001 hourly rollups", page)
            # the units table's count and completeness, from the rollups' whole
            # hours and the rows of the range's ends: those of the rows
            self.assertIn(">59996</td><td class=\"lvl1\">100.0 %</td>", page)
            # and for a range that starts and ends inside an hour, around the
            # missing four: the rows' own count and span, exactly
            lo, hi = t0 + 12345678, t0 + 30010 * 600000 - 777777
            n, span = (int(v) for v in pg.psql(
                "SELECT count(*), max(seq) - min(seq) + 1 FROM results WHERE unit = 'Y'"
                f" AND time_ms >= {lo} AND time_ms <= {hi}")[0])
            ranged = os.path.join(d, "ranged.html")
            r = subprocess.run([centre, "report", "-c", cfg, "--site", "yr", "--from",
                                iso_utc(lo), "--to", iso_utc(hi), "-o", ranged],
                               capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            with open(ranged) as f:
                page = f.read()
            print(f"{iso_utc(lo)} to {iso_utc(hi)}: {n} results of a span of {span}")
            self.assertEqual(span - n, 4)
            self.assertIn(f">{n}</td><td class=\"lvl1\">{100 * n / span:.1f} %</td>", page)
            dom = self.chromium("--dump-dom", "file://" + out)
            self.assertEqual(dom.returncode, 0, dom.stderr[-2000:])
            p = ReportPlots()
            p.feed(dom.stdout)
            got = {pl["q"]: pl for pl in p.plots}
            print({q: (pl["rows"], pl["points"], pl["gaps"]) for q, pl in got.items()})
            for q in ("change", "angle", "temperature"):
                self.assertEqual(got[q]["rows"], 59996, q)
                self.assertTrue(0 < got[q]["points"] <= 1000, q)
                self.assertEqual(got[q]["points"], got[q]["declared"], q)
                self.assertEqual(got[q]["gaps"], 1, q)  # seq 30001-30004: hour 5 000
            self.assertEqual(got["velocity"]["rows"], 0)
            # the hour of the missing results says so, and the daily view sums the hours
            self.assertEqual(pg.psql("SELECT sum(missing_within) FROM rollup_hourly"), [["4"]])
            days = (t0 + 60000 * 600000) // 86400000 - (t0 + 600000) // 86400000 + 1
            self.assertEqual(pg.psql("SELECT count(*), sum(n) FROM rollup_daily"),
                             [[str(days), "59996"]])
            assert_rollups_exact(self, pg)
        finally:
            if pg is not None:
                pg.close()
            shutil.rmtree(d, ignore_errors=True)


class Places(unittest.TestCase):
    """Where the units are and what a tilt means on the ground (docs/centre.md,
    Where the units are): the [unit SITE/UNIT] sections into unit_place, the
    displacement of each unit's top and a borehole chain's cumulative profile
    against values computed by hand, a unit the site does not list rejected,
    and the report's plan and profile drawn from them."""

    def test_displacement_and_chain_profile(self):
        import math
        sysm = System(BUILD, STILL3, [("A", 1, [])])
        pg = None
        try:
            pg = Postgres()
            centre = Centre(sysm, pg)
            sysm.start_broker()
            path = centre.write_config("c1", share_group="")
            with open(path, "a") as f:
                f.write("[site s]\ngateways = gw\n"
                        # a borehole: U1 at 10 m, U2 at 8 m, each a 2-m segment, moving east
                        "[unit s/U1]\ngrid = 100 200 812\nazimuth_deg = 90\nlever_m = 2\n"
                        "chain = BH1\ndepth_m = 10\n"
                        "[unit s/U2]\ngrid = 100 200 812\nazimuth_deg = 90\nlever_m = 2\n"
                        "chain = BH1\ndepth_m = 8\n"
                        # on the surface, a 1.5-m post leaning north-east
                        "[unit s/U3]\ngrid = 130 180 815\nazimuth_deg = 45\nlever_m = 1.5\n")
            sysm._spawn("c1", [os.path.join(BUILD, "bin", "smamid-centre"), "-c", path],
                        "c1.log")
            sysm.wait_for(lambda: "subscribed to" in sysm.log("c1.log"), 30, "the ingest")
            changes = {"U1": 0.5, "U2": 1.0, "U3": -0.25, "U9": 0.1}
            for unit, change in changes.items():
                m = json.loads(tilt("s", unit, 1))
                m["change"] = {"gon": change, "deg": change * 0.9, "sigma_gon": 0.001}
                subprocess.run(["mosquitto_pub", "-h", "127.0.0.1", "-p", str(sysm.port), "-q",
                                "1", "-t", f"smamid/v1/s/{unit}/tilt", "-m", json.dumps(m)],
                               check=True)
            sysm.wait_for(lambda: pg.psql("SELECT count(*) FROM results") == [["3"]] and
                          pg.psql("SELECT count(*) FROM rejected") == [["1"]], 20,
                          "three results and one reject")
            self.assertEqual(pg.psql("SELECT reason FROM rejected"),
                             [["unit: U9 is not one of site s's (its [unit s/...] sections)"]])
            d = {r[0]: [float(x) for x in r[1:]] for r in pg.psql(
                "SELECT unit, displacement_mm, sigma_mm, north_mm, east_mm FROM displacement")}
            # by hand: Δ = L sin θ, 1 gon = 0.9 degree; sin(0.45°) = 0.0078539008,
            # sin(0.9°) = 0.0157073173, sin(-0.225°) = -0.0039269808;
            # σ = L cos θ σ_θ = 2000 mm x 1.5708e-5 rad = 0.0314 mm
            hand = {"U1": (15.70780, 0.031415, 0.0, 15.70780),
                    "U2": (31.41463, 0.031412, 0.0, 31.41463),
                    "U3": (-5.89047, 0.023562, -4.16519, -4.16519)}
            for unit, want in hand.items():
                print(unit, "displacement, sigma, north, east (mm):", d[unit])
                for got, w in zip(d[unit], want):
                    self.assertAlmostEqual(got, w, places=4)
            prof = [r for r in pg.psql("SELECT unit, depth_m, cumulative_east_mm, "
                                       "cumulative_mm, cumulative_sigma_mm FROM "
                                       "chain_profile('s', 'BH1', now())")]
            print("chain BH1:", prof)
            # from the foot up: U1 alone, then U1 + U2 = 47.12243 mm, sigma in quadrature
            self.assertEqual([p[0] for p in prof], ["U1", "U2"])
            self.assertAlmostEqual(float(prof[0][3]), 15.70780, places=4)
            self.assertAlmostEqual(float(prof[1][2]), 15.70780 + 31.41463, places=4)
            self.assertAlmostEqual(float(prof[1][4]), math.hypot(0.031415, 0.031412), places=5)
            # the report draws them
            out = sysm.path("r.html")
            r = subprocess.run([os.path.join(BUILD, "bin", "smamid-centre"), "report", "-c", path,
                                "--site", "s", "-o", out], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            with open(out) as f:
                page = f.read()
            arrows = re.findall(r'class="arrow" [^>]*data-north-mm="([-0-9.]+)" '
                                r'data-east-mm="([-0-9.]+)"', page)
            self.assertEqual(len(arrows), 3)
            self.assertIn(("-4.165", "-4.165"), arrows)
            points = re.findall(r'class="profile-point"[^>]*data-unit="(\w+)" '
                                r'data-cumulative-mm="([-0-9.]+)"', page)
            self.assertEqual(points, [("U1", "15.7078"), ("U2", "47.1224")])
            # and what it refused of the site, by the field its reason names
            self.assertRegex(page,
                             r'(?s)<table class="rejected">.*<td class="l">unit</td><td>1</td>')
            self.assertEqual(sysm.stop("c1"), 0)
        finally:
            close_all([sysm], pg)


if __name__ == "__main__":
    unittest.main(verbosity=2)
