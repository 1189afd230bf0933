//! Delay and clock drift between the IMU and the mocap clock from the cross-correlation of
//! the two angular-rate norms (the norm does not depend on how the sensor sits in the
//! cluster, so no sensor-to-cluster rotation is needed first).
//!
//! Clock model (BRIEF / imu-sim): `t_mocap = t_imu · (1 + ε) + d`, `ε = drift_ppm · 1e-6`,
//! `d = delay_s`.
//!
//! 1. Wide search: the first `window` seconds of the mocap norm against the IMU norm
//!    resampled (linear, [`super::resample`]) onto the mocap grid, offsets within
//!    `±max_lag`; the peak of the normalised correlation ([`super::xcorr`]), refined below
//!    one sample by a parabola, is the offset `o₁`. A weak peak (`r < min_peak`) or a rival
//!    peak (`r₂ ≥ max_second · r`) is an error.
//! 2. With `M(t) = t + o₁`, the overlap of the two recordings on the mocap clock is known.
//!    When it spans at least [`MIN_DRIFT_SPAN_S`] and drift is wanted, two windows of
//!    `min(window, span/2)` at its start and end give residual offsets `δ₁, δ₂` at their
//!    centres `c₁, c₂`; the line `δ(T) = a + b T` through them updates the mapping:
//!    `t_m = (1 + b) M(t_i) + a`, i.e. `ε' = (1 + b)(1 + ε) − 1`, `d' = (1 + b) d + a`.
//!    With a shorter overlap one window gives `a = δ₁`, `b = 0` (drift not estimated).
//! 3. Step 2 is repeated once more on the IMU resampled through the updated mapping, so
//!    the drift inside each window no longer smears its peak.

use serde::Serialize;

use super::resample::interp3;
use super::xcorr::{Peak, find_peak, masked_ncc};
use imutraj_core::error::{Error, Result};
use imutraj_math::filter::Lowpass;

/// Most candidate offsets one search may hold (2 M: 5.8 h at 100 Hz). The FFTs then use
/// 4 M-point buffers, seven of them alive at once: ≈ 0.5 GB. The default `--max-lag`
/// (600 s) needs 120 k offsets.
pub const MAX_SHIFTS: usize = 1 << 21;

/// Shortest overlap (s) over which drift is estimated (two windows of half of it at most).
pub const MIN_DRIFT_SPAN_S: f64 = 120.0;

/// `t_mocap = t_imu · (1 + eps) + delay`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Mapping {
    pub eps: f64,
    pub delay: f64,
}

impl Mapping {
    pub fn to_mocap(&self, t_imu: f64) -> f64 {
        t_imu * (1.0 + self.eps) + self.delay
    }
    pub fn to_imu(&self, t_mocap: f64) -> f64 {
        (t_mocap - self.delay) / (1.0 + self.eps)
    }
    /// Compose with a residual line `δ(T) = a + b T` on the mocap clock.
    fn update(self, a: f64, b: f64) -> Mapping {
        Mapping { eps: (1.0 + b) * (1.0 + self.eps) - 1.0, delay: (1.0 + b) * self.delay + a }
    }
}

/// Where the estimate reads its two signals: the mocap frames (times on a regular grid,
/// angular-rate norms) and the IMU gyroscope, by index range, so they may live in memory
/// ([`Signals`]) or on disk (vicon-align's spills). Only the windows searched are read.
pub trait ClockData {
    /// Mocap frame count and frame interval (s).
    fn mocap_len(&self) -> usize;
    fn h(&self) -> f64;
    /// Time of mocap frame `i` (NaN outside).
    fn mocap_t(&self, i: usize) -> Result<f64>;
    /// Angular-rate norms of mocap frames `i0..i1` (rad/s), `NaN` where unknown.
    fn mocap_norm(&self, i0: usize, i1: usize) -> Result<Vec<f64>>;
    /// IMU sample count and the first and last time (IMU clock).
    fn imu_len(&self) -> usize;
    fn imu_span(&self) -> (f64, f64);
    /// The IMU gyroscope linearly interpolated at sorted IMU-clock times (`NaN` outside the
    /// recording and inside dropped-packet gaps): [`interp3`] over the whole recording.
    fn imu_gyr(&self, grid: &[f64]) -> Result<Vec<[f64; 3]>>;
}

/// The two signals in memory.
pub struct Signals<'a> {
    /// Mocap frame times (a regular grid) and the frame interval (s).
    pub mocap_t: &'a [f64],
    pub h: f64,
    /// Mocap angular-rate norm per frame (rad/s), `NaN` where unknown.
    pub mocap_norm: &'a [f64],
    /// IMU timestamps (IMU clock), gyroscope (rad/s) and the dropped-packet flags
    /// (`gap_after[j]`: samples j and j+1 are not neighbours).
    pub imu_t: &'a [f64],
    pub imu_gyr: &'a [[f64; 3]],
    pub imu_gap_after: &'a [bool],
}

impl ClockData for Signals<'_> {
    fn mocap_len(&self) -> usize {
        self.mocap_norm.len().min(self.mocap_t.len())
    }
    fn h(&self) -> f64 {
        self.h
    }
    fn mocap_t(&self, i: usize) -> Result<f64> {
        Ok(self.mocap_t.get(i).copied().unwrap_or(f64::NAN))
    }
    fn mocap_norm(&self, i0: usize, i1: usize) -> Result<Vec<f64>> {
        Ok(self.mocap_norm.get(i0..i1).unwrap_or(&[]).to_vec())
    }
    fn imu_len(&self) -> usize {
        self.imu_t.len()
    }
    fn imu_span(&self) -> (f64, f64) {
        (self.imu_t.first().copied().unwrap_or(f64::NAN), self.imu_t.last().copied().unwrap_or(f64::NAN))
    }
    fn imu_gyr(&self, grid: &[f64]) -> Result<Vec<[f64; 3]>> {
        Ok(interp3(self.imu_t, self.imu_gyr, self.imu_gap_after, grid.iter().copied()))
    }
}

#[derive(Debug, Clone, Copy)]
pub struct Settings {
    pub window_s: f64,
    pub max_lag_s: f64,
    pub drift: bool,
    pub min_peak: f64,
    pub max_second: f64,
}

/// One window's result, for the report.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct WindowFit {
    /// Window on the mocap clock (s).
    pub start_s: f64,
    pub end_s: f64,
    /// Offset `t_mocap − t_imu` at the window's centre under the final mapping (s).
    pub offset_s: f64,
    /// Peak normalised correlation of the angular-rate norms in this window.
    pub peak_correlation: f64,
}

/// The wide search's peak and rival, for the report.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct WideSearch {
    pub start_s: f64,
    pub end_s: f64,
    pub offset_s: f64,
    pub peak_correlation: f64,
    pub second_peak_correlation: Option<f64>,
    pub second_peak_offset_s: Option<f64>,
    pub search_from_s: f64,
    pub search_to_s: f64,
}

#[derive(Debug, Clone)]
pub struct ClockFit {
    pub mapping: Mapping,
    pub drift_estimated: bool,
    pub wide: WideSearch,
    pub windows: Vec<WindowFit>,
}

struct Found {
    delta: f64,
    r: f64,
    second: Option<(f64, f64)>,
    at_edge: bool,
}

/// The estimate's view of its data: [`ClockData`] plus the filter of the IMU norm.
struct Sig<'a> {
    d: &'a dyn ClockData,
    h: f64,
    /// Applied (zero-phase) to the resampled IMU norm when the markers were filtered, so
    /// both norms have the same bandwidth.
    lowpass: Option<&'a Lowpass>,
}

impl Sig<'_> {
    fn n(&self) -> usize {
        self.d.mocap_len()
    }
    fn t(&self, i: usize) -> Result<f64> {
        self.d.mocap_t(i)
    }
    fn index(&self, t: f64) -> Result<usize> {
        let t0 = self.t(0)?;
        Ok((((t - t0) / self.h).round().max(0.0) as usize).min(self.n().saturating_sub(1)))
    }

    /// Residual offset δ in `[lo, hi]` that best aligns mocap frames `i0..i1` with the IMU
    /// mapped through `m` (`t_mocap = m(t_imu) + δ`).
    fn search(&self, m: Mapping, i0: usize, i1: usize, lo: f64, hi: f64) -> Result<Found> {
        let h = self.h;
        let a = self.d.mocap_norm(i0, i1)?;
        let nw = a.len();
        let span = ((hi - lo) / h).floor();
        if !(span >= 0.0 && span < MAX_SHIFTS as f64) {
            return Err(Error::data(format!(
                "the delay search {lo:.3}–{hi:.3} s spans more than {MAX_SHIFTS} frames (lower --max-lag, or check the IMU timestamps for jumps)"
            )));
        }
        let k = span as usize + 1;
        let d_hi = lo + (k - 1) as f64 * h;
        let base = self.t(i0)? - d_hi;
        let grid: Vec<f64> = (0..nw + k - 1).map(|j| m.to_imu(base + j as f64 * h)).collect();
        let mut g: Vec<f64> = self.d.imu_gyr(&grid)?.into_iter().map(super::angvel::norm3).collect();
        drop(grid);
        if let Some(lp) = self.lowpass {
            filter_runs(&mut g, lp);
        }
        let valid = a.iter().filter(|v| v.is_finite()).count();
        let min_overlap = (valid / 2).max((2.0 / h).round() as usize);
        // r_s pairs a_n with g_{n+s}; offset index k' = k − 1 − s.
        let rs = masked_ncc(&a, &g, k, min_overlap);
        let r: Vec<f64> = rs.into_iter().rev().collect();
        let min_sep = ((0.1 / h).round() as usize).max(2);
        let Some(Peak { pos, index, r: best, second }) = find_peak(&r, min_sep) else {
            return Err(Error::data(format!(
                "no overlap of at least {:.1} s with moving data between the IMU and mocap {:.2}–{:.2} s \
                 for delays {lo:.3}–{hi:.3} s (is --max-lag large enough? do both recordings move?)",
                min_overlap as f64 * h,
                self.t(i0)?,
                self.t(i1 - 1)?
            )));
        };
        Ok(Found {
            delta: lo + pos * h,
            r: best,
            second: second.map(|(i, v)| (lo + i as f64 * h, v)),
            at_edge: index == 0 || index + 1 == k,
        })
    }

    fn window(&self, from: f64, to: f64) -> Result<(usize, usize)> {
        let i0 = self.index(from)?;
        let i1 = (self.index(to)? + 1).max(i0 + 1).min(self.n());
        Ok((i0, i1))
    }
}

/// Zero-phase filter every run of finite values long enough for `lp`; others stay as is.
pub fn filter_runs(x: &mut [f64], lp: &Lowpass) {
    let mut i = 0;
    while i < x.len() {
        if !x[i].is_finite() {
            i += 1;
            continue;
        }
        let s = i;
        while i < x.len() && x[i].is_finite() {
            i += 1;
        }
        if let Some(y) = (i - s >= lp.min_len()).then(|| lp.filtfilt(&x[s..i]).ok()).flatten() {
            x[s..i].copy_from_slice(&y);
        }
    }
}

fn check(f: &Found, st: &Settings, what: &str) -> Result<()> {
    if !(f.r >= st.min_peak) {
        return Err(Error::data(format!(
            "no clear delay: the angular-rate norms correlate at most r = {:.3} (offset {:.4} s) over {what}, \
             below --min-peak {} (too little rotation, wrong streams, or a delay beyond --max-lag?)",
            f.r, f.delta, st.min_peak
        )));
    }
    if let Some((d2, r2)) = f.second.filter(|s| s.1 >= st.max_second * f.r) {
        return Err(Error::data(format!(
            "ambiguous delay: r = {:.3} at offset {:.4} s but a second peak r = {:.3} at {:.4} s over {what} \
                 (above --max-second {} of the best; try a longer --window with less periodic motion)",
            f.r, f.delta, r2, d2, st.max_second
        )));
    }
    Ok(())
}

/// Estimate the clock mapping.
pub fn estimate(data: &dyn ClockData, lowpass: Option<&Lowpass>, st: &Settings) -> Result<ClockFit> {
    let sig = Sig { d: data, h: data.h(), lowpass };
    let n = sig.n();
    if data.imu_len() == 0 {
        return Err(Error::data("the IMU stream has no samples"));
    }
    let (ti0, ti1) = data.imu_span();
    if n < 3 || data.imu_len() < 3 {
        return Err(Error::data("too few samples to align (at least 3 mocap frames and 3 IMU samples)"));
    }
    let (t0, tl) = (sig.t(0)?, sig.t(n - 1)?);
    let w = st.window_s.min(tl - t0);
    // 1. wide search on the first window.
    let (i0, i1) = sig.window(t0, t0 + w)?;
    let (ta, tb) = (sig.t(i0)?, sig.t(i1 - 1)?);
    let lo = (ta - ti1).max(-st.max_lag_s);
    let hi = (tb - ti0).min(st.max_lag_s);
    if !(hi > lo) {
        return Err(Error::data(format!(
            "the IMU ({ti0:.3}–{ti1:.3} s) cannot overlap mocap {ta:.3}–{tb:.3} s with a delay within ±{} s (--max-lag)",
            st.max_lag_s
        )));
    }
    let what = format!("mocap {ta:.2}–{tb:.2} s");
    let f = sig.search(Mapping::default(), i0, i1, lo, hi)?;
    check(&f, st, &what)?;
    let wide = WideSearch {
        start_s: ta,
        end_s: tb,
        offset_s: f.delta,
        peak_correlation: f.r,
        second_peak_correlation: f.second.map(|s| s.1),
        second_peak_offset_s: f.second.map(|s| s.0),
        search_from_s: lo,
        search_to_s: hi,
    };
    let mut m = Mapping { eps: 0.0, delay: f.delta };
    // 2. overlap windows.
    let oa = t0.max(m.to_mocap(ti0));
    let ob = tl.min(m.to_mocap(ti1));
    let span = ob - oa;
    if !(span > 2.0 * sig.h) {
        return Err(Error::data(format!(
            "the recordings overlap by only {span:.3} s after a delay of {:.4} s",
            m.delay
        )));
    }
    let drift = st.drift && span >= MIN_DRIFT_SPAN_S;
    let wl = if drift { st.window_s.min(span / 2.0) } else { st.window_s.min(span) };
    let wins: Vec<(usize, usize)> = if drift {
        vec![sig.window(oa, oa + wl)?, sig.window(ob - wl, ob)?]
    } else {
        vec![sig.window(oa, oa + wl)?]
    };
    let mut fits = Vec::new();
    for (stage, reach) in [(0, 0.25 + 2e-3 * span), (1, 0.05 + 5.0 * sig.h)] {
        let mut res = Vec::new();
        for &(a, b) in &wins {
            let (ta, tb) = (sig.t(a)?, sig.t(b - 1)?);
            let what = format!("mocap {ta:.2}–{tb:.2} s");
            let r = if stage == 0 && res.is_empty() { 0.25 } else { reach };
            let f = sig.search(m, a, b, -r, r)?;
            check(&f, st, &what)?;
            if f.at_edge {
                return Err(Error::data(format!(
                    "the correlation peak over {what} lies at the edge of the ±{r:.3} s refinement range \
                     (the clock drifts more than 2000 ppm, or the motion differs between the windows)"
                )));
            }
            let c = 0.5 * (ta + tb);
            res.push((c, f.delta, f.r, ta, tb));
        }
        let (a, b) = match res.as_slice() {
            [(c1, d1, ..), (c2, d2, ..)] => {
                let b = (d2 - d1) / (c2 - c1);
                (d1 - b * c1, b)
            }
            [(_, d1, ..)] => (*d1, 0.0),
            _ => (0.0, 0.0),
        };
        m = m.update(a, b);
        fits = res;
    }
    let windows = fits
        .iter()
        .map(|&(c, _, r, ta, tb)| WindowFit {
            start_s: ta,
            end_s: tb,
            offset_s: c - m.to_imu(c),
            peak_correlation: r,
        })
        .collect();
    Ok(ClockFit { mapping: m, drift_estimated: drift, wide, windows })
}
