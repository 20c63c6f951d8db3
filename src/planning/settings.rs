//! Planner settings: backend, solver budget and the constraint switches of
//! `PAPER-SCENARIO.md` §9, each with the spec's default.
use serde::{Deserialize, Serialize};

use crate::costmap::Area;
use crate::field_error::FieldError;

/// Which algorithm solves (42).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
#[value(rename_all = "snake_case")]
pub enum Backend {
    /// The exact fleet planner ([`super::FleetPlanner`]): Lagrangian bound and branch
    /// and bound over conflicts, for any number of UAVs. The default.
    #[value(help = "the exact fleet planner (default)")]
    Fleet,
    /// HiGHS branch and cut through `good_lp` (opt-in crate feature `highs`, which needs
    /// cmake and libclang); a cross-check of the fleet planner. In a build without the
    /// feature, asking for it is an error ([`PlannerSettings::validate`]), never a
    /// silent substitute.
    #[value(help = "HiGHS (needs the `highs` feature)")]
    Highs,
    /// microlp, the pure-Rust MILP solver in `good_lp` (always compiled).
    #[value(help = "microlp, pure-Rust MILP")]
    Microlp,
    /// The exact dynamic programme over the time-expanded grid ([`super::ExactPlanner`]);
    /// practical for one or two UAVs, refuses joint state spaces above its limit.
    #[value(help = "dynamic programme, one or two UAVs")]
    Exact,
}

/// Settings of the trajectory planner (42).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerSettings {
    /// Solver for (42). Default: the exact fleet planner.
    pub backend: Backend,
    /// Wall-clock budget of one solve in seconds (fleet search or MILP). Default 2 s: the
    /// planner runs every `D_t = 5 s` (§8), and the paper-size problem (2 UAVs, 9×9,
    /// `N_H = 8`) solves to optimality in well under that.
    pub time_limit_s: f64,
    /// Relative gap `(J − LB)/J` at which the fleet search or the MILP solver may stop
    /// and call the incumbent optimal. Default `1e-6`: on the `[0, 1]`-normalised map the objective is at most
    /// `N·N_H`, so the incumbent is within `1e-6·J` of the optimum, far below the cost
    /// differences that matter. (The HiGHS absolute gap is set to 0.)
    pub mip_rel_gap: f64,
    /// Run HiGHS's presolve. Default off: on the paper-size model it takes 5–9 s and
    /// the solve without it 0.1–0.3 s (measured on 2 shared cores).
    pub highs_presolve: bool,
    /// May a UAV hold its area for a step (L∞ move 0)? Default: no (§9). Note that with
    /// anti-winding threshold 2 holding can never be feasible (`k+2` would be within one
    /// area of `k`), so hovering only takes effect with `anti_winding` 1 or off.
    pub hover: bool,
    /// Anti-winding threshold `d`: the area at step `k+2` is at least `d` areas (L∞)
    /// from the area at step `k`, also across replans. Default `Some(2)`; `None` or
    /// `Some(0)` disables it. At most 2, the farthest two unit moves reach.
    pub anti_winding: Option<usize>,
    /// Our addition to §9, needed for its "anti-winding also holds across replans": the
    /// last planned pair `(a_{N_H−1}, a_{N_H})` must admit a legal next move (a free
    /// neighbour at least `anti_winding` from `a_{N_H−1}`). Without it a plan may end by
    /// flying straight at the grid edge or into a corner, and the next replan is then
    /// infeasible. Default: on. (It does not guarantee joint feasibility of the next
    /// replan for several UAVs.)
    pub terminal_continuation: bool,
    /// Collision avoidance: two UAVs are at least this many areas apart (L∞) at every
    /// planned step. Default 2 (never the same or adjacent areas); at least 1 (two UAVs
    /// never share an area: the planners' conflict windows are built on that).
    pub separation: usize,
    /// Areas no UAV may enter at any planned step (1-based `(m, n)`).
    pub no_fly: Vec<Area>,
}

impl Default for PlannerSettings {
    fn default() -> Self {
        Self {
            backend: Backend::Fleet,
            time_limit_s: 2.0,
            mip_rel_gap: 1e-6,
            highs_presolve: false,
            hover: false,
            anti_winding: Some(2),
            terminal_continuation: true,
            separation: 2,
            no_fly: Vec::new(),
        }
    }
}

/// Largest `time_limit_s`, s (about 32 years, longer than any run). Every solve
/// turns the limit into a `std::time::Duration` and a deadline `Instant::now() +
/// limit`; far below this both stay representable (a `Duration` holds up to about
/// 1.8·10¹⁹ s, and `Instant` arithmetic panics on overflow).
pub const MAX_TIME_LIMIT_S: f64 = 1e9;

impl Backend {
    /// The lowercase name used in scenario files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Fleet => "fleet",
            Backend::Highs => "highs",
            Backend::Microlp => "microlp",
            Backend::Exact => "exact",
        }
    }

    /// The crate feature this backend needs and this build lacks, if any.
    pub fn missing_feature(self) -> Option<&'static str> {
        match self {
            Backend::Highs if !cfg!(feature = "highs") => Some("highs"),
            _ => None,
        }
    }
}

impl PlannerSettings {
    /// Check every field; the error names the key path of the first wrong one. A
    /// backend that is not compiled into this build is an error that names the
    /// feature to build with.
    pub fn validate(&self) -> Result<(), FieldError> {
        let err = |field: &str, reason: String| Err(FieldError::new(field, reason));
        if let Some(feature) = self.backend.missing_feature() {
            return err(
                "backend",
                format!(
                    "= \"{}\" is not compiled into this build: build with \
                     `cargo build --features {feature}` (HiGHS needs cmake and libclang), \
                     or choose \"fleet\", \"exact\" or \"microlp\"",
                    self.backend.name()
                ),
            );
        }
        if !(self.time_limit_s.is_finite()
            && self.time_limit_s > 0.0
            && self.time_limit_s <= MAX_TIME_LIMIT_S)
        {
            return err(
                "time_limit_s",
                format!(
                    "= {:?} must be a positive number of seconds, at most {MAX_TIME_LIMIT_S:e} \
                     (about 32 years; the deadline of a solve must fit a std Duration and \
                     an Instant)",
                    self.time_limit_s
                ),
            );
        }
        if self.separation == 0 {
            return err(
                "separation",
                "= 0: two UAVs would be allowed into one area; the separation is at least 1 \
                 (the planners' conflict windows assume it)"
                    .into(),
            );
        }
        if !(self.mip_rel_gap.is_finite() && (0.0..1.0).contains(&self.mip_rel_gap)) {
            return err(
                "mip_rel_gap",
                format!("= {} must lie in [0, 1)", self.mip_rel_gap),
            );
        }
        if let Some(d) = self.anti_winding {
            if d > 2 {
                return err(
                    "anti_winding",
                    format!("= {d} exceeds 2, the largest L∞ distance two unit moves can cover"),
                );
            }
        }
        for (j, &(m, n)) in self.no_fly.iter().enumerate() {
            if m == 0 || n == 0 {
                return err(
                    &format!("no_fly[{j}]"),
                    format!("= ({m}, {n}) is not a 1-based area index"),
                );
            }
        }
        Ok(())
    }

    /// The anti-winding threshold in force, `None` when disabled.
    pub(crate) fn winding(&self) -> Option<usize> {
        self.anti_winding.filter(|&d| d > 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(s: PlannerSettings) -> String {
        s.validate().unwrap_err().path
    }

    #[test]
    fn the_default_is_valid_and_bad_fields_are_named() {
        assert!(PlannerSettings::default().validate().is_ok());
        let d = PlannerSettings::default;
        assert_eq!(
            field_of(PlannerSettings {
                separation: 0,
                ..d()
            }),
            "separation"
        );
        for t in [
            0.0,
            -1.0,
            f64::NAN,
            f64::INFINITY,
            1e300,
            MAX_TIME_LIMIT_S * 2.0,
        ] {
            assert_eq!(
                field_of(PlannerSettings {
                    time_limit_s: t,
                    ..d()
                }),
                "time_limit_s",
                "{t}"
            );
        }
        // The largest limit accepted still makes a deadline.
        let limit = std::time::Duration::from_secs_f64(MAX_TIME_LIMIT_S);
        assert!(std::time::Instant::now().checked_add(limit).is_some());
    }

    #[test]
    fn highs_is_refused_exactly_when_it_is_not_compiled_in() {
        let s = PlannerSettings {
            backend: Backend::Highs,
            ..PlannerSettings::default()
        };
        match s.validate() {
            Ok(()) => assert!(cfg!(feature = "highs")),
            Err(e) => {
                assert!(!cfg!(feature = "highs"));
                assert_eq!(e.path, "backend");
                assert!(e.reason.contains("cargo build --features highs"), "{e}");
            }
        }
        for b in [Backend::Fleet, Backend::Microlp, Backend::Exact] {
            assert_eq!(b.missing_feature(), None);
        }
    }
}
