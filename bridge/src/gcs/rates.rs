//! Are the streams the bridge asked for actually delivered? A pure monitor of message rates.
//!
//! An ArduPilot Rover forgets the intervals asked for with MAV_CMD_SET_MESSAGE_INTERVAL while it
//! boots (its streams start at the end of boot with their defaults, 1 Hz for a Rover), so a
//! request is never trusted: the delivered rate of each wanted stream is measured on the
//! vehicle's own clock (`time_boot_ms` of the messages, the clock the interval is counted in,
//! also under a SITL speed-up) over the last [`WINDOW`] of bridge time, and the stream is asked
//! for again when it falls below [`SHORT_FRACTION`] of what was asked (at most every
//! [`WINDOW`]).

use std::collections::VecDeque;
use std::time::Duration;

/// Window of bridge time over which a rate is measured; also the least time between two
/// requests for the same stream.
pub const WINDOW: Duration = Duration::from_secs(2);

/// A stream delivered at less than this fraction of the asked rate is asked for again.
pub const SHORT_FRACTION: f64 = 0.5;

#[derive(Debug, Clone)]
struct Stream {
    id: u32,
    hz: f64,
    requested_at: Option<Duration>,
    requests: u32,
    /// (bridge time, vehicle time s) of recent arrivals.
    arrivals: VecDeque<(Duration, f64)>,
}

/// One request to send: MAV_CMD_SET_MESSAGE_INTERVAL for `id` at `hz`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateRequest {
    /// Message id.
    pub id: u32,
    /// Wanted rate, Hz of vehicle time.
    pub hz: f64,
    /// Delivered rate when this is a repeat (None for the first request).
    pub delivered_hz: Option<f64>,
}

/// The rates of the wanted streams.
#[derive(Debug, Clone, Default)]
pub struct RateMonitor {
    streams: Vec<Stream>,
    /// Requests repeated because a stream was short.
    pub repeats: u32,
}

impl RateMonitor {
    /// Wants `streams` = (message id, Hz of vehicle time).
    pub fn new(streams: &[(u32, f64)]) -> Self {
        Self {
            streams: streams
                .iter()
                .map(|&(id, hz)| Stream {
                    id,
                    hz,
                    requested_at: None,
                    requests: 0,
                    arrivals: VecDeque::new(),
                })
                .collect(),
            repeats: 0,
        }
    }

    /// A message `id` with vehicle time `vehicle_s` arrived at bridge time `now`.
    pub fn on_message(&mut self, now: Duration, id: u32, vehicle_s: f64) {
        if let Some(s) = self.streams.iter_mut().find(|s| s.id == id) {
            if s.arrivals.back().is_some_and(|&(_, t)| vehicle_s < t - 0.5) {
                s.arrivals.clear(); // the vehicle's clock went back: a restart
            }
            s.arrivals.push_back((now, vehicle_s));
            while s
                .arrivals
                .front()
                .is_some_and(|&(at, _)| now.saturating_sub(at) > WINDOW)
            {
                s.arrivals.pop_front();
            }
        }
    }

    /// The rate of `id` delivered over the last [`WINDOW`] before `now`, Hz of vehicle time
    /// (0 with fewer than two messages in the window).
    pub fn delivered_hz(&self, id: u32, now: Duration) -> Option<f64> {
        let s = self.streams.iter().find(|s| s.id == id)?;
        let recent: Vec<f64> = s
            .arrivals
            .iter()
            .filter(|(at, _)| now.saturating_sub(*at) <= WINDOW)
            .map(|&(_, t)| t)
            .collect();
        Some(match (recent.first(), recent.last()) {
            (Some(a), Some(b)) if recent.len() >= 2 && b > a => (recent.len() - 1) as f64 / (b - a),
            _ => 0.0,
        })
    }

    /// The wanted rate of `id`, Hz.
    pub fn wanted_hz(&self, id: u32) -> Option<f64> {
        self.streams.iter().find(|s| s.id == id).map(|s| s.hz)
    }

    /// The requests due at `now`: a stream never asked for, or one asked for at least
    /// [`WINDOW`] ago and delivered at less than [`SHORT_FRACTION`] of its rate.
    pub fn due(&mut self, now: Duration) -> Vec<RateRequest> {
        let mut out = Vec::new();
        for i in 0..self.streams.len() {
            let (id, hz, at) = {
                let s = &self.streams[i];
                (s.id, s.hz, s.requested_at)
            };
            let delivered = match at {
                None => None,
                Some(t) if now.saturating_sub(t) < WINDOW => continue,
                Some(_) => {
                    let d = self.delivered_hz(id, now).unwrap_or(0.0);
                    if d >= SHORT_FRACTION * hz {
                        continue;
                    }
                    Some(d)
                }
            };
            let s = &mut self.streams[i];
            s.requested_at = Some(now);
            s.requests += 1;
            if delivered.is_some() {
                self.repeats += 1;
            }
            out.push(RateRequest {
                id,
                hz,
                delivered_hz: delivered,
            });
        }
        out
    }

    /// Forgets the requests (the vehicle restarted: ask again at once).
    pub fn reset(&mut self) {
        for s in &mut self.streams {
            s.requested_at = None;
            s.arrivals.clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn asks_once_then_again_when_the_vehicle_resets_its_streams() {
        let ms = Duration::from_millis;
        let mut m = RateMonitor::new(&[(32, 20.0)]);
        let first = m.due(ms(0));
        assert_eq!(first.len(), 1);
        assert_eq!(first[0].delivered_hz, None);
        // 20 Hz of vehicle time delivered at speed-up 4 (5 ms apart in bridge time)
        let mut wall = 0u64;
        for k in 0..400 {
            wall = 100 + k * 12;
            m.on_message(ms(wall), 32, k as f64 * 0.05);
        }
        let d = m.delivered_hz(32, ms(wall)).unwrap();
        assert!((d - 20.0).abs() < 1e-6, "{d}");
        assert!(m.due(ms(wall)).is_empty(), "delivered as asked");
        // the vehicle resets its streams to 1 Hz
        let t0 = 400.0 * 0.05;
        for k in 0..10 {
            wall += 250;
            m.on_message(ms(wall), 32, t0 + k as f64);
        }
        let d = m.delivered_hz(32, ms(wall)).unwrap();
        assert!((d - 1.0).abs() < 1e-9, "{d}");
        let again = m.due(ms(wall));
        assert_eq!(again.len(), 1);
        assert!(again[0].delivered_hz.unwrap() < 2.0);
        assert_eq!(m.repeats, 1);
        // not again within the window
        assert!(m.due(ms(wall + 100)).is_empty());
        // silence counts as 0 Hz
        assert!((m.delivered_hz(32, ms(wall + 10_000)).unwrap()).abs() < 1e-12);
    }
}
