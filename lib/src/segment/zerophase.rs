//! Zero-phase low-pass filtering in bounded memory: SciPy's `sosfiltfilt` (the same numbers
//! as [`crate::filter::Lowpass::filtfilt`], bit for bit) on a signal of any length, with the
//! forward pass streamed and spilled to disk.
//!
//! ```
//! use imutraj::filter::Lowpass;
//! use imutraj::segment::spill::Series;
//! use imutraj::segment::zerophase::ZeroPhase;
//! # fn main() -> imutraj::error::Result<()> {
//! let lp = Lowpass::butter(4, 1.5, 115.0)?;
//! let mut zp = ZeroPhase::new(&lp)?;
//! for i in 0..1000 {
//!     zp.push((i as f64 * 0.05).sin())?; // one sample at a time, any number
//! }
//! let y = zp.finish()?; // a `Spill`: y.len(), y.get(i), y.iter()
//! assert_eq!(y.len(), 1000);
//! for v in y.iter()? {
//!     let _v: f64 = v?; // the filtered samples in forward order
//! }
//! # Ok(())
//! # }
//! ```
//! The temporary file (8 bytes a sample in `$TMPDIR`) is removed when the returned
//! [`Spill`] is dropped. Memory: about 150 kB whatever the length (the buffers of the file,
//! the first and the last `3·ntaps + 1` samples, the section states).
//!
//! What `sosfiltfilt(sos, x)` does (SciPy `signal/_signaltools.py`; `sci-rs`
//! `sosfiltfilt_dyn`), reproduced operation for operation:
//! - `ntaps = 2·sections + 1`, less `min(#sections with b₂ = 0, #sections with a₂ = 0)`;
//!   the pad length is `edge = 3·ntaps`;
//! - odd extension: `x[-k] = 2·x[0] − x[k]` and `x[N−1+k] = 2·x[N−1] − x[N−1−k]`,
//!   k = 1..edge;
//! - forward pass over the extended signal from the state `zi·x_ext[0]`, `zi` =
//!   `sosfilt_zi(sos)` (the steady state of a unit step);
//! - backward pass over the forward output reversed, from the state `zi·y[last]`; the
//!   outputs of the padded samples are dropped.
//!
//! Here the forward pass starts once the first `edge + 1` samples are known (the left
//! extension needs them) and writes its outputs of the real samples to a spill; the last
//! `edge + 1` samples are kept to make the right extension at [`ZeroPhase::finish`], whose
//! forward outputs stay in memory. The backward pass then runs over them and over the spill
//! read backwards a block at a time, writing each result over the forward value it came from,
//! so the spill ends holding the zero-phase output in forward order.
//!
//! Errors (the same messages as `Lowpass::filtfilt`): fewer than `Lowpass::min_len`
//! samples, or a non-finite sample (the first one is named), both at `finish`.

use std::collections::VecDeque;

use sci_rs::signal::filter::design::Sos;
use sci_rs::signal::filter::sosfilt_zi_dyn;

use super::spill::{BLOCK, Spill, SpillWriter};
use crate::error::{Error, Result};
use crate::filter::Lowpass;

/// A zero-phase filter being fed one signal (see the module documentation).
pub struct ZeroPhase {
    /// `sosfilt_zi` of each section (unscaled).
    zi: Vec<[f64; 2]>,
    /// The sections with the running state of the forward pass in `zi0`, `zi1`.
    state: Vec<Sos<f64>>,
    edge: usize,
    min_len: usize,
    /// The first `edge + 1` samples, until the forward pass starts.
    head: Vec<f64>,
    /// The last `edge + 1` samples.
    tail: VecDeque<f64>,
    n: usize,
    first_bad: Option<usize>,
    out: SpillWriter,
}

/// One step of the cascade (transposed direct form II, as `sosfilt`).
#[inline(always)]
fn step(sos: &mut [Sos<f64>], x: f64) -> f64 {
    sos.iter_mut().fold(x, |x_curr, s| {
        let x_new = s.b[0] * x_curr + s.zi0;
        s.zi0 = s.b[1] * x_curr - s.a[1] * x_new + s.zi1;
        s.zi1 = s.b[2] * x_curr - s.a[2] * x_new;
        x_new
    })
}

/// The sections with the state `zi · x0`.
fn started(sos: &[Sos<f64>], zi: &[[f64; 2]], x0: f64) -> Vec<Sos<f64>> {
    let mut s = sos.to_vec();
    for (s, z) in s.iter_mut().zip(zi) {
        s.zi0 = z[0] * x0;
        s.zi1 = z[1] * x0;
    }
    s
}

impl ZeroPhase {
    /// A filter applying `lp` forward and backward; its spill is created now (in `$TMPDIR`).
    pub fn new(lp: &Lowpass) -> Result<ZeroPhase> {
        let sos = lp.sections();
        let bzeros = sos.iter().filter(|s| s.b[2] == 0.0).count();
        let azeros = sos.iter().filter(|s| s.a[2] == 0.0).count();
        let ntaps = 2 * sos.len() + 1 - bzeros.min(azeros);
        let edge = 3 * ntaps;
        let mut init = sos.to_vec();
        sosfilt_zi_dyn::<_, _, Sos<f64>>(init.iter_mut());
        let zi = init.iter().map(|s| [s.zi0, s.zi1]).collect();
        Ok(ZeroPhase {
            zi,
            state: sos.to_vec(),
            edge,
            min_len: lp.min_len().max(edge + 1),
            head: Vec::with_capacity(edge + 1),
            tail: VecDeque::with_capacity(edge + 2),
            n: 0,
            first_bad: None,
            out: SpillWriter::new("zerophase")?,
        })
    }

    #[cfg(test)]
    fn out_path(&self) -> std::path::PathBuf {
        self.out.path().to_owned()
    }

    /// Samples pushed so far.
    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The next sample of the signal.
    pub fn push(&mut self, x: f64) -> Result<()> {
        if !x.is_finite() && self.first_bad.is_none() {
            self.first_bad = Some(self.n);
        }
        self.n += 1;
        self.tail.push_back(x);
        if self.tail.len() > self.edge + 1 {
            self.tail.pop_front();
        }
        if self.n <= self.edge + 1 {
            self.head.push(x);
            if self.n == self.edge + 1 {
                self.start()?;
            }
            return Ok(());
        }
        let y = step(&mut self.state, x);
        self.out.push(y)
    }

    /// Left extension and the forward pass over the first `edge + 1` samples.
    fn start(&mut self) -> Result<()> {
        let (e, h) = (self.edge, &self.head);
        let x0 = h[0];
        let ext0 = 2.0 * x0 - h[e];
        self.state = started(&self.state, &self.zi, ext0);
        for k in 0..e {
            step(&mut self.state, 2.0 * x0 - h[e - k]);
        }
        for &x in h {
            let y = step(&mut self.state, x);
            self.out.push(y)?;
        }
        self.head = Vec::new();
        Ok(())
    }

    /// End of the signal: the right extension, the backward pass; the filtered signal.
    pub fn finish(mut self) -> Result<Spill> {
        if self.n < self.min_len {
            return Err(Error::data(format!(
                "{} samples are too few to filter (at least {} needed)",
                self.n, self.min_len
            )));
        }
        if let Some(i) = self.first_bad {
            return Err(Error::data(format!("sample {} is not finite; fill gaps before filtering", i + 1)));
        }
        let e = self.edge;
        // tail = x[N−1−e ..= N−1]; the right extension 2·x[N−1] − x[N−1−k], k = 1..e.
        let t: Vec<f64> = self.tail.iter().copied().collect();
        let last = t[e];
        let pad: Vec<f64> = (1..=e).map(|k| step(&mut self.state, 2.0 * last - t[e - k])).collect();
        let mut y = self.out.finish()?;
        let Some(&y_last) = pad.last() else { return Ok(y) };
        let mut back = started(&self.state, &self.zi, y_last);
        for &v in pad.iter().rev() {
            step(&mut back, v);
        }
        let mut buf = vec![0.0; BLOCK];
        let mut hi = self.n;
        while hi > 0 {
            let lo = hi.saturating_sub(BLOCK);
            let b = &mut buf[..hi - lo];
            y.read(lo, b)?;
            for v in b.iter_mut().rev() {
                *v = step(&mut back, *v);
            }
            y.write(lo, b)?;
            hi = lo;
        }
        Ok(y)
    }
}

#[cfg(test)]
mod tests {
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::super::spill::Series;
    use super::*;

    fn run(lp: &Lowpass, x: &[f64]) -> Result<Vec<f64>> {
        let mut z = ZeroPhase::new(lp)?;
        for &v in x {
            z.push(v)?;
        }
        let y = z.finish()?;
        assert_eq!(y.len(), x.len());
        y.iter()?.collect()
    }

    #[test]
    fn equals_sci_rs_sosfiltfilt_on_random_signals() {
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        for (order, fc, fs) in
            [(4, 1.5, 115.0), (2, 6.0, 100.0), (3, 10.0, 100.0), (1, 5.0, 50.0), (6, 20.0, 200.0)]
        {
            let lp = Lowpass::butter(order, fc, fs).unwrap();
            let min = lp.min_len();
            for n in [min, min + 1, min + 7, 2 * min, 1000, BLOCK - 1, BLOCK, BLOCK + 1, 3 * BLOCK + 123] {
                let x: Vec<f64> =
                    (0..n).map(|i| (i as f64 * 0.05).sin() + rng.random_range(-1.0..1.0)).collect();
                let want = lp.filtfilt(&x).unwrap();
                let got = run(&lp, &x).unwrap();
                let scale = want.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                    // Same operations in the same order: equal to the last bit, which is
                    // stronger than the 1e-12 relative asked for.
                    assert!((g - w).abs() <= 1e-12 * scale, "order {order} n {n} i {i}: {g} vs {w}");
                    assert_eq!(g.to_bits(), w.to_bits(), "order {order} n {n} i {i}");
                }
            }
        }
    }

    // Reference values: SciPy 1.17.1, computed once with
    //   t = i/100, x = sin(2π·1.3·t) + 0.5·cos(2π·17·t) + 0.1·t (the signal of the tests of
    //   `filter.rs`), sosfiltfilt(butter(N, fc, fs=100, output="sos"), x)
    // for 60 samples; for 16 samples (N = 4: the shortest signal SciPy accepts, "must be
    // greater than padlen, which is 15", = Lowpass::min_len); N = 3 has a first-order section
    // (b₂ = a₂ = 0), so SciPy pads 12 samples, not 15.
    use crate::filter::tests::signal_n as signal;

    #[test]
    fn matches_scipy() {
        type Case = (usize, f64, usize, &'static [(usize, f64)]);
        let cases: [Case; 4] = [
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
        for (order, fc, n, want) in cases {
            let lp = Lowpass::butter(order, fc, 100.0).unwrap();
            let y = run(&lp, &signal(n)).unwrap();
            for &(i, w) in want {
                assert!(
                    (y[i] - w).abs() <= 1e-12 * w.abs().max(1.0),
                    "N {order} n {n}: y[{i}] = {} want {w}",
                    y[i]
                );
            }
        }
    }

    #[test]
    fn refuses_short_and_non_finite_signals_like_filtfilt() {
        let lp = Lowpass::butter(4, 1.5, 100.0).unwrap();
        for x in [vec![1.0; lp.min_len() - 1], vec![], {
            let mut v = vec![0.0; 100];
            v[40] = f64::NAN;
            v[70] = f64::INFINITY;
            v
        }] {
            let want = lp.filtfilt(&x).unwrap_err().to_string();
            let got = run(&lp, &x).unwrap_err().to_string();
            assert_eq!(got, want);
        }
    }

    #[test]
    fn the_spill_is_removed() {
        let lp = Lowpass::butter(4, 1.5, 100.0).unwrap();
        let mut z = ZeroPhase::new(&lp).unwrap();
        let path = z.out_path();
        for v in signal(500) {
            z.push(v).unwrap();
        }
        assert!(path.exists());
        let y = z.finish().unwrap();
        assert!(path.exists());
        drop(y);
        assert!(!path.exists());
        // Dropped before finish: removed too.
        let z = ZeroPhase::new(&lp).unwrap();
        let path = z.out_path();
        drop(z);
        assert!(!path.exists());
    }
}
