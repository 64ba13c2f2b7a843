"""MAVLink 2 message signing between pymavlink peers, `rescue sitl` and `rescue bridge`.

A pymavlink ground station with `setup_signing` talks to a signed boat and through a signed
bridge; an unsigned peer and one with the wrong key are ignored (no upload, no command takes
effect) and counted; a replayed signed frame is dropped. `--signing-key FILE` takes 64 hex
characters, `--signing-passphrase TEXT` SHA-256 of the text.
"""

import hashlib
import json
import re
import signal
import subprocess
import time

from sitl_helpers import ROOT, Gcs, Sitl, mavutil, rescue_bin

mav = mavutil.mavlink
PASSPHRASE = "rescue boat test"
KEY = hashlib.sha256(PASSPHRASE.encode()).digest()


def station(port, key=None, sysid=255):
    g = Gcs(f"udpout:127.0.0.1:{port}")
    if sysid != 255:
        g.m.close()
        g.m = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=sysid,
                                         source_component=190, dialect="ardupilotmega")
    if key is not None:
        g.m.setup_signing(key, sign_outgoing=True)
    return g


def armed(gcs):
    hb = gcs.recv("HEARTBEAT", timeout=5, cond=lambda m: m.get_srcSystem() == 1)
    assert hb is not None
    return bool(hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)


def rejected(sitl_output):
    m = re.search(r"signing rejected (\d+) \(unsigned (\d+), bad signature (\d+), replayed (\d+)\)",
                  sitl_output)
    assert m, sitl_output
    return tuple(int(x) for x in m.groups())


def test_signed_boat_ignores_unsigned_and_wrong_key_peers_and_replays():
    s = Sitl("--signing-passphrase", PASSPHRASE, speedup=5.0)
    good = station(s.ports["udp"], KEY)
    stranger = station(s.ports["udp"], None, sysid=254)
    thief = station(s.ports["udp"], hashlib.sha256(b"wrong").digest(), sysid=253)
    try:
        good.heartbeat(force=True)
        hb = good.recv("HEARTBEAT", timeout=10, cond=lambda m: m.get_srcSystem() == 1)
        assert hb is not None, "no heartbeat for the signed station:\n" + s.output()
        assert good.m.mav.signing.goodsig_count > 0, "the boat's frames are signed"
        # the unsigned and the wrong-key peers: no answer, nothing takes effect
        for peer in (stranger, thief):
            peer.heartbeat(force=True)
            for _ in range(3):
                peer.m.mav.command_long_send(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                             1, 0, 0, 0, 0, 0, 0)
                peer.m.mav.mission_count_send(1, 1, 3, mav.MAV_MISSION_TYPE_MISSION)
            assert peer.recv(["HEARTBEAT", "COMMAND_ACK", "MISSION_REQUEST"], timeout=2) is None
        assert not armed(good)
        good.m.mav.mission_request_list_send(1, 1, mav.MAV_MISSION_TYPE_MISSION)
        c = good.recv("MISSION_COUNT", timeout=5)
        assert c is not None and c.count == 1, "only home: no upload took effect"
        # the signed station commands; a replayed ARM frame is dropped
        arm = good.m.mav.command_long_encode(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                             1, 0, 0, 0, 0, 0, 0)
        frame = arm.pack(good.m.mav)
        good.m.write(frame)
        ack = good.recv("COMMAND_ACK", timeout=5, cond=lambda a: a.command == mav.MAV_CMD_COMPONENT_ARM_DISARM)
        assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED
        assert good.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0) == mav.MAV_RESULT_ACCEPTED
        assert not armed(good)
        good.m.write(frame)  # the replay
        assert good.recv("COMMAND_ACK", timeout=2, cond=lambda a: a.command == mav.MAV_CMD_COMPONENT_ARM_DISARM) is None
        assert not armed(good)
    finally:
        for g in (good, stranger, thief):
            g.close()
        s.stop()
    unsigned, bad_sig, replayed = rejected(s.output())[1:]
    assert unsigned >= 7, s.output()
    assert bad_sig >= 7, s.output()
    assert replayed >= 1, s.output()


def test_signed_bridge_with_a_key_file_flies_against_a_signed_boat(tmp_path):
    keyfile = tmp_path / "key.hex"
    keyfile.write_text(KEY.hex() + "\n")
    s = Sitl("--signing-key", str(keyfile), speedup=5.0)
    gcs = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255, source_component=190)
    gcs.setup_signing(KEY, sign_outgoing=True)
    gport = gcs.port.getsockname()[1]
    summary = tmp_path / "s.json"
    try:
        p = subprocess.Popen(
            [rescue_bin(), "bridge", str(ROOT / "scenarios" / "paper-table2.toml"),
             "--vehicle", f"udpout:127.0.0.1:{s.ports['udp']}", "--gcs", f"udpout:127.0.0.1:{gport}",
             "--signing-passphrase", PASSPHRASE, "--until", "uploaded", "--timeout", "30",
             "--quiet", "--summary", str(summary)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        comp_hb = None
        deadline = time.time() + 20
        while time.time() < deadline and comp_hb is None:
            m = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            if m is not None and m.get_srcComponent() == 191:
                comp_hb = m
        out, err = p.communicate(timeout=40)
        assert p.returncode == 0, out + err
        assert comp_hb is not None, "no signed heartbeat from the bridge's component"
        assert gcs.mav.signing.goodsig_count > 0
        assert "signing       on" in out, out
        assert json.loads(summary.read_text())["report"]["uploaded"]
        # an unsigned bridge gets nowhere with the signed boat
        p = subprocess.run(
            [rescue_bin(), "bridge", str(ROOT / "scenarios" / "paper-table2.toml"),
             "--vehicle", f"udpout:127.0.0.1:{s.ports['udp']}", "--until", "uploaded",
             "--timeout", "4", "--quiet"],
            capture_output=True, text=True, timeout=30,
        )
        assert p.returncode == 1, p.stdout + p.stderr
        assert "uploaded no" in p.stdout, p.stdout
    finally:
        gcs.close()
        s.stop()
    assert rejected(s.output())[1] >= 2, s.output()


def test_bad_signing_keys_are_bad_input(tmp_path):
    bad = tmp_path / "bad.hex"
    bad.write_text("abc\n")
    for args, needle in [
        (["--signing-key", str(bad)], "3 characters"),
        (["--signing-key", str(tmp_path / "missing")], "cannot read signing key file"),
        (["--signing-key", str(bad), "--signing-passphrase", "x"], "cannot be used with"),
    ]:
        p = subprocess.run([rescue_bin(), "sitl", *args, "--duration", "1"],
                           capture_output=True, text=True, timeout=20)
        assert p.returncode == 2, (args, p.stdout, p.stderr)
        assert needle in p.stderr, (args, p.stderr)


def test_signed_bridge_ground_station_link_takes_only_signed_peers(tmp_path):
    """Through a signed bridge's --gcs link a signed station reaches the boat and back; an
    unsigned peer and one with the wrong key, writing to the same socket of the bridge, are
    dropped there (their DISARM, HOLD and parameter request take no effect) and counted."""
    scenario = tmp_path / "far.toml"
    scenario.write_text('name = "far"\nstart = [0.0, 0.0, 0.0]\ngoal = [400.0, 0.0, 0.0]\n')
    s = Sitl("--signing-passphrase", PASSPHRASE, speedup=5.0)
    gcs = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255, source_component=190,
                                     dialect="ardupilotmega")
    gcs.setup_signing(KEY, sign_outgoing=True)
    gport = gcs.port.getsockname()[1]
    peers = []
    p = subprocess.Popen(
        [rescue_bin(), "bridge", str(scenario),
         "--vehicle", f"udpout:127.0.0.1:{s.ports['udp']}", "--gcs", f"udpout:127.0.0.1:{gport}",
         "--signing-passphrase", PASSPHRASE, "--until", "arrived", "--timeout", "60"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )

    def wait(cond, timeout):
        deadline = time.time() + timeout
        while time.time() < deadline:
            m = gcs.recv_match(blocking=True, timeout=0.2)
            if m is not None and m.get_type() != "BAD_DATA" and cond(m):
                return m
        return None

    def vehicle_hb(m):
        return m.get_type() == "HEARTBEAT" and (m.get_srcSystem(), m.get_srcComponent()) == (1, 1)

    try:
        # the boat armed in AUTO under the bridge, seen by the signed station through it
        auto = wait(lambda m: vehicle_hb(m) and m.custom_mode == 10
                    and m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED, timeout=40)
        assert auto is not None, "the bridge never set AUTO:\n" + s.output()
        assert len(gcs.clients) == 1, gcs.clients
        bridge_addr = next(iter(gcs.clients))  # the bridge's --gcs socket
        for sysid, key in ((254, None), (253, hashlib.sha256(b"wrong").digest())):
            peer = mavutil.mavlink_connection(f"udpout:{bridge_addr[0]}:{bridge_addr[1]}",
                                              source_system=sysid, source_component=190,
                                              dialect="ardupilotmega")
            if key is not None:
                peer.setup_signing(key, sign_outgoing=True)
            peers.append(peer)
            for _ in range(3):
                peer.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                peer.mav.command_long_send(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                           0, 21196, 0, 0, 0, 0, 0)
                peer.mav.command_long_send(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0)
                peer.mav.param_request_read_send(1, 1, b"WP_SPEED", -1)
        t0 = time.time()
        seen = []
        while time.time() - t0 < 3.0:
            m = gcs.recv_match(blocking=True, timeout=0.2)
            if m is not None and m.get_type() != "BAD_DATA":
                seen.append(m)
        hbs = [m for m in seen if vehicle_hb(m)]
        assert len(hbs) >= 2, [m.get_type() for m in seen]
        assert all(m.custom_mode == 10 and m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED for m in hbs), \
            [(m.custom_mode, m.base_mode) for m in hbs]
        assert not [m for m in seen if m.get_type() == "COMMAND_ACK"], "a stranger's command was answered"
        assert not [m for m in seen if m.get_type() == "PARAM_VALUE"], "a stranger's request was answered"
        # the signed station is heard by the boat through the bridge, and hears it back
        gcs.mav.param_request_read_send(1, 1, b"WP_RADIUS", -1)
        pv = wait(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == "WP_RADIUS", timeout=5)
        assert pv is not None, "the signed station's request got no answer through the bridge"
        assert gcs.mav.signing.goodsig_count > 0
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=20)
        m = re.search(r"ground-station link: signing rejected (\d+) unsigned, (\d+) badly signed, "
                      r"(\d+) replayed", out + err)
        assert m, out + err
        unsigned, bad_sig = int(m.group(1)), int(m.group(2))
        assert unsigned >= 12 and bad_sig >= 12, m.group(0)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        for peer in peers:
            peer.close()
        gcs.close()
        s.stop()
