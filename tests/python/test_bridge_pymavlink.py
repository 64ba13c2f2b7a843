"""An independent vehicle (pymavlink) receives the mission of `rescue bridge`.

The vehicle behaves as ArduPilot does while it boots and on upload: for its first seconds it
says MAV_STATE_CALIBRATING with custom_mode 16 and refuses a MISSION_COUNT with NO_SPACE
("Only 0 items are supported"), GLOBAL_POSITION_INT carries latitude/longitude 0 and a request
for HOME_POSITION fails; then it streams GPS_RAW_INT (3-D fix), EKF_STATUS_REPORT and its
position. It asks for every item with the deprecated MISSION_REQUEST (id 40) only, keeps home in
slot 0, re-asks an item after silence, and acknowledges with MISSION_ACK. It drops its first
request for item 2 on the floor to make the bridge answer a repeated request. The bridge must
wait until the vehicle is ready and deliver home + every waypoint, in order, as MISSION_ITEM_INT
in frame GLOBAL_RELATIVE_ALT_INT, ending on the scenario's goal.

A second test watches the strict boot of `rescue sitl` itself with pymavlink.

Binary: env RESCUE_BIN. Loopback only (127.0.0.1, port chosen by the OS).
"""

import json
import math
import os
import subprocess
import time
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "paper-table2.toml"
HOME = (47.3977419, 8.5455938, 488.0)
BOOT_S = 1.5  # the fake vehicle's calibration, s
EKF_OK = 1 | 2 | 16  # EKF_ATTITUDE | EKF_VELOCITY_HORIZ | EKF_POS_HORIZ_ABS


def rescue_bin():
    b = os.environ.get("RESCUE_BIN")
    if not b:
        pytest.skip("RESCUE_BIN not set")
    return b


def local_ne(lat, lon, home):
    """North/east metres of (lat, lon) about home on the WGS-84 ellipsoid (local tangent
    approximation; exact to millimetres over the scene's 60 m)."""
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    phi = math.radians(home[0])
    s = math.sin(phi)
    rn = a / math.sqrt(1 - e2 * s * s)  # prime vertical radius
    rm = rn * (1 - e2) / (1 - e2 * s * s)  # meridian radius
    return (
        math.radians(lat - home[0]) * (rm + home[2]),
        math.radians(lon - home[1]) * (rn + home[2]) * math.cos(phi),
    )


class ArduVehicle:
    """A minimal ArduPilot-like boat on a pymavlink udpin socket."""

    def __init__(self):
        self.conn = mavutil.mavlink_connection(
            "udpin:127.0.0.1:0", source_system=1, source_component=1
        )
        self.port = self.conn.port.getsockname()[1]
        self.items = {}
        self.count = None
        self.expect = 0
        self.acked = False
        self.requests = []
        self.dropped_once = False
        self.bad = []
        self.last_hb = 0.0
        self.last_req = 0.0
        self.home_requests = 0
        self.no_space = 0
        self.counts_before_boot = 0
        self.started = None

    def booting(self):
        return self.started is None or time.monotonic() - self.started < BOOT_S

    def heartbeat(self):
        if self.started is None:
            self.started = time.monotonic()
        boot = self.booting()
        self.conn.mav.heartbeat_send(
            mavutil.mavlink.MAV_TYPE_SURFACE_BOAT,
            mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
            mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            16 if boot else 4,  # INITIALISING, then HOLD
            mavutil.mavlink.MAV_STATE_CALIBRATING if boot else mavutil.mavlink.MAV_STATE_STANDBY,
        )
        # what a booted ArduPilot streams (1 Hz here, twice a heartbeat)
        lat, lon = (0, 0) if boot else (int(HOME[0] * 1e7), int(HOME[1] * 1e7))
        self.conn.mav.global_position_int_send(0, lat, lon, 0, 0, 0, 0, 0, 0)
        if not boot:
            self.conn.mav.gps_raw_int_send(
                0, mavutil.mavlink.GPS_FIX_TYPE_3D_FIX, lat, lon, 0, 80, 120, 0, 0, 12
            )
            self.conn.mav.ekf_status_report_send(EKF_OK, 0.1, 0.1, 0.1, 0.1, 0)

    def request(self, seq):
        self.requests.append(seq)
        self.last_req = time.monotonic()
        # the deprecated request, as ArduPilot sends it
        self.conn.mav.mission_request_send(255, 190, seq, mavutil.mavlink.MAV_MISSION_TYPE_MISSION)

    def serve(self, deadline):
        while time.monotonic() < deadline and not self.acked:
            now = time.monotonic()
            if now - self.last_hb > 0.5 and self.conn.clients:
                self.heartbeat()
                self.last_hb = now
            if self.count is not None and now - self.last_req > 0.5:
                self.request(self.expect)  # re-ask after silence
            m = self.conn.recv_match(blocking=True, timeout=0.05)
            if m is None:
                continue
            t = m.get_type()
            if t == "MISSION_COUNT" and self.booting():
                self.counts_before_boot += 1
                self.conn.mav.statustext_send(
                    mavutil.mavlink.MAV_SEVERITY_WARNING, b"Only 0 items are supported"
                )
                self.conn.mav.mission_ack_send(
                    255, 190, mavutil.mavlink.MAV_MISSION_NO_SPACE,
                    mavutil.mavlink.MAV_MISSION_TYPE_MISSION,
                )
            elif t == "MISSION_COUNT":
                self.count = m.count
                self.expect = 0
                self.items = {}
                self.request(0)
            elif t == "MISSION_ITEM":
                self.bad.append("got MISSION_ITEM (float) instead of MISSION_ITEM_INT")
            elif t == "MISSION_ITEM_INT":
                if self.count is None:
                    continue
                if m.seq != self.expect:
                    continue  # a late duplicate; ArduPilot would ack INVALID_SEQUENCE
                if m.seq == 2 and not self.dropped_once:
                    self.dropped_once = True  # lose it: the re-ask will fetch it again
                    continue
                self.items[m.seq] = m
                self.expect += 1
                if self.expect == self.count:
                    self.conn.mav.mission_ack_send(
                        255, 190, mavutil.mavlink.MAV_MISSION_ACCEPTED,
                        mavutil.mavlink.MAV_MISSION_TYPE_MISSION,
                    )
                    self.acked = True
                else:
                    self.request(self.expect)
            elif t == "COMMAND_LONG" and m.command == mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE:
                self.home_requests += 1
                home = int(m.param1) == mavutil.mavlink.MAVLINK_MSG_ID_HOME_POSITION
                ok = home and not self.booting()
                self.conn.mav.command_ack_send(
                    m.command,
                    mavutil.mavlink.MAV_RESULT_ACCEPTED if ok else mavutil.mavlink.MAV_RESULT_FAILED,
                )
                if ok:
                    self.conn.mav.home_position_send(
                        int(HOME[0] * 1e7), int(HOME[1] * 1e7), int(HOME[2] * 1000),
                        0, 0, 0, [1, 0, 0, 0], 0, 0, 0,
                    )


@pytest.mark.parametrize("home_arg", [True, False], ids=["home-given", "home-from-vehicle"])
def test_mission_request_only_vehicle_with_home_slot_gets_full_mission(tmp_path, home_arg):
    v = ArduVehicle()
    summary = tmp_path / "summary.json"
    cmd = [
        rescue_bin(), "bridge", str(SCENARIO),
        "--vehicle", f"udpout:127.0.0.1:{v.port}",
        "--until", "uploaded", "--timeout", "30", "--quiet",
        "--summary", str(summary),
    ]
    if home_arg:
        cmd += ["--home", ",".join(str(x) for x in HOME)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        v.serve(time.monotonic() + 30)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, f"exit {proc.returncode}\n{out}\n{err}"
    assert v.acked, f"upload incomplete: requests {v.requests}"
    assert v.counts_before_boot == 0, "the bridge waited until the vehicle was ready"
    assert not v.bad, v.bad
    assert v.dropped_once and v.requests.count(2) >= 2, "item 2 was asked again and answered"
    if not home_arg:
        assert v.home_requests >= 1

    s = json.loads(summary.read_text())
    wps = s["waypoints"]
    assert s["report"]["uploaded"] and s["report"]["until_met"]
    # home slot, a waypoint where the boat is (a boat in AUTO loiters until its first
    # navigation item starts), then every waypoint, each leg's speed set before it
    # (DO_CHANGE_SPEED, at most the scenario's C = 1 m/s, one for the first leg)
    assert sorted(v.items) == list(range(v.count))
    home = v.items[0]
    assert abs(home.x / 1e7 - HOME[0]) < 1e-6 and abs(home.y / 1e7 - HOME[1]) < 1e-6
    nav = [v.items[q] for q in range(1, v.count)
           if v.items[q].command == mavutil.mavlink.MAV_CMD_NAV_WAYPOINT]
    speeds = [v.items[q] for q in range(1, v.count)
              if v.items[q].command == mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED]
    assert len(nav) + len(speeds) == v.count - 1
    assert v.items[2].command == mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED
    assert all(0.0 < it.param2 <= 1.0 for it in speeds), [it.param2 for it in speeds]
    assert len(nav) == len(wps), (len(nav), len(wps))
    assert math.hypot(*wps[0]) < 0.05, "the first waypoint is where the boat is"
    for k, it in enumerate(nav):
        assert it.frame == mavutil.mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
        assert it.autocontinue == 1 and it.param1 in (0, 1)
        n, e = local_ne(it.x / 1e7, it.y / 1e7, HOME)
        wn, we = wps[k]
        assert math.hypot(n - wn, e - we) < 0.05, (k, (n, e), (wn, we))
    # the mission ends on the goal of the scenario (40, 40)
    last = v.items[v.count - 1]
    n, e = local_ne(last.x / 1e7, last.y / 1e7, HOME)
    assert math.hypot(n - 40.0, e - 40.0) < 0.05
    assert "MET" in out


def test_strict_sitl_boot_seen_by_pymavlink():
    """`rescue sitl` (strict by default) boots as an ArduPilot Rover does, as pymavlink sees."""
    from sitl_helpers import Gcs, Sitl

    mav = mavutil.mavlink
    # speed-up 4: the 5 s of calibration last 1.25 s of wall time, enough to be seen
    with Sitl(str(SCENARIO), speedup=4.0, strict=True) as sitl:
        gcs = Gcs(f"udpout:127.0.0.1:{sitl.ports['udp']}")
        try:
            hb = gcs.recv("HEARTBEAT", timeout=10, cond=lambda m: m.get_srcSystem() == 1)
            assert hb is not None, sitl.output()
            assert hb.system_status == mav.MAV_STATE_CALIBRATING and hb.custom_mode == 16
            gcs.m.mav.mission_count_send(1, 1, 2, mav.MAV_MISSION_TYPE_MISSION)
            ack = gcs.recv("MISSION_ACK", timeout=5)
            assert ack is not None and ack.type == mav.MAV_MISSION_NO_SPACE
            assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_FAILED
            origin_msg = None
            gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 49, 1e6)
            deadline = time.time() + 30
            while origin_msg is None and time.time() < deadline:
                gcs.m.mav.command_long_send(
                    1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, 49, 0, 0, 0, 0, 0, 0
                )
                origin_msg = gcs.recv("GPS_GLOBAL_ORIGIN", timeout=1)
            assert origin_msg is not None, "GPS_GLOBAL_ORIGIN once the EKF origin is set"
            n, e = local_ne(origin_msg.latitude / 1e7, origin_msg.longitude / 1e7, (47.2610, 8.6660, 406))
            # the documented offset: the boat drifted 4.69 m south, 0.55 m east while booting
            assert abs(n + 4.69) < 0.1 and abs(e - 0.55) < 0.1, (n, e)
            lp = gcs.recv("LOCAL_POSITION_NED", timeout=5)
            assert lp is not None and math.hypot(lp.x, lp.y) < 0.1, "about the origin, not home"
            ekf = gcs.recv("EKF_STATUS_REPORT", timeout=10, cond=lambda m: m.flags & 16)
            assert ekf is not None, "the EKF uses GPS by 42 s of simulated time"
            assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
        finally:
            gcs.close()
