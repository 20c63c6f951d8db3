//! `/api/snapshot.png?strategy=…&t=…&field=…`: the map at one time as a PNG for a
//! briefing or an incident report. It is the page's view drawn by the figures'
//! renderer (`report::heatmap`): the field at the newest frame at or before `t`, the
//! UAVs' trails to `t` with their positions marked, the sources' tracks, the colour
//! bar with the quantity and its unit, axes in metres east and north of the origin
//! (the scale), and a title with `t`, the UTC time and the origin of a georeferenced
//! run. Errors are `{"error": …}` with a 4xx status, as the rest of the API.
use std::sync::Arc;

use axum::extract::rejection::QueryRejection;
use axum::extract::{Query, State};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;

use super::api::{at_or_before, bad_query, pick, record_index, ApiError};
use super::Shared;
use crate::geo::Epoch;
use crate::grid::Grid;
use crate::report::figure::to_png;
use crate::report::heatmap::{HeatMap, Overlay};
use crate::report::lines::PALETTE;

/// `?strategy=NAME&t=SECONDS&field=estimate|std_error|concentration|chi3`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SnapshotQuery {
    pub strategy: Option<String>,
    pub t: Option<f64>,
    pub field: Option<String>,
}

/// The field names of the page and their labels.
const FIELDS: [(&str, &str); 4] = [
    ("estimate", "estimate ĉ"),
    ("std_error", "standard error √diag P₃"),
    ("concentration", "true concentration c"),
    ("chi3", "χ₃ = z − ẑ"),
];

pub async fn snapshot(
    State(sh): State<Arc<Shared>>,
    q: Result<Query<SnapshotQuery>, QueryRejection>,
) -> Result<Response, ApiError> {
    let Query(q) = q.map_err(bad_query)?;
    let data = sh.data();
    let s = pick(&data, q.strategy.as_deref())?;
    let k = record_index(s, q.t)?;
    let t = s.series.t[k];
    let name = q.field.as_deref().unwrap_or("estimate");
    let Some(&(_, label)) = FIELDS.iter().find(|(n, _)| *n == name) else {
        return Err(ApiError(
            StatusCode::BAD_REQUEST,
            format!(
                "unknown field `{name}`: one of {}",
                FIELDS.map(|f| f.0).join(", ")
            ),
        ));
    };
    let f = &s.fields;
    let times: Vec<f64> = f.frames.iter().map(|fr| fr.t).collect();
    let frame = at_or_before(&times, t)
        .map(|j| &f.frames[j])
        .ok_or_else(|| {
            ApiError(
                StatusCode::NOT_FOUND,
                format!("no field frame at or before t = {t} s yet"),
            )
        })?;
    let values = match name {
        "estimate" => Some(&frame.estimate),
        "std_error" => Some(&frame.std_error),
        "concentration" => frame.concentration.as_ref(),
        _ => frame.chi3.as_ref(),
    }
    .filter(|v| !v.is_empty())
    .ok_or_else(|| {
        ApiError(
            StatusCode::NOT_FOUND,
            format!("this run has no `{name}` field (a live run has no truth)"),
        )
    })?;
    let grid = Grid::new(f.grid.nx, f.grid.ny, f.grid.h);
    if values.len() != grid.n_states() {
        return Err(ApiError(
            StatusCode::INTERNAL_SERVER_ERROR,
            format!(
                "fields.json: the frame at t = {} s has {} values for {} nodes",
                frame.t,
                values.len(),
                grid.n_states()
            ),
        ));
    }
    let trails: Vec<Vec<[f64; 2]>> = s
        .series
        .positions
        .iter()
        .map(|p| p[..=k.min(p.len().saturating_sub(1))].to_vec())
        .collect();
    let st = &f.steps;
    let tracks: Vec<Vec<[f64; 2]>> = match at_or_before(&st.t, t) {
        Some(j) => (0..f.source_names.len())
            .map(|i| {
                st.sources[..=j]
                    .iter()
                    .filter_map(|p| p.get(i).copied())
                    .collect()
            })
            .collect(),
        None => Vec::new(),
    };
    let mut overlays: Vec<Overlay> = trails
        .iter()
        .enumerate()
        .map(|(i, p)| Overlay {
            label: format!("UAV {}", i + 1),
            points: p,
            color: PALETTE[i % PALETTE.len()],
            mark_end: true,
        })
        .collect();
    overlays.extend(tracks.iter().zip(&f.source_names).map(|(p, n)| Overlay {
        label: format!("source {n}"),
        points: p,
        color: plotters::style::RGBColor(40, 40, 40),
        mark_end: true,
    }));
    let utc = f
        .geo
        .as_ref()
        .and_then(|g| g.start_time.as_deref())
        .and_then(|st| Epoch::parse(st).ok())
        .map(|e| {
            format!(
                ", {}",
                Epoch {
                    unix_seconds: e.unix_seconds + t
                }
                .to_iso8601()
            )
        })
        .unwrap_or_default();
    let origin = f
        .geo
        .as_ref()
        .map(|g| format!(", origin {:.4}° N {:.4}° E", g.origin[0], g.origin[1]))
        .unwrap_or_default();
    let map = HeatMap {
        title: format!("{label}, {}: t = {t} s{utc}{origin}", s.name),
        grid,
        values,
        range: None,
        unit: format!("{label} ({})", f.units.concentration),
        overlays,
    };
    // One 760 × 640 bitmap, drawn in the handler (tens of ms).
    let png = to_png(&map.field()).map_err(|e| ApiError(StatusCode::INTERNAL_SERVER_ERROR, e))?;
    Ok(([(header::CONTENT_TYPE, "image/png")], png).into_response())
}
