# SPDX-License-Identifier: MIT
"""smamid-gateway end to end, with a real broker, a real pseudo-terminal bus,
the simulated units and a real subscriber (mosquitto_sub).

usage: test_gateway_e2e.py BUILD_DIR [unittest args, e.g. Paper]"""

import collections
import math
import os
import random
import shutil
import signal
import subprocess
import sys
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from system import System, calibration_file, issue_cert, make_ca, validate_messages  # noqa: E402

BUILD = sys.argv.pop(1) if len(sys.argv) > 1 else "build/host"
SCENARIOS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "examples", "scenarios")


def run_simulated(scenario, units, end_s):
    """SCENARIO's units polled until END_S simulated seconds (at twice real time,
    a poll every 0.25 s): the System, still running (the caller closes it), and
    the results so far."""
    sysm = System(BUILD, scenario, units, factor=2, poll_interval=0.25)
    try:
        sysm.start()
        sysm.wait_for(lambda: sysm.sim_time() > end_s, end_s / 2 + 30, f"{end_s} s simulated")
    except BaseException:
        sysm.close()
        raise
    return sysm, sysm.tilts()


def seq_report(tilts):
    """Per-unit sequence numbers: what is missing between 1 and the highest, and duplicates."""
    seen = collections.defaultdict(list)
    for m in tilts:
        seen[m["unit"]].append(m["seq"])
    report = {}
    for unit, seqs in seen.items():
        top = max(seqs)
        missing = sorted(set(range(1, top + 1)) - set(seqs))
        dups = len(seqs) - len(set(seqs))
        report[unit] = (top, missing, dups)
    return report


class Paper(unittest.TestCase):
    """The paper's variometric test through the whole system."""

    UNITS = {  # as in examples/scenarios/paper-test.scn
        "FU28": (1, (1.2, -0.8, 1.5), (1100, 900, -1000)),
        "FU29": (2, (-1.0, 1.1, -0.9), (800, -1200, 1200)),
        "FU30": (3, (0.9, 1.3, 1.1), (-900, 1000, 900)),
    }

    def test_angles_within_uncertainty_and_mean_deviation(self):
        # The σ of a result is that of the noise and the rounding. The paper's
        # scenario also gives its units the errors no σ covers and a calibration
        # of bias and scale does not remove (cross-axis, mounting, self-heating,
        # settling: docs/unit-sim.md); this test of the uncertainty leaves them out.
        with open(os.path.join(SCENARIOS, "paper-test.scn")) as f:
            scenario = "".join(ln for ln in f if not ln.startswith(
                ("cross_ppm", "mount_gon", "warmup", "bias_tc_mg_per_c", "settle")))
        units = []
        sysm = System(BUILD, scenario, [], factor=5, poll_interval=0.05)
        try:
            for name, (addr, bias, scale) in self.UNITS.items():
                cal = sysm.path(f"{name}.cal")
                calibration_file(cal, bias, scale)
                # the part's noise (the scenario's noise_mg): the gateway
                # de-quantizes each window's mean and its σ holds
                units.append((name, addr, ["method = x", f"calibration = {cal}",
                                           "noise_mg = 0.1"]))
            with open(sysm.path("gateway.ini"), "a") as f:
                for name, addr, extra in units:
                    f.write("\n".join([f"[unit {name}]", "bus = line", f"address = {addr}"] +
                                      extra) + "\n")
            sysm.start()
            # 17 plateaus of 15 s: 255 s simulated, 51 s at 5x
            sysm.wait_for(lambda: sysm.sim_time() > 256, 120, "the end of the scenario")
            time.sleep(1)
            devs = collections.defaultdict(list)
            outside = inside2 = 0
            checked = 0
            sigmas = []
            for m in sysm.tilts():
                k = m["unit_window_seq"]
                # window k spans [k-1, k) s; plateau j holds from 15 j to 15 j + 12 s
                j = (k - 1) // 15
                if not (k - 1 >= 15 * j and k <= 15 * j + 12) or j > 16 or m["change"] is None:
                    continue
                dev = m["change"]["gon"] - j
                checked += 1
                if abs(dev) > 3 * m["change"]["sigma_gon"]:
                    outside += 1
                inside2 += abs(dev) <= 2 * m["change"]["sigma_gon"]
                sigmas.append(m["change"]["sigma_gon"])
                devs[(m["unit"], j)].append(dev)
            plateau_dev = [abs(sum(v) / len(v)) for (u, j), v in devs.items() if j > 0]
            mean_dev = sum(plateau_dev) / len(plateau_dev)
            print(f"{checked} still windows, {100 * inside2 / checked:.1f} % within 2 sigma, "
                  f"{outside} outside 3 sigma; "
                  f"uni-axial mean deviation {mean_dev:.4f} gon over {len(plateau_dev)} "
                  f"plateaus (paper: 0.05)")
            self.assertGreater(checked, 3 * 17 * 9)
            self.assertEqual(len(plateau_dev), 3 * 16)
            self.assertLessEqual(outside, checked // 100)
            # At 0.1 count of noise (0.1 mg on a 12-bit part) a window's mean
            # sits on one code, whose plateau cannot place the truth: its σ
            # covers every place on it (the library's Monte Carlo: 97-99 %
            # within 2σ averaged over the places at 0.1 count, at least 93 % at
            # each, docs/calibration.md); the windows of one plateau share their
            # place, so 48 plateaus tell the share to about +-3 %.
            self.assertGreaterEqual(inside2 / checked, 0.90)
            # and knowing the part's noise must make the σ smaller than not
            # knowing it: a change of two means each flat over ±½ count, σ
            # √2·q/√12, q one count (1e6/1024 µg) as an angle, asin's slope at
            # the largest tilt (16 gon) (before issue 30's rule: 96 % within
            # 2σ; without noise_mg: 100 %, mean deviation 0.015 gon)
            q_gon = 1 / 1024 * 200 / math.pi / math.cos(16 * math.pi / 200)
            sigmas.sort()
            median = sigmas[len(sigmas) // 2]
            print(f"median sigma of a change {median:.4f} gon, without the noise "
                  f"{q_gon * math.sqrt(2 / 12):.4f}")
            self.assertLess(median, q_gon * math.sqrt(2 / 12))
            self.assertLessEqual(mean_dev, 0.05)
            self.validate_against_schemas(sysm.messages())
            # the same keys without [alarms] (null), and σ in degrees too: 1 gon is
            # 0.9 degree exactly, each rounded to the micro-degree
            for m in sysm.tilts():
                self.assertEqual((m["alarm"], m["velocity"], m["forecast"]), (None, None, None))
                self.assertLessEqual(abs(m["angle"]["sigma_deg"] - 0.9 * m["angle"]["sigma_gon"]),
                                     1.5e-6)
        finally:
            sysm.close()

    def validate_against_schemas(self, messages):
        """Every message a monitoring centre got validates against docs/schemas/."""
        counts = validate_messages(messages)
        print(f"validated against the JSON schemas: {dict(counts)}")
        self.assertGreater(counts["tilt"], 0)
        self.assertGreater(counts["unit-status"], 0)
        self.assertGreater(counts["gateway-status"], 0)


STILL3 = "".join(f"\n[unit {a}]\nnoise_mg = 1\nstart = 5 0\n" for a in (1, 2, 3))


class Durability(unittest.TestCase):
    """Nothing lost through a broker outage and through a SIGKILL of the gateway."""

    def test_broker_outage_and_gateway_kill(self):
        sysm = System(BUILD, STILL3, [("A", 1, []), ("B", 2, []), ("C", 3, [])], factor=4,
                      poll_interval=0.1)
        try:
            sysm.start()
            sysm.wait_for(lambda: len(sysm.tilts()) > 30, 30, "the first results")
            sysm.stop("broker")
            stored_during = sysm.outbox_count()
            time.sleep(15)
            backlog = sysm.outbox_count()
            print(f"broker down 15 s: outbox {stored_during} -> {backlog} messages")
            self.assertGreater(backlog, stored_during + 100)
            sysm.start_broker()
            time.sleep(8)
            sysm.stop("gateway", signal.SIGKILL)
            time.sleep(2)
            sysm.start_gateway()
            time.sleep(8)
            sysm.stop("sim")  # no more windows: let the outbox drain
            sysm.wait_for(lambda: sysm.outbox_count() == 0, 60, "the outbox to drain")
            time.sleep(2)
            rep = seq_report(sysm.tilts())
            for unit, (top, missing, dups) in sorted(rep.items()):
                print(f"unit {unit}: sequence 1..{top}, {len(missing)} missing, "
                      f"{dups} duplicates")
                self.assertEqual(missing, [], f"unit {unit} lost results")
                self.assertGreater(top, 100)
            self.assertEqual(set(rep), {"A", "B", "C"})
            self.assertEqual(sysm.stop("gateway"), 0)
        finally:
            sysm.close()


class Faults(unittest.TestCase):
    """A dead unit stalls nobody; garbled frames and exceptions are survived."""

    # three units, D dead from 10 s to 30 s; G garbles its replies later
    SCENARIO = ("\n[unit 1]\nnoise_mg = 1\n"
                "\n[unit 2]\nnoise_mg = 1\nfault = dead 10 30\n"
                "\n[unit 3]\nnoise_mg = 1\nfault = crc 32 36\nfault = exception 38 42\n")

    def test_dead_unit_and_bad_frames(self):
        sysm = System(BUILD, self.SCENARIO, [("A", 1, []), ("D", 2, []), ("G", 3, [])],
                      factor=2, poll_interval=0.2)
        try:
            sysm.start()
            sysm.wait_for(lambda: sysm.sim_time() > 50, 60, "50 s simulated")
            tilts = sysm.tilts()
            # the other two: one window per simulated second each; count those from
            # 12 s to 28 s, while D is dead
            for other in ("A", "G"):
                got = {m["unit_window_seq"] for m in tilts if m["unit"] == other}
                rate = len([k for k in got if 12 <= k < 28]) / 16.0
                print(f"unit {other} kept {100 * rate:.0f} % of its windows while D was dead")
                self.assertGreaterEqual(rate, 0.95)

            st = sysm.statuses("D")
            off = [m for m in st if m["status"] == "offline"]
            on_after = [m for m in st if m["status"] == "online" and off and
                        m["time_ms"] > off[0]["time_ms"]]
            self.assertTrue(off, "D never reported offline")
            self.assertTrue(on_after, "D never reported online again")
            # offline within two cycles of the fault's start (10 s simulated, 5 s of wall
            # time): two cycles of 0.2 s plus the timeout of 0.2 s (and a margin)
            late_s = off[0]["time_ms"] / 1000.0 - (sysm.sim_started_wall + 10 / sysm.factor)
            print(f"D offline {late_s:.2f} s after it died; counters {off[-1]['counters']}")
            self.assertLess(late_s, 2 * 0.2 + 2 * 0.2 + 0.2)

            g = sysm.statuses("G")
            last = g[-1]
            print(f"G: {last['status']}, counters {last['counters']}")
            self.assertGreater(last["counters"]["crc_errors"], 0)
            self.assertGreater(last["counters"]["exceptions"], 0)
            self.assertEqual(last["status"], "online")
            g_windows = {m["unit_window_seq"] for m in tilts if m["unit"] == "G"}
            self.assertTrue(any(k > 44 for k in g_windows), "G's results did not resume")
            self.assertIsNone(sysm.procs["gateway"].poll(), "the gateway died")
        finally:
            sysm.close()


class Hostile(unittest.TestCase):
    """Units that misbehave on the line cost the others under 5 % of their
    windows (issue 11, point 2): each hostile unit is reported and backed off
    so that it takes at most 1 % of the line's time (docs/gateway.md,
    Polling). Before this, the issue measured the others' rate at 0.50 beside
    a late unit or trailing bytes and 0.09 beside a dripping one."""

    HOSTILE = [  # name, address, scenario lines, what its status must say
        ("late", 3, "fault = late 0 - 260", "late"),
        ("trailing", 4, "fault = trailing 0 - 12", None),
        ("drip", 5, "fault = drip 0 - 100", "incomplete reply"),
        ("garbage", 6, "fault = garbage 0 - 20", "error"),
        ("count", 7, "fault = wrong_count 0 -", "expected"),
        ("version", 8, "map_version = 7", "map version"),
        ("extreme", 9, "fault = implausible 0 -", "implausible"),
        ("other", 10, "fault = wrong_address 0 -", "a reply from address 11"),
    ]

    def test_hostile_units_cost_the_others_little(self):
        # B is a unit of register map version 1 (an averaged block of 22
        # registers, without the halves): read as before, not a hostile one
        scenario = "\n[unit 1]\nnoise_mg = 1\n\n[unit 2]\nnoise_mg = 1\nmap_version = 1\n" + "".join(
            f"\n[unit {a}]\nnoise_mg = 1\n{line}\n" for _, a, line, _ in self.HOSTILE)
        units = [("A", 1, []), ("B", 2, [])] + [(n, a, []) for n, a, _, _ in self.HOSTILE]
        end_s = 130  # simulated; 65 s of wall time
        sysm, tilts = run_simulated(scenario, units, end_s)
        try:
            # one window a simulated second each; after the first 30 s, when every
            # hostile unit has been met once (a unit must be asked to be found out,
            # and a dripping one holds the line for its whole reply, 4 s)
            for other in ("A", "B"):
                got = {m["unit_window_seq"] for m in tilts if m["unit"] == other}
                steady = len([k for k in got if 30 <= k < end_s - 5]) / (end_s - 35)
                whole = len([k for k in got if 2 <= k < end_s - 5]) / (end_s - 7)
                print(f"unit {other}: {100 * steady:.1f} % of its windows after 30 s, "
                      f"{100 * whole:.1f} % over the run")
                self.assertGreaterEqual(steady, 0.95)
            for name, _, _, says in self.HOSTILE:
                st = sysm.statuses(name)
                last = st[-1] if st else {}
                reasons = sorted({m["reason"] for m in st if m["status"] != "online"})
                print(f"{name}: {last.get('status')}, {reasons}, counters {last.get('counters')}")
                if says is None:
                    continue
                self.assertTrue(any(says in r for r in reasons), (name, reasons))
                self.assertFalse([m for m in tilts if m["unit"] == name], f"{name} published")
            # the unit whose replies trail junk is still read (its replies are
            # good); the junk is dropped, counted and said once. It is the hostile
            # one, not the healthy A and B: a burst of its junk over 50 ms holds it
            # off (gw_blame, hold_off) and a reply its junk runs into is lost, so
            # it keeps most of its windows, not their 95 % (three CI runs kept 90
            # of 95 and failed at 95 %: the bursts fall where the wall clock puts
            # them)
            trailing = {m["unit_window_seq"] for m in tilts if m["unit"] == "trailing"}
            self.assertGreaterEqual(len([k for k in trailing if 30 <= k < end_s - 5]),
                                    0.85 * (end_s - 35))
            self.assertGreater(sysm.statuses("trailing")[-1]["counters"]["stray_bytes"], 0)
            self.assertEqual(sysm.log("gateway.log").count("bytes after its reply"), 1)
            self.assertGreater(sysm.statuses("drip")[-1]["counters"]["line_busy_ms"], 3000)
            self.assertIsNone(sysm.procs["gateway"].poll(), "the gateway died")
        finally:
            sysm.close()


class SlowDrip(unittest.TestCase):
    """A unit that replies one byte every 450 ms, slower than any response
    timeout (the issue "Nothing forged, nothing stuck", point 4): its bytes land
    in the next unit's exchange, garble that unit's request, and every good unit
    was blamed for one of its bytes ("incomplete reply (1 of 49 bytes ...)") and
    backed off: four good units delivered 2 results in 100 s. The dripping unit
    is the one whose silence never comes: its bytes are put down to it, nobody
    is asked until the line is quiet, and only it is backed off."""

    def test_slow_drip_costs_the_others_little(self):
        good = ["A", "B", "C", "D"]
        scenario = "".join(f"\n[unit {a}]\nnoise_mg = 1\n" for a in range(1, 5)) + \
            "\n[unit 5]\nnoise_mg = 1\nfault = drip 0 - 450\n"
        units = [(n, a, []) for a, n in enumerate(good, 1)] + [("DRIP", 5, [])]
        end_s = 170  # simulated; 85 s of wall time
        sysm, tilts = run_simulated(scenario, units, end_s)
        try:
            # one window a simulated second each; from 60 s on: the dripping unit's
            # first reply (its identity, 37 bytes at 450 ms: 17 s of wall time, 33
            # simulated) holds the line whatever anyone does, once
            for u in good:
                got = {m["unit_window_seq"] for m in tilts if m["unit"] == u}
                steady = len([k for k in got if 60 <= k < end_s - 5]) / (end_s - 65)
                print(f"unit {u}: {100 * steady:.1f} % of its windows after 60 s "
                      f"({len(got)} in all)")
                self.assertGreaterEqual(steady, 0.95)
            st = sysm.statuses("DRIP")
            reasons = sorted({m["reason"] for m in st if m["status"] != "online"})
            print(f"DRIP: {reasons}, counters {st[-1]['counters'] if st else None}")
            self.assertTrue(any("incomplete reply" in r for r in reasons), reasons)
            for u in good:
                blamed = sorted({m["reason"] for m in sysm.statuses(u) if m["status"] == "offline"})
                self.assertEqual(blamed, [], f"{u} blamed for the drip")
        finally:
            sysm.close()


class FullDisk(unittest.TestCase):
    """A disk that something else fills while the gateway runs, with the broker
    up (issue 11, point 1): a real tmpfs under the store, filled to the last
    byte by another file. The gateway keeps free pages inside its file while
    the disk has room, and meets SQLITE_FULL by reusing and then giving back
    the WAL and by dropping stored raw first (docs/gateway.md, Durability):
    results and alarm events are still delivered and the action runs."""

    @staticmethod
    def tmpfs(sysm, size):
        """A tmpfs of SIZE under the system's folder, or the test skipped."""
        disk = sysm.path("disk")
        os.mkdir(disk)
        mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "smamid-e2e", disk],
                                 capture_output=True, text=True)
        if mounted.returncode != 0:
            sysm.close()
            # not a pass: ctest reports the test as skipped (SKIP_RETURN_CODE 77)
            print(f"SKIPPED: cannot mount a tmpfs here ({mounted.stderr.strip()}); this test "
                  "needs root with CAP_SYS_ADMIN")
            sys.exit(77)
        return disk

    @staticmethod
    def unmount(sysm, disk):
        # the processes first (they hold files on the tmpfs), then the mount, then
        # the directory: a mount point cannot be removed
        for name in ("gateway", "sim", "sub", "socat", "broker"):
            sysm.stop(name)
        subprocess.run(["umount", disk], capture_output=True)
        sysm.close()

    def test_full_disk_keeps_alarms_and_results_flowing(self):
        action = os.path.join(os.path.dirname(os.path.abspath(__file__)), "capture-action")
        scenario = "".join(f"\n[unit {a}]\nnoise_mg = 1\n" for a in (1, 2, 3)) + \
            "\n[unit 4]\nnoise_mg = 1\nfault = dead 40 -\n"
        units = [(n, a, ["raw = yes"]) for n, a in (("A", 1), ("B", 2), ("C", 3), ("D", 4))]
        sysm = System(BUILD, scenario, units, factor=2, poll_interval=0.2,
                      extra_units=f"[alarms]\noffline_s = 2\naction = {action} {{dir}}\n")
        disk = self.tmpfs(sysm, "32m")
        os.mkdir(sysm.path("actions"))
        try:
            with open(sysm.path("gateway.ini")) as f:
                text = f.read()
            text = text.replace(f"path = {sysm.path('outbox.sqlite')}",
                                f"path = {disk}/outbox.sqlite")
            with open(sysm.path("gateway.ini"), "w") as f:
                f.write(text.replace("{dir}", sysm.path("actions")))
            sysm.start()
            sysm.wait_for(lambda: len(sysm.tilts("A")) >= 5, 30, "A's first results")
            # another file takes every byte left
            with open(os.path.join(disk, "filler"), "wb") as f:
                try:
                    while True:
                        f.write(b"\0" * 65536)
                        f.flush()
                except OSError as e:
                    print(f"filler stopped: {e}")
            full_at = time.time()
            df = subprocess.run(["df", "-k", disk], capture_output=True, text=True).stdout
            print(df)
            self.assertEqual(os.statvfs(disk).f_bavail, 0, df)
            # D dies at 40 s simulated: its offline alarm is raised, delivered, and acted on
            sysm.wait_for(lambda: sysm.sim_time() > 40, 60, "D's death")
            sysm.wait_for(lambda: any(m.get("quantity") == "offline" and m.get("kind") == "raise"
                                      for t, m in sysm.messages() if t.endswith("D/alarm/event")),
                          30, "D's offline alarm event")
            sysm.wait_for(lambda: os.listdir(sysm.path("actions")), 10, "the alarm's action")
            # results made after the disk filled keep arriving, for every live unit, for
            # longer than the file's reserve and the RAM could hold raw
            t_end = time.time() + 20
            for u in ("A", "B", "C"):
                sysm.wait_for(lambda: len([m for m in sysm.tilts(u)
                                           if m["time_ms"] / 1000 > full_at + 25]) >= 5,
                              t_end + 20 - time.time(), f"{u}'s results 25 s after the disk filled")
            log = sysm.log("gateway.log")
            print("\n".join(line for line in log.splitlines() if "store" in line)[:3000])
            self.assertIsNone(sysm.procs["gateway"].poll(), "the gateway died")
        finally:
            self.unmount(sysm, disk)

    def test_backlog_refilling_the_disk_still_delivers(self):
        # The issue "Nothing forged, nothing stuck", point 1, in short: a small
        # store disk filled by another file; the broker up, down and up while it is
        # full (what is made meanwhile waits in memory, raw dropped first); then the
        # file gives a megabyte back, less than the backlog in memory, which is
        # written and fills the disk again by itself. Before: no delete could be made on the full disk (a DELETE needs
        # room in the WAL), the acknowledged ids were forgotten and sent again and
        # again, and new results stopped. Now: every message still goes out, is sent
        # once (a re-send only after a lost link), and the outbox drains.
        names = "ABCD"
        scenario = "".join(f"\n[unit {a}]\nnoise_mg = 1\n" for a in range(1, 5))
        units = [(n, a, ["raw = yes"]) for a, n in enumerate(names, 1)]
        sysm = System(BUILD, scenario, units, factor=4, poll_interval=0.1)
        disk = self.tmpfs(sysm, "16m")
        store = os.path.join(disk, "outbox.sqlite")

        def outbox():
            import sqlite3
            try:
                db = sqlite3.connect(f"file:{store}?mode=ro", uri=True, timeout=5)
                n = db.execute("SELECT count(*) FROM outbox").fetchone()[0]
                db.close()
                return n
            except Exception:
                return -1
        try:
            with open(sysm.path("gateway.ini")) as f:
                text = f.read()
            with open(sysm.path("gateway.ini"), "w") as f:
                # a cap of 2 MB: the free pages the store keeps inside its file for a
                # full disk are then 512 kB, which this test's backlog outgrows
                f.write(text.replace(f"path = {sysm.path('outbox.sqlite')}",
                                     f"path = {store}\nmax_mb = 2"))
            sysm.start()
            try:
                sysm.wait_for(lambda: len(sysm.tilts("A")) >= 5, 30, "A's first results")
            except AssertionError:
                print(sysm.log("gateway.log")[-3000:])
                raise
            filler = os.path.join(disk, "filler")
            with open(filler, "wb") as f:
                try:
                    while True:
                        f.write(b"\0" * 65536)
                        f.flush()
                except OSError:
                    pass
            self.assertEqual(os.statvfs(disk).f_bavail, 0)
            time.sleep(25)
            sysm.stop("broker")
            time.sleep(25)
            sysm.start_broker()
            time.sleep(25)
            # a megabyte back: less than what waits in memory, which refills it
            with open(filler, "r+b") as f:
                f.truncate(os.path.getsize(filler) - (1 << 20))
            freed_at = time.time()
            # the backlog refills the disk; the results made from now on must come,
            # for every unit; then, with no more made, the outbox must drain
            def late(u):
                return len([m for m in sysm.tilts(u) if m["time_ms"] / 1000 > freed_at + 20])
            waits = [(lambda: all(late(u) >= 5 for u in names), 90,
                      "every unit's results made 20 s after the disk was freed"),
                     (lambda: outbox() == 0, 90, "the outbox to drain")]
            failed = None
            for k, (cond, timeout, what) in enumerate(waits):
                try:
                    sysm.wait_for(cond, timeout, what)
                except AssertionError as e:
                    failed = failed or e
                if k == 0:
                    sysm.stop("sim")  # no more windows
            stuck = outbox()
            with open(sysm.path("messages.txt"), errors="replace") as f:
                sent = collections.Counter(  # status is retained: the broker gives it again
                    line for line in f if "/status " not in line)
            resent = sum(n - 1 for n in sent.values())
            log = sysm.log("gateway.log")
            lines = [ln for ln in log.splitlines() if "store" in ln]
            print("\n".join(lines[:12] + ["..."] + lines[-12:]))
            print(f"delivered {len(sent)} distinct messages "
                  f"({os.path.getsize(sysm.path('messages.txt'))} bytes), re-sent {resent}, "
                  f"stuck {stuck}; results made 20 s after the disk was freed: "
                  f"{[late(u) for u in names]}")
            rep = seq_report(sysm.tilts())
            for unit, (top, missing, dups) in sorted(rep.items()):
                print(f"unit {unit}: results 1..{top}, {len(missing)} missing, {dups} duplicates")
            if failed:
                raise failed
            # a re-send only where a PUBACK was lost with a link: one broker outage
            # re-sends at most what was in flight (docs/gateway.md, Durability)
            self.assertLessEqual(resent, 64)
            self.assertEqual(stuck, 0)
            self.assertIsNone(sysm.procs["gateway"].poll(), "the gateway died")
        finally:
            self.unmount(sysm, disk)


class Restarts(unittest.TestCase):
    """kill -9 of the gateway, ten times at random moments, beside a unit that
    replies late (issue 11, point 2): a reply in flight when the gateway dies
    is drained by the next one, and a late reply is blamed on its sender, so
    no good unit is ever reported offline. Before, after 3 of 10 restarts
    every unit showed "protocol error" for 8 to 107 s."""

    def test_kills_beside_a_late_unit_leave_the_good_ones_online(self):
        scenario = "".join(f"\n[unit {a}]\nnoise_mg = 1\n" for a in (1, 2, 3)) + \
            "\n[unit 4]\nnoise_mg = 1\nfault = late 0 - 260\n"
        units = [("A", 1, []), ("B", 2, []), ("C", 3, []), ("L", 4, [])]
        sysm = System(BUILD, scenario, units, factor=2, poll_interval=0.2)
        rng = random.Random(11)
        try:
            sysm.start()
            for k in range(10):
                sysm.wait_for(lambda: all(sysm.statuses(u) for u in "ABC"), 20, "the units")
                time.sleep(rng.uniform(0.5, 2.5))
                sysm.stop("gateway", signal.SIGKILL)
                time.sleep(rng.uniform(0, 0.3))
                sysm.start_gateway()
            time.sleep(5)
            for u in "ABC":
                bad = [m["reason"] for m in sysm.statuses(u) if m["status"] != "online"]
                print(f"{u}: {len(sysm.statuses(u))} statuses, not online: {bad}")
                self.assertEqual(bad, [], f"{u} reported offline")
            late = {m["reason"] for m in sysm.statuses("L") if m["status"] != "online"}
            print(f"L: {sorted(late)}")
            self.assertTrue(late)
            self.assertIsNone(sysm.procs["gateway"].poll(), "the gateway died")
        finally:
            sysm.close()


class Implausible(unittest.TestCase):
    """A unit reporting what no sensor can (1073 g, 2147483 °C, 2^32 − 1 samples)
    is reported, nothing of it is published as a tilt, the others go on, and
    it is published again when it makes sense again (issue 11, point 8)."""

    def test_implausible_windows_are_not_published(self):
        sysm = System(BUILD, "\n[unit 1]\nnoise_mg = 1\n"
                             "\n[unit 2]\nnoise_mg = 1\nfault = implausible 8 16\n",
                      [("A", 1, []), ("P", 2, [])], factor=2, poll_interval=0.2)
        try:
            sysm.start()
            sysm.wait_for(lambda: sysm.sim_time() > 24, 40, "24 s simulated")
            # P's windows after the fault publish again
            sysm.wait_for(lambda: any(m["unit_window_seq"] > 18 for m in sysm.tilts("P")), 20,
                          "P's results after the fault")
            p = {m["unit_window_seq"] for m in sysm.tilts("P")}
            a = {m["unit_window_seq"] for m in sysm.tilts("A")}
            # window k closes at k s: those closing inside 8..16 s are the fault's
            inside = sorted(k for k in p if 9 <= k <= 16)
            print(f"P published {sorted(p)}; A kept {len([k for k in a if 9 <= k <= 16])} of 8")
            self.assertEqual(inside, [])
            for m in sysm.tilts("P"):
                self.assertLess(abs(m["acc_g"]["x"]), 2, m)
            self.assertGreaterEqual(len([k for k in a if 9 <= k <= 16]), 8 * 0.95)
            reasons = [m.get("reason", "") for m in sysm.statuses("P") if m["status"] == "fault"]
            print(f"P's status: {reasons[:1]}")
            self.assertTrue(any("implausible" in r for r in reasons), sysm.statuses("P"))
            self.assertEqual(sysm.statuses("P")[-1]["status"], "online")
            log = sysm.log("gateway.log")
            self.assertEqual(log.count("not published"), 1, log)
            self.assertIn("plausible again", log)
        finally:
            sysm.close()


class Idle(unittest.TestCase):
    """The main thread sleeps until there is work, also while the broker is
    away. A loop that spins on a deadline nothing moves (5d6dbfb did, during
    every outage) takes a whole core; the gateway takes about 0.2 %. The bound
    is the CPU time the kernel counted, with a margin of 100 either way: a
    guard against a busy loop, not a measure of speed (scripts/bench-gateway)."""

    def test_no_busy_loop_while_the_broker_is_away(self):
        sysm = System(BUILD, "[unit 1]\nnoise_mg = 1\n", [("A", 1, [])], factor=1,
                      poll_interval=1.0)
        try:
            sysm.start()
            sysm.wait_for(lambda: len(sysm.tilts("A")) >= 2, 20, "results")
            sysm.stop("broker")
            pid = sysm.procs["gateway"].pid
            ticks = os.sysconf("SC_CLK_TCK")

            def cpu_s():
                with open(f"/proc/{pid}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
                return (int(fields[11]) + int(fields[12])) / ticks

            time.sleep(2)
            c0, t0 = cpu_s(), time.monotonic()
            time.sleep(10)
            share = (cpu_s() - c0) / (time.monotonic() - t0)
            print(f"gateway CPU with the broker away: {100 * share:.2f} % of a core")
            self.assertLess(share, 0.2)
            self.assertIsNone(sysm.procs["gateway"].poll(), "the gateway died")
        finally:
            sysm.close()


class Operation(unittest.TestCase):
    """SIGHUP reloads (an invalid file is refused, the old one kept; a change
    only a restart applies is refused by name; the rest applies); SIGTERM
    flushes, publishes offline and exits 0."""

    def test_reload_and_stop(self):
        sysm = System(BUILD, "[unit 1]\nnoise_mg = 1\nstart = 5 0\n", [("A", 1, ["method = x"])],
                      factor=2, poll_interval=0.2)
        try:
            sysm.start()
            sysm.wait_for(lambda: len(sysm.tilts("A")) >= 3, 20, "results")
            with open(sysm.path("gateway.ini")) as f:
                good = f.read()
            with open(sysm.path("gateway.ini"), "w") as f:
                f.write(good.replace("[gateway]", "[gateway]\nwibble = 1"))
            sysm.procs["gateway"].send_signal(signal.SIGHUP)
            sysm.wait_for(lambda: "reload refused" in sysm.log("gateway.log"), 10, "the refusal")
            n = len(sysm.tilts("A"))
            sysm.wait_for(lambda: len(sysm.tilts("A")) > n + 2, 10, "results after the refusal")
            self.assertIn("gateway.ini:2", sysm.log("gateway.log"))

            # keys the running connection, topics and store are built on: each
            # change is refused by its name, and results go on under the old file
            fixed = [("[store] path", good.replace("outbox.sqlite", "other.sqlite")),
                     ("[mqtt] uri", good.replace("uri = tcp://127.0.0.1:",
                                                 "uri = tcp://localhost:")),
                     ("[gateway] site", good.replace("site = e2e", "site = elsewhere"))]
            for key, text in fixed:
                with open(sysm.path("gateway.ini"), "w") as f:
                    f.write(text)
                sysm.procs["gateway"].send_signal(signal.SIGHUP)
                sysm.wait_for(lambda: f"{key} changed" in sysm.log("gateway.log"), 10,
                              f"the refusal of {key}")
                n = len(sysm.tilts("A"))
                sysm.wait_for(lambda: len(sysm.tilts("A")) > n + 2, 10, f"results after {key}")
            self.assertFalse(os.path.exists(sysm.path("other.sqlite")))

            # what reloads applies: the method, and the log level (under
            # "warning" the next reload's notice is not written)
            with open(sysm.path("gateway.ini"), "w") as f:
                f.write(good.replace("method = x", "method = triaxial")
                        .replace("[gateway]", "[gateway]\nlog_level = warning"))
            sysm.procs["gateway"].send_signal(signal.SIGHUP)
            sysm.wait_for(lambda: any(m["method"] == "triaxial" for m in sysm.tilts("A")), 15,
                          "results by the reloaded method")
            # a second successful reload reuses the first configuration's memory:
            # the MQTT client must not read it (it kept pointers into it once),
            # so after it the broker goes away and the client must find it again
            with open(sysm.path("gateway.ini"), "w") as f:
                f.write(good.replace("method = x", "method = biaxial"))
            sysm.procs["gateway"].send_signal(signal.SIGHUP)
            sysm.wait_for(lambda: any(m["method"] == "biaxial" for m in sysm.tilts("A")), 15,
                          "results after the second reload")
            self.assertEqual(sysm.log("gateway.log").count("notice: reloading"), 1)
            connects = sysm.log("gateway.log").count("mqtt: connected to")
            sysm.stop("broker")
            sysm.start_broker()
            n = len(sysm.tilts("A"))
            sysm.wait_for(lambda: len(sysm.tilts("A")) > n + 5, 40,
                          "results through a new connection after two reloads")
            # back at the default level: the reconnection is written again
            self.assertGreater(sysm.log("gateway.log").count("mqtt: connected to"), connects)
            top = sysm.wait_for_every_seq("A", 30)  # nothing lost over the reloads

            self.assertEqual(sysm.stop("gateway"), 0)

            def gw_status():
                return [m for t, m in sysm.messages() if t == "smamid/v1/e2e/gateway/gw1/status"]
            sysm.wait_for(lambda: gw_status()[-1]["status"] == "offline", 10, "the offline status")
            gw = gw_status()
            # a clean stop says when it stopped: after every birth (the last
            # will, built at the start, would be older than them)
            self.assertGreaterEqual(gw[-1]["time_ms"], max(m["time_ms"] for m in gw
                                                           if m["status"] == "online"))
            print(f"reload refused then applied; {top} results in sequence; "
                  f"offline on SIGTERM")
        finally:
            sysm.close()


class Links(unittest.TestCase):
    """TLS with certificate verification, and a half-open link."""

    def test_tls_verifies_the_broker(self):
        import tempfile
        with tempfile.TemporaryDirectory() as d:
            ca, _, crt, key = make_ca(d, "good")
            other_ca, _, _, _ = make_ca(d, "other")
            tls_port = __import__("system").free_port()
            broker = (f"listener {tls_port} 127.0.0.1\ncafile {ca}\ncertfile {crt}\n"
                      f"keyfile {key}\n")
            for trusted, expect in ((ca, True), (other_ca, False)):
                sysm = System(BUILD, "[unit 1]\nnoise_mg = 1\n", [("T", 1, [])], factor=2,
                              mqtt_uri=f"ssl://127.0.0.1:{tls_port}",
                              mqtt_extra=[f"ca_file = {trusted}"], broker_extra=broker)
                try:
                    sysm.start()
                    time.sleep(6)
                    got = len(sysm.tilts("T"))
                    log = sysm.log("gateway.log")
                    if expect:
                        self.assertGreater(got, 3, log)
                    else:
                        # a broker whose certificate the CA did not sign: no connection
                        self.assertEqual(got, 0, log)
                        self.assertIn("cannot connect", log)
                        self.assertGreater(sysm.outbox_count(), 3)
                    print(f"TLS with {'its' if expect else 'another'} CA: {got} results")
                finally:
                    sysm.close()

    def test_tls_client_certificate(self):
        """A broker that requires a client certificate (mosquitto require_certificate):
        the gateway's cert_file/key_file signed by the broker's CA get in; none, or one
        signed by another CA, do not, and the results wait in the outbox."""
        import tempfile
        with tempfile.TemporaryDirectory() as d:
            ca, ca_key, crt, key = make_ca(d, "good")
            other_ca, other_key, _, _ = make_ca(d, "other")
            good = issue_cert(d, "gw1-client", "gw1", ca, ca_key)
            bad = issue_cert(d, "intruder-client", "intruder", other_ca, other_key)
            tls_port = __import__("system").free_port()
            broker = (f"listener {tls_port} 127.0.0.1\ncafile {ca}\ncertfile {crt}\n"
                      f"keyfile {key}\nrequire_certificate true\n")
            for client, expect in ((good, True), (None, False), (bad, False)):
                extra = [f"ca_file = {ca}"]
                if client is not None:
                    extra += [f"cert_file = {client[0]}", f"key_file = {client[1]}"]
                sysm = System(BUILD, "[unit 1]\nnoise_mg = 1\n", [("T", 1, [])], factor=2,
                              mqtt_uri=f"ssl://127.0.0.1:{tls_port}", mqtt_extra=extra,
                              broker_extra=broker)
                try:
                    sysm.start()
                    time.sleep(6)
                    got = len(sysm.tilts("T"))
                    log = sysm.log("gateway.log")
                    what = ("no client certificate" if client is None else
                            f"client certificate {os.path.basename(client[0])}")
                    said = [ln for ln in log.splitlines() if "cannot connect" in ln][:1]
                    print(f"TLS, {what}: {got} results {said}")
                    if expect:
                        self.assertGreater(got, 3, log)
                    else:
                        self.assertEqual(got, 0, log)
                        # the log names what to check
                        self.assertIn("require a client certificate (cert_file, key_file)"
                                      if client is None else "trust the CA that signed cert_file",
                                      log)
                        self.assertGreater(sysm.outbox_count(), 3)
                finally:
                    sysm.close()

    def test_half_open_link_is_dropped_and_remade(self):
        from system import FreezingProxy
        sysm = System(BUILD, "[unit 1]\nnoise_mg = 1\n", [("H", 1, [])], factor=2,
                      keepalive=5)
        proxy = None
        try:
            sysm.start_broker()
            proxy = FreezingProxy(sysm.port)
            sysm.set_mqtt_uri(f"tcp://127.0.0.1:{proxy.port}")
            sysm.start_subscriber()
            sysm.start_line()
            sysm.start_units()
            sysm.start_gateway()
            sysm.wait_for(lambda: len(sysm.tilts("H")) > 3, 20, "results")
            proxy.freeze_all()  # the TCP connection stays up; nothing passes
            t0 = time.monotonic()
            n = len(sysm.tilts("H"))
            sysm.wait_for(lambda: len(sysm.tilts("H")) > n + 3, 60, "results after the freeze")
            took = time.monotonic() - t0
            # the frozen link's backlog follows the live results
            top = sysm.wait_for_every_seq("H", 30)
            print(f"half-open link replaced after {took:.1f} s (keepalive 5 s); "
                  f"results 1..{top} all arrived")
            self.assertLess(took, 4 * 5 + 5)
        finally:
            if proxy is not None:
                proxy.close()
            sysm.close()


class Baseline(unittest.TestCase):
    """The baseline is the first still window, and a command on the command
    topic takes a new one."""

    def test_commands_are_off_by_default(self):
        """Anyone on the broker could reset every baseline (which clears raised
        alarms): the gateway takes no command unless told to (issue 11, point 3)."""
        import subprocess
        sysm = System(BUILD, "[unit 1]\nnoise_mg = 1\nhold = 6\nturn = 2 10 0\n",
                      [("B", 1, ["method = triaxial"])], factor=2, poll_interval=0.2)
        try:
            sysm.start()
            sysm.wait_for(lambda: sysm.sim_time() > 12, 20, "the turn")
            subprocess.run(["mosquitto_pub", "-h", "127.0.0.1", "-p", str(sysm.port), "-q", "1",
                            "-t", "smamid/v1/e2e/gateway/gw1/command",
                            "-m", '{"unit": "*", "action": "reset_baseline"}'], check=True)
            n = len(sysm.tilts("B"))
            sysm.wait_for(lambda: len(sysm.tilts("B")) > n + 4, 20, "results after the command")
            last = sysm.tilts("B")[-1]
            print(f"commands off: change still {last['change']['gon']:+.3f} gon")
            self.assertLess(abs(last["change"]["gon"] - 10), 0.1)
            self.assertNotIn("baseline reset on command", sysm.log("gateway.log"))
            self.assertIn("commands off", sysm.log("gateway.log"))
            self.assertFalse([t for t, m in sysm.messages() if t.endswith("/command/event")])
        finally:
            sysm.close()

    def test_broker_acl_lets_only_the_centre_command(self):
        """The broker ACL of docs/gateway.md (Commands), on a real Mosquitto: an
        anonymous client is refused, another user's command is dropped by the
        broker, and the centre's is taken and told (issue 11, point 3)."""
        import subprocess
        import tempfile
        d = tempfile.mkdtemp(prefix="smamid-acl.")
        try:
            passwd, acl, gwpw = (os.path.join(d, n) for n in ("passwd", "acl", "gw.pw"))
            for i, (user, pw) in enumerate((("gw1", "gw-pass"), ("centre", "centre-pass"),
                                            ("field", "field-pass"))):
                subprocess.run(["mosquitto_passwd", "-b"] + (["-c"] if i == 0 else []) +
                               [passwd, user, pw], check=True, capture_output=True)
            os.chmod(passwd, 0o644)  # the broker runs as root here; it reads it
            with open(acl, "w") as f:
                # docs/gateway.md, Commands: the gateway's login writes its own topics
                # only, not its command topic
                f.write("user gw1\n" + "".join(
                            f"topic write smamid/v1/e2e/{t}\n"
                            for t in ("+/tilt", "+/status", "+/raw", "+/alarm/#",
                                      "gateway/gw1/status", "gateway/gw1/command/event")) +
                        "topic read smamid/v1/e2e/gateway/gw1/command\n"
                        "user centre\ntopic read smamid/v1/#\n"
                        "topic write smamid/v1/e2e/gateway/+/command\n"
                        "user field\ntopic read smamid/v1/#\n")
            with open(gwpw, "w") as f:
                f.write("gw-pass\n")
            os.chmod(gwpw, 0o600)
            sysm = System(BUILD, "[unit 1]\nnoise_mg = 1\nhold = 6\nturn = 2 10 0\n",
                          [("B", 1, ["method = triaxial"])], factor=2, poll_interval=0.2,
                          mqtt_extra=["username = gw1", f"password_file = {gwpw}",
                                      "allow_insecure_credentials = true", "commands = yes"],
                          broker_extra=f"password_file {passwd}\nacl_file {acl}\n",
                          anonymous=False, sub_auth=("centre", "centre-pass"))
            try:
                sysm.start()
                sysm.wait_for(lambda: sysm.sim_time() > 12, 20, "the turn")
                cmd = ["mosquitto_pub", "-h", "127.0.0.1", "-p", str(sysm.port), "-q", "1",
                       "-t", "smamid/v1/e2e/gateway/gw1/command"]
                r = subprocess.run(cmd + ["-m", '{"unit": "*", "action": "reset_baseline"}'],
                                   capture_output=True, text=True)
                print(f"anonymous: exit {r.returncode} {r.stderr.strip()}")
                self.assertNotEqual(r.returncode, 0)
                subprocess.run(cmd + ["-u", "field", "-P", "field-pass", "-m",
                                      '{"unit": "*", "action": "reset_baseline", "by": "field"}'],
                               check=True)
                # the gateway's own login (a stolen site box) cannot command either: the
                # ACL the docs gave before let it (the issue "Nothing forged, nothing
                # stuck", point 3)
                subprocess.run(cmd + ["-u", "gw1", "-P", "gw-pass", "-m",
                                      '{"unit": "*", "action": "reset_baseline", '
                                      '"by": "centre-1"}'], check=True)
                n = len(sysm.tilts("B"))
                sysm.wait_for(lambda: len(sysm.tilts("B")) > n + 4, 20, "results after them")
                self.assertLess(abs(sysm.tilts("B")[-1]["change"]["gon"] - 10), 0.1)
                self.assertNotIn("baseline reset on command", sysm.log("gateway.log"))
                subprocess.run(cmd + ["-u", "centre", "-P", "centre-pass", "-m",
                                      '{"unit": "B", "action": "reset_baseline", "by": "centre"}'],
                               check=True)
                sysm.wait_for(lambda: [m for t, m in sysm.messages()
                                       if t.endswith("/command/event")], 10, "the event")
                ev = [m for t, m in sysm.messages() if t.endswith("/command/event")]
                print(f"taken: {ev}")
                self.assertEqual([(e["by"], e["units"]) for e in ev], [("centre", ["B"])])
                sysm.wait_for(lambda: abs(sysm.tilts("B")[-1]["change"]["gon"]) < 0.1, 10,
                              "the new baseline")
            finally:
                sysm.close()
        finally:
            shutil.rmtree(d, ignore_errors=True)

    def test_reset_baseline_command(self):
        import subprocess
        sysm = System(BUILD, "[unit 1]\nnoise_mg = 1\nhold = 6\nturn = 2 10 0\n",
                      [("B", 1, ["method = triaxial"])], factor=2, poll_interval=0.2,
                      mqtt_extra=["commands = yes"])
        try:
            sysm.start()
            # after the turn (8 s simulated) the change is the turn: 10 gon
            sysm.wait_for(lambda: sysm.sim_time() > 12, 20, "the turn")
            last = sysm.tilts("B")[-1]
            self.assertLess(abs(last["change"]["gon"] - 10), 0.1)
            subprocess.run(["mosquitto_pub", "-h", "127.0.0.1", "-p", str(sysm.port), "-q", "1",
                            "-t", "smamid/v1/e2e/gateway/gw1/command",
                            "-m", '{"unit": "B", "action": "reset_baseline", "by": "centre-1"}'],
                           check=True)
            time.sleep(2)
            last = sysm.tilts("B")[-1]
            print(f"after reset_baseline: angle {last['angle']['gon']:.3f} gon, "
                  f"change {last['change']['gon']:+.4f} gon")
            self.assertLess(abs(last["change"]["gon"]), 0.1)
            self.assertIn("baseline reset on command", sysm.log("gateway.log"))
            # the centre is told what was done, when, and by whom the command says
            sysm.wait_for(lambda: [m for t, m in sysm.messages() if t.endswith("/command/event")],
                          10, "the command's event")
            ev = [m for t, m in sysm.messages() if t.endswith("/command/event")]
            print(f"command event: {ev[0]}")
            self.assertEqual(len(ev), 1)
            self.assertEqual((ev[0]["action"], ev[0]["unit"], ev[0]["units"], ev[0]["by"]),
                             ("reset_baseline", "B", ["B"], "centre-1"))
            counts = validate_messages(sysm.messages())
            self.assertEqual(counts["command-event"], 1)
        finally:
            sysm.close()


class DeclaredNoise(unittest.TestCase):
    """A part declared three times quieter than it is is found out, said in its
    status, and read with the noise its windows show (issue "The open field")."""

    def test_under_declared_noise_is_said_and_used(self):
        # Two simulated 12-bit units (1024 LSb/g: one count 0.977 mg) with 0.3 mg
        # of noise at 40 Hz (the simulator's noise_mg is σ at 40 Hz: at 160 Hz
        # the same part has 0.6), windows of 400 samples; both tilt slowly so that their means
        # cross the code grid, as a slope's heat moves a unit on a real one
        # (a unit that never moves shows one or two codes, which tell no noise).
        # Declared 0.1 mg for one, 0.3 mg for the other.
        unit = ("noise_mg = 0.3\nwindow_samples = 400\nsample_rate_hz = 40\n"
                "start = 5 3\ncreep = 3600 8 -6\n")
        scenario = f"[unit 1]\n{unit}\n[unit 2]\n{unit}"
        sysm = System(BUILD, scenario, [("LOW", 1, ["noise_mg = 0.1"]),
                                        ("TRUE", 2, ["noise_mg = 0.3"])],
                      factor=10, poll_interval=0.1)
        try:
            sysm.start()

            def verdicts(name):
                st = [m for m in sysm.statuses(name) if "noise" in m]
                return st[-1]["noise"] if st else None

            def settled():
                low, true = verdicts("LOW"), verdicts("TRUE")
                return (low is not None and true is not None and
                        low["verdict"][:2] == ["more", "more"] and
                        true["verdict"][:2] == ["agrees", "agrees"])

            sysm.wait_for(settled, 120, "both units' noise seen")
            low, true = verdicts("LOW"), verdicts("TRUE")
            print(f"declared 0.1 mg: {low}\ndeclared 0.3 mg: {true}")
            # what the windows show is the simulator's 0.3 mg, within 15 %: the
            # library's Monte Carlo puts the median 4 % high at 0.3 count over 3000
            # windows, and here a few dozen windows have told it (one run: 0.309,
            # 0.319); a tighter bound would fail on the median's own jitter
            for n in (low, true):
                for axis in (0, 1):
                    self.assertAlmostEqual(n["seen_mg"][axis], 0.3, delta=0.045)
            self.assertEqual(low["declared_mg"][:2], [0.1, 0.1])
            self.assertEqual(low["used_mg"][:2], low["seen_mg"][:2])
            self.assertEqual(true["used_mg"][:2], [0.3, 0.3])
            self.assertIn("x noise declared 0.100 mg, its windows show", sysm.log("gateway.log"))
        finally:
            sysm.close()


class Polling(unittest.TestCase):
    """publish_interval_s merges windows; an unplugged adapter is reopened by itself."""

    def test_publish_interval_merges_windows(self):
        sysm = System(BUILD, "[unit 1]\nnoise_mg = 1\n", [("P", 1, ["publish_interval_s = 2"])],
                      factor=2, poll_interval=0.2)
        try:
            sysm.start()
            sysm.wait_for(lambda: len(sysm.tilts("P")) >= 4, 30, "four results")
            tilts = sysm.tilts("P")
            gaps = [(b["time_ms"] - a["time_ms"]) / 1000 for a, b in zip(tilts, tilts[1:])]
            # windows of 40 samples every 0.5 s: a result every 2 s merges four or more
            print(f"results of {[m['samples'] for m in tilts]} samples, {gaps} s apart")
            self.assertTrue(all(m["samples"] >= 120 for m in tilts[1:]))
            self.assertTrue(all(g >= 1.8 for g in gaps[1:]))
        finally:
            sysm.close()

    def test_unplugged_adapter_comes_back(self):
        sysm = System(BUILD, "[unit 1]\nnoise_mg = 1\n", [("U", 1, [])], factor=2,
                      poll_interval=0.2)
        try:
            sysm.start()
            sysm.wait_for(lambda: len(sysm.tilts("U")) > 3, 20, "results")
            # the USB adapter goes: the line and everything on it
            sysm.stop("sim")
            sysm.stop("socat")
            sysm.wait_for(lambda: "reopening" in sysm.log("gateway.log"), 10, "a port error")
            time.sleep(3)
            n = len(sysm.tilts("U"))
            sysm.start_line()
            sysm.start_units()
            sysm.wait_for(lambda: len(sysm.tilts("U")) > n + 3, 30, "results after the replug")
            self.assertIn("open again", sysm.log("gateway.log"))
            seqs = [m["seq"] for m in sysm.tilts("U")]
            self.assertEqual(sorted(set(seqs)), list(range(1, max(seqs) + 1)))
            print(f"port reopened by itself; {max(seqs)} results in sequence")
        finally:
            sysm.close()


class Raw(unittest.TestCase):
    """raw = yes: the ring's samples, each stored and delivered once, none lost."""

    def test_raw_samples_contiguous(self):
        # half speed: 20 samples a second, so the 40-sample ring spans 2 s of polling
        sysm = System(BUILD, "[unit 1]\nnoise_mg = 3\nstart = 10 0\n", [("R", 1, ["raw = yes"])],
                      factor=0.5, poll_interval=0.25)
        try:
            sysm.start()

            def raws_now():
                return [m for t, m in sysm.messages() if t == "smamid/v1/e2e/R/raw"]
            sysm.wait_for(lambda: len(raws_now()) > 24, 40, "raw messages")
            raws = raws_now()
            covered = []
            for m in raws:
                self.assertEqual(len(m["counts"]), m["count"])
                covered.extend(range(m["first_seq"], m["first_seq"] + m["count"]))
            # each sample once, in order, and a sample missing only if counted as
            # lost. The ring holds 1 s at 40 Hz: a poll thread stalled longer (a
            # slow fsync on a busy disk, a sanitizer's start) loses some, and says so.
            self.assertEqual(covered, sorted(set(covered)))
            missing = covered[-1] + 1 - covered[0] - len(covered)
            self.assertEqual(raws[-1]["lost_samples"], missing)
            self.assertLessEqual(missing, len(covered) // 10)
            xs = [c[0] for m in raws for c in m["counts"]]
            # x sees sin(10 gon) = 0.156 g: 160 counts at 1024 LSb/g
            self.assertLess(abs(sum(xs) / len(xs) - 160), 3)
            print(f"{len(raws)} raw messages, samples {covered[0]}..{covered[-1]}, "
                  f"{missing} lost and counted")
            counts = validate_messages(sysm.messages())
            self.assertGreater(counts["raw"], 24)
        finally:
            sysm.close()


class BadConfigs(unittest.TestCase):
    """Each bad configuration is refused with FILE:LINE and a non-zero exit."""

    GOOD = "[bus a]\ndevice = /dev/null\n[unit u1]\nbus = a\naddress = 1\n"
    CASES = [
        ("[gateway]\nsite = my site\n" + GOOD, 2, "letters, digits"),
        ("[gateway]\nwibble = 1\n" + GOOD, 2, "unknown key"),
        ("[mqtt]\nuri = http://x\n" + GOOD, 2, "tcp://"),
        ("[mqtt]\nkeepalive_s = 90\n" + GOOD, 2, "5..30"),
        ("[mqtt]\npassword = secret\n" + GOOD, 2, "password_file"),
        ("[bus a]\ndevice = /dev/null\nbaud = 12345\n[unit u1]\nbus = a\naddress = 1\n", 3,
         "19200"),
        ("[bus a]\ndevice = /dev/null\nparity = maybe\n[unit u1]\nbus = a\naddress = 1\n", 3,
         "none, even or odd"),
        ("[bus a]\ndevice = /dev/null\n[unit u1]\nbus = b\naddress = 1\n", 4, "no [bus b]"),
        ("[bus a]\ndevice = /dev/null\n[unit u1]\nbus = a\naddress = 300\n", 5, "1..247"),
        ("[bus a]\ndevice = /dev/null\n[unit u1]\nbus = a\naddress = 1\nmethod = magic\n", 6,
         "auto, x, y, z"),
        ("[bus a]\ndevice = /dev/null\n[unit u1]\nbus = a\naddress = 1\nmounting = w+\n", 6,
         "x+, x-"),
        ("[bus a]\ndevice = /dev/null\n[unit u1]\nbus = a\naddress = 1\n"
         "[unit u2]\nbus = a\naddress = 1\n", 8, "address 1 on bus a"),
        ("[bus a]\n[unit u1]\nbus = a\naddress = 1\n", 3, "no [bus a]"),
        ("[bus a]\nbaud = 9600\n[unit u1]\nbus = a\naddress = 1\n", 2, "device is required"),
        ("[store]\nmax_mb = -3\n" + GOOD, 2, "max_mb"),
        ("[bus a]\ndevice = /dev/null\n[unit u1]\naddress = 1\n", 4,
         "bus and address are required"),
        ("[bus a]\ndevice = /dev/null\n[unit u1]\nbus = a\naddress = 1\n"
         "calibration = /nonexistent.cal\n", 6, "nonexistent"),
        ("this is not ini\n" + GOOD, 1, "key = value"),
        (GOOD + "[unit gateway]\nbus = a\naddress = 2\n", 7, "the gateway's own topics"),
        # a line longer than inih's buffer is refused on its own line, and the
        # lines after it keep their numbers
        ("[gateway]\n# " + "x" * 300 + "\n" + GOOD, 2, "the limit is 198"),
        ("[alarms]\nchange_x = 0.3 0.2\n" + GOOD, 2, "must rise"),
        ("[alarms]\nchange_x = 0.3/0.4\n" + GOOD, 2, "hysteresis < threshold"),
        ("[alarms]\nrate_of = z\n" + GOOD, 2, "x, y or total"),
        ("[alarms]\naction = siren.sh\n" + GOOD, 2, "absolute program path"),
        ("[alarms]\naction = /nonexistent/siren --loud\n" + GOOD, 2, "No such file"),
        ("[alarms]\nlevels = a b c d e\n" + GOOD, 2, "up to 4 names"),
        ("[alarms]\ntemperature_c = 40 10\n" + GOOD, 2, "MIN < MAX"),
        ("[alarms]\nwibble = 1\n" + GOOD, 2, "unknown key"),
        (GOOD + "alarm_rate = fast\n", 6, "THRESHOLD[/HYSTERESIS"),
        (GOOD + "alarm_change_y = 0.3/0.05 0.31/0.05\n", 6, "clears at or below level 1"),
        # a key given twice, a section given twice: refused, not "the last wins" or
        # two units merged (the issue "Nothing forged, nothing stuck", point 5)
        (GOOD + "address = 2\n", 6, "[unit u1] address given a second time (first on line 5)"),
        (GOOD + "[unit u2]\nbus = a\naddress = 2\n[unit u1]\nnoise_mg = 1\n", 10,
         "[unit u1] given a second time (first on line 4)"),
    ]

    def refused(self, gw, path, text, line, what):
        """The configuration TEXT at PATH is refused: exit 2, PATH:LINE and WHAT said."""
        import subprocess
        with open(path, "w") as f:
            f.write(text)
        # a deadline: a file that is not one (/dev/zero) was read for ever
        r = subprocess.run([gw, "--check-config", "-c", path], capture_output=True, text=True,
                           timeout=10)
        with self.subTest(path=os.path.basename(path), expect=what):
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn(f"{path}:{line}", r.stderr)
            self.assertIn(what, r.stderr)

    def test_table(self):
        import subprocess
        import tempfile
        gw = os.path.join(BUILD, "bin", "smamid-gateway")
        with tempfile.TemporaryDirectory() as d:
            for i, (text, line, what) in enumerate(self.CASES):
                self.refused(gw, os.path.join(d, f"bad{i}.ini"), text, line, what)
            path = os.path.join(d, "good.ini")
            with open(path, "w") as f:
                f.write(self.GOOD)
            r = subprocess.run([gw, "--check-config", "-c", path], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertNotIn("device", r.stdout)  # /dev/null: there, a character device
            # an adapter not plugged in yet: valid, and said
            with open(path, "w") as f:
                f.write(self.GOOD.replace("/dev/null", "/dev/serial/by-id/usb-not-here"))
            r = subprocess.run([gw, "--check-config", "-c", path], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("bus a: device /dev/serial/by-id/usb-not-here: No such file or "
                          "directory (the gateway waits for it", r.stdout)
        print(f"{len(self.CASES)} bad configurations refused with file:line")

    def test_files_that_are_not_files(self):
        """A device, a FIFO or a folder given as a file is refused at once, not
        read for ever (`-c /dev/zero` spun at 78 % CPU), and so is a file far
        larger than any configuration."""
        import subprocess
        import tempfile
        gw = os.path.join(BUILD, "bin", "smamid-gateway")
        with tempfile.TemporaryDirectory() as d:
            fifo = os.path.join(d, "fifo")
            os.mkfifo(fifo)
            big = os.path.join(d, "big.ini")
            with open(big, "w") as f:
                f.write(self.GOOD + ("# " + "x" * 100 + "\n") * 12000)
            for path, what in (("/dev/zero", "/dev/zero: not a regular file"),
                               (fifo, f"{fifo}: not a regular file"),
                               (d, f"{d}: not a regular file"),
                               (big, "more than a file of this kind")):
                with self.subTest(config=path):
                    r = subprocess.run([gw, "--check-config", "-c", path], capture_output=True,
                                       text=True, timeout=10)
                    self.assertEqual(r.returncode, 2, r.stderr)
                    self.assertIn(what, r.stderr)
            # the same for a calibration file, with the configuration's line
            self.refused(gw, os.path.join(d, "cal.ini"),
                         self.GOOD + "calibration = /dev/zero\n", 6,
                         "/dev/zero: not a regular file")

    def test_credentials_only_over_tls(self):
        """A password goes only over TLS unless a key says otherwise by name, and
        its file is the gateway's alone and not empty (issue 11, point 4)."""
        import subprocess
        import tempfile
        gw = os.path.join(BUILD, "bin", "smamid-gateway")
        with tempfile.TemporaryDirectory() as d:
            pw = {}
            for name, mode, text in (("ok", 0o600, "secret\n"), ("open", 0o644, "secret\n"),
                                     ("empty", 0o600, "")):
                pw[name] = os.path.join(d, f"pw-{name}")
                with open(pw[name], "w") as f:
                    f.write(text)
                os.chmod(pw[name], mode)
            ca = os.path.join(d, "ca.pem")
            open(ca, "w").close()
            cases = [
                (f"[mqtt]\nuri = tcp://127.0.0.1:1883\npassword_file = {pw['ok']}\n", 3,
                 "would send the password in clear"),
                (f"[mqtt]\nuri = mqtt://h:1883\nusername = gw\npassword_file = {pw['ok']}\n", 4,
                 "in clear"),
                (f"[mqtt]\npassword_file = {pw['open']}\n", 2, "readable by others (mode 0644)"),
                (f"[mqtt]\npassword_file = {pw['empty']}\n", 2, "empty"),
                (f"[mqtt]\npassword_file = {d}/none\n", 2, "No such file"),
                (f"[mqtt]\nuri = tcp://h:1883\nca_file = {ca}\n", 3, "not encrypted"),
                # a TLS client's private key is a secret as a password is
                (f"[mqtt]\nkey_file = {pw['open']}\n", 2, "readable by others (mode 0644)"),
            ]
            for i, (text, line, what) in enumerate(cases):
                self.refused(gw, os.path.join(d, f"cred{i}.ini"), text + self.GOOD, line, what)
            # by name, on a link the site trusts
            path = os.path.join(d, "insecure.ini")
            with open(path, "w") as f:
                f.write(f"[mqtt]\nuri = tcp://127.0.0.1:1883\npassword_file = {pw['ok']}\n"
                        "allow_insecure_credentials = true\n" + self.GOOD)
            r = subprocess.run([gw, "--check-config", "-c", path], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)


class Notify(unittest.TestCase):
    """systemd's Type=notify, as systemd would see it: a datagram socket named by
    NOTIFY_SOCKET, and WATCHDOG_USEC. READY=1 once the store is open and the bus
    has tried its port (not before the gateway says so in its log), WATCHDOG=1
    every half period while the poll thread keeps its promise, RELOADING=1
    then READY=1 around a reload, STOPPING=1 at SIGTERM."""

    def test_ready_watchdog_reload_stop(self):
        import socket
        sysm = System(BUILD, "[unit 1]\nnoise_mg = 1\n", [("A", 1, [])], factor=2,
                      poll_interval=0.2)
        sock = None
        try:
            path = sysm.path("notify.sock")
            sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
            sock.bind(path)
            sock.settimeout(0.2)
            got = []

            def drain(until, what):
                t0 = time.monotonic()
                while time.monotonic() - t0 < until:
                    try:
                        data = sock.recv(4096).decode()
                        got.append((time.monotonic(), data))
                        if what(data):
                            return data
                    except socket.timeout:
                        pass
                raise AssertionError(f"no notification within {until} s; got {got}")
            sysm.start_broker()
            sysm.start_subscriber()
            sysm.start_line()
            sysm.start_units()
            sysm.wait_for(lambda: "unit(s) on" in sysm.log("sim.log"), 20, "the units")
            env = dict(os.environ, NOTIFY_SOCKET=path, WATCHDOG_USEC="2000000")
            t0 = time.monotonic()
            sysm.start_gateway(env=env)
            ready = drain(20, lambda d: "READY=1" in d)
            t_ready = got[-1][0] - t0
            print(f"READY {t_ready:.3f} s after the gateway's start: {ready!r}")
            # the store was open and the bus tried by then
            self.assertIn("smamid-gateway", sysm.log("gateway.log"))
            self.assertIn("STATUS=polling 1 unit(s) on 1 bus(es)", ready)
            # pings, never further apart than the period systemd would kill at (2 s)
            while len([1 for _, d in got if d == "WATCHDOG=1"]) < 5:
                drain(4, lambda d: d == "WATCHDOG=1")
            pings = [t for t, d in got if d == "WATCHDOG=1"]
            gaps = [b - a for a, b in zip(pings, pings[1:])]
            print(f"WATCHDOG=1 gaps: {[round(g, 2) for g in gaps]} s (period 2 s)")
            self.assertLess(max(gaps), 2.0)
            sysm.procs["gateway"].send_signal(signal.SIGHUP)
            drain(10, lambda d: "RELOADING=1" in d)
            drain(10, lambda d: "READY=1" in d)
            self.assertEqual(sysm.stop("gateway"), 0)
            drain(5, lambda d: "STOPPING=1" in d)
            # results went out meanwhile: it served while it said so
            self.assertTrue(sysm.tilts("A"))
        finally:
            if sock is not None:
                sock.close()
            sysm.close()


class OtherUnit(unittest.TestCase):
    """A unit's kept state belongs to the physical unit (its serial), not only to
    its name (issue 32, point 5): a box tried on the bench and taken to a site
    has other units under the same names. Unit A is the unit at address 1
    (5 gon), then, after a restart, the one at address 2 (20 gon): its
    baseline starts afresh (a change near 0, not 15 gon), the log says why,
    and its seq goes on. Restarted again on the same unit, the state stays."""

    def test_another_serial_under_the_name_starts_afresh(self):
        scn = "[unit 1]\nnoise_mg = 1\nstart = 5 0\n[unit 2]\nnoise_mg = 1\nstart = 20 0\n"
        sysm = System(BUILD, scn, [("A", 1, ["method = x"])], factor=2, poll_interval=0.2)

        def changes():
            return [(m["seq"], m["change"]["gon"]) for m in sysm.tilts("A") if m["change"]]
        try:
            sysm.start()
            sysm.wait_for(lambda: len(changes()) >= 3, 30, "A's first results")
            self.assertLess(abs(changes()[-1][1]), 0.05)
            sysm.stop("gateway")
            top = max(q for q, _ in changes())
            with open(sysm.path("gateway.ini")) as f:
                ini = f.read()
            with open(sysm.path("gateway.ini"), "w") as f:
                f.write(ini.replace("address = 1", "address = 2"))
            sysm.start_gateway()
            sysm.wait_for(lambda: len([q for q, _ in changes() if q > top]) >= 3, 30,
                          "A's results from the other unit")
            after = [(q, c) for q, c in changes() if q > top]
            print(f"seq {top} on the first unit, then {after[:3]}")
            log = sysm.log("gateway.log")
            self.assertIn("unit A: serial 1397555202, where its kept state was learnt on serial "
                          "1397555201: another unit under this name", log)
            self.assertEqual(after[0][0], top + 1)  # the seq goes on, no gap, no repeat
            self.assertLess(max(abs(c) for _, c in after), 0.05)  # a baseline of its own
            # the same unit again: nothing said, the baseline kept
            sysm.stop("gateway")
            n = log.count("another unit under this name")
            top = max(q for q, _ in changes())
            sysm.start_gateway()
            sysm.wait_for(lambda: len([q for q, _ in changes() if q > top]) >= 2, 30,
                          "A's results after the second restart")
            self.assertEqual(sysm.log("gateway.log").count("another unit under this name"), n)
        finally:
            sysm.close()


if __name__ == "__main__":
    unittest.main(verbosity=2)
