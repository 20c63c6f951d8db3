//! The dense reference `P₃` (`n × n`): exactly the arithmetic the observer has always
//! used, moved behind [`Covariance`].
use faer::{Mat, MatMut, MatRef, Side};

use super::Covariance;
use crate::process::Operators;
use crate::sensing::SensorRow;

#[derive(Clone)]
pub struct DenseCovariance {
    pub p: Mat<f64>,
    // RK4 stages and the stage argument.
    kp: [Mat<f64>; 4],
    p_arg: Mat<f64>,
    ap: Mat<f64>,
}

impl DenseCovariance {
    /// The given symmetric positive definite `p` (`n × n`).
    #[track_caller]
    pub fn from_matrix(p: Mat<f64>) -> Self {
        let n = p.nrows();
        assert_eq!(p.ncols(), n, "P₃ is {n}×{}, not square", p.ncols());
        let mut c = Self::new(n, 0.0);
        c.p = p;
        c
    }

    /// `P₃(0) = p0 I`.
    pub fn new(n: usize, p0: f64) -> Self {
        let mut p = Mat::zeros(n, n);
        for i in 0..n {
            p[(i, i)] = p0;
        }
        Self {
            p,
            kp: std::array::from_fn(|_| Mat::zeros(n, n)),
            p_arg: Mat::zeros(n, n),
            ap: Mat::zeros(n, n),
        }
    }
}

impl Covariance for DenseCovariance {
    fn n(&self) -> usize {
        self.p.nrows()
    }

    fn predict(&mut self, ops: [&Operators; 3], q: f64, h: f64) {
        let n = self.n();
        let stage_ops = [ops[0], ops[1], ops[1], ops[2]];
        let coef = [0.0, 0.5, 0.5, 1.0];
        for s in 0..4 {
            let o = stage_ops[s];
            for j in 0..n {
                for i in 0..n {
                    self.p_arg[(i, j)] = self.p[(i, j)]
                        + if s == 0 {
                            0.0
                        } else {
                            coef[s] * h * self.kp[s - 1][(i, j)]
                        };
                }
            }
            // k_P = A P + (A P)ᵀ + Q
            o.a.mul_mat(self.p_arg.as_ref(), self.ap.as_mut());
            for j in 0..n {
                for i in 0..n {
                    self.kp[s][(i, j)] = self.ap[(i, j)] + self.ap[(j, i)];
                }
                self.kp[s][(j, j)] += q;
            }
        }
        let w = [h / 6.0, h / 3.0, h / 3.0, h / 6.0];
        for (s, ws) in w.iter().enumerate() {
            for j in 0..n {
                for i in 0..n {
                    self.p[(i, j)] += ws * self.kp[s][(i, j)];
                }
            }
        }
        symmetrize(&mut self.p);
    }

    fn times_ct(&self, rows: &[SensorRow], mut pct: MatMut<'_, f64>) {
        let n = self.n();
        for (k, r) in rows.iter().enumerate() {
            for i in 0..n {
                pct[(i, k)] = r.iter().map(|(j, w)| w * self.p[(i, j)]).sum();
            }
        }
    }

    fn downdate(&mut self, k: MatRef<'_, f64>, pct: MatRef<'_, f64>, _rows: &[SensorRow]) {
        faer::linalg::matmul::matmul(
            self.p.as_mut(),
            faer::Accum::Add,
            k,
            pct.transpose(),
            -1.0,
            faer::Par::Seq,
        );
        symmetrize(&mut self.p);
    }

    fn entry(&self, i: usize, j: usize) -> f64 {
        self.p[(i, j)]
    }

    fn diagonal(&self, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.p[(i, i)];
        }
    }

    fn inflate(&mut self, nodes: &[usize], delta: f64) {
        for &i in nodes {
            self.p[(i, i)] += delta;
        }
    }

    fn check(&self) -> Result<f64, f64> {
        let lmin = self
            .p
            .self_adjoint_eigenvalues(Side::Lower)
            .ok()
            .and_then(|ev| ev.first().copied())
            .unwrap_or(f64::NAN);
        if lmin > 0.0 {
            Ok(lmin)
        } else {
            Err(lmin)
        }
    }

    fn dense(&self) -> Option<&Mat<f64>> {
        Some(&self.p)
    }

    fn to_dense(&self) -> Mat<f64> {
        self.p.clone()
    }

    fn label(&self) -> String {
        "dense".into()
    }

    fn clone_box(&self) -> Box<dyn Covariance> {
        Box::new(self.clone())
    }
}

fn symmetrize(p: &mut Mat<f64>) {
    let n = p.nrows();
    for j in 0..n {
        for i in (j + 1)..n {
            let v = 0.5 * (p[(i, j)] + p[(j, i)]);
            p[(i, j)] = v;
            p[(j, i)] = v;
        }
    }
}
