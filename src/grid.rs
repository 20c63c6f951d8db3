//! The computational grid of `PAPER-SCENARIO.md` §1 and the bilinear weighting
//! surfaces (8), (43).
//!
//! Domain `[0, L_x] × [0, L_y]` with `L_x = (N_x + 1) h`, `L_y = (N_y + 1) h`. Interior
//! nodes `x_m = m h`, `y_n = n h`, `m = 1..N_x`, `n = 1..N_y` are the states; nodes with
//! `m ∈ {0, N_x+1}` or `n ∈ {0, N_y+1}` are boundary nodes. Natural ordering: node
//! `(m, n)` is state `(n − 1) N_x + (m − 1)` (0-based), east fastest, then north.
//!
//! The weighting surface of node `(m, n)` is the bilinear tent (43):
//! `w_mn(p) = max(0, 1 − |x − x_m|/h) · max(0, 1 − |y − y_n|/h)`, so `w_mn(q_mn) = 1`,
//! `w_mn = 0` at neighbouring nodes, and the four weights of a cell sum to 1.

/// A regular grid of interior nodes with spacing `h` (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// Number of interior nodes east–west, `N_x`.
    pub nx: usize,
    /// Number of interior nodes south–north, `N_y`.
    pub ny: usize,
    /// Node spacing `h = d_xy` (m).
    pub h: f64,
}

/// One corner of the grid cell that holds a point: node indices (0-based *including*
/// the boundary, so `0` and `N+1` are boundary nodes) and its bilinear weight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Corner {
    pub m: usize,
    pub n: usize,
    pub w: f64,
}

impl Grid {
    pub fn new(nx: usize, ny: usize, h: f64) -> Self {
        Self { nx, ny, h }
    }

    /// Number of states `N_x N_y`.
    pub fn n_states(&self) -> usize {
        self.nx * self.ny
    }

    /// Domain extent `(L_x, L_y)` in metres.
    pub fn extent(&self) -> [f64; 2] {
        [(self.nx + 1) as f64 * self.h, (self.ny + 1) as f64 * self.h]
    }

    /// State index of interior node `(m, n)`, 1-based, natural ordering (§1).
    #[track_caller]
    pub fn index(&self, m: usize, n: usize) -> usize {
        assert!(
            (1..=self.nx).contains(&m) && (1..=self.ny).contains(&n),
            "node ({m}, {n}) is not interior"
        );
        (n - 1) * self.nx + (m - 1)
    }

    /// State index of node `(m, n)` if it is interior, `None` for a boundary node.
    pub fn state(&self, m: usize, n: usize) -> Option<usize> {
        ((1..=self.nx).contains(&m) && (1..=self.ny).contains(&n))
            .then(|| (n - 1) * self.nx + (m - 1))
    }

    /// Interior node `(m, n)` (1-based) of a state index.
    pub fn node_of(&self, i: usize) -> (usize, usize) {
        (i % self.nx + 1, i / self.nx + 1)
    }

    /// Position `(m h, n h)` of node `(m, n)` (m).
    pub fn node(&self, m: usize, n: usize) -> [f64; 2] {
        [m as f64 * self.h, n as f64 * self.h]
    }

    /// Whether `p` lies in the closed domain `[0, L_x] × [0, L_y]`.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        let [lx, ly] = self.extent();
        p[0].is_finite()
            && p[1].is_finite()
            && (0.0..=lx).contains(&p[0])
            && (0.0..=ly).contains(&p[1])
    }

    /// The tent (43) of node `(m, n)` at `p`.
    pub fn tent(&self, m: usize, n: usize, p: [f64; 2]) -> f64 {
        let [xm, yn] = self.node(m, n);
        (1.0 - (p[0] - xm).abs() / self.h).max(0.0) * (1.0 - (p[1] - yn).abs() / self.h).max(0.0)
    }

    /// The four corners `(v, w), (v+1, w), (v, w+1), (v+1, w+1)` of the cell that holds
    /// `p`, in the row order of (9), with their weights (43); `None` outside the domain.
    /// A point on the domain's east or north edge belongs to the last cell.
    pub fn cell(&self, p: [f64; 2]) -> Option<[Corner; 4]> {
        if !self.contains(p) {
            return None;
        }
        let v = ((p[0] / self.h).floor() as usize).min(self.nx);
        let w = ((p[1] / self.h).floor() as usize).min(self.ny);
        let sx = p[0] / self.h - v as f64;
        let sy = p[1] / self.h - w as f64;
        Some([
            Corner {
                m: v,
                n: w,
                w: (1.0 - sx) * (1.0 - sy),
            },
            Corner {
                m: v + 1,
                n: w,
                w: sx * (1.0 - sy),
            },
            Corner {
                m: v,
                n: w + 1,
                w: (1.0 - sx) * sy,
            },
            Corner {
                m: v + 1,
                n: w + 1,
                w: sx * sy,
            },
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ordering_matches_spec() {
        let g = Grid::new(9, 9, 50.0);
        assert_eq!(g.index(1, 1), 0);
        assert_eq!(g.index(2, 1), 1);
        assert_eq!(g.index(1, 2), 9);
        assert_eq!(g.index(9, 9), 80);
        for i in 0..81 {
            let (m, n) = g.node_of(i);
            assert_eq!(g.index(m, n), i);
        }
        assert_eq!(g.extent(), [500.0, 500.0]);
    }

    #[test]
    fn cell_weights_equal_tents() {
        let g = Grid::new(9, 9, 50.0);
        for p in [
            [123.4, 377.7],
            [0.0, 0.0],
            [500.0, 500.0],
            [50.0, 75.0],
            [12.0, 499.0],
        ] {
            let c = g.cell(p).unwrap();
            let s: f64 = c.iter().map(|c| c.w).sum();
            assert!((s - 1.0).abs() < 1e-14, "weights sum to {s}");
            for k in c {
                assert!((k.w - g.tent(k.m, k.n, p)).abs() < 1e-14);
            }
        }
        assert!(g.cell([-1.0, 3.0]).is_none());
        assert!(g.cell([f64::NAN, 3.0]).is_none());
    }
}
