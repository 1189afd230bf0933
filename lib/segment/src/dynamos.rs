//! DynAMoS thresholding (Dotti et al., Sensors 2024, 24(18):6119, §2.3; `preprocess` and
//! `dynamos` of `myDynAMoS.m`, github Biolab-PoliTO/DynAMoS).
//!
//! Each gyroscope axis is low-pass filtered (Butterworth, 4th order, 1.5 Hz, zero-phase:
//! MATLAB `filtfilt(butter(4, 1.5/(fs/2)))`), Ω is the norm of the filtered angular
//! velocity, a sample moves when Ω is strictly above the threshold
//! Th = 0.11 · max Ω (paper §2.3, README "Th_DynAMoS = 0.11 Ω_max") or, as the thesis
//! describes it, Otsu's threshold on Ω; runs of moving samples are the movements.
//!
//! Fixes to the published code: `dynamos` passes the undefined `stasp` to `intervals`
//! (it must be the binary string `binonoff`), and `ints_correction` is the code's only
//! way to return `onoff`, which `myDynAMoS` never assigns to its output; we pass the binary
//! string and return the corrected intervals.

use serde::Serialize;

use super::otsu::otsu;
use super::postprocess::Interval;
use super::series::Series;
use imutraj_core::error::{Error, Result};
use imutraj_math::filter::Lowpass;

/// How the movement threshold on Ω is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "method", rename_all = "lowercase")]
pub enum Threshold {
    /// `factor · max Ω` (0.11 in the paper).
    Fixed { factor: f64 },
    /// Otsu's method on Ω (256 bins, as MATLAB `graythresh`).
    Otsu,
}

impl Default for Threshold {
    fn default() -> Self {
        Threshold::Fixed { factor: 0.11 }
    }
}

impl std::str::FromStr for Threshold {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        if s == "otsu" {
            return Ok(Threshold::Otsu);
        }
        if let Some(v) = s.strip_prefix("fixed:") {
            let factor: f64 = v.parse().map_err(|_| format!("`{v}` is not a number"))?;
            if !(factor > 0.0 && factor < 1.0) {
                return Err(format!("fixed factor must be between 0 and 1, got {factor}"));
            }
            return Ok(Threshold::Fixed { factor });
        }
        Err(format!("unknown threshold `{s}` (fixed:FACTOR or otsu)"))
    }
}

impl Threshold {
    /// The threshold value on `omega` (0 when Ω is identically zero or has one value).
    pub fn value<S: Series + ?Sized>(&self, omega: &S) -> Result<f64> {
        let max = max_of(omega, 0, omega.len())?;
        Ok(match *self {
            Threshold::Fixed { factor } => factor * max,
            Threshold::Otsu => otsu(omega, 256)?.unwrap_or(max),
        })
    }
}

/// `x[lo..hi].fold(0.0, f64::max)`: the largest sample, at least 0 (NaN ignored).
pub fn max_of<S: Series + ?Sized>(x: &S, lo: usize, hi: usize) -> Result<f64> {
    let mut m = 0.0_f64;
    x.scan(lo, hi, &mut |_, v| m = m.max(v))?;
    Ok(m)
}

/// Ω: norm of the zero-phase low-pass filtered angular velocity (rad/s).
///
/// One axis at a time (a column, its filtered copy and Ω alive at once, not all three
/// filtered axes): the squares are summed in the order `(x² + y²) + z²` of the norm, so Ω is
/// bit for bit the norm of the three filtered axes.
pub fn omega(gyr: &[[f64; 3]], lp: &Lowpass) -> Result<Vec<f64>> {
    let mut s = vec![0.0; gyr.len()];
    for k in 0..3 {
        let col: Vec<f64> = gyr.iter().map(|v| v[k]).collect();
        let y = lp.filtfilt(&col)?;
        drop(col);
        for (o, v) in s.iter_mut().zip(y) {
            *o += v * v;
        }
    }
    s.iter_mut().for_each(|o| *o = o.sqrt());
    Ok(s)
}

/// The three axes of `gyr` low-passed by `lp` (forward and backward, as [`omega`]), x y z of
/// each sample in turn (3 per sample): what `--rest-bias` reads.
pub fn axes(gyr: &[[f64; 3]], lp: &Lowpass) -> Result<Vec<f64>> {
    let mut s = vec![0.0; 3 * gyr.len()];
    for k in 0..3 {
        let col: Vec<f64> = gyr.iter().map(|v| v[k]).collect();
        let y = lp.filtfilt(&col)?;
        for (i, v) in y.into_iter().enumerate() {
            s[3 * i + k] = v;
        }
    }
    Ok(s)
}

/// Runs of samples with `x > th` (strictly above), as inclusive index intervals
/// (`intervals` of the reference code). One pass over `x`.
pub fn runs_above<S: Series + ?Sized>(x: &S, th: f64) -> Result<Vec<Interval>> {
    let mut out = Vec::new();
    let mut start = None;
    x.scan(0, x.len(), &mut |i, v| match (v > th, start) {
        (true, None) => start = Some(i),
        (false, Some(s)) => {
            out.push(Interval::new(s, i - 1));
            start = None;
        }
        _ => {}
    })?;
    if let Some(s) = start {
        out.push(Interval::new(s, x.len() - 1));
    }
    Ok(out)
}

/// Boundary refinement (an addition to DynAMoS, off unless `--refine F`): each movement's
/// onset and offset are moved to where Ω crosses `frac` × that movement's own peak,
/// searching outwards (or inwards) from the peak, never past the neighbouring movements.
/// A fixed fraction of the global max crosses late on a low movement and early on a high
/// one; a fraction of the movement's own peak crosses at the same relative time for every
/// movement of the same shape. Boundaries shared by a split are kept.
///
/// Reads Ω of one movement and its surroundings at a time (`omega` may be on disk).
pub fn refine<S: Series + ?Sized>(ints: &[Interval], omega: &S, frac: f64) -> Result<Vec<Interval>> {
    let mut out = ints.to_vec();
    for k in 0..ints.len() {
        let m = ints[k];
        // The peak: the last of equal maxima (as `Iterator::max_by`).
        let mut pk: Option<(usize, f64)> = None;
        omega.scan(m.on, m.off + 1, &mut |i, v| {
            if pk.is_none_or(|(_, b)| v.total_cmp(&b) != std::cmp::Ordering::Less) {
                pk = Some((i, v));
            }
        })?;
        let Some((ipk, peak)) = pk else { continue };
        let level = frac * peak;
        let shared_before = k > 0 && ints[k - 1].off == m.on;
        let shared_after = k + 1 < ints.len() && ints[k + 1].on == m.off;
        if !shared_before {
            // Never before the (already refined) previous movement's offset.
            let lo = if k > 0 { out[k - 1].off + 1 } else { 0 };
            let mut i = ipk;
            while i > lo && omega.get(i - 1)? > level {
                i -= 1;
            }
            // i is the first sample above the level (walking back from the peak).
            out[k].on = i;
        }
        if !shared_after {
            let hi = if k + 1 < ints.len() { ints[k + 1].on - 1 } else { omega.len() - 1 };
            let mut i = ipk;
            while i < hi && omega.get(i + 1)? > level {
                i += 1;
            }
            out[k].off = i;
        }
    }
    Ok(out)
}

/// Sampling rate from the timestamps: 1 / median interval.
pub fn sampling_rate<S: Series + ?Sized>(t: &S) -> Result<f64> {
    if t.len() < 2 {
        return Err(Error::data("fewer than two samples: no sampling rate"));
    }
    Ok(1.0 / median_step(t)?)
}

/// The median step of `t`: element ⌊m / 2⌋ (0-based) of the m = n − 1 steps
/// `t[i + 1] − t[i]` sorted by `f64::total_cmp` (the upper median for an even m), exact,
/// in bounded memory ([`imutraj_math::median::MedianDt`]: passes over `t`). Fewer than two
/// samples: an error.
pub fn median_step<S: Series + ?Sized>(t: &S) -> Result<f64> {
    let steps = |f: &mut dyn FnMut(f64)| -> Result<()> {
        let mut prev = None;
        t.scan(0, t.len(), &mut |_, v| {
            if let Some(p) = prev.replace(v) {
                f(v - p);
            }
        })
    };
    let mut m = imutraj_math::median::MedianDt::default();
    steps(&mut |d| m.push(d))?;
    m.finish(steps)?.ok_or_else(|| Error::data("fewer than two samples: no sampling rate"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_are_strictly_above() {
        let x = [0.0, 0.5, 0.6, 0.5, 0.0, 1.0, 1.0];
        let runs = |x: &[f64], th| runs_above(x, th).unwrap();
        assert_eq!(runs(&x, 0.5), vec![Interval::new(2, 2), Interval::new(5, 6)]);
        assert_eq!(runs(&x, 0.4), vec![Interval::new(1, 3), Interval::new(5, 6)]);
        assert!(runs(&x, 1.0).is_empty());
        assert_eq!(runs(&[2.0, 2.0], 1.0), vec![Interval::new(0, 1)]);
    }

    #[test]
    fn threshold_parsing_and_value() {
        assert_eq!("fixed:0.11".parse::<Threshold>().unwrap(), Threshold::Fixed { factor: 0.11 });
        assert_eq!("otsu".parse::<Threshold>().unwrap(), Threshold::Otsu);
        assert!("fixed:2".parse::<Threshold>().is_err());
        assert!("fixed:x".parse::<Threshold>().is_err());
        assert!("mean".parse::<Threshold>().is_err());
        let w = [0.0, 1.0, 3.0, 2.0];
        assert!((Threshold::default().value(&w[..]).unwrap() - 0.33).abs() < 1e-15);
    }

    #[test]
    fn omega_of_a_constant_rotation_is_its_rate() {
        // A constant angular velocity passes the low-pass unchanged: Ω = |(0.3, 0.4, 0)| = 0.5.
        let lp = Lowpass::butter(4, 1.5, 100.0).unwrap();
        let g = vec![[0.3, 0.4, 0.0]; 200];
        let o = omega(&g, &lp).unwrap();
        assert!(o.iter().all(|v| (v - 0.5).abs() < 1e-9));
    }

    #[test]
    fn refine_moves_boundaries_to_a_fraction_of_each_peak() {
        //            0    1    2    3    4    5    6    7    8    9   10   11
        let x = [0.0, 0.1, 0.3, 1.0, 0.3, 0.1, 0.0, 0.05, 0.2, 0.5, 0.2, 0.0];
        // Movements found above 0.25: 2..4 (peak 1.0) and 9..9 (peak 0.5).
        let ints = [Interval::new(2, 4), Interval::new(9, 9)];
        // 0.2 of each peak: 0.2 for the first → samples above 0.2 around 3: 2..4 (0.3 > 0.2;
        // 0.1 not); 0.1 for the second → above 0.1 around 9: 8..10 (0.2 > 0.1; 0.05 and 0.0 not).
        assert_eq!(refine(&ints, &x[..], 0.2).unwrap(), vec![Interval::new(2, 4), Interval::new(8, 10)]);
        // 0.05: the first grows to 1..5 (0.1 > 0.05; 0.0 is not), the second (level 0.025)
        // to 7..10 (0.05 > 0.025; sample 6 is 0.0, and also the first's new offset is 5).
        assert_eq!(refine(&ints, &x[..], 0.05).unwrap(), vec![Interval::new(1, 5), Interval::new(7, 10)]);
        // A boundary shared by a split stays.
        let split = [Interval::new(2, 3), Interval::new(3, 4)];
        assert_eq!(refine(&split, &x[..], 0.05).unwrap(), vec![Interval::new(1, 3), Interval::new(3, 5)]);
    }

    #[test]
    fn rate_from_median_interval() {
        let t = [0.0, 0.01, 0.02, 0.05, 0.06];
        assert!((sampling_rate(&t[..]).unwrap() - 100.0).abs() < 1e-9);
        assert!(sampling_rate(&[1.0][..]).is_err());
    }

    #[test]
    fn median_step_is_the_sorted_element_of_total_cmp() {
        // Against a sort, on steps of every sign and size (negative, zero, -0.0, tiny, huge,
        // repeated), odd and even counts.
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for n in [2, 3, 4, 5, 10, 11, 1000, 1001] {
            for kind in 0..4 {
                let t: Vec<f64> = (0..n)
                    .map(|i| match kind {
                        0 => i as f64 / 115.0 + rng.random_range(-1e-4..1e-4),
                        1 => rng.random_range(-1e3..1e3),
                        2 => [0.0, -0.0, 1e-300, -1e300, 5.0][i % 5] * (i as f64),
                        _ => (i / 3) as f64,
                    })
                    .collect();
                let mut dt: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
                dt.sort_by(f64::total_cmp);
                let want = dt[dt.len() / 2];
                let got = median_step(&t[..]).unwrap();
                assert_eq!(got.to_bits(), want.to_bits(), "n {n} kind {kind}: {got} vs {want}");
            }
        }
    }
}
