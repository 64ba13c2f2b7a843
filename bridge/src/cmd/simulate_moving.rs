//! `rescue simulate` on a moving harbour: a scenario with `[current]`, `[target]` or
//! `[[traffic]]` is flown by [`rescue_core::moving_run::MovingRun`] (re-planned every control
//! slot among the moving vessels, towards the intercept point with the drifting person).
//!
//! Files in `--out` (replaced as a whole when the run completes):
//! - `trajectory.csv`: one row per control slot `ΔT`: `t, x, y, psi, u, v, r, clearance`
//!   (as for a static scene), `vessel_clearance` (m, to the nearest vessel's hull now),
//!   `target_x, target_y` (the person, m; empty without one) and `vessel_<k>_x, vessel_<k>_y`
//!   for every traffic vessel (centres, m);
//! - `thrust.csv`: one row per slot `ΔT` (the controller's decisions), as for a static scene:
//!   `t`, `T_d` (`Td_X` N, `Td_Y` N, `Td_N` N·m), `tau_cont_<thruster>` and `tau_fit_<thruster>`
//!   (N);
//! - `summary.json`: reached, contact (with an obstacle, with a vessel), time, least static
//!   clearance, least distance to a vessel's hull (space-time), safety interventions;
//! - `trajectory.svg`: obstacles, the boat's track, the person's and each vessel's tracks with
//!   time marks every 10 s;
//! - `trajectory.html`: the run animated with a time slider (one file, no network: the data
//!   and the drawing code are inline).
//!
//! `--dt` does not apply: the run advances one control slot at a time (each slot re-plans).
//! The switching-law files of a static scene are not written for a moving one.

use std::fmt::Write as _;
use std::process::ExitCode;

use rescue_core::moving::MovingConfig;
use rescue_core::moving_run::{Aim, MovingRun, MovingRunConfig};
use rescue_core::sim::SimConfig;
use rescue_core::traffic::Vec2;
use rescue_core::Vec3;
use serde::Serialize;

use super::simulate::Args;
use crate::output::OutputDir;
use crate::plot::{self, Marker, Track};

/// Whether a scenario needs the moving harbour (a current, a person or traffic).
pub fn is_moving(s: &rescue_core::scenario::Scenario) -> bool {
    s.current.is_some() || s.target.is_some() || !s.traffic.is_empty()
}

/// One row of `trajectory.csv`.
#[derive(Debug, Clone, Serialize)]
struct Row {
    t: f64,
    eta: [f64; 3],
    nu: [f64; 3],
    clearance: f64,
    vessel_clearance: f64,
    target: Option<Vec2>,
    vessels: Vec<Vec2>,
}

#[derive(Debug, Serialize)]
struct Summary {
    reached: bool,
    collided: bool,
    vessel_contact: bool,
    time_s: f64,
    min_clearance: f64,
    min_vessel_distance: f64,
    safety_interventions: u64,
    backbone_plans: u64,
    blocked_replans: u64,
    aim: &'static str,
    slot_s: f64,
    vessel: String,
}

fn row(run: &MovingRun) -> Row {
    let s = run.status();
    let p = [s.sim.state.eta[0], s.sim.state.eta[1]];
    let vessel_clearance = run
        .traffic()
        .iter()
        .filter_map(|v| v.waterline_at(s.time))
        .map(|w| rescue_core::distance::shortest_distance_2d(&w, p, None).distance)
        .fold(f64::INFINITY, f64::min);
    Row {
        t: s.time,
        eta: s.sim.state.eta,
        nu: s.sim.state.nu,
        clearance: s.sim.clearance,
        vessel_clearance,
        target: s.target,
        vessels: s.vessels.clone(),
    }
}

/// Flies the moving harbour of `cfg` and writes its files; the exit code as for a static scene.
pub fn run(args: &Args, mut cfg: SimConfig) -> ExitCode {
    if args.time_limit.is_none() {
        // A drifting person may lead the boat well past the straight distance.
        cfg.time_limit *= 2.0;
    }
    let limit = cfg.time_limit;
    let slot = cfg.fitting.slot;
    let vessel = cfg.vessel.name.clone();
    let labels = super::simulate::thruster_labels(&cfg.vessel);
    let mc = MovingRunConfig {
        sim: cfg,
        moving: MovingConfig::default(),
        aim: Aim::Intercept,
        frozen: false,
    };
    let mut run = match MovingRun::new(mc) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("rescue simulate: {}: {e}", args.scenario.display());
            return ExitCode::from(super::EXIT_BAD_INPUT);
        }
    };
    let mut rows = vec![row(&run)];
    let mut slots = Vec::new();
    while !run.done() && run.sim().time() < limit - 1e-9 {
        if let Err(e) = run.step_slot_logged(|_, _| {}, Some(&mut slots)) {
            eprintln!("rescue simulate: {}: {e}", args.scenario.display());
            return ExitCode::from(super::EXIT_BAD_INPUT);
        }
        rows.push(row(&run));
    }
    let s = run.status().clone();
    let summary = Summary {
        reached: s.arrived,
        collided: s.collided && !s.vessel_contact,
        vessel_contact: s.vessel_contact,
        time_s: s.time,
        min_clearance: s.static_clearance,
        min_vessel_distance: s.vessel_clearance,
        safety_interventions: s.sim.safety_interventions,
        backbone_plans: s.backbones,
        blocked_replans: s.blocked,
        aim: "intercept",
        slot_s: slot,
        vessel,
    };
    let result = OutputDir::create(&args.out)
        .map_err(|e| format!("{}: {e}", args.out.display()))
        .and_then(|out| {
            write_files(&out, &run, &rows, &summary)?;
            out.write("thrust.csv", super::simulate::thrust_csv(&labels, &slots))
                .map_err(|e| format!("{}: {e}", out.path().display()))?;
            out.commit()
                .map_err(|e| format!("{}: {e}", args.out.display()))
        });
    match result {
        Ok(dir) => {
            println!(
                "{}: {} in {:.1} s (moving harbour, re-planned every {slot} s, intercept), min clearance {:.3} m, least distance to a vessel {:.2} m, {} safety interventions, {} backbone plans",
                args.scenario.display(),
                if s.arrived { "reached the person" } else { "NOT reached" },
                s.time,
                s.static_clearance,
                s.vessel_clearance,
                s.sim.safety_interventions,
                s.backbones,
            );
            if s.vessel_contact {
                println!("the boat touched a vessel: not reached");
            } else if s.collided {
                println!("the boat touched an obstacle and rests there: not reached");
            }
            super::wrote(
                &mut std::io::stdout(),
                &dir,
                "trajectory.csv, thrust.csv, summary.json, trajectory.svg, trajectory.html",
                s.arrived && !s.collided && !s.vessel_contact,
            )
        }
        Err(e) => {
            eprintln!("rescue simulate: {e}");
            ExitCode::from(super::EXIT_BAD_INPUT)
        }
    }
}

fn write_files(
    out: &OutputDir,
    run: &MovingRun,
    rows: &[Row],
    summary: &Summary,
) -> Result<(), String> {
    let io = |e: std::io::Error| format!("{}: {e}", out.path().display());
    let n = run.traffic().len();
    let mut csv = String::from("t,x,y,psi,u,v,r,clearance,vessel_clearance,target_x,target_y");
    for k in 0..n {
        let _ = write!(csv, ",vessel_{k}_x,vessel_{k}_y");
    }
    csv.push('\n');
    for r in rows {
        let _ = write!(
            csv,
            "{},{},{},{},{},{},{},{},{}",
            r.t,
            r.eta[0],
            r.eta[1],
            r.eta[2],
            r.nu[0],
            r.nu[1],
            r.nu[2],
            r.clearance,
            r.vessel_clearance
        );
        match r.target {
            Some(p) => {
                let _ = write!(csv, ",{},{}", p[0], p[1]);
            }
            None => csv.push_str(",,"),
        }
        for v in &r.vessels {
            let _ = write!(csv, ",{},{}", v[0], v[1]);
        }
        csv.push('\n');
    }
    out.write("trajectory.csv", csv).map_err(io)?;
    out.write(
        "summary.json",
        serde_json::to_string_pretty(summary).map_err(|e| e.to_string())?,
    )
    .map_err(io)?;
    out.write("trajectory.svg", svg(run, rows)?).map_err(io)?;
    out.write("trajectory.html", html(run, rows)?).map_err(io)?;
    Ok(())
}

fn v3(p: Vec2) -> Vec3 {
    Vec3::new(p[0], p[1], 0.0)
}

/// The top view with every track and time marks every 10 s.
fn svg(run: &MovingRun, rows: &[Row]) -> Result<String, String> {
    let scenario = &run.sim().config().scenario;
    let boat: Vec<Vec3> = rows
        .iter()
        .map(|r| Vec3::new(r.eta[0], r.eta[1], 0.0))
        .collect();
    let person: Vec<Vec3> = rows.iter().filter_map(|r| r.target.map(v3)).collect();
    let vessels: Vec<Vec<Vec3>> = (0..run.traffic().len())
        .map(|k| rows.iter().map(|r| v3(r.vessels[k])).collect())
        .collect();
    let labels: Vec<String> = run
        .traffic()
        .iter()
        .enumerate()
        .map(|(k, _)| {
            let name = scenario
                .traffic
                .get(k)
                .map_or("vessel", |t| t.shape.as_str());
            format!("vessel {k} ({name})")
        })
        .collect();
    let mut tracks = vec![Track {
        label: "boat",
        points: &boat,
        color: plot::COLORS[0],
        width: 2,
    }];
    if !person.is_empty() {
        tracks.push(Track {
            label: "person",
            points: &person,
            color: plot::COLORS[1],
            width: 2,
        });
    }
    for (k, v) in vessels.iter().enumerate() {
        tracks.push(Track {
            label: &labels[k],
            points: v,
            color: plot::COLORS[2 + k % 4],
            width: 2,
        });
    }
    // Time marks every 10 s on each track.
    let step = (10.0 / run.sim().config().fitting.slot).round().max(1.0) as usize;
    let mut marks: Vec<(String, Vec3, Rgb)> = Vec::new();
    for r in rows.iter().step_by(step) {
        let label = format!("{:.0} s", r.t);
        marks.push((
            label.clone(),
            Vec3::new(r.eta[0], r.eta[1], 0.0),
            plot::COLORS[0],
        ));
        if let Some(p) = r.target {
            marks.push((label.clone(), v3(p), plot::COLORS[1]));
        }
        for (k, v) in r.vessels.iter().enumerate() {
            marks.push((label.clone(), v3(*v), plot::COLORS[2 + k % 4]));
        }
    }
    let markers: Vec<Marker> = marks
        .iter()
        .map(|(l, p, c)| Marker {
            label: l,
            at: *p,
            color: *c,
        })
        .collect();
    let title = format!(
        "{}: moving harbour, marks every 10 s",
        if scenario.name.is_empty() {
            "run"
        } else {
            &scenario.name
        }
    );
    plot::top_view(&title, &scenario.superquadrics(), &tracks, &markers)
}

type Rgb = plotters::style::RGBColor;

#[derive(Serialize)]
struct HtmlData<'a> {
    title: &'a str,
    obstacles: Vec<Vec<[f64; 2]>>,
    vessel_outlines: Vec<Vec<[f64; 2]>>,
    rows: &'a [Row],
}

/// One HTML file, no network: the data as JSON and a small script drawing the scene on an SVG
/// element at the time the slider selects (with a play button).
fn html(run: &MovingRun, rows: &[Row]) -> Result<String, String> {
    let scenario = &run.sim().config().scenario;
    let obstacles = scenario
        .superquadrics()
        .iter()
        .filter_map(|q| q.cross_section(0.0))
        .map(|w| w.outline(90))
        .collect();
    // Each vessel's waterline outline relative to its centre.
    let vessel_outlines = run
        .traffic()
        .iter()
        .map(|v| {
            v.waterline_at(0.0).map_or(Vec::new(), |w| {
                w.outline(48)
                    .iter()
                    .map(|p| [p[0] - w.center[0], p[1] - w.center[1]])
                    .collect()
            })
        })
        .collect();
    let title = if scenario.name.is_empty() {
        "moving harbour".to_string()
    } else {
        scenario
            .name
            .replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
    };
    let data = HtmlData {
        title: &title,
        obstacles,
        vessel_outlines,
        rows,
    };
    // serde_json writes non-finite numbers as null, which the script treats as absent.
    let json = serde_json::to_string(&data).map_err(|e| e.to_string())?;
    let json = json.replace("</", "<\\/");
    Ok(format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>body{{font-family:sans-serif;margin:12px}}svg{{border:1px solid #ccc;background:#fff}}
#info{{font-family:monospace;margin:6px 0}}</style></head>
<body><h3>{title}: north up, east right</h3>
<div><button id="play">play</button> <input id="slider" type="range" min="0" value="0" style="width:600px"> <span id="time"></span></div>
<div id="info"></div>
<svg id="view" width="760" height="760" viewBox="0 0 760 760"></svg>
<script>
const D = {json};
const svg = document.getElementById('view'), slider = document.getElementById('slider');
const NS = 'http://www.w3.org/2000/svg';
slider.max = D.rows.length - 1;
// Bounds over obstacles and every track; equal scale, north (x) up, east (y) right.
let lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
const grow = (p) => {{ if (!p) return; for (let i = 0; i < 2; i++) {{ if (p[i] === null) return; lo[i] = Math.min(lo[i], p[i]); hi[i] = Math.max(hi[i], p[i]); }} }};
D.obstacles.forEach(o => o.forEach(grow));
D.rows.forEach(r => {{ grow([r.eta[0], r.eta[1]]); grow(r.target); r.vessels.forEach(grow); }});
const span = Math.max(hi[0] - lo[0], hi[1] - lo[1]) + 8, cx = (lo[0] + hi[0]) / 2, cy = (lo[1] + hi[1]) / 2;
const px = (p) => [380 + (p[1] - cy) / span * 720, 380 - (p[0] - cx) / span * 720];
const el = (tag, attrs) => {{ const e = document.createElementNS(NS, tag); for (const k in attrs) e.setAttribute(k, attrs[k]); svg.appendChild(e); return e; }};
const poly = (pts) => pts.map(p => px(p).join(',')).join(' ');
const colors = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#17becf'];
D.obstacles.forEach(o => el('polygon', {{points: poly(o), fill: '#bbb', stroke: '#000'}}));
// Whole tracks, faint.
el('polyline', {{points: poly(D.rows.map(r => [r.eta[0], r.eta[1]])), fill: 'none', stroke: colors[0], 'stroke-opacity': 0.3}});
const tp = D.rows.filter(r => r.target).map(r => r.target);
if (tp.length) el('polyline', {{points: poly(tp), fill: 'none', stroke: colors[1], 'stroke-opacity': 0.3}});
D.vessel_outlines.forEach((_, k) => el('polyline', {{points: poly(D.rows.map(r => r.vessels[k])), fill: 'none', stroke: colors[2 + k % 4], 'stroke-opacity': 0.3}}));
// Moving parts.
const trail = el('polyline', {{fill: 'none', stroke: colors[0], 'stroke-width': 2}});
const hulls = D.vessel_outlines.map((_, k) => el('polygon', {{fill: colors[2 + k % 4], 'fill-opacity': 0.5, stroke: colors[2 + k % 4]}}));
const person = el('circle', {{r: 5, fill: colors[1]}});
const boat = el('polygon', {{fill: colors[0]}});
function show(i) {{
  const r = D.rows[i];
  trail.setAttribute('points', poly(D.rows.slice(0, i + 1).map(q => [q.eta[0], q.eta[1]])));
  hulls.forEach((h, k) => h.setAttribute('points', poly(D.vessel_outlines[k].map(p => [p[0] + r.vessels[k][0], p[1] + r.vessels[k][1]]))));
  if (r.target) {{ const q = px(r.target); person.setAttribute('cx', q[0]); person.setAttribute('cy', q[1]); }} else person.setAttribute('r', 0);
  const c = Math.cos(r.eta[2]), s = Math.sin(r.eta[2]), L = 1.2, W = 0.5;
  const hullPts = [[L, 0], [-L, W], [-L, -W]].map(p => [r.eta[0] + c * p[0] - s * p[1], r.eta[1] + s * p[0] + c * p[1]]);
  boat.setAttribute('points', poly(hullPts));
  document.getElementById('time').textContent = 't = ' + r.t.toFixed(1) + ' s';
  const vc = r.vessel_clearance === null ? '-' : r.vessel_clearance.toFixed(2);
  const cl = r.clearance === null ? '-' : r.clearance.toFixed(2);
  document.getElementById('info').textContent = 'boat (' + r.eta[0].toFixed(1) + ', ' + r.eta[1].toFixed(1) + ') m, clearance ' + cl + ' m, nearest vessel ' + vc + ' m';
}}
slider.oninput = () => show(+slider.value);
let timer = null;
document.getElementById('play').onclick = () => {{
  if (timer) {{ clearInterval(timer); timer = null; return; }}
  timer = setInterval(() => {{ if (+slider.value >= +slider.max) {{ clearInterval(timer); timer = null; return; }} slider.value = +slider.value + 1; show(+slider.value); }}, 50);
}};
show(0);
</script></body></html>
"#
    ))
}
