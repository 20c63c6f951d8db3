//! Separation as set packing: `L∞(a_ik, a_jk) ≥ σ` for all `i ≠ j` holds exactly when
//! every `σ×σ` window of areas holds at most one UAV at step `k`.
//!
//! Two areas closer than `σ` (`L∞ ≤ σ−1`) share the window whose corner is their
//! componentwise minimum, shifted back inside the grid where it would stick out
//! (`wm = min(m_1, m_2, max(1, nx+1−σ))`, likewise `wn`), and any two areas of one
//! window are closer than `σ`. Windows are clipped to grids narrower than `σ`.
//!
//! The Lagrangian relaxation of these packing rows, with multipliers `λ_kW ≥ 0`,
//! prices area `a` at step `k` at `π_k(a) = Σ_{W ∋ a} λ_kW`.
/// The `σ×σ` windows of an `nx × ny` grid and, per area, the windows holding it.
#[derive(Clone, Debug)]
pub(crate) struct Windows {
    pub count: usize,
    /// `of_area[of_ptr[a]..of_ptr[a+1]]`: the windows holding dense area `a`.
    of_ptr: Vec<u32>,
    of_area: Vec<u32>,
}

impl Windows {
    /// `sigma ≥ 1`.
    #[track_caller]
    pub fn new(nx: usize, ny: usize, sigma: usize) -> Self {
        assert!(sigma >= 1, "separation windows need σ ≥ 1");
        let (wx, wy) = (nx.saturating_sub(sigma) + 1, ny.saturating_sub(sigma) + 1);
        let mut of_ptr = Vec::with_capacity(nx * ny + 1);
        let mut of_area = Vec::new();
        of_ptr.push(0);
        for n in 0..ny {
            for m in 0..nx {
                // Windows with corner (cm, cn), 0-based: cm ≤ m < cm + σ, cm < wx.
                for cn in n.saturating_sub(sigma - 1)..=n.min(wy - 1) {
                    for cm in m.saturating_sub(sigma - 1)..=m.min(wx - 1) {
                        of_area.push((cn * wx + cm) as u32);
                    }
                }
                of_ptr.push(of_area.len() as u32);
            }
        }
        Self {
            count: wx * wy,
            of_ptr,
            of_area,
        }
    }

    /// The windows holding dense area `a`.
    pub fn of(&self, a: u32) -> &[u32] {
        let a = a as usize;
        &self.of_area[self.of_ptr[a] as usize..self.of_ptr[a + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::linf;

    /// The packing rows are the separation rule: brute force over all area pairs.
    #[test]
    fn shared_window_iff_closer_than_sigma() {
        for &(nx, ny) in &[(5, 4), (2, 2), (1, 6), (7, 7)] {
            for sigma in 1..=4 {
                let w = Windows::new(nx, ny, sigma);
                let area = |a: usize| (a % nx + 1, a / nx + 1);
                for a in 0..nx * ny {
                    for b in 0..nx * ny {
                        let shared = w.of(a as u32).iter().any(|x| w.of(b as u32).contains(x));
                        let close = linf(area(a), area(b)) < sigma;
                        assert_eq!(shared, close, "{nx}×{ny} σ={sigma} {a} {b}");
                    }
                }
            }
        }
    }
}
