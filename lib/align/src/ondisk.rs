//! The clock search's view of the spills ([`OnDisk`]): it reads only its windows.

use imutraj_core::error::Result;
use imutraj_core::spill::Spill;
use imutraj_math::gap::GapRule;

use super::mocap::Mocap;
use super::{angvel, drift, resample};

/// The clock search's view of the spills: mocap frames by index, the IMU by time (a
/// binary search in `[t, gyr]`, then the samples around the searched range only).
pub(crate) struct OnDisk<'a> {
    pub mocap: &'a Mocap,
    /// `[t, gyr]` of every IMU sample.
    pub g: &'a Spill,
    pub t_first: f64,
    pub t_last: f64,
    pub gap: GapRule,
}

impl OnDisk<'_> {
    /// First index `j` with `t[j] > x` (`len` when none).
    fn upper_bound(&self, x: f64) -> Result<usize> {
        let (mut lo, mut hi) = (0usize, self.g.len());
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if self.g.value(mid, 0)? <= x {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        Ok(lo)
    }
}

impl drift::ClockData for OnDisk<'_> {
    fn mocap_len(&self) -> usize {
        self.mocap.n
    }
    fn h(&self) -> f64 {
        self.mocap.h
    }
    fn mocap_t(&self, i: usize) -> Result<f64> {
        self.mocap.t.value(i, 0)
    }
    fn mocap_norm(&self, i0: usize, i1: usize) -> Result<Vec<f64>> {
        Ok(self.mocap.frames(i0, i1)?.iter().map(|f| f.gyr.map(angvel::norm3).unwrap_or(f64::NAN)).collect())
    }
    fn imu_len(&self) -> usize {
        self.g.len()
    }
    fn imu_span(&self) -> (f64, f64) {
        (self.t_first, self.t_last)
    }
    fn imu_gyr(&self, grid: &[f64]) -> Result<Vec<[f64; 3]>> {
        let n = self.g.len();
        let (Some(&g0), Some(&g1)) = (grid.first(), grid.last()) else { return Ok(Vec::new()) };
        if n < 2 {
            return Ok(vec![[f64::NAN; 3]; grid.len()]);
        }
        // Samples s..=e with t[s] ≤ g0 (or s = 0) and t[e] > g1 (or e = n − 1): inside, the
        // bracketing pair of every query is the one the whole recording gives.
        let s = self.upper_bound(g0)?.saturating_sub(1);
        let e = self.upper_bound(g1)?.min(n - 1).max(s + 1);
        let raw = self.g.read_range(s, e + 1)?;
        let t: Vec<f64> = raw.chunks_exact(4).map(|r| r[0]).collect();
        let gy: Vec<[f64; 3]> = raw.chunks_exact(4).map(|r| [r[1], r[2], r[3]]).collect();
        let gap: Vec<bool> = t.windows(2).map(|w| self.gap.is_gap(w[1] - w[0])).collect();
        Ok(resample::interp3(&t, &gy, &gap, grid.iter().copied()))
    }
}
