//! Heat maps of `U_kmn`, one PNG per future step `k`, with area centres
//! `Q_mn = (D_xy m, D_xy n)` in metres on the axes and a colour bar.
//!
//! The colour scale is linear in `U`, or in `log₁₀ U` when every finite value is
//! positive and they span more than three decades (as `1/σ_min` does). Non-finite
//! values are drawn grey. Each file is rendered to a temporary name in the target
//! folder and renamed into place, so an error never leaves a half-written PNG.
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;

use super::map::{CostMap, CostMapError};

const W: u32 = 720;
const H: u32 = 600;
const BAR: u32 = 130;

/// How values become colours.
#[derive(Clone, Copy)]
struct Scale {
    log: bool,
    lo: f64,
    hi: f64,
}

impl Scale {
    fn of(map: &CostMap) -> Scale {
        let finite: Vec<f64> = map
            .values()
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .collect();
        let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if finite.is_empty() {
            return Scale {
                log: false,
                lo: 0.0,
                hi: 1.0,
            };
        }
        let log = lo > 0.0 && hi / lo > 1e3;
        let (lo, hi) = if log {
            (lo.log10(), hi.log10())
        } else {
            (lo, hi)
        };
        let (lo, hi) = if hi > lo {
            (lo, hi)
        } else {
            (lo - 0.5, hi + 0.5)
        };
        Scale { log, lo, hi }
    }

    fn colour(&self, u: f64) -> RGBColor {
        if !u.is_finite() {
            return RGBColor(160, 160, 160);
        }
        let v = if self.log { u.log10() } else { u };
        let h = ((v - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0);
        ViridisRGB.get_color_normalized(h, 0.0, 1.0)
    }
}

/// A colour-bar tick label.
fn tick(v: f64) -> String {
    if v == 0.0 || (1e-2..1e4).contains(&v.abs()) {
        format!("{v:.3}")
    } else {
        format!("{v:.2e}")
    }
}

fn plot_err<E: std::fmt::Display>(e: E) -> CostMapError {
    CostMapError::Plot(e.to_string())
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
    let scale = Scale::of(map);
    let mut out = Vec::with_capacity(map.steps);
    for k in 1..=map.steps {
        let path = dir.join(format!("{prefix}_k{k:02}.png"));
        // Same folder, so the rename is atomic; `.png` last so the encoder knows it.
        let tmp = dir.join(format!(".{prefix}_k{k:02}.tmp-{}.png", std::process::id()));
        let r = draw(map, k, d_xy, t, scale, &tmp);
        if let Err(e) = r.and_then(|_| std::fs::rename(&tmp, &path).map_err(CostMapError::from)) {
            let _ = std::fs::remove_file(&tmp);
            return Err(e);
        }
        out.push(path);
    }
    Ok(out)
}

fn draw(
    map: &CostMap,
    k: usize,
    d_xy: f64,
    t: f64,
    scale: Scale,
    path: &Path,
) -> Result<(), CostMapError> {
    crate::report::register_fonts();
    let root = BitMapBackend::new(path, (W, H)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (main, bar) = root.split_horizontally(W - BAR);
    let label = if scale.log { "log10 U" } else { "U" };
    let (x0, x1) = (0.5 * d_xy, (map.nx as f64 + 0.5) * d_xy);
    let (y0, y1) = (0.5 * d_xy, (map.ny as f64 + 0.5) * d_xy);
    let mut chart = ChartBuilder::on(&main)
        .caption(
            format!("U_kmn at t = {t:.1} s, step k = {k}"),
            ("sans-serif", 22),
        )
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (m), area centres D_xy m")
        .y_desc("y (m), area centres D_xy n")
        .x_labels(map.nx.min(10))
        .y_labels(map.ny.min(10))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .draw()
        .map_err(plot_err)?;
    chart
        .draw_series((1..=map.ny).flat_map(|n| {
            (1..=map.nx).map(move |m| {
                let (cx, cy) = (m as f64 * d_xy, n as f64 * d_xy);
                let c = scale.colour(map.get(k, m, n));
                Rectangle::new(
                    [
                        (cx - 0.5 * d_xy, cy - 0.5 * d_xy),
                        (cx + 0.5 * d_xy, cy + 0.5 * d_xy),
                    ],
                    c.filled(),
                )
            })
        }))
        .map_err(plot_err)?;

    // Colour bar over the range of the whole map (all steps share it).
    let mut cb = ChartBuilder::on(&bar)
        .caption(label, ("sans-serif", 16))
        .margin_top(40)
        .margin_bottom(50)
        .margin_right(10)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..1.0, scale.lo..scale.hi)
        .map_err(plot_err)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(6)
        .y_label_style(("sans-serif", 14))
        .y_label_formatter(&|v| tick(*v))
        .draw()
        .map_err(plot_err)?;
    let steps = 100;
    let dv = (scale.hi - scale.lo) / steps as f64;
    cb.draw_series((0..steps).map(|i| {
        let v = scale.lo + i as f64 * dv;
        let h = (i as f64 + 0.5) / steps as f64;
        Rectangle::new(
            [(0.0, v), (1.0, v + dv)],
            ViridisRGB.get_color_normalized(h, 0.0, 1.0).filled(),
        )
    }))
    .map_err(plot_err)?;
    root.present().map_err(plot_err)?;
    Ok(())
}
