//! The FMU's moving-harbour inputs through its C ABI (RescueBoat.so loaded with libloading): a
//! master drives the person (`target_*`) and the traffic (`obstacle_k_*`) step by step, the
//! FMU re-plans around them; with nothing moving the FMU is the static closed loop, bit for
//! bit; bad values are errors naming the variable.
#![allow(unsafe_code)] // calling a C library is the point of these tests

use rescue_core::moving_run::{MovingRun, MovingRunConfig};
use rescue_core::scenario::Scenario;
use rescue_core::traffic::Traffic;
use rescue_core::vessel::VesselParams;
use rescue_tests::fmu::*;
use std::ffi::c_uint;

/// `obstacle_k_*` (k from 1) value references: x, y, vx, vy, radius, active.
fn obstacle_vrs(k: usize) -> [c_uint; 6] {
    ["x", "y", "vx", "vy", "radius", "active"].map(|f| vr(&format!("obstacle_{k}_{f}")))
}

const OUTPUTS: [&str; 8] = [
    "x",
    "y",
    "psi",
    "u",
    "thrust_1",
    "clearance",
    "distance_to_goal",
    "obstacle_clearance",
];

fn outputs(i: &Instance) -> Vec<f64> {
    let vrs: Vec<c_uint> = OUTPUTS.iter().map(|n| vr(n)).collect();
    let (s, v) = i.get_reals(&vrs);
    assert_eq!(s, OK, "{}", i.log.text());
    v
}

fn arrived(i: &Instance) -> bool {
    let (s, b) = i.get_booleans(&[vr("arrived"), vr("collided")]);
    assert_eq!(s, OK, "{}", i.log.text());
    assert!(!b[1], "collided: {}", i.log.text());
    b[0]
}

fn scenario_path(name: &str) -> std::path::PathBuf {
    workspace_root().join("scenarios").join(name)
}

/// An instance on `scenario` (a file of the repository), initialized; `before` runs in
/// initialization mode.
fn on_scenario(name: &str, before: impl Fn(&Instance)) -> Instance {
    let i = Instance::new();
    let path = scenario_path(name);
    assert_eq!(
        i.set_string(vr("scenario"), path.to_str().unwrap()),
        OK,
        "{}",
        i.log.text()
    );
    assert_eq!(i.setup(0.0, None), OK);
    assert_eq!(i.enter_init(), OK);
    before(&i);
    assert_eq!(i.exit_init(), OK, "{}", i.log.text());
    i
}

/// Feeds the scenario's traffic (as round hulls of its larger semi-axis) and person at FMU time
/// `t`, as a master computing them from the TOML would.
fn feed(i: &Instance, sc: &Scenario, traffic: &[Traffic], t: f64) {
    let mut reals = Vec::new();
    let mut flags = Vec::new();
    for (k, tr) in traffic.iter().enumerate() {
        let [x, y, vx, vy, radius, active] = obstacle_vrs(k + 1);
        let p = tr.position_at(t);
        let v = tr.velocity_at(t);
        let r = tr.hull.axes.x.max(tr.hull.axes.y);
        reals.extend([(x, p[0]), (y, p[1]), (vx, v[0]), (vy, v[1]), (radius, r)]);
        flags.push((active, true));
    }
    let current = sc.current_velocity();
    reals.extend([(vr("current_x"), current[0]), (vr("current_y"), current[1])]);
    if let Some(target) = &sc.target {
        let p = target.position_at(current, t);
        let d = target.drift(current);
        reals.extend([
            (vr("target_x"), p[0]),
            (vr("target_y"), p[1]),
            (vr("target_vx"), d[0]),
            (vr("target_vy"), d[1]),
        ]);
    }
    assert_eq!(i.set_reals(&reals), OK, "{}", i.log.text());
    assert_eq!(i.set_booleans(&flags), OK, "{}", i.log.text());
}

fn load(name: &str) -> (Scenario, Vec<Traffic>) {
    let path = scenario_path(name);
    let text = std::fs::read_to_string(&path).unwrap();
    let sc = Scenario::from_toml_str(&text, path.to_str().unwrap()).unwrap();
    let traffic = sc.traffic().unwrap();
    (sc, traffic)
}

#[test]
fn with_nothing_moving_the_fmu_is_the_static_closed_loop_bit_for_bit() {
    let h = 0.1;
    let run = |i: &Instance| {
        (0..600)
            .map(|k| {
                assert_eq!(i.step(k as f64 * h, h), OK, "{}", i.log.text());
                outputs(i)
            })
            .collect::<Vec<_>>()
    };
    let plain = {
        let i = Instance::new();
        i.initialize(None);
        run(&i)
    };
    // Every obstacle set but inactive, the person set at the goal and still.
    let i = Instance::new();
    assert_eq!(i.setup(0.0, None), OK);
    assert_eq!(i.enter_init(), OK);
    let goal = [i.real("goal_x"), i.real("goal_y")];
    for k in 1..=8 {
        let [x, y, vx, vy, radius, active] = obstacle_vrs(k);
        let r = k as f64;
        let set = [(x, 20.0 + r), (y, 20.0), (vx, -0.5), (vy, 0.3), (radius, r)];
        assert_eq!(i.set_reals(&set), OK);
        assert_eq!(i.set_booleans(&[(active, false)]), OK);
    }
    let person = [
        (vr("target_x"), goal[0]),
        (vr("target_y"), goal[1]),
        (vr("target_vx"), 0.0),
        (vr("target_vy"), 0.0),
    ];
    assert_eq!(i.set_reals(&person), OK);
    assert_eq!(i.exit_init(), OK, "{}", i.log.text());
    let fed = run(&i);
    assert_eq!(fed, plain);
    assert!(
        fed[599][6] < 0.5 * fed[0][6],
        "the boat is on its way to the goal"
    );
    assert!(fed.iter().all(|o| o[7] == 1e9), "no obstacle active");
}

/// Runs `name` in the FMU with the master feeding its traffic and person every `h` s; returns
/// (arrival time, least obstacle_clearance, least clearance, the boat's track).
fn fly(name: &str, h: f64, limit: f64) -> (Option<f64>, f64, f64, Vec<[f64; 2]>) {
    let (sc, traffic) = load(name);
    let i = on_scenario(name, |i| feed(i, &sc, &traffic, 0.0));
    let (mut vessel, mut fixed) = (f64::INFINITY, f64::INFINITY);
    let mut track = Vec::new();
    // Times as exact a multiple of the step as floating point allows (hundredths of a second).
    let cs = (h * 100.0).round() as u32;
    let mut t = 0.0;
    let mut k = 0u32;
    while t < limit {
        feed(&i, &sc, &traffic, t);
        assert_eq!(i.step(t, h), OK, "t = {t}: {}", i.log.text());
        k += 1;
        t = f64::from(k * cs) / 100.0;
        let o = outputs(&i);
        track.push([o[0], o[1]]);
        vessel = vessel.min(o[7]);
        fixed = fixed.min(o[5]);
        if arrived(&i) {
            return (Some(t), vessel, fixed, track);
        }
    }
    (None, vessel, fixed, track)
}

#[test]
fn the_shipped_moving_scenarios_driven_through_the_inputs_reach_the_person_keeping_d0() {
    for (name, limit) in [
        ("moving-head-on.toml", 150.0),
        ("moving-crossing-starboard.toml", 150.0),
        ("moving-harbour-mouth.toml", 150.0),
        ("moving-overtaking.toml", 300.0),
    ] {
        let (sc, _) = load(name);
        let d0 = sc.planner.d0;
        let (arrived, vessel, fixed, _) = fly(name, 0.2, limit);
        // The core's own run of the scenario (rescue simulate's), for comparison.
        let mut run =
            MovingRun::new(MovingRunConfig::new(sc.clone(), VesselParams::otter()).unwrap())
                .unwrap();
        let core = run.run(None).unwrap().clone();
        println!(
            "{name}: FMU arrived {arrived:?} s, least obstacle distance {vessel:.2} m, least \
             static clearance (sampled) {fixed:.3} m; core MovingRun arrived {} at {:.1} s, {:.2} m",
            core.arrived, core.time, core.vessel_clearance
        );
        let t = arrived.unwrap_or_else(|| panic!("{name}: the boat did not reach the person"));
        assert!(vessel >= d0, "{name}: {vessel} m from a vessel < D0");
        assert!(fixed >= d0, "{name}: {fixed} m from an obstacle < D0");
        assert!(
            t <= core.time + 10.0,
            "{name}: {t} s vs the core's {} s",
            core.time
        );
    }
}

#[test]
fn the_run_does_not_depend_on_the_communication_step_and_fmu_states_restore_it() {
    // Re-planning happens at the control-slot boundaries, whatever the master's step: 0.04 s and
    // 0.2 s steps (whole internal steps dt; the traffic fed at each) fly the same boat.
    let name = "moving-head-on.toml";
    let (_, _, _, fine) = fly(name, 0.04, 30.0);
    let (_, _, _, coarse) = fly(name, 0.2, 30.0);
    let every_fifth: Vec<_> = fine.iter().skip(4).step_by(5).copied().collect();
    assert_eq!(every_fifth.len(), coarse.len());
    for (k, (a, b)) in every_fifth.iter().zip(&coarse).enumerate() {
        assert!(
            (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9,
            "step {k}: {a:?} vs {b:?}"
        );
    }

    // An FMU state taken while re-planning around the traffic continues identically, restored
    // in the same instance and deserialized into a fresh one.
    let (sc, traffic) = load(name);
    let i = on_scenario(name, |i| feed(i, &sc, &traffic, 0.0));
    let h = 0.2;
    let go = |i: &Instance, from: u32, n: u32| {
        (from..from + n)
            .map(|k| {
                let t = f64::from(k) * h;
                feed(i, &sc, &traffic, t);
                assert_eq!(i.step(t, h), OK, "{}", i.log.text());
                outputs(i)
            })
            .collect::<Vec<_>>()
    };
    let _ = go(&i, 0, 100);
    let (s, mut st) = i.get_state();
    assert_eq!(s, OK);
    let bytes = i.serialize(&st).unwrap();
    let first = go(&i, 100, 150);
    assert!(first.iter().any(|o| o[7] < 20.0), "the vessel is near");
    assert_eq!(i.set_state(&st), OK);
    assert_eq!(go(&i, 100, 150), first, "Get/SetFMUstate");
    let j = Instance::new();
    let (s, mut st2) = j.deserialize(&bytes);
    assert_eq!(s, OK, "{}", j.log.text());
    assert_eq!(j.set_state(&st2), OK, "{}", j.log.text());
    let again = go(&j, 100, 150);
    for (a, b) in again.iter().zip(&first) {
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= 1e-6 * x.abs().max(1.0), "{a:?} vs {b:?}");
        }
    }
    assert_eq!(j.free_state(&mut st2), OK);
    assert_eq!(i.free_state(&mut st), OK);
}

#[test]
fn an_obstacle_switched_off_hands_back_to_the_static_loop_which_arrives() {
    let i = Instance::new();
    i.initialize(None);
    let [x, y, vx, vy, radius, active] = obstacle_vrs(3);
    // A vessel parked on the straight line to the goal, then gone.
    let parked = [(x, 15.0), (y, 15.0), (vx, 0.0), (vy, 0.0), (radius, 2.0)];
    assert_eq!(i.set_reals(&parked), OK);
    assert_eq!(i.set_booleans(&[(active, true)]), OK);
    let h = 0.1;
    let mut least = f64::INFINITY;
    for k in 0..200 {
        assert_eq!(i.step(f64::from(k) * h, h), OK, "{}", i.log.text());
        least = least.min(i.real("obstacle_clearance"));
    }
    assert!((0.5..1e9).contains(&least), "least {least} m");
    assert_eq!(i.set_booleans(&[(active, false)]), OK);
    let mut t = 20.0;
    while t < 200.0 && !arrived(&i) {
        assert_eq!(i.step(t, h), OK, "{}", i.log.text());
        t += h;
    }
    assert!(
        arrived(&i),
        "static loop after the obstacle left: not arrived by {t} s"
    );
    assert_eq!(i.real("obstacle_clearance"), 1e9);
}

#[test]
fn bad_obstacle_and_target_values_are_errors_naming_the_variable() {
    for (name, value, needles) in [
        (
            "obstacle_3_vx",
            f64::NAN,
            vec!["obstacle_3_vx", "not a finite number"],
        ),
        (
            "obstacle_8_radius",
            -1.0,
            vec!["obstacle_8_radius", "-1", "> 0"],
        ),
        ("obstacle_1_radius", 0.0, vec!["obstacle_1_radius", "> 0"]),
        (
            "target_vy",
            f64::INFINITY,
            vec!["target_vy", "not a finite number"],
        ),
        (
            "obstacle_5_y",
            f64::NEG_INFINITY,
            vec!["obstacle_5_y", "not a finite number"],
        ),
    ] {
        let i = Instance::new();
        i.initialize(None);
        assert_eq!(i.step(0.0, 0.1), OK);
        let before = i.real("x");
        let ok = vr("obstacle_2_x");
        assert_eq!(i.set_reals(&[(ok, 7.0), (vr(name), value)]), ERROR);
        let hit = i
            .log
            .lines()
            .iter()
            .any(|l| l.status == ERROR && needles.iter().all(|n| l.message.contains(n)));
        assert!(hit, "{name} = {value}: {}", i.log.text());
        // Nothing of the failed call was applied; the instance is terminated, still readable.
        assert_eq!(i.real("obstacle_2_x"), 0.0);
        assert_eq!(i.real("x"), before);
        assert_eq!(i.step(0.1, 0.1), ERROR);
        assert_eq!(i.reset(), OK);
    }
    // A Boolean variable through fmi2SetReal, a Real through fmi2SetBoolean: wrong types.
    let i = Instance::new();
    assert_eq!(i.set_reals(&[(vr("obstacle_4_active"), 1.0)]), ERROR);
    let i = Instance::new();
    assert_eq!(i.set_booleans(&[(vr("obstacle_4_x"), true)]), ERROR);
}
