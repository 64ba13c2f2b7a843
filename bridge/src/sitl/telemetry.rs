//! Telemetry scheduling: which message is due when, changed by `MAV_CMD_SET_MESSAGE_INTERVAL`.
//!
//! Intervals run on the simulated clock, as ArduPilot's SITL does (at `--speedup K` a 4 Hz
//! stream arrives 4·K times per wall-clock second, so a ground station sees the boat move at
//! simulated rate), except that no stream is sent more often than [`MAX_WALL_RATE_HZ`] of
//! wall-clock time, and HEARTBEAT, which a ground station uses to watch the link, stays at 1 Hz
//! of wall-clock time.

use std::time::Duration;

/// No stream goes out more often than this per wall-clock second, Hz.
pub const MAX_WALL_RATE_HZ: f64 = 50.0;

/// Message ids of the streams the boat sends.
pub mod ids {
    /// HEARTBEAT
    pub const HEARTBEAT: u32 = 0;
    /// SYS_STATUS
    pub const SYS_STATUS: u32 = 1;
    /// SYSTEM_TIME
    pub const SYSTEM_TIME: u32 = 2;
    /// GPS_RAW_INT
    pub const GPS_RAW_INT: u32 = 24;
    /// ATTITUDE
    pub const ATTITUDE: u32 = 30;
    /// LOCAL_POSITION_NED
    pub const LOCAL_POSITION_NED: u32 = 32;
    /// GLOBAL_POSITION_INT
    pub const GLOBAL_POSITION_INT: u32 = 33;
    /// SERVO_OUTPUT_RAW
    pub const SERVO_OUTPUT_RAW: u32 = 36;
    /// MISSION_CURRENT
    pub const MISSION_CURRENT: u32 = 42;
    /// VFR_HUD
    pub const VFR_HUD: u32 = 74;
    /// AUTOPILOT_VERSION
    pub const AUTOPILOT_VERSION: u32 = 148;
    /// HOME_POSITION
    pub const HOME_POSITION: u32 = 242;
    /// GPS_GLOBAL_ORIGIN
    pub const GPS_GLOBAL_ORIGIN: u32 = 49;
    /// EKF_STATUS_REPORT
    pub const EKF_STATUS_REPORT: u32 = 193;
}

/// The default streams and their rates (Hz of simulated time), close to ArduPilot's SR defaults.
pub const DEFAULT_STREAMS: &[(u32, f64)] = &[
    (ids::SYS_STATUS, 1.0),
    (ids::SYSTEM_TIME, 1.0),
    (ids::GPS_RAW_INT, 2.0),
    (ids::ATTITUDE, 10.0),
    (ids::LOCAL_POSITION_NED, 5.0),
    (ids::GLOBAL_POSITION_INT, 5.0),
    (ids::SERVO_OUTPUT_RAW, 2.0),
    (ids::MISSION_CURRENT, 1.0),
    (ids::VFR_HUD, 4.0),
    (ids::HOME_POSITION, 0.5),
    (ids::EKF_STATUS_REPORT, 1.0),
];

/// The streams of an ArduPilot Rover on its first link with its default SRn_ rates (every
/// stream group at 1 Hz: `AP_MAV_DEFAULT_STREAM_RATE_*` for Rover), used by the strict boot.
/// A rate of 0 is a message the boat sends on request (or once, when it changes) only.
pub const ARDUPILOT_STREAMS: &[(u32, f64)] = &[
    (ids::SYS_STATUS, 1.0),
    (ids::SYSTEM_TIME, 1.0),
    (ids::GPS_RAW_INT, 1.0),
    (ids::ATTITUDE, 1.0),
    (ids::LOCAL_POSITION_NED, 1.0),
    (ids::GLOBAL_POSITION_INT, 1.0),
    (ids::SERVO_OUTPUT_RAW, 1.0),
    (ids::MISSION_CURRENT, 1.0),
    (ids::VFR_HUD, 1.0),
    (ids::HOME_POSITION, 0.0),
    (ids::EKF_STATUS_REPORT, 1.0),
];

/// Messages the boat can send at all (the streams, HEARTBEAT and AUTOPILOT_VERSION).
pub fn can_send(id: u32) -> bool {
    id == ids::HEARTBEAT
        || id == ids::AUTOPILOT_VERSION
        || id == ids::GPS_GLOBAL_ORIGIN
        || DEFAULT_STREAMS.iter().any(|(i, _)| *i == id)
}

#[derive(Debug, Clone, PartialEq)]
struct Stream {
    id: u32,
    default_interval: Option<Duration>,
    interval: Option<Duration>,
    next_sim: Duration,
    last_wall: Option<Duration>,
}

/// The telemetry schedule.
#[derive(Debug, Clone, PartialEq)]
pub struct Scheduler {
    streams: Vec<Stream>,
    next_heartbeat_wall: Duration,
}

/// The answer to a SET_MESSAGE_INTERVAL request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IntervalResult {
    /// Applied.
    Accepted,
    /// Not a message this boat can stream.
    Unsupported,
    /// A bad interval value.
    Denied,
}

impl Default for Scheduler {
    fn default() -> Self {
        Self::new()
    }
}

impl Scheduler {
    /// The default streams, all due at once.
    pub fn new() -> Self {
        Self::with_streams(DEFAULT_STREAMS)
    }

    /// The streams of `table` (id, Hz; 0 Hz: off until asked for), all due at once.
    pub fn with_streams(table: &[(u32, f64)]) -> Self {
        let streams = table
            .iter()
            .map(|&(id, hz)| {
                let iv = (hz > 0.0).then(|| Duration::from_secs_f64(1.0 / hz));
                Stream {
                    id,
                    default_interval: iv,
                    interval: iv,
                    next_sim: Duration::ZERO,
                    last_wall: None,
                }
            })
            .collect();
        Self {
            streams,
            next_heartbeat_wall: Duration::ZERO,
        }
    }

    /// MAV_CMD_SET_MESSAGE_INTERVAL: `interval_us` > 0 sets it, 0 restores the default, -1
    /// stops the stream.
    pub fn set_interval(&mut self, id: u32, interval_us: f32, now_sim: Duration) -> IntervalResult {
        if !can_send(id) || id == ids::HEARTBEAT || id == ids::AUTOPILOT_VERSION {
            return IntervalResult::Unsupported;
        }
        if !interval_us.is_finite() || (interval_us < 0.0 && interval_us != -1.0) {
            return IntervalResult::Denied;
        }
        let Some(s) = self.streams.iter_mut().find(|s| s.id == id) else {
            return IntervalResult::Unsupported;
        };
        s.interval = if interval_us == -1.0 {
            None
        } else if interval_us == 0.0 {
            s.default_interval
        } else {
            // an interval too long for a Duration (3e38 µs) is refused, never a panic (found
            // by the vehicle fuzz target: one such command killed the boat)
            match Duration::try_from_secs_f64(f64::from(interval_us) * 1e-6) {
                Ok(d) => Some(d.max(Duration::from_millis(1))),
                Err(_) => return IntervalResult::Denied,
            }
        };
        s.next_sim = now_sim;
        IntervalResult::Accepted
    }

    /// Every stream back to its default interval (what an ArduPilot does when its streams
    /// start at the end of boot: intervals asked for before are forgotten).
    pub fn reset_to_defaults(&mut self, now_sim: Duration) {
        for s in &mut self.streams {
            s.interval = s.default_interval;
            s.next_sim = now_sim;
        }
    }

    /// The interval of a stream, if it is on.
    pub fn interval(&self, id: u32) -> Option<Duration> {
        self.streams
            .iter()
            .find(|s| s.id == id)
            .and_then(|s| s.interval)
    }

    /// The ids due at simulated time `now_sim` and wall time `now_wall`, marking them sent.
    pub fn due(&mut self, now_sim: Duration, now_wall: Duration) -> Vec<u32> {
        let mut out = Vec::new();
        if now_wall >= self.next_heartbeat_wall {
            out.push(ids::HEARTBEAT);
            self.next_heartbeat_wall = now_wall + Duration::from_secs(1);
        }
        let min_wall = Duration::from_secs_f64(1.0 / MAX_WALL_RATE_HZ);
        for s in &mut self.streams {
            let Some(iv) = s.interval else { continue };
            if now_sim < s.next_sim {
                continue;
            }
            if let Some(last) = s.last_wall {
                if now_wall.saturating_sub(last) < min_wall {
                    continue;
                }
            }
            out.push(s.id);
            s.last_wall = Some(now_wall);
            // the next slot after now (no burst of catch-up messages after a stall)
            s.next_sim += iv;
            if s.next_sim <= now_sim {
                s.next_sim = now_sim + iv;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(s: &mut Scheduler, id: u32, sim_per_wall: f64, wall_s: f64) -> usize {
        let step = Duration::from_millis(10);
        let mut n = 0;
        let mut wall = Duration::ZERO;
        while wall.as_secs_f64() < wall_s {
            let sim = Duration::from_secs_f64(wall.as_secs_f64() * sim_per_wall);
            n += s.due(sim, wall).iter().filter(|&&i| i == id).count();
            wall += step;
        }
        n
    }

    #[test]
    fn default_rates_in_simulated_time() {
        let mut s = Scheduler::new();
        assert_eq!(count(&mut s, ids::GLOBAL_POSITION_INT, 1.0, 10.0), 50);
        let mut s = Scheduler::new();
        assert_eq!(count(&mut s, ids::HEARTBEAT, 1.0, 10.0), 10);
    }

    #[test]
    fn speedup_scales_streams_but_not_heartbeat_and_caps_wall_rate() {
        let mut s = Scheduler::new();
        // 5 Hz × speed-up 4 = 20 Hz of wall time
        let n = count(&mut s, ids::GLOBAL_POSITION_INT, 4.0, 10.0);
        assert!((195..=205).contains(&n), "{n}");
        let mut s = Scheduler::new();
        assert_eq!(count(&mut s, ids::HEARTBEAT, 4.0, 10.0), 10);
        // 10 Hz × 20 = 200 Hz would exceed the cap
        let mut s = Scheduler::new();
        let n = count(&mut s, ids::ATTITUDE, 20.0, 10.0);
        assert!((450..=501).contains(&n), "{n}");
    }

    #[test]
    fn set_message_interval() {
        let mut s = Scheduler::new();
        let z = Duration::ZERO;
        assert_eq!(
            s.set_interval(ids::LOCAL_POSITION_NED, 50_000.0, z),
            IntervalResult::Accepted
        );
        assert_eq!(
            s.interval(ids::LOCAL_POSITION_NED),
            Some(Duration::from_millis(50))
        );
        assert_eq!(count(&mut s, ids::LOCAL_POSITION_NED, 1.0, 2.0), 40);
        assert_eq!(
            s.set_interval(ids::LOCAL_POSITION_NED, -1.0, z),
            IntervalResult::Accepted
        );
        assert_eq!(count(&mut s, ids::LOCAL_POSITION_NED, 1.0, 2.0), 0);
        assert_eq!(
            s.set_interval(ids::LOCAL_POSITION_NED, 0.0, z),
            IntervalResult::Accepted
        );
        assert_eq!(
            s.interval(ids::LOCAL_POSITION_NED),
            Some(Duration::from_millis(200))
        );
        assert_eq!(s.set_interval(9999, 1e5, z), IntervalResult::Unsupported);
        assert_eq!(
            s.set_interval(ids::VFR_HUD, -5.0, z),
            IntervalResult::Denied
        );
        assert_eq!(
            s.set_interval(ids::VFR_HUD, f32::NAN, z),
            IntervalResult::Denied
        );
    }
}
