//! The `--report` of `dynamos-segment` ([`Report`]): its rows, its making from a
//! segmentation, and its writing (keys sorted at every level, as `cli::write_json` writes
//! a `serde_json::Value`, one row at a time).

use std::io::Write;

use serde::{Serialize, Serializer};

use super::Recording;
use crate::events::Reference;
use crate::postprocess::{Change, Interval};
use crate::series::Series;
use crate::{Params, Segmentation};
use imutraj_core::error::Result;
use imutraj_core::gap::StepClock;

/// A step in `t` longer than [`GAP_FACTOR`] nominal steps (dropped packets, the shared
/// rule of [`imutraj_core::gap`]): the filter and the threshold see straight through it, so
/// it is reported, never hidden.
#[derive(Serialize, Debug, PartialEq)]
pub struct TimeGap {
    /// Input line of the first sample after the gap.
    pub line: usize,
    pub t_before_s: f64,
    pub t_after_s: f64,
    pub dt_s: f64,
    /// The stream's nominal step at the gap ([`StepClock::nominal`]), s.
    pub median_step_s: f64,
}

pub use imutraj_core::gap::GAP_FACTOR;

/// Steps of `t` that are gaps by the shared rule ([`StepClock`], one pass over the `t` spill).
pub fn time_gaps(rec: &Recording) -> Result<Vec<TimeGap>> {
    let t = &rec.t;
    let mut clock = StepClock::new(None);
    let mut out = Vec::new();
    let mut prev = f64::NAN;
    t.scan(0, Series::len(t), &mut |i, v| {
        if let Some(g) = clock.next(v) {
            out.push(TimeGap {
                line: rec.line_of(i),
                t_before_s: prev,
                t_after_s: v,
                dt_s: g.dt_s,
                median_step_s: g.nominal_s.unwrap_or(f64::NAN),
            });
        }
        prev = v;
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
    /// The phase that `--phase4-search` found in the hold (absent without it or when none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub searched_phase: Option<usize>,
}

/// The report (its JSON keys are sorted when written, [`write_report`]).
#[derive(Serialize)]
pub struct Report {
    pub tool: &'static str,
    pub input: String,
    pub samples: usize,
    pub fs_hz: f64,
    pub params: Params,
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
    pub event_reference: Option<Reference>,
    /// Tasks (1-based) with fewer than four phases.
    pub incomplete_tasks: Vec<usize>,
    /// Tasks (1-based) whose extra movements the event correction dropped.
    pub corrected_tasks: Vec<usize>,
    pub time_gaps: Vec<TimeGap>,
    /// Tasks whose split span is far from the others' (`--force-tasks` kept them).
    pub suspect_tasks: Vec<SuspectTask>,
}

/// A task of the split that does not look like one task (issue 19): its split span is under
/// a quarter (`kind` "not_a_task") or over 2.5 times (`kind` "several_tasks") the median of
/// the other tasks' spans.
#[derive(Debug, Clone, Serialize)]
pub struct SuspectTask {
    pub task: usize,
    pub kind: &'static str,
    pub span_s: f64,
    pub median_other_span_s: f64,
    /// With `--tasks 1`: the groups of movement, [first, last] active sample, s, that look
    /// like several tasks (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub groups_s: Option<Vec<[f64; 2]>>,
}

fn span<T: Series + ?Sized>(t: &T, i: &Interval) -> Result<[f64; 2]> {
    Ok([t.get(i.on)?, t.get(i.off)?])
}

/// The report of one segmentation with its time gaps (reads `t` at the movement boundaries
/// from its spill).
pub fn report(
    rec: &Recording,
    seg: &Segmentation,
    params: &Params,
    time_gaps: Vec<TimeGap>,
) -> Result<Report> {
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
                    searched_phase: task.searched,
                })
            })
            .collect::<Result<Vec<_>>>()
    });
    let tasks = tasks.transpose()?;
    Ok(Report {
        tool: "dynamos-segment",
        input: rec.name.clone(),
        samples: rec.len(),
        fs_hz: seg.fs_hz,
        params: params.clone(),
        omega_max_rad_s: seg.omega_max,
        threshold_rad_s: seg.threshold,
        region_s: span(t, &seg.region)?,
        excluded_burst_s: seg.excluded.as_ref().map(|e| span(t, e)).transpose()?,
        movements_before_postprocessing: seg.raw.len(),
        passes_run: seg.post.passes_run,
        corrections,
        movements,
        tasks,
        event_reference: seg.reference.clone(),
        incomplete_tasks,
        corrected_tasks,
        time_gaps,
        suspect_tasks: Vec::new(),
    })
}

/// A value serialised through its `serde_json::Value`, whose objects keep their keys sorted.
struct Sorted<'a, T: ?Sized>(&'a T);

impl<T: Serialize + ?Sized> Serialize for Sorted<'_, T> {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        serde_json::to_value(self.0).map_err(serde::ser::Error::custom)?.serialize(s)
    }
}

/// A sequence of [`Sorted`] elements: one `Value` at a time in memory.
struct EachSorted<'a, T>(&'a [T]);

impl<T: Serialize> Serialize for EachSorted<'_, T> {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_seq(self.0.iter().map(Sorted))
    }
}

/// [`Report`] with its fields in sorted order, each nested object sorted through
/// [`Sorted`]: what `cli::write_json` writes of the whole report's `Value`, without that
/// `Value` in memory (the long arrays go one row at a time).
#[derive(Serialize)]
struct SortedReport<'a> {
    corrected_tasks: Sorted<'a, [usize]>,
    corrections: EachSorted<'a, CorrectionRow>,
    event_reference: Sorted<'a, Option<Reference>>,
    excluded_burst_s: Sorted<'a, Option<[f64; 2]>>,
    fs_hz: f64,
    incomplete_tasks: Sorted<'a, [usize]>,
    input: &'a str,
    movements: EachSorted<'a, MovementRow>,
    movements_before_postprocessing: usize,
    omega_max_rad_s: f64,
    params: Sorted<'a, Params>,
    passes_run: usize,
    region_s: Sorted<'a, [f64; 2]>,
    samples: usize,
    suspect_tasks: EachSorted<'a, SuspectTask>,
    tasks: Option<EachSorted<'a, TaskRow>>,
    threshold_rad_s: f64,
    time_gaps: EachSorted<'a, TimeGap>,
    tool: &'static str,
}

/// Write the report as `cli::write_json` writes its `serde_json::Value` (keys sorted at
/// every level, pretty, a final newline), one row of the long arrays at a time.
pub fn write_report<W: Write>(w: &mut W, r: &Report) -> std::io::Result<()> {
    let sorted = SortedReport {
        corrected_tasks: Sorted(&r.corrected_tasks),
        corrections: EachSorted(&r.corrections),
        event_reference: Sorted(&r.event_reference),
        excluded_burst_s: Sorted(&r.excluded_burst_s),
        fs_hz: r.fs_hz,
        incomplete_tasks: Sorted(&r.incomplete_tasks),
        input: &r.input,
        movements: EachSorted(&r.movements),
        movements_before_postprocessing: r.movements_before_postprocessing,
        omega_max_rad_s: r.omega_max_rad_s,
        params: Sorted(&r.params),
        passes_run: r.passes_run,
        region_s: Sorted(&r.region_s),
        samples: r.samples,
        suspect_tasks: EachSorted(&r.suspect_tasks),
        tasks: r.tasks.as_deref().map(EachSorted),
        threshold_rad_s: r.threshold_rad_s,
        time_gaps: EachSorted(&r.time_gaps),
        tool: r.tool,
    };
    serde_json::to_writer_pretty(&mut *w, &sorted)?;
    w.write_all(b"\n")
}

#[cfg(test)]
mod tests {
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

    #[test]
    fn time_stamp_jitter_of_40_percent_is_no_gap() {
        // Each stamp moved by ±0.004 s at 100 Hz: steps alternate 0.002 and 0.018 s (the old
        // rule, 3 median steps, took the median 0.002 s and warned at every other sample).
        let path = std::env::temp_dir().join(format!("imutraj-jitter-{}.ndjson", std::process::id()));
        let text: String = (0..400)
            .map(|i| {
                let t = i as f64 * 0.01 + if i % 2 == 0 { 0.004 } else { -0.004 };
                format!("{{\"t\":{t},\"gyr\":[0,0,0]}}\n")
            })
            .collect();
        std::fs::write(&path, text).unwrap();
        let rec = Recording::read(Some(&path)).unwrap();
        let gaps = time_gaps(&rec).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!(gaps, Vec::new());
    }
}
