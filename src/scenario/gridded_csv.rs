//! A regular gridded current from a CSV file `t,x,y,u,v` (`currents.kind = "gridded_csv"`).
use std::path::Path;

use crate::io::csv_table::read_table;
use crate::process::{Axis, GriddedFlow};

/// Read a regular gridded current from CSV `t,x,y,u,v`. The axes are the sorted
/// distinct values of `t`, `x`, `y`; they must be evenly spaced and every combination
/// present exactly once.
pub fn read_gridded_csv(path: &Path) -> Result<GriddedFlow, String> {
    let table = read_table(path, true).map_err(|e| e.to_string())?;
    const COLS: [&str; 5] = ["t", "x", "y", "u", "v"];
    for n in COLS {
        if !table.headers.iter().any(|h| h == n) {
            return Err(format!(
                "{}: header has no column `{n}` (need t,x,y,u,v)",
                path.display()
            ));
        }
    }
    #[derive(serde::Deserialize)]
    struct Row {
        t: f64,
        x: f64,
        y: f64,
        u: f64,
        v: f64,
    }
    let mut rows = Vec::new();
    for (line, r) in table.deserialize::<Row>().map_err(|e| e.to_string())? {
        let r = [r.t, r.x, r.y, r.u, r.v];
        if let Some(k) = r.iter().position(|v| !v.is_finite()) {
            let col = table.headers.iter().position(|h| h == COLS[k]);
            return Err(table
                .error(line, col, format!("{} is not a finite number", r[k]))
                .to_string());
        }
        rows.push(r);
    }
    let axis = |k: usize, name: &str| -> Result<Axis, String> {
        let mut v: Vec<f64> = rows.iter().map(|r| r[k]).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        if v.len() < 2 {
            return Ok(Axis {
                start: v.first().copied().unwrap_or(0.0),
                step: 1.0,
                len: v.len().max(1),
            });
        }
        let step = (v[v.len() - 1] - v[0]) / (v.len() - 1) as f64;
        for (j, x) in v.iter().enumerate() {
            if (x - (v[0] + j as f64 * step)).abs() > 1e-6 * step.abs().max(1.0) {
                return Err(format!(
                    "{}: the `{name}` axis is not evenly spaced near {name} = {x}",
                    path.display()
                ));
            }
        }
        Ok(Axis {
            start: v[0],
            step,
            len: v.len(),
        })
    };
    let (t, x, y) = (axis(0, "t")?, axis(1, "x")?, axis(2, "y")?);
    let n = t.len * x.len * y.len;
    if rows.len() != n {
        return Err(format!(
            "{}: {} rows, but the axes ({} t × {} y × {} x) need {n}",
            path.display(),
            rows.len(),
            t.len,
            y.len,
            x.len
        ));
    }
    let mut u = vec![f64::NAN; n];
    let mut v = vec![f64::NAN; n];
    let pos = |a: &Axis, s: f64| {
        if a.len > 1 {
            ((s - a.start) / a.step).round() as usize
        } else {
            0
        }
    };
    for r in &rows {
        let o = (pos(&t, r[0]) * y.len + pos(&y, r[2])) * x.len + pos(&x, r[1]);
        if !u[o].is_nan() {
            return Err(format!(
                "{}: (t={}, x={}, y={}) appears twice",
                path.display(),
                r[0],
                r[1],
                r[2]
            ));
        }
        u[o] = r[3];
        v[o] = r[4];
    }
    Ok(GriddedFlow { x, y, t, u, v })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> Result<GriddedFlow, String> {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cur.csv");
        std::fs::write(&p, text).unwrap();
        read_gridded_csv(&p).map_err(|e| e.replace(&p.display().to_string(), "cur.csv"))
    }

    #[test]
    fn reads_a_grid_with_bom_crlf_quotes_and_trailing_lines() {
        let mut text = String::from("\u{feff}\"t\", x ,y,u,v,\"note, free\"\r\n");
        for t in [0, 60] {
            for y in [0, 10] {
                for x in [0, 10, 20] {
                    let u = x as f64 + 0.5 * t as f64;
                    text.push_str(&format!("{t},{x},{y},{u},-{y},\"a,\r\nb\"\r\n"));
                }
            }
        }
        text.push_str("\r\n\r\n");
        let g = read(&text).unwrap();
        assert_eq!((g.t.len, g.y.len, g.x.len), (2, 2, 3));
        assert_eq!((g.x.start, g.x.step, g.t.step), (0.0, 10.0, 60.0));
        // Last record: t = 60, y = 10, x = 20.
        assert_eq!(g.u[11], 50.0);
        assert_eq!(g.v[11], -10.0);
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = read("t,x,y,u,v\n0,0,0,1,1\n0,1,0,inf,1\n").unwrap_err();
        assert_eq!(e, "cur.csv: line 3, column `u`: inf is not a finite number");
        let e = read("t,x,y,u,v\n0,0,0,1,1\n0,1,0,1,\n").unwrap_err();
        assert_eq!(e, "cur.csv: line 3, column `v`: `` is not a number");
        let e = read("t,x,y,u\n0,0,0,1\n").unwrap_err();
        assert!(e.contains("no column `v`"), "{e}");
    }
}
