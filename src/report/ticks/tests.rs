//! The tick policy on the tick sets the figures show, and on ranges drawn at random
//! over twenty decades: one format per axis, integers without `.0`, labels that read
//! back as their values.
use super::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The format of one label, as a reader sees it: digits after the decimal point, and
/// whether it is a power of ten. An axis must show one format only.
fn format_of(label: &str) -> (usize, bool) {
    let power = label.starts_with("10")
        && label.chars().skip(2).all(|c| "⁻⁰¹²³⁴⁵⁶⁷⁸⁹".contains(c))
        && label.chars().count() > 2;
    let decimals = label.split_once('.').map_or(0, |(_, d)| d.chars().count());
    (decimals, power)
}

/// The number a label stands for, given the axis's common exponent.
fn read_back(label: &str, exponent: i32) -> f64 {
    let plain = label.replace('−', "-");
    let v: f64 = plain
        .parse()
        .unwrap_or_else(|_| panic!("{label:?} is not a number"));
    v * 10f64.powi(exponent)
}

/// Every property the policy promises, for the ticks of `[lo, hi]`.
fn assert_policy(lo: f64, hi: f64, t: &Ticks) {
    let what = format!("[{lo:e}, {hi:e}]: {:?} ×10^{}", t.labels, t.exponent);
    assert_eq!(t.values.len(), t.labels.len(), "{what}");
    assert!(t.values.len() >= 2, "fewer than two ticks on {what}");
    let first = format_of(&t.labels[0]);
    for l in &t.labels {
        assert_eq!(format_of(l), first, "mixed formats on {what}");
        assert!(!l.contains('e') && !l.starts_with('-'), "{l:?} on {what}");
        // Sign, five significant digits and the point: the policy keeps a label to
        // the digits that tell its ticks apart.
        assert!(l.chars().count() <= 8, "label {l:?} too long on {what}");
    }
    let scale = 10f64.powi(t.exponent);
    if t.values.iter().all(|v| (v / scale).fract() == 0.0) {
        assert_eq!(first.0, 0, "integers with decimals on {what}");
    }
    // Labels read back as the values to half a unit of their last digit.
    let unit = 10f64.powi(t.exponent - first.0 as i32);
    for (v, l) in t.values.iter().zip(&t.labels) {
        let back = read_back(l, t.exponent);
        assert!(
            (back - v).abs() <= 0.5 * unit + 1e-12 * v.abs(),
            "{l:?} ≠ {v} on {what}"
        );
        // Inside the range (the slack of `with_step`: 1e-6 steps).
        let step = (t.values[1] - t.values[0]).abs();
        assert!(
            *v >= lo - 1e-6 * step && *v <= hi + 1e-6 * step,
            "{v} outside {what}"
        );
    }
    let mut sorted = t.labels.clone();
    sorted.dedup();
    assert_eq!(sorted.len(), t.labels.len(), "repeated labels on {what}");
}

#[test]
fn the_tick_sets_of_the_papers_figures_read_well() {
    // (range, target, the labels a reader must see, common exponent)
    let cases: [(f64, f64, usize, &[&str], i32); 9] = [
        // Fig. 2, x: t over [0, 300] s.
        (
            0.0,
            300.0,
            6,
            &["0", "50", "100", "150", "200", "250", "300"],
            0,
        ),
        // Fig. 2, y: θᵢ − θ̂ᵢ over [−0.022, 0.053] g/s (5 % padding of the data).
        (-0.022, 0.053, 6, &["−0.02", "0.00", "0.02", "0.04"], 0),
        // Fig. 5's colour bar: |χ₃| over [0, 0.0327].
        (
            0.0,
            0.0327,
            7,
            &[
                "0.000", "0.005", "0.010", "0.015", "0.020", "0.025", "0.030",
            ],
            0,
        ),
        // Heat-map axes: east x over [0, 500] m.
        (0.0, 500.0, 5, &["0", "100", "200", "300", "400", "500"], 0),
        // `simulate`'s colour bar under the central scheme: c over [−1.02, 2.47].
        (
            -1.02,
            2.47,
            8,
            &["−1.0", "−0.5", "0.0", "0.5", "1.0", "1.5", "2.0"],
            0,
        ),
        // A cost map normalised to [0, 1].
        (0.0, 1.0, 6, &["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"], 0),
        // A box plot of ∫‖c − ĉ‖ dt over the random-cost seeds, [84, 124].
        (84.0, 124.0, 5, &["90", "100", "110", "120"], 0),
        // A tiny quantity: [0, 8.2e-4] moves 10⁻⁴ into the title.
        (0.0, 8.2e-4, 5, &["0", "2", "4", "6", "8"], -4),
        // A large one: the large-area domain east over [0, 2.4e5] m.
        (0.0, 2.4e5, 5, &["0.0", "0.5", "1.0", "1.5", "2.0"], 5),
    ];
    for (lo, hi, target, want, exp) in cases {
        let t = linear(lo, hi, target);
        assert_eq!(t.labels, want, "[{lo}, {hi}]");
        assert_eq!(t.exponent, exp, "[{lo}, {hi}]");
        assert_policy(lo, hi, &t);
    }
}

#[test]
fn the_old_formatter_mixed_formats_on_one_axis_and_this_one_does_not() {
    // `short_number` before this module: fixed 3 decimals, scientific below 1e-2.
    fn old(v: f64) -> String {
        if v == 0.0 {
            "0".into()
        } else if v.abs() < 1e-2 || v.abs() >= 1e4 {
            format!("{v:.1e}")
        } else {
            format!("{v:.3}")
        }
    }
    // Fig. 5's colour-bar ticks and Fig. 2's y ticks as plotters placed them.
    for values in [
        vec![0.0, 0.005, 0.010, 0.015, 0.020, 0.025, 0.030],
        vec![-0.02, -0.01, 0.0, 0.01, 0.02, 0.03, 0.04, 0.05],
    ] {
        let old_labels: Vec<String> = values.iter().map(|&v| old(v)).collect();
        let formats: std::collections::BTreeSet<(usize, bool, bool)> = old_labels
            .iter()
            .map(|l| {
                let (d, p) = format_of(l);
                (d, p, l.contains('e'))
            })
            .collect();
        assert!(formats.len() > 1, "{old_labels:?}");
        let step = values[1] - values[0];
        let (labels, exponent) = format(&values, step);
        assert_policy(
            values[0],
            values[values.len() - 1],
            &Ticks {
                values,
                labels,
                exponent,
            },
        );
    }
}

#[test]
fn random_ranges_over_twenty_decades_keep_the_policy() {
    let mut rng = ChaCha8Rng::seed_from_u64(26);
    for _ in 0..20_000 {
        let mag = 10f64.powf(rng.random_range(-10.0..10.0));
        let a = rng.random_range(-1.0..1.0) * mag;
        let w = mag * 10f64.powf(rng.random_range(-3.0..0.5));
        let (lo, hi) = (a, a + w);
        let target = rng.random_range(2..=10);
        let t = linear(lo, hi, target);
        assert_policy(lo, hi, &t);
        assert!(
            t.values.len() <= 2 * target + 2,
            "[{lo}, {hi}]: {} ticks",
            t.values.len()
        );
    }
}

#[test]
fn log_axes_tick_whole_decades_in_one_format() {
    let (lo, hi) = decade_range(3.2e-4, 41.0);
    assert_eq!((lo, hi), (1e-4, 100.0));
    let t = decades(lo, hi, 8);
    assert_eq!(
        t.labels,
        ["10⁻⁴", "10⁻³", "10⁻²", "10⁻¹", "10⁰", "10¹", "10²"]
    );
    assert_eq!(t.exponent, 0);
    // Twenty decades thin out to every third.
    let t = decades(1e-10, 1e10, 8);
    assert_eq!(t.labels.len(), 7, "{:?}", t.labels);
    // 10⁻⁷ / 10⁻¹⁰ in floating point: to a relative 1e-12.
    assert!(
        (t.values[1] / t.values[0] / 1e3 - 1.0).abs() < 1e-12,
        "{:?}",
        t.values
    );
    // A range inside one decade still spans one.
    assert_eq!(decade_range(2.0, 3.0), (1.0, 10.0));
    assert_eq!(decade_range(-1.0, 3.0), (1.0, 10.0));
    // A log colour bar over exponents [17.2, 23.4] (1/σ_min of the old measure).
    let t = log_exponents(17.2, 23.4, 6);
    assert_eq!(t.labels, ["10¹⁸", "10¹⁹", "10²⁰", "10²¹", "10²²", "10²³"]);
    assert_eq!(t.values, [18.0, 19.0, 20.0, 21.0, 22.0, 23.0]);
    for labels in [&t.labels] {
        assert!(labels.iter().all(|l| format_of(l) == (0, true)));
    }
}

#[test]
fn the_factor_goes_into_the_unit_of_the_title() {
    let t = linear(0.0, 8.2e-4, 5);
    assert_eq!(t.title("θ₁ error (g/s)"), "θ₁ error (×10⁻⁴ g/s)");
    assert_eq!(t.title("|χ₃|"), "|χ₃| (×10⁻⁴)");
    let plain = linear(0.0, 300.0, 6);
    assert_eq!(plain.title("t (s)"), "t (s)");
    assert_eq!(superscript(-12), "⁻¹²");
    assert_eq!(power_of_ten(0), "10⁰");
}

#[test]
fn degenerate_ranges_still_give_two_ticks() {
    for (lo, hi) in [
        (0.0, 0.0),
        (5.0, 5.0),
        (-3e-7, -3e-7),
        (f64::NAN, 1.0),
        (2.0, f64::INFINITY),
        (1.0, 0.0),
    ] {
        let t = linear(lo, hi, 5);
        assert!(t.values.len() >= 2, "[{lo}, {hi}]: {:?}", t.labels);
        let f = format_of(&t.labels[0]);
        assert!(t.labels.iter().all(|l| format_of(l) == f), "{:?}", t.labels);
    }
    // Ranges at the ends of f64 and steps far below the span: two ticks, no hang.
    for (lo, hi) in [(-1e308, 1e308), (-f64::MAX, f64::MAX), (0.0, 1e300)] {
        let t = linear(lo, hi, 5);
        assert!(
            (2..=6).contains(&t.values.len()),
            "[{lo:e}, {hi:e}]: {:?}",
            t.labels
        );
    }
    assert_eq!(with_step(0.0, 1.0, 1e-9).values, [0.0, 1.0]);
    // Steps outside 1-2-5 still print exactly.
    let (labels, e) = format(&[0.0, 0.25, 0.5, 0.75], 0.25);
    assert_eq!(
        (labels, e),
        (
            vec![
                "0.00".to_string(),
                "0.25".into(),
                "0.50".into(),
                "0.75".into()
            ],
            0
        )
    );
}
