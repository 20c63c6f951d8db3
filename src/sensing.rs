//! The measurement model (7)–(9): `y = C(q) c`, `C = col[C_1(q_1), …, C_N(q_N)]`.
//!
//! A [`Footprint`] says what one sample of one UAV reads:
//! - `FourRow` (default, `PAPER-SCENARIO.md` §4): `C_i` has four rows, one per corner
//!   `(v, w), (v+1, w), (v, w+1), (v+1, w+1)` of the cell that holds `q_i`, each with
//!   that corner's weight (43) in the corner's column, exactly as (9). A corner that is
//!   a boundary node gives a zero row.
//! - `Point`: one row, the sum of the four, i.e. the bilinear interpolation of `c` at
//!   `q_i`.
//! - `Swath { width_m, samples }`: a cross-track line scanner (the IR/UV scanners of
//!   response aircraft and UAVs). `samples` readings at `q_i + s_j n_i`, with `n_i` the
//!   unit normal to the UAV's velocity `ṙ_i` (to its left) and
//!   `s_j = width_m (j/(samples − 1) − ½)`, `j = 0 … samples − 1`: each is a `Point`
//!   reading, so `C_i` stays linear in `c` as (9), with a row per reading. A UAV at
//!   rest (`|ṙ_i| < 10⁻⁹` m s⁻¹) or one whose velocity is not given reads across `+x`
//!   (its normal is `+y`).
//!
//! A UAV outside the domain, or one whose sample is dropped, contributes all-zero rows
//! (a swath reading outside the domain does too): the dimension of `y` never changes,
//! and a zero row carries no information into the observer.
use crate::grid::Grid;

/// `sensing.model`: the name of a [`Footprint`] in a scenario (a swath's geometry is in
/// `sensing.swath_m` and `sensing.swath_samples`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorModel {
    #[default]
    FourRow,
    Point,
    Swath,
}

/// What one sample of one UAV reads (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Footprint {
    #[default]
    FourRow,
    Point,
    /// A cross-track line of `samples ≥ 2` point readings `width_m` (m) wide.
    Swath {
        width_m: f64,
        samples: usize,
    },
}

impl Footprint {
    /// Rows of `C_i`: the dimension of one UAV's part of `y`.
    pub fn rows_per_sensor(self) -> usize {
        match self {
            Footprint::FourRow => 4,
            Footprint::Point => 1,
            Footprint::Swath { samples, .. } => samples,
        }
    }

    /// The largest Chebyshev distance, in nodes of spacing `h` (m), between two nodes
    /// that one sample reads together: `FourRow` and `Point` read the corners of one
    /// cell (1); a swath `width_m` wide reads from `q − (w/2) n` to `q + (w/2) n`, whose
    /// cells' corners lie up to `⌈w/h⌉ + 1` apart along the axis nearer to the line
    /// (its extent there is `w max(|n_x|, |n_y|) ≤ w`).
    ///
    /// The localized `P₃` must store every pair this far apart: `S = C P₃ Cᵀ + R` of
    /// one sample is made of them, and a box narrower than the sample drops part of
    /// `S` (`scenario::validate`'s check of `observer.localization_radius`).
    pub fn reach_nodes(self, h: f64) -> usize {
        match self {
            Footprint::FourRow | Footprint::Point => 1,
            // w/h is a ratio of lengths in metres; the relative 1e-12 keeps an exact
            // multiple (200 m / 50 m) from rounding up a node through its last bit.
            Footprint::Swath { width_m, .. } => (width_m / h * (1.0 - 1e-12)).ceil() as usize + 1,
        }
    }
}

/// Below this speed (m s⁻¹) a UAV has no heading of its own; a swath then reads across
/// `+x`.
const AT_REST: f64 = 1e-9;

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

    /// Every weight times `a`.
    pub fn scale(&mut self, a: f64) {
        for e in &mut self.entries[..self.len] {
            e.1 *= a;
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
    /// `C(q)` for sensors at `q` (m) whose velocity is not known (a swath reads across
    /// `+x`); `active[i] = false` (a dropped sample) gives zero rows for sensor `i`.
    pub fn new(grid: &Grid, fp: Footprint, q: &[[f64; 2]], active: Option<&[bool]>) -> Self {
        Self::moving(grid, fp, q, None, active)
    }

    /// `C(q)` for sensors at `q` (m) flying at `v` (m s⁻¹, one per sensor): a swath
    /// reads across each UAV's own track.
    #[track_caller]
    pub fn moving(
        grid: &Grid,
        fp: Footprint,
        q: &[[f64; 2]],
        v: Option<&[[f64; 2]]>,
        active: Option<&[bool]>,
    ) -> Self {
        if let Some(v) = v {
            assert_eq!(v.len(), q.len(), "one velocity per sensor");
        }
        let mut rows = Vec::with_capacity(q.len() * fp.rows_per_sensor());
        for (i, &qi) in q.iter().enumerate() {
            let on = active.map_or(true, |a| a[i]);
            let vi = v.map_or([0.0; 2], |v| v[i]);
            rows.extend(moving_rows(grid, fp, on.then_some(qi), vi));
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

/// The rows of one sensor at `q` (`None`: no measurement) whose velocity is not known.
pub fn sensor_rows(grid: &Grid, fp: Footprint, q: Option<[f64; 2]>) -> Vec<SensorRow> {
    moving_rows(grid, fp, q, [0.0; 2])
}

/// The rows of one sensor at `q` (`None`: no measurement) flying at `v` (m s⁻¹).
pub fn moving_rows(grid: &Grid, fp: Footprint, q: Option<[f64; 2]>, v: [f64; 2]) -> Vec<SensorRow> {
    let mut out = vec![SensorRow::default(); fp.rows_per_sensor()];
    let Some(q) = q else {
        return out;
    };
    match fp {
        Footprint::FourRow => {
            for (r, (j, w)) in corner_weights(grid, q).enumerate() {
                if let Some(j) = j {
                    out[r].push(j, w);
                }
            }
        }
        Footprint::Point => point_row(grid, q, &mut out[0]),
        Footprint::Swath { width_m, samples } => {
            let speed = v[0].hypot(v[1]);
            let n = if speed < AT_REST {
                [0.0, 1.0]
            } else {
                [-v[1] / speed, v[0] / speed]
            };
            let last = (samples - 1) as f64;
            for (j, row) in out.iter_mut().enumerate() {
                let s = width_m * (j as f64 / last - 0.5);
                point_row(grid, [q[0] + s * n[0], q[1] + s * n[1]], row);
            }
        }
    }
    out
}

/// The four corners of the cell that holds `q`, as (state index of an interior node,
/// weight (43)); nothing outside the domain. A zero weight gives no entry.
fn corner_weights(grid: &Grid, q: [f64; 2]) -> impl Iterator<Item = (Option<usize>, f64)> + '_ {
    grid.cell(q).into_iter().flatten().map(move |c| {
        let j = grid.state(c.m, c.n).filter(|_| c.w != 0.0);
        (j, c.w)
    })
}

/// The bilinear interpolation of `c` at `q` as one row (empty outside the domain).
fn point_row(grid: &Grid, q: [f64; 2], row: &mut SensorRow) {
    for (j, w) in corner_weights(grid, q) {
        if let Some(j) = j {
            row.push(j, w);
        }
    }
}
