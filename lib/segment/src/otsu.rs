//! Otsu's threshold (Otsu 1979, IEEE Trans. SMC 9(1):62–66) on a 1-D signal, the
//! threshold the thesis names for DynAMoS (`--threshold otsu`).
//!
//! The values are binned into `bins` equal bins over `[min, max]`; with p_i the bin
//! probabilities and c_i the bin centres, for every split after bin k
//! ω(k) = Σ_{i≤k} p_i, μ(k) = Σ_{i≤k} p_i c_i, μ_T = μ(L−1) and the between-class variance is
//! σ_B²(k) = (μ_T ω(k) − μ(k))² / (ω(k)(1 − ω(k)))   (Otsu 1979, eq. 18).
//! The threshold is the upper edge of bin k*, k* = argmax σ_B²; when several k reach the
//! maximum their mean is taken (as MATLAB's `graythresh` does), so a run of empty bins
//! between two classes puts the threshold in its middle.

use super::series::Series;
use imutraj_core::error::Result;

/// Otsu threshold of `x` with `bins` histogram bins (MATLAB `graythresh` uses 256).
/// Returns `None` when fewer than two distinct finite values exist (no two classes).
/// Two passes over `x` (range, then histogram): `x` may be a series on disk.
pub fn otsu<S: Series + ?Sized>(x: &S, bins: usize) -> Result<Option<f64>> {
    let bins = bins.max(2);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    x.scan(0, x.len(), &mut |_, v| {
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    })?;
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return Ok(None);
    }
    let w = (hi - lo) / bins as f64;
    let mut counts = vec![0usize; bins];
    let mut n = 0usize;
    x.scan(0, x.len(), &mut |_, v| {
        if v.is_finite() {
            let b = (((v - lo) / w) as usize).min(bins - 1);
            counts[b] += 1;
            n += 1;
        }
    })?;
    Ok(from_counts(&counts, n, lo, w))
}

/// The threshold from the histogram: `counts` of `n` values in bins of width `w` from `lo`.
fn from_counts(counts: &[usize], n: usize, lo: f64, w: f64) -> Option<f64> {
    let bins = counts.len();
    let n = n as f64;
    let centre = |i: usize| lo + (i as f64 + 0.5) * w;
    let mu_t: f64 = counts.iter().enumerate().map(|(i, &c)| c as f64 / n * centre(i)).sum();
    let (mut omega, mut mu) = (0.0, 0.0);
    let mut best = f64::NEG_INFINITY;
    let mut argmax: Vec<usize> = Vec::new();
    for (k, &c) in counts.iter().enumerate().take(bins - 1) {
        let p = c as f64 / n;
        omega += p;
        mu += p * centre(k);
        let den = omega * (1.0 - omega);
        if den <= 1e-15 {
            continue;
        }
        let s = (mu_t * omega - mu).powi(2) / den;
        // Relative tolerance so that ties computed along different sums still tie.
        if s > best * (1.0 + 1e-12) + 1e-300 {
            best = s;
            argmax.clear();
            argmax.push(k);
        } else if (s - best).abs() <= best.abs() * 1e-12 {
            argmax.push(k);
        }
    }
    if argmax.is_empty() {
        return None;
    }
    let k = argmax.iter().sum::<usize>() as f64 / argmax.len() as f64;
    Some(lo + (k + 1.0) * w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_case_with_a_tie() {
        // 4 bins over [0, 4] (width 1, centres 0.5 1.5 2.5 3.5); data 0,0,0,1,3.5,4 gives
        // counts [3,1,0,2], p = [1/2, 1/6, 0, 1/3], μ_T = 0.25 + 0.25 + 0 + 3.5/3 = 5/3.
        // k=0: ω=1/2, μ=1/4: (5/6 − 1/4)² / (1/4) = (7/12)²·4 = 1.3611
        // k=1: ω=2/3, μ=1/2: (10/9 − 1/2)² / (2/9) = (11/18)²·9/2 = 1.6806
        // k=2: the empty bin changes nothing: 1.6806 (tie with k=1)
        // mean of the tied k = 1.5 → threshold = 0 + (1.5 + 1)·1 = 2.5.
        let x = [0.0, 0.0, 0.0, 1.0, 3.5, 4.0];
        let th = otsu(&x[..], 4).unwrap().unwrap();
        assert!((th - 2.5).abs() < 1e-12, "{th}");
    }

    #[test]
    fn single_maximum() {
        // 2 bins over [0, 1]: only k = 0 is a candidate → threshold at the bin edge 0.5.
        let th = otsu(&[0.0, 0.1, 0.9, 1.0][..], 2).unwrap().unwrap();
        assert!((th - 0.5).abs() < 1e-12);
        // Bimodal signal with 256 bins: the threshold separates the two clusters.
        let mut x: Vec<f64> = (0..500).map(|i| 0.02 + 0.01 * ((i % 7) as f64)).collect();
        x.extend((0..200).map(|i| 2.0 + 0.05 * ((i % 11) as f64)));
        let th = otsu(&x[..], 256).unwrap().unwrap();
        assert!(th > 0.08 && th < 2.0, "{th}");
    }

    #[test]
    fn degenerate_inputs() {
        assert_eq!(otsu(&[][..], 256).unwrap(), None);
        assert_eq!(otsu(&[1.0, 1.0][..], 256).unwrap(), None);
        assert_eq!(otsu(&[f64::NAN, 2.0][..], 256).unwrap(), None);
    }
}
