//! The NetCDF reader's axes: the output x, y and time axes of the resampled forcing,
//! the output nodes' latitude and longitude, longitudes unwrapped across the seam, and
//! the message that says how far a file falls short of the scenario's region
//! ([`super::netcdf_reader`]'s module docs).
use super::resample::{MonoAxis, NodeWeights};
use crate::geo::LocalFrame;
use crate::process::Axis;

pub(super) fn unwrap_lon(mut lon: Vec<f64>) -> Vec<f64> {
    for k in 1..lon.len() {
        let d = lon[k] - lon[k - 1];
        if d < -180.0 {
            lon[k] += 360.0 * ((-d) / 360.0).round();
        } else if d > 180.0 {
            lon[k] -= 360.0 * (d / 360.0).round();
        }
    }
    lon
}

pub(super) fn span(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        })
}

pub(super) fn fmt_deg(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0');
    s.strip_suffix('.').unwrap_or(s).to_string()
}

pub(super) fn coverage(
    axis: &MonoAxis,
    need: (f64, f64),
    what: &str,
    low: &str,
    high: &str,
) -> Option<String> {
    let (fmin, fmax) = (axis.min(), axis.max());
    let mut short = vec![];
    if need.0 < fmin {
        short.push(format!("{}° short in the {low}", fmt_deg(fmin - need.0)));
    }
    if need.1 > fmax {
        short.push(format!("{}° short in the {high}", fmt_deg(need.1 - fmax)));
    }
    (!short.is_empty()).then(|| {
        format!(
            "the file's {what} range {}..{} does not cover the scenario's {}..{}: {}",
            fmt_deg(fmin),
            fmt_deg(fmax),
            fmt_deg(need.0),
            fmt_deg(need.1),
            short.join(", ")
        )
    })
}

/// The output x or y axis: `0, s, …` up to and including `extent`.
pub(super) fn output_axis(extent: f64, s: f64) -> Axis {
    let len = ((extent / s) - 1e-9).ceil().max(0.0) as usize + 1;
    Axis {
        start: 0.0,
        step: s,
        len,
    }
}

/// The output nodes in `[iy][ix]` order with their lat/lon and Jacobians.
pub(super) fn output_nodes(frame: &LocalFrame, x: &Axis, y: &Axis) -> Vec<NodeWeights> {
    let mut out = Vec::with_capacity(x.len * y.len);
    for iy in 0..y.len {
        for ix in 0..x.len {
            let p = [x.start + ix as f64 * x.step, y.start + iy as f64 * y.step];
            let (lat, lon) = frame.to_geodetic(p);
            out.push(NodeWeights {
                lat,
                lon,
                cell: (0, 0.0, 0, 0.0),
            });
        }
    }
    out
}

/// The output time axis: the block's steps if regular, else the smallest step.
pub(super) fn output_times(times: &[f64]) -> Axis {
    if times.len() == 1 {
        return Axis {
            start: times[0],
            step: 1.0,
            len: 1,
        };
    }
    let steps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    let (smin, smax) = span(&steps);
    let total = times[times.len() - 1] - times[0];
    if smax - smin <= 1e-6 * smax {
        Axis {
            start: times[0],
            step: total / steps.len() as f64,
            len: times.len(),
        }
    } else {
        let n = (total / smin - 1e-9).ceil() as usize;
        Axis {
            start: times[0],
            step: total / n as f64,
            len: n + 1,
        }
    }
}
