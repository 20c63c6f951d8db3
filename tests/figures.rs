//! Figures draw their text with the embedded font (`src/report/fonts.rs`): no
//! fontconfig, no system fonts. A chart is rendered to PNG, decoded, and the box its
//! layout gives the title must hold dark text pixels exactly when it has a title.
use spillsense::report::figure::Figure;
use spillsense::report::layout::{Rect, Role};
use spillsense::report::lines::{self, LineChart, Panel, Series, PALETTE};
use std::path::Path;

/// The chart rendered to `path`, decoded, and the box of its title (if any).
fn chart_png(title: &str, path: &Path) -> (image::RgbImage, Option<Rect>) {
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
    let title_box = chart
        .layout()
        .labels
        .iter()
        .find(|l| l.role == Role::Title)
        .map(|l| l.bbox);
    (image::open(path).unwrap().to_rgb8(), title_box)
}

/// Pixels darker than mid-grey in `r`, and their horizontal extent.
fn dark_pixels(img: &image::RgbImage, r: Rect) -> (usize, u32) {
    let (mut n, mut lo, mut hi) = (0, u32::MAX, 0);
    for y in r.y0 as u32..r.y1 as u32 {
        for x in r.x0 as u32..r.x1 as u32 {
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
    let (titled, title_box) = chart_png("‖θ − θ̂‖ and ‖χ₃‖ over σᵢ", &dir.path().join("titled.png"));
    let (blank, no_title) = chart_png("", &dir.path().join("blank.png"));
    assert_eq!(titled.dimensions(), (900, 380));
    assert_eq!(no_title, None, "an untitled chart lays out a title");
    let title_box = title_box.expect("the titled chart lays out its title");
    let (n, width) = dark_pixels(&titled, title_box);
    assert!(n > 300, "title box has only {n} dark pixels");
    // The ink spans the text's advance width but for the side bearings of its first
    // and last glyphs (a few px each): a missing or substituted font would not.
    let advance = title_box.width() as u32;
    assert!(
        width + 12 >= advance && width <= advance,
        "title ink spans {width} of {advance} px"
    );
    // The same rows of the untitled chart hold the legend at most: less ink.
    let (n_blank, _) = dark_pixels(&blank, title_box);
    assert!(
        n_blank < n / 2,
        "an untitled chart has {n_blank} dark pixels where a title goes"
    );
    // Axis labels and tick numbers: the rest of the figure has text in both.
    let below = Rect::new(0, title_box.y1, 900, blank.height() as i32);
    let (rest, _) = dark_pixels(&blank, below);
    assert!(rest > 1000, "labels and axes: only {rest} dark pixels");
}
