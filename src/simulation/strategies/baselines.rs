//! The baselines of `PAPER-SCENARIO.md` §10 and a lawnmower sweep.
use std::sync::Arc;

use crate::grid::Grid;
use crate::scenario::{CircularSpec, LawnmowerSpec, Turn};
use crate::simulation::strategy::{Motion, Strategy, StrategyError};
use crate::vehicle::{
    CircleReference, Direction, Reference, SplineReference, SplineStart, UavState, Waypoint,
};

/// Sensors fixed at given points.
pub struct StaticSensors {
    pub positions: Vec<[f64; 2]>,
}

impl Strategy for StaticSensors {
    fn name(&self) -> &str {
        "static"
    }
    fn motion(&self) -> Motion {
        Motion::Fixed(self.positions.clone())
    }
    fn initial_references(
        &mut self,
        _uavs: &[UavState],
    ) -> Result<Vec<Arc<dyn Reference>>, StrategyError> {
        Ok(Vec::new())
    }
}

/// Circles tracked from the Table I initial conditions.
pub struct Circular {
    pub spec: CircularSpec,
}

impl Strategy for Circular {
    fn name(&self) -> &str {
        "circular"
    }
    fn motion(&self) -> Motion {
        Motion::Tracking
    }
    fn initial_references(
        &mut self,
        uavs: &[UavState],
    ) -> Result<Vec<Arc<dyn Reference>>, StrategyError> {
        let dir = match self.spec.direction {
            Turn::CounterClockwise => Direction::CounterClockwise,
            Turn::Clockwise => Direction::Clockwise,
        };
        (0..uavs.len())
            .map(|i| {
                let c = self.spec.centres[i % self.spec.centres.len()];
                CircleReference::new(c, self.spec.radius, self.spec.period, dir, self.spec.phase)
                    .map(|r| Arc::new(r) as Arc<dyn Reference>)
                    .map_err(|e| StrategyError::Setup {
                        strategy: "circular".into(),
                        reason: e.to_string(),
                    })
            })
            .collect()
    }
}

/// East–west lanes; UAV `i` sweeps band `i` of the domain, back and forth, at constant
/// speed, through a spline that starts from its initial state.
pub struct Lawnmower {
    pub spec: LawnmowerSpec,
    pub grid: Grid,
    pub t_end: f64,
}

impl Lawnmower {
    /// The lane waypoints of UAV `i` of `n` (m), in order ([`LawnmowerSpec::lanes`]).
    pub fn lanes(&self, i: usize, n: usize) -> Vec<[f64; 2]> {
        self.spec.lanes(&self.grid, i, n)
    }
}

impl Strategy for Lawnmower {
    fn name(&self) -> &str {
        "lawnmower"
    }
    fn motion(&self) -> Motion {
        Motion::Tracking
    }
    fn initial_references(
        &mut self,
        uavs: &[UavState],
    ) -> Result<Vec<Arc<dyn Reference>>, StrategyError> {
        let n = uavs.len();
        let mut out: Vec<Arc<dyn Reference>> = Vec::new();
        for (i, u) in uavs.iter().enumerate() {
            let lane = self.lanes(i, n);
            // Repeat the sweep (forwards, then backwards) until the run ends.
            let mut wps = vec![Waypoint { t: 0.0, q: u.q }];
            let mut t = 0.0;
            let mut here = u.q;
            let mut forward = true;
            while t < self.t_end + 30.0 {
                let seq: Vec<[f64; 2]> = if forward {
                    lane.clone()
                } else {
                    lane.iter().rev().copied().collect()
                };
                for p in seq {
                    let d = ((p[0] - here[0]).powi(2) + (p[1] - here[1]).powi(2)).sqrt();
                    if d < 1e-6 {
                        continue;
                    }
                    t += d / self.spec.speed;
                    wps.push(Waypoint { t, q: p });
                    here = p;
                }
                forward = !forward;
            }
            let s = SplineReference::new(
                &wps,
                SplineStart::State {
                    r: u.r,
                    r_dot: [0.0, 0.0],
                },
            )
            .map_err(|e| StrategyError::Setup {
                strategy: "lawnmower".into(),
                reason: e.to_string(),
            })?;
            out.push(Arc::new(s));
        }
        Ok(out)
    }
}
