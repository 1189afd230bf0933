//! Normalised cross-correlation with missing samples, by FFT (rustfft).
//!
//! For a template `a` (length `n_a`, the mocap angular-rate norm over the window) and a
//! longer signal `b` (the IMU rate norm on the same grid), the Pearson correlation at shift
//! `s` is computed over the samples valid in both (`NaN` = missing):
//!
//! `r(s) = (S_ab − S_a S_b / n) / √((S_aa − S_a²/n)(S_bb − S_b²/n))`,
//!
//! where every sum runs over `i` with `a_i` and `b_{i+s}` both valid and `n` counts them.
//! With masks `w_i`, `v_j` each sum is a plain correlation of masked arrays
//! (`S_a = Σ w a · v`, `S_b = Σ w · v b`, …), six in all, each one product of FFTs.
//! Shifts with fewer than `min_overlap` common samples are `NaN`.

use rustfft::FftPlanner;
use rustfft::num_complex::Complex;

/// `r(s)` for `s = 0..=b.len() − a.len()` … up to `shifts` values (pairs `a_i` with `b_{i+s}`).
pub fn masked_ncc(a: &[f64], b: &[f64], shifts: usize, min_overlap: usize) -> Vec<f64> {
    let na = a.len();
    let nb = b.len();
    if na == 0 || nb == 0 || shifts == 0 {
        return vec![f64::NAN; shifts];
    }
    // Circular correlation is linear for s < shifts if the size covers b and a's support
    // never wraps: i + s < size for all i < na, s < shifts.
    let size = (nb.max(na + shifts)).next_power_of_two();
    let mut planner = FftPlanner::<f64>::new();
    let fwd = planner.plan_fft_forward(size);
    let inv = planner.plan_fft_inverse(size);
    let spec = |f: &dyn Fn(usize) -> f64, len: usize| {
        let mut v: Vec<Complex<f64>> =
            (0..size).map(|i| Complex::new(if i < len { f(i) } else { 0.0 }, 0.0)).collect();
        fwd.process(&mut v);
        v
    };
    let ok = |x: f64| x.is_finite();
    let wa = |i: usize| if ok(a[i]) { 1.0 } else { 0.0 };
    let a1 = |i: usize| if ok(a[i]) { a[i] } else { 0.0 };
    let a2 = |i: usize| if ok(a[i]) { a[i] * a[i] } else { 0.0 };
    let vb = |j: usize| if ok(b[j]) { 1.0 } else { 0.0 };
    let b1 = |j: usize| if ok(b[j]) { b[j] } else { 0.0 };
    let b2 = |j: usize| if ok(b[j]) { b[j] * b[j] } else { 0.0 };
    let (fw, fa1, fa2) = (spec(&wa, na), spec(&a1, na), spec(&a2, na));
    let (fv, fb1, fb2) = (spec(&vb, nb), spec(&b1, nb), spec(&b2, nb));
    // corr(x, y)[s] = Σ_i x_i y_{i+s} = IFFT(conj(X)·Y)[s] / size.
    let corr = |x: &[Complex<f64>], y: &[Complex<f64>]| {
        let mut p: Vec<Complex<f64>> = x.iter().zip(y).map(|(u, v)| u.conj() * v).collect();
        inv.process(&mut p);
        p.truncate(shifts);
        p.into_iter().map(|c| c.re / size as f64).collect::<Vec<f64>>()
    };
    let n = corr(&fw, &fv);
    let sa = corr(&fa1, &fv);
    let saa = corr(&fa2, &fv);
    let sb = corr(&fw, &fb1);
    let sbb = corr(&fw, &fb2);
    let sab = corr(&fa1, &fb1);
    (0..shifts)
        .map(|s| {
            let cnt = n[s].round();
            if cnt < min_overlap.max(3) as f64 {
                return f64::NAN;
            }
            let va = saa[s] - sa[s] * sa[s] / cnt;
            let vb = sbb[s] - sb[s] * sb[s] / cnt;
            let cov = sab[s] - sa[s] * sb[s] / cnt;
            // Relative floor: FFT round-off leaves ~1e-13 of the energy in a constant signal.
            let floor_a = 1e-9 * saa[s].abs().max(f64::MIN_POSITIVE);
            let floor_b = 1e-9 * sbb[s].abs().max(f64::MIN_POSITIVE);
            if va <= floor_a || vb <= floor_b {
                return f64::NAN;
            }
            (cov / (va * vb).sqrt()).clamp(-1.0, 1.0)
        })
        .collect()
}

/// The best peak of a correlation curve and its strongest rival.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// Index of the highest value, refined below one step by a parabola through it and its
    /// two neighbours (`δ = (r₋ − r₊) / (2 (r₋ − 2 r₀ + r₊))`, clamped to ±0.5).
    pub pos: f64,
    /// Index of the highest value (unrefined).
    pub index: usize,
    /// Value at the highest index.
    pub r: f64,
    /// Highest local maximum outside the main lobe (the lobe ends at the first local
    /// minimum on each side, and at least `min_sep` steps away), with its index.
    pub second: Option<(usize, f64)>,
}

/// Highest finite value of `r`, refined; `None` when no value is finite.
pub fn find_peak(r: &[f64], min_sep: usize) -> Option<Peak> {
    let (index, &rmax) =
        r.iter().enumerate().filter(|(_, v)| v.is_finite()).max_by(|a, b| a.1.total_cmp(b.1))?;
    let at = |i: usize| r.get(i).copied().filter(|v| v.is_finite());
    let pos = match (index.checked_sub(1).and_then(at), at(index + 1)) {
        (Some(rm), Some(rp)) => {
            let den = rm - 2.0 * rmax + rp;
            let d = if den < 0.0 { 0.5 * (rm - rp) / den } else { 0.0 };
            index as f64 + d.clamp(-0.5, 0.5)
        }
        _ => index as f64,
    };
    // Main lobe: walk down on each side while the curve keeps falling.
    let mut lo = index;
    while lo > 0 && (index - lo < min_sep || matches!((at(lo - 1), at(lo)), (Some(p), Some(c)) if p <= c)) {
        lo -= 1;
    }
    let mut hi = index;
    while hi + 1 < r.len()
        && (hi - index < min_sep || matches!((at(hi + 1), at(hi)), (Some(p), Some(c)) if p <= c))
    {
        hi += 1;
    }
    let is_local_max = |i: usize| {
        let v = r[i];
        v.is_finite() && at(i.wrapping_sub(1)).is_none_or(|p| p <= v) && at(i + 1).is_none_or(|p| p <= v)
    };
    let second = (0..r.len())
        .filter(|&i| (i < lo || i > hi) && is_local_max(i))
        .map(|i| (i, r[i]))
        .max_by(|a, b| a.1.total_cmp(&b.1));
    Some(Peak { pos, index, r: rmax, second })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(a: &[f64], b: &[f64], s: usize) -> f64 {
        let pairs: Vec<(f64, f64)> = (0..a.len())
            .filter_map(|i| b.get(i + s).map(|&y| (a[i], y)))
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect();
        let n = pairs.len() as f64;
        let ma = pairs.iter().map(|p| p.0).sum::<f64>() / n;
        let mb = pairs.iter().map(|p| p.1).sum::<f64>() / n;
        let cov: f64 = pairs.iter().map(|p| (p.0 - ma) * (p.1 - mb)).sum();
        let va: f64 = pairs.iter().map(|p| (p.0 - ma).powi(2)).sum();
        let vb: f64 = pairs.iter().map(|p| (p.1 - mb).powi(2)).sum();
        cov / (va * vb).sqrt()
    }

    fn sig(i: usize) -> f64 {
        let x = i as f64 * 0.01;
        (3.1 * x).sin().abs() + 0.5 * (7.3 * x + 1.0).sin() * (0.7 * x).cos() + 0.2 * (19.0 * x).sin()
    }

    #[test]
    fn equals_pearson_on_the_valid_pairs() {
        let mut b: Vec<f64> = (0..700).map(sig).collect();
        let mut a: Vec<f64> = b[123..423].to_vec();
        a[10] = f64::NAN;
        a[200] = f64::NAN;
        b[300] = f64::NAN;
        b[650..].iter_mut().for_each(|v| *v = f64::NAN);
        let r = masked_ncc(&a, &b, 401, 100);
        for s in [0, 50, 122, 123, 124, 300, 400] {
            let want = naive(&a, &b, s);
            assert!((r[s] - want).abs() < 1e-9, "s={s}: {} vs {want}", r[s]);
        }
        assert!((r[123] - 1.0).abs() < 1e-12);
        let p = find_peak(&r, 5).unwrap();
        assert_eq!(p.index, 123);
    }

    #[test]
    fn too_little_overlap_is_nan() {
        let b: Vec<f64> = (0..200).map(sig).collect();
        let a: Vec<f64> = (0..100).map(sig).collect();
        let r = masked_ncc(&a, &b, 150, 80);
        assert!(r[0].is_finite() && r[120].is_finite() && r[121].is_nan() && r[149].is_nan());
    }

    #[test]
    fn parabolic_refinement_finds_the_vertex() {
        // r = 1 − (i − 7.3)²/100 sampled at integers: vertex at 7.3 exactly.
        let r: Vec<f64> = (0..15).map(|i| 1.0 - (i as f64 - 7.3).powi(2) / 100.0).collect();
        let p = find_peak(&r, 1).unwrap();
        assert_eq!(p.index, 7);
        assert!((p.pos - 7.3).abs() < 1e-12);
        assert!(p.second.is_none());
    }

    #[test]
    fn a_rival_peak_is_reported() {
        let r: Vec<f64> = (0..200)
            .map(|i| {
                let x = i as f64;
                0.9 * (-(x - 50.0).powi(2) / 20.0).exp() + 0.85 * (-(x - 150.0).powi(2) / 20.0).exp()
            })
            .collect();
        let p = find_peak(&r, 3).unwrap();
        assert_eq!(p.index, 50);
        let (i2, r2) = p.second.unwrap();
        assert_eq!(i2, 150);
        assert!((r2 - 0.85).abs() < 1e-9);
    }
}
