//! Zero-phase Butterworth low-pass filtering (SciPy `butter(..., output="sos")` +
//! `sosfiltfilt`, through `sci-rs`, which matches SciPy to about 12 digits).
//!
//! Order convention: `order` is the order of the designed filter; the forward-backward pass
//! doubles the effective order and squares the magnitude response, so the -3 dB point of
//! the zero-phase result lies below `cutoff_hz` (the -6 dB point is at `cutoff_hz`). The
//! thesis's "2nd-order Butterworth at 6 Hz" is `order = 2, cutoff_hz = 6` here.
//! MATLAB's `filtfilt` pads the edges differently, so the first and last ~3·(2·sections+1)
//! samples differ slightly from MATLAB output.
//!
//! [`Lowpass::filtfilt`] filters a signal held in memory; [`zerophase`] gives the same bits
//! on signals of any length in bounded memory (the forward pass spilled to a temporary file).

pub mod zerophase;

use sci_rs::signal::filter::design::{DigitalFilter, FilterBandType, FilterOutputType, Sos, butter_dyn};
use sci_rs::signal::filter::sosfiltfilt_dyn;

use imutraj_core::error::{Error, Result};

/// A designed low-pass filter, applied forward and backward.
#[derive(Debug, Clone)]
pub struct Lowpass {
    sos: Vec<Sos<f64>>,
    order: usize,
    cutoff_hz: f64,
}

impl Lowpass {
    /// Design an `order`-th order Butterworth low-pass at `cutoff_hz` for data sampled at `fs_hz`.
    pub fn butter(order: usize, cutoff_hz: f64, fs_hz: f64) -> Result<Self> {
        if order == 0 || order > 12 {
            return Err(Error::usage(format!("filter order must be 1..=12, got {order}")));
        }
        if !(fs_hz.is_finite() && fs_hz > 0.0) {
            return Err(Error::usage(format!("sampling rate must be positive, got {fs_hz} Hz")));
        }
        if !(cutoff_hz.is_finite() && cutoff_hz > 0.0 && cutoff_hz < fs_hz / 2.0) {
            return Err(Error::usage(format!(
                "cut-off {cutoff_hz} Hz must be between 0 and the Nyquist frequency {} Hz",
                fs_hz / 2.0
            )));
        }
        let f = butter_dyn(
            order,
            vec![cutoff_hz],
            Some(FilterBandType::Lowpass),
            Some(false),
            Some(FilterOutputType::Sos),
            Some(fs_hz),
        );
        match f {
            DigitalFilter::Sos(s) => Ok(Lowpass { sos: s.sos, order, cutoff_hz }),
            _ => Err(Error::usage("filter design did not return second-order sections")),
        }
    }

    /// Fewest samples `filtfilt` accepts (SciPy's default pad length plus one).
    pub fn min_len(&self) -> usize {
        3 * (2 * self.sos.len() + 1) + 1
    }

    pub fn order(&self) -> usize {
        self.order
    }

    pub fn cutoff_hz(&self) -> f64 {
        self.cutoff_hz
    }

    /// The designed second-order sections (for the streaming [`zerophase`]).
    pub fn sections(&self) -> &[Sos<f64>] {
        &self.sos
    }

    /// Zero-phase filtering of one finite signal. Too short a signal is an error (SciPy
    /// raises too); NaN must be filled by the caller first.
    pub fn filtfilt(&self, x: &[f64]) -> Result<Vec<f64>> {
        if x.len() < self.min_len() {
            return Err(Error::data(format!(
                "{} samples are too few to filter (at least {} needed)",
                x.len(),
                self.min_len()
            )));
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(Error::data(format!("sample {} is not finite; fill gaps before filtering", i + 1)));
        }
        Ok(sosfiltfilt_dyn(x.iter(), &self.sos))
    }

    /// Filter each column of a series of 3-vectors.
    pub fn filtfilt3(&self, x: &[[f64; 3]]) -> Result<Vec<[f64; 3]>> {
        let mut out = vec![[0.0; 3]; x.len()];
        for k in 0..3 {
            let col: Vec<f64> = x.iter().map(|v| v[k]).collect();
            for (o, v) in out.iter_mut().zip(self.filtfilt(&col)?) {
                o[k] = v;
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The test signal of the SciPy reference values: `n` samples at 100 Hz of
    /// sin(2π·1.3·t) + 0.5·cos(2π·17·t) + 0.1·t.
    pub(crate) fn signal_n(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let t = i as f64 / 100.0;
                (2.0 * std::f64::consts::PI * 1.3 * t).sin()
                    + 0.5 * (2.0 * std::f64::consts::PI * 17.0 * t).cos()
                    + 0.1 * t
            })
            .collect()
    }

    /// A SciPy reference case: order, cut-off (Hz, fs = 100 Hz), samples of [`signal_n`],
    /// `(index, value)` of the zero-phase output.
    pub(crate) type ScipyCase = (usize, f64, usize, &'static [(usize, f64)]);

    /// Reference values: SciPy 1.17.1, computed once with
    /// `sosfiltfilt(butter(N, fc, fs=100, output="sos"), signal_n(n))`: 60 samples; and 16
    /// (N = 4: the shortest signal SciPy accepts, "must be greater than padlen, which is 15",
    /// = `Lowpass::min_len`); N = 3 has a first-order section (b₂ = a₂ = 0), so SciPy pads 12
    /// samples, not 15. Used here and by the streaming filter's tests (`zerophase`).
    pub(crate) const SCIPY: [ScipyCase; 4] = [
        (
            2,
            6.0,
            60,
            &[
                (0, 0.4747736458760806),
                (7, 0.5151231642394857),
                (30, 0.6703302122989641),
                (59, -0.45539561097540454),
            ],
        ),
        (
            4,
            1.5,
            60,
            &[
                (0, 0.6378034179037678),
                (7, 0.7023145764916572),
                (30, 0.41905879575687127),
                (59, -0.1614150628967432),
            ],
        ),
        (4, 1.5, 16, &[(0, 0.4650613919961871), (8, 0.4681605752376094), (15, 0.469750127995173)]),
        (
            3,
            10.0,
            60,
            &[
                (0, 0.4959843212699483),
                (7, 0.533411453074787),
                (30, 0.6782048824634778),
                (59, -0.44000977115539),
            ],
        ),
    ];

    /// `|got − want| ≤ 1e-12 · max(1, |want|)` (sci-rs matches SciPy to about 12 digits).
    pub(crate) fn close_to_scipy(got: f64, want: f64) -> bool {
        (got - want).abs() <= 1e-12 * want.abs().max(1.0)
    }

    #[test]
    fn matches_scipy() {
        for (order, fc, n, want) in SCIPY {
            let y = Lowpass::butter(order, fc, 100.0).unwrap().filtfilt(&signal_n(n)).unwrap();
            for &(i, w) in want {
                assert!(close_to_scipy(y[i], w), "N {order} n {n}: y[{i}] = {} want {w}", y[i]);
            }
        }
    }

    #[test]
    fn refuses_bad_designs_and_short_signals() {
        assert!(Lowpass::butter(2, 60.0, 100.0).is_err());
        assert!(Lowpass::butter(0, 6.0, 100.0).is_err());
        let f = Lowpass::butter(2, 6.0, 100.0).unwrap();
        assert!(f.filtfilt(&[1.0; 5]).is_err());
        assert!(f.filtfilt(&[f64::NAN; 50]).is_err());
    }
}
