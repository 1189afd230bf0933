//! Movement edges from a rest detector with hysteresis (`--rest-edges K`, an addition to
//! DynAMoS, off by default).
//!
//! Why: DynAMoS detects a movement where Ω (1.5 Hz) exceeds 11 % of the recording's peak;
//! its onset and offset are where that high threshold is crossed, late on the rising edge
//! and early on the falling one (hundreds of ms on real drinking movements, whose ends
//! creep). The thesis's own remedy for its subject 6 (§3.5) is "reducing the norm velocity
//! threshold used for starting and end point segmentation". Lowering the detection
//! threshold itself would also detect the creeping of the rests as movements; hysteresis
//! keeps the two apart: a movement is *detected* above the DynAMoS threshold, and its
//! *edges* are where the wrist comes back to rest, i.e. where Ω_e falls to K times the
//! rest floor:
//!
//! - Ω_e = ‖ω_f‖ with ω_f the gyroscope low-passed at `cutoff_hz` (4th-order Butterworth,
//!   zero phase, like Ω but with a higher cut-off: the 1.5 Hz filter of Ω spreads a
//!   movement's start over ≈ ±0.3 s, which would move a low-level crossing early);
//! - the rest floor f is the median of Ω_e over the samples of the region that are below
//!   the DynAMoS threshold (the rests and holds, which dominate any recording of the
//!   protocol: ≈ 4 s static between phases, thesis §3.2.1), from a 1 %-wide logarithmic
//!   histogram (bounded memory; the value is the geometric centre of the median's bin);
//! - the level is K · f, but at least 1e-4 · max Ω (a noiseless input has f = 0);
//! - each detected run is widened, sample by sample outwards, while Ω_e > the level; runs that
//!   then touch or overlap are one movement (the rest between them never came back to the
//!   floor).
//!
//! A movement's onset is thus the first sample of the run of Ω_e > K · f that contains it,
//! its offset the last: exactly the crossings of K · f, which a test checks on an analytic
//! profile whose crossings are known in closed form.

use super::postprocess::Interval;
use super::series::Series;
use imutraj_core::error::Result;

/// Parameters of the rest-edge detector.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Edges {
    /// Edge level, as a multiple K of the rest floor of Ω_e.
    pub factor: f64,
    /// Low-pass cut-off of Ω_e, Hz.
    pub cutoff_hz: f64,
    /// Measure Ω_e from the gyroscope less its residual bias at the neighbouring rests
    /// ([`RestBias`], `--rest-bias`); `None`: Ω_e = ‖ω_f‖ (and not in the report, so that
    /// the reports of `--rest-edges` alone are unchanged).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias: Option<RestBias>,
}

impl Default for Edges {
    fn default() -> Self {
        Edges { factor: 3.0, cutoff_hz: 5.0, bias: None }
    }
}

/// Where the residual gyroscope bias of a rest is measured (`--rest-bias`): the per-axis
/// median of ω_f over a window of the rest beside each edge, `guard_s` away from the detected
/// movement (whose start the detection found late by up to ≈ 0.3 s) and from the movement on
/// the other side of the rest, at most `window_s` long.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RestBias {
    /// Distance of the window from the detected movements, s.
    pub guard_s: f64,
    /// Longest window, s.
    pub window_s: f64,
}

impl Default for RestBias {
    fn default() -> Self {
        RestBias { guard_s: 0.5, window_s: 1.5 }
    }
}

/// The least edge level, as a fraction of max Ω: a noiseless input (Ω exactly 0 at rest)
/// has no floor, and the tails of the filter would then join every movement.
pub const MIN_LEVEL_OF_MAX: f64 = 1e-4;

/// The edge level: K × the rest floor, at least [`MIN_LEVEL_OF_MAX`] × max Ω (rad/s).
pub fn level(factor: f64, floor: f64, omega_max: f64) -> f64 {
    (factor * floor).max(MIN_LEVEL_OF_MAX * omega_max)
}

/// Histogram of the floor: bins of ratio 1.01 from 1e-7 rad/s up (≈ 2 500 bins to 10 rad/s).
const FLOOR_LO: f64 = 1e-7;
const FLOOR_RATIO: f64 = 1.01;
const FLOOR_BINS: usize = 2600;

/// The rest floor: the median of `omega_e[i]` over the samples `lo..hi` with
/// `omega[i] <= th` (below the movement threshold), to within a bin (1 %); `None` when no
/// such sample exists. Values below 1e-7 rad/s count in the first bin, above the last in
/// the last.
pub fn rest_floor<O: Series + ?Sized, E: Series + ?Sized>(
    omega: &O,
    omega_e: &E,
    th: f64,
    lo: usize,
    hi: usize,
) -> Result<Option<f64>> {
    let mut bins = vec![0u64; FLOOR_BINS];
    let mut count = 0u64;
    let ln_r = FLOOR_RATIO.ln();
    let mut below = Vec::with_capacity(4096);
    // Ω and Ω_e are scanned block by block: the indices below the threshold of a block of Ω,
    // then Ω_e at those indices.
    let mut start = lo;
    while start < hi.min(omega.len()) {
        let end = (start + 4096).min(hi).min(omega.len());
        below.clear();
        omega.scan(start, end, &mut |i, v| {
            if v <= th {
                below.push(i);
            }
        })?;
        for &i in &below {
            let v = omega_e.get(i)?;
            let b = if v.is_finite() && v > FLOOR_LO {
                (((v / FLOOR_LO).ln() / ln_r) as usize).min(FLOOR_BINS - 1)
            } else {
                0
            };
            bins[b] += 1;
            count += 1;
        }
        start = end;
    }
    if count == 0 {
        return Ok(None);
    }
    // The bin of the ⌈count/2⌉-th smallest value.
    let want = count.div_ceil(2);
    let mut acc = 0u64;
    for (b, &c) in bins.iter().enumerate() {
        acc += c;
        if acc >= want {
            return Ok(Some(FLOOR_LO * FLOOR_RATIO.powf(b as f64 + 0.5)));
        }
    }
    Ok(None)
}

/// A 1 %-wide logarithmic histogram of positive values (the rest floor's; bounded memory).
struct LogHist {
    bins: Vec<u64>,
    count: u64,
}

impl LogHist {
    fn new() -> LogHist {
        LogHist { bins: vec![0u64; FLOOR_BINS], count: 0 }
    }
    fn push(&mut self, v: f64) {
        let b = if v.is_finite() && v > FLOOR_LO {
            (((v / FLOOR_LO).ln() / FLOOR_RATIO.ln()) as usize).min(FLOOR_BINS - 1)
        } else {
            0
        };
        self.bins[b] += 1;
        self.count += 1;
    }
    /// The geometric centre of the bin of the ⌈count/2⌉-th smallest value; `None` when empty.
    fn median(&self) -> Option<f64> {
        let want = self.count.div_ceil(2);
        let mut acc = 0u64;
        for (b, &c) in self.bins.iter().enumerate() {
            acc += c;
            if self.count > 0 && acc >= want {
                return Some(FLOOR_LO * FLOOR_RATIO.powf(b as f64 + 0.5));
            }
        }
        None
    }
}

/// The fewest samples of a window of [`widen_debiased`].
pub const MIN_WINDOW: usize = 5;

/// The rest edges on the gyroscope less its residual bias (`--rest-bias`).
///
/// Why: a gyroscope calibrated before the session keeps a residual bias b (its turn-on bias
/// differs from the calibration session's: ≈ 0.02 rad/s on the `bluebuddy` sensor, 40 times
/// its noise), so at rest ‖ω_f‖ = ‖b‖ and the floor of [`rest_floor`] is the bias, not the
/// noise. A movement starting at ω ≪ ‖b‖ then changes ‖b + ω‖ by b̂·ω only (nothing when
/// ω ⟂ b, less when it is against b), and K · f is crossed 0.1–0.15 s after the true onset.
/// Measuring the deviation from the rest itself, d(i) = ‖ω_f(i) − b‖, with b the
/// per-axis median of ω_f over the rest beside the edge ([`RestBias`]), takes the floor down
/// to the noise (≈ 5·10⁻⁴ rad/s at 6 Hz there) and the crossing to within tens of ms.
///
/// `axes` holds ω_f at the edge cut-off, x y z of each sample in turn (3 per sample);
/// `runs` the detected movements inside `lo..hi` (sorted, disjoint). The bias of each rest
/// is measured twice, in a window beside the movement after it (for its onset) and beside
/// the movement before it (for its offset); a gap too short for a window of [`MIN_WINDOW`]
/// samples outside the guards is not measured (it is no rest: often the dip inside one
/// movement, and its "bias" would be the movement's velocity); an edge without a measure
/// uses the other edge's bias, and a movement with neither keeps its detected edges. The floor f is the
/// median of d over all the windows; the level max(K f, 1e-4 max Ω). Each run is widened
/// while d > level, and a run in which d never exceeds the level is dropped (at the edge
/// cut-off nothing moves there: the pre- and post-ringing of the 1.5 Hz filter of Ω around a
/// fast movement, which crosses a low threshold for a few samples). Returns the movements
/// and the floor (`None` without any window).
#[allow(clippy::too_many_arguments)]
pub fn widen_debiased<A: Series + ?Sized>(
    runs: &[Interval],
    axes: &A,
    fs_hz: f64,
    lo: usize,
    hi: usize,
    factor: f64,
    omega_max: f64,
    bias: RestBias,
) -> Result<(Vec<Interval>, Option<f64>)> {
    let n = axes.len() / 3;
    if n == 0 || runs.is_empty() {
        return Ok((vec![], None));
    }
    let hi = hi.min(n);
    let guard = (bias.guard_s * fs_hz).round().max(0.0) as usize;
    let width = ((bias.window_s * fs_hz).round() as usize).max(1);
    let get = |i: usize| axis_sample(axes, i);
    // The window [a, b) of the rest (gap_lo, gap_hi) (exclusive bounds: the samples of the
    // movements on either side) on the side `near_end` (true: beside gap_hi).
    let window = |gap_lo: Option<usize>, gap_hi: Option<usize>, near_end: bool| -> (usize, usize) {
        let a0 = gap_lo.map_or(lo, |x| x + 1);
        let b0 = gap_hi.unwrap_or(hi);
        if b0 <= a0 {
            return (a0, a0);
        }
        let (a, b) = (a0 + guard, b0.saturating_sub(guard));
        if b < a + MIN_WINDOW {
            // Too short to be a rest (often the dip inside one movement): no measure.
            return (a0, a0);
        }
        if near_end { (a.max(b.saturating_sub(width)), b) } else { (a, b.min(a + width)) }
    };
    let mut hist = LogHist::new();
    // Per-axis median of the window, and its deviations into the floor's histogram.
    let mut measure = |(a, b): (usize, usize)| -> Result<Option<[f64; 3]>> {
        if b <= a {
            return Ok(None);
        }
        let v = axis_samples(axes, a, b)?;
        let m = axis_median(&v);
        for x in &v {
            hist.push(dev(x, &m));
        }
        Ok(Some(m))
    };
    let mut sides = Vec::with_capacity(runs.len());
    for (k, r) in runs.iter().enumerate() {
        let prev = k.checked_sub(1).map(|j| runs[j].off);
        let next = runs.get(k + 1).map(|x| x.on);
        let before = measure(window(prev, Some(r.on), true))?;
        let after = measure(window(Some(r.off), next, false))?;
        sides.push((before, after));
    }
    let Some(floor) = hist.median() else {
        return Ok((runs.to_vec(), None));
    };
    let lv = level(factor, floor, omega_max);
    // A window in a slow part of a movement (below the threshold for over 2 guards) measures
    // the movement, not the bias, and a walk against it never stops: the recording's bias
    // b_g, the per-axis median of the windows' (a majority are rests), replaces a window
    // further than the level from it.
    let mut all: Vec<[f64; 3]> = sides.iter().flat_map(|&(b, a)| [b, a]).flatten().collect();
    let global = {
        let mut g = [0.0; 3];
        for (k, gk) in g.iter_mut().enumerate() {
            let mut c: Vec<f64> = all.iter().map(|x| x[k]).collect();
            *gk = median_of(&mut c);
        }
        g
    };
    all.clear();
    let check = |m: Option<[f64; 3]>| m.map(|m| if dev(&m, &global) > lv { global } else { m });
    let sides: Vec<_> = sides
        .into_iter()
        .map(|(b, a)| {
            let (b, a) = (check(b), check(a));
            (b.or(a), a.or(b))
        })
        .collect();
    let mut out: Vec<Interval> = Vec::with_capacity(runs.len());
    for (k, (m, &(before, after))) in runs.iter().zip(&sides).enumerate() {
        let (Some(bb), Some(ba)) = (before, after) else {
            // No rest on either side: kept as detected, joined like any other.
            join(&mut out, *m);
            continue;
        };
        let (mut on, mut off) = (m.on.min(n - 1), m.off.min(n - 1));
        // Dropped when nothing moves at the edge cut-off inside the detected run.
        let mut moves = false;
        for i in on..=off {
            let x = get(i)?;
            if dev(&x, &bb) > lv && dev(&x, &ba) > lv {
                moves = true;
                break;
            }
        }
        if !moves {
            continue;
        }
        let floor_i = out.last().map_or(0, |p| p.off);
        while on > floor_i && dev(&get(on - 1)?, &bb) > lv {
            on -= 1;
        }
        // Never past the next detected movement (reaching it joins the two).
        let next_on = runs.get(k + 1).map_or(n, |x| x.on.min(n));
        while off + 1 < next_on && dev(&get(off + 1)?, &ba) > lv {
            off += 1;
        }
        join(&mut out, Interval::new(on, off));
    }
    Ok((out, Some(floor)))
}

/// Append `m` to `out` (sorted by onset), joined with the last movement when they touch or
/// overlap.
fn join(out: &mut Vec<Interval>, m: Interval) {
    match out.last_mut() {
        Some(p) if m.on <= p.off + 1 => p.off = p.off.max(m.off),
        _ => out.push(m),
    }
}

/// Sample `i` of the three filtered axes (x y z of each sample in turn), rad/s.
pub(crate) fn axis_sample<A: Series + ?Sized>(axes: &A, i: usize) -> Result<[f64; 3]> {
    Ok([axes.get(3 * i)?, axes.get(3 * i + 1)?, axes.get(3 * i + 2)?])
}

/// Samples `a..b` of the three filtered axes.
pub(crate) fn axis_samples<A: Series + ?Sized>(axes: &A, a: usize, b: usize) -> Result<Vec<[f64; 3]>> {
    (a..b).map(|i| axis_sample(axes, i)).collect()
}

/// The per-axis median of `v` (the residual bias of a rest).
pub(crate) fn axis_median(v: &[[f64; 3]]) -> [f64; 3] {
    let mut m = [0.0; 3];
    for (k, mk) in m.iter_mut().enumerate() {
        let mut c: Vec<f64> = v.iter().map(|x| x[k]).collect();
        *mk = median_of(&mut c);
    }
    m
}

/// The median of `c` (mean of the two middle values for an even count; 0 when empty).
pub(crate) fn median_of(c: &mut [f64]) -> f64 {
    c.sort_by(f64::total_cmp);
    let h = c.len() / 2;
    match c.len() {
        0 => 0.0,
        n if n % 2 == 1 => c[h],
        _ => 0.5 * (c[h - 1] + c[h]),
    }
}

/// ‖x − b‖ (rad/s).
pub(crate) fn dev(x: &[f64; 3], b: &[f64; 3]) -> f64 {
    let (p, q, r) = (x[0] - b[0], x[1] - b[1], x[2] - b[2]);
    ((p * p + q * q) + r * r).sqrt()
}

/// Widen each run of `runs` (sorted, disjoint) outwards while `omega_e > level`, then join
/// the runs that touch or overlap. Reads Ω_e around each run's ends only.
pub fn widen<E: Series + ?Sized>(runs: &[Interval], omega_e: &E, level: f64) -> Result<Vec<Interval>> {
    let n = omega_e.len();
    let mut out: Vec<Interval> = Vec::with_capacity(runs.len());
    for m in runs {
        let (mut on, mut off) = (m.on.min(n.saturating_sub(1)), m.off.min(n.saturating_sub(1)));
        // Never walk back into the previous (already widened) movement.
        let floor = out.last().map_or(0, |p| p.off);
        while on > floor && omega_e.get(on - 1)? > level {
            on -= 1;
        }
        while off + 1 < n && omega_e.get(off + 1)? > level {
            off += 1;
        }
        match out.last_mut() {
            Some(p) if on <= p.off + 1 => p.off = p.off.max(off),
            _ => out.push(Interval::new(on, off)),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ω_e(t) = A sin²(π (t − t0) / T) on [t0, t0 + T], 0 elsewhere; the level L is crossed at
    /// t0 + (T/π) asin(√(L/A)) and t0 + T − (T/π) asin(√(L/A)) (closed form).
    fn sin2(fs: f64, n: usize, bumps: &[(f64, f64, f64)]) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let t = i as f64 / fs;
                bumps
                    .iter()
                    .filter(|b| t >= b.0 && t <= b.0 + b.1)
                    .map(|b| b.2 * (std::f64::consts::PI * (t - b.0) / b.1).sin().powi(2))
                    .sum::<f64>()
                    + 1e-4
            })
            .collect()
    }

    #[test]
    fn edges_are_the_crossings_of_the_level_in_closed_form() {
        let fs = 1000.0;
        // Two bumps (A = 2 and 0.5 rad/s, T = 1.5 and 1.0 s), a floor of 1e-4 rad/s.
        let w = sin2(fs, 6000, &[(1.0, 1.5, 2.0), (3.5, 1.0, 0.5)]);
        // Detected above 0.22 rad/s (DynAMoS: 0.11 × 2): runs well inside the bumps.
        let runs = crate::dynamos::runs_above(&w[..], 0.22).unwrap();
        assert_eq!(runs.len(), 2);
        let level = 0.01;
        let got = widen(&runs, &w[..], level).unwrap();
        for (m, (t0, tt, a)) in got.iter().zip([(1.0, 1.5, 2.0), (3.5, 1.0, 0.5)]) {
            // The crossing (of A sin² + 1e-4 > L): sin² = (L − 1e-4) / A.
            let d = tt / std::f64::consts::PI * ((level - 1e-4) / a).sqrt().asin();
            let (on, off) = (t0 + d, t0 + tt - d);
            // Onset: the first sample above the level; offset: the last. Within one sample.
            assert!((m.on as f64 / fs - on).abs() <= 1.0 / fs, "onset {} vs {on}", m.on as f64 / fs);
            assert!((m.off as f64 / fs - off).abs() <= 1.0 / fs, "offset {} vs {off}", m.off as f64 / fs);
        }
        // The floor: the median of the samples below 0.22, most of them 1e-4 (within 1 %).
        let f = rest_floor(&w[..], &w[..], 0.22, 0, w.len()).unwrap().unwrap();
        assert!((f / 1e-4 - 1.0).abs() < 0.01, "{f}");
        assert_eq!(rest_floor(&w[..], &w[..], -1.0, 0, w.len()).unwrap(), None);
    }

    #[test]
    fn runs_joined_when_the_rest_between_never_reaches_the_level() {
        // Two bumps overlapping in their tails: the dip between them is at 2 × 0.5 sin²(π/4)
        // … above 0.01: one movement. Separated by 0.5 s of floor: two.
        let fs = 1000.0;
        let w = sin2(fs, 5000, &[(1.0, 1.0, 0.5), (1.8, 1.0, 0.5)]);
        let runs = crate::dynamos::runs_above(&w[..], 0.3).unwrap();
        assert_eq!(runs.len(), 2);
        assert_eq!(widen(&runs, &w[..], 0.01).unwrap().len(), 1);
        let w = sin2(fs, 5000, &[(1.0, 1.0, 0.5), (2.5, 1.0, 0.5)]);
        let runs = crate::dynamos::runs_above(&w[..], 0.3).unwrap();
        assert_eq!(widen(&runs, &w[..], 0.01).unwrap().len(), 2);
        // Empty input, runs at the very ends: no panic.
        assert!(widen(&[], &w[..], 0.01).unwrap().is_empty());
        let flat = [1.0; 10];
        assert_eq!(widen(&[Interval::new(3, 4)], &flat[..], 0.5).unwrap(), vec![Interval::new(0, 9)]);
    }
}
