//! The cost map `U_kmn` (40): one value per future planner step `k = 1..N_H` and
//! area `(m, n)`, `m = 1..N_x/γ_xy`, `n = 1..N_y/γ_xy` (all indices 1-based, as in the
//! paper and `PAPER-SCENARIO.md` §8).
use std::io::{BufRead, Write};
use std::path::Path;

use crate::io::csv_table::{CsvError, CsvText, Sci, Shortest, Table};

/// The largest `|U|` [`CostMap::read_csv`] accepts: a plan sums at most a few thousand
/// costs, far from overflowing `f64` (about 1.8e308).
pub const MAX_ABS_COST: f64 = 1e150;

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

    /// Write as CSV `k,m,n,U` (the planner's input format), `U` in `{:e}` notation.
    /// `x, y` columns are added by [`CostMap::write_csv_with_centres`].
    pub fn write_csv<W: Write>(&self, mut w: W) -> std::io::Result<()> {
        let mut t = CsvText::new(["k", "m", "n", "U"]);
        for (k, m, n) in self.indices() {
            t.row(&(k, m, n, Sci(self.get(k, m, n))))
                .map_err(std::io::Error::other)?;
        }
        w.write_all(t.finish().as_bytes())
    }

    /// Write as CSV `k,m,n,x,y,U` with area centres `Q_mn = (D_xy m, D_xy n)` in metres.
    pub fn write_csv_with_centres<W: Write>(&self, mut w: W, d_xy: f64) -> std::io::Result<()> {
        let mut t = CsvText::new(["k", "m", "n", "x", "y", "U"]);
        for (k, m, n) in self.indices() {
            let (x, y) = (Shortest(d_xy * m as f64), Shortest(d_xy * n as f64));
            t.row(&(k, m, n, x, y, Sci(self.get(k, m, n))))
                .map_err(std::io::Error::other)?;
        }
        w.write_all(t.finish().as_bytes())
    }

    /// `(k, m, n)` in file order: `k` slowest, then `n`, then `m`.
    fn indices(&self) -> impl Iterator<Item = (usize, usize, usize)> + '_ {
        (1..=self.steps).flat_map(move |k| {
            (1..=self.ny).flat_map(move |n| (1..=self.nx).map(move |m| (k, m, n)))
        })
    }

    /// Read a CSV with a header naming at least `k`, `m`, `n` and `U` (other columns,
    /// such as `x, y`, are ignored; quoted fields, a byte-order mark, CRLF line ends and
    /// empty lines are allowed). The shape is the largest index seen in each column;
    /// every `(k, m, n)` must appear exactly once.
    ///
    /// `U` must be finite with `|U| ≤ 1e150` ([`MAX_ABS_COST`]), so that the sum of the
    /// costs along any plan stays finite; otherwise the error names the line. Negative
    /// costs are allowed: the planner normalises the map affinely
    /// ([`CostMap::normalized`]), so adding a constant to every `U` does not change the
    /// plan.
    pub fn read_csv<R: BufRead>(mut r: R) -> Result<CostMap, CostMapError> {
        let mut text = String::new();
        r.read_to_string(&mut text)?;
        let parse_err = |e: CsvError| CostMapError::Parse {
            line: e.line.unwrap_or(1) as usize,
            reason: match e.column {
                Some(c) => format!("column `{c}`: {}", e.reason),
                None => e.reason,
            },
        };
        let table = Table::parse(&text, Path::new("cost map"), true).map_err(parse_err)?;
        for name in ["k", "m", "n", "U"] {
            if !table.headers.iter().any(|h| h == name) {
                let header: Vec<&str> = table.headers.iter().collect();
                return Err(CostMapError::Parse {
                    line: 1,
                    reason: format!(
                        "header `{}` has no column `{name}` (expected k,m,n,U)",
                        header.join(",")
                    ),
                });
            }
        }
        #[derive(serde::Deserialize)]
        #[allow(non_snake_case)]
        struct Row {
            k: usize,
            m: usize,
            n: usize,
            U: f64,
        }
        let mut rows = Vec::new();
        for (line, r) in table.deserialize::<Row>().map_err(parse_err)? {
            let lineno = line as usize;
            for (name, v) in [("k", r.k), ("m", r.m), ("n", r.n)] {
                if v == 0 {
                    return Err(CostMapError::Parse {
                        line: lineno,
                        reason: format!("column `{name}`: `0` is not a 1-based index"),
                    });
                }
            }
            if !(r.U.is_finite() && r.U.abs() <= MAX_ABS_COST) {
                return Err(CostMapError::Parse {
                    line: lineno,
                    reason: format!(
                        "column `U`: {} is not a finite cost of magnitude at most 1e150",
                        r.U
                    ),
                });
            }
            rows.push((lineno, r.k, r.m, r.n, r.U));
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
    fn csv_writers_keep_their_format() {
        let mut c = CostMap::new(1, 2, 1);
        c.values = vec![0.5, -1250.0];
        let mut buf = Vec::new();
        c.write_csv(&mut buf).unwrap();
        assert_eq!(
            String::from_utf8(buf).unwrap(),
            "k,m,n,U\n1,1,1,5e-1\n1,2,1,-1.25e3\n"
        );
        let mut buf = Vec::new();
        c.write_csv_with_centres(&mut buf, 62.5).unwrap();
        assert_eq!(
            String::from_utf8(buf).unwrap(),
            "k,m,n,x,y,U\n1,1,1,62.5,62.5,5e-1\n1,2,1,125,62.5,-1.25e3\n"
        );
    }

    #[test]
    fn csv_reads_quotes_bom_crlf_and_other_columns() {
        let text = "\u{feff}\"k\",m,n,note,U\r\n1,1,1,\"a, b\",-2\r\n1,2,1,\"two\r\nlines\",3e2\r\n\r\n\r\n";
        let c = CostMap::read_csv(text.as_bytes()).unwrap();
        assert_eq!((c.steps, c.nx, c.ny), (1, 2, 1));
        // Negative costs are allowed (the planner normalises affinely).
        assert_eq!(c.values(), [-2.0, 300.0]);
    }

    #[test]
    fn csv_refuses_costs_that_are_not_finite_or_too_large() {
        for (u, ok) in [
            ("NaN", false),
            ("inf", false),
            ("-inf", false),
            ("1.0000001e150", false),
            ("-2e150", false),
            ("1e150", true),
            ("-1e150", true),
        ] {
            let text = format!("k,m,n,U\n1,1,1,0\n1,2,1,{u}\n");
            match CostMap::read_csv(text.as_bytes()) {
                Ok(c) => assert!(ok, "{u} accepted: {:?}", c.values()),
                Err(e) => {
                    assert!(!ok, "{u}: {e}");
                    let e = e.to_string();
                    assert!(e.starts_with("cost map line 3: column `U`:"), "{e}");
                }
            }
        }
        let e = CostMap::read_csv("k,m,n,U\n1,1,x,0\n".as_bytes()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "cost map line 2: column `n`: `x` is not a whole number (or out of range)"
        );
        let e = CostMap::read_csv("k,m,U\n1,1,0\n".as_bytes()).unwrap_err();
        assert!(e.to_string().contains("no column `n`"), "{e}");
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
