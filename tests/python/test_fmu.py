"""RescueBoat.fmu in fmpy, the way a simulation engineer would use it.

The FMU is at $RESCUE_FMU (default target/fmu/RescueBoat.fmu, made by
`cargo run --release -p rescue-fmu --bin package-fmu`); the `rescue` binary at $RESCUE_BIN
(default target/release/rescue).
"""

import csv
import importlib.util
import json
import math
import os
import re
import shutil
import subprocess
import sys
import urllib.parse
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from conftest import FMU, ROOT

RESCUE = Path(os.environ.get("RESCUE_BIN", ROOT / "target" / "release" / "rescue"))
SCENARIO = ROOT / "scenarios" / "paper-table2.toml"
H = 0.1  # communication step: the output interval, and `rescue simulate --dt`


def slave(md, unzipped, name):
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipped,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    fmu.instantiate()
    return fmu


def start(fmu, vrs, reals=None):
    fmu.setupExperiment(startTime=0.0)
    if reals:
        fmu.setReal([vrs[k] for k in reals], list(reals.values()))
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()


TRACKED = ["x", "y", "psi", "u", "v", "r", "thrust_1", "thrust_2", "thrust_3", "clearance"]


def advance(fmu, vrs, t0, steps, h=H):
    """`steps` doSteps from t0; the tracked outputs after each."""
    refs = [vrs[n] for n in TRACKED]
    rows = []
    for k in range(steps):
        fmu.doStep(currentCommunicationPoint=t0 + k * h, communicationStepSize=h)
        rows.append(fmu.getReal(refs))
    return rows


def test_fmpy_validate_finds_no_problems():
    assert validate_fmu(str(FMU)) == []


@pytest.fixture(scope="module")
def paper_run():
    return simulate_fmu(
        str(FMU),
        fmi_type="CoSimulation",
        stop_time=120,
        output_interval=H,
    )


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    assert RESCUE.is_file(), f"{RESCUE} missing: cargo build --release"
    out = tmp_path_factory.mktemp("simulate") / "out"
    subprocess.run(
        [str(RESCUE), "simulate", str(SCENARIO), "--dt", str(H), "--out", str(out)],
        check=True,
        capture_output=True,
        text=True,
    )
    with open(out / "trajectory.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert rows, "rescue simulate wrote an empty trajectory"
    return rows


def column(row, *names):
    for n in names:
        if n in row:
            return float(row[n])
    raise KeyError(f"none of {names} in trajectory.csv columns {list(row)}")


def test_paper_scene_arrives_without_entering_an_obstacle(paper_run):
    r = paper_run
    assert r["arrived"][-1], "the boat does not arrive within 120 s"
    first = int(np.argmax(r["arrived"]))
    d = math.hypot(r["x"][first] - 40.0, r["y"][first] - 40.0)
    assert d <= 0.5 + 1e-9, f"arrived {d} m from the goal"
    assert r["clearance"].min() > 0.0, f"inside an obstacle: min clearance {r['clearance'].min()} m"
    assert not r["collided"].any()
    assert np.all(np.isfinite(r["x"])) and np.all(np.isfinite(r["psi"]))


STARTS = [
    "paper-table2.toml",
    "paper-start-12-0.toml",
    "paper-start-0-10.toml",
    "paper-start-36-m2.toml",
]


def flown_clearance(x, y, c, d0):
    """The least lower bound of the clearance over every step's segment ((c_a + c_b - |ab|)/2,
    the clearance being 1-Lipschitz), from the first sample with D0 of clearance on (the start
    (0, 10) lies on an obstacle's surface)."""
    left = np.argmax(c >= d0)
    seg = 0.5 * (c[1:] + c[:-1] - np.hypot(np.diff(x), np.diff(y)))
    return float(min(c[left:].min(), seg[left:].min()))


@pytest.mark.parametrize("scene", STARTS)
def test_paper_scene_keeps_d0_from_every_start(scene):
    """Output at every internal step (dt = 0.02 s): the flown track keeps D0 - 0.05 m."""
    r = simulate_fmu(
        str(FMU),
        fmi_type="CoSimulation",
        stop_time=160,
        output_interval=0.02,
        start_values={"scenario": str(ROOT / "scenarios" / scene)},
        output=["x", "y", "clearance", "arrived", "collided", "safety_interventions"],
    )
    assert r["arrived"][-1], f"{scene}: not arrived"
    assert not r["collided"].any(), f"{scene}: touched an obstacle"
    worst = flown_clearance(r["x"], r["y"], r["clearance"], 0.5)
    assert worst >= 0.5 - 0.05, f"{scene}: flown clearance {worst} m < D0 - 0.05"


@pytest.mark.parametrize("scene", ["paper-table2.toml", "paper-start-0-10.toml"])
def test_cross_current_and_a_push_no_contact_and_a_replan(md, unzipped, vrs, scene):
    """0.3 m/s across the path and a 2 s push of 150 N to starboard at 31 s; from (0, 0) and
    from (0, 10), whose still-water plan threads a 1 m gap (D0 from both sides) across the
    current. No contact, arrival, a re-plan, and the D0/2 the safety layer keeps in such a
    current (the push sets the Otter about 1.8 m sideways: D0 - 0.05 cannot be expected)."""
    fmu = slave(md, unzipped, "current")
    fmu.setupExperiment(startTime=0.0)
    fmu.setString([vrs["scenario"]], [str(ROOT / "scenarios" / scene)])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    c = 0.3 / math.sqrt(2.0)
    fmu.setReal([vrs["current_x"], vrs["current_y"]], [c, -c])
    h, t = 0.02, 0.0
    xs, ys, cs = [], [], []
    while t < 200.0 and not fmu.getBoolean([vrs["arrived"]])[0]:
        push = 150.0 if 31.0 <= t < 33.0 else 0.0
        fmu.setReal([vrs["disturbance_Y"]], [push])
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
        x, y, cl = fmu.getReal([vrs["x"], vrs["y"], vrs["clearance"]])
        xs.append(x)
        ys.append(y)
        cs.append(cl)
    assert fmu.getBoolean([vrs["arrived"]]) == [True], f"{scene}: not arrived after {t:.1f} s"
    assert fmu.getBoolean([vrs["collided"]]) == [False], scene
    worst = flown_clearance(np.array(xs), np.array(ys), np.array(cs), 0.5)
    print(f"{scene}: arrived at {t:.1f} s, flown clearance {worst:.3f} m")
    assert worst >= 0.25, f"{scene}: flown clearance {worst} m"
    assert fmu.getInteger([vrs["replans"]])[0] >= 1, f"{scene}: the push was not re-planned"
    fmu.terminate()
    fmu.freeInstance()


def test_paper_scene_matches_rescue_simulate(paper_run, cli_run):
    r = paper_run
    by_time = {round(t / H): k for k, t in enumerate(r["time"])}
    worst = 0.0
    compared = 0
    for row in cli_run:
        t = column(row, "t", "time", "t_s")
        k = by_time.get(round(t / H))
        assert k is not None, f"the FMU has no sample at t = {t}"
        assert abs(r["time"][k] - t) < 1e-9
        for name in ("x", "y"):
            worst = max(worst, abs(r[name][k] - column(row, name, f"{name}_m")))
        compared += 1
    assert compared > 100
    assert worst <= 1e-6, f"FMU and rescue simulate differ by {worst} m"


def test_retargeting_goal_mid_run(md, unzipped, vrs):
    fmu = slave(md, unzipped, "retarget")
    start(fmu, vrs)
    advance(fmu, vrs, 0.0, 300)  # 30 s towards (40, 40)
    fmu.setReal([vrs["goal_x"], vrs["goal_y"]], [40.0, 0.0])
    assert fmu.getReal([vrs["goal_x"], vrs["goal_y"]]) == [40.0, 0.0]
    rows = advance(fmu, vrs, 30.0, 900)
    x, y = rows[-1][0], rows[-1][1]
    assert math.hypot(x - 40.0, y - 0.0) < 0.5 + 1e-9, f"ended at ({x}, {y}), not at the new goal"
    assert fmu.getBoolean([vrs["arrived"]]) == [True]
    assert min(row[TRACKED.index("clearance")] for row in rows) > 0.0
    dist = fmu.getReal([vrs["distance_to_goal"]])[0]
    assert dist == pytest.approx(math.hypot(x - 40.0, y), abs=1e-9)
    fmu.terminate()
    fmu.freeInstance()


def test_two_interleaved_instances_match_separate_runs(md, unzipped, vrs):
    goal_b = {"goal_x": 40.0, "goal_y": 0.0}

    def alone(name, reals):
        f = slave(md, unzipped, name)
        start(f, vrs, reals)
        rows = advance(f, vrs, 0.0, 400)
        f.terminate()
        f.freeInstance()
        return rows

    ref_a, ref_b = alone("a0", None), alone("b0", goal_b)
    assert ref_a != ref_b
    a, b = slave(md, unzipped, "a"), slave(md, unzipped, "b")
    start(a, vrs)
    start(b, vrs, goal_b)
    rows_a, rows_b = [], []
    for k in range(400):
        rows_a += advance(a, vrs, k * H, 1)
        rows_b += advance(b, vrs, k * H, 1)
    assert rows_a == ref_a
    assert rows_b == ref_b
    for f in (a, b):
        f.terminate()
        f.freeInstance()


CONTINUE = r"""
import json, sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
fmu_path, unzipped, state_file, t0, steps, h = sys.argv[1:7]
md = read_model_description(fmu_path)
vrs = {v.name: v.valueReference for v in md.modelVariables}
f = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="RescueBoat", instanceName="other")
f.instantiate()
state = f.deSerializeFMUstate(open(state_file, "rb").read())
f.setFMUstate(state)
refs = [vrs[n] for n in json.loads(sys.argv[7])]
rows = []
for k in range(int(steps)):
    f.doStep(currentCommunicationPoint=float(t0) + k * float(h), communicationStepSize=float(h))
    rows.append(f.getReal(refs))
f.freeFMUstate(state)
f.freeInstance()
print(json.dumps(rows))
"""


def test_state_round_trips_continue_identically(md, unzipped, vrs, tmp_path):
    fmu = slave(md, unzipped, "state")
    start(fmu, vrs)
    advance(fmu, vrs, 0.0, 250)
    t = 250 * H
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    first = advance(fmu, vrs, t, 300)

    fmu.setFMUstate(state)
    assert advance(fmu, vrs, t, 300) == first, "Get/SetFMUstate"

    restored = fmu.deSerializeFMUstate(blob)
    fmu.setFMUstate(restored)
    assert advance(fmu, vrs, t, 300) == first, "Serialize/DeSerializeFMUstate"

    # ... and in another process: the bytes are self-contained.
    path = tmp_path / "state.bin"
    path.write_bytes(bytes(blob))
    out = subprocess.run(
        [sys.executable, "-c", CONTINUE, str(FMU), unzipped, str(path), str(t), "300", str(H), json.dumps(TRACKED)],
        check=True,
        capture_output=True,
        text=True,
    )
    assert json.loads(out.stdout) == first, "DeSerialize in another process"

    fmu.freeFMUstate(state)
    fmu.freeFMUstate(restored)
    fmu.terminate()
    fmu.freeInstance()


def test_reset_and_run_again(md, unzipped, vrs):
    fmu = slave(md, unzipped, "reset")
    start(fmu, vrs, {"goal_x": 40.0, "goal_y": 0.0})
    first = advance(fmu, vrs, 0.0, 200)
    fmu.reset()
    # Reset forgets the goal that was set: back to the scenario's (40, 40).
    start(fmu, vrs)
    assert fmu.getReal([vrs["goal_x"], vrs["goal_y"]]) == [40.0, 40.0]
    again = advance(fmu, vrs, 0.0, 200)
    assert again != first
    fmu.reset()
    start(fmu, vrs, {"goal_x": 40.0, "goal_y": 0.0})
    assert advance(fmu, vrs, 0.0, 200) == first
    fmu.terminate()
    fmu.freeInstance()


def load_follower():
    spec = importlib.util.spec_from_file_location("follower", ROOT / "fmu" / "examples" / "follower.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("follower_start", [(-6.0, 4.0), (0.0, 0.0)])
def test_follower_example_chases_the_leader(follower_start):
    # (0, 0) is the leader's start: the follower's goal is its own start at initialization.
    r = load_follower().run(FMU, stop=150.0, h=H, follower_start=follower_start)
    for name, statuses in r["statuses"].items():
        assert len(statuses) == 1 + 1500
        assert set(statuses) == {0}, f"{name}: statuses {sorted(set(statuses))}; log {r['log'][-5:]}"
    t, lx, ly, fx, fy, gap, gx, gy = r["rows"][-1]
    assert math.hypot(lx - 40.0, ly - 40.0) <= 0.5 + 1e-9, "the leader arrives at (40, 40)"
    assert gap <= 2.0, f"the follower ended {gap} m from the leader"
    assert max(row[5] for row in r["rows"]) > 2.0, "the follower must have been behind at some point"
    assert r["arrived"]["leader"] and not any(r["collided"].values())
    retargets = [m for inst, _, _, m in r["log"] if inst == "follower" and "retargeted" in m]
    assert 100 < len(retargets) <= 1500, "at most one retarget per step"
    assert all(m.endswith(" m") and "retargeted to goal (" in m for m in retargets), retargets[:3]


def test_follower_as_an_ecos_system():
    # The same two boats and connections in the Ecos engine (ecospy; its wheel needs libtbb12).
    try:
        import ecospy  # noqa: F401
    except (ImportError, OSError) as e:
        if STRICT:
            pytest.fail(f"ecospy does not load: {e}")
        pytest.skip(f"ecospy does not load: {e}")
    r = load_follower().run_ecos(FMU, stop=150.0, h=H, follower_start=(-6.0, 4.0))
    assert r["time"] == pytest.approx(150.0, abs=1e-6)
    t, lx, ly, fx, fy, gap, gx, gy = r["rows"][-1]
    assert math.hypot(lx - 40.0, ly - 40.0) <= 0.5 + 1e-9
    assert gap <= 2.0, f"the follower ended {gap} m from the leader"
    assert max(row[5] for row in r["rows"]) > 2.0
    assert r["arrived"]["leader"] and not any(r["collided"].values())


def run_logged(**kwargs):
    lines = []

    def logger(_env, _instance, status, category, message):
        lines.append((status, category.decode(), message.decode()))

    r = simulate_fmu(str(FMU), fmi_type="CoSimulation", output_interval=H, debug_logging=True, logger=logger, **kwargs)
    return r, lines


def test_goal_at_the_start_initializes_arrived_and_holds_station():
    r, lines = run_logged(stop_time=10.0, start_values={"goal_x": 0.0, "goal_y": 0.0})
    assert r["arrived"].all(), "arrived from t = 0 on"
    assert np.abs(r["x"]).max() < 1e-6 and np.abs(r["y"]).max() < 1e-6
    assert all(status == 0 for status, _, _ in lines), lines
    assert any("the goal is the start" in m for _, _, m in lines), lines


def test_goal_inside_an_obstacle_then_moved_out_arrives():
    # Obstacle 0 is a sphere of radius 3.9 m around (20, 20); the goal leaves it at t = 10 s.
    signal = np.array(
        [(0.0, 20.0, 20.0), (10.0, 20.0, 20.0), (10.0, 40.0, 40.0), (120.0, 40.0, 40.0)],
        dtype=[("time", np.float64), ("goal_x", np.float64), ("goal_y", np.float64)],
    )
    r, lines = run_logged(stop_time=120.0, input=signal)
    before = r["time"] < 10.0 - 1e-9
    assert not r["arrived"][before].any()
    assert np.hypot(r["x"][before], r["y"][before]).max() < 1e-6, "holds at the start"
    warnings = [m for s, _, m in lines if s == 1]
    assert len(warnings) == 1 and "inside obstacle 0" in warnings[0], warnings
    assert r["arrived"][-1] and not r["collided"].any()
    assert math.hypot(r["x"][-1] - 40.0, r["y"][-1] - 40.0) <= 0.5 + 1e-9


def test_an_interpolated_goal_input_logs_one_line_per_change():
    # Linear interpolation between rows that differ by 1e-13 m gives 1-ulp changes of the goal
    # at most steps; two real changes of goal at t = 20 s and t = 50 s.
    e = 1e-13
    signal = np.array(
        [
            (0.0, 40.0, 40.0),
            (20.0, 40.0 + e, 40.0 - e),
            (20.0, 40.0, 0.0),
            (50.0, 40.0 - e, e),
            (50.0, 20.0, -10.0),
            (80.0, 20.0 + e, -10.0 + e),
        ],
        dtype=[("time", np.float64), ("goal_x", np.float64), ("goal_y", np.float64)],
    )
    r, lines = run_logged(stop_time=80.0, input=signal)
    retargets = [m for _, _, m in lines if "retargeted" in m]
    assert [m.split(": ", 1)[1] for m in retargets] == [
        "retargeted to goal (40.000, 0.000) m",
        "retargeted to goal (20.000, -10.000) m",
    ], retargets


# --- the binaries as shipped: exports, stripping, glibc baseline, win64 ---------------------

FMI2_FUNCTIONS = sorted(re.findall(r'"(fmi2\w+)"', (ROOT / "fmu" / "src" / "lib.rs").read_text()))
# .ci/test packages with `package-fmu --strict` and sets this: a missing binary or tool fails.
STRICT = os.environ.get("RESCUE_FMU_STRICT") == "1"


def shipped(unzipped, rel):
    path = Path(unzipped) / rel
    if not path.is_file():
        if STRICT:
            pytest.fail(f"{rel} is not in {FMU}")
        pytest.skip(f"{rel} is not in {FMU} (package-fmu skipped it)")
    return str(path)


def tool(*argv):
    if shutil.which(argv[0]) is None:
        if STRICT:
            pytest.fail(f"{argv[0]} not found")
        pytest.skip(f"{argv[0]} not found")
    return subprocess.run(argv, check=True, capture_output=True, text=True).stdout


def test_fmi2_function_list_is_the_standards_34():
    assert len(FMI2_FUNCTIONS) == 34 and "fmi2DoStep" in FMI2_FUNCTIONS


def test_linux64_binary_exports_only_the_fmi2_functions_and_is_stripped(unzipped):
    so = shipped(unzipped, "binaries/linux64/RescueBoat.so")
    defined = [line.split()[-1] for line in tool("nm", "-D", "--defined-only", so).splitlines() if line.strip()]
    assert sorted(defined) == FMI2_FUNCTIONS
    sections = tool("readelf", "-S", "--wide", so)
    assert ".symtab" not in sections and ".debug_" not in sections, "not stripped"


def test_linux64_binary_needs_glibc_2_17_at_most(unzipped):
    so = shipped(unzipped, "binaries/linux64/RescueBoat.so")
    versions = {tuple(int(p) for p in v.split(".")) for v in re.findall(r"GLIBC_(\d+(?:\.\d+)+)", tool("objdump", "-T", so))}
    assert versions, "no versioned glibc symbols: is this a glibc binary?"
    assert max(versions) <= (2, 17), f"needs GLIBC_{'.'.join(map(str, max(versions)))}"


def test_win64_binary_exports_only_the_fmi2_functions_and_needs_only_system_dlls(unzipped):
    dll = shipped(unzipped, "binaries/win64/RescueBoat.dll")
    dump = tool("x86_64-w64-mingw32-objdump", "-p", dll)
    assert "file format pei-x86-64" in dump
    table = dump.split("[Ordinal/Name Pointer] Table", 1)[1].split("\n\n", 1)[0]
    exported = re.findall(r"^\s*\[\s*\d+\]\s+(\S+)$", table, re.MULTILINE)
    assert sorted(exported) == FMI2_FUNCTIONS
    imports = {d.lower() for d in re.findall(r"DLL Name: (\S+)", dump)}
    system = {"kernel32.dll", "msvcrt.dll", "ntdll.dll", "userenv.dll", "ws2_32.dll", "bcryptprimitives.dll", "advapi32.dll"}
    extra = {d for d in imports if d not in system and not d.startswith("api-ms-win-")}
    assert not extra, f"needs DLLs a Windows machine lacks: {sorted(extra)}"
    assert ".debug_" not in tool("x86_64-w64-mingw32-objdump", "-h", dll), "not stripped"


def wine64():
    for w in ("wine64", "/usr/lib/wine/wine64"):
        if shutil.which(w):
            return shutil.which(w)
    return None


def test_win64_binary_flies_the_paper_scene_under_wine_as_linux64_does(unzipped, paper_run, tmp_path):
    dll = shipped(unzipped, "binaries/win64/RescueBoat.dll")
    wine = wine64()
    if wine is None:
        if STRICT:
            pytest.fail("wine64 not found (apt-get install wine64)")
        pytest.skip("wine64 not found")
    src = str(Path(__file__).with_name("fmu_win64_harness.c"))
    exe, stand_in = tmp_path / "harness.exe", tmp_path / "bcryptprimitives.dll"
    tool("x86_64-w64-mingw32-gcc", "-O2", "-Wall", "-Wextra", "-Werror", "-o", str(exe), src)
    tool("x86_64-w64-mingw32-gcc", "-O2", "-shared", "-DBCRYPTPRIMITIVES_STAND_IN", "-o", str(stand_in), src, "-ladvapi32")

    def windows(p):  # wine's drive Z: is the Unix root
        return "Z:" + str(p).replace("/", "\\")

    md = read_model_description(str(FMU))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    resources = "file:///Z:" + urllib.parse.quote(str(Path(unzipped) / "resources"))
    steps = round(120 / H)
    env = dict(os.environ, WINEPREFIX=str(ROOT / "target" / "wineprefix"), WINEDEBUG="-all")
    out = subprocess.run(
        [wine, str(exe), windows(dll), resources, md.guid, str(steps), str(H), str(vr["x"]), str(vr["y"]), str(vr["arrived"])]
        + FMI2_FUNCTIONS,
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    ).stdout
    assert "missing 0" in out, out
    final = [line.split()[1:] for line in out.splitlines() if line.startswith("final ")]
    assert final, f"the harness did not finish:\n{out}"
    x, y, arrived, worst, state_bytes = final[0]
    assert (int(arrived), int(worst)) == (1, 0), out
    assert int(state_bytes) > 1000
    dx, dy = float(x) - paper_run["x"][steps], float(y) - paper_run["y"][steps]
    assert paper_run["time"][steps] == pytest.approx(120.0)
    assert math.hypot(dx, dy) <= 1e-9, f"win64 under wine and linux64 end {math.hypot(dx, dy)} m apart"
