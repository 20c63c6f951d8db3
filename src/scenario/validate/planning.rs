//! `costmap` and `planner`: the cost approximator's horizon against the run, and the
//! planner's settings against this build and the area grid.
use super::super::field_error::num;
use super::super::Scenario;
use super::process::MAX_RUN_S;
use super::{Checked, FieldError};
use crate::vehicle::MAX_SPEED;

/// Most quadrature nodes one cost map may integrate over, `(min(T_H, t_end) + N_H D_t)
/// / quadrature_dt`. The Gramian engine keeps a transition matrix of `(n + N_θ)²`
/// entries per node (about 55 kB each on the paper's grid, 160 nodes); 10⁵ nodes is
/// already gigabytes there, and more cannot be allocated.
pub const MAX_QUADRATURE_NODES: f64 = 1e5;

impl Scenario {
    pub(super) fn check_costmap(&self) -> Checked {
        let c = &self.costmap;
        let grid = self.grid();
        c.validate(&grid).map_err(|e| e.within("costmap"))?;
        let t_end = self.process.t_end;
        if c.dt_plan > t_end {
            return Err(FieldError::new(
                "costmap.dt_plan",
                format!(
                    "D_t = {} s is longer than the run (process.t_end = {t_end} s): the \
                     planner would never replan",
                    num(c.dt_plan)
                ),
            ));
        }
        // The adaptive reference flies one area per D_t.
        let area = c.gamma_xy as f64 * self.grid.h;
        let speed = area / c.dt_plan;
        if speed > MAX_SPEED {
            return Err(FieldError::new(
                "costmap.dt_plan",
                format!(
                    "one area ({area} m) per D_t = {} s is {speed:.1} m/s, faster than \
                     {MAX_SPEED} m/s (the speed of sound): no UAV can follow such a plan",
                    num(c.dt_plan)
                ),
            ));
        }
        let look_ahead = c.steps as f64 * c.dt_plan;
        if look_ahead > MAX_RUN_S {
            return Err(FieldError::new(
                "costmap.steps",
                format!(
                    "{} steps of D_t = {} s look {} s ahead, longer than any run ({MAX_RUN_S:e} s)",
                    c.steps,
                    num(c.dt_plan),
                    num(look_ahead)
                ),
            ));
        }
        let span = c.t_past.min(t_end) + look_ahead;
        let nodes = span / c.quadrature_dt;
        if nodes > MAX_QUADRATURE_NODES {
            return Err(FieldError::new(
                "costmap.quadrature_dt",
                format!(
                    "{} s over the cost map's window of {span} s (min(t_past, t_end) + \
                     steps·dt_plan) is {nodes:.3e} quadrature nodes, more than \
                     {MAX_QUADRATURE_NODES:e} (each holds an (n + N_θ)² transition matrix)",
                    num(c.quadrature_dt)
                ),
            ));
        }
        Ok(())
    }

    pub(super) fn check_planner(&self) -> Checked {
        let p = &self.planner;
        p.validate().map_err(|e| e.within("planner"))?;
        let (ax, ay) = self.costmap.areas(&self.grid());
        for (j, &(m, n)) in p.no_fly.iter().enumerate() {
            if m > ax || n > ay {
                return Err(FieldError::new(
                    format!("planner.no_fly[{j}]"),
                    format!("({m}, {n}) is outside the {ax} × {ay} areas of the grid"),
                ));
            }
        }
        Ok(())
    }
}
