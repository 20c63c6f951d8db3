//! Concrete strategies, and [`strategy_for`]: the strategy a scenario's
//! [`StrategyKind`] names, as [`crate::planning::planner_for`] is the planner of a
//! backend.
mod adaptive;
mod baselines;

pub use adaptive::{Adaptive, CostSource, GramianCost, RandomCost};
pub use baselines::{Circular, Lawnmower, StaticSensors};

use super::{Strategy, StrategyError};
use crate::scenario::{Scenario, StrategyKind};

/// The strategy of `kind` for scenario `s`. `seed_offset` shifts `random_cost`'s seed
/// (one per sweep seed); the other strategies draw nothing.
pub fn strategy_for(
    s: &Scenario,
    kind: StrategyKind,
    seed_offset: u64,
) -> Result<Box<dyn Strategy>, StrategyError> {
    let grid = s.grid();
    let areas = s.costmap.areas(&grid);
    let st = &s.strategies;
    Ok(match kind {
        StrategyKind::Static => Box::new(StaticSensors {
            positions: st.fixed.positions.clone(),
        }),
        StrategyKind::Circular => Box::new(Circular {
            spec: st.circular.clone(),
        }),
        StrategyKind::Lawnmower => Box::new(Lawnmower {
            spec: st.lawnmower.clone(),
            grid,
            t_end: s.process.t_end,
        }),
        StrategyKind::RandomCost => Box::new(Adaptive::new(
            "random_cost",
            Box::new(RandomCost::new(
                st.random_cost.seed.wrapping_add(seed_offset),
                areas,
            )),
            &s.planner,
            &s.costmap,
            grid,
        )?),
        StrategyKind::Adaptive => Box::new(Adaptive::new(
            "adaptive",
            Box::new(GramianCost {
                sensor: s.sensing.footprint(),
                p3_initial: s.observer.p3_initial,
            }),
            &s.planner,
            &s.costmap,
            grid,
        )?),
    })
}
