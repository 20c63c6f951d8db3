//! Value checks of a parsed scenario, and the construction of the process model from it.
use std::sync::Arc;

use super::{CurrentSpec, Scenario, ScenarioError, TrackSpec};
use crate::grid::Grid;
use crate::process::{
    Axis, BoundaryCondition, FixedSource, FlowField, GriddedFlow, PaperFlow, PaperTrack,
    ProcessModel, SourceTrack, UniformFlow, WaypointTrack,
};

/// Collects the first failed check as an `Invalid` error.
struct Check<'a> {
    file: &'a str,
}

impl Check<'_> {
    fn fail(&self, key: impl Into<String>, reason: impl Into<String>) -> ScenarioError {
        ScenarioError::Invalid {
            file: self.file.into(),
            key: key.into(),
            reason: reason.into(),
        }
    }

    fn finite(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.fail(key, format!("must be a finite number, got {v}")))
        }
    }

    fn positive(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.fail(key, format!("must be positive and finite, got {v}")))
        }
    }

    fn non_negative(&self, key: &str, v: f64) -> Result<(), ScenarioError> {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(self.fail(key, format!("must be non-negative and finite, got {v}")))
        }
    }
}

impl Scenario {
    pub fn grid(&self) -> Grid {
        Grid::new(self.grid.nx, self.grid.ny, self.grid.h)
    }

    /// Validate values and relations (called by the loaders).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.validate_named("scenario")
    }

    pub(crate) fn validate_named(&self, file: &str) -> Result<(), ScenarioError> {
        let c = Check { file };
        if self.grid.nx < 2 || self.grid.ny < 2 {
            return Err(c.fail(
                if self.grid.nx < 2 {
                    "grid.nx"
                } else {
                    "grid.ny"
                },
                format!(
                    "the grid is too small: need at least 2×2 interior nodes, got {}×{}",
                    self.grid.nx, self.grid.ny
                ),
            ));
        }
        if self.grid.nx * self.grid.ny > 40_000 {
            return Err(c.fail(
                "grid.nx",
                "more than 40 000 states: the dense observer would not fit in memory",
            ));
        }
        c.positive("grid.h", self.grid.h)?;
        let p = &self.process;
        c.non_negative("process.diffusion", p.diffusion)?;
        c.finite("process.t_start", p.t_start)?;
        c.finite("process.t_end", p.t_end)?;
        if p.t_start > 0.0 {
            return Err(c.fail(
                "process.t_start",
                format!(
                    "estimation starts at t = 0, so the process must start at or before 0, got {}",
                    p.t_start
                ),
            ));
        }
        if p.t_end <= 0.0 {
            return Err(c.fail(
                "process.t_end",
                format!(
                    "must be after t = 0 (the start of estimation), got {}",
                    p.t_end
                ),
            ));
        }
        c.positive("process.dt", p.dt)?;
        if p.dt > (p.t_end - p.t_start) {
            return Err(c.fail("process.dt", "is longer than the whole run"));
        }
        for (i, &t) in p.snapshot_times.iter().enumerate() {
            if !(t.is_finite() && t >= p.t_start && t <= p.t_end) {
                return Err(c.fail(
                    format!("process.snapshot_times[{i}]"),
                    format!("{t} is outside [{}, {}]", p.t_start, p.t_end),
                ));
            }
        }
        for (side, bc) in [
            ("west", p.boundary.west),
            ("east", p.boundary.east),
            ("south", p.boundary.south),
            ("north", p.boundary.north),
        ] {
            let v = match bc {
                BoundaryCondition::Dirichlet { value } => value,
                BoundaryCondition::Neumann { flux } => flux,
            };
            c.finite(&format!("process.boundary.{side}"), v)?;
        }
        match &p.current {
            CurrentSpec::Paper => {}
            CurrentSpec::Uniform { u, v } => {
                c.finite("process.current.u", *u)?;
                c.finite("process.current.v", *v)?;
            }
            CurrentSpec::GriddedCsv { file } => {
                let path = self.base_dir.join(file);
                read_gridded_csv(&path).map_err(|e| c.fail("process.current.file", e))?;
            }
        }
        if self.sources.is_empty() {
            return Err(c.fail(
                "sources",
                "at least one source is needed: the observer estimates its leak rate",
            ));
        }
        let grid = self.grid();
        for (i, s) in self.sources.iter().enumerate() {
            c.finite(&format!("sources[{i}].leak_rate"), s.leak_rate)?;
            let key = format!("sources[{i}].track");
            match &s.track {
                TrackSpec::Paper { scale } => c.positive(&format!("{key}.scale"), *scale)?,
                TrackSpec::Fixed { position } => {
                    c.finite(&format!("{key}.position"), position[0])?;
                    c.finite(&format!("{key}.position"), position[1])?;
                }
                TrackSpec::Waypoints { times, points } => {
                    if times.is_empty() || times.len() != points.len() {
                        return Err(c.fail(&key, format!("needs as many times as points and at least one ({} times, {} points)", times.len(), points.len())));
                    }
                    for (j, w) in times.windows(2).enumerate() {
                        if !(w[1] > w[0]) {
                            return Err(c.fail(
                                format!("{key}.times[{}]", j + 1),
                                format!("times must increase strictly: {} then {}", w[0], w[1]),
                            ));
                        }
                    }
                    for (j, pt) in points.iter().enumerate() {
                        if !(pt[0].is_finite() && pt[1].is_finite()) {
                            return Err(c.fail(format!("{key}.points[{j}]"), "must be finite"));
                        }
                    }
                }
            }
            // The source must stay inside the domain for the whole run.
            let track = build_track(&s.track);
            let n = ((p.t_end - p.t_start) / 1.0).ceil() as usize;
            for k in 0..=n {
                let t = (p.t_start + k as f64).min(p.t_end);
                let x = track.position(t);
                if !grid.contains(x) {
                    let [lx, ly] = grid.extent();
                    return Err(c.fail(&key, format!("the source leaves the domain [0, {lx}]×[0, {ly}] m: at t = {t} s it is at ({:.1}, {:.1}) m", x[0], x[1])));
                }
            }
        }
        let s = &self.sensing;
        c.non_negative("sensing.noise_std", s.noise_std)?;
        if !(0.0..1.0).contains(&s.dropout) {
            return Err(c.fail(
                "sensing.dropout",
                format!("is a probability in [0, 1), got {}", s.dropout),
            ));
        }
        self.observer
            .validate()
            .map_err(|(k, r)| c.fail(format!("observer.{k}"), r))?;
        self.costmap
            .validate(&grid)
            .map_err(|(k, r)| c.fail(format!("costmap.{k}"), r))?;
        Ok(())
    }

    /// The true process model of this scenario.
    pub fn process_model(&self) -> ProcessModel {
        let flow: Arc<dyn FlowField> = match &self.process.current {
            CurrentSpec::Paper => Arc::new(PaperFlow),
            CurrentSpec::Uniform { u, v } => Arc::new(UniformFlow { u: *u, v: *v }),
            CurrentSpec::GriddedCsv { file } => match read_gridded_csv(&self.base_dir.join(file)) {
                Ok(g) => Arc::new(g),
                // Validated at load time; a file changed since is reported there again.
                Err(_) => Arc::new(UniformFlow { u: 0.0, v: 0.0 }),
            },
        };
        ProcessModel {
            grid: self.grid(),
            diffusion: self.process.diffusion,
            flow,
            sources: self.sources.iter().map(|s| build_track(&s.track)).collect(),
            boundary: self.process.boundary,
            scaling: self.process.source_scaling,
        }
    }

    /// True leak rates `θ` (g s⁻¹).
    pub fn theta(&self) -> Vec<f64> {
        self.sources.iter().map(|s| s.leak_rate).collect()
    }
}

fn build_track(t: &TrackSpec) -> Arc<dyn SourceTrack> {
    match t {
        TrackSpec::Paper { scale } => Arc::new(PaperTrack { scale: *scale }),
        TrackSpec::Fixed { position } => Arc::new(FixedSource {
            position: *position,
        }),
        TrackSpec::Waypoints { times, points } => Arc::new(WaypointTrack {
            times: times.clone(),
            points: points.clone(),
        }),
    }
}

/// Read a regular gridded current from CSV `t,x,y,u,v`. The axes are the sorted
/// distinct values of `t`, `x`, `y`; they must be evenly spaced and every combination
/// present exactly once.
pub fn read_gridded_csv(path: &std::path::Path) -> Result<GriddedFlow, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut lines = text.lines().enumerate();
    let header: Vec<&str> = lines
        .next()
        .map(|(_, h)| h.split(',').map(str::trim).collect())
        .unwrap_or_default();
    let col = |n: &str| {
        header.iter().position(|h| *h == n).ok_or_else(|| {
            format!(
                "{}: header has no column `{n}` (need t,x,y,u,v)",
                path.display()
            )
        })
    };
    let idx = [col("t")?, col("x")?, col("y")?, col("u")?, col("v")?];
    let mut rows = Vec::new();
    for (i, l) in lines {
        if l.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        let mut r = [0.0; 5];
        for (k, &j) in idx.iter().enumerate() {
            r[k] = f
                .get(j)
                .and_then(|s| s.parse::<f64>().ok())
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    format!(
                        "{} line {}: column {} is missing or not a finite number",
                        path.display(),
                        i + 1,
                        ["t", "x", "y", "u", "v"][k]
                    )
                })?;
        }
        rows.push(r);
    }
    let axis = |k: usize, name: &str| -> Result<Axis, String> {
        let mut v: Vec<f64> = rows.iter().map(|r| r[k]).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        if v.len() < 2 {
            return Ok(Axis {
                start: v.first().copied().unwrap_or(0.0),
                step: 1.0,
                len: v.len().max(1),
            });
        }
        let step = (v[v.len() - 1] - v[0]) / (v.len() - 1) as f64;
        for (j, x) in v.iter().enumerate() {
            if (x - (v[0] + j as f64 * step)).abs() > 1e-6 * step.abs().max(1.0) {
                return Err(format!(
                    "{}: the `{name}` axis is not evenly spaced near {name} = {x}",
                    path.display()
                ));
            }
        }
        Ok(Axis {
            start: v[0],
            step,
            len: v.len(),
        })
    };
    let (t, x, y) = (axis(0, "t")?, axis(1, "x")?, axis(2, "y")?);
    let n = t.len * x.len * y.len;
    if rows.len() != n {
        return Err(format!(
            "{}: {} rows, but the axes ({} t × {} y × {} x) need {n}",
            path.display(),
            rows.len(),
            t.len,
            y.len,
            x.len
        ));
    }
    let mut u = vec![f64::NAN; n];
    let mut v = vec![f64::NAN; n];
    let pos = |a: &Axis, s: f64| {
        if a.len > 1 {
            ((s - a.start) / a.step).round() as usize
        } else {
            0
        }
    };
    for r in &rows {
        let o = (pos(&t, r[0]) * y.len + pos(&y, r[2])) * x.len + pos(&x, r[1]);
        if !u[o].is_nan() {
            return Err(format!(
                "{}: (t={}, x={}, y={}) appears twice",
                path.display(),
                r[0],
                r[1],
                r[2]
            ));
        }
        u[o] = r[3];
        v[o] = r[4];
    }
    Ok(GriddedFlow { x, y, t, u, v })
}
