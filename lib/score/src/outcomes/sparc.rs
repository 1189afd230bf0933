//! Spectral arc length (SPARC) of a speed profile: Balasubramanian, Melendez-Calderon,
//! Roby-Brami & Burdet 2015, "On the analysis of movement smoothness", J NeuroEng Rehabil
//! 12:112, eqs. (5)–(6), with the paper's recommended parameters: cut-off ω̄_c = 10 Hz,
//! amplitude threshold V̄ = 0.05, zero padding of 4 (the FFT length is
//! 2^(⌈log₂ N⌉ + 4) for N samples).
//!
//! SPARC = −∫₀^{ω_c} √((1/ω_c)² + (dV̂/dω)²) dω, with V̂(ω) = V(ω)/V(0) the Fourier magnitude
//! of the speed normalised by its value at zero (its maximum for a non-negative profile) and
//! the adaptive cut-off ω_c = min{ω̄_c, min{ω : V̂(r) < V̄ ∀ r > ω}}; discretised on the FFT
//! bins from the first to the last bin at or above V̄ within [0, ω̄_c] as
//! −Σ √((Δf / (f_last − f_first))² + ΔV̂²). Values are negative; closer to 0 is smoother
//! (a 1 s minimum-jerk reach at 100 Hz gives −1.406).

use rustfft::FftPlanner;
use rustfft::num_complex::Complex;

/// Maximum cut-off frequency ω̄_c (Hz).
pub const FC_HZ: f64 = 10.0;
/// Amplitude threshold V̄ of the normalised spectrum.
pub const AMP_THRESHOLD: f64 = 0.05;
/// Zero-padding level.
pub const PAD_LEVEL: u32 = 4;

/// SPARC of `speed` (m/s) sampled at `fs_hz`; NaN when it cannot be computed.
pub fn sparc(speed: &[f64], fs_hz: f64) -> f64 {
    let n = speed.len();
    if n < 2 || !(fs_hz.is_finite() && fs_hz > 0.0) || speed.iter().any(|v| !v.is_finite()) {
        return f64::NAN;
    }
    let nfft = 1usize << ((n as f64).log2().ceil() as u32 + PAD_LEVEL);
    let mut buf: Vec<Complex<f64>> = speed.iter().map(|&v| Complex::new(v, 0.0)).collect();
    buf.resize(nfft, Complex::new(0.0, 0.0));
    FftPlanner::new().plan_fft_forward(nfft).process(&mut buf);
    let mag: Vec<f64> = buf.iter().map(|c| c.norm()).collect();
    let max = mag.iter().copied().fold(0.0, f64::max);
    if max <= 0.0 {
        return f64::NAN;
    }
    let df = fs_hz / nfft as f64;
    // Bins within [0, ω̄_c].
    let band: Vec<(f64, f64)> =
        (0..nfft).map(|k| (k as f64 * df, mag[k] / max)).take_while(|(f, _)| *f <= FC_HZ).collect();
    let above: Vec<usize> = (0..band.len()).filter(|&k| band[k].1 >= AMP_THRESHOLD).collect();
    let (Some(&a), Some(&b)) = (above.first(), above.last()) else {
        return f64::NAN;
    };
    let sel = &band[a..=b];
    let span = sel[sel.len() - 1].0 - sel[0].0;
    if sel.len() < 2 || span <= 0.0 {
        return f64::NAN;
    }
    -sel.windows(2)
        .map(|w| (((w[1].0 - w[0].0) / span).powi(2) + (w[1].1 - w[0].1).powi(2)).sqrt())
        .sum::<f64>()
}
