//! The open-loop sensitivity `Ψ̇ = A Ψ + B` of `c` to the leak rates (20) with
//! `K = 0`: the oil a unit leak rate of each source puts on the water under the model
//! alone. Shared by the cost map's window (`costmap::filter`) and the observer's
//! start from a known leak start (`simulation::Assimilator`).
use faer::Mat;

use super::{Operators, ProcessModel};

/// One RK4 step of `Ψ̇ = A Ψ + B` (every column of `Ψ` is a leak rate's) of length `h`
/// with the operators at its start, middle and end; `ws` holds three `n × N_θ` buffers.
pub fn rk4_psi(ops: [&Operators; 3], psi: &mut Mat<f64>, h: f64, ws: &mut [Mat<f64>; 3]) {
    let (n, p) = (psi.nrows(), psi.ncols());
    for w in ws.iter_mut() {
        if w.nrows() != n || w.ncols() != p {
            *w = Mat::zeros(n, p);
        }
    }
    let [k, arg, acc] = ws;
    acc.copy_from(&*psi);
    arg.copy_from(&*psi);
    let stages = [
        (ops[0], 0.5, h / 6.0),
        (ops[1], 0.5, h / 3.0),
        (ops[1], 1.0, h / 3.0),
        (ops[2], 0.0, h / 6.0),
    ];
    for (o, next, w) in stages {
        for c in 0..p {
            let (xc, kc) = (arg.col_as_slice(c), k.col_as_slice_mut(c));
            o.a.mul_vec(xc, kc);
            for (ki, bi) in kc.iter_mut().zip(o.b.col_as_slice(c)) {
                *ki += bi;
            }
        }
        for c in 0..p {
            let (kc, pc) = (k.col_as_slice(c), psi.col_as_slice(c));
            for (ai, ki) in acc.col_as_slice_mut(c).iter_mut().zip(kc) {
                *ai += w * ki;
            }
            for ((gi, pi), ki) in arg.col_as_slice_mut(c).iter_mut().zip(pc).zip(kc) {
                *gi = pi + next * h * ki;
            }
        }
    }
    psi.copy_from(&*acc);
}

/// `Ψ(0)` of the leaks that began at `t_leak < 0`: `Ψ̇ = A Ψ + B` from `Ψ(t_leak) = 0`
/// to `t = 0`, in RK4 steps of at most `dt` s, on the model's operators (for `tvd`
/// its upwind part, the limiter's flux at a field not yet known: `process::advection`).
/// Zero columns for `t_leak ≥ 0`.
pub fn open_loop_psi(model: &ProcessModel, t_leak: f64, dt: f64) -> Mat<f64> {
    let (n, p) = (model.n_states(), model.n_theta());
    let mut psi = Mat::zeros(n, p);
    if !(t_leak < 0.0) {
        return psi;
    }
    let steps = (-t_leak / dt).ceil().max(1.0) as usize;
    let h = -t_leak / steps as f64;
    let mut ops = [
        model.operators(t_leak),
        model.operators(t_leak),
        model.operators(t_leak),
    ];
    let mut ws = [Mat::zeros(n, p), Mat::zeros(n, p), Mat::zeros(n, p)];
    for k in 0..steps {
        let t = t_leak + k as f64 * h;
        if k > 0 {
            ops.swap(0, 2);
        } else {
            model.update(t, &mut ops[0]);
        }
        model.update(t + 0.5 * h, &mut ops[1]);
        model.update(t + h, &mut ops[2]);
        rk4_psi([&ops[0], &ops[1], &ops[2]], &mut psi, h, &mut ws);
    }
    psi
}
