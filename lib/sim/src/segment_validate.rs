//! Validation of the segmentation (imutraj-segment) against the `imu-sim r2g` ground truth;
//! beside the other validation harnesses in the simulator crate, which owns the truth.
//!
//! What is compared: the raw simulator IMU stream (`imu.ndjson`, IMU clock) is corrected
//! with the simulator's own gyroscope calibration from `meta.json` (ω = M_g⁻¹ (gyr − b_g),
//! the constant part of the bias) and its timestamps are mapped onto the mocap clock with
//! the clock relation of `meta.json` (t_mocap = t_imu (1 + drift_ppm·1e-6) + delay_s): that
//! is the stream `dynamos-segment` sees in the pipeline after `imu-calibrate apply` and
//! `vicon-align`, minus their estimation errors. It is segmented with `--tasks K`
//! (K = the number of true tasks) and every detected phase (task k, phase j) is compared
//! with the true phase j of task k of `meta.json`:
//! - onset error = t(first moving sample) − true onset, offset error = t(last moving
//!   sample) − true offset;
//! - a detected phase is *correct* when its interval overlaps the true one with an
//!   intersection-over-union ≥ 0.5; a true phase whose detected counterpart is missing or
//!   not correct is an *erroneous movement* (the percentage is over the true phases);
//! - the mean absolute onset / offset errors are over the correct phases (the errors of
//!   all index-matched pairs are reported beside them).

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;
use serde_json::Value;

use imutraj_core::cli;
use imutraj_core::error::{Error, Result};
use imutraj_segment::{Params, segment};

/// The truth needed from `meta.json`.
#[derive(Debug, Clone)]
pub struct Truth {
    pub delay_s: f64,
    pub drift_ppm: f64,
    pub gyr_bias: [f64; 3],
    pub gyr_matrix: [[f64; 3]; 3],
    /// Per task, the four [onset, offset] on the mocap clock.
    pub phases: Vec<[[f64; 2]; 4]>,
}

fn num(v: &Value, path: &str, name: &str) -> Result<f64> {
    v.as_f64().ok_or_else(|| Error::data_in(name, format!("`{path}` is not a number")))
}

impl Truth {
    pub fn read(path: &Path) -> Result<Truth> {
        let name = path.display().to_string();
        let v: Value = cli::read_json(path)?;
        let clock = &v["clock"];
        let vec3 = |x: &Value, p: &str| -> Result<[f64; 3]> {
            let a = x
                .as_array()
                .filter(|a| a.len() == 3)
                .ok_or_else(|| Error::data_in(&name, format!("`{p}` is not [3]")))?;
            Ok([num(&a[0], p, &name)?, num(&a[1], p, &name)?, num(&a[2], p, &name)?])
        };
        let gyr_bias =
            if v["gyr"]["bias"].is_null() { [0.0; 3] } else { vec3(&v["gyr"]["bias"], "gyr.bias")? };
        let gyr_matrix = match v["gyr"]["matrix"].as_array() {
            Some(rows) if rows.len() == 3 => {
                [vec3(&rows[0], "gyr.matrix")?, vec3(&rows[1], "gyr.matrix")?, vec3(&rows[2], "gyr.matrix")?]
            }
            _ => [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        };
        let tasks = v["tasks"].as_array().ok_or_else(|| Error::data_in(&name, "no `tasks` array"))?;
        let mut phases = Vec::with_capacity(tasks.len());
        for t in tasks {
            let p = t["phases"]
                .as_array()
                .filter(|p| p.len() == 4)
                .ok_or_else(|| Error::data_in(&name, "a task without 4 phases"))?;
            let mut out = [[0.0; 2]; 4];
            for (o, q) in out.iter_mut().zip(p) {
                *o = [num(&q[0], "tasks.phases", &name)?, num(&q[1], "tasks.phases", &name)?];
            }
            phases.push(out);
        }
        Ok(Truth {
            delay_s: num(&clock["delay_s"], "clock.delay_s", &name).unwrap_or(0.0),
            drift_ppm: num(&clock["drift_ppm"], "clock.drift_ppm", &name).unwrap_or(0.0),
            gyr_bias,
            gyr_matrix,
            phases,
        })
    }
}

/// Scores of one recording.
#[derive(Debug, Clone, Serialize)]
pub struct RecordingScore {
    pub recording: String,
    pub tasks_true: usize,
    pub tasks_found: usize,
    pub phases_true: usize,
    pub movements_detected: usize,
    pub incomplete_tasks: usize,
    pub corrected_tasks: usize,
    pub correct: usize,
    pub erroneous: usize,
    /// Signed errors of the correct phases, s.
    pub onset_err_s: Vec<f64>,
    pub offset_err_s: Vec<f64>,
    /// Absolute errors of every index-matched pair (correct or not), s.
    pub all_abs_onset_err_s: Vec<f64>,
    pub all_abs_offset_err_s: Vec<f64>,
}

fn iou(a: [f64; 2], b: [f64; 2]) -> f64 {
    let inter = (a[1].min(b[1]) - a[0].max(b[0])).max(0.0);
    let union = (a[1].max(b[1]) - a[0].min(b[0])).max(1e-12);
    inter / union
}

/// Segment one simulator recording directory (`imu.ndjson` + `meta.json`) and score it.
pub fn score_recording(dir: &Path, base: &Params) -> Result<RecordingScore> {
    let truth = Truth::read(&dir.join("meta.json"))?;
    let mut r = cli::reader(Some(&dir.join("imu.ndjson")))?;
    let m = Matrix3::from_fn(|i, j| truth.gyr_matrix[i][j]);
    let inv =
        m.try_inverse().ok_or_else(|| Error::data_in(dir.display().to_string(), "singular gyr.matrix"))?;
    let b = Vector3::from(truth.gyr_bias);
    let (mut t, mut gyr) = (Vec::new(), Vec::new());
    while let Some(x) = r.next_record()? {
        let ti = x.f64("t").map_err(|e| r.err(e))?;
        let g = x.vec3("gyr").map_err(|e| r.err(e))?;
        t.push(ti * (1.0 + truth.drift_ppm * 1e-6) + truth.delay_s);
        let w = inv * (Vector3::from(g) - b);
        gyr.push([w.x, w.y, w.z]);
    }
    let k = truth.phases.len();
    let p = Params { tasks: Some(k), ..base.clone() };
    let seg = segment(&t, &gyr, &p).map_err(|e| e.in_input(dir.display().to_string()))?;
    let tasks = seg.tasks.as_deref().unwrap_or_default();
    let mut s = RecordingScore {
        recording: dir.display().to_string(),
        tasks_true: k,
        tasks_found: tasks.len(),
        phases_true: 4 * k,
        movements_detected: seg.post.intervals.len(),
        incomplete_tasks: tasks.iter().filter(|x| x.phases.len() < 4).count(),
        corrected_tasks: tasks.iter().filter(|x| x.movements.len() > 4).count(),
        correct: 0,
        erroneous: 0,
        onset_err_s: vec![],
        offset_err_s: vec![],
        all_abs_onset_err_s: vec![],
        all_abs_offset_err_s: vec![],
    };
    for (ti, tp) in truth.phases.iter().enumerate() {
        for (j, want) in tp.iter().enumerate() {
            let got = tasks.get(ti).and_then(|x| x.phases.get(j)).map(|&i| {
                let m = seg.post.intervals[i];
                [t[m.on], t[m.off]]
            });
            match got {
                Some(g) => {
                    let (e_on, e_off) = (g[0] - want[0], g[1] - want[1]);
                    s.all_abs_onset_err_s.push(e_on.abs());
                    s.all_abs_offset_err_s.push(e_off.abs());
                    if iou(g, *want) >= 0.5 {
                        s.correct += 1;
                        s.onset_err_s.push(e_on);
                        s.offset_err_s.push(e_off);
                    } else {
                        s.erroneous += 1;
                    }
                }
                None => s.erroneous += 1,
            }
        }
    }
    Ok(s)
}

/// Recording directories under `root` (`root` itself when it holds `meta.json`), sorted.
pub fn recordings(root: &Path) -> Result<Vec<PathBuf>> {
    if root.join("meta.json").is_file() {
        return Ok(vec![root.to_path_buf()]);
    }
    let name = root.display().to_string();
    let mut out: Vec<PathBuf> = std::fs::read_dir(root)
        .map_err(|e| Error::io(name.clone(), &e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("meta.json").is_file() && p.join("imu.ndjson").is_file())
        .collect();
    out.sort();
    if out.is_empty() {
        return Err(Error::data_in(name, "no recording (a directory with meta.json and imu.ndjson)"));
    }
    Ok(out)
}

/// Cohort summary.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub recordings: usize,
    pub recordings_with_k_tasks: usize,
    pub phases_true: usize,
    pub correct: usize,
    pub erroneous: usize,
    pub erroneous_pct: f64,
    pub incomplete_tasks: usize,
    pub corrected_tasks: usize,
    pub onset_mae_s: f64,
    pub offset_mae_s: f64,
    pub onset_mean_s: f64,
    pub offset_mean_s: f64,
    pub all_pairs_onset_mae_s: f64,
    pub all_pairs_offset_mae_s: f64,
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 { f64::NAN } else { s / n as f64 }
}

pub fn summarise(scores: &[RecordingScore]) -> Summary {
    let phases_true: usize = scores.iter().map(|s| s.phases_true).sum();
    let erroneous: usize = scores.iter().map(|s| s.erroneous).sum();
    let on = || scores.iter().flat_map(|s| s.onset_err_s.iter().copied());
    let off = || scores.iter().flat_map(|s| s.offset_err_s.iter().copied());
    Summary {
        recordings: scores.len(),
        recordings_with_k_tasks: scores.iter().filter(|s| s.tasks_found == s.tasks_true).count(),
        phases_true,
        correct: scores.iter().map(|s| s.correct).sum(),
        erroneous,
        erroneous_pct: 100.0 * erroneous as f64 / phases_true.max(1) as f64,
        incomplete_tasks: scores.iter().map(|s| s.incomplete_tasks).sum(),
        corrected_tasks: scores.iter().map(|s| s.corrected_tasks).sum(),
        onset_mae_s: mean(on().map(f64::abs)),
        offset_mae_s: mean(off().map(f64::abs)),
        onset_mean_s: mean(on()),
        offset_mean_s: mean(off()),
        all_pairs_onset_mae_s: mean(scores.iter().flat_map(|s| s.all_abs_onset_err_s.iter().copied())),
        all_pairs_offset_mae_s: mean(scores.iter().flat_map(|s| s.all_abs_offset_err_s.iter().copied())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reduced cohort check (the full one is `make validate-segment`): two simulated
    /// subjects (the second creeps at phase boundaries), one trial of 25 tasks each, typical
    /// noise. The thresholds are the (≤ 50 ms, ≤ 3 % erroneous, exactly K tasks); the
    /// published DynAMoS (no refinement) is late by about 0.1 s on minimum-jerk onsets, which
    /// the test pins so that a change there is seen.
    #[test]
    fn two_simulated_recordings() {
        use crate::{Common, Noise, R2g, r2g};
        let dir = std::env::temp_dir().join(format!("imutraj-segment-validate-{}", std::process::id()));
        let c = Common { out: dir.clone(), seed: 7, noise: Noise::Typical };
        r2g(&c, &R2g { subjects: 2, trials: 1, tasks: 25, only: None, creepers: vec![2] }).unwrap();
        let recs = recordings(&dir).unwrap();
        assert_eq!(recs.len(), 2);
        let run =
            |p: &Params| summarise(&recs.iter().map(|r| score_recording(r, p).unwrap()).collect::<Vec<_>>());
        let refined = run(&Params { refine: Some(0.02), ..Params::default() });
        let published = run(&Params::default());
        std::fs::remove_dir_all(&dir).ok();
        for s in [&refined, &published] {
            assert_eq!(s.recordings_with_k_tasks, 2, "{s:?}");
            assert!(s.erroneous_pct <= 3.0, "{s:?}");
        }
        assert!(refined.onset_mae_s <= 0.05 && refined.offset_mae_s <= 0.05, "{refined:?}");
        assert!(published.onset_mean_s > 0.05 && published.onset_mean_s < 0.2, "{published:?}");
        assert!(published.offset_mean_s < -0.05 && published.offset_mean_s > -0.2, "{published:?}");
    }

    #[test]
    fn iou_by_hand() {
        // [0, 2] and [1, 3]: intersection 1, union 3.
        assert!((iou([0.0, 2.0], [1.0, 3.0]) - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(iou([0.0, 1.0], [2.0, 3.0]), 0.0);
        assert_eq!(iou([0.0, 1.0], [0.0, 1.0]), 1.0);
    }
}
