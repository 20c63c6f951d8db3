//! A complex gain on the observer's current, estimated with θ
//! (`observer.current_gain_std`, under `kalman`).
//!
//! A forecast current is wrong mostly in its speed and its direction. The observer's
//! current is therefore taken as `a = k · a_f`, the forecast `a_f` times a complex gain
//! `k = k_r + i k_i` (`|k|` a speed factor, `arg k` a turn; `process::GainedFlow`),
//! and `k` is estimated with the leak rates. The transport term of (1) is
//! `−∇·(a c)`, so to first order in a change `δk` of the gain
//!
//! ```text
//! ∂ċ/∂k_r = −∇·(a_f c),      ∂ċ/∂k_i = −∇·((i a_f) c),      i a_f = (−a_f,y, a_f,x)
//! ```
//!
//! and `δk` enters the model as two more constant parameters beside θ, with the columns
//! `B_k = [−∇·(a_f ĉ), −∇·(i a_f ĉ)]`, the derivative of the observer's own transport
//! scheme in `k` at `ĉ`, the estimate at the start of the step. The two-stage filter
//! (`two_stage`) then estimates `(θ, δk)` together: `Ψ` carries two more columns, `Σ_θ`
//! two more rows.
//!
//! After every step the estimated `δk̂` is folded into the current, as an extended
//! Kalman filter relinearises: `k ← k + δk̂`, `ẑ ← ẑ + Ψ_k δk̂`, `δk̂ ← 0`. That leaves
//! `ĉ = ẑ + Ψ θ̂` as it was, keeps the filter's information (it is a shift of the
//! parameter's origin), and from then on the model runs on the corrected current, so the
//! linearisation is always about the current best estimate rather than the forecast.
//!
//! ## Where it has been measured
//! On the 5 km response with a forecast 20 % slow and turned 15°
//! (`scenarios/response_5km_forecast_gain.toml`) it takes the bias out of θ̂
//! (`RESULTS.md`, "Learning the forecast's error"). It is an extended filter: on the
//! 500 m paper box with a precise point sensor (noise 10⁻³ on readings of 0.1–1) it
//! wandered, even on a true forecast (`k_i` to 0.86 in 300 s under a lawnmower), and
//! made θ̂ worse. So it is opt-in. Why it wanders there was not isolated; a likely
//! cause is the linearisation of an extended filter under readings precise enough to
//! swing `k` far in one pass over a slick a few cells long.
use std::sync::Arc;

use super::AdaptiveObserver;
use crate::process::{FlowField, GainedFlow, Operators, ProcessModel};

/// The gain's state: the forecast, the current estimate of `k`, where its two
/// parameters sit among the filter's (after the `n_theta` leak rates), and the
/// workspaces of its columns (sized at the first call, reused after).
pub struct CurrentGain {
    base: Arc<dyn FlowField>,
    k: [f64; 2],
    n_theta: usize,
    /// `A ĉ + g` at `k`, and at `k` plus a step.
    f0: Vec<f64>,
    f1: Vec<f64>,
    /// The operators at `k` plus a step.
    work: Option<Operators>,
}

impl CurrentGain {
    /// `k = 1` on the forecast `base`, the gain's parameters after `n_theta` leak rates.
    pub fn new(base: Arc<dyn FlowField>, n_theta: usize) -> Self {
        Self {
            base,
            k: [1.0, 0.0],
            n_theta,
            f0: Vec::new(),
            f1: Vec::new(),
            work: None,
        }
    }

    /// The estimate `[k_r, k_i]`, dimensionless.
    pub fn k(&self) -> [f64; 2] {
        self.k
    }

    /// The observer's current, `k · a_f`.
    pub fn flow(&self) -> Arc<dyn FlowField> {
        Arc::new(GainedFlow {
            base: self.base.clone(),
            k: self.k,
        })
    }

    /// `B_k` (module docs) at `ops.t` for the estimate `c_hat` into columns `n_theta`
    /// and `n_theta + 1` of `ops.b` (`n × (n_theta + 2)`), in the unit of `c` per s.
    /// `model` is the observer's, on the current `k · a_f`, and `ops` its operators at
    /// that time (with the limiter frozen at `ĉ` under `tvd`). The derivative is taken
    /// of the model's own scheme, by a forward difference in `k` of relative step 1e-7:
    /// exact for the linear schemes up to round-off (`A` is linear in the velocity),
    /// and for `tvd` wherever no face's upwind side flips within the step.
    #[track_caller]
    pub fn columns(&mut self, model: &mut ProcessModel, c_hat: &[f64], ops: &mut Operators) {
        let n = model.n_states();
        assert_eq!(
            c_hat.len(),
            n,
            "ĉ has {} entries for {n} states",
            c_hat.len()
        );
        assert_eq!(
            ops.b.nrows(),
            n,
            "B has {} rows for {n} states",
            ops.b.nrows()
        );
        assert_eq!(
            ops.b.ncols(),
            self.n_theta + 2,
            "B has {} columns for {} leak rates and the gain",
            ops.b.ncols(),
            self.n_theta
        );
        let t = ops.t;
        self.f0.resize(n, 0.0);
        self.f1.resize(n, 0.0);
        ops.a.mul_vec(c_hat, &mut self.f0);
        let work = self.work.get_or_insert_with(|| ops.clone());
        let eps = 1e-7 * self.k[0].hypot(self.k[1]).max(1.0);
        for d in 0..2 {
            let mut k = self.k;
            k[d] += eps;
            model.flow = Arc::new(GainedFlow {
                base: self.base.clone(),
                k,
            });
            model.update(t, work);
            model.freeze_limiter(work, c_hat);
            work.a.mul_vec(c_hat, &mut self.f1);
            for i in 0..n {
                let df = (self.f1[i] + work.g[i]) - (self.f0[i] + ops.g[i]);
                ops.b[(i, self.n_theta + d)] = df / eps;
            }
        }
        model.flow = self.flow();
    }

    /// Fold the observer's `δk̂` into `k` (module docs); whether `k` changed.
    pub fn fold(&mut self, obs: &mut AdaptiveObserver) -> bool {
        let p = self.n_theta;
        let dk = [obs.theta_hat[p], obs.theta_hat[p + 1]];
        if dk == [0.0, 0.0] {
            return false;
        }
        for (i, z) in obs.z_hat.iter_mut().enumerate() {
            *z += obs.psi[(i, p)] * dk[0] + obs.psi[(i, p + 1)] * dk[1];
        }
        obs.theta_hat[p] = 0.0;
        obs.theta_hat[p + 1] = 0.0;
        if let Some(f) = obs.theta_filter.as_mut() {
            let mut shift = vec![0.0; p + 2];
            shift[p..].copy_from_slice(&dk);
            f.recentre(&shift);
        }
        self.k[0] += dk[0];
        self.k[1] += dk[1];
        true
    }
}
