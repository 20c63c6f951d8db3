//! Mission time from the vehicles' own clocks (`[live].clock`).
//!
//! Every MAVLink message the session assimilates is stamped `time_boot_ms`: ms since
//! *that component* booted. A real autopilot boots on deck minutes before the mission,
//! and a sensor on a companion computer has a boot clock of its own, so `time_boot_ms`
//! is not mission time.
//!
//! - `clock = "boot"`: `t = time_boot_ms / 1000` s. For `fly-sim`, whose vehicles boot
//!   at scenario `t = 0` unless told otherwise (`--boot-offset`).
//! - `clock = "system_time"`: each (system, component) maps its boot clock to UTC with
//!   its own `SYSTEM_TIME` messages (ArduPilot and PX4 send them at 1 Hz or more once
//!   they have GPS time): one message gives the UTC of that component's boot,
//!   `b = time_unix_usec / 10⁶ − time_boot_ms / 10³` s, and then
//!   `t = time_boot_ms / 10³ + b − start_time` with `start_time` from `[geo]`.
//!
//! **Robust.** `b` is the median of the last [`WINDOW`] samples, and a component's
//! clock counts as known only after [`MIN_SAMPLES`] samples whose spread is within
//! [`AGREE_S`]. A sample more than [`JUMP_S`] from the estimate is refused and counted
//! (`clock_jump`): a forged or glitched time does not move the estimate. Only when
//! [`MIN_SAMPLES`] refused samples in a row agree with each other (the vehicle's time
//! really was reset, e.g. a GPS time correction) does the estimate restart from them
//! (`clock_reset`, logged). `time_unix_usec = 0` (no GPS time yet) is ignored.
//!
//! Everything here is a function of the messages, so `replay` reproduces it.
use std::collections::{BTreeMap, VecDeque};

/// Where mission time comes from (`[live].clock`), a setting of the scenario.
pub use crate::scenario::live_spec::ClockSource;

/// Samples in the median (a count): about 10 s of `SYSTEM_TIME` at 1 Hz, so a drifting boot
/// crystal (≈ 20 ppm, 0.2 ms in 10 s) is followed and one outlier never decides.
pub const WINDOW: usize = 9;
/// Samples (a count) before a clock is known.
pub const MIN_SAMPLES: usize = 3;
/// Largest spread, s, of the first samples for the clock to count as known: the
/// two stamps of one `SYSTEM_TIME` are taken within a scheduler tick (ms), so samples
/// of one clock agree to a few ms; 50 ms leaves room for a GPS-time read between ticks
/// and still keeps each reading within half an observer step (`dt = 0.1 s`).
pub const AGREE_S: f64 = 0.05;
/// A sample this far, s, from the estimate is a jump, not jitter.
pub const JUMP_S: f64 = 1.0;

/// What a `SYSTEM_TIME` did to its component's clock.
#[derive(Clone, Debug, PartialEq)]
pub enum ClockEvent {
    /// Not yet known (or no GPS time in the message).
    Learning,
    /// Known from this message on: the boot's UTC, Unix s, and the samples used.
    Known { boot_unix_s: f64, samples: usize },
    /// Known before and still (the estimate may have moved within the jitter).
    Tracking,
    /// Refused: this far, s, from the estimate.
    Jump { by_s: f64 },
    /// The estimate restarted from agreeing refused samples: old and new boot UTC.
    Reset { from_unix_s: f64, to_unix_s: f64 },
}

#[derive(Clone, Debug, Default)]
struct Estimate {
    samples: VecDeque<f64>,
    boot_unix_s: Option<f64>,
    refused: Vec<f64>,
}

fn median(v: &VecDeque<f64>) -> f64 {
    let mut s: Vec<f64> = v.iter().copied().collect();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

fn spread(v: &[f64]) -> f64 {
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    hi - lo
}

/// The boot clocks of every (system, component) heard, and the mission epoch.
#[derive(Clone, Debug)]
pub struct BootClocks {
    source: ClockSource,
    /// `[geo].start_time`, Unix s (required for `system_time`).
    start_unix_s: Option<f64>,
    per: BTreeMap<(u8, u8), Estimate>,
}

impl BootClocks {
    pub fn new(source: ClockSource, start_unix_s: Option<f64>) -> Self {
        Self {
            source,
            start_unix_s,
            per: BTreeMap::new(),
        }
    }

    pub fn source(&self) -> ClockSource {
        self.source
    }

    /// Take one `SYSTEM_TIME` of component `id`.
    pub fn observe(&mut self, id: (u8, u8), time_unix_usec: u64, time_boot_ms: u32) -> ClockEvent {
        if time_unix_usec == 0 {
            return ClockEvent::Learning;
        }
        let b = time_unix_usec as f64 * 1e-6 - time_boot_ms as f64 * 1e-3;
        let e = self.per.entry(id).or_default();
        match e.boot_unix_s {
            None => {
                e.samples.push_back(b);
                while e.samples.len() > WINDOW {
                    e.samples.pop_front();
                }
                // The newest MIN_SAMPLES must agree (an early outlier ages out).
                let n = e.samples.len();
                if n < MIN_SAMPLES {
                    return ClockEvent::Learning;
                }
                let recent: Vec<f64> = e.samples.iter().skip(n - MIN_SAMPLES).copied().collect();
                if spread(&recent) > AGREE_S {
                    return ClockEvent::Learning;
                }
                e.samples = recent.into_iter().collect();
                let m = median(&e.samples);
                e.boot_unix_s = Some(m);
                ClockEvent::Known {
                    boot_unix_s: m,
                    samples: MIN_SAMPLES,
                }
            }
            Some(m) => {
                let by = b - m;
                if by.abs() > JUMP_S {
                    e.refused.push(b);
                    let n = e.refused.len();
                    if n >= MIN_SAMPLES && spread(&e.refused[n - MIN_SAMPLES..]) <= AGREE_S {
                        let new: VecDeque<f64> =
                            e.refused[n - MIN_SAMPLES..].iter().copied().collect();
                        let to = median(&new);
                        e.samples = new;
                        e.boot_unix_s = Some(to);
                        e.refused.clear();
                        return ClockEvent::Reset {
                            from_unix_s: m,
                            to_unix_s: to,
                        };
                    }
                    return ClockEvent::Jump { by_s: by };
                }
                e.refused.clear();
                e.samples.push_back(b);
                while e.samples.len() > WINDOW {
                    e.samples.pop_front();
                }
                e.boot_unix_s = Some(median(&e.samples));
                ClockEvent::Tracking
            }
        }
    }

    /// Mission time, s, of a `time_boot_ms` stamp of component `id`; `None` while that
    /// component's clock is not known (`system_time` only).
    pub fn mission_t(&self, id: (u8, u8), time_boot_ms: u32) -> Option<f64> {
        let boot_s = time_boot_ms as f64 * 1e-3;
        match self.source {
            ClockSource::Boot => Some(boot_s),
            ClockSource::SystemTime => {
                let b = self.per.get(&id)?.boot_unix_s?;
                Some(boot_s + (b - self.start_unix_s?))
            }
        }
    }

    /// Mission time, s, at which component `id` booted (negative: before t = 0).
    pub fn boot_t(&self, id: (u8, u8)) -> Option<f64> {
        self.mission_t(id, 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const START: f64 = 1_800_000_000.0;

    fn st(boot_at_t: f64, t: f64) -> (u64, u32) {
        // A component that booted at mission time `boot_at_t`, at mission time t.
        (
            ((START + t) * 1e6).round() as u64,
            ((t - boot_at_t) * 1e3).round() as u32,
        )
    }

    #[test]
    fn boot_clock_is_the_stamp() {
        let c = BootClocks::new(ClockSource::Boot, None);
        assert_eq!(c.mission_t((1, 1), 12_345), Some(12.345));
    }

    #[test]
    fn system_time_learns_the_boot_offset_after_three_agreeing_samples() {
        let mut c = BootClocks::new(ClockSource::SystemTime, Some(START));
        let id = (1, 1);
        assert_eq!(c.mission_t(id, 1000), None);
        for (k, t) in [-3.0, -2.0].into_iter().enumerate() {
            let (u, b) = st(-600.0, t);
            assert_eq!(c.observe(id, u, b), ClockEvent::Learning, "sample {k}");
        }
        let (u, b) = st(-600.0, -1.0);
        assert!(matches!(
            c.observe(id, u, b),
            ClockEvent::Known { samples: 3, .. }
        ));
        // time_boot_ms = 600 000 is mission t = 0; µs stamps: exact to 1e-6 s.
        let t = c.mission_t(id, 600_000).unwrap();
        assert!(t.abs() < 1e-6, "{t}");
        assert!((c.boot_t(id).unwrap() + 600.0).abs() < 1e-6);
        // Another component of the same vehicle has its own clock.
        assert_eq!(c.mission_t((1, 191), 600_000), None);
    }

    #[test]
    fn a_forged_jump_is_refused_and_a_real_reset_is_followed() {
        let mut c = BootClocks::new(ClockSource::SystemTime, Some(START));
        let id = (2, 1);
        for t in [0.0, 1.0, 2.0] {
            let (u, b) = st(-60.0, t);
            c.observe(id, u, b);
        }
        let before = c.boot_t(id).unwrap();
        // One message claiming the vehicle booted an hour later: refused.
        let (forged_unix, _) = st(-60.0, 3.0 + 3600.0);
        let forged = c.observe(id, forged_unix, st(-60.0, 3.0).1);
        assert!(matches!(forged, ClockEvent::Jump { by_s } if (by_s - 3600.0).abs() < 1e-3));
        assert_eq!(c.boot_t(id), Some(before));
        // Jitter of 20 ms is tracked, and the median does not move by more.
        let (u, b) = st(-60.0, 4.0);
        assert_eq!(c.observe(id, u + 20_000, b), ClockEvent::Tracking);
        assert!((c.boot_t(id).unwrap() - before).abs() <= 0.02);
        // Three agreeing samples 5 s away: the clock really moved.
        let mut last = ClockEvent::Learning;
        for t in [5.0, 6.0, 7.0] {
            let (u, b) = st(-55.0, t);
            last = c.observe(id, u, b);
        }
        assert!(matches!(last, ClockEvent::Reset { .. }), "{last:?}");
        assert!((c.boot_t(id).unwrap() + 55.0).abs() < 1e-6);
    }

    #[test]
    fn no_gps_time_and_disagreeing_samples_keep_it_unknown() {
        let mut c = BootClocks::new(ClockSource::SystemTime, Some(START));
        let id = (3, 1);
        assert_eq!(c.observe(id, 0, 5000), ClockEvent::Learning);
        for (k, off) in [0.0, 0.3, 0.6, 0.9].into_iter().enumerate() {
            let (u, b) = st(-10.0 + off, k as f64);
            assert_eq!(c.observe(id, u, b), ClockEvent::Learning);
        }
        assert_eq!(c.mission_t(id, 0), None);
    }
}
