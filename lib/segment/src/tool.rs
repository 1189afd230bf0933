//! The `dynamos-segment` stream filter: read a whole recording (the threshold needs the
//! global max of Ω), segment it, write every record back with `moving`, `movement`, `task`
//! and `phase` appended (records out = records in, same order), and optionally a report.
//!
//! Memory is bounded whatever the length of the recording (issue 10): every per-sample
//! series lives in a temporary file in `$TMPDIR` ([`imutraj_core::spill`]), never in RAM.
//! - Pass 1 reads the records once ([`Recording::read`]): `t` goes to a spill (8 bytes a sample), `gyr` to another
//!   (24 bytes a sample), and, when the input is not a regular file, the record text to a
//!   temporary copy for pass 2 ([`imutraj_core::twopass`]).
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
//!
//! The files: `recording` ([`Recording`]: the two passes and Ω), `report` ([`Report`]:
//! the `--report` file);
//! here, the tool body [`run`] (options in, report out, warnings to a sink).

mod recording;
mod report;

use std::io::Write;
use std::path::{Path, PathBuf};

use super::Params;
use imutraj_core::error::{Error, Result};

pub use recording::Recording;
pub use report::{
    CorrectionRow, GAP_FACTOR, MovementRow, PhaseRow, Report, SuspectTask, TaskRow, TimeGap, report,
    time_gaps, write_report,
};

/// Options of the `dynamos-segment` command.
#[derive(Debug, Clone, Default)]
pub struct Options {
    pub params: Params,
    pub report: Option<PathBuf>,
    /// Label the tasks even when some do not look like one task (warned, in the report).
    pub force_tasks: bool,
}

/// The tasks of the split that do not look like one task (K ≥ 2; one task has nothing to
/// compare with): first the bursts, spanning under a quarter of the median span of the other
/// tasks; then, against the median of the other tasks that are not bursts, those spanning
/// over 2.5 times it (several tasks in one).
pub fn suspect_tasks(spans: &[usize], fs_hz: f64) -> Vec<SuspectTask> {
    let median_without = |i: usize, keep: &dyn Fn(usize) -> bool| {
        let mut v: Vec<usize> = (0..spans.len()).filter(|&j| j != i && keep(j)).map(|j| spans[j]).collect();
        imutraj_math::median::matlab_counts(&mut v)
    };
    let burst: Vec<bool> = (0..spans.len())
        .map(|i| median_without(i, &|_| true).is_some_and(|m| (spans[i] as f64) < 0.25 * m))
        .collect();
    let mut out = Vec::new();
    for (i, &n) in spans.iter().enumerate() {
        let (kind, med) = if burst[i] {
            ("not_a_task", median_without(i, &|_| true))
        } else {
            match median_without(i, &|j| !burst[j]) {
                Some(m) if n as f64 > 2.5 * m => ("several_tasks", Some(m)),
                _ => continue,
            }
        };
        let med = med.unwrap_or(0.0);
        out.push(SuspectTask {
            task: i + 1,
            kind,
            span_s: n as f64 / fs_hz,
            median_other_span_s: med / fs_hz,
            groups_s: None,
        });
    }
    out
}

/// `dynamos-segment` (the default mode): the records to stdout with their labels, the
/// report to `opts.report` when given; returns the report. Warnings (time gaps, tasks with
/// fewer than four phases) go to `warn`, as `input:line: message`, before the output.
pub fn run(input: Option<&Path>, opts: &Options, warn: &mut dyn FnMut(&str)) -> Result<Report> {
    opts.params.validate()?;
    let mut rec = Recording::read(input)?;
    let seg = rec.segment(&opts.params).map_err(|e| e.in_input(rec.name.clone()))?;
    let spans: Vec<usize> =
        seg.tasks.iter().flatten().map(|t| t.span.off.saturating_sub(t.span.on) + 1).collect();
    let mut suspects = suspect_tasks(&spans, seg.fs_hz);
    if !seg.several.is_empty() {
        // --tasks 1 on a recording whose movements fall into groups with holds inside,
        // separated by longer rests: several tasks.
        let t = &rec.t;
        let groups =
            seg.several.iter().map(|g| Ok([t.get(g.on)?, t.get(g.off)?])).collect::<Result<Vec<_>>>()?;
        let mut lens: Vec<usize> = seg.several.iter().map(|g| g.off + 1 - g.on).collect();
        let med = imutraj_math::median::matlab_counts(&mut lens).unwrap_or(0.0);
        let rests: Vec<f64> = groups.windows(2).map(|w| w[1][0] - w[0][1]).collect();
        let min_rest = rests.iter().copied().fold(f64::INFINITY, f64::min);
        let msg = format!(
            "--tasks 1, but the movements fall into {} groups separated by rests of {:.1} s or more (≥ {} × \
             every gap inside a group), two or more of them with holds between phases, as several tasks \
             would: groups at {}",
            groups.len(),
            min_rest,
            super::tasks::REST_JUMP,
            groups.iter().map(|g| format!("{:.1}–{:.1} s", g[0], g[1])).collect::<Vec<_>>().join(", ")
        );
        if !opts.force_tasks {
            return Err(Error::data_in(
                rec.name.clone(),
                format!("{msg}; check --tasks, or pass --force-tasks to label one task anyway"),
            ));
        }
        warn(&format!("{}: {msg} (--force-tasks: labelled anyway, `suspect_tasks` in the report)", rec.name));
        suspects.push(SuspectTask {
            task: 1,
            kind: "several_tasks",
            span_s: spans.first().map_or(0.0, |&n| n as f64 / seg.fs_hz),
            median_other_span_s: med / seg.fs_hz,
            groups_s: Some(groups),
        });
    }
    if !suspects.is_empty() && seg.several.is_empty() {
        let what = suspects
            .iter()
            .map(|s| {
                format!(
                    "task {} spans {:.1} s against the other tasks' median {:.1} s ({})",
                    s.task,
                    s.span_s,
                    s.median_other_span_s,
                    if s.kind == "not_a_task" { "a burst, not a task" } else { "several tasks in one?" }
                )
            })
            .collect::<Vec<_>>()
            .join("; ");
        let (k, n) = (spans.len(), suspects.len());
        let msg = format!(
            "--tasks {k}, but {n} of the {k} tasks found do{} not look like one task: {what}",
            if n == 1 { "es" } else { "" }
        );
        if !opts.force_tasks {
            return Err(Error::data_in(
                rec.name.clone(),
                format!("{msg}; check --tasks, or pass --force-tasks to label {k} tasks anyway"),
            ));
        }
        warn(&format!("{}: {msg} (--force-tasks: labelled anyway, `suspect_tasks` in the report)", rec.name));
    }
    let gaps = time_gaps(&rec)?;
    for g in &gaps {
        warn(&format!(
            "{}:{}: gap of {:.3} s in t before this sample (more than {GAP_FACTOR} × the nominal step {:.4} s); \
             segmentation across it is unreliable and orient, zupt and trajopt do not integrate a task across it",
            rec.name, g.line, g.dt_s, g.median_step_s
        ));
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
                warn(&format!(
                    "{}:{}: task {} has {} phase{} (fewer than four; reported, not padded)",
                    rec.name,
                    rec.line_of(first),
                    i + 1,
                    task.phases.len(),
                    if task.phases.len() == 1 { "" } else { "s" }
                ));
            }
        }
    }
    let mut out = std::io::BufWriter::with_capacity(1 << 16, std::io::stdout().lock());
    rec.write_segmented(&seg, &mut out)?;
    let mut r = report(&rec, &seg, &opts.params, gaps)?;
    r.suspect_tasks = suspects;
    if let Some(path) = &opts.report {
        let name = path.display().to_string();
        let f = std::fs::File::create(path).map_err(|e| Error::io(name.clone(), &e))?;
        let mut w = std::io::BufWriter::with_capacity(1 << 16, f);
        write_report(&mut w, &r).and_then(|_| w.flush()).map_err(|e| Error::io(name, &e))?;
    }
    Ok(r)
}

#[cfg(test)]
mod spill_tests {
    use super::*;
    use crate::postprocess::Change;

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
            Params {
                tasks: Some(2),
                postprocess: false,
                edges: Some(crate::edges::Edges {
                    factor: 2.0,
                    cutoff_hz: 6.0,
                    bias: Some(crate::edges::RestBias::default()),
                }),
                ..Params::default()
            },
        ] {
            let mut rec = Recording::read(Some(&path)).unwrap();
            let got = rec.segment(&p).unwrap();
            let want = super::super::segment(&t, &g, &p).unwrap();
            assert!(
                !p.postprocess || want.post.changes.iter().any(|c| matches!(c, Change::Split { .. })),
                "no split tried"
            );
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
            for gaps in [
                vec![],
                vec![TimeGap { line: 7, t_before_s: 0.5, t_after_s: 1.5, dt_s: 1.0, median_step_s: 0.01 }],
            ] {
                let r = report(&rec, &got, &p, gaps).unwrap();
                let v = serde_json::to_value(&r).unwrap();
                let want = serde_json::to_string_pretty(&v).unwrap() + "\n";
                let mut out = Vec::new();
                write_report(&mut out, &r).unwrap();
                assert_eq!(String::from_utf8(out).unwrap(), want);
            }
        }
        std::fs::remove_file(&path).unwrap();
    }
}

#[cfg(test)]
mod task_count_tests {
    use super::suspect_tasks;

    #[test]
    fn bursts_and_merged_tasks_are_named() {
        // Two tasks and the alignment burst before them (--tasks 3 on 2 tasks).
        let s = suspect_tasks(&[24, 163, 170], 10.0);
        assert_eq!(s.len(), 1);
        assert_eq!((s[0].task, s[0].kind), (1, "not_a_task"));
        // A burst and a task (--tasks 2 on 1 task): only the burst, not its partner.
        let s = suspect_tasks(&[24, 163], 10.0);
        assert_eq!(s.iter().map(|x| (x.task, x.kind)).collect::<Vec<_>>(), [(1, "not_a_task")]);
        // Three tasks cut as two (--tasks 2 on 3): the long one.
        let s = suspect_tasks(&[527, 172], 10.0);
        assert_eq!(s.iter().map(|x| (x.task, x.kind)).collect::<Vec<_>>(), [(1, "several_tasks")]);
        // Tasks of similar spans, and one task: nothing.
        assert!(suspect_tasks(&[160, 170, 120, 200], 10.0).is_empty());
        assert!(suspect_tasks(&[5], 10.0).is_empty());
    }
}
