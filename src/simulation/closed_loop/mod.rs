//! The closed loop of the paper's Fig. 1 on one timeline (Section IV, `PAPER-SCENARIO.md`
//! §7): the true process from `t_start` (−30 s), then from `t = 0` the UAVs under the
//! tracking controller, the measurements, the estimation loop ([`Assimilator`]), and
//! every `D_t` the strategy's replan. The process and the observer share one step
//! `observer.dt` (and operators `A`, `B`, `g` at `t`, `t + dt/2`, `t + dt`, each its
//! own); the UAVs are integrated with RK4 at the same step; the planner runs on its own
//! period `D_t`. With `process.advection = "tvd"` the truth applies the limited operator
//! at its own stage states and the observer gets `A_tvd(t; ĉ)`, frozen at its estimate
//! `ĉ(t)` (`process::advection`); for `central` and `upwind` both share one linear
//! `A(t)`.
//!
//! This file is the driver: truth ([`Truth`]), fleet ([`Fleet`]), sensor ([`Sensor`]),
//! the estimation loop and the records ([`Recorder`], in [`recorder`]); none of them
//! knows the others.
mod recorder;

use recorder::Recorder;
use std::sync::Arc;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::assimilator::{Assimilator, Readings};
use super::observe::Observe;
use super::record::{RunInfo, RunSummary};
use super::strategy::{Motion, Strategy, StrategyError};
use crate::estimation::ObserverError;
use crate::grid::Grid;
use crate::process::{spin_up, Operators, ProcessModel, ProcessStepper};
use crate::scenario::Scenario;
use crate::sensing::{Footprint, MeasurementMatrix};
use crate::vehicle::{step_rk4, Reference, UavParams, UavState};

#[derive(Debug, thiserror::Error)]
pub enum SimulationError {
    #[error(transparent)]
    Strategy(#[from] StrategyError),
    #[error("{strategy}: {source}")]
    Observer {
        strategy: String,
        source: ObserverError,
    },
    #[error("{strategy}: the true process became non-finite at t = {t} s")]
    Process { strategy: String, t: f64 },
    #[error("{strategy}: the state of UAV {uav} became non-finite at t = {t} s (vehicle dynamics (11)–(17))")]
    Vehicle {
        strategy: String,
        uav: usize,
        t: f64,
    },
}

/// Per-run options beyond the scenario.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Added to every seed of the run (noise, dropout, random costs): a sweep's seed.
    pub seed_offset: u64,
}

/// Run one strategy on a scenario.
pub fn run(
    s: &Scenario,
    strategy: &mut dyn Strategy,
    opts: &RunOptions,
    observers: &mut [&mut dyn Observe],
) -> Result<RunSummary, SimulationError> {
    let wall = Instant::now();
    let name = strategy.name().to_string();
    let mut truth = Truth::new(s);
    let mut fleet = Fleet::new(s, strategy)?;
    let mut sensor = Sensor::new(s, truth.model.grid, opts);
    let rows = fleet.q.len() * sensor.footprint.rows_per_sensor();
    let observer_model = match s.observer.forecast {
        Some(_) => s.observer_model(),
        None => truth.model.clone(),
    };
    let mut asm = Assimilator::new(s, observer_model, rows);
    asm.start(sensor.measure(&fleet.q, &fleet.v, &truth.c));
    let mut rec = Recorder::new(s, &truth, &fleet);
    let info = RunInfo {
        strategy: name.clone(),
        n_uavs: fleet.q.len(),
        n_theta: truth.theta.len(),
        t_end: s.process.t_end,
        scenario_toml: s.to_toml(),
    };
    for o in observers.iter_mut() {
        o.observe_init(&info);
    }
    let dt = s.observer.dt;
    let every = |x: f64| ((x / dt).round() as usize).max(1);
    let (tick_every, quad_every) = (every(s.costmap.dt_plan), every(s.costmap.quadrature_dt));
    rec.emit(0, 0.0, &asm, &truth, &fleet, observers);
    for k in 0..rec.steps {
        let t = k as f64 * dt;
        if k % quad_every == 0 {
            let (grid, fp) = (&truth.model.grid, sensor.footprint);
            let cm = MeasurementMatrix::moving(grid, fp, &fleet.q, Some(&fleet.v), None);
            asm.push_past(t, cm);
        }
        if k % tick_every == 0 {
            asm.push_prior(t);
            if matches!(fleet.motion, Motion::Tracking) {
                let refs_now = fleet.refs.clone();
                let ctx = asm.plan_context(t, &fleet.uavs, &refs_now);
                if let Some(ev) = strategy.replan(&ctx, &mut fleet.refs) {
                    rec.plan(t, &ev, observers);
                }
            }
        }
        truth.step(t, dt).map_err(|t| SimulationError::Process {
            strategy: name.clone(),
            t,
        })?;
        fleet
            .step(t, dt, &mut rec.summary)
            .map_err(|(uav, t)| SimulationError::Vehicle {
                strategy: name.clone(),
                uav,
                t,
            })?;
        asm.step(sensor.measure(&fleet.q, &fleet.v, &truth.c))
            .map_err(|source| SimulationError::Observer {
                strategy: name.clone(),
                source,
            })?;
        rec.after_step(k, &asm, &truth, &mut fleet, observers);
    }
    let mut summary = rec.finish(&asm, &truth.theta);
    summary.wall_seconds = wall.elapsed().as_secs_f64();
    for o in observers.iter_mut() {
        o.observe_final(&summary);
    }
    Ok(summary)
}

/// The true process (1)–(5): its model, state, leak rates, operators and stepper.
struct Truth {
    model: ProcessModel,
    theta: Vec<f64>,
    c: Vec<f64>,
    ops: [Operators; 3],
    stepper: ProcessStepper,
}

impl Truth {
    /// The process alone from `t_start` until estimation starts at `t = 0`.
    fn new(s: &Scenario) -> Self {
        let model = s.process_model();
        let theta = s.theta();
        let c = spin_up(&model, &theta, s.process.t_start, s.process.dt);
        let o = model.operators(0.0);
        Self {
            stepper: ProcessStepper::new(&model),
            ops: [o.clone(), o.clone(), o],
            model,
            theta,
            c,
        }
    }

    /// Advance over `[t, t + dt]`; `Err(t + dt)` when `c` became non-finite.
    fn step(&mut self, t: f64, dt: f64) -> Result<(), f64> {
        let [o0, om, o1] = &mut self.ops;
        self.model.update(t + 0.5 * dt, om);
        self.model.update(t + dt, o1);
        self.stepper
            .step(&self.model, [o0, om, o1], &mut self.c, &self.theta, dt);
        self.ops.swap(0, 2);
        if self.c.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(t + dt)
        }
    }
}

/// The sensors: fixed or on UAVs under the tracking controller (15).
struct Fleet {
    motion: Motion,
    uavs: Vec<UavState>,
    params: Vec<UavParams>,
    refs: Vec<Arc<dyn Reference>>,
    /// Sensor positions now (m).
    q: Vec<[f64; 2]>,
    /// Sensor velocities now, `ṙ_i` (m s⁻¹; zero for fixed sensors): a swath reads
    /// across them.
    v: Vec<[f64; 2]>,
    /// Whether a force or speed limit bound since the last record.
    limit_hit: bool,
}

impl Fleet {
    fn new(s: &Scenario, strategy: &mut dyn Strategy) -> Result<Self, StrategyError> {
        let motion = strategy.motion();
        let uavs: Vec<UavState> = s
            .uavs
            .iter()
            .map(|u| UavState { q: u.q0, r: u.r0 })
            .collect();
        let params = s
            .uavs
            .iter()
            .map(|u| u.params.clone().unwrap_or_else(|| s.vehicle.clone()))
            .collect();
        let refs = match motion {
            Motion::Fixed(_) => Vec::new(),
            Motion::Tracking => strategy.initial_references(&uavs)?,
        };
        let mut f = Self {
            motion,
            uavs,
            params,
            refs,
            q: Vec::new(),
            v: Vec::new(),
            limit_hit: false,
        };
        match &f.motion {
            Motion::Fixed(p) => {
                f.q = p.clone();
                f.v = vec![[0.0; 2]; p.len()];
            }
            Motion::Tracking => f.refresh(),
        }
        Ok(f)
    }

    /// `q` and `v` from the UAVs' states, in place (fixed sensors keep theirs).
    fn refresh(&mut self) {
        if matches!(self.motion, Motion::Tracking) {
            self.q.clear();
            self.q.extend(self.uavs.iter().map(|u| u.q));
            self.v.clear();
            self.v.extend(self.uavs.iter().map(|u| u.r));
        }
    }

    /// The references' positions at `t` (the sensor positions without references).
    fn references_at(&self, t: f64) -> Vec<[f64; 2]> {
        if self.refs.is_empty() {
            self.q.clone()
        } else {
            self.refs.iter().map(|r| r.eval(t).q).collect()
        }
    }

    /// The UAVs over `[t, t + dt]` (RK4, (11)–(17)); `Err((uav, t + dt))` when a
    /// state became non-finite.
    fn step(&mut self, t: f64, dt: f64, summary: &mut RunSummary) -> Result<(), (usize, f64)> {
        if !matches!(self.motion, Motion::Tracking) {
            return Ok(());
        }
        let mut hit = false;
        for (i, u) in self.uavs.iter_mut().enumerate() {
            let (next, lim) = step_rk4(&self.params[i], u, &*self.refs[i], t, dt);
            if !(next.q.iter().chain(&next.r).all(|v| v.is_finite())) {
                return Err((i + 1, t + dt));
            }
            *u = next;
            hit |= lim.any();
        }
        if hit {
            summary.limit_steps += 1;
        }
        self.limit_hit |= hit;
        self.refresh();
        Ok(())
    }
}

/// The measurements (7)–(9): dropout and additive noise from the scenario's seed.
struct Sensor<'a> {
    s: &'a Scenario,
    grid: Grid,
    /// What one sample reads (`sensing.model`), fixed for the run.
    footprint: Footprint,
    rng: ChaCha8Rng,
}

impl<'a> Sensor<'a> {
    fn new(s: &'a Scenario, grid: Grid, opts: &RunOptions) -> Self {
        let seed = s
            .sensing
            .seed
            .wrapping_add(opts.seed_offset.wrapping_mul(0x9E37_79B9));
        Self {
            s,
            grid,
            footprint: s.sensing.footprint(),
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// `C(q)` (a zero row for a dropped sample) and `y = C(q) c + noise`.
    fn measure(&mut self, q: &[[f64; 2]], v: &[[f64; 2]], c: &[f64]) -> Readings {
        let sen = &self.s.sensing;
        let rng = &mut self.rng;
        let active: Vec<bool> = (0..q.len())
            .map(|_| !(sen.dropout > 0.0 && rng.random::<f64>() < sen.dropout))
            .collect();
        let cm = MeasurementMatrix::moving(&self.grid, self.footprint, q, Some(v), Some(&active));
        let mut y = vec![0.0; cm.nrows()];
        cm.apply(c, &mut y);
        if sen.noise_std > 0.0 || sen.noise_relative > 0.0 {
            for (yi, r) in y.iter_mut().zip(&cm.rows) {
                if r.len > 0 {
                    let e: f64 = rng.sample(StandardNormal);
                    let mut noise = sen.noise_std * e;
                    if sen.noise_relative > 0.0 {
                        let e2: f64 = rng.sample(StandardNormal);
                        noise += sen.noise_relative * *yi * e2;
                    }
                    *yi += noise;
                }
            }
        }
        (cm, y)
    }
}
