//! The moving harbour around the simulated boat: a scenario's traffic, the drifting person and
//! the current, as truth for the boat's physics and collision check, and as the AIS an
//! autopilot with an AIS receiver forwards (`AIS_VESSEL`, see [`crate::ais`]).
//!
//! **The scenario's clock** starts when the boat is first armed ([`Harbour::start`]): until
//! then the traffic and the person are where the scenario puts them at `t = 0`, at rest, and the
//! water is still, so a boot of any length leaves the encounters as the scenario sets them.
//! From then on every vessel moves as its `[[traffic]]` entry says, the person drifts with the
//! current plus the leeway, and the current carries the boat.
//!
//! **AIS.** Each vessel is a class A transponder (MMSI `2691000NN`, the scenario's label as its
//! name, the hull's extent along and across its course as its dimensions from the hull's
//! centre, rounded up to whole metres), reporting at the class A intervals
//! ([`crate::ais::class_a_interval`]: 10 s at these speeds, 3⅓ s for a vessel on a loop of
//! waypoints, 3 min while moored before the clock starts). The person carries an AIS-SART (MMSI
//! [`SART_MMSI`], status 14) that reports once a minute. At the start of the clock every
//! transponder reports at once. As ArduPilot's `AP_AIS` does, an entry is forwarded once per
//! new report and again every 30 s without one, its `tslc` then saying how old it is.
//! Positions, speeds and courses go out on AIS's resolution (0.19 m, 0.1 knot, 0.1°).

use rescue_core::distance::shortest_distance_2d;
use rescue_core::scenario::Scenario;
use rescue_core::traffic::{Motion, TargetSpec, Traffic, Vec2};

use crate::ais::{class_a_interval, AisReport, SART_INTERVAL_S};
use crate::geo::LocalFrame;
use crate::link::dialect::{AisNavStatus, MavMessage};

/// The AIS-SART's MMSI (`970xxyyyy`: manufacturer 01, unit 0001).
pub const SART_MMSI: u32 = 970_010_001;

/// MMSI of the scenario's vessel `k`: `269100001 + k` (269: Switzerland, the default home).
pub fn vessel_mmsi(k: usize) -> u32 {
    269_100_001 + k as u32
}

/// ArduPilot's `AP_AIS` sends an unchanged entry again after this long, s.
pub const RESEND_S: f64 = 30.0;

/// One transponder: when it reports next, its last report, when that was last forwarded.
#[derive(Debug, Clone)]
struct Transponder {
    /// Next report, boat time (s since the boat started).
    next: f64,
    /// The last report and the boat time it was made.
    last: Option<(f64, AisReport)>,
    /// Boat time the entry was last forwarded.
    sent: f64,
}

/// What the harbour saw of the boat (truth), for the summary.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HarbourTruth {
    /// Least distance from the boat's centre to any vessel's hull over the run (a lower bound
    /// over each physics step, both moving linearly), m.
    pub min_vessel_clearance: Option<f64>,
    /// Least distance from the boat's centre to the person (or, without one, to the scenario's
    /// goal) over the run, m.
    pub min_target_distance: Option<f64>,
    /// Boat time the scenario's clock started (every transponder reports then; the AIS-SART
    /// again every [`SART_INTERVAL_S`], to the physics step), s.
    pub clock_start_s: Option<f64>,
    /// Boat times of the AIS-SART's reports, s.
    pub sart_reports_s: Vec<f64>,
}

/// The moving harbour (see the module docs).
#[derive(Debug, Clone)]
pub struct Harbour {
    traffic: Vec<Traffic>,
    names: Vec<String>,
    person: Option<TargetSpec>,
    current: Vec2,
    goal: Vec2,
    /// Boat time at which the scenario's clock started.
    started: Option<f64>,
    vessels: Vec<Transponder>,
    sart: Transponder,
    truth: HarbourTruth,
}

/// The extent of a waterline (a superellipse about its centre) along the unit direction `u`:
/// the support function `max pᵀu` over its boundary, m.
fn extent(axes: [f64; 2], exponents: [f64; 2], u: Vec2) -> f64 {
    let mut best = 0.0_f64;
    for k in 0..720 {
        let th = k as f64 * std::f64::consts::PI / 360.0;
        let (s, c) = th.sin_cos();
        // |x/a|^{2d} = cos²θ, |y/b|^{2e} = sin²θ: on the boundary
        let x = axes[0] * c.signum() * c.abs().powf(1.0 / exponents[0]);
        let y = axes[1] * s.signum() * s.abs().powf(1.0 / exponents[1]);
        best = best.max(x * u[0] + y * u[1]);
    }
    best
}

impl Harbour {
    /// The harbour of `scenario`, when it has traffic, a person or a current (`None` otherwise:
    /// a static scenario).
    pub fn from_scenario(scenario: &Scenario) -> Result<Option<Self>, rescue_core::Error> {
        let traffic = scenario.traffic()?;
        let current = scenario.current_velocity();
        if traffic.is_empty() && scenario.target.is_none() && current == [0.0, 0.0] {
            return Ok(None);
        }
        let idle = Transponder {
            next: 0.0,
            last: None,
            sent: f64::NEG_INFINITY,
        };
        Ok(Some(Self {
            names: scenario.traffic.iter().map(|t| t.shape.clone()).collect(),
            vessels: vec![idle.clone(); traffic.len()],
            traffic,
            person: scenario.target.clone(),
            current,
            goal: [scenario.goal[0], scenario.goal[1]],
            started: None,
            sart: idle,
            truth: HarbourTruth::default(),
        }))
    }

    /// Starts the scenario's clock at boat time `now` (once; later calls do nothing). Every
    /// transponder reports at once.
    pub fn start(&mut self, now: f64) {
        if self.started.is_some() {
            return;
        }
        self.started = Some(now);
        self.truth.clock_start_s = Some(now);
        for t in self
            .vessels
            .iter_mut()
            .chain(std::iter::once(&mut self.sart))
        {
            t.next = now;
        }
    }

    /// Whether the clock runs.
    pub fn started(&self) -> bool {
        self.started.is_some()
    }

    /// The scenario's time at boat time `now`, s (0 until the clock starts).
    pub fn time(&self, now: f64) -> f64 {
        self.started.map_or(0.0, |s| (now - s).max(0.0))
    }

    /// The water's current at boat time `now` (still until the clock starts), NED m/s.
    pub fn current(&self, now: f64) -> Vec2 {
        if self.started.is_some_and(|s| now >= s) {
            self.current
        } else {
            [0.0, 0.0]
        }
    }

    /// The vessels.
    pub fn traffic(&self) -> &[Traffic] {
        &self.traffic
    }

    /// The person's position at boat time `now`, if there is one, m.
    pub fn person_at(&self, now: f64) -> Option<Vec2> {
        let t = self.time(now);
        self.person.as_ref().map(|p| p.position_at(self.current, t))
    }

    /// Vessel `k`'s centre and velocity at boat time `now` (at rest before the clock starts).
    pub fn vessel_at(&self, k: usize, now: f64) -> (Vec2, Vec2) {
        let tr = &self.traffic[k];
        let t = self.time(now);
        let v = if self.started.is_some() {
            tr.velocity_at(t)
        } else {
            [0.0, 0.0]
        };
        (tr.position_at(t), v)
    }

    /// Distance from `p` to vessel `k`'s waterline at boat time `now` (negative inside), m.
    fn vessel_distance(&self, k: usize, now: f64, p: Vec2) -> Option<f64> {
        let wl = self.traffic[k].waterline_at(self.time(now))?;
        Some(shortest_distance_2d(&wl, p, None).distance)
    }

    /// One physics step of the boat from `a` to `b` (boat time, position): updates the truth and
    /// returns the vessel the boat's centre is inside at `b`, if any (a contact).
    pub fn step(&mut self, a: (f64, Vec2), b: (f64, Vec2)) -> Option<String> {
        let mut hit = None;
        for k in 0..self.traffic.len() {
            let (Some(da), Some(db)) = (
                self.vessel_distance(k, a.0, a.1),
                self.vessel_distance(k, b.0, b.1),
            ) else {
                continue;
            };
            let (ca, _) = self.vessel_at(k, a.0);
            let (cb, _) = self.vessel_at(k, b.0);
            // the boat's displacement relative to the hull; the distance is 1-Lipschitz in it
            let rel = [
                (b.1[0] - a.1[0]) - (cb[0] - ca[0]),
                (b.1[1] - a.1[1]) - (cb[1] - ca[1]),
            ];
            let lower = (0.5 * (da + db - rel[0].hypot(rel[1]))).min(da).min(db);
            let m = &mut self.truth.min_vessel_clearance;
            *m = Some(m.map_or(lower, |x: f64| x.min(lower)));
            if db < 0.0 && hit.is_none() {
                hit = Some(if self.names[k].is_empty() {
                    format!("vessel {k}")
                } else {
                    format!("vessel {k} ({})", self.names[k])
                });
            }
        }
        let target = self.person_at(b.0).unwrap_or(self.goal);
        let d = (b.1[0] - target[0]).hypot(b.1[1] - target[1]);
        let m = &mut self.truth.min_target_distance;
        *m = Some(m.map_or(d, |x: f64| x.min(d)));
        hit
    }

    /// What the harbour saw so far.
    pub fn truth(&self) -> HarbourTruth {
        self.truth.clone()
    }

    /// Vessel `k`'s AIS report at boat time `now`, in `frame`.
    fn vessel_report(&self, k: usize, now: f64, frame: &LocalFrame) -> AisReport {
        let (p, v) = self.vessel_at(k, now);
        let sog = v[0].hypot(v[1]);
        let course = v[1].atan2(v[0]);
        let moving = sog > 1e-6;
        let wl = self.traffic[k]
            .hull
            .cross_section(self.traffic[k].hull.center.z);
        let dimensions_m = wl.map(|w| {
            let (s, c) = course.sin_cos();
            let along = [c, s];
            let across = [-s, c];
            let neg = |u: Vec2| [-u[0], -u[1]];
            [
                extent(w.axes, w.exponents, along),
                extent(w.axes, w.exponents, neg(along)),
                extent(w.axes, w.exponents, neg(across)),
                extent(w.axes, w.exponents, across),
            ]
        });
        AisReport {
            mmsi: vessel_mmsi(k),
            position: frame.to_geodetic([p[0], p[1], 0.0]),
            cog_deg: moving.then(|| course.to_degrees().rem_euclid(360.0)),
            sog_mps: Some(sog),
            heading_deg: moving.then(|| course.to_degrees().rem_euclid(360.0)),
            turn_rate_dps: Some(0.0),
            dimensions_m,
            nav_status: if self.started.is_some() {
                AisNavStatus::AIS_NAV_STATUS_UNDER_WAY
            } else {
                AisNavStatus::AIS_NAV_STATUS_MOORED
            },
            name: Some(self.names[k].clone()),
            high_accuracy: true,
            age_s: 0.0,
        }
    }

    /// The person's AIS-SART report at boat time `now`, in `frame`.
    fn sart_report(&self, now: f64, frame: &LocalFrame) -> Option<AisReport> {
        let person = self.person.as_ref()?;
        let p = self.person_at(now)?;
        let v = if self.started.is_some() {
            person.drift(self.current)
        } else {
            [0.0, 0.0]
        };
        Some(AisReport::sart(
            SART_MMSI,
            frame.to_geodetic([p[0], p[1], 0.0]),
            v,
        ))
    }

    /// The `AIS_VESSEL` messages due at boat time `now` (new reports, and entries forwarded
    /// again after [`RESEND_S`]).
    pub fn due_ais(&mut self, now: f64, frame: &LocalFrame) -> Vec<MavMessage> {
        let mut out = Vec::new();
        for k in 0..self.traffic.len() {
            if now >= self.vessels[k].next {
                let r = self.vessel_report(k, now, frame);
                let sog = r.sog_mps.unwrap_or(0.0);
                let looping = matches!(self.traffic[k].motion, Motion::Loop { .. });
                let interval = class_a_interval(sog, looping, !self.started());
                self.vessels[k].next = now + interval;
                self.vessels[k].last = Some((now, r));
                self.vessels[k].sent = f64::NEG_INFINITY;
            }
            out.extend(forward(&mut self.vessels[k], now));
        }
        if self.person.is_some() {
            if now >= self.sart.next {
                let r = self.sart_report(now, frame);
                self.sart.next = now + SART_INTERVAL_S;
                self.truth.sart_reports_s.push(now);
                self.sart.last = r.map(|r| (now, r));
                self.sart.sent = f64::NEG_INFINITY;
            }
            out.extend(forward(&mut self.sart, now));
        }
        out
    }
}

/// Forwards `t`'s entry when it has not been sent since its report, or [`RESEND_S`] ago.
fn forward(t: &mut Transponder, now: f64) -> Option<MavMessage> {
    let (at, r) = t.last.as_ref()?;
    if now - t.sent < RESEND_S {
        return None;
    }
    t.sent = now;
    let mut r = r.clone();
    r.age_s = (now - at).floor();
    Some(MavMessage::AIS_VESSEL(r.to_message()))
}

/// What the harbour's tests and the bridge's moving-picture tests (`gcs::moving`) start from.
#[cfg(test)]
pub(crate) mod fixtures {
    use super::Harbour;
    use crate::geo::{Geodetic, LocalFrame};
    use rescue_core::scenario::Scenario;

    /// A shipped scenario, by file name.
    pub fn scenario(name: &str) -> Scenario {
        let path = format!("{}/../scenarios/{name}", env!("CARGO_MANIFEST_DIR"));
        Scenario::from_toml_str(&std::fs::read_to_string(&path).unwrap(), &path).unwrap()
    }

    /// The tests' datum.
    pub fn frame() -> LocalFrame {
        LocalFrame::new(Geodetic::new(47.261, 8.666, 406.0).unwrap())
    }

    /// The harbour of shipped scenario `name`, its clock started at 0.
    pub fn started(name: &str) -> (Scenario, Harbour) {
        let sc = scenario(name);
        let mut h = Harbour::from_scenario(&sc).unwrap().unwrap();
        h.start(0.0);
        (sc, h)
    }
}

#[cfg(test)]
mod tests {
    use super::fixtures::{frame, scenario, started};
    use super::*;
    use crate::ais::AisReport;
    use mavlink::dialects::ardupilotmega::AisFlags;

    fn reports(out: &[MavMessage]) -> Vec<AisReport> {
        out.iter()
            .filter_map(|m| match m {
                MavMessage::AIS_VESSEL(v) => Some(AisReport::from_message(v).unwrap()),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn a_scenario_with_a_person_and_no_goal_has_a_harbour() {
        // the fuzz targets' harbour (tests/fuzz): a ferry crossing, a person drifting
        let text = "start = [0.0, 0.0, 0.0]\n[current]\nvelocity = [0.0, 0.4]\n\
            [target]\nposition = [30.0, 0.0]\n[[traffic]]\nshape = \"ferry\"\n\
            center = [20.0, 10.0, 0.0]\naxes = [3.0, 3.0, 2.0]\nexponents = [1.0, 1.0, 1.0]\n\
            velocity = [0.0, -1.0]\n";
        let sc = Scenario::from_toml_str(text, "harbour").unwrap();
        let mut h = Harbour::from_scenario(&sc).unwrap().unwrap();
        h.start(0.0);
        assert_eq!(h.person_at(10.0), Some([30.0, 4.0]));
        assert_eq!(reports(&h.due_ais(0.0, &frame())).len(), 2);
    }

    #[test]
    fn a_static_scenario_has_no_harbour() {
        assert!(Harbour::from_scenario(&scenario("paper-table2.toml"))
            .unwrap()
            .is_none());
    }

    #[test]
    fn traffic_and_sart_report_at_their_rates_from_the_start_of_the_clock() {
        let f = frame();
        let mut h = Harbour::from_scenario(&scenario("moving-harbour-mouth.toml"))
            .unwrap()
            .unwrap();
        // before arming: moored and at rest; the person's beacon reports where they are
        let first = reports(&h.due_ais(0.0, &f));
        assert_eq!(first.len(), 3, "{first:?}");
        assert!(
            first[..2]
                .iter()
                .all(|r| r.nav_status == AisNavStatus::AIS_NAV_STATUS_MOORED
                    && r.sog_mps == Some(0.0))
        );
        assert!(reports(&h.due_ais(5.0, &f)).is_empty());
        // the clock starts at 40 s (armed): everyone reports at once, under way
        h.start(40.0);
        let at_start = reports(&h.due_ais(40.0, &f));
        assert_eq!(at_start.len(), 3);
        let sart = at_start.iter().find(|r| r.is_sart()).unwrap();
        assert_eq!(sart.mmsi, SART_MMSI);
        assert_eq!(sart.nav_status, AisNavStatus::AIS_NAV_STATUS_AIS_SART);
        assert_eq!(sart.dimensions_m, None);
        // drift 0.5 m/s east: 0.97 kn → 1.0 kn on the AIS grid
        let v = sart.velocity_ned().unwrap();
        assert!(v[0].abs() < 1e-6 && (v[1] - 0.51).abs() < 0.01, "{v:?}");
        let launch = at_start.iter().find(|r| r.mmsi == vessel_mmsi(0)).unwrap();
        assert_eq!(launch.name.as_deref(), Some("INBOUND LAUNCH"));
        assert_eq!(launch.hull_radius_m(), Some(3.0)); // 2.5 m round hull, whole metres up
        assert_eq!(launch.cog_deg, Some(180.0));
        // the position is where the truth is, to AIS's resolution
        let p = f.to_ned(&launch.position);
        assert!((p[0] - 75.0).hypot(p[1] - 26.0) < 0.2, "{p:?}");
        // class A at under 14 knots: every 10 s; the SART once a minute
        let mut vessel_times = Vec::new();
        let mut sart_times = Vec::new();
        let mut t = 40.0;
        while t < 161.0 {
            for r in reports(&h.due_ais(t, &f)) {
                if r.is_sart() {
                    sart_times.push((t, r.age_s));
                } else if r.mmsi == vessel_mmsi(1) {
                    vessel_times.push(t);
                }
            }
            t += 0.01;
        }
        assert_eq!(vessel_times.len(), 12, "{vessel_times:?}");
        assert!(vessel_times
            .windows(2)
            .all(|w| (w[1] - w[0] - 10.0).abs() < 0.02));
        // new reports at 100 and 160 s; forwarded again 30 s after each, with their age
        let ages: Vec<f64> = sart_times.iter().map(|s| s.1).collect();
        assert_eq!(ages, vec![30.0, 0.0, 30.0, 0.0], "{sart_times:?}");
    }

    #[test]
    fn contact_with_a_vessel_and_the_truth_of_the_run() {
        let (_, mut h) = started("moving-head-on.toml");
        // the ferry (3 m round hull) starts at (50, 0.3) southbound at 1 m/s: a boat waiting at
        // (40, 0.3) is reached when the hull's edge passes, t = 7 s
        let p = [40.0, 0.3];
        let mut hit = None;
        let mut t = 0.0;
        while t < 10.0 && hit.is_none() {
            hit = h.step((t, p), (t + 0.01, p));
            t += 0.01;
        }
        assert_eq!(hit.as_deref(), Some("vessel 0 (ferry)"));
        assert!((t - 7.0).abs() < 0.03, "{t}");
        let truth = h.truth();
        assert!(truth.min_vessel_clearance.unwrap() < 0.0);
        // no person: the distance to the goal (60, 0)
        assert!((truth.min_target_distance.unwrap() - 20.0).abs() < 0.01);
        // the current is still before the clock starts
        let m = Harbour::from_scenario(&scenario("moving-harbour-mouth.toml"))
            .unwrap()
            .unwrap();
        assert_eq!(m.current(1.0), [0.0, 0.0]);
        assert_eq!(m.person_at(100.0), Some([52.0, 18.0]));
        let flags = m.clone().due_ais(0.0, &frame());
        let MavMessage::AIS_VESSEL(v) = &flags[0] else {
            panic!()
        };
        assert!(v.flags.contains(AisFlags::AIS_FLAGS_VALID_DIMENSIONS));
    }
}
