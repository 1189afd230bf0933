//! Reading a recording directory written by `scripts/reconstruct.sh`: the stage reports as
//! plain JSON values (the report shows what they say and must not break when a stage adds a
//! field), the score rows, the optional outcome rows, and from `trajectories.ndjson` only
//! what the figures need (Ω and every task's samples), kept in memory once.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;

use imutraj_core::cli;
use imutraj_core::error::{Error, Result};
use imutraj_math::filter::Lowpass;

/// Known estimate fields, in the order the pipeline writes them: (position field, legend
/// name, velocity field written by the stage, if any). The index is the colour.
pub const METHODS: [(&str, &str, Option<&str>); 8] = [
    ("pos_ddi", "DDI", Some("vel_ddi")),
    ("pos_zupt", "ZUPT", Some("vel_zupt")),
    ("pos_rts", "RTS", Some("vel_rts")),
    ("pos_mj", "min-jerk", None),
    ("pos_opt", "optimised", None),
    ("pos_opt_rts", "optimised-from-RTS", None),
    ("pos_opt_imutraj", "imutraj-objective", None),
    ("pos_zupt_plain", "ZUPT-plain", None),
];

/// Legend name of an estimate field (the field itself when unknown).
pub fn label(field: &str) -> String {
    METHODS.iter().find(|m| m.0 == field).map(|m| m.1.to_owned()).unwrap_or_else(|| field.to_owned())
}

/// Colour index of an estimate field: fixed per known method, so every report and figure
/// uses the same colour for the same method.
pub fn colour_index(field: &str) -> usize {
    METHODS.iter().position(|m| m.0 == field).unwrap_or(METHODS.len())
}

/// One task's samples (every sample of the stream whose `task` is this task).
#[derive(Debug, Clone, Default)]
pub struct TaskData {
    pub task: i64,
    /// Absolute time (s).
    pub t: Vec<f64>,
    /// `phase` of each sample (0 = static, 1..4 dynamic, none outside phases).
    pub phase: Vec<Option<i64>>,
    /// Mocap reference in the task frame (m).
    pub reference: Vec<Option<[f64; 3]>>,
    /// Position of each method of [`Recording::methods`] (m).
    pub pos: Vec<Vec<Option<[f64; 3]>>>,
    /// Velocity written by the stage for that method (m/s), when it writes one.
    pub vel: Vec<Option<Vec<Option<[f64; 3]>>>>,
}

/// What one report shows.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    pub dir: PathBuf,
    /// Directory name (the recording's name in the index).
    pub name: String,
    pub subject: Option<String>,
    pub trial: Option<String>,
    /// Stage reports by file stem (`align`, `segment`, `orient`, `zupt`, `trajopt`,
    /// `trajopt_rts`, ...); absent ones are missing.
    pub reports: BTreeMap<String, Value>,
    /// Rows of scores.ndjson.
    pub scores: Vec<Value>,
    /// Rows of outcomes.ndjson, `None` when the file is absent.
    pub outcomes: Option<Vec<Value>>,
    /// Estimate fields scored (first appearance in scores.ndjson).
    pub methods: Vec<String>,
    /// Time (s) and Ω (rad/s) of every sample, when the stream has `gyr`.
    pub t: Vec<f64>,
    pub omega: Vec<f64>,
    pub tasks: Vec<TaskData>,
    /// Samples in trajectories.ndjson.
    pub samples: usize,
    /// No scores.ndjson (reconstruct.sh's back stage did not run).
    pub unscored: bool,
}

fn read_value(path: &Path) -> Result<Value> {
    cli::read_json(path)
}

/// Read every NDJSON row of `path` as a JSON value.
pub fn read_rows(path: &Path) -> Result<Vec<Value>> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(name.clone(), &e))?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let v: Value = serde_json::from_str(line).map_err(|e| {
            let msg = e.to_string();
            let msg = msg.rsplit_once(" at line ").map(|(m, _)| m.to_owned()).unwrap_or(msg);
            Error::data_at(name.clone(), i + 1, msg)
        })?;
        if !v.is_object() {
            return Err(Error::data_at(name.clone(), i + 1, "a row must be a JSON object"));
        }
        rows.push(v);
    }
    Ok(rows)
}

/// The light part of a recording (reports, scores, outcomes), enough for the cohort index.
pub fn load_summary(dir: &Path) -> Result<Recording> {
    if !dir.is_dir() {
        return Err(Error::usage(format!("{}: not a directory", dir.display())));
    }
    let scores_path = dir.join("scores.ndjson");
    if !scores_path.is_file() && !dir.join("trajectories.ndjson").is_file() {
        return Err(Error::data_in(
            dir.display().to_string(),
            "neither scores.ndjson nor trajectories.ndjson: not a recording written by scripts/reconstruct.sh",
        ));
    }
    let mut rec = Recording {
        dir: dir.to_path_buf(),
        name: dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| dir.display().to_string()),
        ..Default::default()
    };
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir.display().to_string(), &e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    names.sort();
    for p in names {
        let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        if ["align", "calibrate", "segment", "orient", "zupt", "subject"].contains(&stem.as_str())
            || stem.starts_with("trajopt")
        {
            rec.reports.insert(stem, read_value(&p)?);
        }
    }
    // A recording the back stage did not run on (no body measurements) has no scores: its
    // report still shows the alignment, the segmentation and the flags.
    rec.unscored = !scores_path.is_file();
    if !rec.unscored {
        rec.scores = read_rows(&scores_path)?;
    }
    let out = dir.join("outcomes.ndjson");
    if out.is_file() {
        rec.outcomes = Some(read_rows(&out)?);
    }
    for r in &rec.scores {
        if let Some(m) = r.get("method").and_then(Value::as_str)
            && !rec.methods.iter().any(|x| x == m)
        {
            rec.methods.push(m.to_owned());
        }
        if rec.subject.is_none() {
            rec.subject = r.get("subject").filter(|v| !v.is_null()).map(text);
            rec.trial = r.get("trial").filter(|v| !v.is_null()).map(text);
        }
    }
    // Unscored: subject and trial from the stream's first record.
    let traj = dir.join("trajectories.ndjson");
    if rec.subject.is_none() && traj.is_file() {
        let mut r = cli::reader(Some(&traj))?;
        if let Some(s) = r.next_record()? {
            let label = |k: &str| s.raw(k).filter(|v| *v != "null").map(|v| v.trim_matches('"').to_owned());
            rec.subject = label("subject");
            rec.trial = label("trial");
        }
    }
    Ok(rec)
}

/// A JSON scalar as text (strings without quotes).
pub fn text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Null => "–".into(),
        v => v.to_string(),
    }
}

/// Everything a recording's report shows, including the samples of trajectories.ndjson.
pub fn load(dir: &Path) -> Result<Recording> {
    let mut rec = load_summary(dir)?;
    let path = dir.join("trajectories.ndjson");
    let mut r = cli::reader(Some(&path))?;
    let name = path.display().to_string();
    let vel_fields: Vec<Option<&str>> =
        rec.methods.iter().map(|m| METHODS.iter().find(|k| k.0 == m).and_then(|k| k.2)).collect();
    let mut gyr: Vec<[f64; 3]> = Vec::new();
    let mut has_gyr = true;
    while let Some(s) = r.next_record()? {
        let at = |m: String| Error::data_at(name.clone(), s.line_no, m);
        let t = s.f64("t").map_err(at)?;
        rec.samples += 1;
        if has_gyr {
            match s.vec3_opt("gyr").map_err(at)? {
                Some(g) => {
                    rec.t.push(t);
                    gyr.push(g);
                }
                None => has_gyr = false,
            }
        }
        let Some(task) = s.i64_opt("task").map_err(at)? else { continue };
        if rec.tasks.last().is_none_or(|d| d.task != task) {
            rec.tasks.push(TaskData {
                task,
                pos: vec![Vec::new(); rec.methods.len()],
                vel: vel_fields.iter().map(|f| f.map(|_| Vec::new())).collect(),
                ..Default::default()
            });
        }
        let Some(d) = rec.tasks.last_mut() else { continue };
        d.t.push(t);
        d.phase.push(s.i64_opt("phase").map_err(at)?);
        d.reference.push(s.vec3_opt("ref_task").map_err(at)?);
        for (k, m) in rec.methods.iter().enumerate() {
            d.pos[k].push(s.vec3_opt(m).map_err(at)?);
            if let (Some(f), Some(v)) = (vel_fields[k], d.vel[k].as_mut()) {
                v.push(s.vec3_opt(f).map_err(at)?);
            }
        }
        r.recycle(s);
    }
    if rec.samples == 0 {
        return Err(Error::data_in(name, "no samples"));
    }
    if !has_gyr {
        rec.t.clear();
        gyr.clear();
    }
    // Ω exactly as dynamos-segment computes it (Dotti et al. 2024 §2.3: Butterworth low-pass
    // of each gyroscope axis, zero-phase, then the norm), with the order and cut-off of its
    // report.
    if gyr.len() > 30
        && let Some(seg) = rec.reports.get("segment")
    {
        let fs = seg.get("fs_hz").and_then(Value::as_f64).unwrap_or(100.0);
        let p = seg.get("params");
        let order = p.and_then(|p| p.get("order")).and_then(Value::as_u64).unwrap_or(4) as usize;
        let cut = p.and_then(|p| p.get("cutoff_hz")).and_then(Value::as_f64).unwrap_or(1.5);
        let lp = Lowpass::butter(order, cut, fs)
            .map_err(|e| e.in_input(dir.join("segment.json").display().to_string()))?;
        rec.omega = imutraj_segment::dynamos::omega(&gyr, &lp)?;
    } else {
        rec.omega = gyr.iter().map(|g| (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt()).collect();
    }
    Ok(rec)
}
