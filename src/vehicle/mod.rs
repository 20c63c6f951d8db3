//! UAV dynamics (11)–(12), tracking controller (15), error dynamics (16)–(17), (28),
//! Lyapunov matrices (46)–(47), and the references the controller tracks.
//!
//! Typical closed-loop use, one UAV, step `dt`:
//! ```
//! use spillsense::vehicle::{step_rk4, CircleReference, UavParams, TABLE_I_INITIAL_STATES};
//! let p = UavParams::default(); // Table I
//! let reference = CircleReference::baseline(0);
//! let (mut x, mut t, dt) = (TABLE_I_INITIAL_STATES[0], 0.0, 0.1);
//! for _ in 0..10 {
//!     let (next, limits) = step_rk4(&p, &x, &reference, t, dt);
//!     assert!(!limits.any());
//!     x = next;
//!     t += dt;
//! }
//! ```
mod circle;
mod controller;
mod dynamics;
mod error;
mod error_dynamics;
mod fixed;
mod params;
mod reference;
mod spline;
mod switched;

pub use circle::{CircleReference, Direction, BASELINE_CENTRES, BASELINE_PERIOD, BASELINE_RADIUS};
pub use controller::{saturate_force, tracking_force};
pub use dynamics::{acceleration, closed_loop_rhs, step_rk4, LimitReport};
pub use error::VehicleError;
pub use error_dynamics::{
    a1, a1_eigenvalues, chi1, lyapunov_rate_matrix, p1, p1_backstepping, q1, q1_backstepping,
    slowest_decay_rate, v1,
};
pub use fixed::FixedReference;
pub use params::{
    UavParams, UavState, MAX_MASS, MAX_SPEED, TABLE_I_DAMPING, TABLE_I_INITIAL_STATES,
    TABLE_I_K_DER, TABLE_I_K_PRO, TABLE_I_LAMBDA, TABLE_I_MASS,
};
pub use reference::{RefState, Reference};
pub use spline::{SplineReference, SplineStart, Waypoint};
pub use switched::SwitchedReference;
