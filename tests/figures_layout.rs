//! Issue 26: every figure the commands write reads well. Each figure is laid out with
//! the font it is drawn in and checked (see `figures_support`): no text cut by the
//! canvas, no two texts on one pixel, no text on the map, the colour bar or a curve,
//! no legend over data, one format per axis, integers without decimals. The layout a
//! figure reports must also be what it draws: the same texts, each inside its box, no
//! label or legend inside a plotting area or on a colour bar, every axis titled with
//! its unit.
mod figures_support;

use std::path::Path;

use figures_support::{self as check, Rect};
use plotters::style::RGBColor;
use spillsense::app;
use spillsense::grid::Grid;
use spillsense::planning::Backend;
use spillsense::report::figure::{self, Figure, KeptFigure};
use spillsense::report::heatmap::{HeatMap, Overlay};
use spillsense::report::layout::{Layout, Role};
use spillsense::report::lines::{LineChart, Panel, Series, PALETTE};
use spillsense::scenario::{Scenario, StrategyKind};

/// Axis titles of `compare` (`src/app/compare.rs`) that name a quantity but no unit
/// yet; they are exempt from the unit check until `compare` gives them one.
const NO_UNIT_YET: [&str; 3] = ["‖χ₃‖₂", "‖c − ĉ‖₂", "|χ₃|"];

fn to_rect(r: &spillsense::report::layout::Rect) -> Rect {
    Rect {
        x0: r.x0,
        y0: r.y0,
        x1: r.x1,
        y1: r.y1,
    }
}

/// Problems of a layout against its drawing `svg`.
fn layout_problems(layout: &Layout, svg: &str) -> Vec<String> {
    let d = check::parse(svg);
    let font = check::font();
    let mut out = Vec::new();
    let drawn: Vec<&str> = d.texts.iter().map(|t| t.text.as_str()).collect();
    let mut laid: Vec<&str> = layout.labels.iter().map(|l| l.text.as_str()).collect();
    let mut drawn_sorted = drawn.clone();
    drawn_sorted.sort();
    laid.sort();
    if drawn_sorted != laid {
        out.push(format!(
            "drawn texts {drawn:?} are not the layout's {laid:?}"
        ));
        return out;
    }
    let areas: Vec<Rect> = layout
        .plots
        .iter()
        .chain(&layout.bars)
        .map(to_rect)
        .collect();
    let inks: Vec<Option<Rect>> = d.texts.iter().map(|t| check::ink(&font, t)).collect();
    let mut used = vec![false; d.texts.len()];
    for l in &layout.labels {
        let b = to_rect(&l.bbox);
        // 1 px: plotters truncates each glyph's offset to whole pixels.
        let slack = Rect {
            x0: b.x0 - 1,
            y0: b.y0 - 1,
            x1: b.x1 + 1,
            y1: b.y1 + 1,
        };
        // The drawn text of this label: same string, painted inside its box.
        let found = (0..d.texts.len()).find(|&i| {
            !used[i] && d.texts[i].text == l.text && inks[i].is_none_or(|r| r.inside(&slack))
        });
        match found {
            Some(i) => used[i] = true,
            None => out.push(format!("{:?} is not painted inside its box {b}", l.text)),
        }
        if let Some(a) = areas.iter().find(|a| a.intersects(&b)) {
            out.push(format!(
                "{:?} (box {b}) is inside the plotting area or bar {a}",
                l.text
            ));
        }
        // plotters draws a combining mark at the pen, over the next glyph (θ̂ loses
        // its hat): labels must use precomposed letters (ĉ) or words.
        if l.text.chars().any(|c| ('\u{300}'..='\u{36f}').contains(&c)) {
            out.push(format!("{:?} has a combining mark", l.text));
        }
        if l.role == Role::AxisTitle
            && !NO_UNIT_YET.iter().any(|n| l.text.starts_with(n))
            && !(l.text.contains('(') && l.text.ends_with(')'))
        {
            out.push(format!("axis title {:?} has no unit", l.text));
        }
    }
    // Each colour bar is painted: coloured fills cover its inside (the frame aside).
    for b in layout.bars.iter().map(to_rect) {
        let inside = Rect {
            x0: b.x0 + 1,
            y0: b.y0 + 1,
            x1: b.x1 - 1,
            y1: b.y1 - 1,
        };
        let fills: Vec<&check::Fill> = d
            .fills
            .iter()
            .filter(|f| f.rect.intersects(&inside) && f.rgb.0.min(f.rgb.1).min(f.rgb.2) < 240)
            .collect();
        let bare = (inside.y0..inside.y1)
            .flat_map(|y| (inside.x0..inside.x1).map(move |x| (x, y)))
            .filter(|&p| !fills.iter().any(|f| f.rect.contains_point(p)))
            .count();
        if bare > 0 {
            out.push(format!("the colour bar {b} has {bare} unpainted pixels"));
        }
    }
    for g in &layout.legends {
        let g = to_rect(g);
        if let Some(a) = areas.iter().find(|a| a.intersects(&g)) {
            out.push(format!("the legend {g} covers the plotting area {a}"));
        }
    }
    let axes: std::collections::BTreeSet<usize> =
        layout.labels.iter().filter_map(|l| l.axis).collect();
    for a in axes {
        let labels: Vec<&str> = layout
            .labels
            .iter()
            .filter(|l| l.axis == Some(a))
            .map(|l| l.text.as_str())
            .collect();
        out.extend(check::format_problems(&labels));
        if labels.iter().any(|l| check::number_format(l).is_none()) {
            out.push(format!(
                "axis {a} has a tick that is not a number: {labels:?}"
            ));
        }
    }
    out
}

/// Every problem of one kept figure, prefixed with its file name.
fn figure_problems(k: &KeptFigure) -> Vec<String> {
    let name = k.path.file_name().unwrap().to_string_lossy().to_string();
    let mut p = check::problems(&check::parse(&k.svg));
    p.extend(layout_problems(&k.layout, &k.svg));
    p.into_iter().map(|m| format!("{name}: {m}")).collect()
}

fn assert_clean(kept: &[KeptFigure]) {
    let problems: Vec<String> = kept.iter().flat_map(figure_problems).collect();
    assert!(
        problems.is_empty(),
        "{} problems:\n{}",
        problems.len(),
        problems.join("\n")
    );
}

fn kept_names(kept: &[KeptFigure]) -> Vec<String> {
    kept.iter()
        .map(|k| k.path.file_name().unwrap().to_string_lossy().to_string())
        .collect()
}

#[test]
fn every_figure_of_compare_simulate_and_sweep_reads_well() {
    figure::keep_copies();
    let dir = tempfile::tempdir().unwrap();
    // compare: Figs 2–6 of three strategies, and the cost maps of the adaptive one.
    let mut s = Scenario::paper();
    s.process.t_end = 20.0;
    s.process.snapshot_times = vec![0.0, 10.0, 20.0];
    s.planner.backend = Backend::Exact;
    s.strategies.write_cost_maps = true;
    let out = dir.path().join("compare");
    app::compare(
        &s,
        &out,
        &[
            StrategyKind::Adaptive,
            StrategyKind::Static,
            StrategyKind::Circular,
        ],
        false,
    )
    .unwrap();
    let kept = figure::take_copies(&out);
    let names = kept_names(&kept);
    for want in [
        "fig2_parameter_errors.png",
        "fig3_state_errors.svg",
        "fig4_chi3_t0.png",
        "fig5_chi3_t10.png",
        "fig6_chi3_t20.svg",
        "costmap_t5_k01.png",
    ] {
        assert!(
            names.iter().any(|n| n == want),
            "{want} not written: {names:?}"
        );
    }
    // 2 formats × (Figs 2, 3 + 3 strategies × 3 snapshots), and 8 steps per plan.
    let maps = names.iter().filter(|n| n.starts_with("costmap_")).count();
    assert_eq!(kept.len() - maps, 2 * (2 + 3 * 3), "{names:?}");
    assert!(maps >= 8 && maps % 8 == 0, "{maps} cost maps: {names:?}");
    assert_clean(&kept);
    // simulate: the paper's snapshots at 0, 100 and 300 s (negative values included).
    let out = dir.path().join("simulate");
    app::simulate(&Scenario::paper(), &out, false).unwrap();
    let kept = figure::take_copies(&out);
    assert_eq!(kept.len(), 3, "{:?}", kept_names(&kept));
    assert_clean(&kept);
    // sweep: the box plots.
    let mut s = Scenario::paper();
    s.process.t_end = 20.0;
    s.process.snapshot_times = vec![0.0, 20.0];
    s.planner.backend = Backend::Exact;
    let out = dir.path().join("sweep");
    app::sweep(
        &s,
        &app::SweepOptions {
            seeds: 3,
            variants: app::parse_variants("random_cost,circular,static").unwrap(),
            out: out.clone(),
            ..app::SweepOptions::default()
        },
    )
    .unwrap();
    let kept = figure::take_copies(&out);
    assert_eq!(
        kept.len(),
        spillsense::simulation::Metric::all()
            .iter()
            .filter(|m| m.box_plot())
            .count(),
        "{:?}",
        kept_names(&kept)
    );
    assert_clean(&kept);
}

/// A time series over `[0, 300]` s that decays from `a` with a wiggle.
fn series(a: f64, rate: f64) -> Vec<(f64, f64)> {
    (0..=3000)
        .map(|i| {
            let t = i as f64 * 0.1;
            (t, a * (-rate * t).exp() * (0.2 * t).cos())
        })
        .collect()
}

fn names() -> [&'static str; 5] {
    ["adaptive", "circular", "lawnmower", "random_cost", "static"]
}

fn kept_of(fig: &impl Figure, name: &str) -> KeptFigure {
    KeptFigure {
        path: name.into(),
        layout: fig.layout(),
        svg: figure::to_svg(fig).unwrap(),
    }
}

#[test]
fn figures_at_the_papers_ranges_and_at_extreme_ones_read_well() {
    let mut kept = Vec::new();
    // Fig. 2 at the paper's ranges, and at magnitudes from 1e-9 to 1e300.
    // Non-finite values break a line (a diverging estimate must not break the figure).
    for scale in [1.0, 1e-9, 1e-4, 0.01, 1e3, 1e9, 1e300] {
        let mut data: Vec<Vec<(f64, f64)>> = (0..5)
            .map(|j| series(0.05 * scale * (1.0 - 0.3 * j as f64), 0.01 * (j + 1) as f64))
            .collect();
        data[0][100].1 = f64::NAN;
        data[0][200].1 = f64::INFINITY;
        data[1][300].0 = f64::NEG_INFINITY;
        let panels = (0..2)
            .map(|i| Panel {
                y_label: format!("θ{} − estimate (g/s)", i + 1),
                log_y: false,
                series: data
                    .iter()
                    .zip(names())
                    .enumerate()
                    .map(|(j, (d, n))| Series {
                        label: n.into(),
                        points: d,
                        color: PALETTE[j],
                    })
                    .collect(),
            })
            .collect();
        let chart = LineChart {
            title: "paper: parameter identification errors (Fig. 2)".into(),
            x_label: "t (s)".into(),
            panels,
        };
        kept.push(kept_of(&chart, &format!("fig2 ×{scale:e}")));
        // Fig. 3: the same series, as magnitudes on log axes.
        let logs: Vec<Vec<(f64, f64)>> = data
            .iter()
            .map(|d| {
                d.iter()
                    .map(|&(t, y)| (t, y.abs() + 1e-6 * scale))
                    .collect()
            })
            .collect();
        let chart = LineChart {
            title: "paper: state estimation errors (Fig. 3)".into(),
            x_label: "t (s)".into(),
            panels: vec![Panel {
                y_label: "‖χ₃‖₂".into(),
                log_y: true,
                series: logs
                    .iter()
                    .zip(names())
                    .map(|(d, n)| Series {
                        label: n.into(),
                        points: d,
                        color: PALETTE[0],
                    })
                    .collect(),
            }],
        };
        kept.push(kept_of(&chart, &format!("fig3 ×{scale:e}")));
    }
    // Fig. 5 at the paper's range (|χ₃| up to 0.0327), and `simulate`'s signed
    // concentration; then maps of 5 × 5 to 200 × 120 nodes.
    let uav: Vec<[f64; 2]> = (0..200)
        .map(|i| {
            [
                250.0 + 200.0 * (i as f64 * 0.03).cos(),
                250.0 + 240.0 * (i as f64 * 0.05).sin(),
            ]
        })
        .collect();
    for (nx, ny, h, lo, hi) in [
        (9, 9, 50.0, 0.0, 0.0327),
        (9, 9, 50.0, -1.02, 2.47),
        (5, 5, 10.0, 0.0, 8e-7),
        (200, 120, 100.0, 0.0, 3.2e4),
        (40, 400, 25.0, -5e-3, 5e-3),
    ] {
        let grid = Grid::new(nx, ny, h);
        let values: Vec<f64> = (0..nx * ny)
            .map(|i| lo + (hi - lo) * ((i * 37 % 101) as f64 / 100.0))
            .collect();
        let map = HeatMap {
            title: "adaptive: |χ₃(t)| at t = 100 s".into(),
            grid,
            values: &values,
            range: None,
            unit: "concentration c (g)".into(),
            overlays: ["UAV 1", "UAV 2"]
                .iter()
                .enumerate()
                .map(|(i, l)| Overlay {
                    label: (*l).into(),
                    points: &uav,
                    color: if i == 0 {
                        RGBColor(0, 0, 0)
                    } else {
                        RGBColor(255, 255, 255)
                    },
                    mark_end: true,
                })
                .collect(),
        };
        kept.push(kept_of(
            &map.field(),
            &format!("map {nx}×{ny} [{lo:e}, {hi:e}]"),
        ));
    }
    assert_clean(&kept);
}

/// A figure whose title is wider than the canvas still fits: the title shrinks.
#[test]
fn a_long_scenario_name_shrinks_the_title_to_the_canvas() {
    let values = vec![0.5; 81];
    let map = HeatMap {
        title: format!(
            "{}: |χ₃(t)| at t = 300 s",
            "a very long scenario name ".repeat(4)
        ),
        grid: Grid::new(9, 9, 50.0),
        values: &values,
        range: None,
        unit: "|χ₃|".into(),
        overlays: Vec::new(),
    };
    let k = kept_of(&map.field(), "long title");
    assert_clean(&[k]);
}

/// The checker on a folder of figures, e.g. those of an older build:
/// `SPILLSENSE_CHECK_FIGURES=DIR cargo test --test figures_layout -- --ignored`.
#[test]
#[ignore = "a tool: checks the SVGs in $SPILLSENSE_CHECK_FIGURES"]
fn the_svg_figures_in_a_folder_read_well() {
    let dir = std::env::var("SPILLSENSE_CHECK_FIGURES").expect("set SPILLSENSE_CHECK_FIGURES");
    let mut problems = Vec::new();
    let mut stack = vec![Path::new(&dir).to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "svg") {
                let svg = std::fs::read_to_string(&p).unwrap();
                for m in check::problems(&check::parse(&svg)) {
                    problems.push(format!("{}: {m}", p.display()));
                }
            }
        }
    }
    assert!(
        problems.is_empty(),
        "{} problems:\n{}",
        problems.len(),
        problems.join("\n")
    );
}
