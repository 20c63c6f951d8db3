//! The JSON API: `/api/meta`, `/api/state?strategy=…&t=…`, `/api/series?strategy=…`,
//! `/api/coastline`. Every error is `{"error": "…"}` with a 4xx status for a bad
//! request; no handler panics on any input. See the README's "See it on a map".
use std::sync::Arc;

use axum::extract::rejection::QueryRejection;
use axum::extract::{Query, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Deserialize;
use serde_json::{json, Value};

use super::run_dir::{RunData, StrategyData};
use super::Shared;
use crate::geo::LocalFrame;

/// Tolerance on a requested time, s: `t` within 1 µs of the recorded span is in it
/// (the recorded times are rounded to whole ns).
const T_TOL: f64 = 1e-6;

/// A failed request: its status and the message of `{"error": …}`.
#[derive(Debug)]
pub struct ApiError(pub StatusCode, pub String);

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (self.0, Json(json!({ "error": self.1 }))).into_response()
    }
}

pub(crate) fn bad_query(r: QueryRejection) -> ApiError {
    ApiError(
        StatusCode::BAD_REQUEST,
        format!("malformed query: {}", r.body_text()),
    )
}

/// `?strategy=NAME`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StrategyQuery {
    pub strategy: Option<String>,
}

/// `?strategy=NAME&t=SECONDS`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateQuery {
    pub strategy: Option<String>,
    pub t: Option<f64>,
}

pub(crate) fn pick<'a>(
    data: &'a RunData,
    name: Option<&str>,
) -> Result<&'a StrategyData, ApiError> {
    let names = || {
        data.strategies
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    match name {
        None => data.strategies.first().ok_or_else(|| {
            ApiError(
                StatusCode::NOT_FOUND,
                "the run directory holds no strategy yet".into(),
            )
        }),
        Some(n) => data.strategies.iter().find(|s| s.name == n).ok_or_else(|| {
            ApiError(
                StatusCode::NOT_FOUND,
                format!("unknown strategy `{n}`: this run has {}", names()),
            )
        }),
    }
}

fn frame_of(s: &StrategyData) -> Option<LocalFrame> {
    s.fields
        .geo
        .as_ref()
        .map(|g| LocalFrame::new(g.origin[0], g.origin[1], g.rotation_deg))
}

/// `/api/meta`: the run's static facts and every strategy's recorded times.
pub async fn meta(
    State(sh): State<Arc<Shared>>,
    q: Result<Query<StrategyQuery>, QueryRejection>,
) -> Result<Json<Value>, ApiError> {
    let Query(q) = q.map_err(bad_query)?;
    let data = sh.data();
    let s = pick(&data, q.strategy.as_deref())?;
    let f = &s.fields;
    let extent = [
        (f.grid.nx + 1) as f64 * f.grid.h,
        (f.grid.ny + 1) as f64 * f.grid.h,
    ];
    let strategies: Vec<Value> = data
        .strategies
        .iter()
        .map(|x| {
            json!({
                "name": x.name,
                "times": x.series.t,
                "field_times": x.fields.frames.iter().map(|f| f.t).collect::<Vec<_>>(),
                "plan_times": x.plans.iter().map(|p| p.t).collect::<Vec<_>>(),
            })
        })
        .collect();
    let truth = f.theta.is_some()
        && f.frames
            .iter()
            .all(|fr| fr.concentration.is_some() && fr.chi3.is_some());
    let fields: Vec<&str> = if truth {
        vec!["estimate", "std_error", "concentration", "chi3"]
    } else {
        vec!["estimate", "std_error"]
    };
    Ok(Json(json!({
        "dir": data.dir.display().to_string(),
        "version": sh.version(),
        "reload_error": sh.reload_error(),
        "scenario": f.scenario,
        "strategy": s.name,
        "strategies": strategies,
        "units": f.units,
        "grid": f.grid,
        "extent_m": extent,
        "areas": f.areas,
        "horizon_steps": f.horizon_steps,
        "plan_period_s": f.plan_period_s,
        "n_uavs": s.series.positions.len(),
        "source_names": f.source_names,
        "theta": f.theta,
        "truth_known": truth,
        "fields": fields,
        "geo": f.geo,
        "graticule": frame_of(s).map(|fr| super::map::graticule(&fr, extent)),
        "coastline": sh.coastline.is_some(),
    })))
}

/// The index of the last entry of sorted `ts` at or before `t`.
pub(crate) fn at_or_before(ts: &[f64], t: f64) -> Option<usize> {
    ts.partition_point(|&x| x <= t + 1e-9).checked_sub(1)
}

/// The index of the record shown at the requested `t` (the newest without one): the
/// last record at or before it; a time outside the recorded span is refused.
pub(crate) fn record_index(s: &StrategyData, t: Option<f64>) -> Result<usize, ApiError> {
    let ts = &s.series.t;
    let (Some(&t0), Some(&t1)) = (ts.first(), ts.last()) else {
        return Err(ApiError(
            StatusCode::NOT_FOUND,
            format!("strategy `{}` has no records yet", s.name),
        ));
    };
    let t = match t {
        None => t1,
        Some(t) if !t.is_finite() => {
            return Err(ApiError(
                StatusCode::BAD_REQUEST,
                format!("t = {t} is not a finite time in seconds"),
            ))
        }
        Some(t) if t < t0 - T_TOL || t > t1 + T_TOL => {
            return Err(ApiError(
                StatusCode::NOT_FOUND,
                format!(
                    "unknown time t = {t} s: strategy `{}` holds t from {t0} s to {t1} s",
                    s.name
                ),
            ))
        }
        Some(t) => t.clamp(t0, t1),
    };
    Ok(at_or_before(ts, t).unwrap_or(0))
}

/// `/api/state`: the map at time `t` (the newest record without `t`).
pub async fn state(
    State(sh): State<Arc<Shared>>,
    q: Result<Query<StateQuery>, QueryRejection>,
) -> Result<Json<Value>, ApiError> {
    let Query(q) = q.map_err(bad_query)?;
    let data = sh.data();
    let s = pick(&data, q.strategy.as_deref())?;
    let ts = &s.series.t;
    let k = record_index(s, q.t)?;
    let frame = frame_of(s);
    let uavs: Vec<Value> = s
        .series
        .positions
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let lat_lon = frame.as_ref().map(|fr| {
                let (la, lo) = fr.to_geodetic(p[k]);
                [la, lo]
            });
            let (status, mode) = s.fleet_now.as_ref().map_or((None, None), |f| f.status(i));
            json!({ "id": i + 1, "position": p[k], "lat_lon": lat_lon, "trail": &p[..=k],
                    "status_now": status, "mode_now": mode })
        })
        .collect();
    let f = &s.fields;
    let field = at_or_before(&f.frames.iter().map(|fr| fr.t).collect::<Vec<_>>(), ts[k])
        .map(|j| &f.frames[j]);
    let d = f.areas.d_xy;
    let plan = at_or_before(&s.plans.iter().map(|p| p.t).collect::<Vec<_>>(), ts[k])
        .map(|j| &s.plans[j])
        .map(|p| {
            json!({
                "t": p.t,
                "status": p.status,
                "areas": p.areas,
                "centres": p.areas.iter().map(|a| a.iter().map(|&(m, n)| [m as f64 * d, n as f64 * d]).collect::<Vec<_>>()).collect::<Vec<_>>(),
            })
        });
    let st = &f.steps;
    let sources: Vec<Value> = match at_or_before(&st.t, ts[k]) {
        Some(j) => f
            .source_names
            .iter()
            .enumerate()
            .filter(|(i, _)| st.sources[j].len() > *i)
            .map(|(i, name)| {
                let track: Vec<[f64; 2]> = st.sources[..=j]
                    .iter()
                    .filter_map(|p| p.get(i).copied())
                    .collect();
                json!({ "name": name, "position": st.sources[j][i], "track": track })
            })
            .collect(),
        None => Vec::new(),
    };
    Ok(Json(json!({
        "strategy": s.name,
        "t_requested": q.t,
        "t": ts[k],
        "index": k,
        "field_t": field.map(|fr| fr.t),
        "fields": field.map(|fr| json!({
            "estimate": fr.estimate,
            "std_error": fr.std_error,
            "concentration": fr.concentration,
            "chi3": fr.chi3,
        })),
        "theta_hat": s.series.theta_hat.iter().map(|v| v[k]).collect::<Vec<_>>(),
        "uavs": uavs,
        "plan": plan,
        "sources": sources,
    })))
}

/// `/api/series`: the time series of one strategy, with `θ̂`'s σ on the same times.
pub async fn series(
    State(sh): State<Arc<Shared>>,
    q: Result<Query<StrategyQuery>, QueryRejection>,
) -> Result<Json<Value>, ApiError> {
    let Query(q) = q.map_err(bad_query)?;
    let data = sh.data();
    let s = pick(&data, q.strategy.as_deref())?;
    let st = &s.fields.steps;
    // θ̂'s σ at each time-series row: the step record of the same time, if any.
    let theta_std: Vec<Vec<Option<f64>>> = (0..s.series.theta_hat.len())
        .map(|i| {
            s.series
                .t
                .iter()
                .map(|&t| {
                    at_or_before(&st.t, t)
                        .filter(|&j| (st.t[j] - t).abs() < T_TOL)
                        .and_then(|j| st.theta_std[j].get(i).copied().flatten())
                })
                .collect()
        })
        .collect();
    let plans: Vec<Value> = s
        .plans
        .iter()
        .map(|p| {
            json!({
                "t": p.t,
                "status": p.status,
                "cost_seconds": p.cost_seconds,
                "plan_seconds": p.plan_seconds,
            })
        })
        .collect();
    Ok(Json(json!({
        "strategy": s.name,
        "t": s.series.t,
        "theta_hat": s.series.theta_hat,
        "theta_std": theta_std,
        "theta": s.fields.theta,
        "theta_error_norm": s.series.theta_error_norm,
        "c_error_norm": s.series.c_error_norm,
        "chi3_norm": s.series.chi3_norm,
        "planner_status": s.series.planner_status,
        "plan_seconds": s.series.plan_seconds,
        "plans": plans,
    })))
}

/// `/api/coastline`: the `--coastline` GeoJSON's lines in local metres.
pub async fn coastline(State(sh): State<Arc<Shared>>) -> Result<Json<Value>, ApiError> {
    match &sh.coastline {
        Some(lines) => Ok(Json(json!({ "lines": lines }))),
        None => Err(ApiError(
            StatusCode::NOT_FOUND,
            "no coastline: start serve with --coastline FILE.geojson".into(),
        )),
    }
}

/// Every other path: 404, whatever it holds (`..`, encoded or not); nothing outside
/// the fixed routes is ever read.
pub async fn not_found(uri: axum::http::Uri) -> ApiError {
    let shown: String = uri.path().chars().take(200).collect();
    ApiError(StatusCode::NOT_FOUND, format!("no such page: {shown}"))
}
