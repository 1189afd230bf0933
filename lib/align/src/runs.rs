//! The zero-phase marker filter of vicon-align over the runs of a marker between
//! occlusions, in bounded memory, giving the bits of [`imutraj_math::filter::Lowpass::filtfilt3`]
//! (SciPy `sosfiltfilt`) on every run: the shared streaming filter
//! ([`imutraj_math::filter::zerophase`]: why and how) applied run by run, with the marker's frames
//! and the run ends kept in two spills ([`imutraj_core::spill`]).
//!
//! 1. [`ForwardRun`] reads a marker's frames in order (after gap filling); a null frame ends
//!    the current run. Each run goes through a [`Forward`] pass; every frame's forward output
//!    goes to a spill (`[in_run, y_x, y_y, y_z]`, `in_run` 0 for null frames and for the
//!    frames of a run too short to filter), and at a run's end the forward outputs of its
//!    right extension (`edge` × 3 values, which start the backward pass) to a second spill
//!    (`[last frame, valid, outputs]`, one record per filtered run; `valid` 0 when the run
//!    had a non-finite value).
//! 2. [`BackwardRun`] reads both spills from the end: at a run's last frame a [`Backward`]
//!    pass starts from the run's end record, then takes the run's frames, giving the
//!    filtered values in reverse order.
//!
//! Runs shorter than [`Design::min_len`] (and non-finite runs) become null, as
//! `Lowpass::filtfilt` refuses them; they are counted in `frames_too_short`. Memory:
//! `min_len + edge + 1` frames per marker.

use imutraj_core::error::{Error, Result};
use imutraj_core::spill::{self, Spill, SpillWriter};
use imutraj_math::filter::zerophase::{Backward, Design, Ended, Forward};

/// Width of the run-end records: `[end frame, valid, edge × 3 outputs]`.
fn end_width(d: &Design) -> usize {
    2 + 3 * d.edge()
}

/// Forward pass of one marker (frames pushed in order).
pub struct ForwardRun<'a> {
    d: &'a Design,
    frames: SpillWriter,
    ends: SpillWriter,
    /// Frame index of the next push.
    k: usize,
    /// The current run.
    run: Forward<3>,
    /// Frames nulled because their run was too short (or not finite).
    pub too_short: usize,
}

impl<'a> ForwardRun<'a> {
    pub fn new(d: &'a Design, prefix: &str) -> Result<ForwardRun<'a>> {
        Ok(ForwardRun {
            d,
            frames: SpillWriter::create(&format!("{prefix}-fwd"), 4)?,
            ends: SpillWriter::create(&format!("{prefix}-ends"), end_width(d))?,
            k: 0,
            run: Forward::new(d),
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
                let frames = &mut self.frames;
                self.run.push(self.d, x, &mut |y| frames.push(&[1.0, y[0], y[1], y[2]]))?;
            }
        }
        self.k += 1;
        Ok(())
    }

    /// The current run ended before frame `self.k`.
    fn end_run(&mut self) -> Result<()> {
        if self.run.is_empty() {
            return Ok(());
        }
        let run = std::mem::replace(&mut self.run, Forward::new(self.d));
        let len = run.len();
        let finite = self.d.is_identity() || run.first_non_finite().iter().all(Option::is_none);
        match run.finish(self.d) {
            Ended::TooShort { len } => {
                // Too short to filter: null, as `Lowpass::filtfilt` refuses it.
                for _ in 0..len {
                    self.frames.push(&[0.0, 0.0, 0.0, 0.0])?;
                }
                self.too_short += len;
            }
            Ended::Filtered { pad } => {
                let mut rec = Vec::with_capacity(end_width(self.d));
                rec.push((self.k - 1) as f64);
                rec.push(if finite { 1.0 } else { 0.0 });
                rec.extend(pad.iter().flatten());
                self.ends.push(&rec)?;
                if !finite {
                    self.too_short += len;
                }
            }
        }
        Ok(())
    }

    /// End of the marker's frames: the two spills for [`BackwardRun`] and the frames nulled.
    pub fn finish(mut self) -> Result<(Spill, Spill, usize)> {
        self.end_run()?;
        Ok((self.frames.finish()?, self.ends.finish()?, self.too_short))
    }
}

/// Backward pass of one marker over the spills of [`ForwardRun`], frames from the last.
pub struct BackwardRun<'a> {
    d: &'a Design,
    frames: spill::Backward<'a>,
    ends: spill::Backward<'a>,
    /// Index of the frame the next call returns.
    k: usize,
    run: Option<Backward<3>>,
    valid: bool,
}

impl<'a> BackwardRun<'a> {
    pub fn new(d: &'a Design, frames: &'a Spill, ends: &'a Spill) -> Result<BackwardRun<'a>> {
        Ok(BackwardRun {
            d,
            frames: frames.backward()?,
            ends: ends.backward()?,
            k: frames.len(),
            run: None,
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
            self.run = None;
            return Ok(None);
        }
        let d = self.d;
        if self.run.is_none() {
            // The run's last frame: start from the end of its right extension.
            let Some(e) = self.ends.next_rec()? else { return Err(internal()) };
            if e[0] != self.k as f64 {
                return Err(internal());
            }
            self.valid = e[1] == 1.0;
            let pad: Vec<[f64; 3]> = e[2..].chunks_exact(3).map(|v| [v[0], v[1], v[2]]).collect();
            self.run = Some(Backward::new(d, &pad));
        }
        let valid = self.valid;
        let b = self.run.as_mut().ok_or_else(internal)?;
        let v = b.step(d, y);
        Ok(valid.then_some(v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use imutraj_math::filter::Lowpass;

    /// Runs of a marker with holes; streaming result vs `Lowpass::filtfilt3` run by run,
    /// bit for bit.
    fn check(order: usize, fc: f64, fs: f64, runs: &[usize]) {
        let lp = Lowpass::butter(order, fc, fs).unwrap();
        let d = Design::new(&lp);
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
