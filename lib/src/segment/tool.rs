//! The `dynamos-segment` stream filter: read a whole recording (the threshold needs the
//! global max of Ω), segment it, write every record back with `moving`, `movement`, `task`
//! and `phase` appended (records out = records in, same order), and optionally a report.
//!
//! Memory: the records are kept as their original text in one buffer (about the size of
//! the input) plus 32 bytes of `t` and `gyr` per sample; a record is re-parsed only when it
//! already carries one of the four output fields (a second run), which are then replaced
//! in place.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::events::Reference;
use super::postprocess::{Change, Interval};
use super::{Label, Params, Segmentation};
use crate::cli;
use crate::error::{Error, Result};
use crate::schema::{GYR, MOVEMENT, MOVING, PHASE, TASK};
use crate::stream::Record;

/// Options of the `dynamos-segment` command.
#[derive(Debug, Clone, Default)]
pub struct Options {
    pub params: Params,
    pub report: Option<PathBuf>,
}

/// A recording held in memory as text.
pub struct Recording {
    pub name: String,
    pub t: Vec<f64>,
    pub gyr: Vec<[f64; 3]>,
    /// Record text in chunks (no reallocation copies of a large buffer); each chunk holds
    /// whole lines, `lines[c]` of them.
    chunks: Vec<Vec<u8>>,
    lines: Vec<usize>,
    /// End of each line inside its chunk.
    ends: Vec<u32>,
    /// Records that already have an output field, by sample index.
    reparse: Vec<(usize, Record)>,
    /// Input line of each sample (for messages about gaps).
    line_no: Vec<usize>,
}

impl Recording {
    /// Read every record of `input`; `gyr` is required on each.
    pub fn read(input: Option<&Path>) -> Result<Recording> {
        let mut r = cli::reader(input)?;
        let mut rec = Recording {
            name: r.name().to_owned(),
            t: Vec::new(),
            gyr: Vec::new(),
            chunks: Vec::new(),
            lines: Vec::new(),
            ends: Vec::new(),
            reparse: Vec::new(),
            line_no: Vec::new(),
        };
        while let Some(x) = r.next_record()? {
            rec.t.push(x.f64("t").map_err(|m| r.err(m))?);
            rec.gyr.push(x.vec3(GYR).map_err(|m| r.err(m))?);
            rec.line_no.push(x.line_no);
            let text = rec.push_text(&x);
            if Self::has_output_field(&x, text) {
                rec.reparse.push((rec.t.len() - 1, x));
            }
        }
        if rec.t.is_empty() {
            return Err(Error::data_in(rec.name, "no samples to segment"));
        }
        Ok(rec)
    }

    /// Append the record's text; returns it.
    fn push_text(&mut self, x: &Record) -> &[u8] {
        const CHUNK: usize = 4 << 20;
        // A new chunk when this one is nearly full; a longer line just grows the chunk.
        // Chunks stay below 4 MiB + one line (≤ 16 MiB), so offsets fit in u32.
        if self.chunks.last().is_none_or(|c| c.len() + (64 << 10) > CHUNK) {
            self.chunks.push(Vec::with_capacity(CHUNK));
            self.lines.push(0);
        }
        match (self.chunks.last_mut(), self.lines.last_mut()) {
            (Some(c), Some(n)) => {
                let start = c.len();
                x.write_to(c);
                *n += 1;
                self.ends.push(c.len() as u32);
                &c[start..]
            }
            _ => &[],
        }
    }

    /// Whether the record may carry an output field: a cheap scan of its text for the
    /// quoted names (or any escape, which could spell one), confirmed by a real look-up.
    fn has_output_field(x: &Record, text: &[u8]) -> bool {
        let mut maybe = text.contains(&b'\\');
        let mut rest = text;
        while let (false, Some(p)) = (maybe, rest.iter().position(|&b| b == b'"')) {
            rest = &rest[p + 1..];
            maybe =
                [&b"moving\""[..], b"movement\"", b"task\"", b"phase\""].iter().any(|k| rest.starts_with(k));
        }
        maybe && [MOVING, MOVEMENT, TASK, PHASE].iter().any(|k| x.has(k))
    }

    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Write every record with its labels appended.
    pub fn write_labelled(&self, labels: &[Label], out: &mut impl Write) -> Result<()> {
        let io = |e: std::io::Error| Error::io(cli::STDOUT, &e);
        let mut again = self.reparse.iter().peekable();
        let mut buf = Vec::with_capacity(1 << 17);
        let mut ends = self.ends.iter().zip(labels).enumerate();
        for (chunk, &n) in self.chunks.iter().zip(&self.lines) {
            let mut start = 0;
            for (i, (&end, l)) in ends.by_ref().take(n) {
                let end = end as usize;
                // The line without its newline; a JSON object, so it ends with `}`.
                let line = &chunk[start..end - 1];
                start = end;
                match again.next_if(|(j, _)| *j == i) {
                    Some((_, r)) => {
                        let mut r = r.clone();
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

/// `dynamos-segment` (the default mode).
pub fn run(input: Option<&Path>, opts: &Options) -> Result<()> {
    opts.params.validate()?;
    let rec = Recording::read(input)?;
    let seg = super::segment(&rec.t, &rec.gyr, &opts.params).map_err(|e| e.in_input(rec.name.clone()))?;
    let labels = seg.labels();
    let gaps = time_gaps(&rec);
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
                    rec.line_no.get(first).copied().unwrap_or(0),
                    i + 1,
                    task.phases.len(),
                    if task.phases.len() == 1 { "" } else { "s" }
                );
            }
        }
    }
    let mut out = std::io::BufWriter::with_capacity(1 << 16, std::io::stdout().lock());
    rec.write_labelled(&labels, &mut out)?;
    if let Some(path) = &opts.report {
        let mut value =
            serde_json::to_value(report(&rec, &seg, &opts.params)).map_err(|e| Error::data(e.to_string()))?;
        if let Some(obj) = value.as_object_mut() {
            obj.insert("time_gaps".into(), serde_json::to_value(&gaps).unwrap_or_default());
        }
        cli::write_json(path, &value)?;
    }
    Ok(())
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

/// Steps of `t` longer than `GAP_FACTOR` median steps.
pub fn time_gaps(rec: &Recording) -> Vec<TimeGap> {
    let t = &rec.t;
    let mut dts: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if dts.is_empty() {
        return Vec::new();
    }
    dts.sort_by(f64::total_cmp);
    let median = dts[dts.len() / 2];
    t.windows(2)
        .enumerate()
        .filter(|(_, w)| w[1] - w[0] > GAP_FACTOR * median)
        .map(|(i, w)| TimeGap {
            line: rec.line_no.get(i + 1).copied().unwrap_or(0),
            t_before_s: w[0],
            t_after_s: w[1],
            dt_s: w[1] - w[0],
            median_step_s: median,
        })
        .collect()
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

fn span(t: &[f64], i: &Interval) -> [f64; 2] {
    [t[i.on], t[i.off]]
}

/// The report of one segmentation.
pub fn report<'a>(rec: &'a Recording, seg: &'a Segmentation, params: &'a Params) -> Report<'a> {
    let t = &rec.t;
    let ints = &seg.post.intervals;
    let movements = ints
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let f = seg.feat(t, k);
            MovementRow {
                movement: k + 1,
                onset_s: t[m.on],
                offset_s: t[m.off],
                onset_sample: m.on,
                offset_sample: m.off,
                duration_s: f.dur(),
                peak_omega_rad_s: f.height,
            }
        })
        .collect();
    let dt = 1.0 / seg.fs_hz;
    let corrections = seg
        .post
        .changes
        .iter()
        .map(|c| match c {
            Change::Merge { parts, into, median } => CorrectionRow {
                kind: "merge",
                from_s: parts.iter().map(|i| span(t, i)).collect(),
                into_s: vec![span(t, into)],
                at_s: None,
                median_s: median * dt,
            },
            Change::Split { from, at, into, median } => CorrectionRow {
                kind: "split",
                from_s: vec![span(t, from)],
                into_s: into.iter().map(|i| span(t, i)).collect(),
                at_s: Some(t[*at]),
                median_s: median * dt,
            },
        })
        .collect();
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
                        let f = seg.feat(t, p);
                        PhaseRow {
                            phase: j + 1,
                            movement: p + 1,
                            onset_s: f.on_s,
                            offset_s: f.off_s,
                            duration_s: f.dur(),
                            height_rad_s: f.height,
                            gap_after_s: task.phases.get(j + 1).map(|&q| t[ints[q].on] - f.off_s),
                        }
                    })
                    .collect();
                let dropped: Vec<usize> =
                    task.movements.iter().filter(|m| !task.phases.contains(m)).map(|m| m + 1).collect();
                if phases.len() < 4 {
                    incomplete_tasks.push(ti + 1);
                }
                if !dropped.is_empty() {
                    corrected_tasks.push(ti + 1);
                }
                TaskRow {
                    task: ti + 1,
                    onset_s: phases.first().map(|p| p.onset_s),
                    offset_s: phases.last().map(|p| p.offset_s),
                    split_span_s: span(t, &task.span),
                    movements: task.movements.iter().map(|m| m + 1).collect(),
                    incomplete: phases.len() < 4,
                    phases,
                    dropped,
                    event_cost: task.cost,
                }
            })
            .collect()
    });
    Report {
        tool: "dynamos-segment",
        input: &rec.name,
        samples: rec.len(),
        fs_hz: seg.fs_hz,
        params,
        omega_max_rad_s: seg.omega_max,
        threshold_rad_s: seg.threshold,
        region_s: span(t, &seg.region),
        excluded_burst_s: seg.excluded.as_ref().map(|e| span(t, e)),
        movements_before_postprocessing: seg.raw.len(),
        passes_run: seg.post.passes_run,
        corrections,
        movements,
        tasks,
        event_reference: seg.reference.as_ref(),
        incomplete_tasks,
        corrected_tasks,
    }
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
        let gaps = time_gaps(&rec);
        std::fs::remove_file(&path).unwrap();
        assert_eq!(gaps.len(), 1);
        assert_eq!(gaps[0].line, 52);
        assert!((gaps[0].dt_s - 0.51).abs() < 1e-12 && (gaps[0].median_step_s - 0.01).abs() < 1e-12);
    }
}
