"""Writes the small seed corpora of the fuzz targets (tests/fuzz/corpus/TARGET/*), from
pymavlink-packed messages in the targets' input format (see tests/fuzz/src/lib.rs): per step a
sender byte, an index into the target's id list, the payload length, the payload, a clock byte.

    target/venv/bin/python tests/fuzz/make_seeds.py
"""

import hashlib
import os
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mav  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
VEHICLE_IDS = [0, 11, 20, 21, 23, 39, 40, 41, 43, 44, 45, 47, 51, 70, 73, 75, 76, 84, 86, 139]
SESSION_IDS = [0, 11, 24, 30, 32, 33, 40, 42, 44, 45, 46, 47, 51, 69, 70, 76, 77, 242, 253]

m = mav.MAVLink(None, srcSystem=255, srcComponent=190)


def frame(msg):
    return msg.pack(m)


def payload(msg):
    f = frame(msg)
    return f[10:-2]


def step(ids, msg, sender=1, clock=37):
    p = payload(msg)
    return bytes([sender, ids.index(msg.get_msgId()), len(p)]) + p + bytes([clock])


def cmd(c, *p):
    p = list(p) + [0.0] * (7 - len(p))
    return mav.MAVLink_command_long_message(1, 1, c, 0, *p)


def wp(seq, lat, lon, frame_=mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
    return mav.MAVLink_mission_item_int_message(1, 1, seq, frame_, mav.MAV_CMD_NAV_WAYPOINT, 0, 1,
                                                0, 0, 0, 0, lat, lon, 0, 0)


def write(target, name, data):
    d = HERE / "corpus" / target
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(data)


arm = cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
auto = cmd(mav.MAV_CMD_DO_SET_MODE, 1, 10)
start = cmd(mav.MAV_CMD_MISSION_START)
upload = [mav.MAVLink_mission_count_message(1, 1, 3, 0), wp(0, 472610000, 86660000),
          wp(1, 472612000, 86660000), wp(2, 472612000, 86663000)]
for target in ("vehicle", "mission_server"):
    s = lambda msg, **k: step(VEHICLE_IDS, msg, **k)  # noqa: E731
    write(target, "upload_and_fly", b"".join(s(x) for x in upload + [arm, auto, start])
          + b"".join(s(cmd(mav.MAV_CMD_REQUEST_MESSAGE, 33), clock=255) for _ in range(20)))
    write(target, "bad_items", b"".join(s(x) for x in [upload[0], upload[1],
          wp(1, 910000000, 0), upload[0], upload[1], wp(1, 0, 0, 99)]))
    write(target, "params", b"".join(s(x) for x in [
        mav.MAVLink_param_request_list_message(1, 1),
        mav.MAVLink_param_set_message(1, 1, b"WP_RADIUS", 3.5, 9),
        mav.MAVLink_param_request_read_message(1, 1, b"SYSID_THISMAV", -1)]))
    write(target, "modes_and_reboot", b"".join(s(x) for x in [
        cmd(mav.MAV_CMD_DO_SET_MODE, 1, float("nan")), cmd(12345, 1),
        cmd(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1), arm,
        mav.MAVLink_rc_channels_override_message(1, 1, 1900, 65535, 1600, 65535, 0, 0, 0, 0)]))

hb = mav.MAVLink_heartbeat_message(mav.MAV_TYPE_SURFACE_BOAT, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                   1, 10, mav.MAV_STATE_ACTIVE, 3)
req = mav.MAVLink_mission_request_message(255, 190, 0, 0)
ack = mav.MAVLink_mission_ack_message(255, 190, 0, 0)
pos = mav.MAVLink_local_position_ned_message(1000, 5.0, 1.0, 0, 1.0, 0, 0)
s = lambda msg, kind=1, **k: step(SESSION_IDS, msg, sender=kind, **k)  # noqa: E731
write("bridge_session", "fly", bytes([0]) + b"".join(
    [s(hb)] + [s(mav.MAVLink_mission_request_message(255, 190, i, 0)) for i in range(3)]
    + [s(ack), s(mav.MAVLink_command_ack_message(400, 0)), s(mav.MAVLink_command_ack_message(176, 0)),
       s(hb), s(pos), s(pos, kind=0x81)]))
write("bridge_session", "operator_hold", bytes([0]) + b"".join(
    [s(hb), s(ack), s(cmd(mav.MAV_CMD_DO_SET_MODE, 1, 4), kind=0x81), s(hb, clock=255),
     s(cmd(mav.MAV_CMD_MISSION_START), kind=0x81)]))

signed = mav.MAVLink(None, srcSystem=255, srcComponent=190)
signed.signing.secret_key = hashlib.sha256(b"fuzz").digest()
signed.signing.sign_outgoing = True
signed.signing.timestamp = 1 << 40
write("raw_frames", "frames", b"".join(frame(x) for x in [hb, arm, upload[1], pos]))
write("raw_frames", "signed", b"".join(x.pack(signed) for x in [hb, arm]))
text = mav.MAVLink_statustext_message(4, b"x" * 50, 7, 0)
write("raw_frames", "statustext", frame(text) + ("bridge: " + "é" * 80).encode())

write("parsers", "paper", (ROOT / "scenarios" / "paper-table2.toml").read_bytes())
write("parsers", "otter", (ROOT / "vessels" / "otter.toml").read_bytes())
write("parsers", "home", b"-35.363261,149.165230,584")
write("parsers", "address", b"udpin:127.0.0.1:14550")
write("parsers", "key", hashlib.sha256(b"x").hexdigest().encode())
