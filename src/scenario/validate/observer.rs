//! `sensing` and `observer`: the measurement noise and the observer's magnitudes, in
//! ranges that keep `P₃` and the estimates representable.
//!
//! The observer's own keys are checked in [`Scenario::check_observer`] alone, so that
//! a new key of the section is checked in one place.
use super::super::field_error::num;
use super::super::Scenario;
use super::process::MAX_LEAK_RATE;
use super::{
    magnitude_at_most, non_negative, positive, Checked, FieldError, MAX_MAGNITUDE, MAX_STEPS,
};
use crate::sensing::SensorModel;

/// Largest `P₃ τ / r` (`τ = observer.dt / 2`, the measurement half-step of the
/// observer's splitting): the measurement update takes `P₃` down to about `R₃/τ` in
/// the measured directions by subtracting a matrix of `P₃`'s own size (`P₃ − K S Kᵀ`,
/// `S = C P₃ Cᵀ + R₃/τ`), and so loses `log₁₀(P₃τ/r)` of the 16 digits of an `f64`.
/// Giving up at most 12 keeps `S` and the updated `P₃` numerically positive definite
/// (measured on the paper scenario: `P₃τ/r = 5·10¹⁰` runs, `5·10¹⁸` turns `P₃` into NaN
/// within a step).
pub const MAX_P3_TAU_OVER_R: f64 = 1e12;

/// Smallest `observer.r`: `R₃⁻¹ = I/r` multiplies `P₃` twice in (34) (`P₃CᵀR₃⁻¹CP₃`)
/// and the information `dt ΨᵀCᵀR₃⁻¹CΨ` about `θ`; `r ≥ 10⁻¹⁰⁰` keeps `1/r` within
/// [`MAX_MAGNITUDE`].
pub const MIN_R: f64 = 1.0 / MAX_MAGNITUDE;

/// Most readings per swath sample: each is a row of `y`, and the observer's
/// measurement update solves with `S = C P₃ Cᵀ + R` of (UAVs × readings)², so 64 per
/// UAV keeps a fleet's `S` small beside `P₃` (a scanner's pixels are binned to this).
pub const MAX_SWATH_SAMPLES: usize = 64;

impl Scenario {
    pub(super) fn check_sensing(&self) -> Checked {
        let s = &self.sensing;
        non_negative("sensing.noise_std", s.noise_std)?;
        non_negative("sensing.noise_relative", s.noise_relative)?;
        magnitude_at_most(
            "sensing.noise_relative",
            s.noise_relative,
            10.0,
            "a multiplicative noise of more than 1000 % of the reading is no sensor",
        )?;
        magnitude_at_most(
            "sensing.noise_std",
            s.noise_std,
            MAX_MAGNITUDE,
            "the noise enters the estimate, whose error is squared in ‖c − ĉ‖₂",
        )?;
        if !(0.0..1.0).contains(&s.dropout) {
            return Err(FieldError::new(
                "sensing.dropout",
                format!("is a probability in [0, 1), got {}", s.dropout),
            ));
        }
        self.check_swath()
    }

    /// `sensing.swath_m` and `sensing.swath_samples`: both with `model = "swath"`,
    /// neither without it. The width is positive and at most the domain's longer side
    /// (a wider line reads mostly outside it); the readings per sample are 2 to
    /// [`MAX_SWATH_SAMPLES`].
    fn check_swath(&self) -> Checked {
        let s = &self.sensing;
        let swath = s.model == SensorModel::Swath;
        for (key, given) in [
            ("sensing.swath_m", s.swath_m.is_some()),
            ("sensing.swath_samples", s.swath_samples.is_some()),
        ] {
            if swath && !given {
                return Err(FieldError::new(key, "is needed with model = \"swath\""));
            }
            if !swath && given {
                return Err(FieldError::new(key, "is read only with model = \"swath\""));
            }
        }
        if let Some(w) = s.swath_m {
            positive("sensing.swath_m", w)?;
            let [lx, ly] = self.grid().extent();
            magnitude_at_most(
                "sensing.swath_m",
                w,
                lx.max(ly),
                "a swath wider than the domain reads mostly outside it",
            )?;
        }
        if let Some(k) = s.swath_samples {
            if !(2..=MAX_SWATH_SAMPLES).contains(&k) {
                return Err(FieldError::new(
                    "sensing.swath_samples",
                    format!("is 2 to {MAX_SWATH_SAMPLES} readings across the swath, got {k}"),
                ));
            }
        }
        Ok(())
    }

    /// `observer`: positive, finite scales ([`crate::estimation::ObserverSettings::validate`]),
    /// then the bounds that keep `P₃` (34) and the updates of `θ̂` (24) representable,
    /// the step against the run, and `θ̂(0)` against the sources.
    pub(super) fn check_observer(&self) -> Checked {
        self.observer.validate().map_err(|e| e.within("observer"))?;
        // The settings the observer runs with: `r` and `theta_prior_std` filled in
        // under `kalman` (`super::super::resolve`).
        let o = &match self.resolved_observer("scenario") {
            Ok(o) => o,
            Err(crate::scenario::ScenarioError::Invalid { key, reason, .. }) => {
                return Err(FieldError::new(key, reason))
            }
            Err(e) => return Err(FieldError::new("observer", e.to_string())),
        };
        for (key, v, why) in [
            (
                "observer.p3_initial",
                o.p3_initial,
                "P₃ enters (34) twice, in P₃CᵀR₃⁻¹CP₃",
            ),
            (
                "observer.q",
                o.q(),
                "Q₃ = qI is added to P₃ at every step of (34)",
            ),
            (
                "observer.r",
                o.r(),
                "R₃ = rI is added to CP₃Cᵀ in the measurement update",
            ),
            (
                "observer.gamma",
                o.gamma,
                "γ multiplies (CΨ)ᵀ(CΨ) in the update (24) of θ̂",
            ),
        ] {
            magnitude_at_most(key, v, MAX_MAGNITUDE, why)?;
        }
        if o.r() < MIN_R {
            return Err(FieldError::new(
                "observer.r",
                format!(
                    "{} is below {MIN_R:e}: R₃⁻¹ = I/r multiplies P₃ twice in (34)",
                    num(o.r())
                ),
            ));
        }
        self.check_p3_conditioning()?;
        self.check_localization()?;
        if let Some(t) = o.leak_start {
            // The forcing (current, tracks) is read and checked over [t_start, t_end].
            if t < self.process.t_start - 1e-9 {
                return Err(FieldError::new(
                    "observer.leak_start",
                    format!(
                        "{} s is before process.t_start = {} s, where the current and the \
                         tracks are read from",
                        num(t),
                        self.process.t_start
                    ),
                ));
            }
        }
        let t_end = self.process.t_end;
        if o.dt > t_end {
            return Err(FieldError::new(
                "observer.dt",
                format!(
                    "{} s is longer than the run (process.t_end = {t_end} s)",
                    num(o.dt)
                ),
            ));
        }
        if t_end / o.dt > MAX_STEPS {
            return Err(FieldError::new(
                "observer.dt",
                format!(
                    "{} s gives {:.3e} observer steps to t_end = {t_end} s, more than \
                     {MAX_STEPS:e} (a run that cannot finish)",
                    o.dt,
                    t_end / o.dt
                ),
            ));
        }
        let n = self.sources.len();
        if !o.theta_initial.is_empty() && o.theta_initial.len() != n {
            return Err(FieldError::new(
                "observer.theta_initial",
                format!(
                    "has {} values for {n} sources: give one per source, or none (all 0)",
                    o.theta_initial.len()
                ),
            ));
        }
        for (i, &v) in o.theta_initial.iter().enumerate() {
            magnitude_at_most(
                &format!("observer.theta_initial[{i}]"),
                v,
                MAX_LEAK_RATE,
                "an estimated leak rate, bounded as sources[].leak_rate is",
            )?;
        }
        Ok(())
    }

    /// A localized `P₃` stores every pair of nodes that one sample reads together:
    /// `observer.localization_radius ≥` [`crate::sensing::Footprint::reach_nodes`].
    ///
    /// `S = C P₃ Cᵀ + R` of one sample is made of those pairs. With a box narrower than
    /// the sample, the pairs of its outer readings are read as zero, `S` and the gain
    /// are not those of any covariance, and `P₃` loses definiteness. Measured on the
    /// 19 × 19 grid with a 100 m swath (`reach` 5 at h = 25 m): the radius 1–4 stopped
    /// within 45 s, 5–8 stayed definite to 60 s. On `response_5km_swath.toml`
    /// (`reach` 5) the default 4 went negative at t = 1350 s; 6 ran to the end.
    fn check_localization(&self) -> Checked {
        let o = &self.observer;
        let grid = self.grid();
        if !o.covariance.is_localized(grid.n_states()) {
            return Ok(());
        }
        let fp = self.sensing.footprint();
        let reach = fp.reach_nodes(grid.h);
        let l = crate::estimation::covariance::LocalizedCovariance::radius_on(
            &grid,
            o.localization_radius,
        );
        if l >= reach || l + 1 >= grid.nx.max(grid.ny) {
            return Ok(());
        }
        let why = match fp {
            crate::sensing::Footprint::Swath { width_m, .. } => format!(
                "one swath sample (sensing.swath_m = {} m on h = {} m) reads nodes up to \
                 ⌈swath_m / h⌉ + 1 = {reach} apart",
                num(width_m),
                num(grid.h)
            ),
            _ => format!("one sample reads nodes up to {reach} apart"),
        };
        Err(FieldError::new(
            "observer.localization_radius",
            format!(
                "{l} nodes is narrower than the sensor: {why}, and the localized P₃ must \
                 hold every pair of them (S = C P₃ Cᵀ + R is made of those pairs; without \
                 them P₃ loses definiteness). Set it to at least {reach}"
            ),
        ))
    }

    /// `P₃` stays within [`MAX_P3_TAU_OVER_R`] of `R₃/τ`: with `P₃(0) = p3_initial·I`
    /// growing by at most `Q₃ = q·I` per second where it is not measured, `(p3_initial
    /// + q·t_end)·(dt/2)/r ≤ 10¹²`. The error names the factor furthest from its Table III
    /// value (`P₃(0) = 100 I`, `Q₃ = R₃ = I`, `dt = 0.1 s`) in the direction that hurts.
    fn check_p3_conditioning(&self) -> Checked {
        let o = &self.observer_settings();
        let t_end = self.process.t_end;
        let (q, r) = (o.q(), o.r());
        let ratio = (o.p3_initial + q * t_end) * (0.5 * o.dt) / r;
        if ratio <= MAX_P3_TAU_OVER_R {
            return Ok(());
        }
        let blame = [
            ("observer.p3_initial", (o.p3_initial / 100.0).log10()),
            ("observer.q", (q * t_end / 100.0).log10()),
            ("observer.r", -r.log10()),
            ("observer.dt", (o.dt / 0.1).log10()),
        ]
        .into_iter()
        .fold(("observer.p3_initial", f64::NEG_INFINITY), |a, b| {
            if b.1 > a.1 {
                b
            } else {
                a
            }
        })
        .0;
        Err(FieldError::new(
            blame,
            format!(
                "P₃ would not stay representable: (p3_initial + q·t_end)·(dt/2)/r = \
                 ({} + {}·{t_end})·{}/{} = {ratio:.3e} is above \
                 {MAX_P3_TAU_OVER_R:e} (the measurement update cancels P₃ down to about \
                 r/τ and would lose more than 12 of the 16 digits of f64)",
                num(o.p3_initial),
                num(q),
                num(0.5 * o.dt),
                num(r)
            ),
        ))
    }
}
