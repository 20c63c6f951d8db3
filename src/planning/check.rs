//! Independent constraint checker: verifies a plan against §9 directly from the
//! areas it visits, without reference to any model.
use super::grid::{has_continuation, linf, Grid};
use super::request::PlanRequest;
use super::settings::PlannerSettings;
use crate::costmap::Area;

/// The first constraint a plan breaks. Steps are 1-based (step 0 is the start).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Violation {
    #[error("{got} plans for {uavs} UAVs")]
    UavCount { got: usize, uavs: usize },
    #[error("UAV {uav}: plan has {got} steps, the horizon is {horizon}")]
    Length {
        uav: usize,
        got: usize,
        horizon: usize,
    },
    #[error("UAV {uav} step {step}: area {area:?} is outside the grid")]
    Outside { uav: usize, step: usize, area: Area },
    #[error("UAV {uav} step {step}: area {area:?} is no-fly")]
    NoFly { uav: usize, step: usize, area: Area },
    #[error("UAV {uav} step {step}: move {from:?} → {to:?} is not to a neighbouring area")]
    Move {
        uav: usize,
        step: usize,
        from: Area,
        to: Area,
    },
    #[error("UAV {uav} step {step}: {later:?} is within {threshold} of {earlier:?} two steps before (winding)")]
    Winding {
        uav: usize,
        step: usize,
        earlier: Area,
        later: Area,
        threshold: usize,
    },
    #[error("UAV {uav}: the plan ends {last:?} → {end:?} with no legal next move")]
    DeadEnd { uav: usize, last: Area, end: Area },
    #[error(
        "step {step}: UAVs {a} at {area_a:?} and {b} at {area_b:?} are closer than {separation}"
    )]
    Collision {
        step: usize,
        a: usize,
        b: usize,
        area_a: Area,
        area_b: Area,
        separation: usize,
    },
}

/// Check `plans` (per UAV, one area per step `1..N_H`) against every constraint of §9:
/// grid and no-fly, unit moves (or holds if `hover`), anti-winding within the plan and
/// from steps −1 and 0, a legal move after the last step (if `terminal_continuation`),
/// and separation between UAVs at each step `1..N_H`.
pub fn check_plan(
    req: &PlanRequest,
    settings: &PlannerSettings,
    plans: &[Vec<Area>],
) -> Result<(), Violation> {
    let horizon = req.horizon();
    let (nx, ny) = (req.cost.nx, req.cost.ny);
    if plans.len() != req.uavs() {
        return Err(Violation::UavCount {
            got: plans.len(),
            uavs: req.uavs(),
        });
    }
    for (uav, plan) in plans.iter().enumerate() {
        if plan.len() != horizon {
            return Err(Violation::Length {
                uav,
                got: plan.len(),
                horizon,
            });
        }
        // The full sequence from step −1 (if known) through N_H.
        let mut seq: Vec<Option<Area>> = vec![req.previous_of(uav), Some(req.starts[uav])];
        seq.extend(plan.iter().map(|&a| Some(a)));
        for (j, &area) in plan.iter().enumerate() {
            let step = j + 1;
            if !((1..=nx).contains(&area.0) && (1..=ny).contains(&area.1)) {
                return Err(Violation::Outside { uav, step, area });
            }
            if settings.no_fly.contains(&area) {
                return Err(Violation::NoFly { uav, step, area });
            }
            let from = if j == 0 { req.starts[uav] } else { plan[j - 1] };
            let d = linf(from, area);
            if !(d == 1 || (d == 0 && settings.hover)) {
                return Err(Violation::Move {
                    uav,
                    step,
                    from,
                    to: area,
                });
            }
            if let Some(threshold) = settings.winding() {
                // seq index of step s is s + 1.
                if let Some(earlier) = seq[step - 1] {
                    if linf(earlier, area) < threshold {
                        return Err(Violation::Winding {
                            uav,
                            step,
                            earlier,
                            later: area,
                            threshold,
                        });
                    }
                }
            }
        }
        if settings.terminal_continuation && horizon > 0 {
            let grid = Grid::new(nx, ny, settings);
            let last = if horizon >= 2 {
                plan[horizon - 2]
            } else {
                req.starts[uav]
            };
            let end = plan[horizon - 1];
            if !has_continuation(&grid, Some(last), end, settings.winding()) {
                return Err(Violation::DeadEnd { uav, last, end });
            }
        }
    }
    if settings.separation > 0 {
        for j in 0..horizon {
            for a in 0..plans.len() {
                for b in a + 1..plans.len() {
                    let (area_a, area_b) = (plans[a][j], plans[b][j]);
                    if linf(area_a, area_b) < settings.separation {
                        return Err(Violation::Collision {
                            step: j + 1,
                            a,
                            b,
                            area_a,
                            area_b,
                            separation: settings.separation,
                        });
                    }
                }
            }
        }
    }
    Ok(())
}
