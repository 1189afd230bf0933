//! Reading a trajectories stream (scripts/reconstruct.sh's `trajectories.ndjson`) task by
//! task and turning each task into outcome rows for the reference and every estimate.

use std::path::Path;

use super::kinematics::kinematics;
use super::{OutcomeRow, Outcomes, segment_outcomes, segments};
use crate::errors::Method;
use imutraj_core::cli;
use imutraj_core::error::{Error, Result};

/// A position field to describe, and its `source` name in the rows.
#[derive(Debug, Clone, PartialEq)]
pub struct Source {
    pub label: String,
    pub field: String,
}

/// What to read.
#[derive(Debug, Clone)]
pub struct OutcomeOptions {
    /// The reference (`source` `ref`) first, then the estimates.
    pub sources: Vec<Source>,
    /// `recording` of the rows (default: the input's name).
    pub recording: Option<String>,
    /// Low-pass the positions before differentiating (always, except in analytic tests).
    pub lowpass: bool,
}

impl OutcomeOptions {
    /// The reference field and the `--est` methods.
    pub fn new(reference: &str, methods: &[Method], recording: Option<String>) -> OutcomeOptions {
        let mut sources = vec![Source { label: "ref".into(), field: reference.to_owned() }];
        sources.extend(methods.iter().map(|m| Source { label: m.label.clone(), field: m.field.clone() }));
        OutcomeOptions { sources, recording, lowpass: true }
    }
}

struct TaskBuf {
    task: i64,
    first_line: usize,
    t: Vec<f64>,
    phase: Vec<Option<i64>>,
    pos: Vec<Vec<Option<[f64; 3]>>>,
}

/// Rows of every task of one input, and warnings for `diag`.
pub fn read_outcomes(
    path: Option<&Path>,
    opts: &OutcomeOptions,
    diag: &mut dyn FnMut(&str),
) -> Result<Vec<OutcomeRow>> {
    let mut r = cli::reader(path)?;
    let name = cli::input_name(path);
    let recording = opts.recording.clone().unwrap_or_else(|| name.clone());
    let mut rows = Vec::new();
    let mut seen_field = vec![false; opts.sources.len()];
    let mut done: Vec<(i64, usize)> = Vec::new();
    let mut cur: Option<TaskBuf> = None;
    let mut nulls: Vec<(i64, String, usize, usize)> = Vec::new();
    let mut finish = |b: TaskBuf, rows: &mut Vec<OutcomeRow>| {
        let segs = segments(&b.phase);
        let mut per_source = Vec::new();
        for (s, pos) in opts.sources.iter().zip(&b.pos) {
            let missing = pos.iter().filter(|p| p.is_none()).count();
            if missing > 0 {
                nulls.push((b.task, s.field.clone(), missing, pos.len()));
                per_source.push(None);
                continue;
            }
            let p: Vec<[f64; 3]> = pos.iter().flatten().copied().collect();
            per_source.push(Some(kinematics(&b.t, &p, opts.lowpass)));
        }
        for (phase, range) in &segs {
            for (s, k) in opts.sources.iter().zip(&per_source) {
                let o = match k {
                    Some(k) => segment_outcomes(k, range.clone()),
                    None => Outcomes::NAN,
                };
                rows.push(o.row(&recording, b.task, *phase, &s.label, &s.field));
            }
        }
    };
    while let Some(rec) = r.next_record()? {
        let line = rec.line_no;
        let at = |m: String| Error::data_at(name.clone(), line, m);
        let task = match rec.raw("task") {
            None | Some("null") => None,
            Some(_) => Some(
                rec.req::<i64>("task")
                    .ok()
                    .filter(|k| *k >= 1)
                    .ok_or_else(|| at("field `task` must be a positive integer or null".into()))?,
            ),
        };
        let Some(task) = task else {
            if let Some(b) = cur.take() {
                done.push((b.task, b.first_line));
                finish(b, &mut rows);
            }
            continue;
        };
        if cur.as_ref().is_none_or(|b| b.task != task) {
            if let Some(b) = cur.take() {
                done.push((b.task, b.first_line));
                finish(b, &mut rows);
            }
            if let Some((_, first)) = done.iter().find(|(k, _)| *k == task) {
                return Err(at(format!(
                    "task {task} starts again after it ended (it began at line {first}); a task's samples must be consecutive"
                )));
            }
            cur = Some(TaskBuf {
                task,
                first_line: line,
                t: Vec::new(),
                phase: Vec::new(),
                pos: vec![Vec::new(); opts.sources.len()],
            });
        }
        let b = cur.as_mut().ok_or_else(|| at("internal: no task buffer".into()))?;
        let t = rec.f64("t").map_err(at)?;
        if b.t.last().is_some_and(|&l| t <= l) {
            return Err(at(format!(
                "field `t` must increase within a task (got {t} after {})",
                b.t[b.t.len() - 1]
            )));
        }
        b.t.push(t);
        b.phase.push(match rec.raw("phase") {
            None | Some("null") => None,
            Some(_) => Some(
                rec.req::<i64>("phase").map_err(|_| at("field `phase` must be an integer or null".into()))?,
            ),
        });
        for ((s, p), seen) in opts.sources.iter().zip(b.pos.iter_mut()).zip(seen_field.iter_mut()) {
            *seen |= rec.raw(&s.field).is_some();
            p.push(rec.vec3_opt(&s.field).map_err(at)?);
        }
    }
    if let Some(b) = cur.take() {
        done.push((b.task, b.first_line));
        finish(b, &mut rows);
    }
    if done.is_empty() {
        return Err(Error::data_in(name, "no record carries a `task` label: nothing to describe"));
    }
    if let Some((i, _)) = seen_field.iter().enumerate().find(|(_, s)| !**s) {
        let flag = if i == 0 { "--ref" } else { "--est" };
        return Err(Error::usage(format!(
            "{flag} `{}`: no record of a task has this field (misspelled, or the wrong stream?)",
            opts.sources[i].field
        )));
    }
    for (task, field, missing, n) in nulls {
        diag(&format!(
            "{name}: task {task}: `{field}` is null or absent at {missing} of {n} samples; its outcomes are null"
        ));
    }
    Ok(rows)
}
