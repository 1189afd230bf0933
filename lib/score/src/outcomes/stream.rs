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

/// Longest gap filled inside a static hold (s).
pub const MAX_STATIC_GAP_S: f64 = 1.0;

/// Kinematics of one gap-free run of a task, from the task's sample `start`.
struct Run {
    start: usize,
    k: super::kinematics::Kinematics,
}

/// Fill, by linear interpolation in time, every interior run of nulls whose samples all lie
/// in a static hold (`phase` 0) and which lasts at most [`MAX_STATIC_GAP_S`]: the hand rests
/// there (a mocap occlusion while the bottle is held), so the line invents no movement.
/// Other gaps stay null. Returns the samples filled.
pub fn fill_static_gaps(t: &[f64], phase: &[Option<i64>], pos: &mut [Option<[f64; 3]>]) -> usize {
    let mut filled = 0;
    let mut i = 0;
    while i < pos.len() {
        if pos[i].is_some() {
            i += 1;
            continue;
        }
        let a = i;
        while i < pos.len() && pos[i].is_none() {
            i += 1;
        }
        // Nulls a..i, bounded by a-1 and i.
        if a == 0 || i == pos.len() {
            continue;
        }
        let (Some(pa), Some(pb)) = (pos[a - 1], pos[i]) else { continue };
        let (ta, tb) = (t[a - 1], t[i]);
        if tb - ta > MAX_STATIC_GAP_S || !(a..i).all(|j| phase[j] == Some(0)) {
            continue;
        }
        for j in a..i {
            let w = (t[j] - ta) / (tb - ta);
            pos[j] = Some([0, 1, 2].map(|k| pa[k] + w * (pb[k] - pa[k])));
            filled += 1;
        }
    }
    filled
}

/// The maximal runs of non-null samples.
fn runs(pos: &[Option<[f64; 3]>]) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, p) in pos.iter().enumerate() {
        match (p.is_some(), start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push(s..i);
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push(s..pos.len());
    }
    out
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
    let mut nulls: Vec<(i64, String, usize, usize, usize)> = Vec::new();
    let mut finish = |b: TaskBuf, rows: &mut Vec<OutcomeRow>| {
        let segs = segments(&b.phase);
        let per_source: Vec<Vec<Run>> = opts
            .sources
            .iter()
            .zip(&b.pos)
            .map(|(s, pos)| {
                let mut pos = pos.clone();
                let filled = fill_static_gaps(&b.t, &b.phase, &mut pos);
                let missing = pos.iter().filter(|p| p.is_none()).count();
                if missing > 0 || filled > 0 {
                    nulls.push((b.task, s.field.clone(), missing, filled, pos.len()));
                }
                runs(&pos)
                    .into_iter()
                    .map(|r| {
                        let p: Vec<[f64; 3]> = pos[r.clone()].iter().flatten().copied().collect();
                        Run { start: r.start, k: kinematics(&b.t[r], &p, opts.lowpass) }
                    })
                    .collect()
            })
            .collect();
        for (phase, range) in &segs {
            for (s, runs) in opts.sources.iter().zip(&per_source) {
                // A segment is described only from one gap-free run of the field.
                let inside =
                    runs.iter().find(|r| r.start <= range.start && range.end <= r.start + r.k.t.len());
                let o = match inside {
                    Some(r) if !range.is_empty() => {
                        segment_outcomes(&r.k, range.start - r.start..range.end - r.start)
                    }
                    _ => Outcomes::NAN,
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
    for (task, field, missing, filled, n) in nulls {
        let rest = if missing > 0 {
            format!("; {missing} left null, the segments that contain them have null outcomes")
        } else {
            String::new()
        };
        diag(&format!(
            "{name}: task {task}: `{field}` is null or absent at {} of {n} samples: {filled} filled in static holds{rest}",
            missing + filled
        ));
    }
    Ok(rows)
}
