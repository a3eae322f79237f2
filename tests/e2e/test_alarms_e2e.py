# SPDX-License-Identifier: MIT
"""Alarms end to end: a real broker, a real pseudo-terminal bus, the simulated
unit creeping as the physics says, smamid-gateway and a real subscriber.

The unit's windows are 1200 samples at 40 Hz (30 s of the unit's clock), and
the runs go 200 or 300 times faster than real time; every time below is the unit's.
The creep is about the unit's y axis, which tilts x (the paper's x method):
the gateway's change_x. Its rate is 0.5 gon/h = 1/7200 gon/s.

usage: test_alarms_e2e.py BUILD_DIR [unittest args, e.g. Creep]"""

import glob
import json
import os
import signal
import subprocess
import sys
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from system import System, validate_messages  # noqa: E402

BUILD = sys.argv.pop(1) if len(sys.argv) > 1 else "build/host"
WINDOW_S = 30.0
GON_PER_S = 0.5 / 3600


def scenario(up_s, down_s):
    return ("[unit 1]\nname = slope-A\nnoise_mg = 0.5\nwindow_samples = 1200\nstart = 0 0\n"
            f"hold = 60\ncreep = {up_s} 0.5 0\ncreep = {down_s} -0.5 0\n")


def pitch(t, up_s, down_s):
    """The imposed tilt at unit time t (gon): level, up, down, level."""
    if t < 60:
        return 0.0
    if t < 60 + up_s:
        return (t - 60) * GON_PER_S
    top = up_s * GON_PER_S
    return max(top - (t - 60 - up_s) * GON_PER_S, top - down_s * GON_PER_S)


def window_pitch(end_s, up_s, down_s):
    """A window's mean tilt: the mean over its 30 s (the creep is linear in it
    except at a turn, where this integral is still exact)."""
    n = 60
    return sum(pitch(end_s - WINDOW_S + WINDOW_S * (i + 0.5) / n, up_s, down_s)
               for i in range(n)) / n


def crossing(level_gon, base, up_s, down_s, rising, windows):
    """The first of the windows (their end times, in order) whose change since
    the baseline, as the physics makes it, passes level_gon: the window in
    which the transition belongs (a window the gateway never saw cannot
    carry it)."""
    for t in windows:
        d = window_pitch(t, up_s, down_s) - base
        if (rising and d >= level_gon) or (not rising and t > 60 + up_s and d < level_gon):
            return t
    raise AssertionError("the physics never crosses %g gon" % level_gon)


def window_ends(sysm):
    return sorted(m["unit_uptime_s"] for m in sysm.tilts())


def events(sysm, quantity=None):
    return [m for t, m in sysm.messages()
            if t.endswith("/alarm/event") and (quantity is None or m["quantity"] == quantity)]


def retained(sysm, topic):
    r = subprocess.run(["mosquitto_sub", "-h", "127.0.0.1", "-p", str(sysm.port), "-t", topic,
                        "-C", "1", "-W", "5"], capture_output=True, text=True)
    return json.loads(r.stdout) if r.stdout.strip() else None


def baseline(sysm):
    """The unit time of the window the gateway took as its baseline, and the
    physics' tilt then."""
    first = [m for m in sysm.tilts() if m["change"] is not None]
    return first[0]["unit_uptime_s"] if first else None


class Creep(unittest.TestCase):
    """Each level raised within one window of the physics' time, and cleared
    with hysteresis when the creep reverses; the velocity and its alarm; an
    action per event with the event on its standard input."""

    UP, DOWN = 1800, 1800
    LEVELS = [(0.05, 0.01), (0.1, 0.01), (0.15, 0.01)]

    def test_levels_follow_the_physics(self):
        sysm = System(BUILD, scenario(self.UP, self.DOWN), [("slope-A", 1, [])], factor=300,
                      poll_interval=0.05,
                      extra_units="[alarms]\n"
                      "change_x = " + " ".join(f"{t}/{h}" for t, h in self.LEVELS) + "\n"
                      "rate = 0.3/0.1\nrate_window_s = 600\n"
                      "action = " + os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                                 "capture-action") + " {dir}\n")
        try:
            os.mkdir(sysm.path("actions"))
            with open(sysm.path("gateway.ini")) as f:
                text = f.read().replace("{dir}", sysm.path("actions"))
            with open(sysm.path("gateway.ini"), "w") as f:
                f.write(text)
            sysm.start()
            end = 60 + self.UP + self.DOWN + 700
            sysm.wait_for(lambda: sysm.sim_time() > end, 120, "the end of the creep")
            time.sleep(1)
            t_b = baseline(sysm)
            self.assertIsNotNone(t_b, "no baseline")
            base = window_pitch(t_b, self.UP, self.DOWN)

            ev = events(sysm, "change_x")
            got = [(e["kind"], e["from"]["level"], e["to"]["level"]) for e in ev]
            # up through each level, then down through each, nothing else (no chatter)
            self.assertEqual(got, [("raise", 0, 1), ("raise", 1, 2), ("raise", 2, 3),
                                   ("clear", 3, 2), ("clear", 2, 1), ("clear", 1, 0)])
            for e in ev:
                k = max(e["from"]["level"], e["to"]["level"]) - 1
                t, h = self.LEVELS[k]
                rising = e["kind"] == "raise"
                expect = crossing(t if rising else t - h, base, self.UP, self.DOWN, rising,
                                  window_ends(sysm))
                late = e["unit_uptime_s"] - expect
                print(f"change_x {e['kind']} level {k + 1} at {e['unit_uptime_s']:.0f} s; "
                      f"physics {expect:.0f} s ({late:+.0f} s); value {e['value']:.4f} gon")
                # the window's noise is 16 µg (1 mgon, 7 s of creep): within one window
                self.assertLessEqual(abs(late), WINDOW_S)
                self.assertEqual(e["threshold"], round(t if rising else t - h, 6))

            # the velocity over a window inside the steady creep is the imposed 0.5 gon/h
            # (windows whose 600-s velocity window lies wholly in the creep after the baseline)
            steady = [m["velocity"] for m in sysm.tilts()
                      if m.get("velocity") and m["unit_uptime_s"] - 600 >= max(t_b, 60) and
                      m["unit_uptime_s"] <= 60 + self.UP]
            self.assertGreater(len(steady), 10)
            worst = max(abs(v["gon_h"] - 0.5) / v["sigma_gon_h"] for v in steady)
            print(f"velocity over {len(steady)} steady windows: worst {worst:.1f} sigma from "
                  f"0.5 gon/h (sigma {steady[0]['sigma_gon_h']:.4f} gon/h)")
            self.assertLess(worst, 4.5)
            rate = [(e["kind"], e["unit_uptime_s"]) for e in events(sysm, "rate")]
            print("rate events:", rate)
            # up, through zero at the turn, down, then still
            self.assertEqual([k for k, _ in rate], ["raise", "clear", "raise", "clear"])
            self.assertLess(rate[0][1], max(t_b, 60) + 600 + WINDOW_S)
            self.assertTrue(60 + self.UP < rate[1][1] < 60 + self.UP + 600 + WINDOW_S)
            self.assertTrue(60 + self.UP < rate[2][1] < 60 + self.UP + 600 + WINDOW_S)
            self.assertTrue(60 + self.UP + self.DOWN < rate[3][1] <
                            60 + self.UP + self.DOWN + 600 + WINDOW_S)

            # one action per event, given that event
            every = events(sysm)
            ran = []
            for path in glob.glob(os.path.join(sysm.path("actions"), "*.json")):
                with open(path) as f:
                    ran.append(json.load(f))
            self.assertEqual(sorted(e["seq"] for e in ran), sorted(e["seq"] for e in every))
            self.assertEqual(sorted(e["seq"] for e in every), list(range(1, len(every) + 1)))

            state = retained(sysm, "smamid/v1/e2e/slope-A/alarm")
            self.assertEqual(state["level"], 0)
            self.assertEqual(state["last_event"]["seq"], len(every))
            counts = validate_messages(sysm.messages())
            print(f"validated against the JSON schemas: {dict(counts)}")
            self.assertEqual(counts["alarm-event"], len(every))
        finally:
            sysm.close()


class Forecast(unittest.TestCase):
    """Tertiary creep to failure (Fukuzono 1985): v = v0 T / (T − τ), so 1/v
    falls on a line that reaches 0 at the failure. From half-way on, the
    forecast in every result names the time of failure within 10 % of the
    time left; before the acceleration there is none."""

    T_F = 6000.0   # s after the creep starts (at 60 s)
    RUN = 5400.0   # the unit is followed until 600 s before the failure
    V0 = 0.4       # gon/h at the start; 4 gon/h at the end

    def test_time_of_failure(self):
        scn = ("[unit 1]\nname = slope-A\nnoise_mg = 0.5\nwindow_samples = 1200\nstart = 0 0\n"
               f"hold = 60\nfailure = {self.RUN:.0f} {self.T_F:.0f} {self.V0} 0\n")
        sysm = System(BUILD, scn, [("slope-A", 1, [])], factor=300, poll_interval=0.05,
                      extra_units="[alarms]\nforecast = yes\nforecast_min_rate = 0.2\n"
                      "rate_window_s = 300\nforecast_window_s = 1800\n")
        try:
            sysm.start()
            sysm.wait_for(lambda: sysm.sim_time() > 60 + self.RUN + 60, 120, "the failure run")
            time.sleep(1)
            failure = 60 + self.T_F
            # while the creep accelerates (after it the unit holds still and does not fail)
            with_fc = [m for m in sysm.tilts()
                       if m.get("forecast") and m["unit_uptime_s"] <= 60 + self.RUN]
            self.assertGreater(len(with_fc), 20)
            first = with_fc[0]["unit_uptime_s"]
            worst = 0
            for m in with_fc:
                t = m["unit_uptime_s"]
                predicted = t + m["forecast"]["hours_to_failure"] * 3600
                if t >= 60 + self.T_F / 2:
                    worst = max(worst, abs(predicted - failure) / (failure - t))
            last = with_fc[-1]
            print(f"{len(with_fc)} results with a forecast, the first at {first:.0f} s; "
                  f"worst error from half-way {100 * worst:.1f} % of the time left; last: "
                  f"{last['unit_uptime_s'] + last['forecast']['hours_to_failure'] * 3600:.0f} s "
                  f"(truth {failure:.0f} s), r2 {last['forecast']['r2']:.4f}, "
                  f"{last['forecast']['points']} points")
            self.assertLess(worst, 0.10)
            self.assertLess(first, 60 + self.T_F / 2)
            # before the velocity reaches the onset (0.2 gon/h at once here) nothing
            # is forecast until enough points have been fitted: not in the first 20 minutes
            self.assertGreater(first, 60 + 1200)
            validate_messages(sysm.messages())
        finally:
            sysm.close()


class Quality(unittest.TestCase):
    """The data-quality alarms: a unit that dies is reported offline after
    offline_s and cleared by its first window back; a saturated stretch
    raises saturation and | |a| - 1 g | for exactly its windows. An action
    that fails is reported."""

    def test_dead_and_saturated(self):
        factor = 8
        scn = ("[unit 1]\nname = slope-A\nnoise_mg = 0.5\nwindow_samples = 40\nstart = 0 0\n"
               "hold = 1000\nfault = dead 30 60\nfault = saturation 90 100\n")
        sysm = System(BUILD, scn, [("slope-A", 1, [])], factor=factor, poll_interval=0.1,
                      extra_units="[alarms]\noffline_s = 1\nsaturation = yes\nnorm_mg = 50\n"
                      "action = /bin/false\n")
        try:
            sysm.start()
            sysm.wait_for(lambda: sysm.sim_time() > 110, 60, "the faults")
            time.sleep(2)
            ev = {(e["quantity"], e["kind"]): e for e in events(sysm)}
            print("events:", sorted((q, k, e["unit_window_seq"]) for (q, k), e in ev.items()))
            self.assertEqual(len(events(sysm)), 6)
            # on the gateway's clock: the unit died at 30 s of its time
            died = sysm.sim_started_wall + 30 / factor
            back = sysm.sim_started_wall + 60 / factor
            raised = ev[("offline", "raise")]["time_ms"] / 1000 - died
            cleared = ev[("offline", "clear")]["time_ms"] / 1000 - back
            print(f"offline raised {raised:.1f} s after the unit died (offline_s 1), cleared "
                  f"{cleared:.1f} s after it came back (backoff)")
            self.assertIsNone(ev[("offline", "raise")]["unit_window_seq"])
            # the hold starts at the first poll without an answer (a timeout later)
            self.assertTrue(1 <= raised <= 2.5)
            # backed off, doubling: the last wait before it came back is at most the
            # time it was dead (3.75 s here), plus a poll
            self.assertTrue(0 <= cleared <= 30 / factor + 2)
            # window k holds the samples of [k - 1, k) s: saturated from 91 to 100; the
            # alarms follow the first and the last saturated window the gateway saw
            sat = [m["unit_window_seq"] for m in sysm.tilts() if m["quality"]["saturated"]]
            after = [m["unit_window_seq"] for m in sysm.tilts()
                     if not m["quality"]["saturated"] and m["unit_window_seq"] > max(sat)]
            self.assertTrue(91 <= min(sat) and max(sat) <= 100, sat)
            for q in ("saturation", "norm"):
                self.assertEqual(ev[(q, "raise")]["unit_window_seq"], min(sat), q)
                self.assertEqual(ev[(q, "clear")]["unit_window_seq"], min(after), q)
            self.assertGreater(ev[("norm", "raise")]["value"], 1000)  # mg: every axis at a rail
            # an action that fails is reported, once per event
            self.assertEqual(sysm.log("gateway.log").count("/bin/false failed: exit status 1"), 6)
            faults = [m["alarm"]["faults"] for m in sysm.statuses("slope-A") if "alarm" in m]
            self.assertIn(["offline"], faults)
            self.assertEqual(faults[-1], [])
            validate_messages(sysm.messages())
        finally:
            sysm.close()


class Outage(unittest.TestCase):
    """An alarm raised while the broker is down reaches the subscriber after
    the reconnection; the gateway killed during the alarm resumes it without
    a second raise and delivers the clear; a hanging action is killed and
    never holds up polling."""

    UP, DOWN = 1800, 1800

    def test_broker_down_then_gateway_killed(self):
        sysm = System(BUILD, scenario(self.UP, self.DOWN), [("slope-A", 1, [])], factor=200,
                      poll_interval=0.05,
                      extra_units="[alarms]\nchange_x = 0.1/0.02\n"
                      "action = /bin/sleep 60\naction_timeout_s = 1\n")
        try:
            sysm.start()
            sysm.wait_for(lambda: baseline(sysm) is not None, 30, "the baseline")
            sysm.stop("broker")
            t_b = baseline(sysm)
            base = window_pitch(t_b, self.UP, self.DOWN)
            sysm.wait_for(lambda: "alarm change_x raised" in sysm.log("gateway.log"), 60,
                          "the raise while the broker is down")
            self.assertEqual(events(sysm), [])
            time.sleep(1)
            sysm.start_broker()
            sysm.wait_for(lambda: len(events(sysm)) >= 1, 30, "the raise after the reconnection")
            sysm.wait_for(lambda: "killed" in sysm.log("gateway.log"), 10, "the hung action killed")
            sysm.stop("gateway", signal.SIGKILL)
            sysm.start_gateway()
            sysm.wait_for(lambda: "resumes at level 1" in sysm.log("gateway.log"), 20,
                          "the restart at level 1")
            sysm.wait_for(lambda: len(events(sysm)) >= 2, 60, "the clear")
            sysm.wait_for(lambda: "killed" in sysm.log("gateway.log").split("resumes")[-1], 10,
                          "the second hung action killed")
            sysm.stop("sim")
            sysm.wait_for(lambda: sysm.outbox_count() == 0, 30, "the outbox to drain")
            time.sleep(1)
            # QoS 1 is at least once: the kill may come before the PUBACK of the
            # raise, which is then sent again with its number; a second raise
            # would carry a new number
            received = events(sysm)
            ev = list({e["seq"]: e for e in received}.values())
            for e in received:
                self.assertEqual(e, ev[e["seq"] - 1])
            got = [(e["seq"], e["kind"], e["to"]["level"]) for e in ev]
            print(f"alarm events: {got} ({len(received) - len(ev)} delivered twice)")
            self.assertEqual(got, [(1, "raise", 1), (2, "clear", 0)])
            for e, level, rising in ((ev[0], 0.1, True), (ev[1], 0.08, False)):
                expect = crossing(level, base, self.UP, self.DOWN, rising, window_ends(sysm))
                print(f"{e['kind']} at {e['unit_uptime_s']:.0f} s, physics {expect:.0f} s")
                self.assertLessEqual(abs(e["unit_uptime_s"] - expect), WINDOW_S)
            state = retained(sysm, "smamid/v1/e2e/slope-A/alarm")
            self.assertEqual((state["level"], state["last_event"]["seq"]), (0, 2))
            # polling went on while the actions hung: every result, in order
            seqs = [m["seq"] for m in sysm.tilts()]
            self.assertEqual(sorted(set(seqs)), list(range(1, max(seqs) + 1)))
            status = [m for m in sysm.statuses("slope-A") if "alarm" in m]
            self.assertEqual(status[-1]["alarm"]["level"], 0)
            validate_messages(sysm.messages())
        finally:
            sysm.close()


class OpenField(unittest.TestCase):
    """A simulated week on a slope in the sun (examples/scenarios/open-field.scn,
    host_field's model of the air, the lag, flicker and a random walk) through
    the whole system, at 6000 times real time: the stable unit, heated and
    cooled by 15 degC a day with 0.6 mg/degC of drift that nobody told the
    gateway of, raises no alarm; the unit that creeps at 0.2 gon/day from
    day 4 raises change_x. The gateway runs examples/open-field.ini's alarms
    (levels in gon and in sigma) and learns each unit's thermal response in
    place over the first 2 days (thermal_fit_days)."""

    DAY = 86400.0
    CREEP_START = 4 * DAY       # slope-B: hold = 345600
    CREEP_GON_DAY = 0.008333 * 24

    def test_a_week_heated_and_cooled(self):
        here = os.path.dirname(os.path.abspath(__file__))
        with open(os.path.join(here, "..", "..", "examples", "scenarios", "open-field.scn")) as f:
            scn = f.read()
        with open(os.path.join(here, "..", "..", "examples", "open-field.ini")) as f:
            alarms = f.read()
        # nothing but the part's declared white noise and the fit's period
        unit = ["noise_mg = 1.0", "thermal_fit_days = 2"]
        # a sanitized sim and gateway are several times slower: a third of the pace, or the
        # gateway misses windows while the sim takes a core (ctest sets SMAMID_SANITIZED)
        factor = 2000 if os.environ.get("SMAMID_SANITIZED") else 6000
        sysm = System(BUILD, scn, [("slope-A", 1, unit), ("slope-B", 2, unit)], factor=factor,
                      poll_interval=0.05, extra_units=alarms)
        try:
            sysm.start()
            week = 7 * self.DAY

            def through(unit):
                return max((m["unit_uptime_s"] for m in sysm.tilts(unit)), default=0)
            # by the units' own clock (a sanitizer's slow sim falls behind real time)
            sysm.wait_for(lambda: through("slope-A") >= week - 1800 and
                          through("slope-B") >= week - 1800, 700, "a simulated week")
            time.sleep(1)
            for u in ("slope-A", "slope-B"):
                ts = sysm.tilts(u)
                th = [m["thermal"]["state"] for m in ts if m.get("thermal")]
                print(f"{u}: {len(ts)} results through {through(u) / self.DAY:.2f} days; "
                      f"thermal {th[-1] if th else None}; "
                      f"change_x raw {ts[-1]['thermal']['change_raw'] if th else None}")
                # a week of ten-minute windows, nearly all of them read
                self.assertGreater(len(ts), 0.9 * week / 600)
            ev_a = [e for e in events(sysm) if e["unit"] == "slope-A"]
            ev_b = [e for e in events(sysm) if e["unit"] == "slope-B"]
            for e in ev_a + ev_b:
                print(f"event {e['unit']} {e['quantity']} {e['kind']} {e['from']['level']}->"
                      f"{e['to']['level']} at {e['unit_uptime_s'] / self.DAY:.2f} d value "
                      f"{e.get('value')}")
            self.assertEqual([e for e in ev_a if e["to"]["level"] > e["from"]["level"]], [],
                             "the stable unit raised an alarm")
            raised = [e for e in ev_b if e["quantity"] == "change_x" and e["kind"] == "raise"]
            self.assertTrue(raised, "the creeping unit raised no change_x")
            first = raised[0]["unit_uptime_s"]
            print(f"slope-B: change_x raised {(first - self.CREEP_START) / self.DAY:.2f} days "
                  f"after the creep began, at {raised[0]['value']:.3f} gon (the physics: "
                  f"{(first - self.CREEP_START) / self.DAY * self.CREEP_GON_DAY:.3f})")
            # not before it moved, and above the first level's 0.1 gon. Within the week but
            # not within a day: a unit four days old has learned its slow noise from hours
            # (docs/alarms.md, The sigma of a change): 5 sigma of its change over days is
            # 0.4 gon here (measured: raised 2.1 days in, at 0.44 gon), where a unit with
            # months behind it finds 0.2 gon/day in 0.7 days (docs/benchmarks.md)
            self.assertGreater(first, self.CREEP_START)
            self.assertGreaterEqual(raised[0]["value"], 0.1)
            self.assertLess(first, 7 * self.DAY)
            # nothing else of slope-B rose before the creep
            early = [e for e in ev_b if e["unit_uptime_s"] < self.CREEP_START and
                     e["to"]["level"] > e["from"]["level"]]
            self.assertEqual(early, [])
            counts = validate_messages(sysm.messages())
            print(f"validated against the JSON schemas: {dict(counts)}")
        finally:
            sysm.close()


if __name__ == "__main__":
    unittest.main(verbosity=2)
