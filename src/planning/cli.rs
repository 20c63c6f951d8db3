//! Library side of `spillsense plan --cost FILE --start M,N [--start M,N …]`.
//!
//! Flags the binary maps onto [`PlannerSettings`]:
//! `--backend fleet|highs|microlp|exact` (`backend`), `--time-limit SECONDS` (`time_limit_s`),
//! `--gap REL` (`mip_rel_gap`), `--hover` (`hover = true`), `--no-anti-winding`
//! (`anti_winding = None`), `--anti-winding D` (`anti_winding = Some(D)`),
//! `--separation S` (`separation`), `--no-fly M,N` repeated (`no_fly`). Parse `M,N` with
//! [`parse_area`]. `--previous M,N` (once per UAV, in `--start` order) gives the area
//! before the start, so that anti-winding across replans can be reproduced.
use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use super::outcome::{PlanSource, PlanStatus};
use super::receding::RecedingPlanner;
use super::request::{PlanRequest, RequestError};
use super::settings::PlannerSettings;
use super::Planner;
use crate::costmap::{Area, CostMap, CostMapError};
use crate::field_error::FieldError;

#[derive(Debug, thiserror::Error)]
pub enum PlanCliError {
    #[error("cannot open cost map {path}: {source}")]
    Open {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Cost { path: PathBuf, source: CostMapError },
    #[error(transparent)]
    Settings(#[from] FieldError),
    #[error("{0}")]
    Request(#[from] RequestError),
    #[error("{got} --previous areas for {uavs} --start areas: give one per UAV or none")]
    PreviousCount { got: usize, uavs: usize },
}

/// Parse `M,N` (1-based area indices).
pub fn parse_area(s: &str) -> Result<Area, String> {
    let (m, n) = s
        .split_once(',')
        .ok_or_else(|| format!("`{s}` is not M,N"))?;
    let idx = |t: &str| match t.trim().parse::<usize>() {
        Ok(v) if v >= 1 => Ok(v),
        _ => Err(format!("`{t}` in `{s}` is not a 1-based area index")),
    };
    Ok((idx(m)?, idx(n)?))
}

/// Plan once from a cost CSV (`k,m,n,U`, see [`CostMap::read_csv`]; negative costs
/// are allowed, the planner works on the affinely normalised map), the UAVs' current
/// areas and optionally their previous areas. The JSON always carries a flyable plan
/// (a fallback if the solver found none, see `source`):
/// `{"status", "objective", "lower_bound", "gap", "normalized_objective",
/// "normalized_lower_bound", "solve_time_s", "backend", "source", "search", "message",
/// "plans": [[[m, n], …] per UAV, one pair per step 1..N_H]}`. `objective` and
/// `lower_bound` are `J` of (42) in the units of the input file; the normalised ones are
/// on the map scaled to `[0, 1]`, which the solvers see.
///
/// `Err` for unreadable input, invalid settings, and requests that cannot be planned
/// (a start outside the grid, starts closer than the separation); an infeasible
/// request is an outcome (`"status": "infeasible"`), not an error.
pub fn run_plan_cli(
    cost_csv: &Path,
    starts: &[Area],
    previous: &[Area],
    settings: &PlannerSettings,
) -> Result<Value, PlanCliError> {
    settings.validate()?;
    if !previous.is_empty() && previous.len() != starts.len() {
        return Err(PlanCliError::PreviousCount {
            got: previous.len(),
            uavs: starts.len(),
        });
    }
    let file = std::fs::File::open(cost_csv).map_err(|source| PlanCliError::Open {
        path: cost_csv.into(),
        source,
    })?;
    let cost =
        CostMap::read_csv(std::io::BufReader::new(file)).map_err(|source| PlanCliError::Cost {
            path: cost_csv.into(),
            source,
        })?;
    let req = PlanRequest::new(cost, starts.to_vec())
        .with_previous(previous.iter().map(|&p| Some(p)).collect());
    req.validate_for(settings)?;
    let mut planner = RecedingPlanner::from_settings(settings.clone())?;
    let out = planner.plan(&req);
    let message = match (&out.status, out.source) {
        (PlanStatus::Invalid(m) | PlanStatus::Failed(m), _) => Some(m.clone()),
        (_, PlanSource::Hold) => {
            Some("no plan keeps separation and no-fly: every UAV holds its area".into())
        }
        _ => None,
    };
    let gap = match out.status {
        PlanStatus::Feasible { gap } => Some(gap),
        _ => out.mip_gap,
    };
    // Undo the normalisation Û = (U − lo)/span for the bound: J = span·Ĵ + N·N_H·lo.
    let terms = (req.uavs() * req.horizon()) as f64;
    let raw_bound = out
        .lower_bound
        .zip(affine_scale(&req.cost))
        .map(|(b, (lo, span))| span * b + terms * lo);
    Ok(json!({
        "status": out.status.name(),
        "objective": out.raw_objective,
        "lower_bound": raw_bound,
        "gap": gap,
        "normalized_objective": out.objective,
        "normalized_lower_bound": out.lower_bound,
        "solve_time_s": out.solve_time.as_secs_f64(),
        "backend": out.backend,
        "source": out.source,
        "search": out.search,
        "message": message,
        "plans": out.plans.iter().map(|p| p.iter().map(|&(m, n)| [m, n]).collect::<Vec<_>>()).collect::<Vec<_>>(),
    }))
}

/// `(lo, span)` of [`CostMap::normalized`] over the finite values (`span = 0` for a
/// constant map); `None` without finite values.
fn affine_scale(cost: &CostMap) -> Option<(f64, f64)> {
    let (lo, hi) = cost
        .values()
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    lo.is_finite().then_some((lo, hi - lo))
}
