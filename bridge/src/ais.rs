//! AIS over MAVLink: `AIS_VESSEL` (common, id 301) as an ArduPilot with an AIS receiver
//! forwards what it decodes (`AP_AIS`), both ways: [`AisReport::to_message`] for the simulated
//! boat, [`AisReport::from_message`] for the bridge.
//!
//! **What the fields mean.** An AIS position report (ITU-R M.1371 message 1-3) carries the
//! position in 1/10000 minute (≈ 0.19 m of latitude), speed over ground in 0.1 knot (1023: not
//! available, 1022: 102.2 knots or more), course over ground in 0.1° (3600: not available), the
//! true heading in whole degrees (511: not available) and the rate of turn; the static report
//! (message 5) the distances from the position's reference point to the bow, stern, port and
//! starboard sides in whole metres (511 m and 63 m meaning "that or more", 0 unknown), the name
//! and call sign. ArduPilot keeps one entry per MMSI and sends it as `AIS_VESSEL`: `lat`/`lon` in
//! degrees × 1e7, `COG` in cdeg (0 when not valid), `heading` in cdeg (the AIS whole degrees
//! × 100, so 51100 when not available), `velocity` in cm/s, `turn_rate` in cdeg/s, `tslc` the age
//! of the entry in seconds, and `flags` saying which fields hold data
//! (`AIS_FLAGS_VALID_COG`, `_VALID_VELOCITY`, `_HIGH_VELOCITY`, `_VALID_TURN_RATE`,
//! `_VALID_DIMENSIONS` with `_LARGE_*_DIMENSION`, `_VALID_NAME`, `_VALID_CALLSIGN`,
//! `_POSITION_ACCURACY`). [`AisReport::to_message`] rounds every value to these resolutions, so
//! a receiver sees what a real one would; [`AisReport::from_message`] reads only what the flags
//! say is valid.
//!
//! **AIS-SART.** A search-and-rescue transmitter (a person in the water's beacon) has an MMSI
//! `970xxyyyy` ([`is_sart`]), navigational status 14 (`AIS_NAV_STATUS_AIS_SART`), no
//! dimensions, and transmits a burst of position reports once a minute ([`SART_INTERVAL_S`]).
//!
//! **Reporting intervals** of a class A transponder ([`class_a_interval`], ITU-R M.1371-5,
//! Table 1): 3 min at anchor or moored below 3 knots, 10 s up to 14 knots (3⅓ s while changing
//! course), 6 s up to 23 knots (2 s changing course), 2 s above.

use mavlink::dialects::ardupilotmega::{AisFlags, AisNavStatus, AisType, AIS_VESSEL_DATA};

use crate::geo::Geodetic;

/// Metres per second in one knot.
pub const KNOT: f64 = 1852.0 / 3600.0;

/// An AIS-SART transmits a burst once per minute, s.
pub const SART_INTERVAL_S: f64 = 60.0;

/// The MMSI block of AIS-SARTs: `970xxyyyy` (xx manufacturer, yyyy sequence number).
pub const SART_MMSI_BLOCK: u32 = 970;

/// Whether `mmsi` is an AIS-SART's (`970xxyyyy`).
pub fn is_sart(mmsi: u32) -> bool {
    mmsi / 1_000_000 == SART_MMSI_BLOCK
}

/// Seconds between position reports of a class A transponder at `sog_mps` (m/s over ground):
/// `changing_course` while it turns, `moored` at anchor or moored (ITU-R M.1371-5, Table 1).
pub fn class_a_interval(sog_mps: f64, changing_course: bool, moored: bool) -> f64 {
    let kn = sog_mps.abs() / KNOT;
    match () {
        _ if moored && kn <= 3.0 => 180.0,
        _ if kn <= 14.0 => {
            if changing_course {
                10.0 / 3.0
            } else {
                10.0
            }
        }
        _ if kn <= 23.0 => {
            if changing_course {
                2.0
            } else {
                6.0
            }
        }
        _ => 2.0,
    }
}

/// Why an `AIS_VESSEL` cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AisError {
    /// No usable position (0/0, or AIS's "not available" 91°/181°, or out of range).
    #[error("AIS_VESSEL MMSI {mmsi}: no usable position (lat {lat_e7}, lon {lon_e7} × 1e-7°)")]
    NoPosition {
        /// The vessel.
        mmsi: u32,
        /// Latitude, degrees × 1e7.
        lat_e7: i32,
        /// Longitude, degrees × 1e7.
        lon_e7: i32,
    },
    /// An MMSI is nine decimal digits, and not 0.
    #[error("AIS_VESSEL MMSI {mmsi}: not a nine-digit MMSI")]
    BadMmsi {
        /// The MMSI received.
        mmsi: u32,
    },
}

/// One vessel's AIS entry in physical units (a field is `None` where AIS says "not available").
#[derive(Debug, Clone, PartialEq)]
pub struct AisReport {
    /// Maritime Mobile Service Identity, nine digits.
    pub mmsi: u32,
    /// Position of the reference point (altitude unused).
    pub position: Geodetic,
    /// Course over ground, degrees from north towards east.
    pub cog_deg: Option<f64>,
    /// Speed over ground, m/s (`Some(f64::INFINITY)`-free: a high-speed flag reads as 52.6 m/s).
    pub sog_mps: Option<f64>,
    /// True heading, degrees.
    pub heading_deg: Option<f64>,
    /// Rate of turn, degrees per second (positive to starboard).
    pub turn_rate_dps: Option<f64>,
    /// Distances from the reference point to bow, stern, port and starboard, m.
    pub dimensions_m: Option<[f64; 4]>,
    /// Navigational status.
    pub nav_status: AisNavStatus,
    /// The vessel's name.
    pub name: Option<String>,
    /// Position accuracy better than 10 m.
    pub high_accuracy: bool,
    /// Age of the information when sent (`tslc`), s.
    pub age_s: f64,
}

/// Rounds to a grid step.
fn grid(v: f64, step: f64) -> f64 {
    (v / step).round() * step
}

/// A name in the AIS 6-bit character set (upper case letters, digits, space and
/// `!"#$%&'()*+,-./:;<=>?[\]^_`), 20 characters at most, trailing spaces cut.
pub fn ais_name(text: &str) -> String {
    let s: String = text
        .chars()
        .map(|c| c.to_ascii_uppercase())
        .map(|c| {
            if (' '..='_').contains(&c) && c != '@' {
                c
            } else {
                ' '
            }
        })
        .take(20)
        .collect();
    s.trim_end().to_string()
}

impl AisReport {
    /// An AIS-SART's position report (status 14, no dimensions, name or heading, accurate
    /// position, sent fresh): at `position`, drifting at `velocity` (NED, m/s; its course only
    /// when it moves).
    pub fn sart(mmsi: u32, position: Geodetic, velocity: [f64; 2]) -> Self {
        let sog = velocity[0].hypot(velocity[1]);
        Self {
            mmsi,
            position,
            cog_deg: (sog > 1e-6).then(|| {
                velocity[1]
                    .atan2(velocity[0])
                    .to_degrees()
                    .rem_euclid(360.0)
            }),
            sog_mps: Some(sog),
            heading_deg: None,
            turn_rate_dps: None,
            dimensions_m: None,
            nav_status: AisNavStatus::AIS_NAV_STATUS_AIS_SART,
            name: None,
            high_accuracy: true,
            age_s: 0.0,
        }
    }

    /// The entry as an ArduPilot forwards it: every value on its AIS grid (see the module docs),
    /// the flags saying what is valid.
    pub fn to_message(&self) -> AIS_VESSEL_DATA {
        let mut flags = AisFlags::empty();
        if self.high_accuracy {
            flags |= AisFlags::AIS_FLAGS_POSITION_ACCURACY;
        }
        // position: 1/10000 minute = 1/600000 degree
        let lat = grid(self.position.lat_deg, 1.0 / 600_000.0);
        let lon = grid(self.position.lon_deg, 1.0 / 600_000.0);
        let lat_e7 = (lat * 1e7).round() as i32;
        let lon_e7 = (lon * 1e7).round() as i32;
        // course: 0.1°, forwarded in cdeg; 0 when not available
        let cog = match self.cog_deg.filter(|c| c.is_finite()) {
            Some(c) => {
                flags |= AisFlags::AIS_FLAGS_VALID_COG;
                ((c.rem_euclid(360.0) * 10.0).round() as u16 % 3600) * 10
            }
            None => 0,
        };
        // speed: 0.1 knot (1022 = 102.2 knots or more), forwarded in cm/s
        let velocity = match self.sog_mps.filter(|s| s.is_finite()) {
            Some(s) => {
                flags |= AisFlags::AIS_FLAGS_VALID_VELOCITY;
                let units = (s.max(0.0) / KNOT * 10.0).round().min(1022.0);
                if units >= 1022.0 {
                    flags |= AisFlags::AIS_FLAGS_HIGH_VELOCITY;
                }
                (units * 0.1 * KNOT * 100.0) as u16 // truncated, as ArduPilot converts
            }
            None => 0,
        };
        // heading: whole degrees, 511 = not available, forwarded × 100
        let heading = match self.heading_deg.filter(|h| h.is_finite()) {
            Some(h) => (h.rem_euclid(360.0).round() as u16 % 360) * 100,
            None => 511 * 100,
        };
        let turn_rate = match self.turn_rate_dps.filter(|r| r.is_finite()) {
            Some(r) => {
                flags |= AisFlags::AIS_FLAGS_VALID_TURN_RATE;
                (r * 100.0).round().clamp(-126.0, 126.0) as i8
            }
            None => 0,
        };
        let (mut bow, mut stern, mut port, mut starboard) = (0u16, 0u16, 0u8, 0u8);
        if let Some(d) = self.dimensions_m {
            // whole metres, rounded up so the reported box holds the hull
            let m = |v: f64| v.max(0.0).ceil();
            let (b, s, p, sb) = (m(d[0]), m(d[1]), m(d[2]), m(d[3]));
            if b > 0.0 && s > 0.0 && p > 0.0 && sb > 0.0 {
                flags |= AisFlags::AIS_FLAGS_VALID_DIMENSIONS;
                bow = b.min(511.0) as u16;
                stern = s.min(511.0) as u16;
                port = p.min(63.0) as u8;
                starboard = sb.min(63.0) as u8;
                for (v, lim, f) in [
                    (
                        f64::from(bow),
                        511.0,
                        AisFlags::AIS_FLAGS_LARGE_BOW_DIMENSION,
                    ),
                    (
                        f64::from(stern),
                        511.0,
                        AisFlags::AIS_FLAGS_LARGE_STERN_DIMENSION,
                    ),
                    (
                        f64::from(port),
                        63.0,
                        AisFlags::AIS_FLAGS_LARGE_PORT_DIMENSION,
                    ),
                    (
                        f64::from(starboard),
                        63.0,
                        AisFlags::AIS_FLAGS_LARGE_STARBOARD_DIMENSION,
                    ),
                ] {
                    if v >= lim {
                        flags |= f;
                    }
                }
            }
        }
        let name = self.name.as_deref().map(ais_name).unwrap_or_default();
        if !name.is_empty() {
            flags |= AisFlags::AIS_FLAGS_VALID_NAME;
        }
        AIS_VESSEL_DATA {
            MMSI: self.mmsi,
            lat: lat_e7,
            lon: lon_e7,
            COG: cog,
            heading,
            velocity,
            dimension_bow: bow,
            dimension_stern: stern,
            tslc: self.age_s.clamp(0.0, f64::from(u16::MAX)) as u16,
            flags,
            turn_rate,
            navigational_status: self.nav_status,
            mavtype: AisType::AIS_TYPE_UNKNOWN,
            dimension_port: port,
            dimension_starboard: starboard,
            callsign: "".into(),
            name: name.as_str().into(),
        }
    }

    /// Reads an `AIS_VESSEL`: only the fields its flags say are valid (see the module docs).
    /// Fails without a usable position or MMSI.
    pub fn from_message(m: &AIS_VESSEL_DATA) -> Result<Self, AisError> {
        if m.MMSI == 0 || m.MMSI > 999_999_999 {
            return Err(AisError::BadMmsi { mmsi: m.MMSI });
        }
        let (lat, lon) = (f64::from(m.lat) * 1e-7, f64::from(m.lon) * 1e-7);
        if (m.lat == 0 && m.lon == 0)
            || !(-90.0..=90.0).contains(&lat)
            || !(-180.0..=180.0).contains(&lon)
        {
            return Err(AisError::NoPosition {
                mmsi: m.MMSI,
                lat_e7: m.lat,
                lon_e7: m.lon,
            });
        }
        let f = m.flags;
        let cog_deg = (f.contains(AisFlags::AIS_FLAGS_VALID_COG) && m.COG < 36_000)
            .then(|| f64::from(m.COG) / 100.0);
        let sog_mps = f.contains(AisFlags::AIS_FLAGS_VALID_VELOCITY).then(|| {
            if f.contains(AisFlags::AIS_FLAGS_HIGH_VELOCITY) {
                (f64::from(m.velocity) / 100.0).max(102.2 * KNOT)
            } else {
                f64::from(m.velocity) / 100.0
            }
        });
        let heading_deg = (m.heading < 36_000).then(|| f64::from(m.heading) / 100.0);
        let turn_rate_dps = (f.contains(AisFlags::AIS_FLAGS_VALID_TURN_RATE)
            && !f.contains(AisFlags::AIS_FLAGS_TURN_RATE_SIGN_ONLY))
        .then(|| f64::from(m.turn_rate) / 100.0);
        let dimensions_m = f.contains(AisFlags::AIS_FLAGS_VALID_DIMENSIONS).then(|| {
            [
                f64::from(m.dimension_bow),
                f64::from(m.dimension_stern),
                f64::from(m.dimension_port),
                f64::from(m.dimension_starboard),
            ]
        });
        let name = if f.contains(AisFlags::AIS_FLAGS_VALID_NAME) {
            let raw: [u8; 20] = m.name.into();
            let end = raw.iter().position(|&b| b == 0).unwrap_or(raw.len());
            let s = String::from_utf8_lossy(&raw[..end]).trim_end().to_string();
            (!s.is_empty()).then_some(s)
        } else {
            None
        };
        Ok(Self {
            mmsi: m.MMSI,
            position: Geodetic {
                lat_deg: lat,
                lon_deg: lon,
                alt_m: 0.0,
            },
            cog_deg,
            sog_mps,
            heading_deg,
            turn_rate_dps,
            dimensions_m,
            nav_status: m.navigational_status,
            name,
            high_accuracy: f.contains(AisFlags::AIS_FLAGS_POSITION_ACCURACY),
            age_s: f64::from(m.tslc),
        })
    }

    /// Whether this is an AIS-SART: its MMSI block, or the navigational status 14.
    pub fn is_sart(&self) -> bool {
        is_sart(self.mmsi) || self.nav_status == AisNavStatus::AIS_NAV_STATUS_AIS_SART
    }

    /// Velocity over ground `[north, east]` from course and speed, m/s (`None` unless both are
    /// valid; a vessel at 0 knots has no course and is at rest).
    pub fn velocity_ned(&self) -> Option<[f64; 2]> {
        match (self.sog_mps, self.cog_deg) {
            (Some(s), Some(c)) => {
                let (sn, cs) = c.to_radians().sin_cos();
                Some([s * cs, s * sn])
            }
            (Some(s), None) => (s == 0.0).then_some([0.0, 0.0]),
            _ => None,
        }
    }

    /// Radius of a circle about the reference point holding the hull: the largest of the four
    /// distances (without a heading, as ArduPilot's avoidance database takes it), m.
    pub fn hull_radius_m(&self) -> Option<f64> {
        self.dimensions_m
            .map(|d| d.iter().copied().fold(0.0_f64, f64::max))
    }
}

/// Bound on the error of an AIS position in a local NED frame, per axis, m: half the 1/10000
/// minute grid (at most 0.0931 m of latitude on WGS84, less of longitude) plus the 1e-7°
/// rounding of `AIS_VESSEL` (0.0056 m).
pub const POSITION_HALF_GRID_M: f64 = 0.1;

/// The fastest a person in the water is taken to drift when a report gives no course or speed,
/// m/s (4 knots: more than any tidal stream in a harbour).
pub const MAX_DRIFT_MPS: f64 = 2.0;

/// Bound, per NED axis, on the error of the velocity an AIS report gives at `sog` m/s: half a
/// 0.1-knot step plus the cm/s truncation, and half a 0.1° step of the course, m/s.
pub fn velocity_half_width(sog: f64) -> f64 {
    let speed = 0.05 * KNOT + 0.01;
    speed + (sog + speed) * 0.05_f64.to_radians()
}

/// One position report of a drifting target in a local NED frame (an AIS-SART's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriftFix {
    /// Time of the report, s ...
    pub at_s: f64,
    /// ... to within this, s.
    pub time_error_s: f64,
    /// Reported position `[north, east]`, m (within [`POSITION_HALF_GRID_M`] per axis).
    pub position: [f64; 2],
    /// Reported velocity `[north, east]`, m/s, and its bound per axis, m/s (`None`: no
    /// course or speed reported).
    pub velocity: Option<([f64; 2], f64)>,
}

/// Where a target drifting at a constant velocity is, from its reports ([`drift_estimate`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriftEstimate {
    /// Position, m.
    pub position: [f64; 2],
    /// Velocity, m/s.
    pub velocity: [f64; 2],
    /// Bound on the position's error, m: the target is within this of [`Self::position`].
    pub bound_m: f64,
    /// How many reports the estimate rests on (1 when the reports do not fit one constant
    /// drift: then only the newest is used).
    pub fixes: usize,
}

/// The tightest estimate the reports allow of a target drifting at a constant velocity, at
/// time `t` (a set-membership estimate, per NED axis). Per axis the unknowns are the position
/// `p` at the newest report's time `t_n` and the velocity `v`; each report `i` says
/// `|p + v (t_i - t_n) - z_i| ≤ e + δ_i |v|max` (`e` = [`POSITION_HALF_GRID_M`], `δ_i` its
/// [`DriftFix::time_error_s`]) and its course and speed put `v` in a box
/// (`v_i ± w_i`, [`velocity_half_width`]). The set of `(p, v)` these allow is a convex polygon;
/// the position at `t`, `p + v (t - t_n)`, is linear on it, so its range is spanned by the
/// polygon's vertices: the estimate is the middle of that range, the bound its half-width
/// (both axes combined). With one report this is the report moved on at its course and speed,
/// the bound growing with the speed's grid; with reports a minute apart the positions pin the
/// velocity far better than AIS's 0.1-knot speed (≈ 0.2 m over a minute instead of 1.5 m).
/// Reports that no constant drift fits (the drift changed) are dropped oldest first until the
/// rest fit (at worst the newest alone). `fixes` in time order; `None` without one.
pub fn drift_estimate(fixes: &[DriftFix], t: f64) -> Option<DriftEstimate> {
    let newest = fixes.last()?;
    let fit = |fs: &[DriftFix]| -> Option<[(f64, f64, f64, f64); 2]> {
        let a0 = axis_range(fs, newest.at_s, t, 0)?;
        let a1 = axis_range(fs, newest.at_s, t, 1)?;
        Some([a0, a1])
    };
    let (axes, n) = (0..fixes.len()).find_map(|k| {
        let rest = &fixes[k..];
        fit(rest).map(|a| (a, rest.len()))
    })?;
    let mid = |lo: f64, hi: f64| 0.5 * (lo + hi);
    Some(DriftEstimate {
        position: [mid(axes[0].0, axes[0].1), mid(axes[1].0, axes[1].1)],
        velocity: [mid(axes[0].2, axes[0].3), mid(axes[1].2, axes[1].3)],
        bound_m: (0.5 * (axes[0].1 - axes[0].0)).hypot(0.5 * (axes[1].1 - axes[1].0)),
        fixes: n,
    })
}

/// One axis of [`drift_estimate`]: the range of the position at `t` and of the velocity over
/// the polygon the reports allow (`None` if it is empty).
fn axis_range(fixes: &[DriftFix], t_ref: f64, t: f64, axis: usize) -> Option<(f64, f64, f64, f64)> {
    // the velocity box: every report's, intersected (the drift is constant)
    let (mut v_lo, mut v_hi) = (-MAX_DRIFT_MPS, MAX_DRIFT_MPS);
    for f in fixes {
        if let Some((v, w)) = f.velocity {
            v_lo = v_lo.max(v[axis] - w);
            v_hi = v_hi.min(v[axis] + w);
        }
    }
    if v_lo > v_hi {
        return None;
    }
    let vmax = v_lo.abs().max(v_hi.abs());
    let e = |f: &DriftFix| POSITION_HALF_GRID_M + f.time_error_s * vmax;
    // the polygon's edges: a p + b v = c
    let mut lines: Vec<(f64, f64, f64)> = vec![(0.0, 1.0, v_lo), (0.0, 1.0, v_hi)];
    for f in fixes {
        let d = f.at_s - t_ref;
        lines.push((1.0, d, f.position[axis] + e(f)));
        lines.push((1.0, d, f.position[axis] - e(f)));
    }
    let tol = 1e-9;
    let inside = |p: f64, v: f64| {
        v >= v_lo - tol
            && v <= v_hi + tol
            && fixes
                .iter()
                .all(|f| (p + v * (f.at_s - t_ref) - f.position[axis]).abs() <= e(f) + tol)
    };
    let mut out: Option<(f64, f64, f64, f64)> = None;
    for (i, &(a1, b1, c1)) in lines.iter().enumerate() {
        for &(a2, b2, c2) in &lines[i + 1..] {
            let det = a1 * b2 - a2 * b1;
            if det.abs() < 1e-12 {
                continue;
            }
            let p = (c1 * b2 - c2 * b1) / det;
            let v = (a1 * c2 - a2 * c1) / det;
            if !inside(p, v) {
                continue;
            }
            let x = p + v * (t - t_ref);
            out = Some(match out {
                None => (x, x, v, v),
                Some((lo, hi, vl, vh)) => (lo.min(x), hi.max(x), vl.min(v), vh.max(v)),
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report() -> AisReport {
        AisReport {
            mmsi: 269_100_001,
            position: Geodetic {
                lat_deg: 47.261_234_56,
                lon_deg: 8.666_789_01,
                alt_m: 0.0,
            },
            cog_deg: Some(180.04),
            sog_mps: Some(1.0),
            heading_deg: Some(180.4),
            turn_rate_dps: Some(0.0),
            dimensions_m: Some([3.0, 3.0, 2.2, 2.2]),
            nav_status: AisNavStatus::AIS_NAV_STATUS_UNDER_WAY,
            name: Some("Ferry 1".into()),
            high_accuracy: true,
            age_s: 0.0,
        }
    }

    #[test]
    fn a_report_goes_out_on_the_ais_grid_with_its_flags() {
        let m = report().to_message();
        assert_eq!(m.MMSI, 269_100_001);
        // 1/600000° steps: 47.26123456° → 28356741 steps of 1/600000°
        assert_eq!(
            m.lat,
            ((47.261_234_56_f64 * 600_000.0).round() / 600_000.0 * 1e7).round() as i32
        );
        assert!((f64::from(m.lat) * 1e-7 - 47.261_234_56).abs() < 1.0 / 1_200_000.0 + 1e-7);
        // 180.04° → 1800 × 0.1° → 18000 cdeg; heading whole degrees
        assert_eq!(m.COG, 18_000);
        assert_eq!(m.heading, 18_000);
        // 1 m/s = 1.94 kn → 19 × 0.1 kn = 0.977 m/s → 97 cm/s (truncated)
        assert_eq!(m.velocity, 97);
        assert_eq!(
            (
                m.dimension_bow,
                m.dimension_stern,
                m.dimension_port,
                m.dimension_starboard
            ),
            (3, 3, 3, 3)
        );
        let want = AisFlags::AIS_FLAGS_POSITION_ACCURACY
            | AisFlags::AIS_FLAGS_VALID_COG
            | AisFlags::AIS_FLAGS_VALID_VELOCITY
            | AisFlags::AIS_FLAGS_VALID_TURN_RATE
            | AisFlags::AIS_FLAGS_VALID_DIMENSIONS
            | AisFlags::AIS_FLAGS_VALID_NAME;
        assert_eq!(m.flags, want);
        assert_eq!(m.name.to_str().unwrap().trim_end_matches('\0'), "FERRY 1");
    }

    #[test]
    fn what_is_not_available_is_flagged_and_read_back_as_none() {
        let mut r = report();
        r.cog_deg = None;
        r.sog_mps = None;
        r.heading_deg = None;
        r.turn_rate_dps = None;
        r.dimensions_m = Some([3.0, 0.0, 1.0, 1.0]); // one side unknown: no dimensions
        r.name = None;
        r.high_accuracy = false;
        let m = r.to_message();
        assert_eq!(m.flags, AisFlags::empty());
        assert_eq!(m.heading, 51_100);
        let back = AisReport::from_message(&m).unwrap();
        assert_eq!(back.cog_deg, None);
        assert_eq!(back.sog_mps, None);
        assert_eq!(back.heading_deg, None);
        assert_eq!(back.turn_rate_dps, None);
        assert_eq!(back.dimensions_m, None);
        assert_eq!(back.name, None);
        assert_eq!(back.velocity_ned(), None);
        assert_eq!(back.hull_radius_m(), None);
    }

    #[test]
    fn round_trip_keeps_the_values_to_their_resolution() {
        let r = report();
        let back = AisReport::from_message(&r.to_message()).unwrap();
        assert_eq!(back.mmsi, r.mmsi);
        assert!((back.position.lat_deg - r.position.lat_deg).abs() < 1e-6);
        assert!((back.position.lon_deg - r.position.lon_deg).abs() < 1e-6);
        assert_eq!(back.cog_deg, Some(180.0));
        // half a 0.1-knot step, and the cm/s truncation
        assert!((back.sog_mps.unwrap() - 1.0).abs() < 0.05 * KNOT + 0.01);
        let v = back.velocity_ned().unwrap();
        assert!((v[0] + 0.97).abs() < 1e-9 && v[1].abs() < 1e-9, "{v:?}");
        assert_eq!(back.hull_radius_m(), Some(3.0));
        assert_eq!(back.name.as_deref(), Some("FERRY 1"));
        assert!(!back.is_sart());
    }

    #[test]
    fn large_and_high_values_set_their_flags() {
        let mut r = report();
        r.sog_mps = Some(80.0);
        r.dimensions_m = Some([600.0, 20.0, 70.0, 5.0]);
        let m = r.to_message();
        assert!(m.flags.contains(AisFlags::AIS_FLAGS_HIGH_VELOCITY));
        assert!(m.flags.contains(AisFlags::AIS_FLAGS_LARGE_BOW_DIMENSION));
        assert!(m.flags.contains(AisFlags::AIS_FLAGS_LARGE_PORT_DIMENSION));
        assert!(!m.flags.contains(AisFlags::AIS_FLAGS_LARGE_STERN_DIMENSION));
        assert_eq!((m.dimension_bow, m.dimension_port), (511, 63));
        let back = AisReport::from_message(&m).unwrap();
        assert!(back.sog_mps.unwrap() >= 102.2 * KNOT - 0.01);
    }

    #[test]
    fn sart_by_mmsi_or_status_and_unusable_messages_are_refused() {
        assert!(is_sart(970_010_001));
        assert!(!is_sart(269_100_001));
        assert!(!is_sart(97_001_000));
        let mut r = report();
        r.mmsi = 970_010_001;
        r.nav_status = AisNavStatus::AIS_NAV_STATUS_AIS_SART;
        r.dimensions_m = None;
        let back = AisReport::from_message(&r.to_message()).unwrap();
        assert!(back.is_sart());
        let mut m = report().to_message();
        m.lat = 0;
        m.lon = 0;
        assert!(matches!(
            AisReport::from_message(&m),
            Err(AisError::NoPosition {
                mmsi: 269_100_001,
                ..
            })
        ));
        m = report().to_message();
        m.lat = 91 * 10_000_000; // AIS's "not available"
        assert!(AisReport::from_message(&m).is_err());
        m = report().to_message();
        m.MMSI = 1_000_000_000;
        assert_eq!(
            AisReport::from_message(&m),
            Err(AisError::BadMmsi {
                mmsi: 1_000_000_000
            })
        );
    }

    #[test]
    fn class_a_reports_faster_when_fast_or_turning() {
        assert_eq!(class_a_interval(1.0, false, false), 10.0);
        assert!((class_a_interval(1.0, true, false) - 10.0 / 3.0).abs() < 1e-12);
        assert_eq!(class_a_interval(10.0, false, false), 6.0);
        assert_eq!(class_a_interval(10.0, true, false), 2.0);
        assert_eq!(class_a_interval(15.0, false, false), 2.0);
        assert_eq!(class_a_interval(0.5, false, true), 180.0);
        assert_eq!(class_a_interval(2.0, false, true), 10.0);
        assert_eq!(
            ais_name("tug bo@t ñ and a very long name"),
            "TUG BO T   AND A VER"
        );
    }

    /// A beacon drifting at a constant velocity, reporting every 60 s through the AIS grids
    /// (to_message → from_message), the report times off by up to `δ`: the truth is always
    /// within the estimate's bound, and two reports pin the drift.
    #[test]
    fn drift_estimates_hold_the_truth_within_their_bound_on_the_ais_grid() {
        use crate::geo::LocalFrame;
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(14);
        let delta = 0.1;
        // worst bound with 1, 2, 3 reports, 5 s and 20 s after the newest; worst error/bound
        let (mut worst, mut ratio, mut checks) = ([[0.0_f64; 2]; 3], 0.0_f64, 0);
        for _ in 0..400 {
            let home = Geodetic::new(
                rng.gen_range(-70.0..70.0),
                rng.gen_range(-179.0..179.0),
                0.0,
            )
            .unwrap();
            let frame = LocalFrame::new(home);
            let p0 = [rng.gen_range(-300.0..300.0), rng.gen_range(-300.0..300.0)];
            let (speed, dir) = (
                rng.gen_range(0.0..1.0),
                rng.gen_range(0.0..std::f64::consts::TAU),
            );
            let v = [speed * dir.cos(), speed * dir.sin()];
            let truth = |t: f64| [p0[0] + v[0] * t, p0[1] + v[1] * t];
            let mut fixes = Vec::new();
            for (k, worst_k) in worst.iter_mut().enumerate() {
                let t = 60.0 * k as f64;
                let p = truth(t);
                let r = AisReport::sart(970_010_001, frame.to_geodetic([p[0], p[1], 0.0]), v);
                let m = r.to_message();
                let back = AisReport::from_message(&m).unwrap();
                let vel = back.velocity_ned().unwrap();
                fixes.push(DriftFix {
                    at_s: t + rng.gen_range(-delta..=delta),
                    time_error_s: delta,
                    position: frame.to_ned_surface_e7(m.lat, m.lon),
                    velocity: Some((vel, velocity_half_width(vel[0].hypot(vel[1])))),
                });
                for (j, tau) in [0.0, 5.0, 20.0, 59.0].into_iter().enumerate() {
                    let e = drift_estimate(&fixes, t + tau).unwrap();
                    assert_eq!(e.fixes, k + 1, "a constant drift fits every report");
                    let q = truth(t + tau);
                    let err = (e.position[0] - q[0]).hypot(e.position[1] - q[1]);
                    assert!(
                        err <= e.bound_m + 1e-9,
                        "{k} reports, {tau} s on: error {err:.4} m > bound {:.4} m",
                        e.bound_m
                    );
                    ratio = ratio.max(err / e.bound_m);
                    checks += 1;
                    if j == 1 || j == 2 {
                        worst_k[j - 1] = worst_k[j - 1].max(e.bound_m);
                    }
                }
            }
        }
        println!(
            "{checks} checks, worst error/bound {ratio:.2}; worst bound 5 s / 20 s after the \
             newest of 1, 2, 3 reports: {worst:.3?} m"
        );
        // one report: the speed grid; two a minute apart: the positions
        assert!(worst[0][1] > 0.7, "{worst:?}");
        assert!(worst[1][0] <= 0.3 && worst[2][0] <= 0.3, "{worst:?}");
        // a drift that changed: the newest report alone
        let f = |t: f64, y: f64, vy: f64| DriftFix {
            at_s: t,
            time_error_s: delta,
            position: [0.0, y],
            velocity: Some(([0.0, vy], velocity_half_width(vy))),
        };
        let e = drift_estimate(&[f(0.0, 0.0, 0.5), f(60.0, 50.0, 0.5)], 70.0).unwrap();
        assert_eq!(e.fixes, 1);
        assert!((e.position[1] - 55.0).abs() < 1e-9, "{e:?}");
        // ... and the reports since fit again (a beacon at rest before the scenario started)
        let fixes = [f(0.0, 0.0, 0.0), f(42.0, 0.0, 0.5), f(102.0, 30.0, 0.5)];
        let e = drift_estimate(&fixes, 110.0).unwrap();
        assert_eq!(e.fixes, 2);
        assert!((e.position[1] - 34.0).abs() <= e.bound_m, "{e:?}");
        assert_eq!(drift_estimate(&[], 0.0), None);
    }
}
