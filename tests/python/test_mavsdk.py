"""MAVSDK-Python (3.x, with the mavsdk_server its wheel bundles) as an independent peer of
`rescue sitl`: connect, health, integer and float parameters, mission_raw upload and download,
arm, start, progress to finished, hold, return to launch.

MAVSDK's advice for ArduPilot is mission_raw (its `mission` plugin would put the first
waypoint in ArduPilot's home slot), so seq 0 is home here.
"""

import asyncio
import math
import socket

from sitl_helpers import Sitl, distance_m, offset

from mavsdk import System
from mavsdk.mission_raw import MissionItem
from mavsdk.telemetry import FlightMode

SPEEDUP = 5.0
NAV_WAYPOINT = 16
FRAME_GLOBAL_INT = 5
FRAME_GLOBAL_RELATIVE_ALT_INT = 6


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def first(stream, cond, timeout, what):
    async def run():
        async for x in stream:
            if cond(x):
                return x
    try:
        return await asyncio.wait_for(run(), timeout)
    except asyncio.TimeoutError:
        raise AssertionError(f"timed out waiting for {what}") from None


def item(seq, lat, lon, frame=FRAME_GLOBAL_RELATIVE_ALT_INT):
    # MAVSDK wants exactly one item marked current: the first
    return MissionItem(seq, frame, NAV_WAYPOINT, int(seq == 0), 1, 0.0, 0.0, 0.0, 0.0,
                       int(round(lat * 1e7)), int(round(lon * 1e7)), 0.0, 0)


async def fly(port):
    drone = System(port=free_port())
    await drone.connect(system_address=f"udpout://127.0.0.1:{port}")
    try:
        await first(drone.core.connection_state(), lambda s: s.is_connected, 30, "connection")
        health = await first(
            drone.telemetry.health(),
            lambda h: h.is_global_position_ok and h.is_home_position_ok and h.is_armable,
            30, "health (global position, home, armable)",
        )
        assert health.is_local_position_ok

        # parameters: an INT16, an INT8 and a REAL32, as ArduPilot types them
        assert await drone.param.get_param_int("SYSID_THISMAV") == 1
        assert await drone.param.get_param_int("FRAME_CLASS") == 2
        assert math.isclose(await drone.param.get_param_float("WP_RADIUS"), 2.0)
        await drone.param.set_param_float("WP_SPEED", 2.5)
        assert math.isclose(await drone.param.get_param_float("WP_SPEED"), 2.5)
        await drone.param.set_param_int("MODE1", 10)
        assert await drone.param.get_param_int("MODE1") == 10

        home = await first(drone.telemetry.home(), lambda h: True, 10, "home")
        lat0, lon0 = home.latitude_deg, home.longitude_deg
        wps = [offset(lat0, lon0, 20, 0), offset(lat0, lon0, 20, 20)]
        items = [item(0, lat0, lon0, FRAME_GLOBAL_INT)] + [
            item(i + 1, la, lo) for i, (la, lo) in enumerate(wps)
        ]
        await drone.mission_raw.upload_mission(items)
        down = await drone.mission_raw.download_mission()
        assert len(down) == 3, down
        for got, want in zip(down[1:], items[1:]):
            assert (got.command, got.frame) == (want.command, want.frame)
            assert abs(got.x - want.x) <= 1 and abs(got.y - want.y) <= 1

        await drone.action.arm()
        await first(drone.telemetry.armed(), lambda a: a, 10, "armed")
        await drone.mission_raw.start_mission()
        await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.MISSION, 10, "AUTO")
        seen = []

        def finished(p):
            seen.append((p.current, p.total))
            return p.total > 0 and p.current >= p.total

        await first(drone.mission_raw.mission_progress(), finished, 60, "mission finished")
        pos = await first(drone.telemetry.position(), lambda p: True, 5, "position")
        d = distance_m(pos.latitude_deg, pos.longitude_deg, *wps[-1])
        assert d < 6.0, f"{d:.1f} m from the last waypoint; progress {seen[-5:]}"

        await drone.action.hold()
        await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.HOLD, 10, "HOLD")
        await drone.action.return_to_launch()
        await first(drone.telemetry.flight_mode(),
                    lambda m: m == FlightMode.RETURN_TO_LAUNCH, 10, "RTL")

        def home_again(p):
            return distance_m(p.latitude_deg, p.longitude_deg, lat0, lon0) < 4.0

        await first(drone.telemetry.position(), home_again, 60, "back at home")
    finally:
        drone._stop_mavsdk_server()


def test_mavsdk_connects_reads_params_flies_a_raw_mission_holds_and_returns():
    with Sitl(speedup=SPEEDUP) as s:
        try:
            asyncio.run(asyncio.wait_for(fly(s.ports["udp"]), 240))
        except AssertionError as e:
            raise AssertionError(f"{e}\n--- rescue sitl ---\n{s.output()}") from None
