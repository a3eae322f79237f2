# SPDX-License-Identifier: MIT
"""The field tool `smamid` against the simulated unit on a real pseudo-terminal
bus (socat), with real Modbus RTU frames: scan, the guided six-position test
with a scripted operator, record, calibrate --from-csv, analyze with --plot.

usage: test_tool_e2e.py BUILD_DIR [unittest args, e.g. Scan]"""

import codecs
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import unittest
import xml.etree.ElementTree as ET

BUILD = sys.argv.pop(1) if len(sys.argv) > 1 else "build/host"
TOOL = os.path.join(BUILD, "bin", "smamid")
SCENARIOS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "examples", "scenarios")
# 460800 baud (an FTDI adapter's rate): at 8 times real time the unit's ring turns
# every 125 ms, and one 125-register read must fit well within that
BAUD = "460800"
BUS = ["-p", None, "-b", BAUD, "-P", "N"]


class Bus:
    """socat's pseudo-terminal pair and the simulated units on one end, with
    the control FIFO through which the test turns a unit by hand."""

    def __init__(self, scenario, factor, baud=BAUD):
        self.baud = baud
        self.dir = tempfile.mkdtemp(prefix="smamid-tool.")
        self.procs = []
        with open(self.path("scenario.scn"), "w") as f:
            f.write(scenario)
        os.mkfifo(self.path("control"))
        self.procs.append(subprocess.Popen(
            ["socat", f"pty,raw,echo=0,link={self.path('unit')}",
             f"pty,raw,echo=0,link={self.path('master')}"], stderr=subprocess.DEVNULL))
        t0 = time.monotonic()
        while not (os.path.exists(self.path("unit")) and os.path.exists(self.path("master"))):
            if time.monotonic() - t0 > 10:
                raise AssertionError("socat made no pseudo-terminals")
            time.sleep(0.05)
        self.log = open(self.path("sim.log"), "w")
        self.procs.append(subprocess.Popen(
            [os.path.join(BUILD, "bin", "smamid-unit-sim"), "-d", self.path("unit"), "-p", "N",
             "-b", baud, "-t", str(factor), "-C", self.path("control"),
             self.path("scenario.scn")], stderr=self.log))
        self.started = time.monotonic()
        self.factor = factor
        while True:
            with open(self.path("sim.log")) as f:
                if "unit(s) on" in f.read():
                    break
            if time.monotonic() - t0 > 20:
                raise AssertionError("the simulated units did not start")
            time.sleep(0.05)
        self.control = open(self.path("control"), "w")

    def path(self, name):
        return os.path.join(self.dir, name)

    def bus(self):
        return [self.path("master") if a is None else self.baud if a == BAUD else a for a in BUS]

    def sim_time(self):
        return (time.monotonic() - self.started) * self.factor

    def turn(self, address, pitch, roll):
        self.control.write(f"turn {address} {pitch} {roll}\n")
        self.control.flush()

    def tool(self, *args, timeout=120):
        return subprocess.run([TOOL, *args], capture_output=True, text=True, timeout=timeout)

    def close(self):
        self.control.close()
        for p in reversed(self.procs):
            p.terminate()
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
        self.log.close()
        if os.environ.get("SMAMID_KEEP_E2E"):
            print("kept", self.dir)
        else:
            shutil.rmtree(self.dir, ignore_errors=True)


class Scan(unittest.TestCase):
    def test_finds_exactly_the_units(self):
        with open(os.path.join(SCENARIOS, "paper-test.scn")) as f:
            bus = Bus(f.read(), 1)
        try:
            t0 = time.monotonic()
            r = bus.tool("scan", *bus.bus())
            took = time.monotonic() - t0
            print(r.stdout)
            self.assertEqual(r.returncode, 0, r.stderr)
            found = [int(m) for m in re.findall(r"^\s+(\d+)\s+\d+\s", r.stdout, re.M)]
            self.assertEqual(found, [1, 2, 3])
            self.assertLess(took, 10)
            # the errors a technician meets
            r = bus.tool("read", *bus.bus(), "-u", "9", "--count", "1")
            self.assertEqual(r.returncode, 4)
            self.assertIn("no unit answers at address 9", r.stderr)
            r = bus.tool("read", "-p", bus.path("nothing"), "-u", "1")
            self.assertEqual(r.returncode, 3)
            self.assertIn("no such port", r.stderr)
            r = bus.tool("read", "--bogus")
            self.assertEqual(r.returncode, 2)
            self.permission_denied(bus)
            for cmd in ("scan", "read", "record", "calibrate", "analyze"):
                r = bus.tool(cmd, "--help")
                self.assertEqual(r.returncode, 0, cmd)
                self.assertIn("usage: smamid " + cmd, r.stdout)
        finally:
            bus.close()


    def permission_denied(self, bus):
        """A technician not in the port's group is told which group to join."""
        if os.geteuid() != 0 or shutil.which("runuser") is None:
            print("skipped the permission test: it needs root and runuser")
            return
        port = bus.path("ttyS-locked")
        with open(port, "w"):
            pass
        os.chown(port, 0, __import__("grp").getgrnam("dialout").gr_gid)
        os.chmod(port, 0o660)
        os.chmod(bus.dir, 0o755)
        # a copy nobody can run whatever the checkout's permissions (it links no
        # library of this tree dynamically)
        tool = bus.path("smamid")
        shutil.copy(TOOL, tool)
        os.chmod(tool, 0o755)
        r = subprocess.run(["runuser", "-u", "nobody", "--", tool, "read", "-p", port, "-u", "1"],
                           capture_output=True, text=True)
        print(r.stderr)
        self.assertEqual(r.returncode, 3)
        self.assertIn("permission denied", r.stderr)
        self.assertIn("join the group dialout", r.stderr)


class Scan19200(unittest.TestCase):
    def test_slow_line_no_false_diagnosis(self):
        """At 19200 baud the identity's 16 registers take 21 ms more on the wire
        than the probe's two: its timeout must allow for them."""
        with open(os.path.join(SCENARIOS, "paper-test.scn")) as f:
            bus = Bus(f.read(), 1, baud="19200")
        try:
            r = bus.tool("scan", *bus.bus())
            print(r.stdout)
            self.assertEqual(r.returncode, 0, r.stderr)
            found = [int(m) for m in re.findall(r"^\s+(\d+)\s+\d+\s", r.stdout, re.M)]
            self.assertEqual(found, [1, 2, 3])
            self.assertNotIn("register map version", r.stdout)
        finally:
            bus.close()


class DeadUnit(unittest.TestCase):
    def test_record_stops_and_says_the_file_was_cut(self):
        """A unit that stops answering ends record within a few timeouts, with
        exit status 1, and a file that says it was cut."""
        bus = Bus(SIX, 1)
        try:
            csv = bus.path("cut.csv")
            rec = subprocess.Popen([TOOL, "record", *bus.bus(), "-u", "1", "--seconds", "600",
                                    "-o", csv], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                   text=True)
            time.sleep(3)
            bus.procs[-1].kill()  # the simulated unit: the line stays, nobody answers
            t0 = time.monotonic()
            out, err = rec.communicate(timeout=60)
            took = time.monotonic() - t0
            print(f"record ended {took:.1f} s after the unit died: {err.strip()}")
            self.assertEqual(rec.returncode, 1, err)
            self.assertIn("the unit stopped answering", err)
            # five reads in a row of a 300 ms timeout, and the paces between them
            self.assertLess(took, 10)
            with open(csv) as f:
                self.assertIn("# cut = the unit stopped answering", f.read())
            r = bus.tool("analyze", csv)
            self.assertIn("the recording was cut", r.stderr)
        finally:
            bus.close()


def record_paper_test(test, scenario):
    """Unit 1 of a paper-test scenario recorded whole (17 plateaus of 15 s, from
    its start) at 8 times real time: the bus, the file and record's result."""
    with open(os.path.join(SCENARIOS, scenario)) as f:
        bus = Bus(f.read(), 8)
    csv = bus.path("unit1.csv")
    r = bus.tool("record", *bus.bus(), "-u", "1", "--seconds", "254", "-o", csv, timeout=120)
    print(r.stdout, r.stderr)
    if r.returncode != 0:
        bus.close()
    test.assertEqual(r.returncode, 0, r.stderr)
    return bus, csv, r


class Readme(unittest.TestCase):
    """The README's simulated unit and its recording, the lines as they are
    written there (paths moved to a directory of the test's): every sample
    recorded, none lost."""

    def test_readme_recording_loses_nothing(self):
        here = os.path.dirname(os.path.abspath(__file__))
        root = os.path.join(here, "..", "..")
        with open(os.path.join(root, "README.md")) as f:
            lines = [ln.strip() for ln in f if ln.startswith("    ")]
        sim = next(ln for ln in lines if ln.startswith("build/host/bin/smamid-unit-sim"))
        rec = next(ln for ln in lines if ln.startswith("build/host/bin/smamid record"))
        d = tempfile.mkdtemp(prefix="smamid-readme.")
        procs = []

        def words(line):
            line = (line.removesuffix("&").strip().replace("/tmp/unit", os.path.join(d, "unit"))
                    .replace("/tmp/master", os.path.join(d, "master"))
                    .replace("unit1.csv", os.path.join(d, "unit1.csv"))
                    .replace("build/host", BUILD).replace("examples/", os.path.join(root, "examples", "")))
            return line.split()
        try:
            procs.append(subprocess.Popen(
                ["socat", f"pty,raw,echo=0,link={d}/unit", f"pty,raw,echo=0,link={d}/master"],
                stderr=subprocess.DEVNULL))
            t0 = time.monotonic()
            while not (os.path.exists(f"{d}/unit") and os.path.exists(f"{d}/master")):
                self.assertLess(time.monotonic() - t0, 10, "socat made no pseudo-terminals")
                time.sleep(0.05)
            log = open(os.path.join(d, "sim.log"), "w")
            procs.append(subprocess.Popen(words(sim), stderr=log))
            while "unit(s) on" not in open(os.path.join(d, "sim.log")).read():
                self.assertLess(time.monotonic() - t0, 20, "the simulated units did not start")
                time.sleep(0.05)
            print("README:", sim, "|", rec)
            r = subprocess.run(words(rec), capture_output=True, text=True, timeout=120)
            print(r.stdout, r.stderr)
            self.assertEqual(r.returncode, 0, r.stderr)
            # "unit1.csv: 2400 samples (60.0 s at 40 Hz), 0 lost"
            self.assertRegex(r.stdout + r.stderr, r"2400 samples \(60\.0 s at 40 Hz\), 0 lost")
            with open(os.path.join(d, "unit1.csv")) as f:
                self.assertEqual(sum(1 for ln in f if ln[:1].isdigit()), 2400)
        finally:
            for p in reversed(procs):
                p.terminate()
                p.wait(10)
            shutil.rmtree(d, ignore_errors=True)


class Consumer(unittest.TestCase):
    def test_consumer_part_paper_test(self):
        """The paper's test on a consumer MEMS part (2 mg of noise, big biases,
        2 % cross-axis, warming): every plateau is found with the default
        options, and the noise the tool measures is the part's."""
        bus, csv, r = record_paper_test(self, "consumer-test.scn")
        try:
            r = bus.tool("analyze", csv, "--expected", "300:284:-1")
            print(r.stdout)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("17 plateaus", r.stdout)
            noise = [float(v) for v in re.search(r"noise ([\d.]+) / ([\d.]+) / ([\d.]+) mg",
                                                 r.stdout).groups()]
            # 2 mg of white noise and a count's rounding: sqrt(2^2 + 0.98^2/12) = 2.02 mg
            for v in noise:
                self.assertAlmostEqual(v, 2.02, delta=0.4)
        finally:
            bus.close()


class MapVersion(unittest.TestCase):
    def test_another_map_version_is_named(self):
        bus = Bus("[unit 7]\nmap_version = 3\n", 1)
        try:
            r = bus.tool("read", *bus.bus(), "-u", "7", "--count", "1")
            self.assertEqual(r.returncode, 4)
            self.assertIn("speaks register map version 3", r.stderr)
            r = bus.tool("scan", *bus.bus(), "--first", "5", "--last", "9")
            self.assertIn("register map version 3", r.stdout)
        finally:
            bus.close()


# the simulated unit's errors: what the calibration must find
BIAS_MG = (1.2, -0.8, 1.5)
SCALE_PPM = (1100, 900, -1000)
SIX = ("[unit 1]\nname = six\nbias_mg = %s\nscale_ppm = %s\nnoise_mg = 0.5\n"
       "temperature = 0:20\nstart = 0 0\nhold = 1000000\n" %
       (" ".join(map(str, BIAS_MG)), " ".join(map(str, SCALE_PPM))))
# pitch, roll (gon) that put each axis up: the sim's gravity is
# (sin p, cos p sin r, cos p cos r)
FACES = {"+Z": (0, 0), "-Z": (0, 200), "+X": (100, 0), "-X": (-100, 0), "+Y": (0, 100),
         "-Y": (0, -100)}


def parse_result(text):
    """bias (mg), its sigma, scale (ppm), its sigma, per axis, from the table."""
    rows = re.findall(r"^\s+([xyz])\s+([-+\d.]+)\s+([\d.]+)\s+([-+\d.]+)\s+([\d.]+)\s+([\d.]+)$",
                      text, re.M)
    return {a: tuple(map(float, v)) for a, *v in rows}


class SixPosition(unittest.TestCase):
    """The guided test with a scripted operator who once puts the unit the
    wrong way up; the result against the simulated bias and scale, the
    gateway reading the file, the unit storing it, and --from-csv on the same
    samples giving the same answer."""

    def test_guided_then_from_csv(self):
        bus = Bus(SIX, 8)
        try:
            cal = bus.path("unit1.cal")
            p = subprocess.Popen([TOOL, "calibrate", "six-position", *bus.bus(), "-u", "1",
                                  "-o", cal, "--seconds", "10", "--write-unit",
                                  "--save-csv", bus.path("faces.csv")],
                                 stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE)
            dec = codecs.getincrementaldecoder("utf-8")()
            out, buf, wrong_done, prompts = "", "", False, []
            t0 = time.monotonic()
            while time.monotonic() - t0 < 180:
                ch = p.stdout.read(1)
                if not ch:
                    break
                text = dec.decode(ch)
                out += text
                buf += text
                if buf.endswith("press Enter "):
                    face = re.findall(r"its (\S+) axis points up", buf)[-1]
                    prompts.append(face)
                    # the operator's one mistake: +Y up when +X was asked for
                    if face == "+X" and not wrong_done:
                        wrong_done = True
                        bus.turn(1, *FACES["+Y"])
                    else:
                        bus.turn(1, *FACES[face])
                    p.stdin.write(b"\n")
                    p.stdin.flush()
                    buf = ""
            rc = p.wait(30)
            errors = p.stderr.read().decode()
            for f in (p.stdin, p.stdout, p.stderr):
                f.close()
            print(out)
            self.assertEqual(rc, 0, errors)
            self.assertEqual(prompts, ["+Z", "-Z", "+X", "+X", "-X", "+Y", "-Y"])
            self.assertIn("that is face +Y, not +X up; face rejected", out)
            live = parse_result(out)
            self.assertEqual(sorted(live), ["x", "y", "z"])
            for i, a in enumerate("xyz"):
                bias, sb, scale, ss, noise = live[a]
                # within 4 of the solver's predicted standard uncertainties (six
                # comparisons: at 3 one run in sixty would fail by chance), plus the
                # 0.5 µg and 0.05 ppm of the table's rounding
                self.assertLessEqual(abs(bias - BIAS_MG[i]), 4 * sb + 0.0005, a)
                self.assertLessEqual(abs(scale - SCALE_PPM[i]), 4 * ss + 0.05, a)
                # the sensor's 0.5 mg and the 12-bit rounding, LSb/√12 (LSb 1/1024 g)
                self.assertAlmostEqual(noise, (0.5 ** 2 + (1000 / 1024) ** 2 / 12) ** 0.5,
                                       delta=0.05)
            self.assertIn("the unit applies and keeps the calibration", out)

            # the gateway takes the file
            ini = bus.path("gateway.ini")
            with open(ini, "w") as f:
                f.write(f"[bus a]\ndevice = {bus.path('master')}\n[unit u1]\nbus = a\n"
                        f"address = 1\ncalibration = {cal}\n")
            r = subprocess.run([os.path.join(BUILD, "bin", "smamid-gateway"),
                                "--check-config", "-c", ini], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            # and the unit reports it applied
            r = bus.tool("scan", *bus.bus(), "--last", "3")
            self.assertIn("calibrated", r.stdout)

            # the same samples, from the file, without prompts
            r = bus.tool("calibrate", "six-position", "--from-csv", bus.path("faces.csv"),
                         "-o", bus.path("again.cal"), "--min-still-s", "5")
            print(r.stdout)
            self.assertEqual(r.returncode, 0, r.stderr)
            again = parse_result(r.stdout)
            for a in "xyz":
                # the file's stretches are the live samples less about a second at
                # each end (the detector's window and trim): an estimate from a subset
                # differs from the whole by σ_diff = √(σ_subset² − σ_whole²); allow 4 of it
                for k in (0, 2):
                    diff = abs(again[a][k] - live[a][k])
                    sigma = max(again[a][k + 1] ** 2 - live[a][k + 1] ** 2, 0) ** 0.5
                    self.assertLessEqual(diff, 4 * sigma + 0.001, (a, k, diff, sigma))
        finally:
            bus.close()


class Files(unittest.TestCase):
    """Recordings read from files, at their edges: a logger's clock that stamps
    samples in bursts is not taken for lost samples (real gaps on an even
    clock still are), a six-position file that lacks faces says which, and
    rests shorter than a second are found."""

    def write(self, name, times):
        d = tempfile.mkdtemp(prefix="smamid-clock.")
        self.addCleanup(shutil.rmtree, d)
        path = os.path.join(d, name)
        with open(path, "w") as f:
            f.write("# sens_lsb_per_g = 1024\nt_s,x,y,z\n")
            for i, t in enumerate(times):
                # a unit at rest, a count of noise (a fixed pattern: no randomness needed)
                f.write(f"{t:.6f},{(i * 7) % 3 - 1},{(i * 5) % 3 - 1},1024\n")
        return path

    def analyze(self, path):
        r = subprocess.run([TOOL, "analyze", path], capture_output=True, text=True, timeout=60)
        m = re.search(r"(\d+) samples at ([\d.]+) Hz \(from t_s\)", r.stdout)
        self.assertIsNotNone(m, r.stdout + r.stderr)
        self.out = r.stdout
        return int(m.group(1)), float(m.group(2)), r.stderr

    def test_burst_clock_is_not_lost_samples(self):
        # the case: a true 99.3 Hz unit whose host reads every 50 ms and
        # stamps each read's samples 2 ms apart (median step 2 ms): 60 s of it
        rate, times, k = 99.3, [], 0
        for read in range(1200):
            t_read = 0.05 * (read + 1)
            while k / rate < t_read - 0.001:
                times.append(t_read + 0.002 * (len(times) - sum(1 for x in times if x < t_read)))
                k += 1
        n, got, err = self.analyze(self.write("burst.csv", times))
        print(f"burst clock: {n} samples read at {got} Hz")
        self.assertAlmostEqual(got, rate, delta=0.2)  # the file's mean rate
        self.assertNotIn("samples lost in", err)
        self.assertIn("comes in bursts", err)
        # its one still stretch lasts what the clock says (at the median step's
        # rate the still window was five seconds of real time): all of it but
        # the window, the trims and the guard (a quarter window) at its ends
        self.assertRegex(self.out, r"one plateau, t = [\d.]+\.\.[\d.]+ s \(5[789]\.\d s\)")

    def test_temperature_span_beside_the_band(self):
        # six faces of 10 s at 100 Hz while the unit warms from 25 to 30 °C
        # (issue 30: --temp-band-c 0 wrote a one-point range over such a
        # recording without a word): the range is printed beside the
        # recording's own span, and a band narrower than it is said
        d = tempfile.mkdtemp(prefix="smamid-band.")
        self.addCleanup(shutil.rmtree, d)
        path = os.path.join(d, "faces.csv")
        faces = [(0, 0, 1024), (0, 0, -1024), (1024, 0, 0), (-1024, 0, 0), (0, 1024, 0),
                 (0, -1024, 0)]
        with open(path, "w") as f:
            f.write("# sens_lsb_per_g = 1024\n# sample_rate_hz = 100\nx,y,z,temp_c\n")
            n = 1000 * len(faces)
            for k in range(n):
                x, y, z = faces[k // 1000]
                f.write(f"{x + (k * 7) % 3 - 1},{y + (k * 5) % 3 - 1},{z + (k * 3) % 3 - 1},"
                        f"{25 + 5 * k / (n - 1):.3f}\n")
        for band, outside in (("10", False), ("1", True)):
            r = subprocess.run([TOOL, "calibrate", "six-position", "--from-csv", path,
                                "--temp-band-c", band, "-o", os.path.join(d, f"b{band}.cal")],
                               capture_output=True, text=True, timeout=60)
            print(r.stdout, r.stderr)
            self.assertEqual(r.returncode, 0, r.stderr)
            # the still stretches' own, t = 1.2 to 58.7 s of the 25-30 °C ramp
            self.assertIn("the test's readings spanned 25.1..29.9 °C", r.stdout)
            lo, hi = 27.5 - float(band), 27.5 + float(band)
            self.assertRegex(r.stdout, rf"holds over {lo:.1f}\.\.{hi:.1f} °C")
            self.assertEqual("reach outside the calibration's range" in r.stderr, outside)

    def test_six_position_names_the_missing_faces(self):
        # 60 s with +Z up only, at 100 Hz: the test needs the other five faces,
        # not a shorter --min-still-s
        d = tempfile.mkdtemp(prefix="smamid-faces.")
        self.addCleanup(shutil.rmtree, d)
        path = os.path.join(d, "one-face.csv")
        with open(path, "w") as f:
            f.write("# sens_lsb_per_g = 1024\n# sample_rate_hz = 100\nx,y,z\n")
            for i in range(6000):
                f.write(f"{(i * 7) % 3 - 1},{(i * 5) % 3 - 1},1024\n")
        r = subprocess.run([TOOL, "calibrate", "six-position", "--from-csv", path, "-o",
                            os.path.join(d, "out.cal")], capture_output=True, text=True,
                           timeout=60)
        print(r.stderr)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("with -Z +X -X +Y -Y up", r.stderr)
        self.assertIn("does not hold every face", r.stderr)
        self.assertNotIn("--min-still-s", r.stderr)
        self.assertFalse(os.path.exists(os.path.join(d, "out.cal")))
        # the same file analyzed: one still stretch is a reading to check (a level
        # table), not a failure: its mean, |a| and every tilt with σ. The file's
        # x and y average 0 counts and z is 1024 counts, 1 g: pitch and roll 0,
        # |a| 1 g
        r = subprocess.run([TOOL, "analyze", path], capture_output=True, text=True, timeout=60)
        print(r.stdout)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("one plateau", r.stdout)
        m = re.search(r"\|a\| ([\d.]+) mg, ([+-][\d.]+) mg from 1 g", r.stdout)
        self.assertIsNotNone(m, r.stdout)
        self.assertLess(abs(float(m.group(2))), 0.05)
        for name in ("pitch", "roll"):
            m = re.search(name + r" \(tri-axial, about h[12]\)\s+([+-][\d.]+) gon ± ([\d.]+)",
                          r.stdout)
            self.assertIsNotNone(m, r.stdout)
            self.assertLessEqual(abs(float(m.group(1))), 3 * float(m.group(2)) + 1e-4)
        # a band of 0 °C would write a range of one point: refused, with the way out
        r = subprocess.run([TOOL, "calibrate", "six-position", "--from-csv", path, "-o",
                            os.path.join(d, "out.cal"), "--temp-band-c", "0"],
                           capture_output=True, text=True, timeout=60)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("--temp-band-c 0: 0.5..200", r.stderr)
        self.assertIn("--temp-range-c", r.stderr)

    def positions(self, name, rests, turn_s, rate=100):
        # a unit turned about x through len(rests) positions 10 gon apart, at rest
        # rests[i] seconds at each, turning turn_s between; 1 count of noise
        import math
        import random
        rnd = random.Random(7)
        d = tempfile.mkdtemp(prefix="smamid-rests.")
        self.addCleanup(shutil.rmtree, d)
        path = os.path.join(d, name)
        angles = []
        for i, rest in enumerate(rests):
            angles += [-55 + 10 * i] * round(rest * rate)
            if i + 1 < len(rests):
                n = round(turn_s * rate)
                angles += [-55 + 10 * i + 10 * (k + 1) / (n + 1) for k in range(n)]
        with open(path, "w") as f:
            f.write(f"# sens_lsb_per_g = 1024\n# sample_rate_hz = {rate}\nx,y,z\n")
            for a in angles:
                t = a * math.pi / 200
                f.write(f"{round(1024 * math.sin(t) + rnd.gauss(0, 1))},"
                        f"{round(rnd.gauss(0, 1))},{round(1024 * math.cos(t) + rnd.gauss(0, 1))}\n")
        return path

    def plateaus(self, path, *opts):
        r = subprocess.run([TOOL, "analyze", path, *opts], capture_output=True, text=True,
                           timeout=60)
        m = re.search(r"(\d+) plateaus", r.stdout + r.stderr)
        return (int(m.group(1)) if m else 0), r

    def test_short_rests_are_found(self):
        # 12 positions of 1.0 s (a 1-s window never fitted in them: exit 5 at
        # every --min-still-s), and a hand-held set with rests of 0.3-0.4 s
        twelve = self.positions("twelve.csv", [1.0] * 12, 0.5)
        n, r = self.plateaus(twelve, "--min-still-s", "0.5")
        print(r.stdout, r.stderr)
        self.assertEqual(n, 12, r.stdout + r.stderr)
        hand = self.positions("hand.csv", [0.3, 0.4, 0.35, 0.3, 0.4, 0.35, 0.3, 0.4], 0.3)
        n, r = self.plateaus(hand, "--min-still-s", "0.1")
        self.assertEqual(n, 8, r.stdout + r.stderr)
        # at the defaults each 1-s window holds a turn: the tool says what to give
        # (not that nothing helps), and what it says works
        for path in (twelve, hand):
            n, r = self.plateaus(path)
            print(r.stderr)
            self.assertEqual(n, 0)
            self.assertIn("half the rests' length", r.stderr)
            self.assertNotIn("Neither --still-k nor --min-still-s", r.stderr)
        n, r = self.plateaus(hand, "--min-still-s", "0.15")  # half the shortest rest
        self.assertEqual(n, 8, r.stdout + r.stderr)
        # what cannot work says why: rests of 0.1 s at 100 Hz are shorter than two
        # of the fewest samples a window's variance is judged on (9)
        brief = self.positions("brief.csv", [0.1] * 8, 0.3)
        n, r = self.plateaus(brief, "--min-still-s", "0.05")
        self.assertEqual(n, 0)
        self.assertIn("a still window needs 9 samples", r.stderr)
        self.assertIn("rest the unit at least", r.stderr)

    def test_figure_dates_and_a_bad_start(self):
        # the figure's title spans the recording: 3 positions of 20 s turned in 1 s
        # (62 s at 100 Hz, the last sample at 61.99 s) from 23:59:50 on New Year's
        # Eve end at 00:00:52 the next day, which the title names
        path = self.positions("eve.csv", [20, 20, 20], 1.0)
        with open(path) as f:
            body = f.read()
        with open(path, "w") as f:
            f.write("# serial = 42\n# start_utc = 2026-12-31T23:59:50Z\n" + body)
        svg = path[:-4] + ".svg"
        r = subprocess.run([TOOL, "analyze", path, "--plot", svg], capture_output=True,
                           text=True, timeout=60)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        texts = ["".join(t.itertext()).strip() for t in ET.parse(svg).iter()
                 if t.tag.endswith("}text")]
        self.assertIn("unit serial-42, 2026-12-31 23:59:50 to 2027-01-01 00:00:52 UTC, eve.csv",
                      texts)
        self.assertIn("change of tilt (gon)", texts)
        # a start that is not UTC in ISO 8601 is refused with the form it takes
        with open(path, "w") as f:
            f.write("# start_utc = 2026-12-31 23:59:50\n" + body)
        r = subprocess.run([TOOL, "analyze", path], capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
        self.assertIn("start_utc = 2026-12-31 23:59:50: the first sample's time, UTC, as "
                      "2026-12-24T10:30:00Z", r.stderr)

    def test_even_clock_with_gaps_is(self):
        # 100 Hz, 60 s, with two real gaps of 200 samples each: 400 lost in 2 gaps
        times = [i / 100 for i in range(6000) if not (1000 <= i < 1200 or 4000 <= i < 4200)]
        n, got, err = self.analyze(self.write("gaps.csv", times))
        self.assertAlmostEqual(got, 100, delta=0.01)
        self.assertIn("400 samples lost in 2 gaps", err)
        self.assertNotIn("comes in bursts", err)


class Analyze(unittest.TestCase):
    """The paper's test recorded with `record` and analyzed: the table, the
    uni-axial mean deviation, and the figures."""

    def test_paper_recording(self):
        bus, csv, r = record_paper_test(self, "paper-test.scn")
        try:
            # every sample in order, each once; at eight times real time the ring
            # turns in 125 ms, and on a shared machine a stalled read may let a few
            # leave it first: they are counted, and must stay rare
            lost = int(re.search(r", (\d+) lost", r.stdout).group(1))
            self.assertLessEqual(lost, 10160 // 100)
            svg = bus.path("unit1.svg")
            r = bus.tool("analyze", csv, "--expected", "300:284:-1", "--plot", svg)
            print(r.stdout)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("17 plateaus", r.stdout)
            m = re.search(r"x \(eq\.6\)\s+mean ([\d.]+) gon\s+max ([\d.]+) gon\s+\((\d+) angles\)",
                          r.stdout)
            self.assertIsNotNone(m)
            self.assertEqual(int(m.group(3)), 16)
            b = re.search(r"bi-axial \(eq\.9\)\s+mean ([\d.]+) gon", r.stdout)
            x_dev, bi_dev = float(m.group(1)), float(b.group(1))
            print(f"mean deviation: x {x_dev:.4f} gon (paper 0.05), bi-axial {bi_dev:.4f} gon "
                  f"(paper 0.08)")
            # the paper's figures (section 3.2-3.3: 0.05 and 0.08 gon, bi-axial worse)
            # within 30 %: the scenario gives its units the errors real ones have
            self.assertLessEqual(abs(x_dev - 0.05), 0.3 * 0.05)
            self.assertLessEqual(abs(bi_dev - 0.08), 0.3 * 0.08)
            self.assertGreater(bi_dev, x_dev)
            # the live view agrees with the recording: the unit holds the last plateau
            rows = re.findall(r"^\s+16\s+[\d.]+\s+([-\d.]+)\s", r.stdout, re.M)
            self.assertEqual(len(rows), 1)
            r = bus.tool("read", *bus.bus(), "-u", "1", "--count", "3")
            self.assertEqual(r.returncode, 0, r.stderr)
            live = [(float(p), float(s)) for p, s in
                    re.findall(r"pitch_gon=([-\d.]+) pitch_sigma_gon=([\d.]+)", r.stdout)]
            self.assertEqual(len(live), 3)
            for pitch, sigma in live:
                print(f"live pitch {pitch:.4f} ± {sigma:.4f} gon, recorded {rows[0]} gon")
                self.assertLessEqual(abs(pitch - float(rows[0])), 4 * sigma)
            # a figure for a report (issue 30, point 7): the unit, its serial and
            # the dates in the title, the recording's start as record wrote it
            with open(csv) as f:
                header = f.read(4096)
            serial = re.search(r"^# serial = (\d+)$", header, re.M).group(1)
            start = re.search(r"^# start_utc = (\d{4}-\d\d-\d\d)T(\d\d:\d\d:\d\d)Z$", header,
                              re.M)
            self.assertIsNotNone(start, header)
            tree = ET.parse(svg)
            texts = [("".join(t.itertext())).strip() for t in tree.iter()
                     if t.tag.endswith("}text") or t.tag == "text"]
            title = next((t for t in texts if t.startswith("unit ")), "")
            print("title:", title)
            self.assertIn(f"unit serial-{serial} (address 1), {start.group(1)} {start.group(2)}"
                          f" to ", title)
            self.assertTrue(title.endswith(" UTC, unit1.csv"), title)
            # each method's residuals on a panel of its own, every change with its
            # ±2σ, every axis with its unit
            for label in ("x (eq.6)", "z (eq.8)", "bi-axial (eq.9)", "tri-axial"):
                self.assertIn(f"residuals: {label} (bars ±2σ)", texts)
            for axis in ("imposed change of tilt (gon)", "measured change of tilt (gon)",
                         "measured − imposed (mgon)", "time from the first sample (s)",
                         "acceleration (g)"):
                self.assertIn(axis, texts)
            self.assertIn("the recording, plateaus shaded", texts)
            # and as PNG, for a word processor
            png = bus.path("unit1.png")
            r = bus.tool("analyze", csv, "--expected", "300:284:-1", "--plot", png)
            self.assertEqual(r.returncode, 0, r.stderr)
            with open(png, "rb") as f:
                head = f.read(24)
            self.assertEqual(head[:8], b"\x89PNG\r\n\x1a\n")
            width, height = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
            self.assertEqual((width, height), (1100, 260 * 6 + 60))
            r = bus.tool("analyze", csv, "--plot", bus.path("unit1.pdf"))
            self.assertEqual(r.returncode, 2)
            self.assertIn("a name ending in .svg or .png", r.stderr)
            if os.environ.get("SMAMID_KEEP_PLOT"):
                shutil.copy(svg, os.environ["SMAMID_KEEP_PLOT"])
                shutil.copy(png, os.environ["SMAMID_KEEP_PLOT"] + ".png")
        finally:
            bus.close()


class MultiPosition(unittest.TestCase):
    """A recording of twelve orientations (the operator turns the unit while
    `record` runs) and the 9-parameter fit: it recovers the simulated bias
    and scale factor."""

    # pitch, roll (gon): the six faces and six between them
    TURNS = [(0, 0), (100, 0), (-100, 0), (0, 100), (0, -100), (0, 200), (50, 0), (-50, 100),
             (50, -100), (0, 50), (-50, 150), (50, 250)]
    HOLD_S = 6  # unit seconds in each

    def test_fit_recovers_the_errors(self):
        bus = Bus(SIX, 8)
        try:
            csv = bus.path("multi.csv")
            seconds = len(self.TURNS) * self.HOLD_S
            rec = subprocess.Popen([TOOL, "record", *bus.bus(), "-u", "1", "--seconds",
                                    str(seconds), "-o", csv], stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True)
            for pitch, roll in self.TURNS:
                bus.turn(1, pitch, roll)
                time.sleep(self.HOLD_S / bus.factor)
            out, err = rec.communicate(timeout=60)
            self.assertEqual(rec.returncode, 0, err)
            cal = bus.path("multi.cal")
            r = bus.tool("calibrate", "multi-position", "--from-csv", csv, "-o", cal,
                         "--min-still-s", "3")
            print(r.stdout, r.stderr)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("of 12 orientations", r.stdout)
            with open(cal) as f:
                text = f.read()
            bias = [int(v) for v in re.search(r"^bias_ug = (.*)$", text, re.M).group(1).split()]
            scale = [int(v) for v in re.search(r"^scale_ppb = (.*)$", text, re.M).group(1).split()]
            for i in range(3):
                # each orientation's mean: about 5 s of 40 Hz at 0.57 mg (noise and
                # rounding), 40 µg; the four to six orientations that weigh on an axis
                # fix its bias and scale to about 40 µg/√3 = 23 µg and 23 ppm, a little
                # more for the misalignments the fit also estimates: allow 4 to 6 of that
                self.assertLessEqual(abs(bias[i] - 1000 * BIAS_MG[i]), 100, i)
                self.assertLessEqual(abs(scale[i] - 1000 * SCALE_PPM[i]), 150000, i)
        finally:
            bus.close()


class Thermal(unittest.TestCase):
    """Two calibrations 20 °C apart give the straight line through them."""

    def test_two_temperatures(self):
        d = tempfile.mkdtemp(prefix="smamid-tool.")
        try:
            for name, t, b, s in (("cold", 10, (1000, -500, 200), (1000000, 0, -200000)),
                                  ("warm", 30, (1400, -300, 200), (1200000, 100000, -200000))):
                with open(os.path.join(d, name + ".cal"), "w") as f:
                    f.write(f"[calibration]\nformat = 1\nref_temp_c = {t}\n"
                            f"temp_range_c = {t} {t}\nbias_ug = {' '.join(map(str, b))}\n"
                            f"scale_ppb = {' '.join(map(str, s))}\n")
            out = os.path.join(d, "thermal.cal")
            r = subprocess.run([TOOL, "calibrate", "thermal", os.path.join(d, "cold.cal"),
                                os.path.join(d, "warm.cal"), "-o", out], capture_output=True,
                               text=True)
            print(r.stdout)
            self.assertEqual(r.returncode, 0, r.stderr)
            with open(out) as f:
                text = f.read()
            # at the mean temperature, 20 °C, the mean of the two; the slopes per °C
            self.assertIn("ref_temp_c = 20.000", text)
            self.assertIn("temp_range_c = 10.000 30.000", text)
            self.assertIn("bias_ug = 1200 -400 200", text)
            self.assertIn("scale_ppb = 1100000 50000 -200000", text)
            self.assertIn("bias_tc_ng_per_c = 20000 10000 0", text)
            self.assertIn("scale_tc_ppb_per_c = 10000 5000 0", text)
            r = subprocess.run([TOOL, "calibrate", "thermal", os.path.join(d, "cold.cal"),
                                os.path.join(d, "cold.cal"), "-o", out], capture_output=True,
                               text=True)
            self.assertEqual(r.returncode, 5)
            self.assertIn("all made at one temperature", r.stderr)
        finally:
            shutil.rmtree(d, ignore_errors=True)


def field_export(path, k=0.03, lag_h=1.5, days=14, trend=0.0, swing=15.0, front=4.0,
                 noise=0.002, units=("A",), seed=1):
    """A unit's results as smamid-centre export results writes them, made from
    the physics the field fit assumes: a change of k gon/degC of the sensor's
    temperature, which follows the air through a first-order lag (integrated
    exactly a minute at a time), a trend, white noise; one result in 10
    minutes. The air: a daily cycle of SWING peak to peak, a front of FRONT
    degC on day 5."""
    import math
    import random
    rnd = random.Random(seed)

    def air(t):
        return (12 + swing / 2 * math.sin(2 * math.pi * (t / 3600 - 9) / 24) +
                (front if t > 5 * 86400 else 0))
    with open(path, "w") as f:
        f.write("site,unit,seq,time,time_ms,gateway,method,angle_gon,angle_deg,sigma_gon,"
                "change_gon,sigma_change_gon,change_raw_gon,acc_x_g,acc_y_g,acc_z_g,"
                "temperature_c,still,saturated,alarm_level,late\n")
        for u in units:
            sensor, seq, t, step = air(0), 0, 0, 60
            while t <= days * 86400:
                if t % 600 == 0:
                    seq += 1
                    c = k * (sensor - 12) + trend * t / 86400 + rnd.gauss(0, noise)
                    f.write(f"s,{u},{seq},2026-12-01T00:00:00.000Z,{1798000000000 + t * 1000},"
                            f"gw1,x,1,0.9,0.001,{c:.6f},0.001,{c:.6f},0,0,1,{air(t):.3f},"
                            "true,false,0,false\n")
                a = math.exp(-step / (lag_h * 3600))
                sensor = air(t + step) + (sensor - air(t + step)) * a
                t += step


class CalibrateField(unittest.TestCase):
    """smamid calibrate field: the gateway's in-place thermal fit on a centre
    export, on results made from known physics (field_export): the apparent
    tilt per degC and the lag found, the daily swing taken out; refused, with
    the reason, for a unit that moves and for a temperature that hardly
    moves; a file of two units asks which."""

    def run_fit(self, path, *args):
        r = subprocess.run([TOOL, "calibrate", "field", *args, path], capture_output=True,
                           text=True)
        print(r.stdout + r.stderr)
        return r

    def test_known_physics(self):
        d = tempfile.mkdtemp(prefix="smamid-field.")
        try:
            good = os.path.join(d, "good.csv")
            field_export(good)
            r = self.run_fit(good)
            self.assertEqual(r.returncode, 0)
            m = re.search(r"fitted: ([-+0-9.]+) gon/degC \(\+- ([0-9.]+)\), lag ([0-9.]+) h",
                          r.stdout)
            k, lag = float(m.group(1)), float(m.group(3))
            # within 1 % of the 0.03 gon/degC made: the fit's lag integrates the
            # temperature a result at a time (10 min), the physics a minute at a time
            self.assertLess(abs(k - 0.03), 0.0003)
            self.assertEqual(lag, 1.5)  # on the fit's grid of quarter hours
            ratio = float(re.search(r"ratio ([0-9.]+)", r.stdout).group(1))
            self.assertLess(ratio, 0.1)  # issue 28: the residual daily amplitude <= 10 %

            moving = os.path.join(d, "moving.csv")
            field_export(moving, trend=0.1)  # 0.1 gon/day: 5 times thermal_max_trend
            r = self.run_fit(moving)
            self.assertEqual(r.returncode, 5)
            self.assertIn("refused: the unit moved: +0.10", r.stdout)

            calm = os.path.join(d, "calm.csv")
            field_export(calm, swing=1.0, front=0)  # 1 degC a day: under the 3 needed
            r = self.run_fit(calm)
            self.assertEqual(r.returncode, 5)
            self.assertIn("refused: the temperature moved", r.stdout)
            r = self.run_fit(calm, "--min-range-c", "0.5")
            self.assertEqual(r.returncode, 0)

            two = os.path.join(d, "two.csv")
            field_export(two, units=("A", "B"), days=8)
            r = self.run_fit(two)
            self.assertEqual(r.returncode, 2)
            self.assertIn("unit B after unit A: say which with --unit NAME", r.stderr)
            r = self.run_fit(two, "--unit", "B", "--days", "4")
            self.assertEqual(r.returncode, 0)
            self.assertIn("unit B: 1153 results", r.stdout)

            bad = os.path.join(d, "bad.csv")
            with open(bad, "w") as f:
                f.write("site,unit,seq,time_ms,temperature_c\ns,A,1,0,20\n")
            r = self.run_fit(bad)
            self.assertEqual(r.returncode, 2)
            self.assertIn("bad.csv:1: no column change_gon", r.stderr)
        finally:
            shutil.rmtree(d, ignore_errors=True)


if __name__ == "__main__":
    unittest.main(verbosity=2)
