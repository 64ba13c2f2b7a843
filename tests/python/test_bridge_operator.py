"""A pymavlink ground station behind `rescue bridge --gcs`, against `rescue sitl` (issue 12,
items 6-8):

6. the person at the ground station wins: their HOLD holds (30 s of simulated time, the bridge
   commands nothing), and MISSION_START hands the run back, which then arrives;
7. the bridge is its own component (HEARTBEAT MAV_TYPE_ONBOARD_CONTROLLER from component 191 of
   the vehicle's system) and a STATUSTEXT of more than 200 characters arrives whole, in chunks;
8. a stray peer's MISSION_COUNT does not block the bridge's upload.
"""

import json
import re
import subprocess
import threading
import time

from sitl_helpers import ROOT, Sitl, mavutil, rescue_bin

mav = mavutil.mavlink
SPEEDUP = 5.0


class Station:
    """A pymavlink ground station listening for the bridge; collects what arrives in a thread."""

    def __init__(self):
        self.m = mavutil.mavlink_connection(
            "udpin:127.0.0.1:0", source_system=255, source_component=190, dialect="ardupilotmega"
        )
        self.port = self.m.port.getsockname()[1]
        self.msgs = []
        self.lock = threading.Lock()
        self.stop = False
        self.t = threading.Thread(target=self._run, daemon=True)
        self.t.start()

    def _run(self):
        last_hb = 0.0
        while not self.stop:
            now = time.time()
            if now - last_hb > 1.0:
                try:
                    self.m.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                except OSError:
                    pass  # nobody has written to us yet
                last_hb = now
            msg = self.m.recv_match(blocking=True, timeout=0.1)
            if msg is not None and msg.get_type() != "BAD_DATA":
                with self.lock:
                    self.msgs.append((time.time(), msg))

    def where(self, cond, since=0.0):
        with self.lock:
            return [m for t, m in self.msgs if t >= since and cond(m)]

    def wait(self, cond, timeout, since=0.0):
        deadline = time.time() + timeout
        while time.time() < deadline:
            got = self.where(cond, since)
            if got:
                return got[0]
            time.sleep(0.05)
        return None

    def texts(self, sys, comp):
        """STATUSTEXT from (sys, comp) joined by id and chunk_seq, as the MAVLink spec says."""
        chunks = {}
        for m in self.where(lambda m: m.get_type() == "STATUSTEXT"
                            and (m.get_srcSystem(), m.get_srcComponent()) == (sys, comp)):
            key = m.id if m.id else ("single", len(chunks))
            chunks.setdefault(key, {})[m.chunk_seq] = m.text
        out = []
        for parts in chunks.values():
            out.append("".join(parts[i] for i in sorted(parts)))
        return out

    def close(self):
        self.stop = True
        self.t.join(timeout=2)
        self.m.close()


def is_vehicle_hb(m):
    return m.get_type() == "HEARTBEAT" and (m.get_srcSystem(), m.get_srcComponent()) == (1, 1)


def long_named_scenario(tmp_path):
    """Open water, 60 m north, under a name long enough for a 200+ character STATUSTEXT
    (a HOLD in the middle leaves the boat off its leg; this test is not about obstacles)."""
    name = "Harbour rescue drill " + "with a very long scenario name " * 5
    p = tmp_path / "long-name.toml"
    p.write_text(f'name = "{name.strip()}"\nstart = [0.0, 0.0, 0.0]\ngoal = [60.0, 0.0, 0.0]\n')
    return p, name.strip()


def test_operator_hold_holds_and_the_bridge_is_a_component(tmp_path):
    scenario, name = long_named_scenario(tmp_path)
    gcs = Station()
    with Sitl(str(scenario), speedup=SPEEDUP) as s:
        proc = subprocess.Popen(
            [rescue_bin(), "bridge", str(scenario),
             "--vehicle", f"udpout:127.0.0.1:{s.ports['udp']}",
             "--gcs", f"udpout:127.0.0.1:{gcs.port}",
             "--until", "arrived", "--timeout", "150"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        try:
            # 7: the bridge's own component, listed by its heartbeat
            hb = gcs.wait(lambda m: m.get_type() == "HEARTBEAT"
                          and (m.get_srcSystem(), m.get_srcComponent()) == (1, 191), timeout=20)
            assert hb is not None, "no heartbeat from the bridge's component"
            assert hb.type == mav.MAV_TYPE_ONBOARD_CONTROLLER
            # the boat in AUTO, armed, under way
            auto = gcs.wait(lambda m: is_vehicle_hb(m) and m.custom_mode == 10
                            and m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED, timeout=60)
            assert auto is not None, "the bridge never set AUTO:\n" + s.output()
            time.sleep(1.0)
            # 6: the operator says HOLD
            t_hold = time.time()
            gcs.m.mav.command_long_send(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0)
            ack = gcs.wait(lambda m: m.get_type() == "COMMAND_ACK"
                           and m.command == mav.MAV_CMD_DO_SET_MODE, timeout=5, since=t_hold)
            assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED
            time.sleep(30.0 / SPEEDUP + 1.0)  # 30 s of simulated time
            hbs = gcs.where(is_vehicle_hb, since=t_hold + 1.0)
            assert len(hbs) >= 5
            assert all(m.custom_mode == 4 for m in hbs), [m.custom_mode for m in hbs]
            said = gcs.texts(1, 191)
            assert any("operator: HOLD" in t and "stops commanding" in t for t in said), said
            assert proc.poll() is None, "the bridge must wait for the operator, not exit"
            # the 200+ character plan announcement arrived whole
            plan = [t for t in said if t.startswith("bridge: plan ")]
            assert plan and name in plan[0] and len(plan[0]) > 200, plan
            # hand back: MISSION_START; the bridge resumes and arrives
            gcs.m.mav.command_long_send(1, 1, mav.MAV_CMD_MISSION_START, 0, 0, 0, 0, 0, 0, 0, 0)
            out, err = proc.communicate(timeout=120)
            assert proc.returncode == 0, f"{out}\n{err}"
            assert "operator started the mission again" in err, err
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            gcs.close()


def test_a_stray_mission_count_does_not_block_the_upload(tmp_path):
    with Sitl(speedup=SPEEDUP) as s:
        stray = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{s.ports['udp']}", source_system=77, source_component=1
        )
        try:
            stray.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            stray.mav.mission_count_send(1, 1, 5, mav.MAV_MISSION_TYPE_MISSION)
            time.sleep(0.2)
            summary = tmp_path / "s.json"
            t0 = time.time()
            p = subprocess.run(
                [rescue_bin(), "bridge", str(ROOT / "scenarios" / "paper-table2.toml"),
                 "--vehicle", f"udpout:127.0.0.1:{s.ports['udp']}",
                 "--until", "uploaded", "--timeout", "30", "--quiet", "--summary", str(summary)],
                capture_output=True, text=True, timeout=60,
            )
            took = time.time() - t0
            assert p.returncode == 0, p.stdout + p.stderr
            r = json.loads(summary.read_text())["report"]
            assert r["uploaded"] and r["upload_stats"]["denied"] >= 1, r
            assert took < 8.0, f"upload took {took:.1f} s"
        finally:
            stray.close()
