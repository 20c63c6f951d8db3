//! Figures draw their text with the embedded font (`src/report/fonts.rs`): no
//! fontconfig, no system fonts. A chart is rendered to PNG, decoded, and its title band
//! must hold dark text pixels exactly when it has a title.
use spillsense::report::lines::{self, LineChart, Panel, Series, PALETTE};
use std::path::Path;

fn chart_png(title: &str, path: &Path) -> image::RgbImage {
    let pts: Vec<(f64, f64)> = (0..50)
        .map(|i| (i as f64, (i as f64 * 0.2).sin()))
        .collect();
    let chart = LineChart {
        title: title.to_string(),
        x_label: "t (s)".into(),
        panels: vec![Panel {
            y_label: "‖θ − θ̂‖".into(),
            series: vec![Series {
                label: "χ₃".into(),
                points: &pts,
                color: PALETTE[0],
            }],
            log_y: false,
        }],
    };
    lines::render(&chart, path).unwrap();
    image::open(path).unwrap().to_rgb8()
}

/// Pixels darker than mid-grey in rows `y0..y1`, and their horizontal extent.
fn dark_pixels(img: &image::RgbImage, y0: u32, y1: u32) -> (usize, u32) {
    let (mut n, mut lo, mut hi) = (0, u32::MAX, 0);
    for y in y0..y1 {
        for x in 0..img.width() {
            let p = img.get_pixel(x, y).0;
            if p.iter().map(|&c| c as u32).sum::<u32>() < 3 * 128 {
                n += 1;
                lo = lo.min(x);
                hi = hi.max(x);
            }
        }
    }
    (n, hi.saturating_sub(lo))
}

#[test]
fn a_png_figure_draws_its_title_and_labels_with_the_embedded_font() {
    let dir = tempfile::tempdir().unwrap();
    let titled = chart_png("‖θ − θ̂‖ and ‖χ₃‖ over σᵢ", &dir.path().join("titled.png"));
    let blank = chart_png("", &dir.path().join("blank.png"));
    assert_eq!(titled.dimensions(), (900, 380));
    // The title band (plotters' `titled`: the top ~22 px plus margin).
    let (n, width) = dark_pixels(&titled, 0, 34);
    assert!(n > 300, "title band has only {n} dark pixels");
    assert!(width > 200, "title text spans only {width} px");
    let (n_blank, _) = dark_pixels(&blank, 0, 34);
    assert_eq!(n_blank, 0, "an untitled chart has text in its title band");
    // Axis labels and tick numbers: the rest of the figure has text in both.
    let (rest, _) = dark_pixels(&blank, 34, blank.height());
    assert!(rest > 1000, "labels and axes: only {rest} dark pixels");
}
