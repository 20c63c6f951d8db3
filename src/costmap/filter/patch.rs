//! One area's predictive filter over the future horizon, on a transport patch.
//!
//! With the window prior (`super::window`) the state at `t` splits into
//! `z(t) ~ N(·, P_z)` and `θ ~ N(·, Σ_θ)`, independent, and the sensor row `w` at the
//! area centre `Q_mn` measures at the future node `τ_j`
//!
//! ```text
//! y_j = w · c(τ_j) = w Φ(τ_j, t) z(t) + (w Ψ_ol(τ_j)) θ + noise,   noise variance 1/ω_j
//! Ψ_ol(τ_j) = Φ(τ_j, t) Ψ_w(t) + Γ(τ_j, t)        (Ψ̇ = A Ψ + B from Ψ_w(t), open loop)
//! ```
//!
//! `Ψ_ol` is one `n × N_θ` propagation per call, shared by every area. The transport
//! of `z`, `w Φ(τ_j, t)`, is the part each area needs for itself; it is computed on the
//! *patch* `𝒫` of states within `filter_radius` cells of the row's nodes, as the
//! transition `Φ_𝒫(τ_j, t)` of `A` restricted to `𝒫` (`ż_𝒫 = A_𝒫𝒫 z_𝒫`: the error
//! flowing in from outside the patch over the horizon is dropped). A patch that holds
//! the whole grid gives `Φ` itself, and the map is then the Gramian map's (up to a
//! constant in `log_det` and the time-stepping of the two engines,
//! `tests/costmap_filter.rs`).
//!
//! The filter's state is `(z_𝒫(t), θ)`, `m + N_θ` numbers, with prior
//! `blkdiag(P_z[𝒫, 𝒫], Σ_θ)`; each row is a rank-one update (Sherman–Morrison)
//! `Σ ← Σ − Σ h hᵀ Σ / (hᵀ Σ h + 1/ω)` and adds `log(1 + ω hᵀ Σ h)` to
//! `log det(I + S Σ Sᵀ)` (the matrix-determinant lemma), so after step `k` the filter
//! holds `tr Σ_θθ` and `log det` of the area's measurements up to `t + k D_t`.
use faer::{Mat, MatRef};

use crate::estimation::Covariance;
use crate::grid::Grid;
use crate::process::Operators;
use crate::sensing::SensorRow;

/// One area's patch, transition and filter.
pub(crate) struct AreaPatch {
    /// Global state of each local node, increasing.
    nodes: Vec<usize>,
    /// `A_𝒫𝒫` as `(local i, local j, index into A.values)` (the pattern is fixed).
    entries: Vec<(usize, usize, usize)>,
    /// The sensor rows as `(local node, weight, global node)`.
    rows: Vec<Vec<(usize, f64, usize)>>,
    /// `Φ_𝒫(τ, t)`, `m × m`.
    phi: Mat<f64>,
    /// The filter's covariance of `(z_𝒫(t), θ)`.
    sigma: Mat<f64>,
    log_det: f64,
    /// `tr Σ_θθ` and `−log det(I + S Σ Sᵀ)` after each step.
    pub tr: Vec<f64>,
    pub ld: Vec<f64>,
}

/// RK4 stage buffers of one thread (`m × m`, resized to the patch).
pub(crate) struct Scratch {
    k: Mat<f64>,
    arg: Mat<f64>,
    acc: Mat<f64>,
    h: Vec<f64>,
    u: Vec<f64>,
}

impl Default for Scratch {
    fn default() -> Self {
        Self {
            k: Mat::zeros(0, 0),
            arg: Mat::zeros(0, 0),
            acc: Mat::zeros(0, 0),
            h: Vec::new(),
            u: Vec::new(),
        }
    }
}

impl AreaPatch {
    /// The patch of `rows` (non-empty sensor rows at the area centre) with `radius`
    /// cells, the pattern of `A` in `ops`, and the prior `blkdiag(P_z[𝒫, 𝒫], Σ_θ)`.
    pub fn new(
        grid: &Grid,
        rows: &[SensorRow],
        radius: usize,
        ops: &Operators,
        p_z: &dyn Covariance,
        sigma_theta: MatRef<'_, f64>,
    ) -> Self {
        let mut centres: Vec<(usize, usize)> = Vec::new();
        for r in rows {
            for (j, _) in r.iter() {
                let node = grid.node_of(j);
                if !centres.contains(&node) {
                    centres.push(node);
                }
            }
        }
        let mut nodes: Vec<usize> = Vec::new();
        for &(cm, cn) in &centres {
            for n in cn.saturating_sub(radius).max(1)..=(cn + radius).min(grid.ny) {
                for m in cm.saturating_sub(radius).max(1)..=(cm + radius).min(grid.nx) {
                    nodes.push(grid.index(m, n));
                }
            }
        }
        nodes.sort_unstable();
        nodes.dedup();
        let local = |g: usize| nodes.binary_search(&g).ok();
        let a = &ops.a;
        let mut entries = Vec::new();
        for (li, &gi) in nodes.iter().enumerate() {
            for k in a.indptr[gi]..a.indptr[gi + 1] {
                if let Some(lj) = local(a.indices[k]) {
                    entries.push((li, lj, k));
                }
            }
        }
        let rows: Vec<Vec<(usize, f64, usize)>> = rows
            .iter()
            .map(|r| {
                r.iter()
                    .map(|(g, w)| (local(g).expect("a row's node is in its patch"), w, g))
                    .collect()
            })
            .collect();
        let m = nodes.len();
        let p = sigma_theta.nrows();
        let mut sigma = Mat::<f64>::zeros(m + p, m + p);
        for (a, &i) in nodes.iter().enumerate() {
            for (b, &j) in nodes.iter().enumerate() {
                sigma[(a, b)] = p_z.entry(i, j);
            }
        }
        for a in 0..p {
            for b in 0..p {
                sigma[(m + a, m + b)] = sigma_theta[(a, b)];
            }
        }
        Self {
            phi: Mat::from_fn(m, m, |i, j| if i == j { 1.0 } else { 0.0 }),
            nodes,
            entries,
            rows,
            sigma,
            log_det: 0.0,
            tr: Vec::new(),
            ld: Vec::new(),
        }
    }

    /// Number of patch states `m`.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// `out = A_𝒫𝒫 x` with the values of `ops`.
    fn rhs(&self, ops: &Operators, x: &Mat<f64>, out: &mut Mat<f64>) {
        let v = &ops.a.values;
        for c in 0..x.ncols() {
            let (xc, oc) = (x.col_as_slice(c), out.col_as_slice_mut(c));
            oc.iter_mut().for_each(|o| *o = 0.0);
            for &(i, j, k) in &self.entries {
                oc[i] += v[k] * xc[j];
            }
        }
    }

    /// One RK4 step of `Φ̇_𝒫 = A_𝒫𝒫 Φ_𝒫` of length `h` with the operators at its start,
    /// middle and end.
    pub fn advance(&mut self, ops: [&Operators; 3], h: f64, s: &mut Scratch) {
        let m = self.len();
        for buf in [&mut s.k, &mut s.arg, &mut s.acc] {
            if buf.nrows() != m || buf.ncols() != m {
                *buf = Mat::zeros(m, m);
            }
        }
        let stages = [
            (ops[0], 0.5, h / 6.0),
            (ops[1], 0.5, h / 3.0),
            (ops[1], 1.0, h / 3.0),
            (ops[2], 0.0, h / 6.0),
        ];
        s.acc.copy_from(&self.phi);
        s.arg.copy_from(&self.phi);
        for (o, next, w) in stages {
            self.rhs(o, &s.arg, &mut s.k);
            for c in 0..m {
                let (kc, ac, pc) = (
                    s.k.col_as_slice(c),
                    s.acc.col_as_slice_mut(c),
                    self.phi.col_as_slice(c),
                );
                for i in 0..m {
                    ac[i] += w * kc[i];
                }
                let gc = s.arg.col_as_slice_mut(c);
                for i in 0..m {
                    gc[i] = pc[i] + next * h * kc[i];
                }
            }
        }
        self.phi.copy_from(&s.acc);
    }

    /// The rows at a future node with weight `omega` (s), `psi_ol = Ψ_ol` there.
    pub fn observe(&mut self, psi_ol: MatRef<'_, f64>, omega: f64, s: &mut Scratch) {
        let m = self.len();
        let p = psi_ol.ncols();
        let d = m + p;
        s.h.resize(d, 0.0);
        s.u.resize(d, 0.0);
        for r in 0..self.rows.len() {
            s.h.iter_mut().for_each(|v| *v = 0.0);
            for &(l, w, g) in &self.rows[r] {
                for c in 0..m {
                    s.h[c] += w * self.phi[(l, c)];
                }
                for c in 0..p {
                    s.h[m + c] += w * psi_ol[(g, c)];
                }
            }
            for a in 0..d {
                s.u[a] = (0..d).map(|b| self.sigma[(a, b)] * s.h[b]).sum();
            }
            let hsh = (0..d).map(|a| s.h[a] * s.u[a]).sum::<f64>().max(0.0);
            self.log_det += (omega * hsh).ln_1p();
            let den = hsh + 1.0 / omega;
            for b in 0..d {
                let ub = s.u[b] / den;
                let col = self.sigma.col_as_slice_mut(b);
                for a in 0..d {
                    col[a] -= s.u[a] * ub;
                }
            }
        }
    }

    /// Record `tr Σ_θθ` and `−log det` at the end of a step.
    pub fn record(&mut self) {
        let m = self.len();
        let p = self.sigma.nrows() - m;
        self.tr
            .push((0..p).map(|c| self.sigma[(m + c, m + c)]).sum());
        self.ld.push(-self.log_det);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::costmap::Transition;
    use crate::estimation::covariance::DenseCovariance;
    use crate::sensing::{sensor_rows, Footprint};
    use faer::linalg::solvers::DenseSolveCore;
    use rand::{Rng, SeedableRng};

    /// A seeded symmetric positive definite `d × d` matrix.
    fn spd(d: usize, rng: &mut rand_chacha::ChaCha8Rng) -> Mat<f64> {
        let a = Mat::<f64>::from_fn(d, d, |_, _| rng.random::<f64>() - 0.5);
        let mut s = &a * a.transpose();
        for i in 0..d {
            s[(i, i)] += 0.5;
        }
        s
    }

    /// A patch holding the whole grid against the batch formulas built directly from
    /// `extended::Transition` (an independent RK4 of `Φ̃`): over one planner step of
    /// two quadrature intervals, with rows `h = [w Φ(τ_j, t), w Ψ_j]`, noise
    /// `R = diag(1/ω_j)`, `K = H Σ Hᵀ`: `log det(I + R⁻¹ K)` and
    /// `tr(Σ_θ − (HΣ)_θᵀ (K + R)⁻¹ (HΣ)_θ)`. Both take one RK4 step of 0.5 s per
    /// interval with the operators at the same times, so they differ by summation
    /// order only: 1e-10 relative.
    #[test]
    fn whole_grid_patch_equals_the_batch_formulas() {
        let s = crate::scenario::Scenario::paper();
        let model = s.process_model();
        let grid = model.grid;
        let (n, p) = (model.n_states(), model.n_theta());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (pz, st) = (spd(n, &mut rng), spd(p, &mut rng));
        let t = 10.0;
        let times = [t, t + 0.5, t + 1.0];
        let omega = [0.25, 0.5, 0.25];
        let psis: Vec<Mat<f64>> = (0..3)
            .map(|_| Mat::from_fn(n, p, |_, _| rng.random::<f64>() - 0.5))
            .collect();
        let mut rows = sensor_rows(&grid, Footprint::FourRow, Some([240.0, 260.0]));
        rows.retain(|r| r.len > 0);
        let ops0 = model.operators(t);
        let cov = DenseCovariance::from_matrix(pz.clone());
        let mut area = AreaPatch::new(&grid, &rows, 8, &ops0, &cov, st.as_ref());
        assert_eq!(area.len(), n, "radius 8 holds the 9 × 9 grid");
        let mut scratch = Scratch::default();
        for j in 0..3 {
            if j > 0 {
                let o = [
                    model.operators(times[j - 1]),
                    model.operators(times[j - 1] + 0.25),
                    model.operators(times[j]),
                ];
                area.advance([&o[0], &o[1], &o[2]], 0.5, &mut scratch);
            }
            area.observe(psis[j].as_ref(), omega[j], &mut scratch);
        }
        area.record();

        let phi = Transition::integrate(&model, t, &times);
        let d = n + p;
        let mut h = Vec::new();
        let mut r_diag = Vec::new();
        for j in 0..3 {
            for row in &rows {
                let mut v = vec![0.0; d];
                for (i, w) in row.iter() {
                    for c in 0..n {
                        v[c] += w * phi.top[j][(i, c)];
                    }
                    for c in 0..p {
                        v[n + c] += w * psis[j][(i, c)];
                    }
                }
                h.push(v);
                r_diag.push(1.0 / omega[j]);
            }
        }
        let m = h.len();
        let hm = Mat::<f64>::from_fn(m, d, |a, b| h[a][b]);
        let mut sigma = Mat::<f64>::zeros(d, d);
        for i in 0..n {
            for j in 0..n {
                sigma[(i, j)] = pz[(i, j)];
            }
        }
        for a in 0..p {
            for b in 0..p {
                sigma[(n + a, n + b)] = st[(a, b)];
            }
        }
        let hs = &hm * &sigma;
        let mut kr = &hs * hm.transpose();
        let mut log_r = 0.0;
        for a in 0..m {
            kr[(a, a)] += r_diag[a];
            log_r += r_diag[a].ln();
        }
        let llt = kr.llt(faer::Side::Lower).unwrap();
        let l = llt.L();
        let log_det: f64 = (0..m).map(|a| 2.0 * l[(a, a)].ln()).sum::<f64>() - log_r;
        let inv = llt.inverse();
        let hs_t = hs.as_ref().submatrix(0, n, m, p).to_owned();
        let post = &st - hs_t.transpose() * &inv * &hs_t;
        let trace: f64 = (0..p).map(|c| post[(c, c)]).sum();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-10 * b.abs().max(1.0);
        assert!(close(-area.ld[0], log_det), "{} vs {log_det}", -area.ld[0]);
        assert!(close(area.tr[0], trace), "{} vs {trace}", area.tr[0]);
    }
}
