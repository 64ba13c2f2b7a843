"""What a ground station and bad input found in `rescue sitl`, each checked with pymavlink as an
independent peer (issue 12, items 1-5 and 9):

1. a southern/western `--home` after a space is a value, not an unknown flag (sitl and bridge);
2. mission items with NaN, inf, 1e30, |lat| > 90 or |lon| > 180 are refused with
   MAV_MISSION_INVALID_PARAM5_X / 6_Y and nothing is flown;
3. every COMMAND_LONG/COMMAND_INT is answered, unknown ids with UNSUPPORTED, and a mission
   item with an unknown frame or command gets UNSUPPORTED_FRAME / UNSUPPORTED (no stall);
4. DO_SET_MODE with mode NaN or -1 is refused and the mode stays;
5. parameters carry ArduPilot's types, every PARAM_SET of a known name is answered, unknown
   names are not (as ArduPilot);
9. a collided boat refuses ARM and AUTO with the reason until a reboot command clears it.
"""

import json
import math
import subprocess
import time

from sitl_helpers import ROOT, Gcs, Sitl, distance_m, mavutil, offset, rescue_bin

mav = mavutil.mavlink


def connect(sitl):
    gcs = Gcs(f"udpout:127.0.0.1:{sitl.ports['udp']}")
    gcs.heartbeat(force=True)
    hb = gcs.recv("HEARTBEAT", timeout=10, cond=lambda m: m.get_srcSystem() == 1)
    assert hb is not None, "no heartbeat:\n" + sitl.output()
    return gcs


def home_of(gcs):
    h = gcs.recv("HOME_POSITION", timeout=10)
    assert h is not None
    return h.latitude * 1e-7, h.longitude * 1e-7


def upload_one(gcs, send_item):
    """MISSION_COUNT 2 (home + one item); answers seq 0 with home and seq 1 with `send_item`;
    returns the MISSION_ACK type (or None when the boat went silent)."""
    gcs.m.mav.mission_count_send(1, 1, 2, mav.MAV_MISSION_TYPE_MISSION)
    for _ in range(10):
        msg = gcs.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], timeout=5)
        if msg is None:
            return None
        if msg.get_type() == "MISSION_ACK":
            return msg.type
        if msg.seq == 0:
            gcs.m.mav.mission_item_int_send(
                1, 1, 0, mav.MAV_FRAME_GLOBAL, mav.MAV_CMD_NAV_WAYPOINT, 0, 1,
                0, 0, 0, 0, 0, 0, 0, mav.MAV_MISSION_TYPE_MISSION,
            )
        else:
            send_item()
    return None


def mode_of(gcs):
    hb = gcs.recv("HEARTBEAT", timeout=5, cond=lambda m: m.get_srcSystem() == 1)
    assert hb is not None
    return mavutil.mode_string_v10(hb)


def test_a_southern_home_after_a_space():
    with Sitl("--home", "-35.363261,149.165230", speedup=5.0) as s:
        with connect(s) as gcs:
            lat, lon = home_of(gcs)
            assert abs(lat + 35.363261) < 1e-6 and abs(lon - 149.165230) < 1e-6
            pos = gcs.recv("GLOBAL_POSITION_INT", timeout=5)
            assert abs(pos.lat * 1e-7 + 35.363261) < 1e-5


def test_the_bridge_takes_a_southern_home_after_a_space(tmp_path):
    """`rescue bridge --home -35.36,149.16` (a space, not `=`): the mission it uploads to a boat
    at that home lies about it, as pymavlink downloads it."""
    home = (-35.363261, 149.165230)
    summary = tmp_path / "s.json"
    with Sitl("--home", f"{home[0]},{home[1]}", speedup=5.0) as s:
        p = subprocess.run(
            [rescue_bin(), "bridge", str(ROOT / "scenarios" / "paper-table2.toml"),
             "--home", f"{home[0]},{home[1]}", "--vehicle", f"udpout:127.0.0.1:{s.ports['udp']}",
             "--until", "uploaded", "--timeout", "30", "--quiet", "--summary", str(summary)],
            capture_output=True, text=True, timeout=60,
        )
        assert p.returncode == 0, p.stdout + p.stderr
        wps = json.loads(summary.read_text())["waypoints"]
        with connect(s) as gcs:
            gcs.m.mav.mission_request_list_send(1, 1, mav.MAV_MISSION_TYPE_MISSION)
            c = gcs.recv("MISSION_COUNT", timeout=5)
            assert c is not None, "no MISSION_COUNT"
            nav = []
            for seq in range(1, c.count):
                gcs.m.mav.mission_request_int_send(1, 1, seq, mav.MAV_MISSION_TYPE_MISSION)
                it = gcs.recv("MISSION_ITEM_INT", timeout=5, cond=lambda m, q=seq: m.seq == q)
                assert it is not None, seq
                # the legs' speeds (DO_CHANGE_SPEED) come between the waypoints
                if it.command == mav.MAV_CMD_NAV_WAYPOINT:
                    nav.append(it)
            assert len(nav) == len(wps), (len(nav), len(wps))
            for k, it in enumerate(nav):
                n, e = wps[k]
                want = offset(home[0], home[1], n, e)
                assert distance_m(it.x * 1e-7, it.y * 1e-7, *want) < 0.5, (k, it, want)
            gcs.m.mav.mission_ack_send(1, 1, mav.MAV_MISSION_ACCEPTED, mav.MAV_MISSION_TYPE_MISSION)


def test_bad_mission_items_are_refused_and_nothing_is_flown():
    with Sitl(speedup=10.0) as s:
        with connect(s) as gcs:
            lat0, lon0 = home_of(gcs)
            glat, glon = offset(lat0, lon0, 30, 0)

            def item_int(x, y, frame=mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd=mav.MAV_CMD_NAV_WAYPOINT):
                return lambda: gcs.m.mav.mission_item_int_send(
                    1, 1, 1, frame, cmd, 0, 1, 0, 0, 0, 0, x, y, 0, mav.MAV_MISSION_TYPE_MISSION
                )

            def item_float(x, y):
                return lambda: gcs.m.mav.mission_item_send(
                    1, 1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_CMD_NAV_WAYPOINT, 0, 1,
                    0, 0, 0, 0, x, y, 0, mav.MAV_MISSION_TYPE_MISSION
                )

            e7 = lambda d: int(round(d * 1e7))  # noqa: E731
            cases = [
                ("lat 91", item_int(e7(91.0), e7(glon)), mav.MAV_MISSION_INVALID_PARAM5_X),
                ("lat -91", item_int(e7(-91.0), e7(glon)), mav.MAV_MISSION_INVALID_PARAM5_X),
                ("lon 181", item_int(e7(glat), e7(181.0)), mav.MAV_MISSION_INVALID_PARAM6_Y),
                ("float NaN", item_float(math.nan, glon), mav.MAV_MISSION_INVALID_PARAM5_X),
                ("float +inf", item_float(math.inf, glon), mav.MAV_MISSION_INVALID_PARAM5_X),
                ("float -inf lon", item_float(glat, -math.inf), mav.MAV_MISSION_INVALID_PARAM6_Y),
                ("float 1e30", item_float(1e30, glon), mav.MAV_MISSION_INVALID_PARAM5_X),
                ("float lon 181", item_float(glat, 181.0), mav.MAV_MISSION_INVALID_PARAM6_Y),
                ("frame 99", item_int(e7(glat), e7(glon), frame=99), mav.MAV_MISSION_UNSUPPORTED_FRAME),
                ("local frame", item_int(3, 4, frame=mav.MAV_FRAME_LOCAL_NED), mav.MAV_MISSION_UNSUPPORTED_FRAME),
                ("command 12345", item_int(e7(glat), e7(glon), cmd=12345), mav.MAV_MISSION_UNSUPPORTED),
            ]
            for name, send, want in cases:
                got = upload_one(gcs, send)
                assert got == want, f"{name}: MISSION_ACK {got}, want {want}\n" + s.output()
            # nothing stored, nothing flown
            assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
            assert gcs.command(mav.MAV_CMD_MISSION_START, 0, 0) == mav.MAV_RESULT_FAILED
            assert gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 10) == mav.MAV_RESULT_FAILED
            cur = gcs.recv("MISSION_CURRENT", timeout=5)
            assert cur.total == 0
            time.sleep(1.0)
            p = gcs.recv("LOCAL_POSITION_NED", timeout=5)
            assert math.hypot(p.x, p.y) < 0.05, (p.x, p.y)
            # and a good upload right after works
            assert upload_one(gcs, item_int(e7(glat), e7(glon))) == mav.MAV_MISSION_ACCEPTED


def test_every_command_is_acknowledged():
    with Sitl(speedup=5.0) as s:
        with connect(s) as gcs:
            for cmd in (0, 1, 12345, 65535, mav.MAV_CMD_DO_FLIGHTTERMINATION):
                assert gcs.command(cmd, 1, 2, 3) == mav.MAV_RESULT_UNSUPPORTED, cmd
                gcs.m.mav.command_int_send(1, 1, mav.MAV_FRAME_GLOBAL, cmd, 0, 0, 0, 0, 0, 0, 0, 0, 0)
                ack = gcs.recv("COMMAND_ACK", timeout=3, cond=lambda a, c=cmd: a.command == c)
                assert ack is not None and ack.result == mav.MAV_RESULT_UNSUPPORTED, cmd


def test_mode_nan_and_minus_one_are_refused():
    with Sitl(speedup=5.0) as s:
        with connect(s) as gcs:
            for custom in (math.nan, -1.0, 2.5):
                assert gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, custom) == mav.MAV_RESULT_DENIED, custom
            assert gcs.command(mav.MAV_CMD_DO_SET_MODE, math.nan, 0) == mav.MAV_RESULT_DENIED
            assert mode_of(gcs) == "HOLD"
            assert gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 0) == mav.MAV_RESULT_ACCEPTED
            assert mode_of(gcs) == "MANUAL"


def test_parameters_have_ardupilot_types_and_sets_are_answered():
    with Sitl(speedup=5.0) as s:
        with connect(s) as gcs:
            def read(name):
                gcs.m.mav.param_request_read_send(1, 1, name.encode(), -1)
                return gcs.recv("PARAM_VALUE", timeout=2, cond=lambda p: p.param_id == name)

            want = {
                "SYSID_THISMAV": (mav.MAV_PARAM_TYPE_INT16, 1.0),
                "FRAME_CLASS": (mav.MAV_PARAM_TYPE_INT8, 2.0),
                "ARMING_CHECK": (mav.MAV_PARAM_TYPE_INT32, 1.0),
                "WP_RADIUS": (mav.MAV_PARAM_TYPE_REAL32, 2.0),
            }
            for name, (ptype, value) in want.items():
                p = read(name)
                assert p is not None, name
                assert (p.param_type, p.param_value) == (ptype, value), (name, p)
            assert read("NO_SUCH_PARAM") is None, "ArduPilot does not answer unknown names"

            gcs.m.mav.param_request_list_send(1, 1)
            seen = {}
            while True:
                p = gcs.recv("PARAM_VALUE", timeout=2)
                if p is None:
                    break
                seen[p.param_id] = p
            count = next(iter(seen.values())).param_count
            assert len(seen) == count >= 40, (len(seen), count)
            for name in ("SYSID_MYGCS", "FS_TIMEOUT", "WP_SPEED", "MODE1", "RC_OVERRIDE_TIME"):
                assert name in seen, name

            for name, value, stored in [
                ("WP_RADIUS", 3.5, 3.5),
                ("MODE1", 10.4, 10.0),  # integer: rounded
                ("WP_SPEED", 99.0, 5.0),  # clamped to its range
                ("WP_RADIUS", math.nan, 3.5),  # NaN leaves it
            ]:
                gcs.m.mav.param_set_send(1, 1, name.encode(), value, mav.MAV_PARAM_TYPE_REAL32)
                p = gcs.recv("PARAM_VALUE", timeout=2, cond=lambda q, n=name: q.param_id == n)
                assert p is not None, f"no PARAM_VALUE for PARAM_SET {name}"
                assert abs(p.param_value - stored) < 1e-6, (name, p.param_value)
            gcs.m.mav.param_set_send(1, 1, b"NO_SUCH_PARAM", 1.0, mav.MAV_PARAM_TYPE_REAL32)
            assert gcs.recv("PARAM_VALUE", timeout=1.5, cond=lambda q: q.param_id == "NO_SUCH_PARAM") is None


def test_a_collided_boat_refuses_arm_with_a_reason_until_rebooted():
    scenario = str(ROOT / "scenarios" / "paper-table2.toml")
    with Sitl(scenario, speedup=10.0) as s:
        with connect(s) as gcs:
            lat0, lon0 = home_of(gcs)
            glat, glon = offset(lat0, lon0, 40, 40)  # across obstacle 7 (a cone)
            ok = upload_one(gcs, lambda: gcs.m.mav.mission_item_int_send(
                1, 1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_CMD_NAV_WAYPOINT, 0, 1,
                0, 0, 0, 0, int(glat * 1e7), int(glon * 1e7), 0, mav.MAV_MISSION_TYPE_MISSION))
            assert ok == mav.MAV_MISSION_ACCEPTED
            assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
            assert gcs.command(mav.MAV_CMD_MISSION_START, 0, 0) == mav.MAV_RESULT_ACCEPTED
            t = gcs.recv("STATUSTEXT", timeout=60, cond=lambda m: "COLLISION" in m.text)
            assert t is not None, "no collision:\n" + s.output()

            gcs.m.mav.command_long_send(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            why = None
            ack = None
            deadline = time.time() + 5
            while time.time() < deadline and (ack is None or why is None):
                m = gcs.recv(["COMMAND_ACK", "STATUSTEXT"], timeout=1)
                if m is None:
                    continue
                if m.get_type() == "COMMAND_ACK" and m.command == mav.MAV_CMD_COMPONENT_ARM_DISARM:
                    ack = m
                elif m.get_type() == "STATUSTEXT" and m.text.startswith("Arm:"):
                    why = m.text
            assert ack is not None and ack.result == mav.MAV_RESULT_FAILED, ack
            assert why is not None and "collided with obstacle 7" in why, why
            assert gcs.command(mav.MAV_CMD_DO_SET_MODE, 1, 10) == mav.MAV_RESULT_FAILED
            assert gcs.command(mav.MAV_CMD_MISSION_START, 0, 0) == mav.MAV_RESULT_FAILED
            assert gcs.command(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1) == mav.MAV_RESULT_ACCEPTED
            assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
            hb = gcs.recv("HEARTBEAT", timeout=5,
                          cond=lambda m: m.get_srcSystem() == 1 and m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
            assert hb is not None and hb.system_status != mav.MAV_STATE_CRITICAL
