"""MAVProxy (PyPI `mavproxy`) against `rescue sitl`, non-interactively.

MAVProxy connects to the boat over TCP and forwards everything to a pymavlink listener on its
`--out` link; the listener must see the boat's HEARTBEAT and position through MAVProxy, and a
mode command sent through MAVProxy must reach the boat. Behind `rescue bridge --gcs`, MAVProxy
shows the bridge's own STATUSTEXT whole (issue 12, item 7).
"""

import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from sitl_helpers import Sitl, mavutil, rescue_bin

mav = mavutil.mavlink


def mavproxy_cmd():
    exe = Path(sys.executable).with_name("mavproxy.py")
    return [sys.executable, str(exe)] if exe.exists() else ["mavproxy.py"]


def start_mavproxy(tmp_path, links):
    """MAVProxy, non-interactive, on `links` (its --master/--out/--target options), its state and
    logs in `tmp_path`; returns the process and the list its output lines are appended to."""
    proxy = subprocess.Popen(
        mavproxy_cmd()
        + links
        + [
            "--non-interactive",
            f"--state-basedir={tmp_path}",
            "--default-modules=mode,param,wp,cmdlong",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        text=True,
        cwd=tmp_path,
        env={**os.environ, "MAVLINK20": "1"},
    )
    lines = []
    threading.Thread(target=lambda: [lines.append(l.rstrip()) for l in proxy.stdout], daemon=True).start()
    return proxy, lines


def stop(proxy):
    proxy.terminate()
    try:
        proxy.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proxy.kill()


def test_mavproxy_sees_heartbeat_and_position(tmp_path):
    sitl = Sitl(listen=("tcpin:127.0.0.1:0",), speedup=5.0)
    listener = mavutil.mavlink_connection(
        "udpin:127.0.0.1:0", source_system=254, source_component=191, dialect="ardupilotmega"
    )
    out_port = listener.port.getsockname()[1]
    proxy, proxy_lines = start_mavproxy(
        tmp_path,
        [f"--master=tcp:127.0.0.1:{sitl.ports['tcp']}", f"--out=udpout:127.0.0.1:{out_port}"],
    )
    try:
        seen = {}
        deadline = time.time() + 40
        while time.time() < deadline and not {"HEARTBEAT", "GLOBAL_POSITION_INT"} <= seen.keys():
            m = listener.recv_match(blocking=True, timeout=0.5)
            if m is None or m.get_srcSystem() != 1:
                continue
            if m.get_type() == "HEARTBEAT" and m.type == mav.MAV_TYPE_SURFACE_BOAT:
                seen["HEARTBEAT"] = m
            if m.get_type() == "GLOBAL_POSITION_INT":
                seen["GLOBAL_POSITION_INT"] = m
        log = "\n".join(proxy_lines)
        assert "HEARTBEAT" in seen, "no boat heartbeat through MAVProxy:\n" + log
        assert "GLOBAL_POSITION_INT" in seen, "no position through MAVProxy:\n" + log
        pos = seen["GLOBAL_POSITION_INT"]
        assert abs(pos.lat * 1e-7 - 47.2610) < 1e-4 and abs(pos.lon * 1e-7 - 8.6660) < 1e-4

        # a command from the listener travels through MAVProxy to the boat and back
        result = None
        for _ in range(5):
            listener.mav.command_long_send(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, 0, 0, 0, 0, 0, 0)
            ack = listener.recv_match(type="COMMAND_ACK", blocking=True, timeout=2)
            if ack is not None and ack.command == mav.MAV_CMD_DO_SET_MODE:
                result = ack.result
                break
        assert result == mav.MAV_RESULT_ACCEPTED, "\n".join(proxy_lines)
        hb = None
        t0 = time.time()
        while time.time() - t0 < 5:
            m = listener.recv_match(type="HEARTBEAT", blocking=True, timeout=1)
            if m is not None and m.get_srcSystem() == 1 and m.custom_mode == 0:
                hb = m
                break
        assert hb is not None and mavutil.mode_string_v10(hb) == "MANUAL"

        # MAVProxy itself recognised the vehicle and logged its position
        deadline = time.time() + 10
        while time.time() < deadline and not any("Detected vehicle 1:1" in l for l in proxy_lines):
            time.sleep(0.2)
        assert any("Detected vehicle 1:1" in l for l in proxy_lines), "\n".join(proxy_lines)
    finally:
        stop(proxy)
        listener.close()
        sitl.stop()
    tlog = tmp_path / "mav.tlog"
    assert tlog.exists(), list(tmp_path.iterdir())
    mlog = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
    n = 0
    while True:
        m = mlog.recv_match(type="GLOBAL_POSITION_INT")
        if m is None:
            break
        n += 1
    assert n >= 5, f"MAVProxy logged {n} GLOBAL_POSITION_INT"


def test_mavproxy_shows_the_bridges_statustext_whole(tmp_path):
    """MAVProxy behind `rescue bridge --gcs` shows the bridge's STATUSTEXT (component 191 of the
    vehicle's system, in MAVLink 2 chunks): the plan line of more than 200 characters whole, and
    the events after it. MAVProxy shows text only from its target; by default it locks onto the
    autopilot's component (1:1) at its first heartbeat and from then on drops every other
    component's text (a companion computer's too), so it is told to target the whole system
    (`--target-system=1 --target-component=0`)."""
    name = "Harbour rescue drill " + "with a very long scenario name " * 5
    scenario = tmp_path / "long-name.toml"
    scenario.write_text(f'name = "{name.strip()}"\nstart = [0.0, 0.0, 0.0]\ngoal = [60.0, 0.0, 0.0]\n')
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))  # a free port the OS picks, for MAVProxy to listen on
    port = probe.getsockname()[1]
    probe.close()
    sitl = Sitl(speedup=5.0)
    proxy, lines = start_mavproxy(
        tmp_path, [f"--master=udpin:127.0.0.1:{port}", "--target-system=1", "--target-component=0"]
    )
    try:
        deadline = time.time() + 20
        while time.time() < deadline and not any("Waiting for heartbeat" in l for l in lines):
            time.sleep(0.1)
        bridge = subprocess.run(
            [rescue_bin(), "bridge", str(scenario),
             "--vehicle", f"udpout:127.0.0.1:{sitl.ports['udp']}", "--gcs", f"udpout:127.0.0.1:{port}",
             "--until", "arrived", "--timeout", "60", "--quiet"],
            capture_output=True, text=True, timeout=90,
        )
        assert bridge.returncode == 0, bridge.stdout + bridge.stderr
        deadline = time.time() + 5
        while time.time() < deadline and not any("AP: bridge: arrived" in l for l in lines):
            time.sleep(0.1)
        shown = [l for l in lines if l.startswith("AP: bridge: ")]
        log = "\n".join(lines)
        plan = [l for l in shown if l.startswith("AP: bridge: plan ")]
        assert plan and name.strip() in plan[0] and len(plan[0]) > 200, log
        assert any("AP: bridge: mission accepted" in l for l in shown), log
        assert any("AP: bridge: arrived" in l for l in shown), log
    finally:
        stop(proxy)
        sitl.stop()
