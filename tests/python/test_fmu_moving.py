"""RescueBoat.fmu in a moving harbour driven by fmpy: the master moves the traffic and the person.

For each shipped moving scenario, Python reads the TOML, computes where every [[traffic]]
vessel and the [target] person are at each communication point (constant velocity or the
looping waypoints, the person drifting with [current] plus leeway), and feeds them to the FMU
through its inputs (target_*, obstacle_k_*), step by step. From the FMU's outputs and the
traffic it fed, Python checks that the boat reaches the person within the goal tolerance of
where the person is, and that no sample and no step between samples comes within D0 of a
vessel's hull or of a static obstacle.

The FMU is at $RESCUE_FMU (default target/fmu/RescueBoat.fmu, made by
`cargo run --release -p rescue-fmu --bin package-fmu`).
"""

import math
import tomllib

import pytest
from fmpy import simulate_fmu
from fmpy.fmi2 import FMU2Slave

from conftest import FMU, ROOT

K = 8  # moving obstacles the FMU takes
TICKS = 50  # communication points are whole 1/50 s (the FMU's dt = 0.02 s)
FIELDS = ["x", "y", "vx", "vy", "radius", "active"]


class Vessel:
    """A [[traffic]] entry moving as the scenario says (the core's traffic::Traffic)."""

    def __init__(self, entry):
        self.c0 = (entry["center"][0], entry["center"][1])
        self.axes = entry["axes"]
        # The FMU's obstacles are round: the circle of the larger semi-axis holds the hull's
        # waterline (an ellipse here), so D0 from the circle is D0 from the hull at least.
        self.radius = max(self.axes[0], self.axes[1])
        if "velocity" in entry:
            self.v = tuple(entry["velocity"])
            self.loop = None
        else:
            pts = [self.c0] + [tuple(w) for w in entry["waypoints"]]
            self.loop = (pts, entry["speed"])

    def at(self, t):
        """(x, y, vx, vy) at time t."""
        if self.loop is None:
            return (self.c0[0] + self.v[0] * t, self.c0[1] + self.v[1] * t, *self.v)
        pts, speed = self.loop
        legs = [(pts[k], pts[(k + 1) % len(pts)]) for k in range(len(pts))]
        total = sum(math.dist(a, b) for a, b in legs)
        s = (speed * t) % total
        for a, b in legs:
            length = math.dist(a, b)
            if s <= length and length > 0:
                f = s / length
                u = ((b[0] - a[0]) / length * speed, (b[1] - a[1]) / length * speed)
                return (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), *u)
            s -= length
        return (*pts[0], 0.0, 0.0)


def load(name):
    sc = tomllib.loads((ROOT / "scenarios" / name).read_text())
    current = tuple(sc.get("current", {}).get("velocity", [0.0, 0.0]))
    if "target" in sc:
        p0 = tuple(sc["target"]["position"])
        lee = tuple(sc["target"].get("leeway", [0.0, 0.0]))
        drift = (current[0] + lee[0], current[1] + lee[1])
    else:
        # No person: the goal, as a person at rest there.
        p0, drift = (sc["goal"][0], sc["goal"][1]), (0.0, 0.0)
    vessels = [Vessel(e) for e in sc.get("traffic", [])]
    assert 0 < len(vessels) <= K
    return sc, current, p0, drift, vessels


def fly(md, unzipped, vrs, name, limit):
    sc, current, p0, drift, vessels = load(name)
    d0 = sc["planner"]["d0"]
    tolerance = sc["planner"]["goal_tolerance"]
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipped,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    fmu.instantiate()
    refs = [vrs[f"obstacle_{k + 1}_{f}"] for k in range(len(vessels)) for f in FIELDS[:5]]
    refs += [vrs[n] for n in ["target_x", "target_y", "target_vx", "target_vy"]]
    refs += [vrs["current_x"], vrs["current_y"]]
    active = [vrs[f"obstacle_{k + 1}_active"] for k in range(len(vessels))]
    outs = [vrs[n] for n in ["x", "y", "u", "v", "clearance", "obstacle_clearance"]]
    flags = [vrs["arrived"], vrs["collided"]]

    def feed(t):
        values = []
        for v in vessels:
            values += [*v.at(t), v.radius]
        values += [p0[0] + drift[0] * t, p0[1] + drift[1] * t, *drift, *current]
        fmu.setReal(refs, values)

    def gaps(t, x, y):
        """Distance from the boat at (x, y) to each vessel's (circle) hull at time t."""
        return [math.hypot(x - v.at(t)[0], y - v.at(t)[1]) - v.radius for v in vessels]

    fmu.setString([vrs["scenario"]], [str(ROOT / "scenarios" / name)])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    feed(0.0)
    fmu.setBoolean(active, [True] * len(vessels))
    fmu.exitInitializationMode()

    x, y, u, v, c, oc = fmu.getReal(outs)
    prev = (0.0, x, y, c, gaps(0.0, x, y))
    worst = {"vessel": min(prev[4]), "vessel_fmu": math.inf, "static": c, "steps": 0}
    n, arrived_at = 0, None
    while n < limit * TICKS:
        t = n / TICKS
        # Fine steps (one dt) near anything, else 0.1 s.
        near = min(prev[3], min(prev[4])) < d0 + 2.0
        m = 1 if near else 5
        feed(t)
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=m / TICKS)
        n += m
        t1 = n / TICKS
        x, y, u, v, c, oc = fmu.getReal(outs)
        arrived, collided = fmu.getBoolean(flags)
        g = gaps(t1, x, y)
        # Between the samples: the distance is 1-Lipschitz in the relative position, which
        # moves at most |boat step| + |vessel step| (straight tracks) in between.
        boat = math.hypot(x - prev[1], y - prev[2])
        for k, vessel in enumerate(vessels):
            a, b = vessel.at(prev[0]), vessel.at(t1)
            rel = boat + math.hypot(b[0] - a[0], b[1] - a[1])
            worst["vessel"] = min(worst["vessel"], g[k], 0.5 * (prev[4][k] + g[k] - rel))
        worst["static"] = min(worst["static"], c, 0.5 * (prev[3] + c - boat))
        worst["vessel_fmu"] = min(worst["vessel_fmu"], oc)
        worst["steps"] += 1
        assert not collided, f"{name}: contact at t = {t1} s"
        if arrived:
            person = (p0[0] + drift[0] * t1, p0[1] + drift[1] * t1)
            miss = math.hypot(x - person[0], y - person[1])
            assert miss <= tolerance + 1e-9, f"{name}: arrived {miss} m from the person"
            arrived_at = t1
            break
        prev = (t1, x, y, c, g)
    fmu.terminate()
    fmu.freeInstance()
    return arrived_at, d0, worst


@pytest.mark.parametrize(
    "name,limit",
    [
        ("moving-head-on.toml", 150),
        ("moving-crossing-starboard.toml", 150),
        ("moving-overtaking.toml", 300),
        ("moving-harbour-mouth.toml", 150),
    ],
)
def test_fmpy_drives_the_traffic_and_the_boat_reaches_the_person_keeping_d0(
    md, unzipped, vrs, name, limit
):
    arrived_at, d0, worst = fly(md, unzipped, vrs, name, limit)
    print(
        f"{name}: reached the person at {arrived_at} s in {worst['steps']} steps; least distance "
        f"to a vessel {worst['vessel']:.3f} m (the FMU's space-time measure "
        f"{worst['vessel_fmu']:.3f} m), to a static obstacle {worst['static']:.3f} m"
    )
    assert arrived_at is not None, f"{name}: the boat did not reach the person in {limit} s"
    assert worst["vessel"] >= d0, f"{name}: {worst['vessel']} m from a vessel < D0 = {d0}"
    assert worst["vessel_fmu"] >= d0, f"{name}: FMU measured {worst['vessel_fmu']} m < D0"
    assert worst["static"] >= d0, f"{name}: {worst['static']} m from an obstacle < D0 = {d0}"


def test_bad_obstacle_values_are_errors_naming_the_variable():
    """A negative radius and a NaN velocity through fmpy: fmi2Error (fmpy raises) and the FMU's
    logger names the variable and the value."""
    for name, value, needles in [
        ("obstacle_4_radius", -2.0, ["obstacle_4_radius", "-2", "> 0"]),
        ("obstacle_7_vx", float("nan"), ["obstacle_7_vx", "NaN", "not a finite number"]),
    ]:
        lines = []

        def logger(_env, _instance, status, _category, message):
            lines.append((status, message.decode()))

        with pytest.raises(Exception):
            simulate_fmu(
                str(FMU),
                fmi_type="CoSimulation",
                stop_time=1.0,
                start_values={name: value},
                debug_logging=True,
                logger=logger,
            )
        errors = [m for status, m in lines if status == 3]  # fmi2Error
        assert any(all(n in m for n in needles) for m in errors), (name, lines)
