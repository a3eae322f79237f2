# SPDX-License-Identifier: MIT
"""The whole system on this machine, for end-to-end tests: a real Mosquitto
broker on 127.0.0.1, a socat pseudo-terminal pair as the RS485 line, the
simulated units on it, smamid-gateway, and mosquitto_sub as the subscriber.
Each test makes its own in a temporary directory and stops it afterwards."""

import json
import os
import shlex
import shutil
import signal
import socket
import subprocess
import tempfile
import time


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class System:
    def __init__(self, build, scenario, units, factor=2.0, poll_interval=0.2, extra_units="",
                 mqtt_uri=None, mqtt_extra=(), keepalive=10, broker_extra="",
                 anonymous=True, sub_auth=None, site="e2e"):
        self.build = build
        self.dir = tempfile.mkdtemp(prefix="smamid-e2e.")
        self.port = free_port()
        self.factor = factor
        self.procs = {}
        self.sim_started = None
        self.sub_auth = sub_auth  # (user, password) of the subscriber on a broker with users
        with open(self.path("scenario.scn"), "w") as f:
            f.write(scenario)
        with open(self.path("mosquitto.conf"), "w") as f:
            # persistence keeps the subscriber's session over a broker restart
            f.write(f"listener {self.port} 127.0.0.1\n"
                    f"allow_anonymous {'true' if anonymous else 'false'}\n"
                    f"persistence true\npersistence_location {self.dir}/\nuser root\n"
                    + broker_extra)
        # several Systems may share one broker (mqtt_uri): each its own site
        lines = ["[gateway]", f"site = {site}", "id = gw1", f"poll_interval_s = {poll_interval}",
                 "[mqtt]", f"uri = {mqtt_uri or f'tcp://127.0.0.1:{self.port}'}",
                 f"keepalive_s = {keepalive}", *mqtt_extra,
                 "[store]", f"path = {self.path('outbox.sqlite')}",
                 "[bus line]", f"device = {self.path('master')}", "response_timeout_ms = 200",
                 # Linux pseudo-terminals drop PARENB: libmodbus then refuses to reopen one
                 # that a killed process left configured for even parity. 8N2 is the
                 # Modbus serial-line alternative to 8E1 and works on both.
                 "parity = none", "stop_bits = 2"]
        for name, address, extra in units:
            lines += [f"[unit {name}]", "bus = line", f"address = {address}"] + extra
        with open(self.path("gateway.ini"), "w") as f:
            f.write("\n".join(lines) + "\n" + extra_units)

    def set_mqtt_uri(self, uri):
        with open(self.path("gateway.ini")) as f:
            lines = f.read().split("\n")
        lines = [f"uri = {uri}" if line.startswith("uri = ") else line for line in lines]
        with open(self.path("gateway.ini"), "w") as f:
            f.write("\n".join(lines))

    def path(self, name):
        return os.path.join(self.dir, name)

    def _spawn(self, name, argv, log, env=None):
        with open(self.path(log), "ab") as out:
            self.procs[name] = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT,
                                                env=env)

    def wait_for(self, cond, timeout, what):
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            if cond():
                return
            time.sleep(0.05)
        raise AssertionError(f"timed out after {timeout} s waiting for {what}")

    def start_broker(self):
        self._spawn("broker", ["mosquitto", "-c", self.path("mosquitto.conf")], "broker.log")
        self.wait_for(self._broker_up, 10, "the broker")

    def _broker_up(self):
        with socket.socket() as s:
            return s.connect_ex(("127.0.0.1", self.port)) == 0

    def stop(self, name, sig=signal.SIGTERM, timeout=15):
        p = self.procs.pop(name, None)
        if p is None:
            return None
        if p.poll() is None:
            p.send_signal(sig)
            try:
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        return p.returncode

    def start_line(self):
        self._spawn("socat", ["socat", f"pty,raw,echo=0,link={self.path('unit')}",
                              f"pty,raw,echo=0,link={self.path('master')}"], "socat.log")
        self.wait_for(lambda: os.path.exists(self.path("unit")) and
                      os.path.exists(self.path("master")), 10, "the pseudo-terminals")

    def start_units(self):
        self.sim_started = time.monotonic()
        self.sim_started_wall = time.time()
        self._spawn("sim", [os.path.join(self.build, "bin", "smamid-unit-sim"),
                            "-d", self.path("unit"), "-p", "N", "-t", str(self.factor), "-v",
                            self.path("scenario.scn")], "sim.log")

    def sim_time(self):
        return (time.monotonic() - self.sim_started) * self.factor

    def start_gateway(self, env=None):
        # CI runs as root; the gateway refuses root unless told
        root = ["--allow-root"] if os.geteuid() == 0 else []
        # SMAMID_E2E_GATEWAY: another build's gateway, e.g. a Raspberry Pi's under
        # qemu-user against this machine's broker and simulated units
        # (scripts/check-cross)
        gateway = (shlex.split(os.environ["SMAMID_E2E_GATEWAY"])
                   if os.environ.get("SMAMID_E2E_GATEWAY")
                   else [os.path.join(self.build, "bin", "smamid-gateway")])
        self._spawn("gateway", [*gateway, "-c", self.path("gateway.ini"), *root], "gateway.log",
                    env=env)

    def start_subscriber(self):
        # a persistent QoS 1 session: what arrives while it is away is kept for it
        auth = ["-u", self.sub_auth[0], "-P", self.sub_auth[1]] if self.sub_auth else []
        self._spawn("sub", ["mosquitto_sub", "-h", "127.0.0.1", "-p", str(self.port),
                            "-t", "smamid/v1/#", "-v", "-q", "1", "-c", "-i", "e2e-sub", *auth],
                    "messages.txt")

    def start(self):
        self.start_broker()
        self.start_subscriber()
        self.start_line()
        self.start_units()
        # a gateway that finds no unit backs it off (rightly): start it once the
        # units answer, or a slow start (a sanitizer) costs the test seconds
        self.wait_for(lambda: "unit(s) on" in self.log("sim.log"), 20, "the simulated units")
        self.start_gateway()

    def messages(self):
        """(topic, payload) of every message so far."""
        out = []
        try:
            with open(self.path("messages.txt"), encoding="utf-8", errors="replace") as f:
                for line in f:
                    topic, _, payload = line.rstrip("\n").partition(" ")
                    try:
                        out.append((topic, json.loads(payload)))
                    except ValueError:
                        pass
        except FileNotFoundError:
            pass
        return out

    def tilts(self, unit=None):
        return [m for t, m in self.messages()
                if t.endswith("/tilt") and (unit is None or m["unit"] == unit)]

    def wait_for_every_seq(self, unit, timeout):
        """Wait until every result of UNIT up to the newest seen now has arrived,
        and return that newest seq. Live results go before the backlog
        (docs/gateway.md, Durability), so a gap is late until this deadline;
        one still missing then was lost, and the AssertionError names it."""
        top = max(m["seq"] for m in self.tilts(unit))

        def missing():
            return sorted(set(range(1, top + 1)) - {m["seq"] for m in self.tilts(unit)})
        try:
            self.wait_for(lambda: not missing(), timeout, f"results 1..{top} of {unit}")
        except AssertionError:
            raise AssertionError(f"unit {unit}: results lost (not arrived after {timeout} s): "
                                 f"{missing()}") from None
        return top

    def statuses(self, unit):
        return [m for t, m in self.messages() if t == f"smamid/v1/e2e/{unit}/status"]

    def outbox_count(self):
        import sqlite3
        try:
            db = sqlite3.connect(self.path("outbox.sqlite"), timeout=5)
            n = db.execute("SELECT count(*) FROM outbox").fetchone()[0]
            db.close()
            return n
        except Exception:
            return -1

    def log(self, name):
        with open(self.path(name), errors="replace") as f:
            return f.read()

    def close(self):
        # what a test spawned besides (ingests, a second gateway), then the system's own: a
        # failed test leaves no process behind
        own = ["gateway", "sim", "sub", "socat", "broker"]
        for name in [n for n in self.procs if n not in own] + own:
            self.stop(name)
        if os.environ.get("SMAMID_KEEP_E2E"):
            print("kept", self.dir)
        else:
            shutil.rmtree(self.dir, ignore_errors=True)


SCHEMAS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "docs", "schemas")
KINDS = ("tilt", "unit-status", "gateway-status", "alarm-event", "alarm-state", "command-event",
         "raw")


def schema_kind(topic):
    if topic.endswith("/command/event"):
        return "command-event"
    if topic.endswith("/command"):
        return None  # a centre's command, not the gateway's message
    if "/gateway/" in topic:
        return "gateway-status"
    for leaf, kind in (("/tilt", "tilt"), ("/alarm/event", "alarm-event"), ("/alarm", "alarm-state"),
                       ("/status", "unit-status"), ("/raw", "raw")):
        if topic.endswith(leaf):
            return kind
    return None


def validate_messages(messages):
    """Validate every message against docs/schemas/ as a consumer would: the
    one schema file of its topic, loaded alone (each file embeds what it
    refers to: tests/unit/test_schemas.py); returns how many of each kind."""
    import collections
    import jsonschema
    validators = {}
    for name in KINDS:
        with open(os.path.join(SCHEMAS, f"{name}.schema.json")) as f:
            s = json.load(f)
        jsonschema.Draft202012Validator.check_schema(s)
        validators[name] = jsonschema.Draft202012Validator(
            s, format_checker=jsonschema.FormatChecker(),
            resolver=jsonschema.RefResolver.from_schema(s, store={}))
    counts = collections.Counter()
    for topic, m in messages:
        kind = schema_kind(topic)
        if kind is not None:
            validators[kind].validate(m)
            counts[kind] += 1
    return counts


def calibration_file(path, bias_mg, scale_ppm):
    """The calibration that undoes a simulated unit's bias and scale."""
    with open(path, "w") as f:
        f.write("[calibration]\nformat = 1\nref_temp_c = 20\n"
                f"bias_ug = {' '.join(str(round(b * 1000)) for b in bias_mg)}\n"
                f"scale_ppb = {' '.join(str(round(s * 1000)) for s in scale_ppm)}\n")


class FreezingProxy:
    """A TCP proxy from 127.0.0.1:port to the broker that can freeze the
    connections it carries (stop forwarding both ways, keep them open): a
    half-open link. New connections after a freeze are forwarded normally."""

    def __init__(self, target_port):
        import threading
        self.target = target_port
        self.sock = socket.socket()
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.port = self.sock.getsockname()[1]
        self.frozen = set()
        self.conns = []
        self.lock = threading.Lock()
        self.running = True
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self):
        import threading
        while self.running:
            try:
                c, _ = self.sock.accept()
            except OSError:
                return
            s = socket.create_connection(("127.0.0.1", self.target))
            cid = len(self.conns)
            with self.lock:
                self.conns.append((c, s))
            for a, b in ((c, s), (s, c)):
                threading.Thread(target=self._pump, args=(cid, a, b), daemon=True).start()

    def _pump(self, cid, a, b):
        while self.running:
            try:
                data = a.recv(65536)
            except OSError:
                return
            if not data:
                return
            while cid in self.frozen and self.running:
                time.sleep(0.05)  # hold the bytes: nothing gets through
            try:
                b.sendall(data)
            except OSError:
                return

    def freeze_all(self):
        with self.lock:
            self.frozen.update(range(len(self.conns)))

    def close(self):
        self.running = False
        self.sock.close()
        for c, s in self.conns:
            c.close()
            s.close()


def openssl(*args):
    subprocess.run(("openssl",) + args, check=True, capture_output=True)


def issue_cert(d, stem, cn, ca, ca_key, san=None):
    """A key and a certificate for cn signed by the CA ca/ca_key; returns (cert, key)."""
    key, csr, crt = (os.path.join(d, f"{stem}{x}") for x in (".key", ".csr", ".pem"))
    openssl("req", "-newkey", "rsa:2048", "-nodes", "-subj", f"/CN={cn}", "-keyout", key,
            "-out", csr)
    ext = []
    if san is not None:
        ext = ["-extfile", os.path.join(d, f"{stem}.ext")]
        with open(ext[1], "w") as f:
            f.write(f"subjectAltName = {san}\n")
    openssl("x509", "-req", "-in", csr, "-CA", ca, "-CAkey", ca_key, "-CAcreateserial",
            "-days", "2", *ext, "-out", crt)
    return crt, key


def make_ca(d, name):
    """A CA and a broker certificate for 127.0.0.1 signed by it (openssl CLI):
    (ca, ca_key, server cert, server key)."""
    ca, key = os.path.join(d, f"{name}-ca.pem"), os.path.join(d, f"{name}-ca.key")
    openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2",
            "-subj", f"/CN={name} test CA", "-keyout", key, "-out", ca)
    crt, skey = issue_cert(d, f"{name}-server", "127.0.0.1", ca, key, san="IP:127.0.0.1")
    return ca, key, crt, skey
