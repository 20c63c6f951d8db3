//! `strategies` (the record interval and the baselines' parameters) and `mission`.
//!
//! Every baseline is checked whether or not `strategies.run` lists it: the command
//! line can pick any strategy (`run --strategy`).
use super::super::field_error::num;
use super::super::Scenario;
use super::{finite, inside_domain, non_negative, positive, Checked, FieldError};
use crate::vehicle::MAX_SPEED;

/// Most spline segments of one lawnmower reference: the reference is one C² spline
/// through every waypoint of the run, solved densely (`4K × 4K`, `vehicle::spline`),
/// and `K ≤ 1000` keeps that system below 128 MB.
pub const MAX_LAWNMOWER_SEGMENTS: f64 = 1000.0;

/// How far past `t_end` the lawnmower plans its sweep, s (`simulation::strategies::Lawnmower`).
const LAWNMOWER_OVERRUN_S: f64 = 30.0;

impl Scenario {
    pub(super) fn check_strategies(&self) -> Checked {
        let st = &self.strategies;
        positive("strategies.record_dt", st.record_dt)?;
        if st.record_dt > self.process.t_end {
            return Err(FieldError::new(
                "strategies.record_dt",
                format!(
                    "{} s is longer than the run (process.t_end = {} s)",
                    num(st.record_dt),
                    self.process.t_end
                ),
            ));
        }
        let grid = self.grid();
        let positions = &st.fixed.positions;
        if positions.is_empty() {
            return Err(FieldError::new(
                "strategies.static.positions",
                "the static strategy needs at least one sensor position",
            ));
        }
        for (j, &p) in positions.iter().enumerate() {
            let key = format!("strategies.static.positions[{j}]");
            inside_domain(&key, &grid, p, "the sensor (it would never measure)")?;
        }
        self.check_circular()?;
        self.check_lawnmower()
    }

    fn check_circular(&self) -> Checked {
        let c = &self.strategies.circular;
        if c.centres.is_empty() {
            return Err(FieldError::new(
                "strategies.circular.centres",
                "the circular strategy needs at least one centre (UAV i flies centre i mod count)",
            ));
        }
        let grid = self.grid();
        for (j, &p) in c.centres.iter().enumerate() {
            let key = format!("strategies.circular.centres[{j}]");
            inside_domain(&key, &grid, p, "the centre")?;
        }
        positive("strategies.circular.radius", c.radius)?;
        positive("strategies.circular.period", c.period)?;
        finite("strategies.circular.phase", c.phase)?;
        let speed = 2.0 * std::f64::consts::PI * c.radius / c.period;
        if speed > MAX_SPEED {
            return Err(FieldError::new(
                "strategies.circular.radius",
                format!(
                    "a circle of {} m in {} s (strategies.circular.period) is flown at \
                     {} m/s, faster than {MAX_SPEED} m/s (the speed of sound)",
                    num(c.radius),
                    num(c.period),
                    num(speed.round())
                ),
            ));
        }
        Ok(())
    }

    /// Lane spacing, speed and margin, and the size of the spline they lead to.
    fn check_lawnmower(&self) -> Checked {
        let l = &self.strategies.lawnmower;
        positive("strategies.lawnmower.lane_spacing", l.lane_spacing)?;
        positive("strategies.lawnmower.speed", l.speed)?;
        if l.speed > MAX_SPEED {
            return Err(FieldError::new(
                "strategies.lawnmower.speed",
                format!(
                    "{} m/s is faster than {MAX_SPEED} m/s (the speed of sound)",
                    num(l.speed)
                ),
            ));
        }
        non_negative("strategies.lawnmower.margin", l.margin)?;
        let grid = self.grid();
        let [lx, ly] = grid.extent();
        // Every lane runs at least one grid spacing east–west inside the margins (a
        // lane of no length would never advance the sweep's clock), and the bands of
        // the UAVs lie inside them.
        if lx - 2.0 * l.margin < grid.h || ly - 2.0 * l.margin <= 0.0 {
            return Err(FieldError::new(
                "strategies.lawnmower.margin",
                format!(
                    "{} m on each side leaves less than one grid spacing ({} m) of the \
                     [0, {lx}] × [0, {ly}] m domain to sweep",
                    num(l.margin),
                    grid.h
                ),
            ));
        }
        // Each waypoint advances the reference by at least the shortest leg of a lane
        // pattern, so this bounds the number of spline segments.
        let shortest = (0..self.uavs.len())
            .flat_map(|i| {
                let lane = l.lanes(&grid, i, self.uavs.len());
                let legs: Vec<f64> = lane
                    .windows(2)
                    .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
                    .collect();
                legs
            })
            .fold(f64::INFINITY, f64::min);
        let run = self.process.t_end + LAWNMOWER_OVERRUN_S;
        let segments = if shortest.is_finite() {
            run * l.speed / shortest + 2.0
        } else {
            1.0
        };
        if segments > MAX_LAWNMOWER_SEGMENTS {
            return Err(FieldError::new(
                "strategies.lawnmower.speed",
                format!(
                    "{} m/s over {run} s with legs of {shortest:.1} m makes up to {segments:.0} \
                     spline segments, more than {MAX_LAWNMOWER_SEGMENTS} (the reference is \
                     one dense spline system); fly slower or widen lane_spacing",
                    l.speed
                ),
            ));
        }
        Ok(())
    }

    pub(super) fn check_mission(&self) -> Checked {
        let m = &self.mission;
        finite("mission.altitude_m", m.altitude_m)?;
        positive("mission.speed_m_s", m.speed_m_s)?;
        if m.speed_m_s > MAX_SPEED {
            return Err(FieldError::new(
                "mission.speed_m_s",
                format!(
                    "{} m/s is faster than {MAX_SPEED} m/s (the speed of sound)",
                    num(m.speed_m_s)
                ),
            ));
        }
        non_negative("mission.acceptance_radius_m", m.acceptance_radius_m)
    }
}
