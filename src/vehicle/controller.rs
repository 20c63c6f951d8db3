//! Decentralised Lyapunov tracking controller (15), Section III-A.
//!
//! With `q̃ = q − q_ref`, `r̃ = r − r_ref`, the virtual reference `r_vir = r_ref − Λ q̃`
//! and its derivative `ṙ_vir = ṙ_ref − Λ r̃`,
//!
//! `f = M ṙ_vir + D r_vir − K_pro q̃ − K_der (r̃ + Λ q̃)`            (15)
//!
//! which turns (11)–(12) into the linear time-invariant error dynamics (16)–(17),
//! `χ̇₁ = A₁ χ₁` ([`a1`](super::a1)), whatever the reference. Table I gains:
//! `K_pro = 1.3159 I`, `K_der = 6.2835 I`, `Λ = 0.001 I`; `M = 30 I kg`, `D = 1 I kg s⁻¹`.
//! Only one UAV's own state and reference enter: the controller is decentralised.
//!
//! An optional force limit saturates `f` norm-wise: `f ← f · f_max / ‖f‖₂`.

use super::params::{UavParams, UavState};
use super::reference::RefState;

/// Unsaturated control force (N) of (15) for one UAV.
pub fn tracking_force(p: &UavParams, x: &UavState, rf: &RefState) -> [f64; 2] {
    let mut f = [0.0; 2];
    for i in 0..2 {
        let q_err = x.q[i] - rf.q[i];
        let r_err = x.r[i] - rf.r[i];
        let r_vir = rf.r[i] - p.lambda[i] * q_err;
        let r_vir_dot = rf.r_dot[i] - p.lambda[i] * r_err;
        f[i] = p.mass[i] * r_vir_dot + p.damping[i] * r_vir
            - p.k_pro[i] * q_err
            - p.k_der[i] * (r_err + p.lambda[i] * q_err);
    }
    f
}

/// Scale `f` down to norm `max` (N) if it is longer; `true` when it was scaled.
pub fn saturate_force(f: [f64; 2], max: Option<f64>) -> ([f64; 2], bool) {
    match max {
        Some(m) => {
            let n = f[0].hypot(f[1]);
            if n > m {
                let s = m / n;
                ([f[0] * s, f[1] * s], true)
            } else {
                (f, false)
            }
        }
        None => (f, false),
    }
}
