# SPDX-License-Identifier: MIT
"""The field tool on real sensors' data, not the simulator's: the shared Xsens
recording of IMU-TK with default options, and synthetic recordings with the
noise of real parts (0.1 to 60 mg, white plus a little drift, 10 to 1000 Hz)
in the formats other loggers write (counts with an offset, g, m/s², jittery
timestamps, no temperature, lost samples), through every detector and every
calibration path from a recording.

usage: test_real_sensors.py BUILD_DIR [unittest args, e.g. Xsens]"""

import math
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import unittest

BUILD = sys.argv.pop(1) if len(sys.argv) > 1 else "build/host"
TOOL = os.path.join(BUILD, "bin", "smamid")
SHARED = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "shared", "data")
XSENS = os.path.join(SHARED, "imu_tk_xsens", "xsens_acc.csv")

# The parts: noise (mg, per axis), rate (Hz), and how their logger writes the
# samples. From a navigation-grade unit to a consumer IMU at full rate.
PARTS = [
    # noise, rate, unit, sens (counts/g), offset, timestamps, temperature
    dict(noise_mg=0.1, rate=40, unit="counts", sens=1024, offset=0, clock="seq", temp=True),
    dict(noise_mg=2, rate=100, unit="counts", sens=16384, offset=0, clock="jitter", temp=False),
    dict(noise_mg=6, rate=49.7, unit="g", sens=None, offset=0, clock="t", temp=True),
    dict(noise_mg=20, rate=10, unit="m/s2", sens=None, offset=0, clock="jitter", temp=False),
    dict(noise_mg=60, rate=1000, unit="counts", sens=16384, offset=32768, clock="rate",
         temp=False),
]
G_MPS2 = 9.80665
# The drift, as a fraction of the white noise (rms of a random walk at the end
# of a recording). The tool's sigma is of white noise only (sigma / sqrt(n)):
# the bounds below add this drift, which the test knows and the tool does not.
DRIFT = 0.1


def run(*args):
    return subprocess.run([TOOL, *args], capture_output=True, text=True, timeout=300)


class Unit:
    """A unit's true errors, the calibration model of include/smamid/calib.h:
    r = (1 + s) u + b per axis, a = M u with M upper-triangular."""

    def __init__(self, rng, cross=True):
        self.b = [rng.uniform(-30, 30) * 1e-3 for _ in range(3)]       # g
        self.s = [rng.uniform(-8000, 8000) * 1e-6 for _ in range(3)]   # 1
        self.m = [[1, rng.uniform(-0.01, 0.01) if cross else 0, rng.uniform(-0.01, 0.01) if cross
                   else 0], [0, 1, rng.uniform(-0.01, 0.01) if cross else 0], [0, 0, 1]]

    def reading(self, a):
        """The reading in g of a true specific force a (g)."""
        u = [0, 0, 0]
        u[2] = a[2]
        u[1] = a[1] - self.m[1][2] * u[2]
        u[0] = a[0] - self.m[0][1] * u[1] - self.m[0][2] * u[2]
        return [(1 + self.s[i]) * u[i] + self.b[i] for i in range(3)]


def normalize(v):
    n = math.sqrt(sum(x * x for x in v))
    return [x / n for x in v]


def schedule(rng, attitudes, hold_s, move_s, lead_move):
    """(t_start, t_end, attitude or None) segments: still, then a turn to the next."""
    segs, t = [], 0.0
    if lead_move:
        segs.append((t, t + move_s, None))
        t += move_s
    for k, a in enumerate(attitudes):
        segs.append((t, t + hold_s, a))
        t += hold_s
        if k + 1 < len(attitudes):
            segs.append((t, t + move_s, None))
            t += move_s
    return segs


def samples(rng, unit, part, segs, drop=0.0, drift=DRIFT):
    """(t, reading in g, temp) at the part's rate: white noise plus a slow
    drift of each axis (a random walk reaching drift sigma, rms, at the end of
    the recording), and, when drop > 0, runs of lost samples."""
    rate, sigma = part["rate"], part["noise_mg"] * 1e-3
    end = segs[-1][1]
    n = int(end * rate)
    walk = [0.0, 0.0, 0.0]
    step = drift * sigma / math.sqrt(n)
    out, k, lost_run = [], 0, 0
    for i in range(n):
        t = i / rate
        while segs[k][1] <= t and k + 1 < len(segs):
            k += 1
        t0, t1, att = segs[k]
        if att is None:
            # a hand turning the unit from one attitude to the next, shaking a little
            prev = segs[k - 1][2] if k > 0 and segs[k - 1][2] else [0, 0, 1]
            nxt = segs[k + 1][2] if k + 1 < len(segs) else prev
            f = (t - t0) / (t1 - t0)
            a = normalize([prev[j] * (1 - f) + nxt[j] * f + 0.02 * rng.gauss(0, 1)
                           for j in range(3)])
        else:
            a = att
        r = unit.reading(a)
        for j in range(3):
            walk[j] += step * rng.gauss(0, 1)
            r[j] += sigma * rng.gauss(0, 1) + walk[j]
        if lost_run > 0:
            lost_run -= 1
            continue
        run = max(2, round(rate / 4))  # a quarter of a second: a poll of the ring missed
        if drop and rng.random() < drop / run:
            lost_run = run - 1
            continue
        out.append((i, t, r, 20.0 + 0.5 * t / end))
    return out


def write(path, part, rows, name="synthetic"):
    """The recording as that part's logger would write it, with the header
    lines docs/recording-csv.md asks for."""
    unit, sens, off = part["unit"], part["sens"], part["offset"]
    cols = []
    with open(path, "w") as f:
        f.write(f"# {name}: {part['noise_mg']} mg at {part['rate']} Hz\n")
        if unit == "counts":
            f.write(f"# sens_lsb_per_g = {sens}\n")
            if off:
                f.write(f"# offset_counts = {off}\n")
        else:
            f.write(f"# unit = {unit}\n")
        if part["clock"] in ("seq", "rate"):
            f.write(f"# sample_rate_hz = {part['rate']}\n")
        if part["clock"] == "seq":
            cols.append("seq")
        if part["clock"] in ("t", "jitter"):
            cols.append("t_s")
        cols += ["x", "y", "z"]
        if part["temp"]:
            cols.append("temp_c")
        f.write(",".join(cols) + "\n")
        rng = random.Random(7)
        for i, t, r, temp in rows:
            v = []
            if part["clock"] == "seq":
                v.append(str(1000 + i))
            if part["clock"] == "t":
                v.append(f"{t:.6f}")
            if part["clock"] == "jitter":
                # a logger's clock: each stamp up to 20 % of a period off
                v.append(f"{t + rng.uniform(-0.2, 0.2) / part['rate']:.6f}")
            for x in r:
                if unit == "counts":
                    v.append(str(round(x * sens) + off))
                elif unit == "g":
                    v.append(f"{x:.7f}")
                else:
                    v.append(f"{x * G_MPS2:.6f}")
            if part["temp"]:
                v.append(f"{temp:.3f}")
            f.write(",".join(v) + "\n")


def read_cal(path):
    cal = {}
    with open(path) as f:
        for line in f:
            if "=" in line:
                k, v = (x.strip() for x in line.split("=", 1))
                cal[k] = v
    return cal


def step_g(part):
    """One count, g (the quantization step); 0 for samples in physical units."""
    return 1.0 / part["sens"] if part["sens"] else 0.0


def quant_allowance(part):
    """Where the noise is below one count it does not dither the converter:
    a still mean then sits anywhere within half a count of the truth
    (averaging cannot remove it). Otherwise the rounding averages out."""
    q = step_g(part)
    return q / 2 if part["noise_mg"] * 1e-3 < q else 0.0


FACES = [[0, 0, 1], [0, 0, -1], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]]


class Xsens(unittest.TestCase):
    """IMU-TK's Xsens session through the tool, default options."""

    def setUp(self):
        # the shared recording is part of the test: missing is a failure, not a skip
        self.assertTrue(os.path.exists(XSENS), f"{XSENS} not found")
        self.dir = tempfile.mkdtemp(prefix="smamid-real.")

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def convert(self, sens):
        """The Xsens file given the three header lines of docs/recording-csv.md."""
        path = os.path.join(self.dir, f"xsens-{'-'.join(map(str, sens))}.csv")
        with open(XSENS) as src, open(path, "w") as dst:
            dst.write("# Xsens MTi, IMU-TK test data\n"
                      f"# sens_lsb_per_g = {' '.join(map(str, sens))}\n"
                      "# offset_counts = 32768\nt_s,x,y,z\n")
            next(src)
            shutil.copyfileobj(src, dst)
        return path

    def fit(self, sens):
        out = os.path.join(self.dir, "xsens.cal")
        r = run("calibrate", "multi-position", "--from-csv", self.convert(sens), "-o", out)
        print(r.stdout, r.stderr)
        self.assertEqual(r.returncode, 0, r.stderr)
        b = [float(x) for x in re.search(r"bias B \(the file's counts\) (\S+) (\S+) (\S+)",
                                         r.stdout).groups()]
        k = [float(x) for x in re.search(r"scale K \(g per count\) (\S+) (\S+) (\S+)",
                                         r.stdout).groups()]
        n = int(re.search(r"of (\d+) orientations", r.stdout).group(1))
        return b, k, n, read_cal(out)

    def test_multi_position_defaults_reproduce_imu_tk(self):
        # Published IMU-TK result on this file (shared/data/imu_tk_xsens/README.md,
        # k = 6, g = 9.81744 m/s²): K in (m/s²)/count, B in counts.
        k_ref = [0.00241278, 0.00242712, 0.00241168]
        b_ref = [33124.2, 33275.2, 32364.4]
        b, k, n, cal = self.fit([4060, 4060, 4060])
        for i in range(3):
            rel = k[i] * 9.81744 / k_ref[i] - 1
            print(f"axis {'xyz'[i]}: K {k[i] * 9.81744:.8f} (imu_tk {k_ref[i]}, {rel:+.1e}), "
                  f"B {b[i]:.2f} (imu_tk {b_ref[i]}, {b[i] - b_ref[i]:+.2f} counts)")
            self.assertLessEqual(abs(rel), 2e-4)
            self.assertLessEqual(abs(b[i] - b_ref[i]), 2)
        self.assertGreaterEqual(n, 36)
        # a calibration at one temperature holds over a band around it
        lo, hi = map(float, cal["temp_range_c"].split())
        self.assertEqual((lo, hi), (10.0, 30.0))

        # Each axis's own sensitivity: other header sensitivities, the same
        # physical calibration (the same fit in counts, each axis converted back
        # with its own sensitivity).
        b2, k2, n2, cal2 = self.fit([4069, 4000, 4140])
        self.assertEqual(n2, n)
        for i, s in enumerate([4069, 4000, 4140]):
            # the readers round each sample to 1 µg (0.002 counts at 4069/g): the
            # means, and so the fit, move by that much at most
            self.assertAlmostEqual(b2[i], b[i], delta=0.01)
            self.assertAlmostEqual(k2[i] / k[i], 1, delta=5e-6)
            # the file's bias in µg and scale in ppb follow that axis's sensitivity
            bias_ug = int(cal2["bias_ug"].split()[i])
            self.assertAlmostEqual(bias_ug, (b2[i] - 32768) * 1e6 / s, delta=1)
            scale = int(cal2["scale_ppb"].split()[i])
            self.assertAlmostEqual(scale, (1 / (k2[i] * s) - 1) * 1e9, delta=3)

    def test_analyze_finds_the_orientations(self):
        r = run("analyze", self.convert([4060, 4060, 4060]), "-m", "triaxial")
        print(r.stdout[:400], r.stderr)
        self.assertEqual(r.returncode, 0, r.stderr)
        n = int(re.search(r"(\d+) plateaus \(noise", r.stdout).group(1))
        self.assertGreaterEqual(n, 30)


class Synthetic(unittest.TestCase):
    """Recordings with real parts' noise, rates and formats."""

    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="smamid-real.")

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def path(self, name):
        return os.path.join(self.dir, name)

    def test_six_position_every_noise(self):
        # each part with the drift the tool cannot see, and without: then the
        # errors are the sigma's own business
        for drift in (DRIFT, 0):
            for n, part in enumerate(PARTS):
                with self.subTest(noise_mg=part["noise_mg"], drift=drift):
                    self.six_position(n, part, drift)

    def six_position(self, n, part, drift):
        rng = random.Random(100 + n)
        unit = Unit(rng, cross=False)
        segs = schedule(rng, FACES, 30, 3, lead_move=False)
        csv = self.path(f"six-{n}.csv")
        write(csv, part, samples(rng, unit, part, segs, drift=drift))
        out = self.path(f"six-{n}.cal")
        r = run("calibrate", "six-position", "--from-csv", csv, "-o", out)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        rows = dict((a, tuple(map(float, v))) for a, *v in re.findall(
            r"^\s+([xyz])\s+([-+\d.]+)\s+([\d.]+)\s+([-+\d.]+)\s+([\d.]+)\s+([\d.]+)$",
            r.stdout, re.M))
        cal = read_cal(out)
        for i, a in enumerate("xyz"):
            bias_g = int(cal["bias_ug"].split()[i]) * 1e-6
            scale = int(cal["scale_ppb"].split()[i]) * 1e-9
            sb, ss = rows[a][1] * 1e-3, rows[a][3] * 1e-6
            eb, es = bias_g - unit.b[i], scale - unit.s[i]
            print(f"{part['noise_mg']:>5} mg {part['rate']:>6} Hz {a} drift {drift}: bias error "
                  f"{eb * 1e3:+.4f} mg (sigma {sb * 1e3:.4f}), scale error "
                  f"{es * 1e6:+.1f} ppm (sigma {ss * 1e6:.1f})")
            # 4 of the predicted sigma (18 comparisons; it counts the
            # rounding a noise below one count leaves, smamid_sem_quantized)
            # with the drift that sigma does not see (at most drift sigma,
            # rms, on each face), plus the table's rounding
            d = drift * part["noise_mg"] * 1e-3
            self.assertLessEqual(abs(eb), 4 * math.hypot(sb, d) + 1e-6, (a, r.stdout))
            self.assertLessEqual(abs(es), 4 * math.hypot(ss, d) + 1e-7, (a, r.stdout))

    def test_multi_position_every_noise(self):
        for n, part in enumerate(PARTS):
            with self.subTest(noise_mg=part["noise_mg"]):
                rng = random.Random(200 + n)
                unit = Unit(rng)
                atts = [normalize([rng.gauss(0, 1) for _ in range(3)]) for _ in range(12)]
                atts += FACES  # spread enough to see every parameter
                rng.shuffle(atts)
                hold = 8
                segs = schedule(rng, atts, hold, 2, lead_move=True)  # no still start
                csv = self.path(f"multi-{n}.csv")
                write(csv, part, samples(rng, unit, part, segs))
                out = self.path(f"multi-{n}.cal")
                r = run("calibrate", "multi-position", "--from-csv", csv, "-o", out)
                self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
                found = int(re.search(r"of (\d+) orientations", r.stdout).group(1))
                self.assertEqual(found, len(atts), r.stdout)
                cal = read_cal(out)
                # A mean of a still stretch (the hold less the detector's 1 s) has
                # sigma_m = noise / sqrt(samples), and the drift adds up to DRIFT
                # sigma; nine parameters from 18 such means are known to a few of
                # that: 6 of it, plus half a count where the noise cannot dither.
                sm = part["noise_mg"] * 1e-3 / math.sqrt((hold - 1.5) * part["rate"])
                lim = 6 * math.hypot(sm, DRIFT * part["noise_mg"] * 1e-3) + quant_allowance(part)
                cross = [float(x) for x in cal["cross"].split()]
                for i, a in enumerate("xyz"):
                    eb = int(cal["bias_ug"].split()[i]) * 1e-6 - unit.b[i]
                    es = int(cal["scale_ppb"].split()[i]) * 1e-9 - unit.s[i]
                    print(f"{part['noise_mg']:>5} mg {part['rate']:>6} Hz {a}: bias error "
                          f"{eb * 1e3:+.4f} mg, scale error {es * 1e6:+.1f} ppm "
                          f"(limit {lim * 1e3:.4f} mg / {lim * 1e6:.0f} ppm)")
                    self.assertLessEqual(abs(eb), lim, r.stdout)
                    self.assertLessEqual(abs(es), lim, r.stdout)
                for (i, j) in ((0, 1), (0, 2), (1, 2)):
                    self.assertLessEqual(abs(cross[3 * i + j] - unit.m[i][j]), lim, r.stdout)

    def test_analyze_every_noise_with_lost_samples(self):
        # The paper's test: 17 plateaus 1 gon apart, 12 s still, 3 s to turn. A
        # step is found when the means either side of it differ by many sigma
        # of their difference, sigma sqrt(2 / n): for the 20-mg part at 10 Hz a
        # 1-gon step (15.7 mg) is under 5 of them, so it is turned 5 gon a step.
        for n, part in enumerate(PARTS):
            sigma_diff_mg = part["noise_mg"] * math.sqrt(2 / (12 * part["rate"]))
            step = 5 if 15.7 < 8 * sigma_diff_mg else 1
            for drop in (0.0, 0.33):
                with self.subTest(noise_mg=part["noise_mg"], lost=drop):
                    rng = random.Random(300 + n)
                    unit = Unit(rng)
                    atts = [[math.sin(j * step * math.pi / 200), 0,
                             math.cos(j * step * math.pi / 200)] for j in range(17)]
                    segs = schedule(rng, atts, 12, 3, lead_move=False)
                    csv = self.path(f"paper-{n}.csv")
                    p = dict(part)
                    if drop and p["clock"] == "rate":
                        p["clock"] = "t"  # lost samples need a clock to be seen
                    write(csv, p, samples(rng, unit, p, segs, drop))
                    r = run("analyze", csv, "--expected-tilt", f"0:{16 * step}:{step}", "-m",
                            "triaxial")
                    self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
                    starts = [float(t) for t in re.findall(r"^\s+\d+\s+([\d.]+)\s", r.stdout,
                                                           re.M)]
                    print(f"{part['noise_mg']} mg, {drop:.0%} lost: {len(starts)} plateaus, "
                          f"{r.stderr.strip()[:120]}")
                    self.assertEqual(len(starts), 17, r.stdout)
                    # each plateau starts 15 s after the last: within the detector's
                    # half window, trim and guard (a quarter window: 1.25 s) of the
                    # schedule, or twice that when a third of the samples are lost (its
                    # windows count samples, so they span 1.5 times as long). Times
                    # from the sample index would put plateau 16 some 80 s early.
                    tol = 3.5 if drop else 1.75
                    for j, t in enumerate(starts):
                        self.assertLess(abs(t - 15 * j), tol, (j, r.stdout))
                    if drop:
                        self.assertIn("WARNING", r.stderr)
                        self.assertIn("samples lost", r.stderr)
                    else:
                        self.assertNotIn("lost", r.stderr)

    def test_analyze_sigma_covers_every_noise(self):
        """The share of analyze's changes within 2 sigma of the truth, per part.
        An ideal unit (no bias, scale or cross-axis error, no drift: what the
        sigma is of), level for 12 s (the paper's offset method takes the
        first plateau as level), then turned to a tilt anywhere from 5 to 80
        gon for 12 s, so the plateaus sit anywhere on the code grid: 40
        recordings, 40 independent changes per method (the changes of one
        recording would share its first plateau's error), which tell a share
        of 95 % to +-3.4 %. The 0.1-mg part at 1024 LSb/g has a tenth of a
        count of noise: given --noise-mg it de-quantizes the means
        (docs/calibration.md, Uncertainty); the others dither or are not
        quantized, and analyze takes their own noise."""
        methods = ["x", "z", "biaxial", "triaxial"]
        for n, part in enumerate(PARTS):
            inside = dict((m, 0) for m in methods)
            total = dict((m, 0) for m in methods)
            for rec in range(40):
                rng = random.Random(500 + 100 * n + rec)
                unit = Unit(rng, cross=False)
                unit.b, unit.s = [0, 0, 0], [0, 0, 0]
                tilt = round(rng.uniform(5, 80), 3)
                atts = [[0, 0, 1], [math.sin(tilt * math.pi / 200), 0,
                                    math.cos(tilt * math.pi / 200)]]
                csv = self.path(f"cover-{n}.csv")
                write(csv, part, samples(rng, unit, part, schedule(rng, atts, 12, 3, False),
                                         drift=0))
                args = ["analyze", csv, "--expected-tilt", f"0:{tilt}:{tilt}", "-m",
                        ",".join(methods)]
                if part["noise_mg"] * 1e-3 < step_g(part):
                    args += ["--noise-mg", str(part["noise_mg"])]
                r = run(*args)
                self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
                rows = [ln for ln in r.stdout.splitlines() if re.match(r"^\s+\d+\s+[\d.]+\s", ln)]
                self.assertEqual(len(rows), 2, r.stdout)
                cells = rows[1].split("|")[1:1 + len(methods)]
                for m, c in zip(methods, cells):
                    v = re.search(r"([-\d.]+) ± ([\d.]+|inf) ([-+][\d.]+)", c)
                    if v is None:
                        continue  # no angle from this plateau by this method
                    total[m] += 1
                    inside[m] += abs(float(v.group(3))) <= 2 * float(v.group(2))
            shares = dict((m, inside[m] / total[m]) for m in methods if total[m])
            print(f"{part['noise_mg']:>5} mg {part['rate']:>6} Hz: within 2 sigma " +
                  ", ".join(f"{m} {100 * v:.0f} %" for m, v in shares.items()) +
                  f" ({total['x']} changes)")
            for m, v in shares.items():
                self.assertGreaterEqual(v, 0.85, (part, m, shares))

    def test_staircase_sigma_at_low_noise(self):
        """A clean staircase (0 to 16 gon in 1-gon steps held 12 s, 3-s turns, a
        12-bit part at 40 Hz, white noise of 0.5, 1 and 2 counts; 60 recordings
        each, 960 changes): at least 90 % of analyze's changes within 2 sigma of
        the truth and their rms error under 1.25 sigma. The changes of one
        recording share its first plateau's error, so the share is known to a
        few % only; a bound of 95 % would fail one seed in three. A turn's end
        that moved a plateau's mean by less than a count was let in (issue 30,
        point 4): 78.8 / 82.3 / 91.8 % within 2 sigma, rms 1.59 / 1.52 / 1.13
        sigma, the changes leaning 0.3 to 0.8 sigma towards the turns; with a
        guard of a quarter window at each plateau's ends, 93.8 / 92.1 / 94.4 %,
        rms 1.05 / 1.15 / 1.04."""
        part = dict(noise_mg=0, rate=40, unit="counts", sens=1024, offset=0, clock="seq",
                    temp=True)
        for counts in (0.5, 1, 2):
            part["noise_mg"] = counts * 1000 / 1024
            errs, inside = [], 0
            for rec in range(60):
                rng = random.Random(700 + rec)
                rows, t, segs = [], 0.0, []
                for k in range(17):
                    segs.append((t, t + 12, k, k))
                    t += 12
                    if k < 16:
                        segs.append((t, t + 3, k, k + 1))
                        t += 3
                sigma, j = part["noise_mg"] * 1e-3, 0
                for i in range(int(t * part["rate"])):
                    ts = i / part["rate"]
                    while segs[j][1] <= ts:
                        j += 1
                    t0, t1, a0, a1 = segs[j]
                    ang = (a0 + (a1 - a0) * (ts - t0) / (t1 - t0)) * math.pi / 200
                    rows.append((i, ts, [math.sin(ang) + sigma * rng.gauss(0, 1),
                                         sigma * rng.gauss(0, 1),
                                         math.cos(ang) + sigma * rng.gauss(0, 1)], 20.0))
                csv = self.path("stair.csv")
                write(csv, part, rows)
                r = run("analyze", csv, "--expected-tilt", "0:16:1", "-m", "x")
                self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
                lines = [ln for ln in r.stdout.splitlines() if re.match(r"^\s+\d+\s+[\d.]+\s", ln)]
                self.assertEqual(len(lines), 17, r.stdout)
                for ln in lines[1:]:
                    v = re.search(r"([-\d.]+) ± ([\d.]+) ([-+][\d.]+)", ln.split("|")[1])
                    e, s = float(v.group(3)), float(v.group(2))
                    errs.append(e / s)
                    inside += abs(e) <= 2 * s
            share = inside / len(errs)
            rms = math.sqrt(sum(x * x for x in errs) / len(errs))
            print(f"{counts} count(s) of noise: {100 * share:.1f} % of {len(errs)} changes within "
                  f"2 sigma, rms error {rms:.2f} sigma")
            self.assertGreaterEqual(share, 0.90)
            self.assertLess(rms, 1.25)

    def test_six_position_with_cross_axis_terms(self):
        """The six faces cannot see the cross-axis terms; a multi-position fit
        of the same unit supplies them (--cross-from), and analyze --cal then
        gives each plateau's absolute pitch within a few mgon instead of the
        0.6 gon the terms leave."""
        part = PARTS[1]
        rng = random.Random(42)
        unit = Unit(rng)
        unit.m[0][2] = 0.01  # x sees 1 % of z: 0.64 gon of pitch at level
        atts = [normalize([rng.gauss(0, 1) for _ in range(3)]) for _ in range(12)] + FACES
        rng.shuffle(atts)
        multi, six, paper = self.path("m.csv"), self.path("s.csv"), self.path("p.csv")
        write(multi, part, samples(rng, unit, part, schedule(rng, atts, 8, 2, True)))
        write(six, part, samples(rng, unit, part, schedule(rng, FACES, 30, 3, False)))
        tilts = [[math.sin(j * math.pi / 200), 0, math.cos(j * math.pi / 200)] for j in range(9)]
        write(paper, part, samples(rng, unit, part, schedule(rng, tilts, 12, 3, False)))
        r = run("calibrate", "multi-position", "--from-csv", multi, "-o", self.path("m.cal"))
        self.assertEqual(r.returncode, 0, r.stderr)
        r = run("calibrate", "six-position", "--from-csv", six, "-o", self.path("s.cal"))
        self.assertEqual(r.returncode, 0, r.stderr)
        r = run("calibrate", "six-position", "--from-csv", six, "-o", self.path("sx.cal"),
                "--cross-from", self.path("m.cal"))
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("cross-axis terms from", r.stdout)
        worst = {}
        for cal in ("s.cal", "sx.cal"):
            r = run("analyze", paper, "--cal", self.path(cal), "-m", "triaxial")
            self.assertEqual(r.returncode, 0, r.stderr)
            pitch = [float(p) for p in re.findall(r"^\s+\d+\s+[\d.]+\s+(-?[\d.]+)\s", r.stdout,
                                                  re.M)]
            self.assertEqual(len(pitch), 9, r.stdout)
            worst[cal] = max(abs(p - j) for j, p in enumerate(pitch))
        print(f"worst |pitch - truth|: six-position alone {worst['s.cal']:.4f} gon, with the "
              f"multi-position cross-axis terms {worst['sx.cal']:.4f} gon")
        self.assertGreater(worst["s.cal"], 0.5)
        # 2 mg over 12 s at 100 Hz: 0.02 mg, 1.2 mgon; the fit's terms to a few of that
        self.assertLess(worst["sx.cal"], 0.02)

    def test_nothing_still_says_what_was_measured(self):
        part = PARTS[2]
        rng = random.Random(5)
        unit = Unit(rng)
        # always turning, quickly: never a still second
        atts = [normalize([rng.gauss(0, 1) for _ in range(3)]) for _ in range(100)]
        segs = schedule(rng, atts, 0.1, 1, lead_move=True)
        csv = self.path("moving.csv")
        write(csv, part, samples(rng, unit, part, segs))
        for args in (["calibrate", "six-position", "--from-csv", csv, "-o", self.path("m.cal")],
                     ["calibrate", "multi-position", "--from-csv", csv, "-o", self.path("m.cal")],
                     ["analyze", csv]):
            r = run(*args)
            print(r.stderr)
            self.assertEqual(r.returncode, 5, r.stderr)
            # what was measured: the noise and the longest still stretch (with
            # 1-s windows "moves in every window", with multi-position's 0.25-s
            # ones some windows of this noisy part pass as noise, and the
            # options are named; test_a_slow_sweep_is_not_still is the sweep's)
            for what in ("noise is", "longest still stretch"):
                self.assertIn(what, r.stderr)
            self.assertFalse(os.path.exists(self.path("m.cal")))

    def test_a_slow_sweep_is_not_still(self):
        """A unit turned slowly and without a stop (0 to 360° about y in 40 s,
        about x in 97 s), read at 20 Hz with 1 count of noise: every window is
        motion. Before, its motion was read as the noise (18 / 4 / 14 mg) and
        24 "still" orientations were fitted into a calibration."""
        csv = self.path("sweep.csv")
        rng = random.Random(11)
        with open(csv, "w") as f:
            f.write("# sens_lsb_per_g = 1024\n# sample_rate_hz = 20\nx,y,z\n")
            for k in range(20 * 120):
                a, b = 2 * math.pi * k / 20 / 40, 2 * math.pi * k / 20 / 97
                g = (math.sin(a), math.cos(a) * math.sin(b), math.cos(a) * math.cos(b))
                f.write(",".join(str(round(1024 * v + rng.gauss(0, 1))) for v in g) + "\n")
        for args in (["calibrate", "multi-position", "--from-csv", csv, "-o", self.path("s.cal")],
                     ["calibrate", "six-position", "--from-csv", csv, "-o", self.path("s.cal")],
                     ["analyze", csv]):
            r = run(*args)
            print(r.stdout, r.stderr)
            self.assertEqual(r.returncode, 5, r.stderr)
            self.assertIn("moves in every", r.stderr)
            # the noise from its steps: 1 count (0.98 mg) and its rounding
            m = re.search(r"noise is about ([\d.]+) / ([\d.]+) / ([\d.]+) mg", r.stderr)
            self.assertIsNotNone(m, r.stderr)
            for v in m.groups():
                self.assertLess(abs(float(v) - 1.0), 0.25)
            self.assertFalse(os.path.exists(self.path("s.cal")))

    def test_a_low_passed_part_is_still(self):
        """A part whose noise is low-passed far below its rate (3 mg through a
        first-order filter at 5 Hz, read at 200 Hz: neighbouring samples move
        together) held on six faces: still, its noise read as 3 mg. Judged one
        sample apart, its steps said it moved in every window, and nothing was
        still (the first form of the motion gate above)."""
        csv = self.path("lowpass.csv")
        rng = random.Random(3)
        rate, a = 200, math.exp(-2 * math.pi * 5 / 200)
        st = [0.0, 0.0, 0.0]
        with open(csv, "w") as f:
            f.write("# sens_lsb_per_g = 16384\n# sample_rate_hz = 200\nx,y,z\n")
            for g in ((0, 0, 1), (0, 0, -1), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0)):
                for _ in range(rate * 12):
                    for i in range(3):
                        st[i] = a * st[i] + math.sqrt(1 - a * a) * rng.gauss(0, 3e-3)
                    f.write(",".join(str(round(16384 * (g[i] + st[i]))) for i in range(3)) + "\n")
        r = run("calibrate", "six-position", "--from-csv", csv, "-o", self.path("lp.cal"))
        print(r.stdout, r.stderr)
        self.assertEqual(r.returncode, 0, r.stderr)
        m = re.search(r"noise ([\d.]+) / ([\d.]+) / ([\d.]+) mg", r.stdout)
        self.assertIsNotNone(m, r.stdout)
        for v in m.groups():
            # a 1-s block's spread of a noise correlated over 32 ms: 3 mg, give or take
            self.assertLess(abs(float(v) - 3.0), 0.6)
        self.assertIn("6 still stretches", r.stdout)

    def test_analyze_one_plateau_is_no_result(self):
        """Only the reference plateau: nothing to compare, exit 5 (smamid(1)),
        not a table with mean nan and exit 0."""
        part = PARTS[1]
        rng = random.Random(9)
        unit = Unit(rng)
        csv = self.path("one.csv")
        write(csv, part, samples(rng, unit, part, schedule(rng, [[0, 0, 1]], 30, 3, False)))
        r = run("analyze", csv, "--expected", "300:284:-1")
        self.assertEqual(r.returncode, 5, r.stdout + r.stderr)
        self.assertIn("only one plateau", r.stderr)
        self.assertNotIn("nan", r.stdout)

    def test_bad_recordings_name_file_and_line(self):
        cases = {
            "# sens_lsb_per_g = 1024\nx,y,z\n1,2,3\n": "no t_s or seq column",
            "# sample_rate_hz = 4294967295\n# sens_lsb_per_g = 1024\nseq,x,y,z\n": ":1:",
            "# sample_rate_hz = 40\nseq,x,y,z\n1,2,3,4\n": "need # sens_lsb_per_g",
            "# sample_rate_hz = 40\n# sens_lsb_per_g = 1024\nseq,x,y,z\n1,2,3,4\n1,2,3,4\n":
                ":5: seq does not increase",
            "# sample_rate_hz = 40\n# sens_lsb_per_g = 1024\nseq,x,y,z\n1,2,3,40000\n":
                ":4: z: whole counts",
            "# unit = furlongs\n": ":1: unit = furlongs",
            "# unit = g\nt_s,x,y,z\n0,1,2\n": ":3: fewer values",
        }
        for k, (text, want) in enumerate(cases.items()):
            path = self.path(f"bad{k}.csv")
            with open(path, "w") as f:
                f.write(text)
            r = run("analyze", path)
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn(path, r.stderr)
            self.assertIn(want, r.stderr)


if __name__ == "__main__":
    unittest.main(verbosity=2)
