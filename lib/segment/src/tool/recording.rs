//! The recording of `dynamos-segment` on disk ([`Recording`]): pass 1 (`t`, `gyr` to
//! spills, the records kept by [`imutraj_core::twopass`]), Ω, and pass 2 (the records again
//! with their labels appended).

use std::io::Write;
use std::path::Path;

use crate::series::Series;
use crate::{Label, Params, Segmentation};
use imutraj_core::cli::{self, LineMap};
use imutraj_core::error::{Error, Result};
use imutraj_core::schema::{GYR, MOVEMENT, MOVING, PHASE, TASK};
use imutraj_core::spill::{Spill, SpillWriter};
use imutraj_core::stream::Record;
use imutraj_core::twopass::{self, FirstPass, SecondPass};
use imutraj_math::filter::Lowpass;
use imutraj_math::filter::zerophase::ZeroPhase;

/// The largest angular velocity accepted on an axis, rad/s: ten times the widest range of a
/// MEMS gyroscope (4000 °/s ≈ 70 rad/s). One absurd spike (a corrupted 1.7e308) would
/// otherwise set the peak of Ω, put the 10 % threshold above every real movement and end in
/// "no sample moves", which names neither the line nor the value.
pub const MAX_GYR_RAD_S: f64 = 1000.0;

/// `gyr` of one sample within [`MAX_GYR_RAD_S`] on every axis.
pub fn check_gyr(g: &[f64; 3]) -> std::result::Result<(), String> {
    match g.iter().position(|v| v.abs() > MAX_GYR_RAD_S) {
        Some(k) => Err(format!(
            "`gyr` {:e} on axis {} is an absurd angular velocity (beyond {MAX_GYR_RAD_S} rad/s on an axis; \
             a corrupted value, or a gyroscope not in rad/s?)",
            g[k],
            ["x", "y", "z"][k]
        )),
        None => Ok(()),
    }
}

/// A recording: the numbers the segmentation needs (on disk), and where its records are.
pub struct Recording {
    pub name: String,
    /// Timestamps, s.
    pub t: Spill,
    /// Angular velocity, x y z of each sample in turn (3 per sample); `None` once Ω is made.
    gyr: Option<Spill>,
    /// The records again, for pass 2 (with the bytes of their text, to check that pass 2
    /// reads the same records).
    again: SecondPass,
    /// Input line of each sample.
    lines: LineMap,
    /// The median step of `t`, once computed.
    median_step: std::cell::Cell<Option<f64>>,
}

impl Recording {
    /// Read every record of `input`; `gyr` is required on each.
    pub fn read(input: Option<&Path>) -> Result<Recording> {
        let mut r = cli::reader(input)?;
        let mut keep = FirstPass::new(cli::rereadable(input), "dynamos-segment")?.counting_bytes();
        let name = r.name().to_owned();
        let (mut t, mut gyr) =
            (SpillWriter::create("dynamos-segment-t", 1)?, SpillWriter::create("dynamos-segment-gyr", 3)?);
        let mut lines = LineMap::default();
        while let Some(x) = r.next_record()? {
            let i = t.len();
            t.push(&[x.f64("t").map_err(|m| r.err(m))?])?;
            let g = x.vec3(GYR).map_err(|m| r.err(m))?;
            check_gyr(&g).map_err(|m| r.err(m))?;
            gyr.push(&g)?;
            lines.push(i, x.line_no);
            keep.keep(&x)?;
        }
        let again = keep.finish()?;
        if t.is_empty() {
            return Err(Error::data_in(name, "no samples to segment"));
        }
        Ok(Recording {
            name,
            t: t.finish()?,
            gyr: Some(gyr.finish()?),
            again,
            lines,
            median_step: Default::default(),
        })
    }

    /// Segment the recording (once: the `gyr` spill is consumed). The same operations as
    /// [`crate::segment`] on the same numbers, so the same result.
    pub fn segment(&mut self, p: &Params) -> Result<Segmentation> {
        p.validate()?;
        let fs_hz = 1.0 / self.median_step()?;
        let lp = Lowpass::butter(p.order, p.cutoff_hz, fs_hz)?;
        let gyr = self.gyr.take().ok_or_else(|| Error::data("the recording was already segmented"))?;
        let omega_e = match &p.edges {
            Some(e) if e.bias.is_some() => {
                Some(filtered(&gyr, &Lowpass::butter(p.order, e.cutoff_hz, fs_hz)?)?)
            }
            Some(e) => Some(omega(&gyr, &Lowpass::butter(p.order, e.cutoff_hz, fs_hz)?)?),
            None => None,
        };
        let omega = omega(&gyr, &lp)?;
        drop(gyr);
        crate::segment_series_edges(&omega, omega_e.as_ref(), &self.t, fs_hz, p)
    }

    /// The median step of `t` ([`crate::dynamos::median_step`]; passes over the spill the
    /// first time only). Fewer than two samples: the sampling-rate error.
    pub fn median_step(&self) -> Result<f64> {
        if let Some(m) = self.median_step.get() {
            return Ok(m);
        }
        let m = crate::dynamos::median_step(&self.t)?;
        self.median_step.set(Some(m));
        Ok(m)
    }

    /// Input line of sample `i`.
    pub fn line_of(&self, i: usize) -> usize {
        self.lines.line_of(i)
    }

    /// Whether the record text may carry an output field: a cheap scan for the quoted
    /// names (or any escape, which could spell one), to be confirmed by a real look-up.
    fn may_have_output_field(text: &[u8]) -> bool {
        let mut maybe = text.contains(&b'\\');
        let mut rest = text;
        while let (false, Some(p)) = (maybe, rest.iter().position(|&b| b == b'"')) {
            rest = &rest[p + 1..];
            maybe =
                [&b"moving\""[..], b"movement\"", b"task\"", b"phase\""].iter().any(|k| rest.starts_with(k));
        }
        maybe
    }

    pub fn len(&self) -> usize {
        Series::len(&self.t)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Write every record with its labels appended.
    pub fn write_labelled(&self, labels: &[Label], out: &mut impl Write) -> Result<()> {
        self.write_with(|lo, hi| labels.get(lo..hi).map(<[Label]>::to_vec).unwrap_or_default(), out)
    }

    /// Write every record with the labels of `seg` appended, made a block at a time.
    pub fn write_segmented(&self, seg: &Segmentation, out: &mut impl Write) -> Result<()> {
        self.write_with(|lo, hi| seg.labels_in(lo, hi), out)
    }

    /// Pass 2: read the records again and write each with its labels; `labels(lo, hi)` gives
    /// the labels of samples `lo..hi`.
    fn write_with(&self, labels: impl Fn(usize, usize) -> Vec<Label>, out: &mut impl Write) -> Result<()> {
        const BLOCK: usize = 1 << 16;
        let io = |e: std::io::Error| Error::io(cli::STDOUT, &e);
        let mut lines = self.again.lines(&self.name)?;
        let changed = || twopass::changed(&self.name);
        let mut buf = Vec::with_capacity(1 << 17);
        let n = self.len();
        let mut bytes = 0u64;
        let mut block: Vec<Label> = Vec::new();
        for i in 0..n {
            if i % BLOCK == 0 {
                block = labels(i, (i + BLOCK).min(n));
            }
            let l = block.get(i % BLOCK).copied().unwrap_or_default();
            // A JSON object, so the trimmed line ends with `}`.
            let line = match lines.next_line()? {
                Some(line) if line.last() == Some(&b'}') => line,
                _ => return Err(changed()),
            };
            bytes += line.len() as u64;
            let again = match Self::may_have_output_field(line) {
                true => {
                    let text = String::from_utf8(line.to_vec()).map_err(|_| changed())?;
                    let r = Record::parse(text).map_err(|_| changed())?;
                    [MOVING, MOVEMENT, TASK, PHASE].iter().any(|k| r.has(k)).then_some(r)
                }
                false => None,
            };
            match again {
                Some(mut r) => {
                    r.set(MOVING, &l.movement.is_some());
                    r.set(MOVEMENT, &l.movement);
                    r.set(TASK, &l.task);
                    r.set(PHASE, &l.phase);
                    r.write_to(&mut buf);
                }
                None => {
                    buf.extend_from_slice(&line[..line.len() - 1]);
                    buf.extend_from_slice(if l.movement.is_some() {
                        b",\"moving\":true"
                    } else {
                        b",\"moving\":false"
                    });
                    push_opt(&mut buf, b",\"movement\":", l.movement);
                    push_opt(&mut buf, b",\"task\":", l.task);
                    push_opt(&mut buf, b",\"phase\":", l.phase.map(u32::from));
                    buf.extend_from_slice(b"}\n");
                }
            }
            if buf.len() >= 1 << 16 {
                out.write_all(&buf).map_err(io)?;
                buf.clear();
            }
        }
        if bytes != self.again.text_bytes() || lines.next_line()?.is_some() {
            return Err(changed());
        }
        out.write_all(&buf).map_err(io)?;
        out.flush().map_err(io)
    }
}

fn push_opt(buf: &mut Vec<u8>, key: &[u8], v: Option<u32>) {
    buf.extend_from_slice(key);
    match v {
        Some(v) => {
            let mut b = [0u8; 10];
            let mut i = b.len();
            let mut v = v;
            loop {
                i -= 1;
                b[i] = b'0' + (v % 10) as u8;
                v /= 10;
                if v == 0 {
                    break;
                }
            }
            buf.extend_from_slice(&b[i..]);
        }
        None => buf.extend_from_slice(b"null"),
    }
}

/// Ω of the angular velocity `gyr` (one record of 3 values a sample): the three axes
/// through one [`ZeroPhase`] (spilled), then `sqrt((x² + y²) + z²)` sample by sample, in the
/// order of [`crate::dynamos::omega`], into a spill. The caller removes `gyr` once read.
/// The three axes of `gyr` low-passed by `lp` (zero phase), a spill of 3 values a sample
/// (`--rest-bias`; the same numbers as [`crate::dynamos::axes`]).
fn filtered(gyr: &Spill, lp: &Lowpass) -> Result<Spill> {
    let mut zp = ZeroPhase::<3>::new(lp)?;
    {
        let mut r = gyr.forward()?;
        while let Some(v) = r.next_rec()? {
            zp.push([v[0], v[1], v[2]])?;
        }
    }
    // Errors in the order of the in-memory filter: x, then y, then z.
    zp.finish()
}

fn omega(gyr: &Spill, lp: &Lowpass) -> Result<Spill> {
    let f = filtered(gyr, lp)?;
    let mut out = SpillWriter::create("dynamos-segment-omega", 1)?;
    let mut r = f.forward()?;
    while let Some(v) = r.next_rec()? {
        let (a, b, c) = (v[0], v[1], v[2]);
        out.push(&[(((0.0 + a * a) + b * b) + c * c).sqrt()])?;
    }
    out.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integers_print_like_serde() {
        let mut b = Vec::new();
        for v in [0u32, 7, 10, 4_294_967_295] {
            b.clear();
            push_opt(&mut b, b"", Some(v));
            assert_eq!(String::from_utf8(b.clone()).unwrap(), serde_json::to_string(&v).unwrap());
        }
        b.clear();
        push_opt(&mut b, b"k:", None);
        assert_eq!(b, b"k:null");
    }
}
