//! The sweep's statistics: per strategy and metric the sample mean, the sample standard
//! deviation and the 95 % interval of the mean from Student's t-distribution.
use std::collections::BTreeMap;

use serde::Serialize;
use statrs::distribution::{Continuous, ContinuousCDF, Normal, StudentsT};

use super::sweep_rows::SweepRow;
use crate::simulation::Metric;

/// Per strategy (sorted by label), per metric.
pub type SweepStats = BTreeMap<String, BTreeMap<String, Stat>>;

/// Mean, spread and 95 % t-interval of one metric of one strategy.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stat {
    pub n: usize,
    pub mean: f64,
    /// Sample standard deviation (divisor n − 1; 0 for n = 1).
    pub std: f64,
    /// `t₀.₉₇₅(n − 1)` (NaN for n = 1: no interval).
    pub t_quantile: f64,
    pub ci95_low: f64,
    pub ci95_high: f64,
    pub min: f64,
    pub max: f64,
}

/// `t₀.₉₇₅(ν)`, the two-sided 95 % quantile of Student's t with `ν` degrees of freedom;
/// NaN for `ν = 0` (no interval).
///
/// `statrs`' inverse CDF (through the inverse regularised beta function) loses accuracy
/// for large `ν` (about 1e-4 at `ν = 1e6`), while its CDF stays accurate, so the
/// quantile is refined by Newton steps on the CDF: within 1e-9 up to `ν = 1e6`, about
/// 5e-8 at `ν = 1e7`. Beyond `ν = 1e7` it is the normal quantile, which differs from
/// `t₀.₉₇₅(ν)` by about `(z³ + z)/(4ν) < 3e-7`.
pub fn t975(dof: usize) -> f64 {
    const P: f64 = 0.975;
    if dof == 0 {
        return f64::NAN;
    }
    if dof > 10_000_000 {
        return Normal::standard().inverse_cdf(P);
    }
    let Ok(t) = StudentsT::new(0.0, 1.0, dof as f64) else {
        return f64::NAN;
    };
    let mut q = t.inverse_cdf(P);
    for _ in 0..3 {
        let step = (t.cdf(q) - P) / t.pdf(q);
        if !step.is_finite() {
            break;
        }
        q -= step;
    }
    q
}

/// Mean, sample standard deviation and t-interval of `xs` (non-empty).
pub fn stat(xs: &[f64]) -> Stat {
    let n = xs.len();
    let (min, max) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    // Identical values (a seed-independent strategy): exactly that value, no spread.
    let mean = if min == max {
        min
    } else {
        xs.iter().sum::<f64>() / n as f64
    };
    let std = if n > 1 && min < max {
        (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    let t = t975(n.saturating_sub(1));
    let half = if n > 1 {
        t * std / (n as f64).sqrt()
    } else {
        f64::NAN
    };
    Stat {
        n,
        mean,
        std,
        t_quantile: t,
        ci95_low: mean - half,
        ci95_high: mean + half,
        min,
        max,
    }
}

pub fn summarise(rows: &[SweepRow]) -> SweepStats {
    let mut by: BTreeMap<&str, Vec<&SweepRow>> = BTreeMap::new();
    for r in rows {
        by.entry(&r.strategy).or_default().push(r);
    }
    by.into_iter()
        .map(|(k, rs)| {
            let m = Metric::all()
                .iter()
                .filter_map(|&m| {
                    let xs: Vec<f64> = rs.iter().filter_map(|r| r.metric(m)).collect();
                    (!xs.is_empty()).then(|| (m.name().to_string(), stat(&xs)))
                })
                .collect();
            (k.to_string(), m)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Independent values: ν = 1 and 2 have closed forms (`tan(0.475π)`, and
    /// `(2p − 1)/√(2p(1 − p))` with `p = 0.975`); ν = 19, 30, 120 from published
    /// tables (to the 4 decimals tables give, hence the tolerance 5e-5), and ν → ∞ is the
    /// normal quantile Φ⁻¹(0.975) = 1.959964.
    #[test]
    fn t_quantile_matches_known_values() {
        let p: f64 = 0.975;
        let closed = [
            (1, (0.475 * std::f64::consts::PI).tan()),
            (2, (2.0 * p - 1.0) / (2.0 * p * (1.0 - p)).sqrt()),
        ];
        for (dof, want) in closed {
            // Closed form against the inverse regularised beta: near machine precision.
            assert!(
                (t975(dof) - want).abs() < 1e-9 * want,
                "ν = {dof}: {}",
                t975(dof)
            );
        }
        for (dof, want) in [(1, 12.7062), (19, 2.0930), (30, 2.0423), (120, 1.9799)] {
            assert!((t975(dof) - want).abs() < 5e-5, "ν = {dof}: {}", t975(dof));
        }
        // Large ν: the expansion about the normal quantile z (Abramowitz & Stegun
        // 26.7.5), z + (z³ + z)/(4ν) + (5z⁵ + 16z³ + 3z)/(96ν²)
        // + (3z⁷ + 19z⁵ + 17z³ − 15z)/(384ν³), whose next term is about 1e-11 at
        // ν = 1000, so 1e-9 leaves room for the CDF's own rounding.
        let z: f64 = 1.959_963_984_540_054;
        let cf = |nu: f64| {
            z + (z.powi(3) + z) / (4.0 * nu)
                + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * nu.powi(2))
                + (3.0 * z.powi(7) + 19.0 * z.powi(5) + 17.0 * z.powi(3) - 15.0 * z)
                    / (384.0 * nu.powi(3))
        };
        for dof in [1_000, 10_000, 100_000, 1_000_000] {
            let t = t975(dof);
            assert!(
                (t - cf(dof as f64)).abs() < 1e-9,
                "ν = {dof}: {t} vs {}",
                cf(dof as f64)
            );
        }
        // At ν = 1e7 the CDF's rounding shows (about 5e-8), still far below what a
        // 95 % interval needs.
        let t = t975(10_000_000);
        assert!((t - cf(1e7)).abs() < 1e-7, "{t} vs {}", cf(1e7));
        // ν → ∞: the normal quantile, from above.
        let huge = t975(1 << 40);
        assert!((huge - z).abs() < 1e-12, "{huge}");
        assert!(t975(10_000_000) > huge);
        assert!(t975(0).is_nan());
    }
}
