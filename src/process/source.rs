//! Source tracks `ξ_i(t)` (m) of the leaking ships, behind one trait.
//!
//! - [`PaperTrack`]: (45), `ξ₁(t) = 500 · ((√5/4) sin(ω₁ t/600 + ω₀), 0.5 + (√5/4) cos(ω₁ t/600 + ω₀))`
//!   with `ω₁ = 2 arcsin(0.2√5)`, `ω₀ = arcsin(0.4√5)`, scaled by a factor
//!   (`ξ₂ = ½ ξ₁`, `PAPER-SCENARIO.md` §3).
//! - [`FixedSource`]: a ship at anchor.
//! - [`WaypointTrack`]: timed positions (as an AIS track gives), linear in time between
//!   them and held at the ends.

pub trait SourceTrack: Send + Sync {
    /// Position (m) at time `t` (s).
    fn position(&self, t: f64) -> [f64; 2];
}

/// The paper's track (45), times a scale factor (1 for `ξ₁`, ½ for `ξ₂`).
#[derive(Clone, Copy, Debug)]
pub struct PaperTrack {
    pub scale: f64,
}

impl SourceTrack for PaperTrack {
    fn position(&self, t: f64) -> [f64; 2] {
        let s5 = 5f64.sqrt();
        let w1 = 2.0 * (0.2 * s5).asin();
        let w0 = (0.4 * s5).asin();
        let ph = w1 * t / 600.0 + w0;
        // 500 m: the domain side of (45).
        [
            self.scale * 500.0 * (s5 / 4.0) * ph.sin(),
            self.scale * 500.0 * (0.5 + (s5 / 4.0) * ph.cos()),
        ]
    }
}

#[derive(Clone, Copy, Debug)]
pub struct FixedSource {
    pub position: [f64; 2],
}

impl SourceTrack for FixedSource {
    fn position(&self, _t: f64) -> [f64; 2] {
        self.position
    }
}

/// Piecewise-linear track through `(t_j, p_j)`, `t_j` strictly increasing.
#[derive(Clone, Debug)]
pub struct WaypointTrack {
    pub times: Vec<f64>,
    pub points: Vec<[f64; 2]>,
}

impl SourceTrack for WaypointTrack {
    fn position(&self, t: f64) -> [f64; 2] {
        let n = self.times.len();
        if n == 0 {
            return [f64::NAN; 2];
        }
        if t <= self.times[0] {
            return self.points[0];
        }
        if t >= self.times[n - 1] {
            return self.points[n - 1];
        }
        let j = self.times.partition_point(|&tj| tj <= t) - 1;
        let f = (t - self.times[j]) / (self.times[j + 1] - self.times[j]);
        let (a, b) = (self.points[j], self.points[j + 1]);
        [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_track_checkpoints() {
        // PAPER-SCENARIO.md §3: ξ₁(0) = (250, 375), ξ₁(600) = (250, 125).
        let x = PaperTrack { scale: 1.0 };
        let a = x.position(0.0);
        let b = x.position(600.0);
        assert!(
            (a[0] - 250.0).abs() < 1e-9 && (a[1] - 375.0).abs() < 1e-9,
            "{a:?}"
        );
        assert!(
            (b[0] - 250.0).abs() < 1e-9 && (b[1] - 125.0).abs() < 1e-9,
            "{b:?}"
        );
        let h = PaperTrack { scale: 0.5 }.position(0.0);
        assert!((h[0] - 125.0).abs() < 1e-9 && (h[1] - 187.5).abs() < 1e-9);
    }

    #[test]
    fn waypoints_interpolate_and_hold() {
        let w = WaypointTrack {
            times: vec![0.0, 10.0, 30.0],
            points: vec![[0.0, 0.0], [10.0, 0.0], [10.0, 40.0]],
        };
        assert_eq!(w.position(-5.0), [0.0, 0.0]);
        assert_eq!(w.position(5.0), [5.0, 0.0]);
        assert_eq!(w.position(20.0), [10.0, 20.0]);
        assert_eq!(w.position(99.0), [10.0, 40.0]);
    }
}
