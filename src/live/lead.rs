//! How far ahead of the session clock a plan takes effect on board.
//!
//! A replan at the `D_t` boundary is made on the session clock `T` (the latest vehicle
//! time heard), but the vehicles fly on while the cost map (35)–(41) and plan (42) are
//! computed and the plan is sent: at `fly-sim --speed 10` a 100–300 ms wall latency is
//! 1–3 s of vehicle time, and a guided target computed from the UAV's position at `T`
//! arrives behind it. The first leg of a plan therefore starts from the UAV's position
//! predicted at the plan's delivery time `T + ℓ`, with
//!
//! `ℓ = ρ · median(δ₁ … δ₅)`,
//!
//! - `δⱼ` (wall ms): from replan `j`'s boundary to its delivery, which is the first
//!   event stamped later than the boundary once no mission upload is in flight (a
//!   mission takes effect at its `MISSION_ACK`, a guided target when it is sent). The
//!   driver stamps every event of one pass over the links alike, so the first later
//!   stamp is the first pass after the plan was made: `δ` overestimates by at most one
//!   pass, about 1 ms on the wall clock and one fleet step in lockstep;
//! - `ρ` (vehicle s per wall ms): the vehicle clock's rate between the last two replan
//!   boundaries (`--speed K` gives `K / 1000`).
//!
//! Both come from the event stream's own wall stamps and vehicle times, so `replay`
//! predicts the same. In lockstep (nothing takes wall time) `ℓ` is that one step
//! (0.1 s of vehicle time), a leg start 1–2 m ahead of where the UAV is.
use std::collections::VecDeque;

use statrs::statistics::{Data, Median};

/// Replans whose delivery delays the median is taken over.
const WINDOW: usize = 5;

#[derive(Clone, Debug, Default)]
pub struct DeliveryLead {
    /// `(wall ms, session clock s)` at the last replan boundary.
    last_boundary: Option<(u64, f64)>,
    /// `ρ`, vehicle s per wall ms.
    rate: Option<f64>,
    /// Wall ms of the boundary of the replan whose delivery is awaited.
    pending: Option<u64>,
    /// The last [`WINDOW`] delivery delays `δ`, wall ms.
    recent: VecDeque<u64>,
}

impl DeliveryLead {
    /// Replan boundary at wall `wall_ms` with the session clock at `clock_t` (s).
    pub fn boundary(&mut self, wall_ms: u64, clock_t: f64) {
        if let Some((w0, t0)) = self.last_boundary {
            let dw = wall_ms.saturating_sub(w0);
            let dt = clock_t - t0;
            if dw > 0 && dt.is_finite() && dt > 0.0 {
                self.rate = Some(dt / dw as f64);
            }
        }
        if clock_t.is_finite() {
            self.last_boundary = Some((wall_ms, clock_t));
        }
        self.pending = Some(wall_ms);
    }

    /// An event handled at wall `wall_ms`; `uploading`: a mission upload is in flight.
    pub fn event(&mut self, wall_ms: u64, uploading: bool) {
        if uploading {
            return;
        }
        if let Some(b) = self.pending.filter(|&b| wall_ms > b) {
            self.pending = None;
            self.recent.push_back(wall_ms.saturating_sub(b));
            while self.recent.len() > WINDOW {
                self.recent.pop_front();
            }
        }
    }

    /// `ℓ` in vehicle s (0 before two boundaries and one delivery are known).
    pub fn lead_s(&self) -> f64 {
        let Some(rate) = self.rate else { return 0.0 };
        if self.recent.is_empty() {
            return 0.0;
        }
        let d: Vec<f64> = self.recent.iter().map(|&x| x as f64).collect();
        rate * Data::new(d).median()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lead_is_the_clock_rate_times_the_median_delay() {
        let mut l = DeliveryLead::default();
        assert_eq!(l.lead_s(), 0.0);
        // --speed 10: 5 s of vehicle time per 500 wall ms; deliveries 200, 300, 900 ms
        // after their boundaries (the last an outlier the median ignores).
        let mut wall = 1_000;
        for (j, delay) in [200u64, 300, 900].into_iter().enumerate() {
            l.boundary(wall, 5.0 * j as f64 + 1.0);
            l.event(wall, false); // stamped with the boundary: received before the plan
            l.event(wall + delay / 2, true); // an upload still in flight: not delivered
            l.event(wall + delay, false);
            l.event(wall + delay + 10, false); // a later event: already counted
            wall += 500;
        }
        // rate 5 s / 500 ms = 0.01 s/ms; median delay 300 ms: 3 s.
        assert!((l.lead_s() - 3.0).abs() < 1e-12, "{}", l.lead_s());
    }
}
