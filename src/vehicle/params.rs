//! UAV model and controller parameters, Table I, and the UAV state.
//!
//! Model (11)–(12) with diagonal `M_i = diag(mass)`, `D_i = diag(damping)`; controller
//! (15) with diagonal `K_i^pro = diag(k_pro)`, `K_i^der = diag(k_der)`,
//! `Λ_i = diag(lambda)`. The paper requires `Λ_i` diagonal positive definite,
//! `K_i^der` positive definite and `K_i^pro` symmetric positive definite (Section III-A);
//! diagonal positive gains satisfy all three and keep the controller decentralised.
//!
//! Table I: `M_i = 30 I kg`, `D_i = 1 I kg s⁻¹`, `K_i^pro = diag(1.3159, 1.3159)`,
//! `K_i^der = diag(6.2835, 6.2835)`, `Λ_i = diag(0.001, 0.001)`,
//! `q₁(0) = (25, 25) m`, `r₁(0) = (13, 13) m s⁻¹`, `q₂(0) = (100, 100) m`,
//! `r₂(0) = (15, 15) m s⁻¹`.

use serde::{Deserialize, Serialize};

use crate::field_error::FieldError;

/// Mass per axis (kg), Table I `M_i = 30 I`.
pub const TABLE_I_MASS: f64 = 30.0;
/// Linear damping per axis (kg s⁻¹), Table I `D_i = 1 I`.
pub const TABLE_I_DAMPING: f64 = 1.0;
/// Proportional gain per axis (N m⁻¹ = kg s⁻²), Table I `K_i^pro = diag(1.3159, 1.3159)`.
pub const TABLE_I_K_PRO: f64 = 1.3159;
/// Derivative gain per axis (N s m⁻¹ = kg s⁻¹), Table I `K_i^der = diag(6.2835, 6.2835)`.
pub const TABLE_I_K_DER: f64 = 6.2835;
/// Virtual-reference gain per axis (s⁻¹), Table I `Λ_i = diag(0.001, 0.001)`.
pub const TABLE_I_LAMBDA: f64 = 0.001;

/// Table I initial conditions `(q_i(0), r_i(0))` for UAV 1 and UAV 2 (m, m s⁻¹).
pub const TABLE_I_INITIAL_STATES: [UavState; 2] = [
    UavState {
        q: [25.0, 25.0],
        r: [13.0, 13.0],
    },
    UavState {
        q: [100.0, 100.0],
        r: [15.0, 15.0],
    },
];

/// Position and velocity of one UAV in the east/north frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UavState {
    /// Position `q_i` (m), east then north.
    pub q: [f64; 2],
    /// Velocity `r_i = q̇_i` (m s⁻¹), east then north.
    pub r: [f64; 2],
}

/// Parameters of one UAV and its tracking controller, all matrices diagonal
/// (`[east, north]` entries). Missing keys take the Table I value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UavParams {
    /// Diagonal of `M_i` (kg), eq. (12).
    pub mass: [f64; 2],
    /// Diagonal of `D_i` (kg s⁻¹), eq. (12).
    pub damping: [f64; 2],
    /// Diagonal of `K_i^pro` (kg s⁻²), eq. (15).
    pub k_pro: [f64; 2],
    /// Diagonal of `K_i^der` (kg s⁻¹), eq. (15).
    pub k_der: [f64; 2],
    /// Diagonal of `Λ_i` (s⁻¹), eq. (15).
    pub lambda: [f64; 2],
    /// Speed limit (m s⁻¹). Monitored only: exceeding it is reported, the state is
    /// not altered. `None` (default) = no limit.
    pub max_speed: Option<f64>,
    /// Force limit (N). When `‖f‖₂` exceeds it the force is scaled down to this norm
    /// and the step reports saturation. `None` (default) = no limit.
    pub max_force: Option<f64>,
}

impl Default for UavParams {
    /// Table I.
    fn default() -> Self {
        UavParams {
            mass: [TABLE_I_MASS; 2],
            damping: [TABLE_I_DAMPING; 2],
            k_pro: [TABLE_I_K_PRO; 2],
            k_der: [TABLE_I_K_DER; 2],
            lambda: [TABLE_I_LAMBDA; 2],
            max_speed: None,
            max_force: None,
        }
    }
}

/// Largest mass accepted for one UAV, kg: above the heaviest aircraft ever flown (the
/// An-225, 6.4·10⁵ kg), so a larger value is a unit mistake.
pub const MAX_MASS: f64 = 1e6;

/// Largest speed accepted for a UAV or a reference it tracks, m s⁻¹: the speed of sound
/// at sea level. The model (11)–(12) has linear drag only, a low-speed model, and no
/// survey UAV is supersonic.
pub const MAX_SPEED: f64 = 340.0;

impl UavParams {
    /// Check every field; the error names the field (`mass[0]`, `max_force`, …).
    ///
    /// Mass finite, `> 0` (`M⁻¹` in (12)) and at most [`MAX_MASS`]; gains and `Λ`
    /// finite and `> 0` (Section III-A); damping finite and `≥ 0`; limits finite and
    /// `> 0` when given. Then the controller must be stable by the Lyapunov function of
    /// (46), see [`Self::check_lyapunov`].
    pub fn validate(&self) -> Result<(), FieldError> {
        let positive = |name: &str, v: &[f64; 2], allow_zero: bool| -> Result<(), FieldError> {
            for (i, &x) in v.iter().enumerate() {
                let bad = !x.is_finite() || x < 0.0 || (!allow_zero && x == 0.0);
                if bad {
                    let need = if allow_zero {
                        "finite and >= 0"
                    } else {
                        "finite and > 0"
                    };
                    return Err(invalid(
                        format!("{name}[{i}]"),
                        format!("must be {need}, got {x:?}"),
                    ));
                }
            }
            Ok(())
        };
        positive("mass", &self.mass, false)?;
        for (i, &m) in self.mass.iter().enumerate() {
            if m > MAX_MASS {
                return Err(invalid(
                    format!("mass[{i}]"),
                    format!(
                        "{m:e} kg is above {MAX_MASS:e} kg, heavier than any aircraft ever \
                         flown (An-225: 6.4e5 kg): a unit mistake?"
                    ),
                ));
            }
        }
        positive("damping", &self.damping, true)?;
        positive("k_pro", &self.k_pro, false)?;
        positive("k_der", &self.k_der, false)?;
        positive("lambda", &self.lambda, false)?;
        for (name, lim) in [("max_speed", self.max_speed), ("max_force", self.max_force)] {
            if let Some(x) = lim {
                if !x.is_finite() || x <= 0.0 {
                    return Err(invalid(
                        name.to_string(),
                        format!("must be finite and > 0 when given, got {x:?}"),
                    ));
                }
            }
        }
        self.check_lyapunov()
    }

    /// Stability by (46)–(47), per axis (all matrices are diagonal). `V₁ = ½χ₁ᵀP₁χ₁` of
    /// (46) is a Lyapunov function of the error dynamics (17) when `P₁ ≻ 0` and its
    /// rate `S₁ = ½(P₁A₁ + A₁ᵀP₁) ≺ 0` (`error_dynamics`: the bound with `Q₁` of (47)
    /// as printed does not hold, `S₁` is the exact rate). With `d = D + K_der`, per axis
    /// `P₁ ≻ 0 ⟺ K_pro > Λ²M` and `S₁ ≺ 0 ⟺ K_pro > Λ²M (1 + ΛM/(4d))`, which implies
    /// the first. A failure names `lambda[i]`: for given `M` and `K_pro` it is an
    /// upper bound on `Λ`. Table I: `K_pro = 1.3159 > 3.0·10⁻⁵`.
    pub fn check_lyapunov(&self) -> Result<(), FieldError> {
        for i in 0..2 {
            let (m, k, l) = (self.mass[i], self.k_pro[i], self.lambda[i]);
            let d = self.damping[i] + self.k_der[i];
            let bound = l * l * m * (1.0 + l * m / (4.0 * d));
            if !(k > bound) {
                return Err(invalid(
                    format!("lambda[{i}]"),
                    format!(
                        "Λ = {l:?} s⁻¹ is too large for K_pro = {k} and M = {m} kg: V₁ of (46) \
                         decreases along (17) only when K_pro > Λ²M(1 + ΛM/(4(D + K_der))) \
                         = {bound:.3e}"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Whether the closed loop's RK4 step of length `dt` (s) is stable: `|R(λ dt)| ≤ 1`
    /// for every eigenvalue `λ` of `A₁` (28), with `R(z) = 1 + z + z²/2 + z³/6 + z⁴/24`
    /// the RK4 amplification factor. Per axis the eigenvalues are the roots of
    /// `s² + (Λ + d/M) s + (dΛ + K_pro)/M`, `d = D + K_der`. Above the bound the UAV
    /// states grow by `|R|` every step until they overflow. The error names the gain
    /// that contributes most to the fastest mode. Call after [`Self::validate`].
    pub fn check_rk4_step(&self, dt: f64) -> Result<(), FieldError> {
        for i in 0..2 {
            let (m, l) = (self.mass[i], self.lambda[i]);
            let d = self.damping[i] + self.k_der[i];
            let b = (l + d / m) * dt;
            let c = (d * l + self.k_pro[i]) / m * dt * dt;
            let growth = rk4_growth(b, c);
            if growth > 1.0 {
                let terms = [
                    ("lambda", l * dt),
                    ("damping", self.damping[i] / m * dt),
                    ("k_der", self.k_der[i] / m * dt),
                    ("k_pro", (self.k_pro[i] / m).sqrt() * dt),
                ];
                let (name, _) = terms
                    .iter()
                    .copied()
                    .fold(
                        ("k_der", f64::NEG_INFINITY),
                        |a, t| if t.1 > a.1 { t } else { a },
                    );
                return Err(invalid(
                    format!("{name}[{i}]"),
                    format!(
                        "the UAV's RK4 step of {dt} s (observer.dt) is unstable on axis {i}: \
                         the tracking error grows by {growth:.3e} per step (mass {m} kg, \
                         damping {}, k_pro {}, k_der {}, lambda {l}); lower the gains or \
                         observer.dt",
                        self.damping[i], self.k_pro[i], self.k_der[i]
                    ),
                ));
            }
        }
        Ok(())
    }
}

fn invalid(field: String, reason: String) -> FieldError {
    FieldError::new(field, reason)
}

/// `max |R(z)|` over the roots `z` of `z² + b z + c` (`b, c ≥ 0`), `R` the RK4
/// amplification factor; `∞` when a root is certainly outside RK4's stability region
/// (which lies within `|z| ≤ 2.83`, so `b ≤ 5.7` and `c ≤ 8` for stable roots).
fn rk4_growth(b: f64, c: f64) -> f64 {
    if !(b.is_finite() && c.is_finite() && b <= 8.0 && c <= 16.0) {
        return f64::INFINITY;
    }
    let disc = b * b - 4.0 * c;
    let roots = if disc >= 0.0 {
        let r1 = -0.5 * (b + disc.sqrt());
        let r2 = if r1 != 0.0 { c / r1 } else { 0.0 };
        [(r1, 0.0), (r2, 0.0)]
    } else {
        let im = 0.5 * (-disc).sqrt();
        [(-0.5 * b, im), (-0.5 * b, -im)]
    };
    roots
        .iter()
        .map(|&z| {
            // w = R(z) − 1 = z (1 + z/2 + z²/6 + z³/24), |R|² = 1 + 2 Re w + |w|²:
            // exact to round-off also for |z| ≪ 1, where R ≈ 1.
            let mul = |a: (f64, f64), b: (f64, f64)| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
            let mut w = (1.0 / 24.0, 0.0);
            for coef in [1.0 / 6.0, 0.5, 1.0] {
                let t = mul(w, z);
                w = (t.0 + coef, t.1);
            }
            let w = mul(w, z);
            let excess = 2.0 * w.0 + w.0 * w.0 + w.1 * w.1;
            (1.0 + excess).max(0.0).sqrt()
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_growth_matches_the_stability_region() {
        // Real axis: RK4 is stable on [−2.785, 0].
        let real = |z: f64| rk4_growth(-2.0 * z, z * z); // double root at z
        assert!(real(-1.0) < 1.0 && real(-2.78) <= 1.0 && real(-2.80) > 1.0);
        // Imaginary axis: stable up to 2√2 (roots ±iy of z² + y²).
        assert!(rk4_growth(0.0, 2.8 * 2.8) <= 1.0 && rk4_growth(0.0, 2.9 * 2.9) > 1.0);
        // Tiny steps: |R| ≤ 1 to round-off, not above.
        assert!(rk4_growth(1e-12, 1e-24) <= 1.0);
        assert_eq!(rk4_growth(f64::INFINITY, 1.0), f64::INFINITY);
    }

    #[test]
    fn table_i_is_stable_and_its_rk4_step_too() {
        let p = UavParams::default();
        p.validate().unwrap();
        for dt in [0.01, 0.1, 1.0] {
            p.check_rk4_step(dt).unwrap();
        }
        // The fastest Table I mode is −0.122 ± 0.171i s⁻¹: stable up to dt ≈ 13 s.
        assert!(p.check_rk4_step(100.0).is_err());
    }

    #[test]
    fn an_unstable_step_names_the_dominant_gain() {
        let field = |p: UavParams| match p.check_rk4_step(0.1) {
            Err(e) => e.path,
            other => panic!("{other:?}"),
        };
        let d = UavParams::default;
        assert_eq!(
            field(UavParams {
                k_pro: [1.3159, 1e9],
                ..d()
            }),
            "k_pro[1]"
        );
        assert_eq!(
            field(UavParams {
                k_der: [1e5, 6.2835],
                ..d()
            }),
            "k_der[0]"
        );
        assert_eq!(
            field(UavParams {
                damping: [1.0, 1e5],
                ..d()
            }),
            "damping[1]"
        );
    }
}
