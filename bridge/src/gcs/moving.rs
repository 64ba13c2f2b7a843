//! The moving harbour in the bridge (sans-I/O): the traffic and the person as the bridge learns
//! them from AIS, and the core's online re-planner among them.
//!
//! **Traffic picture** ([`TrafficPicture`]). Every `AIS_VESSEL` (from the vehicle link, which an
//! autopilot's AIS receiver feeds, or from the ground-station link, e.g. a shore station) is
//! read with [`AisReport::from_message`]. A vessel becomes a moving obstacle: a round hull about
//! its reported position, radius the largest of its AIS dimensions (or
//! [`PictureConfig::default_radius_m`] without them) plus [`PictureConfig::margin_m`] plus the
//! growth of AIS's own error with the report's age (its position grid, 0.05 knot of speed and
//! the cm/s truncation, 0.05° of course: [`position_uncertainty`]), predicted at constant
//! velocity (course and speed over ground) from the time of the report — the bridge's estimate
//! of the vehicle's clock at receipt less the entry's `tslc`. An entry sent again without a new
//! report (an older or equal report time) changes nothing. A track whose newest report is older
//! than [`PictureConfig::stale_intervals`] of its class A reporting interval is dropped (35 s
//! for a vessel under way at these speeds, 10.5 min for one moored, 3.5 min for an AIS-SART).
//! An AIS-SART (MMSI `970xxyyyy` or status 14) is the person: the target, estimated from its
//! newest reports ([`crate::ais::drift_estimate`]: the tightest constant drift through every
//! report within AIS's grids, with a stated error bound; each report timed between the vehicle
//! stamps of the position samples heard before and after it, [`TrafficPicture::on_sample`]).
//! A ground station can set the target instead
//! ([`TrafficPicture::set_operator_target`]: SET_POSITION_TARGET_GLOBAL_INT or DO_REPOSITION
//! addressed to the bridge's component); the operator's target then wins over the beacon.
//!
//! **Re-planning** ([`MovingPilot`]). Every slot of vehicle time ([`PictureConfig::slot_s`],
//! 0.2 s) the core's [`Replanner`] plans a space-time streamline from the boat towards the aim
//! (the intercept point with the drifting person at the scenario's speed, or where a fixed
//! target is, or the scenario's goal) among the predicted vessels; the path goes on straight
//! past a meeting point with a drifting person (the boat meets them under way,
//! [`extend_past`]) where the estimate's bound predicted for the meeting leaves room within the
//! goal tolerance, else the boat waits for the beacon's next report ([`MovingPilot::aim`]). In
//! thruster
//! control the path is handed to the vehicle-independent [`TrackController`]
//! ([`TrackController::follow_path`]); in mission control the vehicle is steered in GUIDED with
//! a position [`PictureConfig::carrot_m`] ahead along the path (beyond the autopilot's
//! WP_RADIUS, so it never stops at one).

use std::time::Duration;

use mavlink::dialects::ardupilotmega::AIS_VESSEL_DATA;
use rescue_core::guidance::distance_to_polyline;
use rescue_core::moving::{round_vessel, MovingConfig, MovingField, Replan, Replanner, Vessel};
use rescue_core::moving_run::extend_past;
use rescue_core::scenario::Scenario;
use rescue_core::traffic::{intercept, Vec2};

use super::track::TrackController;
use crate::ais::{
    class_a_interval, drift_estimate, velocity_half_width, AisError, AisReport, DriftEstimate,
    DriftFix, KNOT, SART_INTERVAL_S,
};
use crate::geo::LocalFrame;

/// How far the path goes on straight past a meeting point with a drifting person, m.
pub const EXTEND_PAST_M: f64 = 10.0;

/// Bound on the error of a position on GLOBAL_POSITION_INT's 1e-7° grid (half its diagonal,
/// ≤ 7.9 mm at the equator, less elsewhere; rounded up): the arrival against the goal
/// tolerance leaves it out, m.
pub const TELEMETRY_GRID_M: f64 = 0.01;

/// Settings of the bridge's traffic picture and moving pilot.
#[derive(Clone, Debug, PartialEq)]
pub struct PictureConfig {
    /// Added to each vessel's AIS radius, m.
    pub margin_m: f64,
    /// Radius of a vessel that reports no dimensions, m.
    pub default_radius_m: f64,
    /// A track is dropped when its newest report is older than this many reporting intervals.
    pub stale_intervals: f64,
    /// Re-plan every this much vehicle time, s.
    pub slot_s: f64,
    /// Mission control: the GUIDED target at most this far ahead along the path, m ...
    pub carrot_m: f64,
    /// ... and at least this far (beyond the autopilot's WP_RADIUS, where it would stop), m;
    /// between the two the farthest whose straight line from the boat stays within
    /// [`PictureConfig::chord_m`] of the path.
    pub min_carrot_m: f64,
    /// How far the line to the GUIDED target may leave the path, m.
    pub chord_m: f64,
    /// Mission control plans with D0 larger by this (the autopilot flies straight lines to its
    /// targets with its own tracking error), m.
    pub guided_margin_m: f64,
    /// Bound on the error of a report's time taken from the bridge's estimate of the vehicle's
    /// clock at receipt (a beacon heard before any position sample), s; otherwise a beacon's
    /// report is timed between the vehicle-time stamps of the position samples heard just
    /// before and just after it ([`TrafficPicture::on_sample`]).
    pub clock_error_s: f64,
    /// The person's estimate rests on at most this many of the beacon's newest reports.
    pub drift_fixes: usize,
    /// A drifting person: the boat meets them only where the estimate's bound, predicted for the
    /// meeting, leaves this much of the goal tolerance for its own tracking error, m ...
    pub pass_margin_m: f64,
    /// ... else it waits this far short of where they will be just after the beacon's next
    /// report, m, ...
    pub standoff_m: f64,
    /// ... this long after the report is due, s.
    pub report_wait_s: f64,
}

impl Default for PictureConfig {
    fn default() -> Self {
        Self {
            margin_m: 1.0,
            default_radius_m: 5.0,
            stale_intervals: 3.5,
            slot_s: 0.2,
            carrot_m: 15.0,
            min_carrot_m: 3.0,
            chord_m: 0.25,
            guided_margin_m: 0.5,
            clock_error_s: 0.1,
            drift_fixes: 8,
            pass_margin_m: 0.2,
            standoff_m: 5.0,
            report_wait_s: 2.0,
        }
    }
}

/// Which link an AIS report came over.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// The vehicle link (the autopilot's AIS receiver).
    Vehicle,
    /// The ground-station link.
    GroundStation,
}

/// What one `AIS_VESSEL` did to the picture.
#[derive(Clone, Debug, PartialEq)]
pub enum AisUpdate {
    /// A vessel (or beacon) seen for the first time.
    New(Track),
    /// A newer report of a known one.
    Updated,
    /// Nothing newer than what the picture holds (an entry sent again).
    Old,
}

/// A vessel or beacon as the bridge knows it.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// MMSI.
    pub mmsi: u32,
    /// Name, if reported.
    pub name: Option<String>,
    /// Position at the report, local NED about the bridge's datum, m.
    pub position: Vec2,
    /// Velocity over ground, NED m/s.
    pub velocity: Vec2,
    /// Hull radius from the AIS dimensions (or the default), m.
    pub radius_m: f64,
    /// Vehicle time of the report, s.
    pub at_s: f64,
    /// Reporting interval expected for it, s.
    pub interval_s: f64,
    /// An AIS-SART (the person).
    pub sart: bool,
    /// Where it was heard.
    pub source: Source,
}

impl Track {
    /// Where it is at vehicle time `t` (constant velocity from the report), m.
    pub fn position_at(&self, t: f64) -> Vec2 {
        let dt = (t - self.at_s).max(0.0);
        [
            self.position[0] + self.velocity[0] * dt,
            self.position[1] + self.velocity[1] * dt,
        ]
    }
}

/// Bound on AIS's own error in a position predicted `age_s` after a report of a vessel at
/// `sog` m/s: half the position grid (1/10000 minute), then half a 0.1-knot step plus the cm/s
/// truncation of the speed, and half a 0.1° step of the course, times the age, m.
pub fn position_uncertainty(age_s: f64, sog: f64) -> f64 {
    let pos = 0.5 * 1852.0 / 10_000.0;
    let speed = 0.05 * KNOT + 0.01;
    let course = sog * 0.05_f64.to_radians();
    pos + age_s.max(0.0) * (speed + course)
}

/// The bridge's traffic picture (see the module docs).
#[derive(Clone, Debug, Default)]
pub struct TrafficPicture {
    cfg: PictureConfig,
    /// In first-seen order (the re-planner keeps its per-vessel state by MMSI:
    /// [`TrafficPicture::vessel_keys`]).
    tracks: Vec<Track>,
    operator_target: Option<Vec2>,
    /// The person's beacon (the first AIS-SART heard) and its newest reports.
    person_mmsi: Option<u32>,
    person_fixes: Vec<DriftFix>,
    /// The beacon's reports heard since the last position sample: the report, that sample's
    /// vehicle time, the report's age, s.
    pending: Vec<(DriftFix, f64, f64)>,
    /// Vehicle time of the last position sample, s.
    last_sample_s: Option<f64>,
    /// Reports read.
    pub reports: u64,
    /// Messages refused (no position, a bad MMSI).
    pub refused: u64,
    /// Tracks dropped as stale.
    pub dropped: u64,
}

impl TrafficPicture {
    /// An empty picture.
    pub fn new(cfg: PictureConfig) -> Self {
        Self {
            cfg,
            ..Default::default()
        }
    }

    /// Reads one `AIS_VESSEL` heard at vehicle time `now_s` over `source`, positions about
    /// `frame`.
    pub fn on_ais(
        &mut self,
        now_s: f64,
        frame: &LocalFrame,
        m: &AIS_VESSEL_DATA,
        source: Source,
    ) -> Result<AisUpdate, AisError> {
        let r = match AisReport::from_message(m) {
            Ok(r) => r,
            Err(e) => {
                self.refused += 1;
                return Err(e);
            }
        };
        self.reports += 1;
        let at_s = now_s - r.age_s;
        // on the datum's surface: the report carries no altitude
        let ned = frame.to_ned_surface_e7(m.lat, m.lon);
        let velocity = r.velocity_ned().unwrap_or([0.0, 0.0]);
        let sog = velocity[0].hypot(velocity[1]);
        let sart = r.is_sart();
        let moored = matches!(
            r.nav_status,
            mavlink::dialects::ardupilotmega::AisNavStatus::AIS_NAV_STATUS_MOORED
                | mavlink::dialects::ardupilotmega::AisNavStatus::AIS_NAV_STATUS_ANCHORED
        );
        let track = Track {
            mmsi: r.mmsi,
            name: r.name.clone(),
            position: [ned[0], ned[1]],
            velocity,
            radius_m: if sart {
                0.0
            } else {
                r.hull_radius_m().unwrap_or(self.cfg.default_radius_m)
            },
            at_s,
            interval_s: if sart {
                SART_INTERVAL_S
            } else {
                class_a_interval(sog, false, moored)
            },
            sart,
            source,
        };
        // An entry sent again carries its age in whole seconds (tslc): the same report, its
        // time known only to within 1 s, is no newer report.
        let resent = |t: &Track| {
            t.position == track.position
                && t.velocity == track.velocity
                && at_s < t.at_s + 1.0 + self.cfg.clock_error_s
        };
        let update = match self.tracks.iter_mut().find(|t| t.mmsi == r.mmsi) {
            Some(t) if at_s <= t.at_s + 1e-6 || resent(t) => return Ok(AisUpdate::Old),
            Some(t) => {
                *t = track.clone();
                AisUpdate::Updated
            }
            None => {
                self.tracks.push(track.clone());
                AisUpdate::New(track.clone())
            }
        };
        if sart && *self.person_mmsi.get_or_insert(r.mmsi) == r.mmsi {
            let fix = DriftFix {
                at_s,
                time_error_s: self.cfg.clock_error_s,
                position: track.position,
                velocity: r
                    .velocity_ned()
                    .map(|v| (v, velocity_half_width(v[0].hypot(v[1])))),
            };
            match self.last_sample_s {
                Some(before) => self.pending.push((fix, before, r.age_s)),
                None => self.add_fix(fix),
            }
        }
        Ok(update)
    }

    /// A position sample of the vehicle stamped `vehicle_s` (vehicle time) was heard: a beacon
    /// report heard since the last one was sent between the two stamps (the vehicle link
    /// keeps its order), so it is timed at their middle, to within half their gap.
    pub fn on_sample(&mut self, vehicle_s: f64) {
        for (mut fix, before, age) in std::mem::take(&mut self.pending) {
            let (a, b) = (before.min(vehicle_s), before.max(vehicle_s));
            fix.at_s = 0.5 * (a + b) - age;
            fix.time_error_s = 0.5 * (b - a) + 1e-3;
            self.add_fix(fix);
        }
        self.last_sample_s = Some(vehicle_s);
    }

    fn add_fix(&mut self, fix: DriftFix) {
        if self.person_fixes.last().is_some_and(|l| fix.at_s <= l.at_s) {
            return;
        }
        self.person_fixes.push(fix);
        let keep = self.cfg.drift_fixes.max(1);
        let n = self.person_fixes.len();
        if n > keep {
            self.person_fixes.drain(..n - keep);
        }
    }

    /// Drops the tracks gone stale by vehicle time `now_s`; returns them.
    pub fn prune(&mut self, now_s: f64) -> Vec<Track> {
        let k = self.cfg.stale_intervals;
        let (keep, gone): (Vec<Track>, Vec<Track>) = std::mem::take(&mut self.tracks)
            .into_iter()
            .partition(|t| now_s - t.at_s <= k * t.interval_s);
        self.tracks = keep;
        self.dropped += gone.len() as u64;
        if gone.iter().any(|t| Some(t.mmsi) == self.person_mmsi) {
            self.person_mmsi = None;
            self.person_fixes.clear();
            self.pending.clear();
        }
        gone
    }

    /// Every track held.
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// The vessels (not the beacons) as the planner sees them at vehicle time `now_s`: round
    /// hulls of radius AIS radius + margin + [`position_uncertainty`], where they are predicted
    /// now, at their velocity.
    pub fn vessels(&self, now_s: f64) -> Vec<Vessel> {
        self.tracks
            .iter()
            .filter(|t| !t.sart)
            .map(|t| {
                let sog = t.velocity[0].hypot(t.velocity[1]);
                let r = t.radius_m + self.cfg.margin_m + position_uncertainty(now_s - t.at_s, sog);
                round_vessel(t.position_at(now_s), t.velocity, r)
            })
            .collect()
    }

    /// The MMSI of each of [`TrafficPicture::vessels`], in the same order (the re-planner's
    /// per-vessel state follows them: a dropped track does not hand its COLREG latch or side
    /// to the next one).
    pub fn vessel_keys(&self) -> Vec<u64> {
        self.tracks
            .iter()
            .filter(|t| !t.sart)
            .map(|t| u64::from(t.mmsi))
            .collect()
    }

    /// A ground station set the target (local NED, m): it wins over a beacon.
    pub fn set_operator_target(&mut self, p: Vec2) {
        self.operator_target = Some(p);
    }

    /// The person at vehicle time `now_s`: where (m), drifting how (m/s), and the bound of
    /// the estimate's error on that position (m; 0 for the operator's target). The operator's
    /// target first, else the first AIS-SART heard, estimated from its newest reports
    /// ([`drift_estimate`]: a constant drift through every report within AIS's grids).
    pub fn person(&self, now_s: f64) -> Option<(Vec2, Vec2, f64)> {
        if let Some(p) = self.operator_target {
            return Some((p, [0.0, 0.0], 0.0));
        }
        let e = self.person_estimate(now_s)?;
        Some((e.position, e.velocity, e.bound_m))
    }

    /// The beacon's estimate at vehicle time `now_s` (`None` without an AIS-SART).
    pub fn person_estimate(&self, now_s: f64) -> Option<DriftEstimate> {
        drift_estimate(&self.person_fixes, now_s)
    }

    /// The vehicle time the beacon's next report is due (its newest report's time plus
    /// [`SART_INTERVAL_S`]), s.
    pub fn person_next_report(&self) -> Option<f64> {
        let newest = self.person_fixes.iter().map(|f| f.at_s).reduce(f64::max)?;
        Some(newest + SART_INTERVAL_S)
    }

    /// The bound the beacon's estimate will have at vehicle time `t_s` as far as the bridge
    /// can tell at `now_s`: with the reports held, and, from when it is due, the next report
    /// (taken where the estimate puts the person then, on the same grids), m.
    pub fn person_bound_at(&self, now_s: f64, t_s: f64) -> Option<f64> {
        let next = self.person_next_report()?;
        if t_s < next.max(now_s) {
            return Some(self.person_estimate(t_s)?.bound_m);
        }
        let e = self.person_estimate(next)?;
        let newest = self.person_fixes.last()?;
        let mut fixes = self.person_fixes.clone();
        fixes.push(DriftFix {
            at_s: next,
            time_error_s: newest.time_error_s,
            position: e.position,
            velocity: newest.velocity,
        });
        Some(drift_estimate(&fixes, t_s)?.bound_m)
    }

    /// The times of the beacon's reports held and their error bounds (vehicle time, s).
    pub fn person_fix_times(&self) -> Vec<(f64, f64)> {
        self.person_fixes
            .iter()
            .map(|f| (f.at_s, f.time_error_s))
            .collect()
    }
}

/// The vehicle's clock as the bridge estimates it between samples: the last sample's vehicle
/// time plus the bridge time since, at the measured rate of the vehicle's clock (a SITL may run
/// faster than real time), never more than 1 s ahead of the last sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VehicleClock {
    last: Option<(Duration, f64)>,
    anchor: Option<(Duration, f64)>,
    rate: f64,
}

impl VehicleClock {
    /// A sample: at bridge time `now` the vehicle's clock read `vehicle_s`.
    pub fn sample(&mut self, now: Duration, vehicle_s: f64) {
        if let Some((_, v)) = self.last {
            if vehicle_s < v - 0.5 {
                *self = Self::default(); // the vehicle restarted
            }
        }
        let anchor = *self.anchor.get_or_insert((now, vehicle_s));
        let dw = now.saturating_sub(anchor.0).as_secs_f64();
        if dw >= 1.0 {
            self.rate = (vehicle_s - anchor.1) / dw;
        }
        if dw >= 10.0 {
            self.anchor = Some((now, vehicle_s)); // follow a rate that changes
        }
        self.last = Some((now, vehicle_s));
    }

    /// The vehicle's time of the last sample, s (`None` before one).
    pub fn last_sample(&self) -> Option<f64> {
        self.last.map(|(_, v)| v)
    }

    /// The vehicle's time at bridge time `now`, s (`None` before a sample).
    pub fn now(&self, now: Duration) -> Option<f64> {
        let (w, v) = self.last?;
        let rate = if self.rate > 0.0 { self.rate } else { 1.0 };
        Some(v + (now.saturating_sub(w).as_secs_f64() * rate).min(1.0))
    }
}

/// How the boat approaches its aim ([`MovingPilot::aim`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Approach {
    /// A fixed goal (or a person at rest): the path ends there.
    Goal,
    /// The meeting point with the drifting person, passed under way.
    Meet,
    /// A person too fast to meet: straight at where they are.
    Chase,
    /// Waiting short of where the person will be after the beacon's report due at `until_s`
    /// (vehicle time, s): the path ends there.
    Wait {
        /// When the report is due, s.
        until_s: f64,
    },
}

/// What a re-plan gave.
#[derive(Clone, Debug, PartialEq)]
pub struct Slot {
    /// The aim, m.
    pub aim: Vec2,
    /// How it is approached.
    pub approach: Approach,
    /// The path flown: the plan, extended past a meeting point with a drifting person, m.
    pub points: Vec<Vec2>,
    /// Static clearance of each point, m.
    pub clearance: Vec<f64>,
    /// Whether the path ends at the aim (the boat slows down for it).
    pub ends: bool,
    /// The core's plan.
    pub plan: Replan,
}

/// The core's re-planner in the bridge (see the module docs).
#[derive(Clone, Debug)]
pub struct MovingPilot {
    cfg: PictureConfig,
    replanner: Replanner,
    /// The scenario's goal (without a person), m.
    goal: Vec2,
    cruise: f64,
    d0: f64,
    /// The scenario's goal tolerance, m.
    goal_tolerance: f64,
    /// Vehicle time of the last re-plan.
    last_s: Option<f64>,
    last: Option<Slot>,
    /// Thruster control's tracking.
    pub track: Option<TrackController>,
    /// Re-plans made.
    pub replans: u64,
    /// Re-plans whose streamline could not move on.
    pub blocked: u64,
    /// Re-plans that waited for the beacon's next report.
    pub waits: u64,
    /// Meetings given up for a wait (the boat passed without arriving).
    pub missed: u64,
    last_approach: Option<Approach>,
    /// What changed in the approach at the last re-plan, said once ([`MovingPilot::news`]).
    news: Option<String>,
}

impl MovingPilot {
    /// A pilot over the static obstacles of `scenario`; `track` for thruster control (without
    /// it, mission control: D0 larger by [`PictureConfig::guided_margin_m`]).
    pub fn new(
        scenario: &Scenario,
        cfg: PictureConfig,
        track: Option<TrackController>,
    ) -> Result<Self, String> {
        let mut planner = scenario.planner.clone();
        if track.is_none() {
            planner.d0 += cfg.guided_margin_m;
        }
        let field = MovingField::new(
            scenario.superquadrics(),
            [scenario.goal[0], scenario.goal[1]],
            &planner,
            MovingConfig::default(),
        )
        .map_err(|e| e.to_string())?;
        Ok(Self {
            cfg,
            replanner: Replanner::new(field),
            goal: [scenario.goal[0], scenario.goal[1]],
            cruise: scenario.planner.speed,
            d0: scenario.planner.d0,
            goal_tolerance: scenario.planner.goal_tolerance,
            last_s: None,
            last: None,
            track,
            replans: 0,
            blocked: 0,
            waits: 0,
            missed: 0,
            last_approach: None,
            news: None,
        })
    }

    /// What changed in the approach since it was last asked (a line for the run's events).
    pub fn news(&mut self) -> Option<String> {
        self.news.take()
    }

    /// The scenario's speed `C`, m/s.
    pub fn cruise(&self) -> f64 {
        self.cruise
    }

    /// The scenario's goal, m.
    pub fn scenario_goal(&self) -> Vec2 {
        self.goal
    }

    /// The last re-plan.
    pub fn last(&self) -> Option<&Slot> {
        self.last.as_ref()
    }

    /// Whether a re-plan is due at vehicle time `now_s`.
    pub fn due(&self, now_s: f64) -> bool {
        self.last_s
            .is_none_or(|t| now_s - t >= self.cfg.slot_s - 1e-9 || now_s < t)
    }

    /// Where the boat heads at vehicle time `now_s` for `picture`'s person (the scenario's goal
    /// without one), and whether it meets them there under way. A drifting person is met at the
    /// intercept point ([`intercept`]) when the estimate's bound predicted for the meeting
    /// ([`TrafficPicture::person_bound_at`]) is at most the goal tolerance less
    /// [`PictureConfig::pass_margin_m`] (so that passing through the estimate brings the boat
    /// within the goal tolerance of the person). Otherwise (a beacon heard once: its speed on
    /// the 0.1-knot grid is up to 3.6 cm/s off, 2 m after a minute) the boat waits
    /// [`PictureConfig::standoff_m`] short of where the person will be
    /// [`PictureConfig::report_wait_s`] after the first report due no earlier than it could
    /// meet them; that report pins the drift and the boat then meets them from there.
    pub fn aim(&self, now_s: f64, boat: Vec2, picture: &TrafficPicture) -> (Vec2, Approach) {
        let Some((p, drift, _)) = picture.person(now_s) else {
            return (self.goal, Approach::Goal);
        };
        if drift[0].hypot(drift[1]) <= 1e-3 {
            return (p, Approach::Goal);
        }
        let Some((t_meet, meet)) = intercept(boat, self.cruise, p, drift) else {
            return (p, Approach::Chase);
        };
        let ok = self.goal_tolerance - self.cfg.pass_margin_m;
        let at = now_s + t_meet;
        if picture.person_bound_at(now_s, at).is_some_and(|b| b <= ok) {
            return (meet, Approach::Meet);
        }
        let Some(mut next) = picture.person_next_report() else {
            return (meet, Approach::Meet); // the operator's target: no beacon
        };
        if next < at {
            // the first report due at or after the meeting
            next += ((at - next) / SART_INTERVAL_S).ceil() * SART_INTERVAL_S;
        }
        let t = next + self.cfg.report_wait_s - now_s;
        let there = [p[0] + drift[0] * t, p[1] + drift[1] * t];
        let (dx, dy) = (there[0] - boat[0], there[1] - boat[1]);
        let d = dx.hypot(dy);
        let back = self.cfg.standoff_m.min(d);
        let wait = if d > 1e-9 {
            [there[0] - dx / d * back, there[1] - dy / d * back]
        } else {
            there
        };
        (wait, Approach::Wait { until_s: next })
    }

    /// Re-plans from the boat (`boat` m, `vel` m/s over ground) at vehicle time `now_s` with
    /// `picture`'s traffic and person. The path goes on straight past a meeting point with a
    /// drifting person and, in mission control, past the scenario's fixed goal (while the water
    /// is D0 clear, [`extend_past`]): ArduPilot Rover's GUIDED counts a position target reached
    /// within WP_RADIUS (2 m by default) of it or past its finish line and then loiters, so a
    /// target at the goal would leave the boat up to WP_RADIUS short of a goal tolerance below
    /// that; with the target beyond the goal the boat passes through it under way, the bridge
    /// judges the arrival against the scenario's goal tolerance ([`MovingSession::goal`]) and
    /// sets HOLD. (Not a PARAM_SET of WP_RADIUS: ArduPilot saves a set parameter to its
    /// storage, a bridge lost before restoring it leaves every later mission with it, and a
    /// small WP_RADIUS still counts a target reached past its finish line at any distance.)
    pub fn replan(&mut self, now_s: f64, boat: Vec2, vel: Vec2, picture: &TrafficPicture) -> &Slot {
        let vessels = picture.vessels(now_s);
        let (aim, approach) = self.aim(now_s, boat, picture);
        self.waits += u64::from(matches!(approach, Approach::Wait { .. }));
        self.missed += u64::from(
            matches!(approach, Approach::Wait { .. }) && self.last_approach == Some(Approach::Meet),
        );
        if self.last_approach != Some(approach) {
            let bound = picture.person(now_s).map_or(0.0, |p| p.2);
            self.news = Some(match approach {
                Approach::Wait { until_s } => format!(
                    "waiting at N {:.1} E {:.1} for the beacon's report due at {until_s:.1} s \
                     (the person's estimate is good to {bound:.2} m now, too little to meet \
                     them within {:.2} m)",
                    aim[0], aim[1], self.goal_tolerance
                ),
                Approach::Meet => format!(
                    "meeting the person at N {:.1} E {:.1} (estimate good to {bound:.2} m)",
                    aim[0], aim[1]
                ),
                Approach::Chase => format!("chasing the person at N {:.1} E {:.1}", aim[0], aim[1]),
                Approach::Goal => format!("heading for N {:.1} E {:.1}", aim[0], aim[1]),
            });
        }
        self.last_approach = Some(approach);
        let keys = picture.vessel_keys();
        let plan = self.replanner.replan_keyed(boat, vel, aim, &vessels, &keys);
        self.replans += 1;
        self.blocked += u64::from(plan.blocked);
        if let Some(from) = plan.backbone_from {
            self.replanner.tracked(from);
        }
        let (mut points, mut clearance) = (plan.points.clone(), plan.clearance.clone());
        let mut ends = plan.reaches_aim;
        // Mission control's fixed goal: the autopilot stops within its WP_RADIUS of a GUIDED
        // target (ArduPilot Rover: reached once within WP_RADIUS or past the finish line), so
        // a goal tolerance below it is only met with the target beyond the goal; the bridge
        // judges the arrival and holds the boat.
        let pass_goal =
            approach == Approach::Goal && self.track.is_none() && picture.person(now_s).is_none();
        if plan.reaches_aim && (pass_goal || matches!(approach, Approach::Meet | Approach::Chase)) {
            // on straight past the meeting point (or the goal), while the water is D0 clear
            let field = self.replanner.field().fixed();
            ends = !extend_past(&mut points, &mut clearance, field, self.d0, EXTEND_PAST_M);
        }
        self.last_s = Some(now_s);
        if let Some(tc) = self.track.as_mut() {
            let cap = plan.speed.max(0.25 * self.cruise);
            tc.follow_path(points.clone(), clearance.clone(), ends, aim, cap);
        }
        self.last = Some(Slot {
            aim,
            approach,
            points,
            clearance,
            ends,
            plan,
        });
        self.last.as_ref().expect("just set")
    }

    /// Mission control: the GUIDED target of the last re-plan: the farthest point along its
    /// path between [`PictureConfig::min_carrot_m`] and [`PictureConfig::carrot_m`] from the
    /// boat whose straight line from the boat stays within [`PictureConfig::chord_m`] of the
    /// path (the nearest when none does; the path's end when shorter), m.
    pub fn carrot(&self) -> Option<Vec2> {
        let slot = self.last.as_ref()?;
        let from = *slot.points.first()?;
        let (lo, hi) = (
            self.cfg.min_carrot_m,
            self.cfg.carrot_m.max(self.cfg.min_carrot_m),
        );
        let mut d = hi;
        loop {
            let c = along(&slot.points, d)?;
            let len = (c[0] - from[0]).hypot(c[1] - from[1]);
            let n = (len / 0.25).ceil().max(1.0) as usize;
            let off = (1..n)
                .map(|k| {
                    let s = k as f64 / n as f64;
                    let q = [
                        from[0] + s * (c[0] - from[0]),
                        from[1] + s * (c[1] - from[1]),
                    ];
                    distance_to_polyline(&slot.points, q)
                })
                .fold(0.0, f64::max);
            if off <= self.cfg.chord_m || d <= lo {
                return Some(c);
            }
            d = (d - 0.5).max(lo);
        }
    }
}

/// A moving scenario's part of a bridge run: the picture, the pilot and the vehicle's clock,
/// with what the report says about them.
#[derive(Clone, Debug)]
pub struct MovingSession {
    /// The traffic and the person.
    pub picture: TrafficPicture,
    /// The re-planner (and thruster control's tracking).
    pub pilot: MovingPilot,
    /// The vehicle's clock.
    pub clock: VehicleClock,
    /// The scenario's goal tolerance, m (the least the arrival asks of an uncertain target).
    pub goal_tolerance: f64,
    /// Mission control: GUIDED targets sent.
    pub targets_sent: u64,
    /// Mission control: bridge time DO_CHANGE_SPEED was last sent.
    pub speed_sent: Option<Duration>,
    /// Least distance from the boat (telemetry) to a vessel's reported hull, predicted, m.
    pub min_vessel_distance: Option<f64>,
}

impl MovingSession {
    /// A moving run over `scenario` (see [`MovingPilot::new`]).
    pub fn new(
        scenario: &Scenario,
        cfg: PictureConfig,
        track: Option<TrackController>,
    ) -> Result<Self, String> {
        Ok(Self {
            picture: TrafficPicture::new(cfg.clone()),
            pilot: MovingPilot::new(scenario, cfg, track)?,
            clock: VehicleClock::default(),
            goal_tolerance: scenario.planner.goal_tolerance,
            targets_sent: 0,
            speed_sent: None,
            min_vessel_distance: None,
        })
    }

    /// The goal as of the boat's last reported position (at bridge time `now` before one):
    /// where the person is estimated then (or the scenario's goal, or the operator's target),
    /// and how near the boat must come to it to count as arrived, m. The scenario's goal:
    /// within the scenario's goal tolerance (as `rescue simulate` judges it; in mission control
    /// the GUIDED target lies beyond it, [`MovingPilot::replan`]). A target at rest (the
    /// operator's, a beacon that does not move): within `tolerance` (the bridge's arrive radius,
    /// as in a static run) less the estimate's bound. A drifting person: within
    /// the scenario's goal tolerance of where they truly are, i.e. of the estimate less its
    /// error bound (nothing counts while the bound is larger than the tolerance). Against the
    /// scenario's tolerance the position's own grid is left out too ([`TELEMETRY_GRID_M`]).
    pub fn goal(&self, now: Duration, tolerance: f64) -> (Vec2, f64) {
        let t = self
            .clock
            .last_sample()
            .or_else(|| self.clock.now(now))
            .unwrap_or(0.0);
        match self.picture.person(t) {
            Some((p, v, u)) if v[0].hypot(v[1]) > 1e-3 => {
                (p, self.goal_tolerance - u - TELEMETRY_GRID_M)
            }
            Some((p, _, u)) => (p, tolerance - u),
            None => (
                self.pilot.scenario_goal(),
                self.goal_tolerance - TELEMETRY_GRID_M,
            ),
        }
    }

    /// Watches the boat's distance to the vessels' reported hulls (no margin) at bridge time
    /// `now`.
    pub fn watch(&mut self, now: Duration, boat: Vec2) {
        let Some(t) = self.clock.now(now) else {
            return;
        };
        for tr in self.picture.tracks().iter().filter(|t| !t.sart) {
            let c = tr.position_at(t);
            let d = (boat[0] - c[0]).hypot(boat[1] - c[1]) - tr.radius_m;
            self.min_vessel_distance = Some(self.min_vessel_distance.map_or(d, |m| m.min(d)));
        }
    }

    /// What the report says.
    pub fn report(&self) -> MovingReport {
        MovingReport {
            ais_reports: self.picture.reports,
            ais_refused: self.picture.refused,
            tracks_dropped: self.picture.dropped,
            tracks: self
                .picture
                .tracks()
                .iter()
                .map(|t| (t.mmsi, t.sart))
                .collect(),
            replans: self.pilot.replans,
            blocked: self.pilot.blocked,
            guided_targets: self.targets_sent,
            min_vessel_distance_m: self.min_vessel_distance,
            person_fixes_s: self.picture.person_fix_times(),
            waits: self.pilot.waits,
            missed_meetings: self.pilot.missed,
        }
    }
}

/// A moving run's figures.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct MovingReport {
    /// AIS_VESSEL messages read.
    pub ais_reports: u64,
    /// AIS_VESSEL messages refused (no position, a bad MMSI).
    pub ais_refused: u64,
    /// Tracks dropped as stale.
    pub tracks_dropped: u64,
    /// The tracks held at the end: MMSI, and whether it is an AIS-SART.
    pub tracks: Vec<(u32, bool)>,
    /// Re-plans made.
    pub replans: u64,
    /// Re-plans that could not move on.
    pub blocked: u64,
    /// Mission control: GUIDED position targets sent.
    pub guided_targets: u64,
    /// Least distance from the boat's reported position to a vessel's reported hull (its AIS
    /// radius, no margin), predicted; the bridge's picture, not the truth, m.
    pub min_vessel_distance_m: Option<f64>,
    /// The vehicle times of the beacon's reports held for the person's estimate and their
    /// error bounds, s.
    pub person_fixes_s: Vec<(f64, f64)>,
    /// Re-plans that waited for the beacon's next report ([`Approach::Wait`]).
    pub waits: u64,
    /// Meetings given up for a wait (passed without arriving).
    pub missed_meetings: u64,
}

/// The point `dist` m along the polyline `points` (its last point when shorter).
pub fn along(points: &[Vec2], dist: f64) -> Option<Vec2> {
    let mut left = dist;
    for w in points.windows(2) {
        let l = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        if l >= left && l > 0.0 {
            let s = left / l;
            return Some([
                w[0][0] + s * (w[1][0] - w[0][0]),
                w[0][1] + s * (w[1][1] - w[0][1]),
            ]);
        }
        left -= l;
    }
    points.last().copied()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sitl::harbour::fixtures::{frame, started};
    use crate::sitl::harbour::{Harbour, SART_MMSI};
    use mavlink::dialects::ardupilotmega::MavMessage;

    /// The harbour mouth started at 0 and a picture that heard its first AIS (at 0 s).
    fn harbour_mouth_heard_at_start() -> (Scenario, Harbour, TrafficPicture) {
        let (sc, mut h) = started("moving-harbour-mouth.toml");
        let mut p = TrafficPicture::new(PictureConfig::default());
        heard(&mut h, &mut p, std::iter::once(0.0));
        (sc, h, p)
    }

    /// The sitl's AIS of a harbour (started at 0) read by a picture, at times `times`.
    fn heard(h: &mut Harbour, p: &mut TrafficPicture, times: impl Iterator<Item = f64>) {
        let f = frame();
        for t in times {
            for m in h.due_ais(t, &f) {
                if let MavMessage::AIS_VESSEL(a) = m {
                    p.on_ais(t, &f, &a, Source::Vehicle).unwrap();
                }
            }
        }
    }

    #[test]
    fn the_picture_predicts_the_sitls_traffic_and_person_within_ais_error() {
        let (_, mut h) = started("moving-harbour-mouth.toml");
        let mut p = TrafficPicture::new(PictureConfig::default());
        heard(&mut h, &mut p, (0..=5500).map(|k| k as f64 * 0.01));
        assert_eq!(p.tracks().len(), 3);
        assert_eq!(p.refused, 0);
        // 55 s on: the vessels reported at 50 s, the person at 0 s (once a minute)
        let now = 55.0;
        let vessels = p.vessels(now);
        assert_eq!(vessels.len(), 2);
        for (k, v) in vessels.iter().enumerate() {
            let (truth, _) = h.vessel_at(k, now);
            let c = v.position_at(0.0);
            let err = (c[0] - truth[0]).hypot(c[1] - truth[1]);
            let bound = position_uncertainty(5.0, 0.9);
            assert!(err <= bound, "vessel {k}: {err:.3} m > {bound:.3} m");
            // radius: the hull (2.5 m, 2 m) rounded up, the margin, the error bound
            let r = v.hull.cross_section(0.0).unwrap().bounding_radius();
            let hull = [3.0, 2.0][k]; // 2.5 m and 2 m, in whole metres up
            assert!(r >= hull + 1.0 + position_uncertainty(5.0, 0.0), "{r}");
        }
        let (person, drift, u) = p.person(now).unwrap();
        let truth = h.person_at(now).unwrap();
        let err = (person[0] - truth[0]).hypot(person[1] - truth[1]);
        assert!(err <= u, "person {err:.3} m > bound {u:.3} m");
        assert!(err > 0.2, "the 0.1-knot grid shows after 55 s: {err}");
        assert!((drift[1] - 0.51).abs() < 0.01, "{drift:?}");
        // the SART's entry sent again at 30 s with its age changed nothing (Old)
        let f = frame();
        let (_, mut again) = started("moving-harbour-mouth.toml");
        let mut q = TrafficPicture::new(PictureConfig::default());
        let first = again.due_ais(0.0, &f);
        let sart = first
            .iter()
            .find_map(|m| match m {
                MavMessage::AIS_VESSEL(a) if a.MMSI == SART_MMSI => Some(a.clone()),
                _ => None,
            })
            .unwrap();
        assert!(matches!(
            q.on_ais(0.0, &f, &sart, Source::Vehicle),
            Ok(AisUpdate::New(Track { sart: true, .. }))
        ));
        let mut resent = sart.clone();
        resent.tslc = 30;
        assert_eq!(
            q.on_ais(30.0, &f, &resent, Source::Vehicle),
            Ok(AisUpdate::Old)
        );
    }

    #[test]
    fn stale_tracks_time_out_and_the_operator_target_wins() {
        let (_, _, mut p) = harbour_mouth_heard_at_start();
        assert_eq!(p.tracks().len(), 3);
        // the re-planner's per-vessel state goes by MMSI, the SART is no vessel
        let mmsi = |k| u64::from(crate::sitl::harbour::vessel_mmsi(k));
        assert_eq!(p.vessel_keys(), vec![mmsi(0), mmsi(1)]);
        // vessels every 10 s: stale after 35 s; the SART after 210 s
        assert!(p.prune(35.0).is_empty());
        let gone = p.prune(35.1);
        assert_eq!(gone.len(), 2);
        assert_eq!(p.vessels(36.0).len(), 0);
        assert!(p.vessel_keys().is_empty());
        assert!(p.person(36.0).is_some());
        assert_eq!(p.prune(211.0).len(), 1);
        assert!(p.person(211.0).is_none());
        p.set_operator_target([10.0, 20.0]);
        assert_eq!(p.person(300.0), Some(([10.0, 20.0], [0.0, 0.0], 0.0)));
        // bad input is refused and counted, the picture stays as it was
        let m = AIS_VESSEL_DATA {
            MMSI: 269_000_000,
            ..AIS_VESSEL_DATA::DEFAULT
        };
        assert!(p
            .on_ais(300.0, &frame(), &m, Source::GroundStation)
            .is_err());
        assert_eq!(p.refused, 1);
    }

    #[test]
    fn the_vehicle_clock_runs_at_the_measured_rate() {
        let mut c = VehicleClock::default();
        let ms = Duration::from_millis;
        assert_eq!(c.now(ms(0)), None);
        // a SITL at 8×: 0.4 s of vehicle time per 50 ms
        for k in 0..=40 {
            c.sample(ms(50 * k), 0.4 * k as f64);
        }
        let t = c.now(ms(2025)).unwrap();
        assert!((t - 16.2).abs() < 1e-6, "{t}");
        // never more than 1 s past the last sample
        assert!((c.now(ms(9000)).unwrap() - 17.0).abs() < 1e-9);
        // a restart resets it
        c.sample(ms(3000), 0.1);
        assert!((c.now(ms(3000)).unwrap() - 0.1).abs() < 1e-9);
    }

    #[test]
    fn the_pilot_aims_at_the_meeting_point_and_goes_on_past_it() {
        let (sc, _, p) = harbour_mouth_heard_at_start();
        let mut pilot = MovingPilot::new(&sc, PictureConfig::default(), None).unwrap();
        assert!(pilot.due(0.0));
        let slot = pilot.replan(0.0, [8.0, 30.0], [0.0, 0.0], &p).clone();
        assert!(!pilot.due(0.1));
        assert!(pilot.due(0.2));
        // the person (52, 18) drifts east at 0.51 m/s: the boat heads east of them (to wait
        // for the beacon's next report where they will be)
        assert!(slot.aim[1] > 18.0 + 5.0, "{:?}", slot.aim);
        assert_eq!(slot.points[0], [8.0, 30.0]);
        let c = pilot.carrot().unwrap();
        let d = (c[0] - 8.0).hypot(c[1] - 30.0);
        let cfg = PictureConfig::default();
        assert!(d <= cfg.carrot_m + 0.05, "{c:?} {d}");
        let chord = (1..20)
            .map(|k| {
                let s = f64::from(k) / 20.0;
                rescue_core::guidance::distance_to_polyline(
                    &slot.points,
                    [8.0 + s * (c[0] - 8.0), 30.0 + s * (c[1] - 30.0)],
                )
            })
            .fold(0.0, f64::max);
        assert!(
            chord <= cfg.chord_m + 0.01 || d <= cfg.min_carrot_m + 0.01,
            "{chord} {d}"
        );
        assert_eq!(along(&[[0.0, 0.0], [1.0, 0.0]], 5.0), Some([1.0, 0.0]));
        assert_eq!(
            along(&[[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]], 3.0),
            Some([2.0, 1.0])
        );
    }

    #[test]
    fn the_pilot_waits_for_the_beacons_next_report_then_meets_the_person() {
        let (sc, mut h, mut p) = harbour_mouth_heard_at_start();
        let pilot = MovingPilot::new(&sc, PictureConfig::default(), None).unwrap();
        // one report: the meeting (about 58 s on) would rest on a speed on the 0.1-knot grid
        let (wait, how) = pilot.aim(0.0, [8.0, 30.0], &p);
        assert_eq!(how, Approach::Wait { until_s: 60.0 });
        let there = h.person_at(62.0).unwrap();
        let d = (wait[0] - there[0]).hypot(wait[1] - there[1]);
        assert!(
            d < 5.0 + p.person(0.0).unwrap().2 + 1e-9,
            "{wait:?} vs {there:?}"
        );
        assert!(p.person_bound_at(0.0, 58.0).unwrap() > 1.0);
        // after the report at 60 s the drift is pinned: the bound 5 s on is small
        heard(&mut h, &mut p, (1..=6100).map(|k| k as f64 * 0.01));
        let times: Vec<f64> = p.person_fix_times().iter().map(|f| f.0).collect();
        assert_eq!(times, vec![0.0, 60.0]);
        let (est, _, bound) = p.person(65.0).unwrap();
        let truth = h.person_at(65.0).unwrap();
        let err = (est[0] - truth[0]).hypot(est[1] - truth[1]);
        assert!(
            err <= bound && bound < 0.3,
            "error {err:.3} m, bound {bound:.3} m"
        );
        // from the waiting point the boat meets them under way
        let (meet, how) = pilot.aim(61.0, wait, &p);
        assert_eq!(how, Approach::Meet);
        let (e, _, _) = p.person(61.0).unwrap();
        assert!(
            (meet[0] - e[0]).hypot(meet[1] - e[1]) < 8.0,
            "{meet:?} {e:?}"
        );
        // the bound the bridge expects at the meeting with a report still to come: smaller
        // than without it
        assert!(p.person_bound_at(61.0, 130.0).unwrap() < p.person(130.0).unwrap().2);
    }
}
