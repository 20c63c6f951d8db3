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

use super::error::VehicleError;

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

impl UavParams {
    /// Check every field; the error names the field (`mass[0]`, `max_force`, …).
    ///
    /// Mass, gains and `Λ` must be finite and `> 0`, damping finite and `≥ 0`, limits
    /// finite and `> 0` when given.
    pub fn validate(&self) -> Result<(), VehicleError> {
        let positive = |name: &str, v: &[f64; 2], allow_zero: bool| -> Result<(), VehicleError> {
            for (i, &x) in v.iter().enumerate() {
                let bad = !x.is_finite() || x < 0.0 || (!allow_zero && x == 0.0);
                if bad {
                    let need = if allow_zero {
                        "finite and >= 0"
                    } else {
                        "finite and > 0"
                    };
                    return Err(VehicleError::InvalidParam {
                        field: format!("{name}[{i}]"),
                        reason: format!("must be {need}, got {x}"),
                    });
                }
            }
            Ok(())
        };
        positive("mass", &self.mass, false)?;
        positive("damping", &self.damping, true)?;
        positive("k_pro", &self.k_pro, false)?;
        positive("k_der", &self.k_der, false)?;
        positive("lambda", &self.lambda, false)?;
        for (name, lim) in [("max_speed", self.max_speed), ("max_force", self.max_force)] {
            if let Some(x) = lim {
                if !x.is_finite() || x <= 0.0 {
                    return Err(VehicleError::InvalidParam {
                        field: name.to_string(),
                        reason: format!("must be finite and > 0 when given, got {x}"),
                    });
                }
            }
        }
        Ok(())
    }
}
