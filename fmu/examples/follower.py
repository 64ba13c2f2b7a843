"""Two RescueBoat instances in one co-simulation: a leader and a follower that chases it.

The leader flies the FMU's default scenario (the paper's scene, from (0, 0) to the goal
(40, 40)). The follower starts elsewhere (parameters x0, y0) and its inputs goal_x/goal_y are
connected to the leader's outputs x/y, as a co-simulation master (fmpy here, or Ecos, or an SSP
tool) connects them: at every communication point the master reads the leader's position and
sets it as the follower's goal, then steps both boats (Jacobi: both steps from the same time).

During initialization the follower's goal is the leader's start. The FMU takes any goal: a goal
at the boat is "hold station" (arrived), a goal inside an obstacle is "hold until it is moved
out" (fmi2Warning with a log line). Goal changes below 1 mm are not retargets, so the follower
is told about each real move of the leader only.

    pip install fmpy
    cargo run --release -p rescue-fmu --bin package-fmu
    python fmu/examples/follower.py [--fmu target/fmu/RescueBoat.fmu] [--stop 150] [--step 0.1]
                                    [--start X,Y] [--csv follower.csv] [--engine fmpy|ecos]

With `--engine ecos` the same system runs in the Ecos co-simulation engine (`pip install
ecospy`; its wheel needs libtbb.so.12, Debian's libtbb12): two models, two real connections
(leader::x -> follower::goal_x, leader::y -> follower::goal_y) and a parameter set for the
follower's start, which is what an SSP file of this system says.

It prints one line every 10 s and a summary; the exit status is 0 when every call returned
fmi2OK or fmi2Warning and the follower ended within 2 m of the leader, 1 otherwise.
"""

import argparse
import csv
import math
import sys
from ctypes import byref
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.logging import addLoggerProxy
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2True

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_FMU = ROOT / "target" / "fmu" / "RescueBoat.fmu"
STATUS = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]


def _logger(lines):
    def log(_env, instance, status, category, message):
        lines.append((instance.decode(), status, category.decode(), message.decode()))

    return fmi2CallbackLoggerTYPE(log)


def run(fmu_path=DEFAULT_FMU, stop=150.0, h=0.1, follower_start=(-6.0, 4.0), log_events=True, progress=None):
    """Runs leader and follower for `stop` s with communication step `h`.

    Returns a dict: `rows` (t, leader x y, follower x y, gap, follower goal x y) after every
    step, `statuses` (every fmi2DoStep/ExitInitializationMode status, by instance), `log`
    ((instance, status, category, message) the FMUs logged), `arrived` and `collided` per boat
    at the end.
    """
    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(fmu_path))
    lines = []
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _logger(lines)
    callbacks.allocateMemory = defaultCallbacks.allocateMemory
    callbacks.freeMemory = defaultCallbacks.freeMemory
    # fmi2CallbackLogger is variadic: fmpy's proxy formats the message before calling `log`.
    addLoggerProxy(byref(callbacks))

    def boat(name):
        f = FMU2Slave(
            guid=md.guid,
            unzipDirectory=unzipped,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        f.instantiate(callbacks=callbacks, loggingOn=log_events)
        f.setupExperiment(startTime=0.0)
        return f

    statuses = {"leader": [], "follower": []}
    leader, follower = boat("leader"), boat("follower")
    follower.setReal([vr["x0"], vr["y0"]], list(follower_start))
    xy = [vr["x"], vr["y"]]
    goal = [vr["goal_x"], vr["goal_y"]]
    for f in (leader, follower):
        f.enterInitializationMode()
    # The connection leader.{x,y} -> follower.{goal_x,goal_y}, already in initialization.
    follower.setReal(goal, leader.getReal(xy))
    for name, f in (("leader", leader), ("follower", follower)):
        statuses[name].append(f.fmi2ExitInitializationMode(f.component))

    rows = []
    n = int(round(stop / h))
    for k in range(n):
        t = k * h
        follower.setReal(goal, leader.getReal(xy))
        for name, f in (("leader", leader), ("follower", follower)):
            statuses[name].append(f.fmi2DoStep(f.component, t, h, fmi2True))
        (lx, ly), (fx, fy) = leader.getReal(xy), follower.getReal(xy)
        gx, gy = follower.getReal(goal)
        rows.append((t + h, lx, ly, fx, fy, math.hypot(lx - fx, ly - fy), gx, gy))
        if progress and (k + 1) % int(round(10.0 / h)) == 0:
            progress(rows[-1])

    flags = [vr["arrived"], vr["collided"]]
    (la, lc), (fa, fc) = leader.getBoolean(flags), follower.getBoolean(flags)
    for f in (leader, follower):
        f.terminate()
        f.freeInstance()
    return {
        "rows": rows,
        "statuses": statuses,
        "log": lines,
        "arrived": {"leader": la, "follower": fa},
        "collided": {"leader": lc, "follower": fc},
    }


def run_ecos(fmu_path=DEFAULT_FMU, stop=150.0, h=0.1, follower_start=(-6.0, 4.0), progress=None):
    """The same system in Ecos (ecospy). Returns `rows` as [`run`], the end `time`, and the
    `arrived`/`collided` flags; Ecos raises on an FMU error."""
    from ecospy import EcosSimulation, EcosSimulationStructure

    structure = EcosSimulationStructure()
    for name in ("leader", "follower"):
        structure.add_model(name, str(fmu_path))
    for a in ("x", "y"):
        structure.make_real_connection(f"leader::{a}", f"follower::goal_{a}")
    structure.add_parameter_set("start", {"follower::x0": follower_start[0], "follower::y0": follower_start[1]})
    sim = EcosSimulation(structure=structure, step_size=h)
    sim.init(parameter_set="start")
    rows = []
    for k in range(int(round(stop / h))):
        t = sim.step(1)
        lx, ly = sim.get_real("leader::x"), sim.get_real("leader::y")
        fx, fy = sim.get_real("follower::x"), sim.get_real("follower::y")
        gx, gy = sim.get_real("follower::goal_x"), sim.get_real("follower::goal_y")
        rows.append((t, lx, ly, fx, fy, math.hypot(lx - fx, ly - fy), gx, gy))
        if progress and (k + 1) % int(round(10.0 / h)) == 0:
            progress(rows[-1])
    flags = {b: {n: sim.get_bool(f"{n}::{b}") for n in ("leader", "follower")} for b in ("arrived", "collided")}
    time = sim.get_time()
    sim.terminate()
    return {"rows": rows, "time": time, **flags}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--fmu", default=str(DEFAULT_FMU))
    p.add_argument("--stop", type=float, default=150.0, help="stop time, s")
    p.add_argument("--step", type=float, default=0.1, help="communication step, s")
    p.add_argument("--start", default="-6,4", help="the follower's start X,Y (NED, m)")
    p.add_argument("--csv", help="write t, leader and follower positions, gap and goal here")
    p.add_argument("--engine", choices=["fmpy", "ecos"], default="fmpy", help="the co-simulation master")
    a = p.parse_args()
    start = tuple(float(v) for v in a.start.split(","))

    def progress(row):
        t, lx, ly, fx, fy, gap, *_ = row
        print(f"t = {t:6.1f} s  leader ({lx:6.2f}, {ly:6.2f})  follower ({fx:6.2f}, {fy:6.2f})  gap {gap:5.2f} m")

    if a.engine == "ecos":
        r = run_ecos(a.fmu, a.stop, a.step, start, progress=progress)
    else:
        r = run(a.fmu, a.stop, a.step, start, progress=progress)
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t", "leader_x", "leader_y", "follower_x", "follower_y", "gap", "goal_x", "goal_y"])
            w.writerows(r["rows"])
    gap = r["rows"][-1][5]
    if a.engine == "ecos":
        print(f"ecos: t = {r['time']:.3f} s; arrived {r['arrived']}, collided {r['collided']}; final gap {gap:.3f} m")
        return 0 if gap <= 2.0 else 1
    worst = {name: max(s) for name, s in r["statuses"].items()}
    retargets = sum(1 for inst, _, _, m in r["log"] if inst == "follower" and "retargeted" in m)
    for inst, status, _, message in r["log"]:
        if status >= 1:
            print(f"[{inst} {STATUS[status]}] {message}", file=sys.stderr)
    print(
        f"worst status: leader {STATUS[worst['leader']]}, follower {STATUS[worst['follower']]}; "
        f"leader arrived {r['arrived']['leader']}, collided {r['collided']}; "
        f"final gap {gap:.3f} m; follower retargets {retargets} in {len(r['rows'])} steps"
    )
    ok = max(worst.values()) <= 1 and gap <= 2.0
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
