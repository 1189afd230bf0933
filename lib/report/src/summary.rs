//! The numbers a page states: the error table from score's task rows (thesis §3.4) and what
//! every stage report and score row flagged, skipped or corrected, with its reason.

use serde_json::Value;

use crate::load::{Recording, label};
use crate::{get, num};

/// Mean and sample standard deviation (n − 1).
pub fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let s =
        if x.len() > 1 { (x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0)).sqrt() } else { 0.0 };
    (m, s)
}

/// One cell of the error table: tasks, mean ± std of the MAE over tasks (cm) and
/// mean MAE / mean ROM · 100 (thesis §3.4, one subject).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    pub n: usize,
    pub mean_cm: f64,
    pub std_cm: f64,
    pub pct: f64,
}

/// Error cells per method (fields of [`Recording::methods`]) and axis (x, y, z, norm) from
/// the `task` rows of scores.ndjson.
pub fn error_cells(rec: &Recording) -> Vec<(String, [Option<Cell>; 4])> {
    let axes = ["x", "y", "z", "norm"];
    rec.methods
        .iter()
        .map(|m| {
            let cells = axes.map(|a| {
                let rows: Vec<&Value> = rec
                    .scores
                    .iter()
                    .filter(|r| {
                        r.get("row").and_then(Value::as_str) == Some("task")
                            && r.get("method").and_then(Value::as_str) == Some(m)
                            && r.get("axis").and_then(Value::as_str) == Some(a)
                    })
                    .collect();
                let cm: Vec<f64> =
                    rows.iter().filter_map(|r| r.get("mae_cm").and_then(Value::as_f64)).collect();
                if cm.is_empty() {
                    return None;
                }
                let mae: Vec<f64> =
                    rows.iter().filter_map(|r| r.get("mae_m").and_then(Value::as_f64)).collect();
                let rom: Vec<f64> =
                    rows.iter().filter_map(|r| r.get("rom_m").and_then(Value::as_f64)).collect();
                let (mean_cm, std_cm) = mean_std(&cm);
                let pct = 100.0 * mean_std(&mae).0 / mean_std(&rom).0;
                Some(Cell { n: cm.len(), mean_cm, std_cm, pct })
            });
            (m.clone(), cells)
        })
        .collect()
}

/// One thing a stage flagged or skipped: (stage, task, why).
pub type Flag = (String, Option<i64>, String);

pub(crate) fn compact(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        v => v.to_string(),
    }
}

/// Everything the stage reports and the score rows flag, skip or correct, with the reason
/// they give.
pub fn flags(rec: &Recording) -> Vec<Flag> {
    let mut out: Vec<Flag> = Vec::new();
    if rec.unscored {
        out.push(("score".into(), None, "not scored: no scores.ndjson (the back stage did not run)".into()));
    }
    let non_empty =
        |v: Option<&Value>| v.is_some_and(|v| !(v.is_null() || v.as_array().is_some_and(|a| a.is_empty())));
    if let Some(seg) = rec.reports.get("segment") {
        for (k, what) in [
            ("corrections", "correction"),
            ("corrected_tasks", "corrected tasks"),
            ("incomplete_tasks", "incomplete tasks (fewer than four phases)"),
            ("suspect_tasks", "suspect tasks"),
            ("time_gaps", "time gaps in the stream"),
        ] {
            if non_empty(seg.get(k)) {
                out.push(("segment".into(), None, format!("{what}: {}", compact(&seg[k]))));
            }
        }
    }
    if let Some(al) = rec.reports.get("align") {
        if get(Some(al), &["pairing", "decided"]).and_then(Value::as_bool) == Some(false) {
            out.push(("align".into(), None, "pairing check undecided".into()));
        }
        for k in ["imu_gaps", "gap_frames", "sat_frames"] {
            if al.get(k).and_then(Value::as_f64).is_some_and(|x| x > 0.0) {
                out.push(("align".into(), None, format!("{k}: {}", compact(&al[k]))));
            }
        }
    }
    for (stage, rep) in &rec.reports {
        for t in rep.get("tasks").and_then(Value::as_array).into_iter().flatten() {
            let task = t.get("task").and_then(Value::as_i64);
            let mut push = |w: String| out.push((stage.clone(), task, w));
            if non_empty(t.get("skipped")) {
                push(format!("skipped: {}", compact(&t["skipped"])));
            }
            if non_empty(t.get("warnings")) {
                push(format!("warnings: {}", compact(&t["warnings"])));
            }
            if t.get("converged").and_then(Value::as_bool) == Some(false) {
                push("solver did not converge".into());
            }
            if t.get("incomplete").and_then(Value::as_bool) == Some(true) {
                push("incomplete (fewer than four phases)".into());
            }
            if non_empty(t.get("dropped")) {
                push(format!("dropped movements: {}", compact(&t["dropped"])));
            }
            // zupt's IMU-only verdict (docs/zupt.md, "Residual check").
            if t.get("doubtful").and_then(Value::as_bool) == Some(true) {
                push(format!(
                    "doubtful (IMU only): residual velocity {} m/s, rest motion {} m/s",
                    num(t.get("max_residual_velocity"), 3),
                    num(t.get("rest_motion"), 3)
                ));
            }
            for k in ["open_intervals", "saturated_samples"] {
                if t.get(k).and_then(Value::as_f64).is_some_and(|x| x > 0.0) {
                    push(format!("{k}: {}", compact(&t[k])));
                }
            }
        }
    }
    for r in &rec.scores {
        let kind = r.get("row").and_then(Value::as_str).unwrap_or("");
        let task = r.get("task").and_then(Value::as_i64);
        if kind == "skipped" || kind == "excluded" {
            let m = r.get("method").and_then(Value::as_str).map(label).unwrap_or_default();
            let why = r.get("reason").or_else(|| r.get("why")).map(compact).unwrap_or_default();
            out.push(("score".into(), task, format!("{kind} {m}: {why}")));
        }
        if kind == "task"
            && r.get("residual_flag").and_then(Value::as_bool) == Some(true)
            && r.get("axis").and_then(Value::as_str) == Some("x")
            && rec.methods.first().map(String::as_str) == r.get("method").and_then(Value::as_str)
        {
            out.push((
                "score".into(),
                task,
                format!(
                    "residual reference speed at phase boundaries {} m/s (thesis §3.5)",
                    num(r.get("residual_task_mps"), 5)
                ),
            ));
        }
    }
    out
}
