//! The measurement model (7)–(9): `y = C(q) c`, `C = col[C_1(q_1), …, C_N(q_N)]`.
//!
//! `SensorModel::FourRow` (default, `PAPER-SCENARIO.md` §4): `C_i` has four rows, one per
//! corner `(v, w), (v+1, w), (v, w+1), (v+1, w+1)` of the cell that holds `q_i`, each
//! with that corner's weight (43) in the corner's column, exactly as (9). A corner that
//! is a boundary node gives a zero row. `SensorModel::Point`: one row, the sum of the
//! four, i.e. the bilinear interpolation of `c` at `q_i`. A UAV outside the domain, or
//! one whose sample is dropped, contributes all-zero rows: the dimension of `y` never
//! changes, and a zero row carries no information into the observer.
use crate::grid::Grid;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorModel {
    #[default]
    FourRow,
    Point,
}

impl SensorModel {
    pub fn rows_per_sensor(self) -> usize {
        match self {
            SensorModel::FourRow => 4,
            SensorModel::Point => 1,
        }
    }
}

/// One row of `C`: at most four `(state index, weight)` entries.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SensorRow {
    pub len: usize,
    pub entries: [(usize, f64); 4],
}

impl SensorRow {
    pub fn iter(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.entries[..self.len].iter().copied()
    }

    fn push(&mut self, j: usize, w: f64) {
        if let Some(e) = self.entries[..self.len].iter_mut().find(|e| e.0 == j) {
            e.1 += w;
        } else {
            self.entries[self.len] = (j, w);
            self.len += 1;
        }
    }

    /// `C_row · c`.
    pub fn dot(&self, c: &[f64]) -> f64 {
        self.iter().map(|(j, w)| w * c[j]).sum()
    }
}

/// `C(q)` for N sensors, stored as sparse rows.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeasurementMatrix {
    pub ncols: usize,
    pub rows: Vec<SensorRow>,
}

impl MeasurementMatrix {
    /// `C(q)` for sensors at `q` (m); `active[i] = false` (a dropped sample) gives zero
    /// rows for sensor `i`.
    pub fn new(grid: &Grid, model: SensorModel, q: &[[f64; 2]], active: Option<&[bool]>) -> Self {
        let mut rows = Vec::with_capacity(q.len() * model.rows_per_sensor());
        for (i, &qi) in q.iter().enumerate() {
            let on = active.map_or(true, |a| a[i]);
            rows.extend(sensor_rows(grid, model, if on { Some(qi) } else { None }));
        }
        Self {
            ncols: grid.n_states(),
            rows,
        }
    }

    pub fn nrows(&self) -> usize {
        self.rows.len()
    }

    /// `y = C c`.
    pub fn apply(&self, c: &[f64], y: &mut [f64]) {
        for (yi, r) in y.iter_mut().zip(&self.rows) {
            *yi = r.dot(c);
        }
    }

    /// Dense copy (tests).
    pub fn to_dense(&self) -> faer::Mat<f64> {
        let mut m = faer::Mat::zeros(self.rows.len(), self.ncols);
        for (i, r) in self.rows.iter().enumerate() {
            for (j, w) in r.iter() {
                m[(i, j)] += w;
            }
        }
        m
    }
}

/// The rows of one sensor at `q` (`None`: no measurement).
pub fn sensor_rows(grid: &Grid, model: SensorModel, q: Option<[f64; 2]>) -> Vec<SensorRow> {
    let mut out = vec![SensorRow::default(); model.rows_per_sensor()];
    let Some(corners) = q.and_then(|q| grid.cell(q)) else {
        return out;
    };
    for (r, c) in corners.iter().enumerate() {
        if let Some(j) = grid.state(c.m, c.n) {
            if c.w != 0.0 {
                match model {
                    SensorModel::FourRow => out[r].push(j, c.w),
                    SensorModel::Point => out[0].push(j, c.w),
                }
            }
        }
    }
    out
}
