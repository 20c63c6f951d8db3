//! A localized `P₃`: the covariance kept within a box of `L` nodes of the diagonal.
//!
//! Entry `P[i, j]` is stored when nodes `i = (m, n)` and `j = (m', n')` are within
//! Chebyshev distance `L`, `max(|m − m'|, |n − n'|) ≤ L`, and is zero otherwise. Row
//! `i` holds the `(2L + 1)²` offsets `(dx, dy) ∈ [−L, L]²` (offsets that leave the grid
//! stay zero), so memory is `n (2L + 1)²` numbers.
//!
//! # Why localized, not low-rank
//! With `Q₃ = q I` (Table III: `q = 1`) the covariance is *not* low-rank: (34) adds
//! `q I` every second, so every eigenvalue of `P₃` stays of order `q / (2 |λ(A)|)` or
//! more and a rank-`r` factor would have to throw away the white part of the noise
//! that the observer's gain relies on. What `P₃` *is* is local: `A(t)` couples only
//! neighbouring nodes (the five-point stencil of (5)), so `P₃(t) = Φ P₃(0) Φᵀ +
//! ∫ Φ Q₃ Φᵀ ds` pairs nodes through the overlap of their Green's functions, which
//! spread by diffusion and the scheme's smear and move together with the current; the
//! measurement update `− P Cᵀ S⁻¹ C P` acts only within `L` of the sensed nodes. The
//! correlation between two nodes therefore decays with their distance, and keeping
//! the box of radius `L` keeps the whole diagonal (the white part) exactly in
//! structure and drops only the weak long-range entries. A radius that covers the
//! grid, `L ≥ max(N_x, N_y) − 1`, stores every entry and is the dense reference up to
//! summation order (`tests/covariance.rs`).
//!
//! # The operations, restricted to the box
//! - **Time flow** `Ṗ = A P + P Aᵀ + q I`: `(A P)[i, j] = Σ_k A[i, k] P[k, j]` over the
//!   stencil of row `i`, with `P[k, j]` read where it is stored (`k` is a neighbour of
//!   `i`, so only the ring at distance `L + 1` is missing: the truncation). Then
//!   `k_P[i, j] = (A P)[i, j] + (A P)[j, i]`, exactly symmetric. RK4 as in the dense
//!   reference. Cost `O(nnz(A) (2L + 1)²)` per stage.
//! - **Gain factor** `P Cᵀ`: a sensor row touches at most four nodes, so column `k` of
//!   `P Cᵀ` is non-zero only within `L` of them: `O(m (2L + 1)²)`.
//! - **Update** `P ← P − K (P Cᵀ)ᵀ` on the stored entries of the nodes within `L` of a
//!   sensed node (elsewhere `K` is exactly zero), then symmetrised.
//!
//! No taper is applied. A Gaspari–Cohn Schur product suits a *sampled* covariance
//! (an ensemble); applied to a *propagated* one at every 0.1 s step it multiplies each
//! correlation by `ρ < 1` every step, and they die out. The box cut-off keeps every
//! stored entry as the flow makes it.
//!
//! The eigenvalue check of the dense reference costs `O(n³)`; here [`Covariance::check`]
//! checks that the diagonal (each node's variance) stays positive and finite.
use faer::{Mat, MatMut, MatRef};
use rayon::prelude::*;

use super::Covariance;
use crate::grid::Grid;
use crate::process::Operators;
use crate::sensing::SensorRow;
use crate::sparse::Csr;

#[derive(Clone)]
pub struct LocalizedCovariance {
    nx: usize,
    ny: usize,
    /// Radius `L` in nodes (Chebyshev distance).
    radius: usize,
    /// `P[i, i + o]` at `data[i r + o]`, `r = (2L + 1)²`, `o = (dy + L)(2L + 1) + dx + L`.
    data: Vec<f64>,
    // RK4 stages and workspace.
    kp: [Vec<f64>; 4],
    p_arg: Vec<f64>,
    ap: Vec<f64>,
    // Nodes within L of a sensed node, and a mark per node.
    support: Vec<usize>,
    marked: Vec<bool>,
}

impl LocalizedCovariance {
    /// `P₃(0) = p0 I` on `grid`, radius `radius` (at least 1, at most what the grid
    /// can use: `max(N_x, N_y) − 1`).
    pub fn new(grid: &Grid, radius: usize, p0: f64) -> Self {
        let (nx, ny) = (grid.nx, grid.ny);
        let radius = Self::radius_on(grid, radius);
        let r = (2 * radius + 1).pow(2);
        let n = nx * ny;
        let mut data = vec![0.0; n * r];
        let centre = r / 2;
        for i in 0..n {
            data[i * r + centre] = p0;
        }
        Self {
            nx,
            ny,
            radius,
            data,
            kp: std::array::from_fn(|_| vec![0.0; n * r]),
            p_arg: vec![0.0; n * r],
            ap: vec![0.0; n * r],
            support: Vec::new(),
            marked: vec![false; n],
        }
    }

    /// The radius `L` that [`Self::new`] uses for `radius` on `grid`: at least 1, at
    /// most `max(N_x, N_y) − 1` (which already stores every pair).
    pub fn radius_on(grid: &Grid, radius: usize) -> usize {
        radius
            .max(1)
            .min(grid.nx.max(grid.ny).saturating_sub(1).max(1))
    }

    /// The radius `L` in use.
    pub fn radius(&self) -> usize {
        self.radius
    }

    fn width(&self) -> usize {
        2 * self.radius + 1
    }

    fn per_row(&self) -> usize {
        self.width().pow(2)
    }

    /// The stored `P[i, j]`, zero outside the box.
    fn stored(&self, i: usize, j: usize) -> f64 {
        match self.offset(i, j) {
            Some(o) => self.data[i * self.per_row() + o],
            None => 0.0,
        }
    }

    /// Offset index of `j` in row `i`, if within the box.
    fn offset(&self, i: usize, j: usize) -> Option<usize> {
        let l = self.radius as isize;
        let dx = (j % self.nx) as isize - (i % self.nx) as isize;
        let dy = (j / self.nx) as isize - (i / self.nx) as isize;
        (dx.abs() <= l && dy.abs() <= l).then(|| ((dy + l) * (2 * l + 1) + dx + l) as usize)
    }

    /// The offsets of row `i` that stay on the grid: `(dy range, dx range)` in
    /// `[−L, L]`.
    fn ranges(
        &self,
        i: usize,
    ) -> (
        std::ops::RangeInclusive<isize>,
        std::ops::RangeInclusive<isize>,
    ) {
        ranges(self.nx, self.ny, self.radius, i)
    }
}

fn ranges(
    nx: usize,
    ny: usize,
    radius: usize,
    i: usize,
) -> (
    std::ops::RangeInclusive<isize>,
    std::ops::RangeInclusive<isize>,
) {
    let l = radius as isize;
    let (ix, iy) = ((i % nx) as isize, (i / nx) as isize);
    let dy = (-l).max(-iy)..=l.min(ny as isize - 1 - iy);
    let dx = (-l).max(-ix)..=l.min(nx as isize - 1 - ix);
    (dy, dx)
}

/// `out = (A P)` on the box, rows in parallel (each row written by one task: the same
/// bits for any thread count).
fn ap_into(a: &Csr, p: &[f64], out: &mut [f64], nx: usize, ny: usize, radius: usize) {
    let l = radius as isize;
    let w = 2 * l + 1;
    let r = (w * w) as usize;
    out.par_chunks_mut(r).enumerate().for_each(|(i, row)| {
        row.fill(0.0);
        let (ix, iy) = ((i % nx) as isize, (i / nx) as isize);
        let (dys, dxs) = ranges(nx, ny, radius, i);
        for (k, aik) in a.row(i) {
            let (sx, sy) = (ix - (k % nx) as isize, iy - (k / nx) as isize);
            let pk = &p[k * r..(k + 1) * r];
            // P[k, j] with j − k = (dx + sx, dy + sy) inside [−L, L]².
            let dy_lo = *dys.start().max(&(-l - sy));
            let dy_hi = *dys.end().min(&(l - sy));
            let dx_lo = *dxs.start().max(&(-l - sx));
            let dx_hi = *dxs.end().min(&(l - sx));
            for dy in dy_lo..=dy_hi {
                let orow = ((dy + l) * w + l) as usize;
                let krow = ((dy + sy + l) * w + sx + l) as usize;
                for dx in dx_lo..=dx_hi {
                    row[(orow as isize + dx) as usize] += aik * pk[(krow as isize + dx) as usize];
                }
            }
        }
    });
}

impl Covariance for LocalizedCovariance {
    fn n(&self) -> usize {
        self.nx * self.ny
    }

    fn predict(&mut self, ops: [&Operators; 3], q: f64, h: f64) {
        let (nx, ny, radius) = (self.nx, self.ny, self.radius);
        let r = self.per_row();
        let w = self.width() as isize;
        let l = radius as isize;
        let centre = r / 2;
        let len = self.data.len();
        for buf in self.kp.iter_mut().chain([&mut self.p_arg, &mut self.ap]) {
            if buf.len() != len {
                *buf = vec![0.0; len];
            }
        }
        let stage_ops = [ops[0], ops[1], ops[1], ops[2]];
        let coef = [0.0, 0.5, 0.5, 1.0];
        for s in 0..4 {
            if s == 0 {
                self.p_arg.copy_from_slice(&self.data);
            } else {
                let c = coef[s] * h;
                let prev = &self.kp[s - 1];
                self.p_arg
                    .par_iter_mut()
                    .zip(&self.data)
                    .zip(prev)
                    .for_each(|((a, p), k)| *a = p + c * k);
            }
            ap_into(&stage_ops[s].a, &self.p_arg, &mut self.ap, nx, ny, radius);
            let ap = &self.ap;
            self.kp[s]
                .par_chunks_mut(r)
                .enumerate()
                .for_each(|(i, row)| {
                    row.fill(0.0);
                    let (dys, dxs) = ranges(nx, ny, radius, i);
                    for dy in dys {
                        for dx in dxs.clone() {
                            let o = ((dy + l) * w + dx + l) as usize;
                            let j = (i as isize + dy * nx as isize + dx) as usize;
                            row[o] = ap[i * r + o] + ap[j * r + (r - 1 - o)];
                        }
                    }
                    row[centre] += q;
                });
        }
        let wts = [h / 6.0, h / 3.0, h / 3.0, h / 6.0];
        let kp = &self.kp;
        self.data.par_iter_mut().enumerate().for_each(|(e, p)| {
            for (s, ws) in wts.iter().enumerate() {
                *p += ws * kp[s][e];
            }
        });
    }

    fn times_ct(&self, rows: &[SensorRow], mut pct: MatMut<'_, f64>) {
        let r = self.per_row();
        let (w, l, nx) = (
            self.width() as isize,
            self.radius as isize,
            self.nx as isize,
        );
        pct.fill(0.0);
        for (k, row) in rows.iter().enumerate() {
            for (j, wj) in row.iter() {
                let (dys, dxs) = self.ranges(j);
                for dy in dys {
                    for dx in dxs.clone() {
                        let o = ((dy + l) * w + dx + l) as usize;
                        let i = (j as isize + dy * nx + dx) as usize;
                        pct[(i, k)] += wj * self.data[j * r + o];
                    }
                }
            }
        }
    }

    fn downdate(&mut self, k: MatRef<'_, f64>, pct: MatRef<'_, f64>, rows: &[SensorRow]) {
        let r = self.per_row();
        let (w, l, nx) = (
            self.width() as isize,
            self.radius as isize,
            self.nx as isize,
        );
        let m = k.ncols();
        // Nodes within L of a sensed node: the rows of K that are not zero.
        for &i in &self.support {
            self.marked[i] = false;
        }
        self.support.clear();
        for row in rows {
            for (j, _) in row.iter() {
                let (dys, dxs) = self.ranges(j);
                for dy in dys {
                    for dx in dxs.clone() {
                        let i = (j as isize + dy * nx + dx) as usize;
                        if !self.marked[i] {
                            self.marked[i] = true;
                            self.support.push(i);
                        }
                    }
                }
            }
        }
        self.support.sort_unstable();
        for &i in &self.support {
            let (dys, dxs) = self.ranges(i);
            for dy in dys {
                for dx in dxs.clone() {
                    let j = (i as isize + dy * nx + dx) as usize;
                    if !self.marked[j] {
                        continue;
                    }
                    let o = ((dy + l) * w + dx + l) as usize;
                    let d: f64 = (0..m).map(|c| k[(i, c)] * pct[(j, c)]).sum();
                    self.data[i * r + o] -= d;
                }
            }
        }
        // Re-symmetrise the pairs that both moved, each pair once.
        for &i in &self.support {
            let (dys, dxs) = self.ranges(i);
            for dy in dys {
                for dx in dxs.clone() {
                    let o = ((dy + l) * w + dx + l) as usize;
                    if o <= r / 2 {
                        continue;
                    }
                    let j = (i as isize + dy * nx + dx) as usize;
                    if !self.marked[j] {
                        continue;
                    }
                    let v = 0.5 * (self.data[i * r + o] + self.data[j * r + (r - 1 - o)]);
                    self.data[i * r + o] = v;
                    self.data[j * r + (r - 1 - o)] = v;
                }
            }
        }
    }

    fn entry(&self, i: usize, j: usize) -> f64 {
        self.stored(i, j)
    }

    fn diagonal(&self, out: &mut [f64]) {
        let r = self.per_row();
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.data[i * r + r / 2];
        }
    }

    fn inflate(&mut self, nodes: &[usize], delta: f64) {
        let r = self.per_row();
        for &i in nodes {
            self.data[i * r + r / 2] += delta;
        }
    }

    fn check(&self) -> Result<f64, f64> {
        let r = self.per_row();
        let mut lo = f64::INFINITY;
        for i in 0..self.n() {
            let v = self.data[i * r + r / 2];
            if !(v > 0.0 && v.is_finite()) {
                return Err(v);
            }
            lo = lo.min(v);
        }
        Ok(lo)
    }

    fn dense(&self) -> Option<&Mat<f64>> {
        None
    }

    fn to_dense(&self) -> Mat<f64> {
        let n = self.n();
        Mat::from_fn(n, n, |i, j| self.stored(i, j))
    }

    fn label(&self) -> String {
        format!("localized(L={})", self.radius)
    }

    /// A copy of `P` alone: the RK4 workspaces (six more arrays of `P`'s size) are
    /// allocated again at the copy's first `predict`, so the cost map's history of
    /// `P₃` (one copy per `D_t` of the past horizon) costs one array each.
    fn clone_box(&self) -> Box<dyn Covariance> {
        Box::new(Self {
            nx: self.nx,
            ny: self.ny,
            radius: self.radius,
            data: self.data.clone(),
            kp: std::array::from_fn(|_| Vec::new()),
            p_arg: Vec::new(),
            ap: Vec::new(),
            support: Vec::new(),
            marked: vec![false; self.marked.len()],
        })
    }
}
