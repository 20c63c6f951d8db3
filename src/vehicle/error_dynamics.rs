//! Tracking-error dynamics (16)–(17), `A₁` (28) and the Lyapunov matrices (46)–(47).
//!
//! With `χ₁ = col[q̃, r̃]` (ordered `q̃_east, q̃_north, r̃_east, r̃_north`),
//! `χ̇₁ = A₁ χ₁`,
//!
//! `A₁ = [[0, I], [−M⁻¹((D + K_der)Λ + K_pro), −Λ − M⁻¹(D + K_der)]]`         (28)
//!
//! For Table I (`M = 30`, `D = 1`, `K_pro = 1.3159`, `K_der = 6.2835`, `Λ = 0.001`, per
//! axis) the characteristic polynomial is `s² + 0.2437833 s + 0.0441061`, so the
//! eigenvalues are `−0.12189 ± 0.17102 i` s⁻¹ (each twice): errors decay like
//! `e^{−0.122 t}` (time constant ≈ 8.2 s) while oscillating with period ≈ 36.7 s.
//!
//! Appendix, Proposition 1: `V₁ = ½ χ₁ᵀ P₁ χ₁` with
//!
//! `P₁ = [[K_pro, ΛM], [MΛ, M]]`                                               (46)
//! `Q₁ = [[K_pro + Λ(D + K_der)Λ, Λ(D + K_der)], [(D + K_der)Λ, D + K_der]]`   (47)
//!
//! and the claim `V̇₁ ≤ −χ₁ᵀ Q₁ χ₁`. Along (17) the exact rate is
//! `V̇₁ = χ₁ᵀ S₁ χ₁`, `S₁ = ½(P₁A₁ + A₁ᵀP₁)` ([`lyapunov_rate_matrix`]). `S₁` is
//! negative definite for Table I, so `V₁` does decrease, but the stated bound does not
//! hold: per axis `S₁ = −[[Λ(K_pro + Λ(D+K_der)), Λ(D+K_der) + ½Λ²M], [·, D+K_der]]`,
//! whose `(1,1)` entry is `Λ K_pro ≈ 0.0013`, not `K_pro ≈ 1.32` as (47) has. The
//! backstepping function `V = ½ q̃ᵀK_pro q̃ + ½ sᵀ M s`, `s = r̃ + Λ q̃`, gives the
//! consistent pair [`p1_backstepping`] `= P₁ + blkdiag(ΛMΛ, 0)` and
//! [`q1_backstepping`] `= Q₁` with `K_pro → ΛK_pro`, for which `V̇ = −χ₁ᵀ Q χ₁` exactly.

use faer::{c64, Mat};

use super::error::VehicleError;
use super::params::{UavParams, UavState};
use super::reference::RefState;

/// `χ₁ = (q̃_e, q̃_n, r̃_e, r̃_n)`: tracking error of one UAV (m, m s⁻¹).
pub fn chi1(x: &UavState, rf: &RefState) -> [f64; 4] {
    [
        x.q[0] - rf.q[0],
        x.q[1] - rf.q[1],
        x.r[0] - rf.r[0],
        x.r[1] - rf.r[1],
    ]
}

/// 4×4 matrix from four diagonal 2×2 blocks `[[a, b], [c, d]]`.
fn blocks(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> Mat<f64> {
    let mut m = Mat::<f64>::zeros(4, 4);
    for i in 0..2 {
        m[(i, i)] = a[i];
        m[(i, i + 2)] = b[i];
        m[(i + 2, i)] = c[i];
        m[(i + 2, i + 2)] = d[i];
    }
    m
}

fn per_axis(f: impl Fn(usize) -> f64) -> [f64; 2] {
    [f(0), f(1)]
}

/// Closed-loop error matrix `A₁` (28), 4×4.
pub fn a1(p: &UavParams) -> Mat<f64> {
    let dk = per_axis(|i| p.damping[i] + p.k_der[i]);
    blocks(
        [0.0; 2],
        [1.0; 2],
        per_axis(|i| -(dk[i] * p.lambda[i] + p.k_pro[i]) / p.mass[i]),
        per_axis(|i| -p.lambda[i] - dk[i] / p.mass[i]),
    )
}

/// Lyapunov matrix `P₁` (46), 4×4.
pub fn p1(p: &UavParams) -> Mat<f64> {
    let lm = per_axis(|i| p.lambda[i] * p.mass[i]);
    blocks(p.k_pro, lm, lm, p.mass)
}

/// Matrix `Q₁` (47) as printed, 4×4 (see the module docs: the bound it is used in does
/// not hold for `P₁`).
pub fn q1(p: &UavParams) -> Mat<f64> {
    let dk = per_axis(|i| p.damping[i] + p.k_der[i]);
    let ldk = per_axis(|i| p.lambda[i] * dk[i]);
    blocks(
        per_axis(|i| p.k_pro[i] + p.lambda[i] * ldk[i]),
        ldk,
        ldk,
        dk,
    )
}

/// `S₁ = ½(P₁A₁ + A₁ᵀP₁)`, so that `V̇₁ = χ₁ᵀ S₁ χ₁` along (17).
pub fn lyapunov_rate_matrix(p: &UavParams) -> Mat<f64> {
    let pa = p1(p) * a1(p);
    let s = &pa + pa.transpose();
    s * faer::Scale(0.5)
}

/// Backstepping Lyapunov matrix `P₁ + blkdiag(ΛMΛ, 0)`, i.e. `V = ½q̃ᵀK_pro q̃ + ½sᵀMs`.
pub fn p1_backstepping(p: &UavParams) -> Mat<f64> {
    let lm = per_axis(|i| p.lambda[i] * p.mass[i]);
    blocks(
        per_axis(|i| p.k_pro[i] + p.lambda[i] * lm[i]),
        lm,
        lm,
        p.mass,
    )
}

/// `Q` with `−½(P A₁ + A₁ᵀP) = Q` for [`p1_backstepping`]: (47) with `K_pro → ΛK_pro`.
pub fn q1_backstepping(p: &UavParams) -> Mat<f64> {
    let dk = per_axis(|i| p.damping[i] + p.k_der[i]);
    let ldk = per_axis(|i| p.lambda[i] * dk[i]);
    blocks(
        per_axis(|i| p.lambda[i] * (p.k_pro[i] + ldk[i])),
        ldk,
        ldk,
        dk,
    )
}

/// `V₁ = ½ χ₁ᵀ P₁ χ₁` (m²·kg s⁻², i.e. J), allocation-free.
pub fn v1(p: &UavParams, chi: &[f64; 4]) -> f64 {
    let mut v = 0.0;
    for i in 0..2 {
        let (q, r) = (chi[i], chi[i + 2]);
        v += p.k_pro[i] * q * q + 2.0 * p.lambda[i] * p.mass[i] * q * r + p.mass[i] * r * r;
    }
    0.5 * v
}

/// Eigenvalues of `A₁` (s⁻¹), computed with faer.
pub fn a1_eigenvalues(p: &UavParams) -> Result<Vec<c64>, VehicleError> {
    a1(p)
        .eigenvalues()
        .map_err(|e| VehicleError::Eigen(format!("{e:?}")))
}

/// Slowest decay rate: `max Re λ(A₁)` (s⁻¹, negative when the loop is stable).
pub fn slowest_decay_rate(p: &UavParams) -> Result<f64, VehicleError> {
    Ok(a1_eigenvalues(p)?
        .iter()
        .map(|z| z.re)
        .fold(f64::NEG_INFINITY, f64::max))
}
