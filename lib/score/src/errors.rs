//! Per-task, per-axis, per-method errors of estimated trajectories against a reference
//! (thesis §3.4: mean absolute error per axis, as cm and as % of the reference's range of
//! motion on that axis, and the final-displacement error).
//!
//! A task is the run of consecutive samples that carry the same non-null `task` label within
//! one recording (`subject`, `trial` and the input it came from). Both the reference and
//! the estimates are positions in the task frame (origin at the task's start), so they are
//! compared sample by sample without re-alignment.
//!
//! For axis a ∈ {x, y, z} and the samples i = 1…N of the task where the reference exists:
//! - mean absolute error MAE_a = (1/N) Σ |p̂_a(i) − p_a(i)|                       (m, cm)
//! - range of motion ROM_a = max_i p_a(i) − min_i p_a(i)                          (m, cm)
//! - relative error MAE_a / ROM_a · 100                                             (%)
//! - final-displacement error E_a = p̂_a(N) − p_a(N), signed, at the task's last sample
//!   with a reference; its % is |E_a| / ROM_a · 100.
//!
//! The `norm` axis uses Euclidean distances: MAE = mean ‖p̂ − p‖, ROM = max ‖p(i) − p(1)‖,
//! E = ‖p̂(N) − p(N)‖.
//!
//! Nothing is dropped silently: a task whose reference is null everywhere, or a method
//! whose estimate is null or absent at any sample of the task, becomes a `skipped` row with
//! the reason; excluded tasks become `excluded` rows.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use imutraj_core::cli;
use imutraj_core::error::{Error, Result};
use imutraj_core::stream::Record;

use super::residual::{TaskResidual, task_residual};

/// Axes of a row, in output order.
pub const AXES: [&str; 4] = ["x", "y", "z", "norm"];

/// A subject / trial label as the stream carries it (integer or string), or none.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Label(pub Option<Value>);

impl Label {
    /// Parse the raw JSON text of a label field; numbers must be integers.
    pub fn from_raw(raw: Option<&str>, field: &str) -> std::result::Result<Label, String> {
        match raw {
            None | Some("null") => Ok(Label(None)),
            Some(r) => {
                let v: Value = serde_json::from_str(r).map_err(|e| format!("field `{field}`: {e}"))?;
                match &v {
                    Value::Number(n) if n.is_i64() || n.is_u64() => Ok(Label(Some(v))),
                    Value::String(_) => Ok(Label(Some(v))),
                    _ => Err(format!("field `{field}` must be an integer or a string (got {r})")),
                }
            }
        }
    }

    /// Text used for matching `--exclude` values and for tables (`6`, `s06`, `–` when none).
    pub fn text(&self) -> String {
        match &self.0 {
            None => "–".into(),
            Some(Value::String(s)) => s.clone(),
            Some(v) => v.to_string(),
        }
    }

    /// Sort key: integers numerically before strings, none last.
    pub fn sort_key(&self) -> (u8, i128, String) {
        match &self.0 {
            Some(Value::Number(n)) => (0, n.as_i64().map(i128::from).unwrap_or(i128::MAX), String::new()),
            Some(Value::String(s)) => (1, 0, s.clone()),
            _ => (2, 0, String::new()),
        }
    }
}

impl Serialize for Label {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        self.0.serialize(s)
    }
}

impl<'de> Deserialize<'de> for Label {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let v = Option::<Value>::deserialize(d)?;
        match &v {
            None | Some(Value::String(_)) => Ok(Label(v)),
            Some(Value::Number(n)) if n.is_i64() || n.is_u64() => Ok(Label(v)),
            Some(other) => {
                Err(serde::de::Error::custom(format!("a label must be an integer or a string (got {other})")))
            }
        }
    }
}

/// Identity of one task.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskKey {
    pub input: String,
    pub subject: Label,
    pub trial: Label,
    pub task: i64,
}

/// An estimate to score: the stream field and the name tables use for it.
#[derive(Debug, Clone, PartialEq)]
pub struct Method {
    pub field: String,
    pub label: String,
}

impl Method {
    /// `FIELD` or `LABEL=FIELD`; known fields get the thesis's names (DDI, ZUPT, …).
    pub fn parse(s: &str) -> std::result::Result<Method, String> {
        let (label, field) = match s.split_once('=') {
            Some((l, f)) => (l.trim().to_owned(), f.trim().to_owned()),
            None => (default_label(s).to_owned(), s.to_owned()),
        };
        if field.is_empty() || label.is_empty() {
            return Err(format!("--est `{s}`: expected FIELD or LABEL=FIELD"));
        }
        Ok(Method { field, label })
    }
}

fn default_label(field: &str) -> &str {
    match field {
        "pos_ddi" | "vel_ddi" => "DDI",
        "pos_zupt" | "vel_zupt" => "ZUPT",
        "pos_opt" => "optimised",
        "pos_mj" => "minimum jerk",
        "pos_rts" | "vel_rts" => "RTS smoother",
        "pos_opt_rts" => "optimised from RTS",
        "pos_opt_imutraj" => "imutraj objective",
        "pos_mj_imutraj" => "minimum jerk (imutraj)",
        "pos_zupt_plain" => "ZUPT, plain",
        f => f,
    }
}

/// One `--exclude` rule: every `key=value` pair must match (keys `subject`, `trial`, `task`).
#[derive(Debug, Clone, PartialEq)]
pub struct Exclusion {
    pub rule: String,
    pub pairs: Vec<(String, String)>,
    pub why: String,
}

impl Exclusion {
    /// Parse `subject=6` or `subject=6,trial=2`.
    pub fn parse(rule: &str, why: &str) -> std::result::Result<Exclusion, String> {
        let mut pairs = Vec::new();
        for part in rule.split(',') {
            let (k, v) = part.split_once('=').ok_or_else(|| {
                format!("--exclude `{rule}`: expected KEY=VALUE[,KEY=VALUE] with KEY subject, trial or task")
            })?;
            let k = k.trim();
            if !matches!(k, "subject" | "trial" | "task") {
                return Err(format!("--exclude `{rule}`: unknown key `{k}` (use subject, trial or task)"));
            }
            pairs.push((k.to_owned(), v.trim().to_owned()));
        }
        Ok(Exclusion { rule: rule.to_owned(), pairs, why: why.to_owned() })
    }

    pub fn matches(&self, k: &TaskKey) -> bool {
        self.pairs.iter().all(|(key, v)| match key.as_str() {
            "subject" => k.subject.text() == *v,
            "trial" => k.trial.text() == *v,
            _ => k.task.to_string() == *v,
        })
    }
}

/// Errors of one method on one axis of one task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskRow {
    /// `task`.
    pub row: String,
    pub input: String,
    pub subject: Label,
    pub trial: Label,
    pub task: i64,
    /// The reference field.
    pub reference: String,
    /// The estimate field.
    pub method: String,
    /// `x`, `y`, `z` or `norm`.
    pub axis: String,
    /// Samples compared (reference present).
    pub n: usize,
    /// Samples of the task where the reference is null (not compared).
    pub n_ref_null: usize,
    pub t_start: f64,
    pub t_end: f64,
    pub mae_m: f64,
    pub mae_cm: f64,
    pub rom_m: f64,
    /// MAE as % of the range of motion; `null` when the range is zero.
    pub mae_pct: Option<f64>,
    pub final_m: f64,
    pub final_cm: f64,
    pub final_pct: Option<f64>,
}

/// A (task, method) pair that could not be scored, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Skipped {
    /// `skipped`.
    pub row: String,
    pub input: String,
    pub subject: Label,
    pub trial: Label,
    pub task: i64,
    pub method: String,
    pub reason: String,
}

/// A task left out by an `--exclude` rule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Excluded {
    /// `excluded`.
    pub row: String,
    pub input: String,
    pub subject: Label,
    pub trial: Label,
    pub task: i64,
    pub rule: String,
    pub why: String,
}

/// Everything `score` learned from its inputs.
#[derive(Debug, Clone, Default)]
pub struct Scored {
    pub rows: Vec<TaskRow>,
    pub skipped: Vec<Skipped>,
    pub excluded: Vec<Excluded>,
    /// Tasks seen (scored, skipped or excluded).
    pub tasks: usize,
    /// Records read, and those outside any task (not scored by design).
    pub records: usize,
    pub records_outside_tasks: usize,
    /// Residual reference speed at the phase boundaries of every scored or skipped task
    /// (`residual`), in input order.
    pub residuals: Vec<TaskResidual>,
    /// Whether some record of a task has the `--ref` field, and each `--est` field (null or
    /// not): a field no record has is a misspelled flag or the wrong stream, not a skip.
    pub reference_seen: bool,
    pub methods_seen: Vec<bool>,
    /// zupt's verdict per (input, task) (`--zupt-report`, or read back with `--from-rows`).
    pub imu_checks: Vec<(String, i64, super::imu_check::ImuCheck)>,
}

impl Scored {
    /// The `--ref` or `--est` field no record of a task has (the reference first), with the
    /// flag that named it.
    pub fn field_never_seen<'a>(&self, opts: &'a ScoreOptions) -> Option<(&'static str, &'a str)> {
        if self.tasks == 0 {
            return None;
        }
        if !self.reference_seen {
            return Some(("--ref", &opts.reference));
        }
        opts.methods
            .iter()
            .zip(&self.methods_seen)
            .find(|(_, seen)| !**seen)
            .map(|(m, _)| ("--est", m.field.as_str()))
    }
}

/// Options of a scoring run.
#[derive(Debug, Clone)]
pub struct ScoreOptions {
    pub reference: String,
    pub methods: Vec<Method>,
    pub exclusions: Vec<Exclusion>,
    /// Window of the residual speed at phase boundaries, seconds outside each phase.
    pub residual_window_s: (f64, f64),
}

/// Samples of the task being read.
struct TaskBuf {
    key: TaskKey,
    first_line: usize,
    t: Vec<f64>,
    reference: Vec<Option<[f64; 3]>>,
    /// `phase` label of each sample (`None` when null or absent).
    phase: Vec<Option<i64>>,
    est: Vec<Vec<Option<[f64; 3]>>>,
}

fn vec3_at(rec: &Record, key: &str) -> std::result::Result<Option<[f64; 3]>, String> {
    rec.vec3_opt(key)
}

/// Compute the error rows of one task's samples (pure; the tests call it directly).
pub fn score_task(
    key: &TaskKey,
    t: &[f64],
    reference: &[Option<[f64; 3]>],
    est: &[(&Method, &[Option<[f64; 3]>])],
    ref_field: &str,
) -> (Vec<TaskRow>, Vec<Skipped>) {
    let mut rows = Vec::new();
    let mut skipped = Vec::new();
    let skip = |m: &Method, reason: String| Skipped {
        row: "skipped".into(),
        input: key.input.clone(),
        subject: key.subject.clone(),
        trial: key.trial.clone(),
        task: key.task,
        method: m.field.clone(),
        reason,
    };
    let valid: Vec<usize> = (0..reference.len()).filter(|&i| reference[i].is_some()).collect();
    let n_all = reference.len();
    if valid.is_empty() {
        for (m, _) in est {
            skipped
                .push(skip(m, format!("reference `{ref_field}` is null or absent at all {n_all} samples")));
        }
        return (rows, skipped);
    }
    let p: Vec<[f64; 3]> = valid.iter().filter_map(|&i| reference[i]).collect();
    let last = valid.len() - 1;
    let (t_start, t_end) = (t[valid[0]], t[valid[last]]);
    // Ranges of motion of the reference.
    let mut rom = [0.0; 4];
    for (a, r) in rom.iter_mut().enumerate().take(3) {
        let (lo, hi) =
            p.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v[a]), hi.max(v[a])));
        *r = hi - lo;
    }
    rom[3] = p.iter().map(|v| dist(v, &p[0])).fold(0.0, f64::max);
    for (m, e) in est {
        let missing = e.iter().filter(|v| v.is_none()).count();
        if missing > 0 {
            skipped.push(skip(m, format!("`{}` is null or absent at {missing} of {n_all} samples", m.field)));
            continue;
        }
        let q: Vec<[f64; 3]> = valid.iter().filter_map(|&i| e[i]).collect();
        let n = q.len() as f64;
        for (a, axis) in AXES.iter().enumerate() {
            let (mae, fin) = if a < 3 {
                (q.iter().zip(&p).map(|(u, v)| (u[a] - v[a]).abs()).sum::<f64>() / n, q[last][a] - p[last][a])
            } else {
                (q.iter().zip(&p).map(|(u, v)| dist(u, v)).sum::<f64>() / n, dist(&q[last], &p[last]))
            };
            let pct = |x: f64| if rom[a] > 0.0 { Some(x / rom[a] * 100.0) } else { None };
            rows.push(TaskRow {
                row: "task".into(),
                input: key.input.clone(),
                subject: key.subject.clone(),
                trial: key.trial.clone(),
                task: key.task,
                reference: ref_field.to_owned(),
                method: m.field.clone(),
                axis: (*axis).to_owned(),
                n: valid.len(),
                n_ref_null: n_all - valid.len(),
                t_start,
                t_end,
                mae_m: mae,
                mae_cm: mae * 100.0,
                rom_m: rom[a],
                mae_pct: pct(mae),
                final_m: fin,
                final_cm: fin * 100.0,
                final_pct: pct(fin.abs()),
            });
        }
    }
    (rows, skipped)
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

impl Scored {
    fn finish(&mut self, buf: TaskBuf, opts: &ScoreOptions) {
        self.tasks += 1;
        if let Some(x) = opts.exclusions.iter().find(|x| x.matches(&buf.key)) {
            self.excluded.push(Excluded {
                row: "excluded".into(),
                input: buf.key.input.clone(),
                subject: buf.key.subject.clone(),
                trial: buf.key.trial.clone(),
                task: buf.key.task,
                rule: x.rule.clone(),
                why: x.why.clone(),
            });
            return;
        }
        let speed_mps = task_residual(&buf.t, &buf.phase, &buf.reference, opts.residual_window_s);
        self.residuals.push(TaskResidual { key: buf.key.clone(), speed_mps });
        let est: Vec<(&Method, &[Option<[f64; 3]>])> =
            opts.methods.iter().zip(&buf.est).map(|(m, e)| (m, e.as_slice())).collect();
        let (rows, skipped) = score_task(&buf.key, &buf.t, &buf.reference, &est, &opts.reference);
        self.rows.extend(rows);
        self.skipped.extend(skipped);
    }
}

/// Read every input (files, or standard input when none) and score every task.
pub fn score_inputs(inputs: &[std::path::PathBuf], opts: &ScoreOptions) -> Result<Scored> {
    let mut out = Scored { methods_seen: vec![false; opts.methods.len()], ..Scored::default() };
    let stdin = [std::path::PathBuf::from("-")];
    let inputs: &[std::path::PathBuf] = if inputs.is_empty() { &stdin } else { inputs };
    for path in inputs {
        score_input(Some(path.as_path()), opts, &mut out)?;
    }
    Ok(out)
}

fn score_input(path: Option<&Path>, opts: &ScoreOptions, out: &mut Scored) -> Result<()> {
    let mut r = cli::reader(path)?;
    let name = cli::input_name(path);
    let mut cur: Option<TaskBuf> = None;
    // Tasks already finished in this input, to refuse a task that comes back later.
    let mut seen: Vec<(Label, Label, i64, usize)> = Vec::new();
    let mut raw_labels = ("null".to_owned(), "null".to_owned());
    let mut labels = (Label(None), Label(None));
    while let Some(rec) = r.next_record()? {
        out.records += 1;
        let line = rec.line_no;
        let at = |m: String| Error::data_at(name.clone(), line, m);
        let task = match rec.raw("task") {
            None | Some("null") => None,
            Some(_) => {
                let k: i64 = rec
                    .req("task")
                    .map_err(|_| at("field `task` must be a positive integer or null".into()))?;
                if k < 1 {
                    return Err(at(format!("field `task` must be a positive integer or null (got {k})")));
                }
                Some(k)
            }
        };
        let Some(task) = task else {
            out.records_outside_tasks += 1;
            if let Some(b) = cur.take() {
                seen.push((b.key.subject.clone(), b.key.trial.clone(), b.key.task, b.first_line));
                out.finish(b, opts);
            }
            continue;
        };
        // Labels are parsed only when their text changes (most records repeat them).
        let (rs, rt) = (rec.raw("subject").unwrap_or("null"), rec.raw("trial").unwrap_or("null"));
        if rs != raw_labels.0 || rt != raw_labels.1 {
            labels = (
                Label::from_raw(Some(rs), "subject").map_err(at)?,
                Label::from_raw(Some(rt), "trial").map_err(at)?,
            );
            raw_labels = (rs.to_owned(), rt.to_owned());
        }
        let (subject, trial) = labels.clone();
        let same = cur
            .as_ref()
            .is_some_and(|b| b.key.task == task && b.key.subject == subject && b.key.trial == trial);
        if !same {
            if let Some(b) = cur.take() {
                seen.push((b.key.subject.clone(), b.key.trial.clone(), b.key.task, b.first_line));
                out.finish(b, opts);
            }
            if let Some((_, _, _, first)) =
                seen.iter().find(|(s, tr, k, _)| *k == task && *s == subject && *tr == trial)
            {
                return Err(at(format!(
                    "task {task} (subject {}, trial {}) starts again after it ended (it began at line {first}); \
                     a task's samples must be consecutive",
                    subject.text(),
                    trial.text()
                )));
            }
            cur = Some(TaskBuf {
                key: TaskKey { input: name.clone(), subject, trial, task },
                first_line: line,
                t: Vec::new(),
                reference: Vec::new(),
                phase: Vec::new(),
                est: vec![Vec::new(); opts.methods.len()],
            });
        }
        let b = cur.as_mut().ok_or_else(|| at("internal: no task buffer".into()))?;
        b.t.push(rec.f64("t").map_err(at)?);
        out.reference_seen |= rec.raw(&opts.reference).is_some();
        b.reference.push(vec3_at(&rec, &opts.reference).map_err(at)?);
        b.phase.push(match rec.raw("phase") {
            None | Some("null") => None,
            Some(_) => Some(
                rec.req::<i64>("phase").map_err(|_| at("field `phase` must be an integer or null".into()))?,
            ),
        });
        for ((m, e), seen) in opts.methods.iter().zip(b.est.iter_mut()).zip(out.methods_seen.iter_mut()) {
            *seen |= rec.raw(&m.field).is_some();
            e.push(vec3_at(&rec, &m.field).map_err(at)?);
        }
    }
    if let Some(b) = cur.take() {
        out.finish(b, opts);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key() -> TaskKey {
        TaskKey {
            input: "in".into(),
            subject: Label(Some(Value::from(1))),
            trial: Label(Some(Value::from(2))),
            task: 3,
        }
    }

    #[test]
    fn known_errors_of_a_hand_made_task() {
        // Reference moves 0 → 0.2 m along x and 0 → 0.1 → 0 m along z; the estimate is offset
        // by +0.01 m in x, by −0.02 m in y and by 0.03·i in z at sample i.
        let reference: Vec<Option<[f64; 3]>> =
            vec![Some([0.0, 0.0, 0.0]), Some([0.1, 0.0, 0.1]), Some([0.2, 0.0, 0.0]), None];
        let e: Vec<Option<[f64; 3]>> = vec![
            Some([0.01, -0.02, 0.0]),
            Some([0.11, -0.02, 0.13]),
            Some([0.21, -0.02, 0.06]),
            Some([9.0, 9.0, 9.0]),
        ];
        let m = Method::parse("pos_zupt").unwrap();
        assert_eq!(m.label, "ZUPT");
        let (rows, skipped) =
            score_task(&key(), &[0.0, 0.01, 0.02, 0.03], &reference, &[(&m, &e)], "ref_task");
        assert!(skipped.is_empty());
        assert_eq!(rows.len(), 4);
        let x = &rows[0];
        assert_eq!((x.axis.as_str(), x.n, x.n_ref_null, x.t_end), ("x", 3, 1, 0.02));
        assert!((x.mae_m - 0.01).abs() < 1e-15 && (x.mae_cm - 1.0).abs() < 1e-12);
        assert!((x.rom_m - 0.2).abs() < 1e-15);
        assert!((x.mae_pct.unwrap() - 5.0).abs() < 1e-12);
        assert!((x.final_m - 0.01).abs() < 1e-15);
        let y = &rows[1];
        assert!((y.mae_m - 0.02).abs() < 1e-15 && y.rom_m == 0.0 && y.mae_pct.is_none());
        assert!((y.final_m + 0.02).abs() < 1e-15 && y.final_pct.is_none());
        let z = &rows[2];
        assert!((z.mae_m - 0.03).abs() < 1e-15, "{}", z.mae_m); // (0 + 0.03 + 0.06) / 3
        assert!((z.rom_m - 0.1).abs() < 1e-15);
        assert!((z.mae_pct.unwrap() - 30.0).abs() < 1e-9);
        assert!((z.final_m - 0.06).abs() < 1e-15);
        let nrm = &rows[3];
        let d = |a: f64, b: f64, c: f64| (a * a + b * b + c * c).sqrt();
        let want = (d(0.01, 0.02, 0.0) + d(0.01, 0.02, 0.03) + d(0.01, 0.02, 0.06)) / 3.0;
        assert!((nrm.mae_m - want).abs() < 1e-15);
        assert!((nrm.rom_m - 0.2).abs() < 1e-15); // farthest from the start: [0.2, 0, 0]
        assert!((nrm.final_m - d(0.01, 0.02, 0.06)).abs() < 1e-15);
    }

    #[test]
    fn null_estimates_and_null_references_are_skipped_with_a_reason() {
        let reference = vec![Some([0.0; 3]), Some([0.1, 0.0, 0.0])];
        let e = vec![Some([0.0; 3]), None];
        let m = Method::parse("opt=pos_opt").unwrap();
        let (rows, skipped) = score_task(&key(), &[0.0, 1.0], &reference, &[(&m, &e)], "ref_task");
        assert!(rows.is_empty());
        assert_eq!(skipped[0].reason, "`pos_opt` is null or absent at 1 of 2 samples");
        let (rows, skipped) = score_task(&key(), &[0.0, 1.0], &[None, None], &[(&m, &e)], "ref_task");
        assert!(rows.is_empty());
        assert_eq!(skipped[0].reason, "reference `ref_task` is null or absent at all 2 samples");
    }

    #[test]
    fn exclusion_rules() {
        let x = Exclusion::parse("subject=1,task=3", "why").unwrap();
        assert!(x.matches(&key()));
        assert!(!Exclusion::parse("subject=1,trial=1", "").unwrap().matches(&key()));
        let mut k = key();
        k.subject = Label(Some(Value::from("1")));
        assert!(x.matches(&k), "string and integer labels match by their text");
        assert!(Exclusion::parse("patient=1", "").unwrap_err().contains("unknown key `patient`"));
        assert!(Exclusion::parse("subject", "").unwrap_err().contains("KEY=VALUE"));
    }

    #[test]
    fn labels() {
        assert_eq!(Label::from_raw(Some("6"), "subject").unwrap().text(), "6");
        assert_eq!(Label::from_raw(Some("\"s06\""), "subject").unwrap().text(), "s06");
        assert_eq!(Label::from_raw(None, "subject").unwrap(), Label(None));
        assert!(Label::from_raw(Some("1.5"), "trial").unwrap_err().contains("integer or a string"));
    }
}
