//! Resampling a vector field given on a lat/lon/time grid onto the local grid:
//! bilinear in (lat, lon), linear in time. The block holds grid components: the
//! reader turns each file node's east/north components with the frame's Jacobian at
//! that node ([`crate::geo::LocalFrame::velocity_to_local`]) before interpolating, so
//! a field that is affine in grid metres is reproduced up to the non-affinity of the
//! lat/lon → metres map alone (the axes' turn across a cell, meridian convergence,
//! would otherwise add an error of order Δθ·Δa/4).
//!
//! Missing values (fill values, NaN) are either an error or left out of the weighted
//! sum, whose weights are then renormalised over the valid corners ([`FillPolicy`]).
/// What to do with a missing value (fill value, NaN) among the corners an output node
/// interpolates from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FillPolicy {
    /// Fail, naming the place and time.
    #[default]
    Error,
    /// Interpolate from the valid corners only (weights renormalised); where every
    /// weighted corner is missing, take the mean of the valid corners of the cell and
    /// time interval; fail only where all of those are missing too. The count of
    /// bridged samples is reported in the notes.
    ValidNeighbours,
}

/// A strictly monotonic coordinate (ascending or descending).
#[derive(Clone, Debug)]
pub(crate) struct MonoAxis {
    pub values: Vec<f64>,
    ascending: bool,
}

impl MonoAxis {
    /// `None` if not strictly monotonic or not finite.
    pub fn new(values: Vec<f64>) -> Option<Self> {
        if values.iter().any(|v| !v.is_finite()) || values.is_empty() {
            return None;
        }
        let ascending = values.len() < 2 || values[1] > values[0];
        let ok = values
            .windows(2)
            .all(|w| if ascending { w[1] > w[0] } else { w[1] < w[0] });
        ok.then_some(Self { values, ascending })
    }

    pub fn min(&self) -> f64 {
        self.values.iter().copied().fold(f64::INFINITY, f64::min)
    }

    pub fn max(&self) -> f64 {
        self.values
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Lower index `i` and fraction `f` with `v = (1 − f) a[i] + f a[i+1]`; `None`
    /// outside the axis. A one-point axis gives `(0, 0)` at its value only.
    pub fn locate(&self, v: f64) -> Option<(usize, f64)> {
        let a = &self.values;
        let n = a.len();
        if n == 1 {
            return (v == a[0]).then_some((0, 0.0));
        }
        let s = if self.ascending { 1.0 } else { -1.0 };
        let (lo, hi) = (s * a[0], s * a[n - 1]);
        let w = s * v;
        if !(lo..=hi).contains(&w) {
            return None;
        }
        let i = a.partition_point(|&x| s * x <= w).clamp(1, n - 1) - 1;
        let f = (v - a[i]) / (a[i + 1] - a[i]);
        Some((i, f.clamp(0.0, 1.0)))
    }
}

/// One output node: where it lies on the file grid and its frame Jacobian.
#[derive(Clone, Copy, Debug)]
pub(crate) struct NodeWeights {
    pub lat: f64,
    pub lon: f64,
    /// `(i_lat, f_lat, i_lon, f_lon)` into the (sub-)block.
    pub cell: (usize, f64, usize, f64),
}

/// A vector field (grid components) on a lat/lon/time block, `[k][j][i]` (time, lat,
/// lon), NaN = missing.
pub(crate) struct Block {
    pub n_lat: usize,
    pub n_lon: usize,
    /// Scenario seconds of the block's time steps (strictly increasing).
    pub times: Vec<f64>,
    pub u: Vec<f64>,
    pub v: Vec<f64>,
}

/// Where a sample fell on missing data.
pub(crate) struct MissingAt {
    pub lat: f64,
    pub lon: f64,
    pub t: f64,
    pub component: usize,
}

impl Block {
    fn bracket(&self, t: f64) -> (usize, f64) {
        let n = self.times.len();
        if n == 1 || t <= self.times[0] {
            return (0, 0.0);
        }
        if t >= self.times[n - 1] {
            return (n - 1, 0.0);
        }
        let k = self.times.partition_point(|&s| s <= t) - 1;
        (k, (t - self.times[k]) / (self.times[k + 1] - self.times[k]))
    }

    /// Grid components at a node and time; `Err` on missing data under the policy.
    /// The `bool` says whether a missing corner was left out.
    pub fn sample(
        &self,
        node: &NodeWeights,
        t: f64,
        policy: FillPolicy,
    ) -> Result<([f64; 2], bool), MissingAt> {
        let (j, fj, i, fi) = node.cell;
        let (k, fk) = self.bracket(t);
        let mut out = [0.0; 2];
        let mut skipped = false;
        for (c, data) in [&self.u, &self.v].into_iter().enumerate() {
            let (mut sum, mut wsum) = (0.0, 0.0);
            for (dk, wk) in [(0, 1.0 - fk), (1, fk)] {
                for (dj, wj) in [(0, 1.0 - fj), (1, fj)] {
                    for (di, wi) in [(0, 1.0 - fi), (1, fi)] {
                        let w = wk * wj * wi;
                        if w == 0.0 {
                            continue;
                        }
                        let o = ((k + dk) * self.n_lat + j + dj) * self.n_lon + i + di;
                        let val = data[o];
                        if val.is_nan() {
                            if policy == FillPolicy::Error {
                                return Err(self.missing(node, t, c));
                            }
                            skipped = true;
                            continue;
                        }
                        sum += w * val;
                        wsum += w;
                    }
                }
            }
            if wsum == 0.0 && policy == FillPolicy::ValidNeighbours {
                // Every weighted corner is missing: the mean of the valid corners of
                // the surrounding cell and time interval.
                for kk in k..(k + 2).min(self.times.len()) {
                    for jj in j..j + 2 {
                        for ii in i..i + 2 {
                            let val = data[(kk * self.n_lat + jj) * self.n_lon + ii];
                            if !val.is_nan() {
                                sum += val;
                                wsum += 1.0;
                            }
                        }
                    }
                }
            }
            if wsum == 0.0 {
                return Err(self.missing(node, t, c));
            }
            out[c] = sum / wsum;
        }
        Ok((out, skipped))
    }

    fn missing(&self, node: &NodeWeights, t: f64, component: usize) -> MissingAt {
        MissingAt {
            lat: node.lat,
            lon: node.lon,
            t,
            component,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::MonoAxis;

    #[test]
    fn locate_both_directions() {
        let a = MonoAxis::new(vec![0.0, 1.0, 3.0]).unwrap();
        assert_eq!(a.locate(2.0), Some((1, 0.5)));
        assert_eq!(a.locate(3.0), Some((1, 1.0)));
        assert_eq!(a.locate(3.1), None);
        let d = MonoAxis::new(vec![3.0, 1.0, 0.0]).unwrap();
        assert_eq!(d.locate(2.0), Some((0, 0.5)));
        assert_eq!(d.locate(0.0), Some((1, 1.0)));
        assert!(MonoAxis::new(vec![0.0, 1.0, 1.0]).is_none());
    }
}
