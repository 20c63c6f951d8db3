//! Library side of `spillsense plan --cost FILE --start M,N [--start M,N …]`.
//!
//! Flags the binary maps onto [`PlannerSettings`]:
//! `--backend highs|microlp|exact` (`backend`), `--time-limit SECONDS` (`time_limit_s`),
//! `--gap REL` (`mip_rel_gap`), `--hover` (`hover = true`), `--no-anti-winding`
//! (`anti_winding = None`), `--anti-winding D` (`anti_winding = Some(D)`),
//! `--separation S` (`separation`), `--no-fly M,N` repeated (`no_fly`). Parse `M,N` with
//! [`parse_area`].
use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use super::outcome::PlanStatus;
use super::receding::RecedingPlanner;
use super::request::PlanRequest;
use super::settings::{PlannerSettings, SettingsError};
use super::Planner;
use crate::costmap::{Area, CostMap, CostMapError};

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
    Settings(#[from] SettingsError),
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

/// Plan once from a cost CSV (`k,m,n,U`, see [`CostMap::read_csv`]) and the UAVs'
/// current areas. The JSON always carries a flyable plan (a fallback if the solver
/// found none, see `source`):
/// `{"status", "objective", "raw_objective", "mip_gap", "solve_time_s", "backend",
/// "source", "message", "plans": [[[m, n], …] per UAV, one pair per step 1..N_H]}`.
/// `Err` only for unreadable input or invalid settings; an infeasible or invalid
/// request is a status.
pub fn run_plan_cli(
    cost_csv: &Path,
    starts: &[Area],
    settings: &PlannerSettings,
) -> Result<Value, PlanCliError> {
    settings.validate()?;
    let file = std::fs::File::open(cost_csv).map_err(|source| PlanCliError::Open {
        path: cost_csv.into(),
        source,
    })?;
    let cost =
        CostMap::read_csv(std::io::BufReader::new(file)).map_err(|source| PlanCliError::Cost {
            path: cost_csv.into(),
            source,
        })?;
    let mut planner = RecedingPlanner::from_settings(settings.clone())?;
    let out = planner.plan(&PlanRequest::new(cost, starts.to_vec()));
    let message = match &out.status {
        PlanStatus::Invalid(m) | PlanStatus::Failed(m) => Some(m.clone()),
        _ => None,
    };
    let gap = match out.status {
        PlanStatus::Feasible { gap } => Some(gap),
        _ => out.mip_gap,
    };
    Ok(json!({
        "status": out.status.name(),
        "objective": out.objective,
        "raw_objective": out.raw_objective,
        "mip_gap": gap,
        "solve_time_s": out.solve_time.as_secs_f64(),
        "backend": out.backend,
        "source": out.source,
        "message": message,
        "plans": out.plans.iter().map(|p| p.iter().map(|&(m, n)| [m, n]).collect::<Vec<_>>()).collect::<Vec<_>>(),
    }))
}
