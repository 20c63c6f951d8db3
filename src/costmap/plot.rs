//! Heat maps of `U_kmn`, one PNG per future step `k`, with area centres
//! `Q_mn = (D_xy m, D_xy n)` in metres on the axes and a colour bar.
//!
//! The colour scale is linear in `U`, or in `log₁₀ U` when every finite value is
//! positive and they span more than three decades (as `1/σ_min` does); the bar is then
//! labelled `10ⁿ`. Non-finite values are drawn grey. The figures are
//! [`crate::report::heatmap::FieldPlot`]s (the layout and tick policy of every figure),
//! written atomically.
use std::path::{Path, PathBuf};

use super::map::{CostMap, CostMapError};
use crate::report::colourbar::{finite_range, ColourScale};
use crate::report::figure;
use crate::report::heatmap::{Cell, FieldPlot};

const W: u32 = 720;
const H: u32 = 600;

/// The colour scale of a whole map (all steps share it).
fn scale_of(map: &CostMap) -> ColourScale {
    let Some((lo, hi)) = finite_range(map.values()) else {
        return ColourScale::linear(0.0, 1.0);
    };
    if lo > 0.0 && hi / lo > 1e3 {
        return ColourScale {
            lo: lo.log10(),
            hi: hi.log10(),
            log: true,
        };
    }
    if hi > lo {
        ColourScale::linear(lo, hi)
    } else {
        ColourScale::linear(lo - 0.5, hi + 0.5)
    }
}

/// `100`, `12.5`: a time for a title.
fn seconds(t: f64) -> String {
    if (t - t.round()).abs() < 1e-9 {
        format!("{}", t.round())
    } else {
        format!("{t:.1}")
    }
}

/// The figure of step `k` (1-based) of `map`, planned at time `t` (s).
pub fn figure(map: &CostMap, k: usize, d_xy: f64, t: f64) -> FieldPlot<'static> {
    let scale = scale_of(map);
    let cells = (1..=map.ny)
        .flat_map(|n| {
            (1..=map.nx).map(move |m| {
                let (cx, cy) = (m as f64 * d_xy, n as f64 * d_xy);
                Cell {
                    x: (cx - 0.5 * d_xy, cx + 0.5 * d_xy),
                    y: (cy - 0.5 * d_xy, cy + 0.5 * d_xy),
                    value: map.get(k, m, n),
                }
            })
        })
        .collect();
    FieldPlot {
        size: (W, H),
        title: format!(
            "cost map U_kmn planned at t = {} s, step k = {k}",
            seconds(t)
        ),
        x_title: "east x of the area centre (m)".into(),
        y_title: "north y of the area centre (m)".into(),
        x_range: (0.5 * d_xy, (map.nx as f64 + 0.5) * d_xy),
        y_range: (0.5 * d_xy, (map.ny as f64 + 0.5) * d_xy),
        cells,
        scale,
        // U's unit is the measure's (`costmap.measure`); the blend is dimensionless.
        bar_title: if scale.log {
            "U (unit of the measure, log scale)".into()
        } else {
            "U (unit of the measure)".into()
        },
        overlays: Vec::new(),
    }
}

/// Write `{prefix}_k{k:02}.png` for `k = 1..steps` into `dir` (created if missing);
/// returns the paths in step order.
pub fn write_cost_map_pngs(
    map: &CostMap,
    d_xy: f64,
    t: f64,
    dir: &Path,
    prefix: &str,
) -> Result<Vec<PathBuf>, CostMapError> {
    std::fs::create_dir_all(dir)?;
    let mut out = Vec::with_capacity(map.steps);
    for k in 1..=map.steps {
        let path = dir.join(format!("{prefix}_k{k:02}.png"));
        figure::render(&figure(map, k, d_xy, t), &path).map_err(CostMapError::Plot)?;
        out.push(path);
    }
    Ok(out)
}
