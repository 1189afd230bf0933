//! The zero-phase marker filter over runs of any length in bounded memory, giving the same
//! bits as [`crate::filter::Lowpass::filtfilt3`] (sci-rs `sosfiltfilt_dyn` = SciPy
//! `sosfiltfilt` with its default odd padding of `3·ntaps` samples) on every run.
//!
//! Why not overlapping blocks: a block filtered on its own starts its backward pass from a
//! different state than the whole run, and although that difference decays like the
//! largest pole radius to the power of the overlap, the two results are only *close*
//! (≈ 1e-16 relative after enough overlap), not equal, so the clock estimate and every
//! interpolated output digit could change. Here the two passes are split instead:
//!
//! 1. [`ForwardRun`] reads a marker's frames in order (after gap filling). A run's first
//!    `min_len` frames are held until the run is known to be long enough; then the left
//!    odd extension, the run and (at its end) the right odd extension go through the
//!    forward biquads, exactly as in `sosfiltfilt_dyn`. Each frame's forward output goes to
//!    a spill (`[in_run, y_x, y_y, y_z]`), and the forward outputs of the right extension
//!    (`edge` × 3 values, needed to start the backward pass) to a second spill, one record
//!    per run.
//! 2. [`BackwardRun`] reads both spills from the end: at a run's last frame the backward
//!    state starts from the last extension output, runs through the extension's outputs
//!    (discarded, sosfiltfilt's `skip(edge)`), then through the run's frames, giving the
//!    filtered values in reverse order.
//!
//! Memory: `min_len` + `edge + 1` frames per marker. Each biquad step is the expression of
//! sci-rs `sosfilt_dyn` in the same order, so the bits are the same (tested below).

use std::collections::VecDeque;

use sci_rs::signal::filter::design::{DigitalFilter, FilterBandType, FilterOutputType, Sos, butter_dyn};
use sci_rs::signal::filter::sosfilt_zi_dyn;

use super::spill::{Backward, Spill, SpillWriter};
use crate::error::{Error, Result};
use crate::filter::Lowpass;

/// Second-order sections and their initial states (`sosfilt_zi`), designed with the same
/// call as [`Lowpass::butter`]; `None` = no filter (values pass through).
#[derive(Debug, Clone)]
pub struct Design {
    sos: Vec<Sos<f64>>,
    zi: Vec<[f64; 2]>,
    /// Odd-extension length at each end (sci-rs `pad`: 3 × ntaps).
    pub edge: usize,
    /// Shortest run filtered ([`Lowpass::min_len`]); shorter runs become null.
    pub min_len: usize,
}

impl Design {
    pub fn of(lp: &Lowpass, fs_hz: f64) -> Result<Design> {
        let f = butter_dyn(
            lp.order(),
            vec![lp.cutoff_hz()],
            Some(FilterBandType::Lowpass),
            Some(false),
            Some(FilterOutputType::Sos),
            Some(fs_hz),
        );
        let DigitalFilter::Sos(s) = f else {
            return Err(Error::usage("filter design did not return second-order sections"));
        };
        let sos = s.sos;
        let n = sos.len();
        let bzeros = sos.iter().filter(|s| s.b[2] == 0.0).count();
        let azeros = sos.iter().filter(|s| s.a[2] == 0.0).count();
        let ntaps = 2 * n + 1 - bzeros.min(azeros);
        let mut init = sos.clone();
        sosfilt_zi_dyn::<_, _, Sos<f64>>(init.iter_mut());
        let zi = init.iter().map(|s| [s.zi0, s.zi1]).collect();
        Ok(Design { sos, zi, edge: 3 * ntaps, min_len: lp.min_len() })
    }

    /// No filter: runs pass through unchanged, none is too short.
    pub fn identity() -> Design {
        Design { sos: Vec::new(), zi: Vec::new(), edge: 0, min_len: 1 }
    }

    /// Biquad states of the three axes, each the initial state scaled by `x0[axis]`.
    fn start(&self, x0: [f64; 3]) -> [Vec<[f64; 2]>; 3] {
        std::array::from_fn(|c| self.zi.iter().map(|z| [z[0] * x0[c], z[1] * x0[c]]).collect())
    }

    /// One sample through the cascade (sci-rs `sosfilt_dyn`'s expression).
    fn step(&self, z: &mut [[f64; 2]], x: f64) -> f64 {
        let mut xc = x;
        for (s, zz) in self.sos.iter().zip(z.iter_mut()) {
            let x_new = s.b[0] * xc + zz[0];
            zz[0] = s.b[1] * xc - s.a[1] * x_new + zz[1];
            zz[1] = s.b[2] * xc - s.a[2] * x_new;
            xc = x_new;
        }
        xc
    }

    fn step3(&self, z: &mut [Vec<[f64; 2]>; 3], x: [f64; 3]) -> [f64; 3] {
        let [z0, z1, z2] = z;
        [self.step(z0, x[0]), self.step(z1, x[1]), self.step(z2, x[2])]
    }

    /// Width of the run-end spill records: `[end frame, valid, edge × 3 outputs]`.
    pub fn end_width(&self) -> usize {
        2 + 3 * self.edge
    }
}

/// Forward pass of one marker (frames pushed in order).
pub struct ForwardRun<'a> {
    d: &'a Design,
    frames: SpillWriter,
    ends: SpillWriter,
    /// Frame index of the next push.
    k: usize,
    /// The current run: its first frames while fewer than `min_len` (not yet filtered).
    head: Vec<[f64; 3]>,
    run_len: usize,
    finite: bool,
    state: Option<[Vec<[f64; 2]>; 3]>,
    /// The last `edge + 1` inputs of the current run.
    tail: VecDeque<[f64; 3]>,
    /// Frames nulled because their run was too short (or not finite).
    pub too_short: usize,
}

impl<'a> ForwardRun<'a> {
    pub fn new(d: &'a Design, prefix: &str) -> Result<ForwardRun<'a>> {
        Ok(ForwardRun {
            d,
            frames: SpillWriter::create(&format!("{prefix}-fwd"), 4)?,
            ends: SpillWriter::create(&format!("{prefix}-ends"), d.end_width())?,
            k: 0,
            head: Vec::with_capacity(d.min_len),
            run_len: 0,
            finite: true,
            state: None,
            tail: VecDeque::with_capacity(d.edge + 2),
            too_short: 0,
        })
    }

    pub fn push(&mut self, v: Option<[f64; 3]>) -> Result<()> {
        match v {
            None => {
                self.end_run()?;
                self.frames.push(&[0.0, 0.0, 0.0, 0.0])?;
            }
            Some(x) => {
                self.run_len += 1;
                self.finite &= self.d.sos.is_empty() || x.iter().all(|c| c.is_finite());
                self.tail.push_back(x);
                if self.tail.len() > self.d.edge + 1 {
                    self.tail.pop_front();
                }
                match &mut self.state {
                    Some(z) => {
                        let y = self.d.step3(z, x);
                        self.frames.push(&[1.0, y[0], y[1], y[2]])?;
                    }
                    None => {
                        self.head.push(x);
                        if self.head.len() >= self.d.min_len {
                            self.start_run()?;
                        }
                    }
                }
            }
        }
        self.k += 1;
        Ok(())
    }

    /// The run is long enough: left extension `2 x₀ − x[edge − i]`, then the held frames.
    fn start_run(&mut self) -> Result<()> {
        let (d, x) = (self.d, &self.head);
        let e = d.edge;
        let ext = |i: usize| -> [f64; 3] { std::array::from_fn(|c| 2.0 * x[0][c] - x[e - i][c]) };
        let mut z = d.start(ext(0));
        for i in 0..e {
            d.step3(&mut z, ext(i));
        }
        for v in x {
            let y = d.step3(&mut z, *v);
            self.frames.push(&[1.0, y[0], y[1], y[2]])?;
        }
        self.head.clear();
        self.state = Some(z);
        Ok(())
    }

    /// The current run ended before frame `self.k`.
    fn end_run(&mut self) -> Result<()> {
        if self.run_len == 0 {
            return Ok(());
        }
        let len = std::mem::take(&mut self.run_len);
        let finite = std::mem::replace(&mut self.finite, true);
        match self.state.take() {
            None => {
                // Too short to filter: null, as `Lowpass::filtfilt` refuses it.
                for _ in 0..self.head.len() {
                    self.frames.push(&[0.0, 0.0, 0.0, 0.0])?;
                }
                self.too_short += len;
                self.head.clear();
            }
            Some(mut z) => {
                // Right extension `2 x_last − x[len − 2 − j]`, j = 0..edge.
                let d = self.d;
                let tl = &self.tail;
                let last = tl[tl.len() - 1];
                let mut rec = Vec::with_capacity(d.end_width());
                rec.push((self.k - 1) as f64);
                rec.push(if finite { 1.0 } else { 0.0 });
                for j in 0..d.edge {
                    let p = tl[tl.len() - 2 - j];
                    let y = d.step3(&mut z, std::array::from_fn(|c| 2.0 * last[c] - p[c]));
                    rec.extend_from_slice(&y);
                }
                self.ends.push(&rec)?;
                if !finite {
                    self.too_short += len;
                }
            }
        }
        self.tail.clear();
        Ok(())
    }

    /// End of the marker's frames: the two spills for [`BackwardRun`].
    pub fn finish(mut self) -> Result<(Spill, Spill, usize)> {
        self.end_run()?;
        Ok((self.frames.finish()?, self.ends.finish()?, self.too_short))
    }
}

/// Backward pass of one marker over the spills of [`ForwardRun`], frames from the last.
pub struct BackwardRun<'a> {
    d: &'a Design,
    frames: Backward<'a>,
    ends: Backward<'a>,
    /// Index of the frame the next call returns.
    k: usize,
    state: Option<[Vec<[f64; 2]>; 3]>,
    valid: bool,
}

impl<'a> BackwardRun<'a> {
    pub fn new(d: &'a Design, frames: &'a Spill, ends: &'a Spill) -> Result<BackwardRun<'a>> {
        Ok(BackwardRun {
            d,
            frames: frames.backward()?,
            ends: ends.backward()?,
            k: frames.len(),
            state: None,
            valid: false,
        })
    }

    /// The filtered value of the previous frame (`None`: not in a filtered run).
    pub fn next_value(&mut self) -> Result<Option<[f64; 3]>> {
        let internal = || Error::data("internal error: the marker filter's spill files disagree");
        let Some(r) = self.frames.next_rec()? else { return Err(internal()) };
        let (flag, y) = (r[0], [r[1], r[2], r[3]]);
        self.k = self.k.wrapping_sub(1);
        if flag == 0.0 {
            self.state = None;
            return Ok(None);
        }
        if self.state.is_none() {
            // The run's last frame: start from the end of its right extension.
            let d = self.d;
            let Some(e) = self.ends.next_rec()? else { return Err(internal()) };
            if e[0] != self.k as f64 {
                return Err(internal());
            }
            self.valid = e[1] == 1.0;
            let out = |j: usize| -> [f64; 3] { [e[2 + 3 * j], e[3 + 3 * j], e[4 + 3 * j]] };
            let mut z = d.start(if d.edge > 0 { out(d.edge - 1) } else { [0.0; 3] });
            for j in (0..d.edge).rev() {
                d.step3(&mut z, out(j));
            }
            self.state = Some(z);
        }
        let valid = self.valid;
        let z = self.state.as_mut().ok_or_else(internal)?;
        let v = self.d.step3(z, y);
        Ok(valid.then_some(v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs of a marker with holes; streaming result vs `Lowpass::filtfilt3` run by run,
    /// bit for bit.
    fn check(order: usize, fc: f64, fs: f64, runs: &[usize]) {
        let lp = Lowpass::butter(order, fc, fs).unwrap();
        let d = Design::of(&lp, fs).unwrap();
        let mut x: Vec<Option<[f64; 3]>> = Vec::new();
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for (r, &len) in runs.iter().enumerate() {
            for i in 0..len {
                let t = i as f64 / fs;
                x.push(Some([
                    (3.0 * t).sin() + 0.01 * rnd(),
                    0.2 * t + rnd(),
                    1e3 + r as f64 + 1e-3 * rnd(),
                ]));
            }
            x.push(None);
        }
        let mut f = ForwardRun::new(&d, "vicon-align-test-zp").unwrap();
        x.iter().for_each(|v| f.push(*v).unwrap());
        let (fr, en, too_short) = f.finish().unwrap();
        let mut b = BackwardRun::new(&d, &fr, &en).unwrap();
        let mut got = vec![None; x.len()];
        for g in got.iter_mut().rev() {
            *g = b.next_value().unwrap();
        }
        let mut s = 0;
        let mut want_short = 0;
        for &len in runs {
            let run: Vec<[f64; 3]> = x[s..s + len].iter().map(|v| v.unwrap()).collect();
            match lp.filtfilt3(&run) {
                Ok(y) => {
                    for (k, v) in y.iter().enumerate() {
                        let g = got[s + k].unwrap();
                        for c in 0..3 {
                            assert_eq!(g[c].to_bits(), v[c].to_bits(), "order {order} run {len} frame {k}");
                        }
                    }
                }
                Err(_) => {
                    want_short += len;
                    assert!(got[s..s + len].iter().all(|v| v.is_none()));
                }
            }
            assert!(got[s + len].is_none());
            s += len + 1;
        }
        assert_eq!(too_short, want_short);
    }

    #[test]
    fn same_bits_as_whole_run_filtfilt() {
        check(2, 6.0, 100.0, &[500, 9, 10, 11, 1, 3000, 25]);
        check(1, 4.0, 100.0, &[10, 9, 200, 7]);
        check(3, 10.0, 115.0, &[22, 21, 400]);
        check(4, 1.5, 100.0, &[40, 1000]);
        check(6, 20.0, 200.0, &[39, 80]);
    }
}
