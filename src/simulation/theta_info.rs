//! What the samples taught about the leak rates `θ`: the information
//! `I/σ_θ² + Σ dt ΨᵀCᵀR₃⁻¹CΨ` behind θ̂'s standard deviation in the records. Shared by
//! the closed loop and the live session.
use faer::Mat;

use crate::sensing::MeasurementMatrix;

/// `info += w (CΨ)ᵀ(CΨ)`, one row of `CΨ` at a time (zero rows skipped).
pub(crate) fn add_theta_information(
    info: &mut Mat<f64>,
    cm: &MeasurementMatrix,
    psi: &Mat<f64>,
    w: f64,
    row: &mut [f64],
) {
    for r in cm.rows.iter().filter(|r| r.len > 0) {
        for (j, v) in row.iter_mut().enumerate() {
            *v = r.iter().map(|(i, wi)| wi * psi[(i, j)]).sum();
        }
        for a in 0..row.len() {
            for b in 0..row.len() {
                info[(a, b)] += w * row[a] * row[b];
            }
        }
    }
}

/// `sqrt(diag info⁻¹)`; NaN where the information is not positive definite.
pub(crate) fn theta_std_of(info: &Mat<f64>) -> Vec<f64> {
    match info.llt(faer::Side::Lower) {
        Ok(llt) => {
            use faer::linalg::solvers::DenseSolveCore;
            let inv = llt.inverse();
            (0..info.nrows()).map(|i| inv[(i, i)].sqrt()).collect()
        }
        Err(_) => vec![f64::NAN; info.nrows()],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensing::SensorRow;

    #[test]
    fn theta_information_is_the_sum_of_row_outer_products() {
        // One sensor row with weights ½, ½ on states 0 and 1; Ψ rows (1, 0) and (3, 4):
        // (CΨ) = (2, 2), info = I/σ² + w (2, 2)ᵀ(2, 2).
        let cm = MeasurementMatrix {
            ncols: 2,
            rows: vec![SensorRow {
                len: 2,
                entries: [(0, 0.5), (1, 0.5), (0, 0.0), (0, 0.0)],
            }],
        };
        let mut psi = Mat::<f64>::zeros(2, 2);
        psi[(0, 0)] = 1.0;
        psi[(1, 0)] = 3.0;
        psi[(1, 1)] = 4.0;
        let (prior, w) = (4.0, 0.1);
        let mut info = Mat::<f64>::zeros(2, 2);
        info[(0, 0)] = 1.0 / prior;
        info[(1, 1)] = 1.0 / prior;
        add_theta_information(&mut info, &cm, &psi, w, &mut [0.0; 2]);
        let (a, b) = (0.25 + 0.4, 0.4);
        assert!((info[(0, 0)] - a).abs() < 1e-15 && (info[(0, 1)] - b).abs() < 1e-15);
        // [[a, b], [b, a]]⁻¹ has diagonal a / (a² − b²).
        let sd = theta_std_of(&info);
        let want = (a / (a * a - b * b)).sqrt();
        for s in sd {
            assert!((s - want).abs() < 1e-12, "{s} vs {want}");
        }
        // Without the prior the information of one row is singular: σ undefined (NaN)
        // or, if round-off leaves a tiny positive pivot, unbounded.
        let mut bare = Mat::<f64>::zeros(2, 2);
        add_theta_information(&mut bare, &cm, &psi, w, &mut [0.0; 2]);
        let sd = theta_std_of(&bare);
        assert!(sd.iter().all(|s| s.is_nan() || *s > 1e6), "{sd:?}");
    }
}
