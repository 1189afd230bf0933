//! The `dynamos-segment` stream filter: read a whole recording (the threshold needs the
//! global max of Ω), segment it, write every record back with `moving`, `movement`, `task`
//! and `phase` appended (records out = records in, same order), and optionally a report.
//!
//! Memory is bounded whatever the length of the recording (issue 10): every per-sample
//! series lives in a temporary file in `$TMPDIR` ([`imutraj_core::spill`]), never in RAM.
//! - Pass 1 reads the records once: `t` goes to a spill (8 bytes a sample), `gyr` to another
//!   (24 bytes a sample), and, when the input is not a regular file, the record text to a
//!   temporary copy for pass 2.
//! - The sampling rate (exact median step, [`super::dynamos::median_step`]) is found by
//!   passes over the `t` spill; the gyroscope's three axes are low-pass filtered by a
//!   streaming [`imutraj_math::filter::zerophase::ZeroPhase`] (bit for bit SciPy's `sosfiltfilt`
//!   on each axis), the `gyr` spill is removed, and Ω (8 bytes a sample) is written to its
//!   own spill.
//! - [`super::segment_series`] reads Ω in whole passes (max, task split, threshold, runs)
//!   and one movement at a time (post-processing, refinement, peaks); `t` only at movement
//!   boundaries. What stays in memory is per movement (a few tens of bytes each).
//! - Pass 2 reads the records again — from the input file when it is a regular file, else
//!   from the copy — and appends the labels, made 64 k samples at a time. A record is
//!   re-parsed only when it already carries one of the four output fields (a second run),
//!   which are then replaced in place.

use std::io::{BufReader, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::events::Reference;
use super::postprocess::{Change, Interval};
use super::series::Series;
use super::{Label, Params, Segmentation};
use imutraj_core::cli::{self, LineMap, Lines, TempFile};
use imutraj_core::error::{Error, Result};
use imutraj_core::schema::{GYR, MOVEMENT, MOVING, PHASE, TASK};
use imutraj_core::spill::{Spill, SpillWriter};
use imutraj_core::stream::Record;
use imutraj_math::filter::Lowpass;
use imutraj_math::filter::zerophase::ZeroPhase;

/// Options of the `dynamos-segment` command.
#[derive(Debug, Clone, Default)]
pub struct Options {
    pub params: Params,
    pub report: Option<PathBuf>,
}

/// Where pass 2 reads the records again.
enum Source {
    File(PathBuf),
    Copy(TempFile),
}

/// A recording: the numbers the segmentation needs (on disk), and where its records are.
pub struct Recording {
    pub name: String,
    /// Timestamps, s.
    pub t: Spill,
    /// Angular velocity, x y z of each sample in turn (3 per sample); `None` once Ω is made.
    gyr: Option<Spill>,
    source: Source,
    /// Input line of each sample.
    lines: LineMap,
    /// Bytes of record text (trimmed lines), to check that pass 2 reads the same records.
    text_bytes: u64,
    /// The median step of `t`, once computed.
    median_step: std::cell::Cell<Option<f64>>,
}

impl Recording {
    /// Read every record of `input`; `gyr` is required on each.
    pub fn read(input: Option<&Path>) -> Result<Recording> {
        let mut r = cli::reader(input)?;
        let (source, mut copy) = match cli::rereadable(input) {
            Some(p) => (Source::File(p.to_owned()), None),
            None => {
                let (f, w) = TempFile::create("dynamos-segment")?;
                (Source::Copy(f), Some(w))
            }
        };
        let name = r.name().to_owned();
        let (mut t, mut gyr) =
            (SpillWriter::create("dynamos-segment-t", 1)?, SpillWriter::create("dynamos-segment-gyr", 3)?);
        let mut lines = LineMap::default();
        let mut text_bytes = 0;
        let mut buf = Vec::with_capacity(1 << 17);
        while let Some(x) = r.next_record()? {
            let i = t.len();
            t.push(&[x.f64("t").map_err(|m| r.err(m))?])?;
            gyr.push(&x.vec3(GYR).map_err(|m| r.err(m))?)?;
            lines.push(i, x.line_no);
            let start = buf.len();
            x.write_to(&mut buf);
            text_bytes += (buf.len() - start - 1) as u64;
            match (&mut copy, &source) {
                (Some(w), Source::Copy(f)) if buf.len() >= 1 << 16 => {
                    w.write_all(&buf).map_err(|e| Error::io(f.path().display().to_string(), &e))?;
                    buf.clear();
                }
                (None, _) => buf.clear(),
                _ => {}
            }
        }
        if let (Some(mut w), Source::Copy(f)) = (copy, &source) {
            let io = |e: std::io::Error| Error::io(f.path().display().to_string(), &e);
            w.write_all(&buf).map_err(io)?;
            w.flush().map_err(io)?;
        }
        if t.is_empty() {
            return Err(Error::data_in(name, "no samples to segment"));
        }
        Ok(Recording {
            name,
            t: t.finish()?,
            gyr: Some(gyr.finish()?),
            source,
            lines,
            text_bytes,
            median_step: Default::default(),
        })
    }

    /// Segment the recording (once: the `gyr` spill is consumed). The same operations as
    /// [`super::segment`] on the same numbers, so the same result.
    pub fn segment(&mut self, p: &Params) -> Result<Segmentation> {
        p.validate()?;
        let fs_hz = 1.0 / self.median_step()?;
        let lp = Lowpass::butter(p.order, p.cutoff_hz, fs_hz)?;
        let gyr = self.gyr.take().ok_or_else(|| Error::data("the recording was already segmented"))?;
        let omega = omega(gyr, &lp)?;
        super::segment_series(&omega, &self.t, fs_hz, p)
    }

    /// The median step of `t` ([`super::dynamos::median_step`]; passes over the spill the
    /// first time only). Fewer than two samples: the sampling-rate error.
    pub fn median_step(&self) -> Result<f64> {
        if let Some(m) = self.median_step.get() {
            return Ok(m);
        }
        let m = super::dynamos::median_step(&self.t)?;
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
        let (path, name) = match &self.source {
            Source::File(p) => (p.as_path(), self.name.clone()),
            Source::Copy(f) => (f.path(), f.path().display().to_string()),
        };
        let f = std::fs::File::open(path).map_err(|e| Error::io(name.clone(), &e))?;
        let mut lines = Lines::new(BufReader::with_capacity(1 << 16, f), name.clone());
        let changed = || Error::data_in(self.name.clone(), "the input changed while it was being read");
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
        if bytes != self.text_bytes || lines.next_line()?.is_some() {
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
/// order of [`super::dynamos::omega`], into a spill. `gyr` is removed once read.
fn omega(gyr: Spill, lp: &Lowpass) -> Result<Spill> {
    let mut zp = ZeroPhase::<3>::new(lp)?;
    {
        let mut r = gyr.forward()?;
        while let Some(v) = r.next_rec()? {
            zp.push([v[0], v[1], v[2]])?;
        }
    }
    drop(gyr);
    // Errors in the order of the in-memory filter: x, then y, then z.
    let f = zp.finish()?;
    let mut out = SpillWriter::create("dynamos-segment-omega", 1)?;
    let mut r = f.forward()?;
    while let Some(v) = r.next_rec()? {
        let (a, b, c) = (v[0], v[1], v[2]);
        out.push(&[(((0.0 + a * a) + b * b) + c * c).sqrt()])?;
    }
    out.finish()
}

/// `dynamos-segment` (the default mode).
pub fn run(input: Option<&Path>, opts: &Options) -> Result<()> {
    opts.params.validate()?;
    let mut rec = Recording::read(input)?;
    let seg = rec.segment(&opts.params).map_err(|e| e.in_input(rec.name.clone()))?;
    let gaps = time_gaps(&rec)?;
    for g in &gaps {
        eprintln!(
            "dynamos-segment: warning: {}:{}: gap of {:.3} s in t before this sample (median step {:.4} s); \
             segmentation across it is unreliable and downstream tools refuse to integrate across it",
            rec.name, g.line, g.dt_s, g.median_step_s
        );
    }
    if let Some(tasks) = &seg.tasks {
        for (i, task) in tasks.iter().enumerate() {
            if task.phases.len() < 4 {
                // The task's first sample: the onset of its first phase (the labels' span),
                // or of its split interval when no phase was kept.
                let first = task
                    .phases
                    .first()
                    .and_then(|&p| seg.post.intervals.get(p))
                    .map_or(task.span.on, |m| m.on);
                eprintln!(
                    "dynamos-segment: warning: {}:{}: task {} has {} phase{} (fewer than four; reported, not padded)",
                    rec.name,
                    rec.line_of(first),
                    i + 1,
                    task.phases.len(),
                    if task.phases.len() == 1 { "" } else { "s" }
                );
            }
        }
    }
    let mut out = std::io::BufWriter::with_capacity(1 << 16, std::io::stdout().lock());
    rec.write_segmented(&seg, &mut out)?;
    if let Some(path) = &opts.report {
        let name = path.display().to_string();
        let r = report(&rec, &seg, &opts.params)?;
        let f = std::fs::File::create(path).map_err(|e| Error::io(name.clone(), &e))?;
        let mut w = std::io::BufWriter::with_capacity(1 << 16, f);
        write_report(&mut w, &r, &gaps).and_then(|_| w.flush()).map_err(|e| Error::io(name, &e))?;
    }
    Ok(())
}

fn value<T: Serialize + ?Sized>(v: &T) -> std::io::Result<serde_json::Value> {
    serde_json::to_value(v).map_err(std::io::Error::other)
}

/// A JSON value, pretty-printed as `serde_json::to_string_pretty` of its `Value` (object
/// keys sorted, 2-space indent) and indented by `indent` spaces after every line break
/// (JSON text has no raw line break inside strings).
fn write_pretty<W: Write>(w: &mut W, v: &serde_json::Value, indent: usize) -> std::io::Result<()> {
    let text = serde_json::to_string_pretty(v).map_err(std::io::Error::other)?;
    let pad = " ".repeat(indent);
    for (k, line) in text.split('\n').enumerate() {
        if k > 0 {
            w.write_all(b"\n")?;
            w.write_all(pad.as_bytes())?;
        }
        w.write_all(line.as_bytes())?;
    }
    Ok(())
}

/// A JSON array of `items` at depth 1 of the report, one element converted at a time.
fn write_array<W: Write, T: Serialize>(w: &mut W, items: &[T]) -> std::io::Result<()> {
    if items.is_empty() {
        return w.write_all(b"[]");
    }
    w.write_all(b"[")?;
    for (k, x) in items.iter().enumerate() {
        w.write_all(if k == 0 { b"\n    " } else { b",\n    " })?;
        write_pretty(w, &value(x)?, 4)?;
    }
    w.write_all(b"\n  ]")
}

/// The report with `time_gaps` added, byte for byte what `cli::write_json` writes of its
/// `serde_json::Value` (keys sorted at every level, pretty, a final newline), without the
/// `Value` of the whole report in memory: the long arrays (movements, corrections, tasks,
/// gaps) are converted one element at a time.
fn write_report<W: Write>(w: &mut W, r: &Report, gaps: &[TimeGap]) -> std::io::Result<()> {
    enum Part<'a> {
        One(serde_json::Value),
        Movements(&'a [MovementRow]),
        Corrections(&'a [CorrectionRow]),
        Tasks(&'a [TaskRow]),
        Gaps(&'a [TimeGap]),
    }
    let mut parts: Vec<(&str, Part)> = vec![
        ("tool", Part::One(value(&r.tool)?)),
        ("input", Part::One(value(&r.input)?)),
        ("samples", Part::One(value(&r.samples)?)),
        ("fs_hz", Part::One(value(&r.fs_hz)?)),
        ("params", Part::One(value(r.params)?)),
        ("omega_max_rad_s", Part::One(value(&r.omega_max_rad_s)?)),
        ("threshold_rad_s", Part::One(value(&r.threshold_rad_s)?)),
        ("region_s", Part::One(value(&r.region_s)?)),
        ("excluded_burst_s", Part::One(value(&r.excluded_burst_s)?)),
        ("movements_before_postprocessing", Part::One(value(&r.movements_before_postprocessing)?)),
        ("passes_run", Part::One(value(&r.passes_run)?)),
        ("corrections", Part::Corrections(&r.corrections)),
        ("movements", Part::Movements(&r.movements)),
        ("tasks", r.tasks.as_deref().map_or(Part::One(serde_json::Value::Null), Part::Tasks)),
        ("event_reference", Part::One(value(&r.event_reference)?)),
        ("incomplete_tasks", Part::One(value(&r.incomplete_tasks)?)),
        ("corrected_tasks", Part::One(value(&r.corrected_tasks)?)),
        ("time_gaps", Part::Gaps(gaps)),
    ];
    parts.sort_by(|a, b| a.0.cmp(b.0));
    w.write_all(b"{")?;
    for (k, (key, part)) in parts.iter().enumerate() {
        w.write_all(if k == 0 { b"\n  " } else { b",\n  " })?;
        write_pretty(w, &value(key)?, 2)?;
        w.write_all(b": ")?;
        match part {
            Part::One(v) => write_pretty(w, v, 2)?,
            Part::Movements(x) => write_array(w, x)?,
            Part::Corrections(x) => write_array(w, x)?,
            Part::Tasks(x) => write_array(w, x)?,
            Part::Gaps(x) => write_array(w, x)?,
        }
    }
    w.write_all(b"\n}\n")
}

/// A step in `t` longer than [`GAP_FACTOR`] times the median step (dropped packets): the
/// filter and the threshold see straight through it, so it is reported, never hidden.
#[derive(Serialize, Debug, PartialEq)]
pub struct TimeGap {
    /// Input line of the first sample after the gap.
    pub line: usize,
    pub t_before_s: f64,
    pub t_after_s: f64,
    pub dt_s: f64,
    pub median_step_s: f64,
}

/// A step counts as a gap when it exceeds this many median steps.
pub const GAP_FACTOR: f64 = 3.0;

/// Steps of `t` longer than `GAP_FACTOR` median steps (passes over the `t` spill).
pub fn time_gaps(rec: &Recording) -> Result<Vec<TimeGap>> {
    let t = &rec.t;
    if Series::len(t) < 2 {
        return Ok(Vec::new());
    }
    let median = rec.median_step()?;
    let mut out = Vec::new();
    let mut prev: Option<f64> = None;
    t.scan(0, Series::len(t), &mut |i, v| {
        if let Some(p) = prev.replace(v)
            && v - p > GAP_FACTOR * median
        {
            out.push(TimeGap {
                line: rec.line_of(i),
                t_before_s: p,
                t_after_s: v,
                dt_s: v - p,
                median_step_s: median,
            });
        }
    })?;
    Ok(out)
}

#[derive(Serialize)]
pub struct MovementRow {
    pub movement: usize,
    pub onset_s: f64,
    pub offset_s: f64,
    pub onset_sample: usize,
    pub offset_sample: usize,
    pub duration_s: f64,
    pub peak_omega_rad_s: f64,
}

#[derive(Serialize)]
pub struct CorrectionRow {
    pub kind: &'static str,
    /// Movements before the change, [onset_s, offset_s].
    pub from_s: Vec<[f64; 2]>,
    /// Movements after the change.
    pub into_s: Vec<[f64; 2]>,
    /// Split point (the local minimum of Ω), s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub at_s: Option<f64>,
    /// Median duration M when the change was made, s.
    pub median_s: f64,
}

#[derive(Serialize)]
pub struct PhaseRow {
    pub phase: usize,
    pub movement: usize,
    pub onset_s: f64,
    pub offset_s: f64,
    pub duration_s: f64,
    pub height_rad_s: f64,
    /// Rest until the next phase's onset, s (null after the last).
    pub gap_after_s: Option<f64>,
}

#[derive(Serialize)]
pub struct TaskRow {
    pub task: usize,
    /// Onset of phase 1 and offset of the last phase (null when no phase).
    pub onset_s: Option<f64>,
    pub offset_s: Option<f64>,
    /// The span the task split found (10 % threshold), [first, last] active sample, s.
    pub split_span_s: [f64; 2],
    /// Every movement (1-based index) assigned to the task.
    pub movements: Vec<usize>,
    pub phases: Vec<PhaseRow>,
    /// Movements dropped by the event correction.
    pub dropped: Vec<usize>,
    /// Event-correction cost of the kept four (null when no correction was needed or
    /// no reference task existed).
    pub event_cost: Option<f64>,
    /// Fewer than four phases.
    pub incomplete: bool,
}

#[derive(Serialize)]
pub struct Report<'a> {
    pub tool: &'static str,
    pub input: &'a str,
    pub samples: usize,
    pub fs_hz: f64,
    pub params: &'a Params,
    /// max Ω over the region the threshold looks at.
    pub omega_max_rad_s: f64,
    pub threshold_rad_s: f64,
    /// That region, [first, last] s (the whole recording unless a burst was excluded).
    pub region_s: [f64; 2],
    /// A burst at either end that the task split found not to be a task, [onset, offset] s.
    pub excluded_burst_s: Option<[f64; 2]>,
    pub movements_before_postprocessing: usize,
    pub passes_run: usize,
    pub corrections: Vec<CorrectionRow>,
    pub movements: Vec<MovementRow>,
    pub tasks: Option<Vec<TaskRow>>,
    /// Means over the tasks with exactly four phases (the event-correction reference).
    pub event_reference: Option<&'a Reference>,
    /// Tasks (1-based) with fewer than four phases.
    pub incomplete_tasks: Vec<usize>,
    /// Tasks (1-based) whose extra movements the event correction dropped.
    pub corrected_tasks: Vec<usize>,
}

fn span<T: Series + ?Sized>(t: &T, i: &Interval) -> Result<[f64; 2]> {
    Ok([t.get(i.on)?, t.get(i.off)?])
}

/// The report of one segmentation (reads `t` at the movement boundaries from its spill).
pub fn report<'a>(rec: &'a Recording, seg: &'a Segmentation, params: &'a Params) -> Result<Report<'a>> {
    let t = &rec.t;
    let ints = &seg.post.intervals;
    let movements = ints
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let f = seg.feat(t, k)?;
            Ok(MovementRow {
                movement: k + 1,
                onset_s: f.on_s,
                offset_s: f.off_s,
                onset_sample: m.on,
                offset_sample: m.off,
                duration_s: f.dur(),
                peak_omega_rad_s: f.height,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let dt = 1.0 / seg.fs_hz;
    let corrections = seg
        .post
        .changes
        .iter()
        .map(|c| {
            Ok(match c {
                Change::Merge { parts, into, median } => CorrectionRow {
                    kind: "merge",
                    from_s: parts.iter().map(|i| span(t, i)).collect::<Result<_>>()?,
                    into_s: vec![span(t, into)?],
                    at_s: None,
                    median_s: median * dt,
                },
                Change::Split { from, at, into, median } => CorrectionRow {
                    kind: "split",
                    from_s: vec![span(t, from)?],
                    into_s: into.iter().map(|i| span(t, i)).collect::<Result<_>>()?,
                    at_s: Some(t.get(*at)?),
                    median_s: median * dt,
                },
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let mut incomplete_tasks = Vec::new();
    let mut corrected_tasks = Vec::new();
    let tasks = seg.tasks.as_ref().map(|ts| {
        ts.iter()
            .enumerate()
            .map(|(ti, task)| {
                let phases: Vec<PhaseRow> = task
                    .phases
                    .iter()
                    .enumerate()
                    .map(|(j, &p)| {
                        let f = seg.feat(t, p)?;
                        let next_on = task.phases.get(j + 1).map(|&q| t.get(ints[q].on)).transpose()?;
                        Ok(PhaseRow {
                            phase: j + 1,
                            movement: p + 1,
                            onset_s: f.on_s,
                            offset_s: f.off_s,
                            duration_s: f.dur(),
                            height_rad_s: f.height,
                            gap_after_s: next_on.map(|on| on - f.off_s),
                        })
                    })
                    .collect::<Result<_>>()?;
                let dropped: Vec<usize> =
                    task.movements.iter().filter(|m| !task.phases.contains(m)).map(|m| m + 1).collect();
                if phases.len() < 4 {
                    incomplete_tasks.push(ti + 1);
                }
                if !dropped.is_empty() {
                    corrected_tasks.push(ti + 1);
                }
                Ok(TaskRow {
                    task: ti + 1,
                    onset_s: phases.first().map(|p| p.onset_s),
                    offset_s: phases.last().map(|p| p.offset_s),
                    split_span_s: span(t, &task.span)?,
                    movements: task.movements.iter().map(|m| m + 1).collect(),
                    incomplete: phases.len() < 4,
                    phases,
                    dropped,
                    event_cost: task.cost,
                })
            })
            .collect::<Result<Vec<_>>>()
    });
    let tasks = tasks.transpose()?;
    Ok(Report {
        tool: "dynamos-segment",
        input: &rec.name,
        samples: rec.len(),
        fs_hz: seg.fs_hz,
        params,
        omega_max_rad_s: seg.omega_max,
        threshold_rad_s: seg.threshold,
        region_s: span(t, &seg.region)?,
        excluded_burst_s: seg.excluded.as_ref().map(|e| span(t, e)).transpose()?,
        movements_before_postprocessing: seg.raw.len(),
        passes_run: seg.post.passes_run,
        corrections,
        movements,
        tasks,
        event_reference: seg.reference.as_ref(),
        incomplete_tasks,
        corrected_tasks,
    })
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

#[cfg(test)]
mod gap_tests {
    use super::*;

    #[test]
    fn a_dropped_packet_burst_is_reported_at_its_line() {
        // 100 Hz with samples 0.50..0.99 s missing: one gap of 0.51 s before the 51st sample,
        // which is line 52 of the file (line 1 is a blank line, skipped by the reader).
        let path = std::env::temp_dir().join(format!("imutraj-gap-{}.ndjson", std::process::id()));
        let mut text = String::from("\n");
        for i in (0..50).chain(100..150) {
            text.push_str(&format!("{{\"t\":{},\"gyr\":[0,0,0]}}\n", i as f64 / 100.0));
        }
        std::fs::write(&path, text).unwrap();
        let rec = Recording::read(Some(&path)).unwrap();
        let gaps = time_gaps(&rec).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!(gaps.len(), 1);
        assert_eq!(gaps[0].line, 52);
        assert!((gaps[0].dt_s - 0.51).abs() < 1e-12 && (gaps[0].median_step_s - 0.01).abs() < 1e-12);
    }
}

#[cfg(test)]
mod spill_tests {
    use super::*;

    #[test]
    fn the_spilled_path_equals_the_in_memory_segmentation() {
        // Two tasks of four phases, one phase a double bump (a long movement with a dip: split)
        // and a small extra movement (merged or dropped), at 100 Hz with jittered timestamps,
        // through a file: Ω, t and gyr on disk. Same intervals, changes, peaks, threshold and
        // labels as `segment` on the numbers in memory.
        let mut b = Vec::new();
        for task in 0..2 {
            let t0 = 1.0 + 25.0 * task as f64;
            for j in 0..4 {
                b.push((t0 + 3.0 * j as f64, 1.5, 2.0 + 0.1 * j as f64));
            }
            b.push((t0 + 12.0, 1.5, 2.0));
            b.push((t0 + 13.2, 1.5, 2.0));
        }
        b.push((28.6, 0.3, 0.8));
        let (mut t, g) = super::super::tests::bumps(6000, &b);
        for (i, ti) in t.iter_mut().enumerate() {
            *ti += 1e-5 * ((i * 7919) % 13) as f64;
        }
        let path = std::env::temp_dir().join(format!("imutraj-spill-{}.ndjson", std::process::id()));
        let mut text = String::new();
        for (ti, gi) in t.iter().zip(&g) {
            text.push_str(&format!("{{\"t\":{ti},\"gyr\":[{},{},{}]}}\n", gi[0], gi[1], gi[2]));
        }
        std::fs::write(&path, text).unwrap();
        for p in [
            Params { tasks: Some(2), ..Params::default() },
            Params { tasks: Some(2), refine: Some(0.05), ..Params::default() },
            Params { threshold: super::super::dynamos::Threshold::Otsu, ..Params::default() },
        ] {
            let mut rec = Recording::read(Some(&path)).unwrap();
            let got = rec.segment(&p).unwrap();
            let want = super::super::segment(&t, &g, &p).unwrap();
            assert!(want.post.changes.iter().any(|c| matches!(c, Change::Split { .. })), "no split tried");
            assert_eq!(got.post.intervals, want.post.intervals);
            assert_eq!(got.post.changes, want.post.changes);
            assert_eq!(got.raw, want.raw);
            assert_eq!(got.heights, want.heights);
            assert_eq!(
                (got.threshold, got.omega_max, got.fs_hz),
                (want.threshold, want.omega_max, want.fs_hz)
            );
            assert_eq!(got.labels(), want.labels());
            // Spilled once only.
            assert!(rec.segment(&p).is_err());
            // The report written a row at a time is the one of the whole `Value`.
            let r = report(&rec, &got, &p).unwrap();
            for gaps in [
                vec![],
                vec![TimeGap { line: 7, t_before_s: 0.5, t_after_s: 1.5, dt_s: 1.0, median_step_s: 0.01 }],
            ] {
                let mut v = serde_json::to_value(&r).unwrap();
                v.as_object_mut().unwrap().insert("time_gaps".into(), serde_json::to_value(&gaps).unwrap());
                let want = serde_json::to_string_pretty(&v).unwrap() + "\n";
                let mut out = Vec::new();
                write_report(&mut out, &r, &gaps).unwrap();
                assert_eq!(String::from_utf8(out).unwrap(), want);
            }
        }
        std::fs::remove_file(&path).unwrap();
    }
}
