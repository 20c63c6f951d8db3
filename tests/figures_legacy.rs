//! The layout checks can fail: the figures as `main` drew them before issue 26 (the
//! drawing code below is theirs, verbatim but for names) are rejected for what the
//! issue saw in `fig5_chi3_t100.png` and `fig2_parameter_errors.png`.
mod figures_support;

use figures_support as check;
use plotters::coord::Shift;
use plotters::prelude::*;
use spillsense::grid::Grid;
use spillsense::report::heatmap::{HeatMap, Overlay};
use spillsense::report::lines::{LineChart, Panel, Series, PALETTE};

/// `short_number` as it was: fixed 3 decimals, scientific below 1e-2.
pub fn short_number(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() < 1e-2 || v.abs() >= 1e4 {
        format!("{v:.1e}")
    } else {
        format!("{v:.3}")
    }
}

fn color_of(v: f64, lo: f64, hi: f64) -> RGBColor {
    let f = if hi > lo {
        ((v - lo) / (hi - lo)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ViridisRGB::get_color(f)
}

fn old_heatmap_draw<DB: DrawingBackend>(
    map: &HeatMap<'_>,
    root: &DrawingArea<DB, Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (main, bar) = root.split_horizontally(630);
    let [lx, ly] = map.grid.extent();
    let (lo, hi) = map.range.unwrap_or_else(|| {
        let lo = map
            .values
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(f64::INFINITY, f64::min);
        let hi = map
            .values
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(f64::NEG_INFINITY, f64::max);
        if lo.is_finite() {
            (lo, hi)
        } else {
            (0.0, 1.0)
        }
    });
    let mut chart = ChartBuilder::on(&main)
        .caption(&map.title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..lx, 0.0..ly)?;
    chart
        .configure_mesh()
        .x_desc("east x (m)")
        .y_desc("north y (m)")
        .disable_mesh()
        .draw()?;
    let h = map.grid.h;
    chart.draw_series(map.values.iter().enumerate().map(|(i, &v)| {
        let (m, n) = map.grid.node_of(i);
        let [x, y] = map.grid.node(m, n);
        Rectangle::new(
            [(x - h / 2.0, y - h / 2.0), (x + h / 2.0, y + h / 2.0)],
            color_of(v, lo, hi).filled(),
        )
    }))?;
    for o in &map.overlays {
        let pts: Vec<(f64, f64)> = o.points.iter().map(|p| (p[0], p[1])).collect();
        let color = o.color;
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))?
            .label(o.label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        if o.mark_end {
            if let Some(&last) = pts.last() {
                chart.draw_series(std::iter::once(Circle::new(last, 5, color.filled())))?;
            }
        }
    }
    if !map.overlays.is_empty() {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
    }
    // Colour bar.
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(40)
        .margin_bottom(50)
        .margin_right(35)
        .y_label_area_size(70)
        .caption(&map.unit, ("sans-serif", 14))
        .build_cartesian_2d(0.0..1.0, lo..(if hi > lo { hi } else { lo + 1.0 }))?;
    cb.configure_mesh()
        .disable_x_axis()
        .disable_mesh()
        .y_labels(6)
        .y_label_style(("sans-serif", 13))
        .y_label_formatter(&|v| short_number(*v))
        .draw()?;
    let steps = 100;
    let span = if hi > lo { hi - lo } else { 1.0 };
    cb.draw_series((0..steps).map(|k| {
        let a = lo + span * k as f64 / steps as f64;
        let b = lo + span * (k + 1) as f64 / steps as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            color_of(0.5 * (a + b), lo, lo + span).filled(),
        )
    }))?;
    Ok(())
}

fn old_lines_draw<DB: DrawingBackend>(
    c: &LineChart<'_>,
    root: &DrawingArea<DB, Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let root = root.titled(&c.title, ("sans-serif", 22))?;
    let areas = root.split_evenly((c.panels.len().max(1), 1));
    for (panel, area) in c.panels.iter().zip(areas) {
        let pts = panel.series.iter().flat_map(|s| s.points.iter());
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for &(x, y) in pts {
            if !x.is_finite() || !y.is_finite() || (panel.log_y && y <= 0.0) {
                continue;
            }
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (0.0, 1.0, if panel.log_y { 1e-6 } else { 0.0 }, 1.0);
        }
        if x1 <= x0 {
            x1 = x0 + 1.0;
        }
        if y1 <= y0 {
            y1 = y0
                + if panel.log_y {
                    y0.abs().max(1e-12)
                } else {
                    1.0
                };
        }
        let mut b = ChartBuilder::on(&area);
        b.margin(12).x_label_area_size(40).y_label_area_size(80);
        if panel.log_y {
            let mut ch = b.build_cartesian_2d(x0..x1, (y0..y1).log_scale())?;
            ch.configure_mesh()
                .x_desc(&c.x_label)
                .y_desc(&panel.y_label)
                .y_label_formatter(&|v| short_number(*v))
                .draw()?;
            for s in &panel.series {
                let color = s.color;
                ch.draw_series(LineSeries::new(
                    s.points.iter().copied().filter(|p| p.1 > 0.0),
                    color.stroke_width(2),
                ))?
                .label(s.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            }
            ch.configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()?;
        } else {
            let pad = 0.05 * (y1 - y0);
            let mut ch = b.build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))?;
            ch.configure_mesh()
                .x_desc(&c.x_label)
                .y_desc(&panel.y_label)
                .y_label_formatter(&|v| short_number(*v))
                .draw()?;
            for s in &panel.series {
                let color = s.color;
                ch.draw_series(LineSeries::new(
                    s.points.iter().copied(),
                    color.stroke_width(2),
                ))?
                .label(s.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            }
            ch.configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()?;
        }
    }
    Ok(())
}

/// The old drawing of `draw` on a `w × h` canvas, as SVG text.
fn svg_of(
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), String>,
) -> String {
    spillsense::report::register_fonts();
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        draw(&root).unwrap();
        root.present().unwrap();
    }
    text
}

/// Whether one of `problems` is of kind `what` and names every one of `about`.
fn has(problems: &[String], what: &str, about: &str) -> bool {
    problems
        .iter()
        .any(|p| p.contains(what) && about.split(", ").all(|a| p.contains(a)))
}

#[test]
fn the_old_fig5_layout_is_rejected() {
    // Fig. 5 of `compare scenarios/paper.toml`: |χ₃| up to 0.0327 at t = 100 s.
    let values: Vec<f64> = (0..81)
        .map(|i| 0.0027 + 0.03 * ((i * 37 % 101) as f64 / 100.0))
        .collect();
    let path: Vec<[f64; 2]> = (0..100)
        .map(|i| [60.0 + 4.0 * i as f64, 440.0 - 3.0 * i as f64])
        .collect();
    let map = HeatMap {
        title: "adaptive: |χ₃(t)| at t = 100 s".into(),
        grid: Grid::new(9, 9, 50.0),
        values: &values,
        range: None,
        unit: "|χ₃|".into(),
        overlays: vec![
            Overlay {
                label: "UAV 1".into(),
                points: &path,
                color: RGBColor(0, 0, 0),
                mark_end: true,
            },
            Overlay {
                label: "UAV 2".into(),
                points: &path,
                color: RGBColor(255, 255, 255),
                mark_end: true,
            },
        ],
    };
    let svg = svg_of((760, 640), |root| {
        old_heatmap_draw(&map, root).map_err(|e| e.to_string())
    });
    let p = check::problems(&check::parse(&svg));
    eprintln!("the old Fig. 5 layout:\n{}", p.join("\n"));
    // The colour bar's tick labels touch the bar's edge (`0.030(`), and mix 5.0e-3
    // with 0.010.
    assert!(has(&p, "touches a 1 px line", "\"0.030\""), "{p:#?}");
    assert!(has(&p, "one axis mixes formats", "5.0e-3"), "{p:#?}");
    // The map's ticks are integers printed as 100.0.
    assert!(
        has(&p, "integer ticks printed with decimals", "100.0"),
        "{p:#?}"
    );
    // The legend sits on the field.
    assert!(has(&p, "touches a coloured area", "\"UAV 1\""), "{p:#?}");
}

#[test]
fn the_old_fig2_layout_is_rejected() {
    let data: Vec<Vec<(f64, f64)>> = (0..5)
        .map(|j| {
            (0..=3000)
                .map(|i| {
                    let t = i as f64 * 0.1;
                    (
                        t,
                        0.05 * (1.0 - 0.3 * j as f64)
                            * (-0.01 * (j + 1) as f64 * t).exp()
                            * (0.2 * t).cos(),
                    )
                })
                .collect()
        })
        .collect();
    let names = ["adaptive", "circular", "lawnmower", "random_cost", "static"];
    let chart = LineChart {
        title: "paper: parameter identification errors (Fig. 2)".into(),
        x_label: "t (s)".into(),
        panels: (0..2)
            .map(|i| Panel {
                y_label: format!("θ{} − estimate (g/s)", i + 1),
                log_y: false,
                series: data
                    .iter()
                    .zip(names)
                    .enumerate()
                    .map(|(j, (d, n))| Series {
                        label: n.into(),
                        points: d,
                        color: PALETTE[j],
                    })
                    .collect(),
            })
            .collect(),
    };
    let svg = svg_of((900, 700), |root| {
        old_lines_draw(&chart, root).map_err(|e| e.to_string())
    });
    let p = check::problems(&check::parse(&svg));
    eprintln!("the old Fig. 2 layout:\n{}", p.join("\n"));
    // `300.0` is cut at the right edge; the y ticks mix `0` with `0.050` (and, in
    // the figure, with `-1.0e-2` where the tick is −0.00999…).
    assert!(has(&p, "cut by the canvas edge", "300.0"), "{p:#?}");
    assert!(
        has(&p, "one axis mixes formats", "\"0\", \"0.010\", \"0.050\""),
        "{p:#?}"
    );
    assert!(
        has(&p, "integer ticks printed with decimals", "50.0"),
        "{p:#?}"
    );
    // The legend box hides the curves.
    assert!(has(&p, "drawn later hides", "data line"), "{p:#?}");
}
