//! `grid`, `process` and `sources`: the true process, its time axis, and the step
//! bounds of its schemes.
use std::sync::Arc;

use super::super::field_error::num;
use super::super::{CurrentSpec, Scenario, TrackSpec};
use super::{
    finite, magnitude_at_most, non_negative, positive, Checked, FieldError, LoadedInputs,
    MAX_MAGNITUDE, MAX_STEPS,
};
use crate::process::{
    cfl_dt_max_over, cfl_samples, Advection, BoundaryCondition, FlowField, PaperFlow, ProcessModel,
    SourceTrack, UniformFlow,
};

/// Largest side of the domain, m: half the Earth's circumference. The local frame is a
/// projection about one origin (`geo`), meaningless beyond that.
pub const MAX_DOMAIN_M: f64 = 2.0e7;

/// Largest run, s (about 3 years): a spill is monitored for days to months.
pub const MAX_RUN_S: f64 = 1e8;

/// Largest diffusion constant, m² s⁻¹: a hundred times the horizontal eddy diffusivity
/// observed in the ocean at 1000 km scales (Okubo 1971: about 10³ m² s⁻¹).
pub const MAX_DIFFUSION: f64 = 1e5;

/// Largest speed of a uniform current, m s⁻¹: twice the fastest tidal current known
/// (Saltstraumen, about 10 m s⁻¹).
pub const MAX_CURRENT: f64 = 20.0;

/// Largest leak rate `|θ|`, g s⁻¹ (a tonne per second): four orders of magnitude above
/// the largest spill on record (Deepwater Horizon, about 10⁵ g s⁻¹).
pub const MAX_LEAK_RATE: f64 = 1e9;

/// RK4 is stable for `dt·λ` in the closed left half-disc of this radius (its stability
/// region reaches −2.79 on the real and ±2.83 on the imaginary axis; 2.61 is the
/// smallest radius at which it leaves the left half-plane).
const RK4_HALF_DISC: f64 = 2.6;

/// At most this many times are sampled when a bound is checked over the run.
use crate::process::MAX_BOUND_SAMPLES as MAX_SAMPLES;

impl Scenario {
    pub(super) fn check_grid(&self) -> Checked {
        let g = &self.grid;
        if g.nx < 2 || g.ny < 2 {
            return Err(FieldError::new(
                if g.nx < 2 { "grid.nx" } else { "grid.ny" },
                format!(
                    "the grid is too small: need at least 2×2 interior nodes, got {}×{}",
                    g.nx, g.ny
                ),
            ));
        }
        if g.nx.checked_mul(g.ny).is_none_or(|n| n > 40_000) {
            return Err(FieldError::new(
                if g.nx >= g.ny { "grid.nx" } else { "grid.ny" },
                format!(
                    "{} × {} is more than 40 000 states: the dense observer would not fit in \
                     memory",
                    g.nx, g.ny
                ),
            ));
        }
        positive("grid.h", g.h)?;
        let side = (g.nx.max(g.ny) + 1) as f64 * g.h;
        if side > MAX_DOMAIN_M {
            return Err(FieldError::new(
                "grid.h",
                format!(
                    "the domain would be {side:e} m across, more than {MAX_DOMAIN_M:e} m (half \
                     the Earth's circumference, the reach of the local frame)"
                ),
            ));
        }
        Ok(())
    }

    pub(super) fn check_process(&self, fresh: &mut LoadedInputs) -> Checked {
        let p = &self.process;
        non_negative("process.diffusion", p.diffusion)?;
        magnitude_at_most(
            "process.diffusion",
            p.diffusion,
            MAX_DIFFUSION,
            "a hundred times the ocean's horizontal eddy diffusivity at 1000 km (Okubo 1971)",
        )?;
        finite("process.t_start", p.t_start)?;
        finite("process.t_end", p.t_end)?;
        if p.t_start > 0.0 {
            return Err(FieldError::new(
                "process.t_start",
                format!(
                    "estimation starts at t = 0, so the process must start at or before 0, got {}",
                    num(p.t_start)
                ),
            ));
        }
        if p.t_end <= 0.0 {
            return Err(FieldError::new(
                "process.t_end",
                format!(
                    "must be after t = 0 (the start of estimation), got {}",
                    num(p.t_end)
                ),
            ));
        }
        let run_too_long = "longer than any spill is monitored (about 3 years)";
        magnitude_at_most("process.t_start", p.t_start, MAX_RUN_S, run_too_long)?;
        magnitude_at_most("process.t_end", p.t_end, MAX_RUN_S, run_too_long)?;
        positive("process.dt", p.dt)?;
        if p.dt > (p.t_end - p.t_start) {
            return Err(FieldError::new(
                "process.dt",
                "is longer than the whole run",
            ));
        }
        let steps = (p.t_end - p.t_start) / p.dt;
        if steps > MAX_STEPS {
            return Err(FieldError::new(
                "process.dt",
                format!(
                    "{} s gives {steps:.3e} steps over [{}, {}] s, more than {MAX_STEPS:e} \
                     (a run that cannot finish)",
                    num(p.dt),
                    p.t_start,
                    p.t_end
                ),
            ));
        }
        for (i, &t) in p.snapshot_times.iter().enumerate() {
            if !(t.is_finite() && t >= p.t_start && t <= p.t_end) {
                return Err(FieldError::new(
                    format!("process.snapshot_times[{i}]"),
                    format!("{} is outside [{}, {}]", num(t), p.t_start, p.t_end),
                ));
            }
        }
        for (side, bc) in [
            ("west", p.boundary.west),
            ("east", p.boundary.east),
            ("south", p.boundary.south),
            ("north", p.boundary.north),
        ] {
            let (name, v) = match bc {
                BoundaryCondition::Dirichlet { value } => ("value", value),
                BoundaryCondition::Neumann { flux } => ("flux", flux),
            };
            let key = format!("process.boundary.{side}.{name}");
            finite(&key, v)?;
            magnitude_at_most(
                &key,
                v,
                MAX_MAGNITUDE,
                "the concentration it sets enters squared norms (‖c − ĉ‖₂)",
            )?;
        }
        self.check_current(fresh)
    }

    fn check_current(&self, fresh: &mut LoadedInputs) -> Checked {
        match &self.process.current {
            CurrentSpec::Paper => {}
            CurrentSpec::Uniform { u, v } => {
                for (key, x) in [("process.current.u", *u), ("process.current.v", *v)] {
                    finite(key, x)?;
                    magnitude_at_most(
                        key,
                        x,
                        MAX_CURRENT,
                        "twice the fastest tidal current known (Saltstraumen, 10 m/s)",
                    )?;
                }
            }
            CurrentSpec::GriddedCsv { .. } | CurrentSpec::Netcdf { .. } => {
                if let CurrentSpec::Netcdf {
                    windage: Some(w),
                    wind_file,
                    ..
                } = &self.process.current
                {
                    non_negative("process.current.windage", *w)?;
                    if wind_file.is_none() {
                        return Err(FieldError::new(
                            "process.current.windage",
                            "is given without a `wind_file` to apply it to",
                        ));
                    }
                }
                if self.cached_flow().is_none() {
                    let flow = self.read_flow()?;
                    fresh.flow = Some((self.flow_key(), Arc::new(flow)));
                }
            }
        }
        Ok(())
    }

    pub(super) fn check_sources(&self, fresh: &mut LoadedInputs) -> Checked {
        if self.sources.is_empty() {
            return Err(FieldError::new(
                "sources",
                "at least one source is needed: the observer estimates its leak rate",
            ));
        }
        for (i, s) in self.sources.iter().enumerate() {
            let rate = format!("sources[{i}].leak_rate");
            finite(&rate, s.leak_rate)?;
            magnitude_at_most(
                &rate,
                s.leak_rate,
                MAX_LEAK_RATE,
                "a tonne per second, four orders above the largest spill on record",
            )?;
            let key = format!("sources[{i}].track");
            // The key that moves the source: named when it leaves the domain.
            let moved_by = match &s.track {
                TrackSpec::Paper { scale } => {
                    positive(&format!("{key}.scale"), *scale)?;
                    format!("{key}.scale")
                }
                TrackSpec::Fixed { position, .. } => {
                    finite(&format!("{key}.position"), position[0])?;
                    finite(&format!("{key}.position"), position[1])?;
                    format!("{key}.position")
                }
                TrackSpec::Ais { .. } => {
                    if self.cached_track(i).is_none() {
                        let t = self.read_ais(i)?;
                        fresh.tracks.resize(i + 1, None);
                        fresh.tracks[i] = Some((self.track_key(i), Arc::new(t)));
                    }
                    key.clone()
                }
                TrackSpec::Waypoints { times, points, .. } => {
                    check_waypoints(&key, times, points)?;
                    format!("{key}.points")
                }
            };
            self.check_source_stays_inside(i, fresh, &moved_by)?;
        }
        Ok(())
    }

    /// The source must stay inside the domain for the whole run: sampled every second,
    /// or at [`MAX_SAMPLES`] times for a longer run.
    fn check_source_stays_inside(&self, i: usize, fresh: &LoadedInputs, key: &str) -> Checked {
        let p = &self.process;
        let grid = self.grid();
        let track = match fresh.tracks.get(i).and_then(|t| t.as_ref()) {
            Some((_, t)) => t.clone() as Arc<dyn SourceTrack>,
            None => self.track(i)?,
        };
        let span = p.t_end - p.t_start;
        let n = (span.ceil() as usize).clamp(1, 100 * MAX_SAMPLES);
        for k in 0..=n {
            let t = (p.t_start + span * k as f64 / n as f64).min(p.t_end);
            let x = track.position(t);
            if !(x.iter().all(|v| v.is_finite()) && grid.contains(x)) {
                let [lx, ly] = grid.extent();
                return Err(FieldError::new(
                    key,
                    format!(
                        "the source leaves the domain [0, {lx}]×[0, {ly}] m: at t = {t} s it \
                         is at ({}, {}) m",
                        num((x[0] * 10.0).round() / 10.0),
                        num((x[1] * 10.0).round() / 10.0)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The current the bounds are checked on: analytic, uniform, or the gridded one
    /// read at load time (`None` when it is not at hand).
    fn flow_for_checks(&self, fresh: &LoadedInputs) -> Option<Arc<dyn FlowField>> {
        Some(match &self.process.current {
            CurrentSpec::Paper => Arc::new(PaperFlow),
            CurrentSpec::Uniform { u, v } => Arc::new(UniformFlow { u: *u, v: *v }),
            _ => match fresh.flow.as_ref() {
                Some((_, f)) => f.clone() as Arc<dyn FlowField>,
                None => self.cached_flow()?,
            },
        })
    }

    /// `process.dt` and `observer.dt` against the positivity (CFL) bound of the
    /// `upwind`/`tvd` scheme (`process::advection`), `dt_max = 1 / max_i(k Σ_f (a_f·ν_f)⁺/h
    /// + 4d/h²)`, minimised over the run at about one sample per second (at most 2000).
    pub(super) fn check_cfl(&self, fresh: &LoadedInputs) -> Checked {
        let p = &self.process;
        let Some(k) = p.advection.cfl_factor() else {
            return Ok(());
        };
        let Some(flow) = self.flow_for_checks(fresh) else {
            return Ok(());
        };
        let samples = cfl_samples(p.t_start, p.t_end);
        let (dt_max, at) = cfl_dt_max_over(
            p.advection,
            &self.grid(),
            &*flow,
            p.diffusion,
            (p.t_start, p.t_end),
            samples,
        );
        for (key, dt) in [("process.dt", p.dt), ("observer.dt", self.observer.dt)] {
            if dt > dt_max {
                return Err(FieldError::new(
                    key,
                    format!(
                        "{} s is above the CFL bound of process.advection = \"{}\": \
                         dt ≤ 1/max_i({k}·Σ_faces (a·ν)⁺/h + 4d/h²) = {dt_max:.4} s \
                         (smallest at t = {at:.1} s); above it the scheme is not \
                         positivity preserving",
                        num(dt),
                        p.advection.name()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// For `central` (RK4 in the truth and in the observer's time flow): every
    /// eigenvalue `λ` of `A(t)` lies within `‖A(t)‖_∞` of 0 (Gershgorin), so
    /// `dt·‖A(t)‖_∞ ≤ 2.6` keeps `dt·λ` inside RK4's stability region wherever
    /// `Re λ ≤ 0`. That bounds `process.dt`; `observer.dt` also steps `P₃`'s flow
    /// `A P₃ + P₃ Aᵀ + Q₃`, whose eigenvalues are the sums `λ_i + λ_j`, so it must keep
    /// `2 dt·‖A(t)‖_∞ ≤ 2.6`. Checked over the run at about one sample per second
    /// (fewer on large grids).
    pub(super) fn check_central_step(&self, fresh: &LoadedInputs) -> Checked {
        let p = &self.process;
        if p.advection != Advection::Central {
            return Ok(());
        }
        let Some(flow) = self.flow_for_checks(fresh) else {
            return Ok(());
        };
        // `A(t)` does not depend on the sources.
        let model = ProcessModel {
            grid: self.grid(),
            diffusion: p.diffusion,
            flow,
            sources: Vec::new(),
            boundary: p.boundary,
            scaling: p.source_scaling,
            advection: p.advection,
        };
        let n = model.n_states().max(1);
        let samples = ((p.t_end - p.t_start).ceil() as usize)
            .clamp(1, MAX_SAMPLES)
            .min((2_000_000 / n).max(1));
        let (norm, at) = largest_operator_norm(&model, (p.t_start, p.t_end), samples);
        for (key, dt, k, what) in [
            ("process.dt", p.dt, 1.0, "the truth"),
            ("observer.dt", self.observer.dt, 2.0, "P₃ (34)"),
        ] {
            if k * dt * norm > RK4_HALF_DISC {
                return Err(FieldError::new(
                    key,
                    format!(
                        "{} s is too long for the RK4 step of {what} with the central scheme: \
                         {k}·dt·‖A(t)‖_∞ = {:.3} > {RK4_HALF_DISC} at t = {at:.1} s (‖A‖_∞ = \
                         {norm:.4e} s⁻¹ from diffusion {} m²/s, the current and h = {} m); \
                         above it the step is unstable",
                        num(dt),
                        k * dt * norm,
                        num(p.diffusion),
                        self.grid.h
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// `max_t ‖A(t)‖_∞` (the largest absolute row sum) over `samples + 1` times of `[t0,
/// t1]`, and where it is reached.
fn largest_operator_norm(model: &ProcessModel, (t0, t1): (f64, f64), samples: usize) -> (f64, f64) {
    let mut ops = model.operators(t0);
    let mut best = (0.0, t0);
    for k in 0..=samples {
        let t = t0 + (t1 - t0) * k as f64 / samples as f64;
        model.update(t, &mut ops);
        let norm = (0..model.n_states())
            .map(|i| ops.a.row(i).map(|(_, v)| v.abs()).sum::<f64>())
            .fold(0.0, f64::max);
        // A NaN norm (a current that is not finite somewhere) is the worst case.
        if !(norm <= best.0) {
            best = (norm, t);
        }
    }
    best
}

fn check_waypoints(key: &str, times: &[f64], points: &[[f64; 2]]) -> Checked {
    if times.is_empty() || times.len() != points.len() {
        return Err(FieldError::new(
            key,
            format!(
                "needs as many times as points and at least one ({} times, {} points)",
                times.len(),
                points.len()
            ),
        ));
    }
    for (j, &t) in times.iter().enumerate() {
        finite(&format!("{key}.times[{j}]"), t)?;
    }
    for (j, w) in times.windows(2).enumerate() {
        if !(w[1] > w[0]) {
            return Err(FieldError::new(
                format!("{key}.times[{}]", j + 1),
                format!("times must increase strictly: {} then {}", w[0], w[1]),
            ));
        }
    }
    for (j, pt) in points.iter().enumerate() {
        if !(pt[0].is_finite() && pt[1].is_finite()) {
            return Err(FieldError::new(
                format!("{key}.points[{j}]"),
                "must be finite",
            ));
        }
    }
    Ok(())
}
