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
#[allow(clippy::needless_range_loop)] // per-axis index mirrors the diagonal gains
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_the_reference_the_force_is_pure_feedforward() {
        // q̃ = r̃ = 0 ⇒ f = M ṙ_ref + D r_ref (Table I: 30·0.5 + 1·2 = 17 N east).
        let p = UavParams::default();
        let rf = RefState {
            q: [5.0, 6.0],
            r: [2.0, -1.0],
            r_dot: [0.5, 0.0],
        };
        let x = UavState { q: rf.q, r: rf.r };
        let f = tracking_force(&p, &x, &rf);
        assert!((f[0] - 17.0).abs() < 1e-12 && (f[1] + 1.0).abs() < 1e-12);
    }

    #[test]
    fn saturation_keeps_direction() {
        let (f, hit) = saturate_force([30.0, 40.0], Some(10.0));
        assert!(hit && (f[0] - 6.0).abs() < 1e-12 && (f[1] - 8.0).abs() < 1e-12);
        assert_eq!(saturate_force([3.0, 4.0], Some(10.0)), ([3.0, 4.0], false));
        assert_eq!(saturate_force([3.0, 4.0], None), ([3.0, 4.0], false));
    }
}
