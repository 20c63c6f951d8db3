//! A compressed-sparse-row matrix for the five-point operator `A(t)` and the sensor rows
//! of `C(q)`, with the two products the hot loops need: `A x` and `A X` for a dense `X`
//! (the observer's `A P₃`, `A Ψ` and the transition matrix `A Φ̃`).
//!
//! The pattern of `A(t)` is fixed by the grid, so it is built once and only the values
//! change with `t`: assembling allocates nothing.
use faer::{MatMut, MatRef};

#[derive(Clone, Debug, PartialEq)]
pub struct Csr {
    pub nrows: usize,
    pub ncols: usize,
    pub indptr: Vec<usize>,
    pub indices: Vec<usize>,
    pub values: Vec<f64>,
}

impl Csr {
    /// Build from rows of `(column, value)` pairs.
    pub fn from_rows(ncols: usize, rows: &[Vec<(usize, f64)>]) -> Self {
        let mut indptr = Vec::with_capacity(rows.len() + 1);
        let mut indices = Vec::new();
        let mut values = Vec::new();
        indptr.push(0);
        for r in rows {
            for &(j, v) in r {
                assert!(j < ncols, "column {j} out of range {ncols}");
                indices.push(j);
                values.push(v);
            }
            indptr.push(indices.len());
        }
        Self {
            nrows: rows.len(),
            ncols,
            indptr,
            indices,
            values,
        }
    }

    pub fn row(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.indptr[i]..self.indptr[i + 1];
        self.indices[r.clone()]
            .iter()
            .copied()
            .zip(self.values[r].iter().copied())
    }

    /// `out = self · x`.
    #[track_caller]
    pub fn mul_vec(&self, x: &[f64], out: &mut [f64]) {
        assert!(
            x.len() == self.ncols && out.len() == self.nrows,
            "shape mismatch in Csr::mul_vec"
        );
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.row(i).map(|(j, v)| v * x[j]).sum();
        }
    }

    /// `out = self · x` for a dense `x` (`ncols × k`).
    #[track_caller]
    pub fn mul_mat(&self, x: MatRef<'_, f64>, mut out: MatMut<'_, f64>) {
        assert!(
            x.nrows() == self.ncols && out.nrows() == self.nrows && out.ncols() == x.ncols(),
            "shape mismatch in Csr::mul_mat"
        );
        for c in 0..x.ncols() {
            for i in 0..self.nrows {
                let mut s = 0.0;
                for (j, v) in self.row(i) {
                    s += v * x[(j, c)];
                }
                out[(i, c)] = s;
            }
        }
    }

    /// Dense copy (tests, small systems).
    pub fn to_dense(&self) -> faer::Mat<f64> {
        let mut m = faer::Mat::zeros(self.nrows, self.ncols);
        for i in 0..self.nrows {
            for (j, v) in self.row(i) {
                m[(i, j)] += v;
            }
        }
        m
    }
}
