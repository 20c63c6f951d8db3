//! `spillsense simulate`: the true process alone, from `t_start` to `t_end`, with
//! concentration snapshots as CSV and heat maps.
use std::path::{Path, PathBuf};

use plotters::style::RGBColor;

use super::{ensure_dir, progress_bar, AppError};
use crate::io::csv_table::{CsvText, Sci, Shortest};
use crate::process::integrate;
use crate::report::heatmap::{self, HeatMap, Overlay};
use crate::report::write_atomic;
use crate::scenario::Scenario;

/// What `simulate` wrote.
#[derive(Debug)]
pub struct SimulateReport {
    pub snapshot_times: Vec<f64>,
    pub files: Vec<PathBuf>,
    /// Total mass `Σ c` at the end (units of `c`).
    pub final_total: f64,
}

pub const TRACK_COLORS: [RGBColor; 4] = [
    RGBColor(230, 60, 60),
    RGBColor(255, 160, 20),
    RGBColor(240, 240, 240),
    RGBColor(80, 200, 255),
];

/// Integrate the true process and write `DIR/concentration.csv` (`t,m,n,x,y,c`,
/// interior nodes, 1-based `m, n`), one PNG heat map per snapshot time with the source
/// tracks drawn, and the resolved scenario as `DIR/scenario.toml`.
pub fn simulate(s: &Scenario, out: &Path, show_progress: bool) -> Result<SimulateReport, AppError> {
    ensure_dir(out)?;
    let model = s.process_model();
    let grid = model.grid;
    let theta = s.theta();
    let p = &s.process;
    let steps = ((p.t_end - p.t_start) / p.dt).round() as usize;
    // Snapshot times rounded to the step grid, each kept once; reported as the step's
    // exact time `t_start + k dt` snapped to the step (no accumulated round-off).
    let mut wanted: Vec<usize> = p
        .snapshot_times
        .iter()
        .map(|t| ((t - p.t_start) / p.dt).round() as usize)
        .collect();
    wanted.sort_unstable();
    wanted.dedup();
    let step_time = |k: usize| {
        let t = p.t_start + k as f64 * p.dt;
        let snapped = (t / p.dt).round() * p.dt;
        if (snapped - t).abs() < 1e-9 * p.dt.max(1.0) {
            snapped
        } else {
            t
        }
    };
    let pb = progress_bar(steps as u64, "simulate");
    if !show_progress {
        pb.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let mut snaps: Vec<(f64, Vec<f64>)> = Vec::new();
    let mut c = vec![0.0; model.n_states()];
    let mut k = 0usize;
    integrate(&model, &mut c, &theta, p.t_start, p.t_end, p.dt, |_, c| {
        if wanted.binary_search(&k).is_ok() {
            snaps.push((step_time(k), c.to_vec()));
        }
        k += 1;
        if k % 100 == 0 {
            pb.set_position(k as u64);
        }
    });
    pb.finish_and_clear();
    if let Some((i, v)) = c.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(AppError::Invalid(format!(
            "the process produced a non-finite value {v} at state {i}: reduce process.dt"
        )));
    }
    let mut table = CsvText::new(["t", "m", "n", "x", "y", "c"]);
    for (t, field) in &snaps {
        for (i, v) in field.iter().enumerate() {
            let (m, n) = grid.node_of(i);
            let [x, y] = grid.node(m, n);
            table
                .row(&(Shortest(*t), m, n, Shortest(x), Shortest(y), Sci(*v)))
                .map_err(AppError::Output)?;
        }
    }
    let csv = table.finish();
    let mut files = Vec::new();
    let csv_path = out.join("concentration.csv");
    write_atomic(&csv_path, csv.as_bytes()).map_err(AppError::io(&csv_path))?;
    files.push(csv_path);
    let toml_path = out.join("scenario.toml");
    write_atomic(&toml_path, s.to_toml().as_bytes()).map_err(AppError::io(&toml_path))?;
    files.push(toml_path);
    // One colour range for all snapshots. The central scheme with the paper's tiny `d`
    // (cell Péclet number ≈ 10⁶) is dispersive and produces negative values; the
    // range shows them rather than clipping them away.
    let hi = snaps
        .iter()
        .flat_map(|(_, f)| f.iter().copied())
        .fold(0.0, f64::max);
    let lo = snaps
        .iter()
        .flat_map(|(_, f)| f.iter().copied())
        .fold(0.0, f64::min);
    for (t, field) in &snaps {
        let tracks: Vec<Vec<[f64; 2]>> = model
            .sources
            .iter()
            .map(|src| {
                let n = ((t - p.t_start) / 1.0).ceil().max(1.0) as usize;
                (0..=n)
                    .map(|j| src.position(p.t_start + (t - p.t_start) * j as f64 / n as f64))
                    .collect()
            })
            .collect();
        let overlays = tracks
            .iter()
            .enumerate()
            .map(|(i, pts)| Overlay {
                label: if s.sources[i].name.is_empty() {
                    format!("source {}", i + 1)
                } else {
                    s.sources[i].name.clone()
                },
                points: pts,
                color: TRACK_COLORS[i % TRACK_COLORS.len()],
                mark_end: true,
            })
            .collect();
        let path = out.join(format!("concentration_t{}.png", fmt_time(*t)));
        heatmap::render(
            &HeatMap {
                title: format!("{}: concentration c at t = {} s", s.name, fmt_time(*t)),
                grid,
                values: field,
                range: Some((lo, if hi > lo { hi } else { lo + 1.0 })),
                unit: format!("concentration c ({})", concentration_unit(s)),
                overlays,
            },
            &path,
        )
        .map_err(AppError::Output)?;
        files.push(path);
    }
    Ok(SimulateReport {
        snapshot_times: snaps.iter().map(|s| s.0).collect(),
        files,
        final_total: c.iter().sum(),
    })
}

/// The unit of `c` as a figure writes it: `g` (literal source weights) or `g/m²`
/// (weights per cell area).
pub fn concentration_unit(s: &Scenario) -> &'static str {
    match s.process.source_scaling {
        crate::process::SourceScaling::Literal => "g",
        crate::process::SourceScaling::PerArea => "g/m²",
    }
}

/// `100`, `-30`, `12.5`: a time for a file name.
pub fn fmt_time(t: f64) -> String {
    if (t - t.round()).abs() < 1e-9 {
        format!("{}", t.round() as i64)
    } else {
        format!("{t:.1}")
    }
}
