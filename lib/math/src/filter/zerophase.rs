//! Zero-phase filtering in bounded memory: SciPy's `sosfiltfilt` (the numbers of
//! [`Lowpass::filtfilt`], bit for bit) on signals of `N` channels and any length, with the
//! forward pass streamed and spilled to a temporary file ([`imutraj_core::spill`]) and the backward
//! pass reading it from the end.
//!
//! Why: the whole-recording tools (vicon-align's markers, dynamos-segment's gyroscope) filter
//! recordings of hours; holding the signal and its forward pass in memory grows with the
//! recording (8 hours at 115 Hz: 3.3 M samples), while this keeps a few kilobytes per channel
//! whatever the length. Why not overlapping blocks instead: a block filtered on its own starts
//! its backward pass from another state than the whole signal, so the results are only close
//! (≈ 1e-16 relative after a long overlap), not equal; here the two passes are split, and
//! every output has the bits of the in-memory filter.
//!
//! What `sosfiltfilt(sos, x)` does (SciPy `signal/_signaltools.py`; `sci-rs`
//! `sosfiltfilt_dyn`), reproduced operation for operation on each channel:
//! - `ntaps = 2·sections + 1`, less `min(#sections with b₂ = 0, #sections with a₂ = 0)`;
//!   the pad length is `edge = 3·ntaps`;
//! - odd extension: `x[-k] = 2·x[0] − x[k]` and `x[N−1+k] = 2·x[N−1] − x[N−1−k]`, k = 1..edge;
//! - forward pass over the extended signal from the state `zi·x_ext[0]`, `zi` =
//!   `sosfilt_zi(sos)` (the steady state of a unit step);
//! - backward pass over the forward output reversed, from the state `zi·y_ext[last]`; the
//!   outputs of the padded samples are dropped.
//!
//! The pieces:
//! - [`Design`]: the sections, `zi`, `edge` and the shortest signal filtered (`min_len` =
//!   [`Lowpass::min_len`]); [`Design::identity`] is the empty cascade (values pass through).
//! - [`Forward`]: the forward pass of one signal (a *run*) pushed sample by sample. It holds
//!   the first `min_len` samples (the left extension needs `edge + 1` of them, and a shorter
//!   run is not filtered) and the last `edge + 1` (for the right extension); every forward
//!   output of a real sample is handed to the caller, in order, as soon as it is known.
//!   [`Forward::finish`] runs the right extension and gives its forward outputs (or says the
//!   run was too short).
//! - [`Backward`]: the backward pass, started from those extension outputs; fed the forward
//!   outputs of the run from the last to the first, it returns the zero-phase values in that
//!   order.
//! - [`ZeroPhase`]: one whole signal: the forward outputs go to a spill, the backward pass
//!   reads it from the end a block at a time and writes each result over the value it came
//!   from, so the spill ends holding the filtered signal in forward order. Its errors are
//!   those of `Lowpass::filtfilt`.
//!
//! Tools with their own notion of runs build on `Forward` and `Backward` (vicon-align's
//! marker runs between occlusions: `align::runs`).
//!
//! ```
//! use imutraj_math::filter::Lowpass;
//! use imutraj_math::filter::zerophase::ZeroPhase;
//! # fn main() -> imutraj_core::error::Result<()> {
//! let lp = Lowpass::butter(4, 1.5, 115.0)?;
//! let mut zp = ZeroPhase::<2>::new(&lp)?;
//! for i in 0..1000 {
//!     let t = i as f64 * 0.05;
//!     zp.push([t.sin(), t.cos()])?; // one sample of two channels at a time, any number
//! }
//! let y = zp.finish()?; // a `Spill` of 1000 records of 2 values
//! assert_eq!((y.len(), y.width()), (1000, 2));
//! let mut r = y.forward()?;
//! while let Some(v) = r.next_rec()? {
//!     let _v: &[f64] = v; // the filtered samples in forward order
//! }
//! # Ok(())
//! # }
//! ```
//! Memory of a `ZeroPhase<N>`: `(min_len + edge + 1)·N` values, the section states, the
//! spill's 64 kB write buffer, one block of `BLOCK·N` values during the backward pass.

use std::collections::VecDeque;

use sci_rs::signal::filter::design::Sos;
use sci_rs::signal::filter::sosfilt_zi_dyn;

use super::Lowpass;
use imutraj_core::error::{Error, Result};
use imutraj_core::spill::{BLOCK, Spill, SpillWriter};

/// One second-order section `(b₀ + b₁z⁻¹ + b₂z⁻²) / (1 + a₁z⁻¹ + a₂z⁻²)`.
#[derive(Debug, Clone, Copy)]
struct Section {
    b: [f64; 3],
    a1: f64,
    a2: f64,
}

/// The filter of a zero-phase pass (see the module documentation).
#[derive(Debug, Clone)]
pub struct Design {
    sections: Vec<Section>,
    /// `sosfilt_zi` of each section (unscaled).
    zi: Vec<[f64; 2]>,
    edge: usize,
    min_len: usize,
}

impl Design {
    /// The sections of `lp`, their `sosfilt_zi` and SciPy's pad length.
    pub fn new(lp: &Lowpass) -> Design {
        let sos = lp.sections();
        let bzeros = sos.iter().filter(|s| s.b[2] == 0.0).count();
        let azeros = sos.iter().filter(|s| s.a[2] == 0.0).count();
        let ntaps = 2 * sos.len() + 1 - bzeros.min(azeros);
        let mut init = sos.to_vec();
        sosfilt_zi_dyn::<_, _, Sos<f64>>(init.iter_mut());
        let edge = 3 * ntaps;
        Design {
            sections: sos.iter().map(|s| Section { b: s.b, a1: s.a[1], a2: s.a[2] }).collect(),
            zi: init.iter().map(|s| [s.zi0, s.zi1]).collect(),
            edge,
            min_len: lp.min_len().max(edge + 1),
        }
    }

    /// No filter: every run passes through unchanged, none is too short.
    pub fn identity() -> Design {
        Design { sections: Vec::new(), zi: Vec::new(), edge: 0, min_len: 1 }
    }

    pub fn is_identity(&self) -> bool {
        self.sections.is_empty()
    }

    /// Samples of the odd extension at each end (SciPy's `padlen`, 3 × ntaps).
    pub fn edge(&self) -> usize {
        self.edge
    }

    /// Shortest run filtered ([`Lowpass::min_len`]; 1 for the identity).
    pub fn min_len(&self) -> usize {
        self.min_len
    }

    /// The section states `zi · x0`, channel by channel.
    fn started<const N: usize>(&self, x0: [f64; N]) -> Vec<[[f64; 2]; N]> {
        self.zi.iter().map(|z| std::array::from_fn(|c| [z[0] * x0[c], z[1] * x0[c]])).collect()
    }

    /// One sample through the cascade, each channel with the expression of sci-rs
    /// `sosfilt_dyn` (transposed direct form II) in the same order, so the same bits.
    #[inline(always)]
    fn step<const N: usize>(&self, z: &mut [[[f64; 2]; N]], x: [f64; N]) -> [f64; N] {
        let mut xc = x;
        for (s, zs) in self.sections.iter().zip(z.iter_mut()) {
            for c in 0..N {
                let x_new = s.b[0] * xc[c] + zs[c][0];
                zs[c][0] = s.b[1] * xc[c] - s.a1 * x_new + zs[c][1];
                zs[c][1] = s.b[2] * xc[c] - s.a2 * x_new;
                xc[c] = x_new;
            }
        }
        xc
    }
}

/// How a run ended ([`Forward::finish`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Ended<const N: usize> {
    /// Fewer than [`Design::min_len`] samples (`len` of them, possibly 0): not filtered, and
    /// no forward output was given.
    TooShort { len: usize },
    /// Filtered: the forward outputs of the right extension (`edge` of them, in order),
    /// which start the [`Backward`] pass.
    Filtered { pad: Vec<[f64; N]> },
}

/// The forward pass of one run of `N` channels (see the module documentation).
#[derive(Debug, Clone)]
pub struct Forward<const N: usize> {
    /// The first samples while fewer than `min_len` (before the pass starts).
    head: Vec<[f64; N]>,
    /// The last `edge + 1` samples.
    tail: VecDeque<[f64; N]>,
    /// The section states once started.
    z: Option<Vec<[[f64; 2]; N]>>,
    len: usize,
    first_bad: [Option<usize>; N],
}

impl<const N: usize> Forward<N> {
    pub fn new(d: &Design) -> Forward<N> {
        Forward {
            head: Vec::with_capacity(d.min_len),
            tail: VecDeque::with_capacity(d.edge + 2),
            z: None,
            len: 0,
            first_bad: [None; N],
        }
    }

    /// Samples pushed.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Per channel, the index of its first non-finite sample. (A non-finite sample is
    /// filtered like any other and spreads through the whole run: `Lowpass::filtfilt`
    /// refuses such a signal; [`ZeroPhase`] does too, callers of `Forward` decide.)
    pub fn first_non_finite(&self) -> [Option<usize>; N] {
        self.first_bad
    }

    /// The next sample. `out` receives the forward output of every real sample, in order:
    /// nothing until `min_len` samples are known, then those at once, then one a push.
    #[inline]
    pub fn push(
        &mut self,
        d: &Design,
        x: [f64; N],
        out: &mut impl FnMut([f64; N]) -> Result<()>,
    ) -> Result<()> {
        if x.iter().any(|v| !v.is_finite()) {
            for (b, v) in self.first_bad.iter_mut().zip(x) {
                if b.is_none() && !v.is_finite() {
                    *b = Some(self.len);
                }
            }
        }
        self.len += 1;
        if d.edge > 0 {
            if self.tail.len() > d.edge {
                self.tail.pop_front();
            }
            self.tail.push_back(x);
        }
        match &mut self.z {
            Some(z) => out(d.step(z, x)),
            None => {
                self.head.push(x);
                if self.head.len() < d.min_len {
                    return Ok(());
                }
                // Left extension `2·x[0] − x[edge − i]`, i = 0..edge, from `zi · ext[0]`;
                // then the held samples.
                let (e, h) = (d.edge, &self.head);
                let ext = |i: usize| -> [f64; N] { std::array::from_fn(|c| 2.0 * h[0][c] - h[e - i][c]) };
                let mut z = d.started(ext(0));
                for i in 0..e {
                    d.step(&mut z, ext(i));
                }
                for &v in h {
                    out(d.step(&mut z, v))?;
                }
                self.head = Vec::new();
                self.z = Some(z);
                Ok(())
            }
        }
    }

    /// End of the run: the right extension `2·x[last] − x[last − k]`, k = 1..edge, through
    /// the forward pass.
    pub fn finish(self, d: &Design) -> Ended<N> {
        let Some(mut z) = self.z else { return Ended::TooShort { len: self.len } };
        let t = &self.tail;
        let e = d.edge;
        let pad = match t.back() {
            Some(&last) if t.len() == e + 1 => (1..=e)
                .map(|k| d.step(&mut z, std::array::from_fn(|c| 2.0 * last[c] - t[e - k][c])))
                .collect(),
            _ => Vec::new(),
        };
        Ended::Filtered { pad }
    }
}

/// The backward pass of one run (see the module documentation).
#[derive(Debug, Clone)]
pub struct Backward<const N: usize> {
    z: Vec<[[f64; 2]; N]>,
}

impl<const N: usize> Backward<N> {
    /// Started from `pad`, the forward outputs of the right extension ([`Ended::Filtered`]):
    /// from the state `zi · pad[last]`, through `pad` reversed (outputs dropped). The
    /// identity's empty `pad` gives the empty cascade.
    pub fn new(d: &Design, pad: &[[f64; N]]) -> Backward<N> {
        let Some(&last) = pad.last() else { return Backward { z: d.started([0.0; N]) } };
        let mut z = d.started(last);
        for &v in pad.iter().rev() {
            d.step(&mut z, v);
        }
        Backward { z }
    }

    /// The zero-phase value of the sample whose forward output is `y` (samples from the
    /// last of the run to the first).
    #[inline]
    pub fn step(&mut self, d: &Design, y: [f64; N]) -> [f64; N] {
        d.step(&mut self.z, y)
    }
}

/// A zero-phase filter being fed one signal of `N` channels (see the module documentation).
pub struct ZeroPhase<const N: usize> {
    d: Design,
    fwd: Forward<N>,
    out: SpillWriter,
}

impl<const N: usize> ZeroPhase<N> {
    /// A filter applying `lp` forward and backward to each channel; its spill is created now
    /// (in `$TMPDIR`).
    pub fn new(lp: &Lowpass) -> Result<ZeroPhase<N>> {
        let d = Design::new(lp);
        let fwd = Forward::new(&d);
        Ok(ZeroPhase { d, fwd, out: SpillWriter::create("imutraj-zerophase", N)? })
    }

    /// Samples pushed so far.
    pub fn len(&self) -> usize {
        self.fwd.len()
    }

    pub fn is_empty(&self) -> bool {
        self.fwd.is_empty()
    }

    /// The next sample of the signal.
    #[inline]
    pub fn push(&mut self, x: [f64; N]) -> Result<()> {
        let out = &mut self.out;
        self.fwd.push(&self.d, x, &mut |y| out.push(&y))
    }

    /// End of the signal: the right extension, the backward pass; the filtered signal, one
    /// record of `N` values a sample. Errors as `Lowpass::filtfilt` on each channel in turn:
    /// fewer than `min_len` samples, or a non-finite sample (the first of the first channel
    /// that has one is named).
    pub fn finish(self) -> Result<Spill> {
        let ZeroPhase { d, fwd, out } = self;
        let n = fwd.len();
        if n < d.min_len {
            return Err(Error::data(format!(
                "{n} samples are too few to filter (at least {} needed)",
                d.min_len
            )));
        }
        if let Some(i) = fwd.first_non_finite().iter().flatten().next() {
            return Err(Error::data(format!("sample {} is not finite; fill gaps before filtering", i + 1)));
        }
        let Ended::Filtered { pad } = fwd.finish(&d) else {
            return Err(Error::data("internal error: a long enough signal was not filtered"));
        };
        let mut y = out.finish()?;
        let mut back = Backward::new(&d, &pad);
        let mut buf = vec![0.0; BLOCK * N];
        let mut hi = n;
        while hi > 0 {
            let lo = hi.saturating_sub(BLOCK);
            let b = &mut buf[..(hi - lo) * N];
            y.read(lo, b)?;
            for v in b.chunks_exact_mut(N).rev() {
                let mut x = [0.0; N];
                x.copy_from_slice(v);
                v.copy_from_slice(&back.step(&d, x));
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

    use super::super::tests::{SCIPY, close_to_scipy, signal_n as signal};
    use super::*;

    fn run<const N: usize>(lp: &Lowpass, x: &[[f64; N]]) -> Result<Vec<[f64; N]>> {
        let mut z = ZeroPhase::<N>::new(lp)?;
        for &v in x {
            z.push(v)?;
        }
        assert_eq!(z.len(), x.len());
        let y = z.finish()?;
        assert_eq!((y.len(), y.width()), (x.len(), N));
        let mut r = y.forward()?;
        let mut out = Vec::new();
        while let Some(v) = r.next_rec()? {
            out.push(std::array::from_fn(|c| v[c]));
        }
        Ok(out)
    }

    /// Channel `c` of every sample.
    fn column<const N: usize>(x: &[[f64; N]], c: usize) -> Vec<f64> {
        x.iter().map(|v| v[c]).collect()
    }

    /// `ZeroPhase<N>` against `Lowpass::filtfilt` on each channel: the same bits.
    fn check_bits<const N: usize>(rng: &mut ChaCha8Rng) {
        for (order, fc, fs) in
            [(4, 1.5, 115.0), (2, 6.0, 100.0), (3, 10.0, 100.0), (1, 5.0, 50.0), (6, 20.0, 200.0)]
        {
            let lp = Lowpass::butter(order, fc, fs).unwrap();
            let min = lp.min_len();
            for n in [min, min + 1, min + 7, 2 * min, 1000, BLOCK - 1, BLOCK, BLOCK + 1, 3 * BLOCK + 123] {
                let x: Vec<[f64; N]> = (0..n)
                    .map(|i| {
                        std::array::from_fn(|c| {
                            (i as f64 * 0.05 * (c + 1) as f64).sin()
                                + 10.0 * c as f64
                                + rng.random_range(-1.0..1.0)
                        })
                    })
                    .collect();
                let got = run(&lp, &x).unwrap();
                for c in 0..N {
                    let want = lp.filtfilt(&column(&x, c)).unwrap();
                    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                        // Same operations in the same order: equal to the last bit.
                        assert_eq!(
                            g[c].to_bits(),
                            w.to_bits(),
                            "N {N} order {order} n {n} channel {c} i {i}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn equals_filtfilt_bit_for_bit_on_one_to_four_channels() {
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        check_bits::<1>(&mut rng);
        check_bits::<2>(&mut rng);
        check_bits::<3>(&mut rng);
        check_bits::<4>(&mut rng);
    }

    #[test]
    fn matches_scipy() {
        for (order, fc, n, want) in SCIPY {
            let lp = Lowpass::butter(order, fc, 100.0).unwrap();
            // The SciPy signal on channel 0, its negative on channel 1 (linear: negated output).
            let x: Vec<[f64; 2]> = signal(n).iter().map(|&v| [v, -v]).collect();
            let y = run(&lp, &x).unwrap();
            for &(i, w) in want {
                assert!(close_to_scipy(y[i][0], w), "N {order} n {n}: y[{i}] = {:?} want {w}", y[i]);
                assert!(close_to_scipy(y[i][1], -w), "N {order} n {n}: y[{i}] = {:?} want -{w}", y[i]);
            }
        }
    }

    #[test]
    fn refuses_short_and_non_finite_signals_like_filtfilt() {
        let lp = Lowpass::butter(4, 1.5, 100.0).unwrap();
        let mut bad = vec![[0.0; 3]; 100];
        bad[40][2] = f64::NAN; // channel z first in time,
        bad[70][1] = f64::INFINITY; // channel y first in channel order: y is named
        bad[90][1] = f64::NAN;
        let cases = [vec![[1.0; 3]; lp.min_len() - 1], vec![], vec![[1.0; 3]], bad];
        for x in cases {
            // filtfilt on x, then y, then z: the first error.
            let want = (0..3).find_map(|c| lp.filtfilt(&column(&x, c)).err()).unwrap().to_string();
            let got = run(&lp, &x).unwrap_err().to_string();
            assert_eq!(got, want, "{} samples", x.len());
        }
        let mut x = vec![[0.0; 3]; 100];
        x[70][1] = f64::INFINITY;
        assert_eq!(
            run(&lp, &x).unwrap_err().to_string(),
            "sample 71 is not finite; fill gaps before filtering"
        );
    }

    #[test]
    fn runs_of_forward_and_backward() {
        // Forward/Backward over runs of every length from 0 to past min_len: too short runs
        // give nothing, the others give filtfilt's bits, with the outputs handed out as soon
        // as `min_len` samples are known.
        let lp = Lowpass::butter(2, 6.0, 100.0).unwrap();
        let d = Design::new(&lp);
        // One section: ntaps = 3, SciPy pads 9 samples and needs 10.
        assert_eq!((d.edge(), d.min_len()), (9, 10));
        let x = signal(40);
        for n in 0..=x.len() {
            let mut f = Forward::<1>::new(&d);
            let mut fwd = Vec::new();
            for (i, &v) in x[..n].iter().enumerate() {
                f.push(&d, [v], &mut |y| {
                    fwd.push(y);
                    Ok(())
                })
                .unwrap();
                let want = if i + 1 < d.min_len() { 0 } else { i + 1 };
                assert_eq!(fwd.len(), want, "n {n} after {} samples", i + 1);
            }
            assert_eq!(f.first_non_finite(), [None]);
            match f.finish(&d) {
                Ended::TooShort { len } => {
                    assert!(n < d.min_len());
                    assert_eq!(len, n);
                    assert!(lp.filtfilt(&x[..n]).is_err());
                }
                Ended::Filtered { pad } => {
                    assert_eq!(pad.len(), d.edge());
                    let mut b = Backward::new(&d, &pad);
                    let mut got: Vec<f64> = fwd.iter().rev().map(|&y| b.step(&d, y)[0]).collect();
                    got.reverse();
                    let want = lp.filtfilt(&x[..n]).unwrap();
                    assert_eq!(
                        got.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                        want.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                        "n {n}"
                    );
                }
            }
        }
    }

    #[test]
    fn non_finite_samples_are_noted_and_spread() {
        let lp = Lowpass::butter(2, 6.0, 100.0).unwrap();
        let d = Design::new(&lp);
        let mut f = Forward::<2>::new(&d);
        let mut fwd = Vec::new();
        for i in 0..50 {
            let x = if i == 30 { [1.0, f64::NAN] } else { [1.0, 2.0] };
            f.push(&d, x, &mut |y| {
                fwd.push(y);
                Ok(())
            })
            .unwrap();
        }
        assert_eq!(f.first_non_finite(), [None, Some(30)]);
        let Ended::Filtered { pad } = f.finish(&d) else { panic!("not filtered") };
        let mut b = Backward::new(&d, &pad);
        let y: Vec<[f64; 2]> = fwd.iter().rev().map(|&v| b.step(&d, v)).collect();
        // A constant is kept (to rounding); the NaN reaches every sample of its channel.
        assert!(y.iter().all(|v| (v[0] - 1.0).abs() < 1e-12 && v[1].is_nan()));
    }

    #[test]
    fn the_identity_passes_values_through() {
        let d = Design::identity();
        assert!(d.is_identity());
        assert_eq!((d.edge(), d.min_len()), (0, 1));
        for n in [0, 1, 5] {
            let mut f = Forward::<3>::new(&d);
            let mut fwd = Vec::new();
            for i in 0..n {
                f.push(&d, [i as f64, f64::NAN, -0.5], &mut |y| {
                    fwd.push(y);
                    Ok(())
                })
                .unwrap();
                assert_eq!(fwd.len(), i + 1);
            }
            match f.finish(&d) {
                Ended::TooShort { len } => assert_eq!((n, len), (0, 0)),
                Ended::Filtered { pad } => {
                    assert!(pad.is_empty());
                    let mut b = Backward::new(&d, &pad);
                    for (i, &y) in fwd.iter().enumerate().rev() {
                        let v = b.step(&d, y);
                        assert_eq!((v[0], v[2]), (i as f64, -0.5));
                        assert!(v[1].is_nan());
                    }
                }
            }
        }
    }

    #[test]
    fn the_spill_is_removed() {
        let lp = Lowpass::butter(4, 1.5, 100.0).unwrap();
        let mut z = ZeroPhase::<1>::new(&lp).unwrap();
        let path = z.out.path().to_owned();
        for v in signal(500) {
            z.push([v]).unwrap();
        }
        assert!(path.exists());
        let y = z.finish().unwrap();
        assert_eq!(y.path(), path);
        drop(y);
        assert!(!path.exists());
        // Dropped before finish: removed too.
        let z = ZeroPhase::<3>::new(&lp).unwrap();
        let path = z.out.path().to_owned();
        assert!(path.exists());
        drop(z);
        assert!(!path.exists());
    }
}
