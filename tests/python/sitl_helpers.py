"""Shared helpers for the Python peers that talk to `rescue sitl`."""

import atexit
import math
import os
import re
import subprocess
import threading
import time
from pathlib import Path

# MAVLink 2 on the pymavlink side (the sitl sends MAVLink 2); must be set before the import.
os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]

# Every `rescue sitl` started here, so none outlives the test run (a test that fails between
# starting one and its `finally` would otherwise leave it running).
_LIVE = []


@atexit.register
def _stop_all():
    for s in list(_LIVE):
        s.stop()


def rescue_bin():
    """The `rescue` binary: env RESCUE_BIN, else the release, else the debug build."""
    env = os.environ.get("RESCUE_BIN")
    if env:
        return env
    for profile in ("release", "debug"):
        p = ROOT / "target" / profile / "rescue"
        if p.exists():
            return str(p)
    raise RuntimeError("set RESCUE_BIN to the rescue binary")


class Sitl:
    """`rescue sitl` in a subprocess; its stdout lines are collected by a thread."""

    LINK_RE = re.compile(r"listening on (udp|tcp) 127\.0\.0\.1:(\d+)")

    def __init__(self, *args, listen=("udpin:127.0.0.1:0",), speedup=10.0, strict=False):
        # `rescue sitl` boots as strictly as an ArduPilot Rover by default (CALIBRATING, PreArm
        # refusals, AUTO refused for 42 simulated seconds, 1 Hz streams); these protocol peers
        # test what comes after the boot and ask for --quick-boot unless `strict`
        cmd = [rescue_bin(), "sitl", "--speedup", str(speedup)]
        if not strict:
            cmd.append("--quick-boot")
        for a in listen:
            cmd += ["--listen", a]
        cmd += list(args)
        self.proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        _LIVE.append(self)
        self.lines = []
        self.ports = {}
        self._reader = None
        try:
            self._wait_for_links(listen)
        except BaseException:
            self.stop()
            raise
        self._reader = threading.Thread(target=self._drain, daemon=True)
        self._reader.start()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()

    def _wait_for_links(self, listen):
        deadline = time.time() + 20
        while len(self.ports) < len(listen):
            line = self.proc.stdout.readline()
            if not line:
                err = self.proc.stderr.read()
                raise RuntimeError(f"rescue sitl exited early: {err}")
            self.lines.append(line.rstrip("\n"))
            m = self.LINK_RE.search(line)
            if m:
                self.ports[m.group(1)] = int(m.group(2))
            if time.time() > deadline:
                raise RuntimeError(f"no link line from rescue sitl: {self.lines}")

    def _drain(self):
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def output(self):
        return "\n".join(self.lines)

    def stop(self):
        """Ends the boat (SIGTERM, then SIGKILL after 10 s); safe to call more than once."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self in _LIVE:
            _LIVE.remove(self)
        if self._reader is not None:
            self._reader.join(timeout=5)


class Gcs:
    """A pymavlink ground station (sysid 255) that sends its heartbeat once a second."""

    def __init__(self, address):
        self.m = mavutil.mavlink_connection(
            address, source_system=255, source_component=190, dialect="ardupilotmega"
        )
        self._last_hb = 0.0

    def heartbeat(self, force=False):
        now = time.time()
        if force or now - self._last_hb >= 1.0:
            self.m.mav.heartbeat_send(
                mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0
            )
            self._last_hb = now

    def recv(self, types, timeout=10.0, cond=None):
        """The next message of one of `types` (satisfying `cond`) within `timeout` s, or None."""
        deadline = time.time() + timeout
        while time.time() < deadline:
            self.heartbeat()
            msg = self.m.recv_match(type=types, blocking=True, timeout=0.2)
            if msg is None:
                continue
            if cond is None or cond(msg):
                return msg
        return None

    def command(self, cmd, *params, timeout=5.0):
        """COMMAND_LONG, retried until its COMMAND_ACK; returns the result."""
        p = list(params) + [0.0] * (7 - len(params))
        for _ in range(3):
            self.m.mav.command_long_send(1, 1, cmd, 0, *p)
            ack = self.recv("COMMAND_ACK", timeout=timeout / 3, cond=lambda a: a.command == cmd)
            if ack is not None:
                return ack.result
        raise AssertionError(f"no COMMAND_ACK for command {cmd}")

    def close(self):
        self.m.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def offset(lat, lon, north, east):
    """A point `north`, `east` metres from lat/lon (small offsets; spherical earth)."""
    r = 6378137.0
    dlat = math.degrees(north / r)
    dlon = math.degrees(east / (r * math.cos(math.radians(lat))))
    return lat + dlat, lon + dlon


def distance_m(lat1, lon1, lat2, lon2):
    """Haversine distance, m (spherical earth; fine for a test at tens of metres)."""
    r = 6371000.0
    p1, p2 = math.radians(lat1), math.radians(lat2)
    dp, dl = p2 - p1, math.radians(lon2 - lon1)
    a = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2 * r * math.asin(math.sqrt(a))
