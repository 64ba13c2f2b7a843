//! The simulated boat's physics and autopilot control laws.
//!
//! The vessel model (eqs 10-12), its thrusters (eq 13), the guidance loops and the thrust
//! allocation (eq 14) are all the core's: [`rescue_core::vessel`], [`rescue_core::thrusters`],
//! [`rescue_core::guidance`], [`rescue_core::allocation`]. The boat's autopilot follows
//! straight legs between mission items, which is what an autopilot does, with the core's safe
//! tracking law ([`Follower`]): the polyline of the legs ahead as a
//! [`rescue_core::guidance::TrackedPath`], its speed schedule from the vessel's capability
//! ([`rescue_core::safety::SpeedSchedule`]: slower *before* a sharp turn, stopped at a cusp
//! and at the last waypoint), LOS along it with a lookahead that shrinks with the curvature
//! ahead, and [`rescue_core::guidance::track_force`] for `T_d` (turning on the spot at a large
//! heading error), then the allocation into thrusts (the flow-field guidance of the paper lives
//! in the bridge's thruster control, not in the boat).

pub use rescue_core::allocation::Allocator;
pub use rescue_core::guidance::{GuidanceGains, GuidanceLaw};
pub use rescue_core::vessel::{rk4_step, wrap_angle, VesselParams, VesselState};

use rescue_core::guidance::{self, TrackedPath};
use rescue_core::safety::{ground_speed, SafetyConfig, SpeedSchedule};

/// Fraction of the cruise speed kept at a waypoint, so the boat still reaches its acceptance
/// circle inside the arrival ramp.
pub const APPROACH_FLOOR: f64 = 0.25;

/// The autopilot's guidance gains: the core's defaults with LOS following, largest lookahead
/// `Δ` (m), a heading loop of `ω = 2.5 rad/s` (the mission legs pass within a metre of
/// obstacles: the boat must turn onto them quickly), no current feed-forward (an autopilot does
/// not measure the water current) and no slow-down near obstacles (the boat does not know
/// them); the yaw-rate feed-forward from the legs' curvature 0.4 m ahead, the speed schedule's
/// default shares.
pub fn autopilot_gains(lookahead: f64) -> GuidanceGains {
    GuidanceGains {
        law: GuidanceLaw::Los,
        lookahead,
        heading_omega: 2.5,
        arrival_radius: 4.0,
        current_feedforward: false,
        slow_clearance: 0.0,
        ..GuidanceGains::default()
    }
}

/// The autopilot's path follower: the core's safe tracking law along the polyline of the legs
/// ahead (local NED, m), for one vessel at one cruise speed.
///
/// Every call: project the boat on the polyline; the scheduled speed
/// ([`TrackedPath::schedule`]: the least `sqrt(U_lim² + 2 a_d (Δs - U T_l))` over the points
/// ahead, `U_lim = min(U_c, r_t/|κ|)`, 0 at cusps and at the end); the LOS lookahead
/// `Δ = T_Δ U` (`T_Δ ≥ 4/ω`, within `[Δ_min, Δ]`, at most half the turn radius ahead) and the
/// speed no more than `ω Δ / 4`; course `χ_p - atan(e/Δ)`; the yaw-rate feed-forward `U κ`
/// [`GuidanceGains::preview`] m ahead; [`guidance::track_force`]. A boat stopped within 10 cm
/// of a cusp goes on along the leg after it; a boat past the end of the last leg comes about
/// and goes straight at its end. This is the law of the core's simulation
/// (`rescue_core::sim`) without what an autopilot does not know: the obstacles' clearance
/// and the water current.
#[derive(Clone, Debug)]
pub struct Follower {
    track: TrackedPath,
    segment: usize,
    sched: SpeedSchedule,
    stop_speed: f64,
}

impl Follower {
    /// Longest step between the followed points, m.
    pub const STEP: f64 = 0.2;
    /// Length at either end of a leg cut into steps of [`Follower::STEP`], m.
    pub const END: f64 = 10.0;
    /// Most points between the two ends of a leg.
    pub const MIDDLE: f64 = 200.0;

    /// Follows the legs through `points` at cruise speed `speed` (m/s) with vessel `p` and
    /// gains `g`: consecutive points closer than 1 cm merged, the legs cut into steps of at most
    /// [`Follower::STEP`] within [`Follower::END`] of their ends (the law reads the curvature
    /// and the speed limits point by point) and into at most [`Follower::MIDDLE`] steps between.
    pub fn new(p: &VesselParams, g: &GuidanceGains, points: &[[f64; 2]], speed: f64) -> Self {
        let sched = SpeedSchedule::new(p, speed, g.speed_gain, &g.schedule);
        let mut pts: Vec<[f64; 2]> = Vec::with_capacity(points.len());
        for &q in points {
            let Some(&l) = pts.last() else {
                pts.push(q);
                continue;
            };
            let d = (q[0] - l[0]).hypot(q[1] - l[1]);
            if d < 0.01 {
                continue;
            }
            // Steps of STEP within END of either end of the leg, where the curvature and the
            // speed limits change; between them at most MIDDLE points (a straight stretch has
            // none of either): a leg thousands of km long stays a few hundred points, not
            // millions (found by the vehicle fuzz target).
            let mut push = |a: f64, b: f64, n: usize| {
                for k in 1..=n {
                    let t = a + (b - a) * k as f64 / n as f64;
                    pts.push([l[0] + t * (q[0] - l[0]), l[1] + t * (q[1] - l[1])]);
                }
            };
            if d <= 2.0 * Self::END {
                push(0.0, 1.0, (d / Self::STEP).ceil() as usize);
            } else {
                let (e, n_end) = (Self::END / d, (Self::END / Self::STEP).ceil() as usize);
                let n_mid = ((d - 2.0 * Self::END) / Self::STEP)
                    .ceil()
                    .min(Self::MIDDLE);
                push(0.0, e, n_end);
                push(e, 1.0 - e, n_mid as usize);
                push(1.0 - e, 1.0, n_end);
            }
        }
        let n = pts.len();
        Self {
            track: TrackedPath::new(pts, vec![f64::INFINITY; n], true, &sched, g),
            segment: 0,
            sched,
            stop_speed: SafetyConfig::default().stop_speed,
        }
    }

    /// The same polyline at another cruise speed (a `DO_CHANGE_SPEED` on the way), from where
    /// this one is along it.
    pub fn with_speed(&self, p: &VesselParams, g: &GuidanceGains, speed: f64) -> Self {
        let sched = SpeedSchedule::new(p, speed, g.speed_gain, &g.schedule);
        let pts = self.track.points.clone();
        let n = pts.len();
        Self {
            track: TrackedPath::new(pts, vec![f64::INFINITY; n], true, &sched, g),
            segment: self.segment,
            sched,
            stop_speed: self.stop_speed,
        }
    }

    /// The polyline followed (merged points), m.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.track.points
    }

    /// The speed schedule (cruise speed, usable turn rate, design deceleration).
    pub fn schedule(&self) -> &SpeedSchedule {
        &self.sched
    }

    /// Desired force and moment `T_d = [X N, Y N, N N·m]` for a boat in state `s`.
    pub fn force(&mut self, p: &VesselParams, g: &GuidanceGains, s: &VesselState) -> [f64; 3] {
        let pos = [s.eta[0], s.eta[1]];
        let u_now = ground_speed(s);
        let cruise = self.sched.cruise;
        let window = 0.5 + u_now;
        let Some(mut pr) = self.track.project(pos, &mut self.segment, window) else {
            // a single point: straight at it, ramped down
            let to = self.track.points.first().copied().unwrap_or(pos);
            let d = (to[0] - pos[0]).hypot(to[1] - pos[1]);
            let sp = cruise * guidance::arrival_ramp(d, g.arrival_radius);
            let vd = if d > 1e-9 {
                [sp * (to[0] - pos[0]) / d, sp * (to[1] - pos[1]) / d]
            } else {
                [0.0; 2]
            };
            return guidance::desired_force(p, g, s, vd, [0.0; 2], 0.0).td;
        };
        if let Some(j) = self.track.cusp_ahead(pr.segment, pr.s, 0.1) {
            if u_now < self.stop_speed {
                self.segment = j + 1;
                if let Some(q) = self.track.project(pos, &mut self.segment, window) {
                    pr = q;
                }
            }
        }
        let end = self.track.points.last().copied().unwrap_or(pos);
        let d_end = (end[0] - pos[0]).hypot(end[1] - pos[1]);
        if pr.s >= self.track.length() - 1e-9 && d_end > 1.0 {
            // Past the end of the last leg: come about and go straight at its end, ramped down.
            let course = (end[1] - pos[1]).atan2(end[0] - pos[0]);
            let speed = (cruise * guidance::arrival_ramp(d_end, g.arrival_radius))
                .min(0.25 * guidance::heading_omega(p, g) * g.lookahead);
            return guidance::track_force(p, g, s, course, speed, [0.0; 2], 0.0).td;
        }
        let (u_sched, kappa, _) =
            self.track
                .schedule(&self.sched, pr.segment, pr.s, u_now, g.lookahead);
        let om = guidance::heading_omega(p, g);
        let t_la = g.lookahead_time.max(4.0 / om);
        let la = (t_la * u_sched.max(0.3 * cruise))
            .clamp(g.min_lookahead, g.lookahead)
            .min((0.5 / kappa.max(1e-9)).max(g.min_lookahead));
        let speed = u_sched
            .min(0.25 * om * la)
            .min(cruise * guidance::arrival_ramp(d_end, g.arrival_radius).max(0.15));
        let course = pr.course - (pr.cross_track / la).atan();
        let mut j = pr.segment;
        while j + 1 < self.track.points.len() && self.track.s[j] < pr.s + g.preview {
            j += 1;
        }
        let r_ff = (u_now * self.track.curvature[j]).clamp(-0.5, 0.5);
        guidance::track_force(p, g, s, course, speed, [0.0; 2], r_ff).td
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Per physics step: the boat's position (m) and speed over ground (m/s).
    type Log = Vec<([f64; 2], f64)>;

    /// Sails `path` from `s` until within 2 m of its end; returns the largest distance from the
    /// polyline and the log.
    fn sail(path: &[[f64; 2]], current: [f64; 2], mut s: VesselState) -> Option<(f64, Log)> {
        let p = VesselParams::otter();
        let g = autopilot_gains(2.0);
        let mut f = Follower::new(&p, &g, path, 2.0);
        let mut alloc = Allocator::new(&p.thrusters, rescue_core::allocation::DEFAULT_EPSILON)
            .expect("otter allocator");
        let mut worst: f64 = 0.0;
        let mut log = Vec::new();
        let end = *path.last().unwrap();
        for _ in 0..20_000 {
            let td = f.force(&p, &g, &s);
            let t = alloc.allocate(td).thrust;
            let tau = p.thrusters.generalized_force(&t);
            s = rk4_step(&p, &s, tau, current, 0.01);
            let pos = [s.eta[0], s.eta[1]];
            worst = worst.max(guidance::distance_to_polyline(path, pos));
            log.push((pos, ground_speed(&s)));
            if (pos[0] - end[0]).hypot(pos[1] - end[1]) < 2.0 {
                return Some((worst, log));
            }
        }
        None
    }

    #[test]
    fn reaches_a_waypoint_to_the_east() {
        let (worst, _) = sail(
            &[[0.0, 0.0], [20.0, 40.0]],
            [0.0; 2],
            VesselState::default(),
        )
        .expect("reached the waypoint");
        // starting 63° off the leg's course, the boat turns onto the leg (on the spot) without
        // a wide swing
        assert!(worst < 1.0, "cross-track {worst} m");
    }

    #[test]
    fn pulls_back_onto_the_leg() {
        // 8 m to starboard of a northbound leg, heading north, in a 0.2 m/s cross current
        let s = VesselState {
            eta: [0.0, 8.0, 0.0],
            nu: [1.0, 0.0, 0.0],
        };
        assert!(sail(&[[0.0, 0.0], [60.0, 0.0]], [0.0, 0.2], s).is_some());
    }

    #[test]
    fn a_leg_thousands_of_km_long_is_a_few_hundred_points_and_still_followed() {
        // a mission item on the other side of the world (the vehicle fuzz target's timeout:
        // 0.2 m steps over it took 15 s and 1.8 GB)
        let (p, g) = (VesselParams::otter(), autopilot_gains(2.0));
        let f = Follower::new(&p, &g, &[[0.0, 0.0], [1.0e7, 0.0], [1.0e7, 3.0e6]], 2.0);
        let n = f.points().len();
        assert!(n < 1000, "{n} points");
        // short legs keep their 0.2 m steps
        let f = Follower::new(&p, &g, &[[0.0, 0.0], [60.0, 0.0]], 2.0);
        assert_eq!(f.points().len(), 301);
        // a long leg is flown along its line, the corner at its end still slows the boat
        let s = VesselState {
            eta: [0.0, 2.0, 0.0],
            nu: [0.0; 3],
        };
        assert!(sail(&[[0.0, 0.0], [150.0, 0.0]], [0.0; 2], s).is_some());
    }

    #[test]
    fn past_the_end_of_the_leg_it_turns_back() {
        // beyond the waypoint, heading away: the boat comes about and reaches it
        let s = VesselState {
            eta: [25.0, 3.0, 0.0],
            nu: [1.5, 0.0, 0.0],
        };
        assert!(sail(&[[0.0, 0.0], [20.0, 0.0]], [0.0; 2], s).is_some());
    }

    #[test]
    fn slows_before_a_sharp_turn_not_after_it_and_holds_the_legs() {
        // north 30 m, then a 120° turn to the south-east: the schedule stops the boat at the
        // cusp (a turn of more than a right angle) and it turns on the spot there
        for (turn_deg, corner_speed) in [(60.0_f64, 0.8), (120.0, 0.1)] {
            let a = (180.0 - turn_deg).to_radians();
            let path = [
                [0.0, 0.0],
                [30.0, 0.0],
                [30.0 - 20.0 * a.cos(), 20.0 * a.sin()],
            ];
            let s = VesselState {
                eta: [0.0, 0.0, 0.0],
                nu: [0.0; 3],
            };
            let (worst, log) = sail(&path, [0.0; 2], s).expect("arrives");
            let cruise = log.iter().map(|l| l.1).fold(0.0, f64::max);
            assert!(cruise > 1.0, "cruise {cruise}");
            // 1 m before the corner it is already slow, and at the corner slower still
            let at = |x: f64| {
                log.iter()
                    .find(|l| l.0[0] >= x)
                    .map(|l| l.1)
                    .expect("passes")
            };
            let corner = log
                .iter()
                .min_by(|a, b| {
                    let d = |l: &([f64; 2], f64)| (l.0[0] - 30.0).hypot(l.0[1]);
                    d(a).total_cmp(&d(b))
                })
                .map(|l| l.1)
                .unwrap();
            assert!(at(29.0) < 0.8 * cruise, "{turn_deg}°: {} m/s", at(29.0));
            assert!(
                corner <= corner_speed,
                "{turn_deg}°: {corner} m/s at the corner"
            );
            assert!(worst < 0.5, "{turn_deg}°: {worst} m off the legs");
        }
    }
}
