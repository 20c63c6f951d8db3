//! The cost map `U_kmn` (40): one value per future planner step `k = 1..N_H` and
//! area `(m, n)`, `m = 1..N_x/γ_xy`, `n = 1..N_y/γ_xy` (all indices 1-based, as in the
//! paper and `PAPER-SCENARIO.md` §8).
use std::io::{BufRead, Write};

/// An area index `(m, n)`, both 1-based.
pub type Area = (usize, usize);

#[derive(Debug, thiserror::Error)]
pub enum CostMapError {
    #[error("cost map line {line}: {reason}")]
    Parse { line: usize, reason: String },
    #[error("cost map: {0}")]
    Shape(String),
    #[error("cost map I/O: {0}")]
    Io(#[from] std::io::Error),
    /// Bad input to the cost approximator (settings, times, a non-positive-definite
    /// `P₃`, a missing `Ψ`).
    #[error("cost map input: {0}")]
    Input(String),
    /// A numerical failure of a measure, with the area and future step where it
    /// happened.
    #[error("cost map: numerical failure at area ({}, {}), step {step}: {what}", area.0, area.1)]
    Numerical {
        area: Area,
        step: usize,
        what: String,
    },
    #[error("cost map plot: {0}")]
    Plot(String),
}

/// Dense `steps × nx × ny` array of costs.
#[derive(Clone, Debug, PartialEq)]
pub struct CostMap {
    pub steps: usize,
    pub nx: usize,
    pub ny: usize,
    values: Vec<f64>,
}

impl CostMap {
    pub fn new(steps: usize, nx: usize, ny: usize) -> Self {
        Self {
            steps,
            nx,
            ny,
            values: vec![0.0; steps * nx * ny],
        }
    }

    #[track_caller]
    fn offset(&self, k: usize, m: usize, n: usize) -> usize {
        assert!(
            (1..=self.steps).contains(&k)
                && (1..=self.nx).contains(&m)
                && (1..=self.ny).contains(&n),
            "cost map index (k={k}, m={m}, n={n}) outside 1..={}, 1..={}, 1..={}",
            self.steps,
            self.nx,
            self.ny
        );
        ((k - 1) * self.ny + (n - 1)) * self.nx + (m - 1)
    }

    /// `U_kmn`, 1-based indices.
    #[track_caller]
    pub fn get(&self, k: usize, m: usize, n: usize) -> f64 {
        self.values[self.offset(k, m, n)]
    }

    #[track_caller]
    pub fn set(&mut self, k: usize, m: usize, n: usize, u: f64) {
        let o = self.offset(k, m, n);
        self.values[o] = u;
    }

    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The affine map of all values onto `[0, 1]` (`PAPER-SCENARIO.md` §8). Because each
    /// UAV occupies exactly one area per step, every feasible plan has the same number
    /// of terms in (42), so a positive affine map leaves the minimiser unchanged; it
    /// keeps the coefficients inside the range a MILP solver accepts. Non-finite values
    /// (an infinite `1/σ_min`) map to 1, the worst cost. A constant map becomes all 0.
    pub fn normalized(&self) -> CostMap {
        let finite = self.values.iter().copied().filter(|v| v.is_finite());
        let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        let span = hi - lo;
        let values = self
            .values
            .iter()
            .map(|&v| {
                if !v.is_finite() {
                    1.0
                } else if span > 0.0 && span.is_finite() {
                    ((v - lo) / span).clamp(0.0, 1.0)
                } else {
                    0.0
                }
            })
            .collect();
        CostMap { values, ..*self }
    }

    /// `(1 − β)·Û_self + β·Û_other`, each map [`normalized`](Self::normalized) first,
    /// so that `β` is dimensionless (the blend measure of issue #9).
    #[track_caller]
    pub fn blend(&self, other: &CostMap, beta: f64) -> CostMap {
        assert!(
            (self.steps, self.nx, self.ny) == (other.steps, other.nx, other.ny),
            "cost maps of different shapes cannot be blended"
        );
        let (a, b) = (self.normalized(), other.normalized());
        let values = a
            .values
            .iter()
            .zip(&b.values)
            .map(|(x, y)| (1.0 - beta) * x + beta * y)
            .collect();
        CostMap { values, ..*self }
    }

    /// Write as CSV `k,m,n,U` (the planner's input format). `x, y` columns are added by
    /// [`CostMap::write_csv_with_centres`].
    pub fn write_csv<W: Write>(&self, mut w: W) -> std::io::Result<()> {
        writeln!(w, "k,m,n,U")?;
        for k in 1..=self.steps {
            for n in 1..=self.ny {
                for m in 1..=self.nx {
                    writeln!(w, "{k},{m},{n},{:e}", self.get(k, m, n))?;
                }
            }
        }
        Ok(())
    }

    /// Write as CSV `k,m,n,x,y,U` with area centres `Q_mn = (D_xy m, D_xy n)` in metres.
    pub fn write_csv_with_centres<W: Write>(&self, mut w: W, d_xy: f64) -> std::io::Result<()> {
        writeln!(w, "k,m,n,x,y,U")?;
        for k in 1..=self.steps {
            for n in 1..=self.ny {
                for m in 1..=self.nx {
                    let (x, y) = (d_xy * m as f64, d_xy * n as f64);
                    writeln!(w, "{k},{m},{n},{x},{y},{:e}", self.get(k, m, n))?;
                }
            }
        }
        Ok(())
    }

    /// Read a CSV with a header naming at least `k`, `m`, `n` and `U` (other columns,
    /// such as `x, y`, are ignored). The shape is the largest index seen in each column;
    /// every `(k, m, n)` must appear exactly once.
    pub fn read_csv<R: BufRead>(r: R) -> Result<CostMap, CostMapError> {
        let mut lines = r.lines().enumerate();
        let (_, header) = lines.next().ok_or_else(|| CostMapError::Parse {
            line: 1,
            reason: "empty file".into(),
        })?;
        let header = header?;
        let cols: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
        let find = |name: &str| {
            cols.iter()
                .position(|c| c == name)
                .ok_or_else(|| CostMapError::Parse {
                    line: 1,
                    reason: format!("header `{header}` has no column `{name}` (expected k,m,n,U)"),
                })
        };
        let (ik, im, in_, iu) = (find("k")?, find("m")?, find("n")?, find("U")?);
        let mut rows = Vec::new();
        for (i, line) in lines {
            let line = line?;
            if line.trim().is_empty() {
                continue;
            }
            let lineno = i + 1;
            let f: Vec<&str> = line.split(',').map(str::trim).collect();
            let get = |j: usize, name: &str| -> Result<&str, CostMapError> {
                f.get(j).copied().ok_or_else(|| CostMapError::Parse {
                    line: lineno,
                    reason: format!("missing column `{name}`"),
                })
            };
            let idx = |j: usize, name: &str| -> Result<usize, CostMapError> {
                let s = get(j, name)?;
                match s.parse::<usize>() {
                    Ok(v) if v >= 1 => Ok(v),
                    _ => Err(CostMapError::Parse {
                        line: lineno,
                        reason: format!("`{name}` = `{s}` is not a 1-based index"),
                    }),
                }
            };
            let (k, m, n) = (idx(ik, "k")?, idx(im, "m")?, idx(in_, "n")?);
            let s = get(iu, "U")?;
            let u: f64 = s.parse().map_err(|_| CostMapError::Parse {
                line: lineno,
                reason: format!("`U` = `{s}` is not a number"),
            })?;
            if u.is_nan() {
                return Err(CostMapError::Parse {
                    line: lineno,
                    reason: "`U` is NaN".into(),
                });
            }
            rows.push((lineno, k, m, n, u));
        }
        if rows.is_empty() {
            return Err(CostMapError::Shape("no data rows".into()));
        }
        let steps = rows.iter().map(|r| r.1).max().unwrap_or(0);
        let nx = rows.iter().map(|r| r.2).max().unwrap_or(0);
        let ny = rows.iter().map(|r| r.3).max().unwrap_or(0);
        let mut map = CostMap::new(steps, nx, ny);
        let mut seen = vec![false; steps * nx * ny];
        for (lineno, k, m, n, u) in rows {
            let o = map.offset(k, m, n);
            if seen[o] {
                return Err(CostMapError::Parse {
                    line: lineno,
                    reason: format!("(k={k}, m={m}, n={n}) appears twice"),
                });
            }
            seen[o] = true;
            map.values[o] = u;
        }
        if let Some(o) = seen.iter().position(|s| !s) {
            let m = o % nx + 1;
            let n = (o / nx) % ny + 1;
            let k = o / (nx * ny) + 1;
            return Err(CostMapError::Shape(format!(
                "(k={k}, m={m}, n={n}) is missing: a {steps}×{nx}×{ny} map needs every entry"
            )));
        }
        Ok(map)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trip_and_normalisation() {
        let mut c = CostMap::new(2, 3, 2);
        for (i, v) in c.values.iter_mut().enumerate() {
            *v = (i as f64 - 3.0) * 1e30;
        }
        let mut buf = Vec::new();
        c.write_csv(&mut buf).unwrap();
        let back = CostMap::read_csv(&buf[..]).unwrap();
        assert_eq!(back, c);
        let n = c.normalized();
        assert_eq!(n.get(1, 1, 1), 0.0);
        assert_eq!(n.get(2, 3, 2), 1.0);
        // Order preserved.
        for w in n.values().windows(2) {
            assert!(w[0] < w[1]);
        }
    }

    #[test]
    fn csv_errors_name_the_line() {
        let text = "k,m,n,U\n1,1,1,0.5\n1,0,1,0.2\n";
        let e = CostMap::read_csv(text.as_bytes()).unwrap_err().to_string();
        assert!(e.contains("line 3"), "{e}");
        let text = "k,m,n,U\n1,1,1,0.5\n1,2,2,0.2\n";
        let e = CostMap::read_csv(text.as_bytes()).unwrap_err().to_string();
        assert!(e.contains("missing"), "{e}");
    }
}
