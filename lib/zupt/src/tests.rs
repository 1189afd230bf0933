//! `zupt` on orient's output of a known motion (orient/synth.rs).

use nalgebra::Vector3;
use serde_json::Value;

use super::*;
use imutraj_orient::synth::{self, N, v3};
use imutraj_orient::{self as orient, Gravity};

fn run_zupt(input: &str, opt: &Options) -> Result<(Vec<Value>, Report)> {
    synth::filter(input, |r, w| process(r, w, opt, &mut |_| {}))
}

fn oriented(g_true: f64, labels: bool) -> String {
    let m = synth::motion();
    let opt = orient::Options { beta: 0.0, gravity: Gravity::Model, static_max: 0.995, ..Default::default() };
    synth::filter_text(&m.ndjson(labels, g_true), |r, w| orient::process(r, w, &opt, &mut |_| {})).unwrap().0
}

/// Mean absolute error per axis over the task's samples.
fn mae(recs: &[Value], field: &str) -> Vector3<f64> {
    let m = synth::motion();
    let mut s = Vector3::zeros();
    for (r, p) in recs.iter().zip(&m.pos).take(301).skip(100) {
        s += (v3(&r[field]) - (p - m.pos[100])).abs();
    }
    s / 201.0
}

#[test]
fn exact_accelerations_integrate_to_the_true_path() {
    let (recs, rep) = run_zupt(&oriented(9.81, true), &Options::default()).unwrap();
    assert_eq!(recs.len(), N);
    assert_eq!(rep.records_outside_tasks, 200);
    let t = &rep.tasks[0];
    assert_eq!((t.samples, t.zero_velocity_samples, t.dynamic_intervals), (201, 29, 2));
    for f in ["pos_ddi", "pos_zupt"] {
        let e = mae(&recs, f);
        // Trapezoid error O(h²): the jerk of 18 m/s³ at the phase onsets gives ~1e-4 m.
        assert!(e.max() < 2e-4, "{f}: {e:?}");
    }
    // Outside tasks: all four fields null.
    assert!(
        ["vel_ddi", "pos_ddi", "vel_zupt", "pos_zupt"]
            .iter()
            .all(|f| recs[50][f].is_null() && recs[350][f].is_null())
    );
    // Zero velocity in static phase 0, integrated inside phases.
    assert_eq!(v3(&recs[215]["vel_zupt"]), Vector3::zeros());
    assert!(v3(&recs[150]["vel_zupt"]).norm() > 0.1);
}

#[test]
fn zupt_beats_ddi_on_every_axis_with_a_gravity_error() {
    // True g 9.80 but orient's `--gravity model` removes 9.81: a constant −0.01 m/s² on z
    // (mean removal would have hidden it). The horizontal axes have no error here.
    let input = oriented(9.80, true);
    let (ddi, _) = run_zupt(&input, &Options { linear: false, ..Options::default() }).unwrap();
    let (lin, rep) = run_zupt(&input, &Options::default()).unwrap();
    assert!(Options::default().linear, "issue 18: the linear de-drift is the default");
    let e_ddi = mae(&ddi, "pos_ddi");
    let e_zupt = mae(&ddi, "pos_zupt");
    let e_lin = mae(&lin, "pos_zupt");
    assert!(e_zupt[2] < 0.6 * e_ddi[2], "{e_zupt:?} vs {e_ddi:?}");
    assert!(e_lin[2] < 0.1 * e_zupt[2], "{e_lin:?} vs {e_zupt:?}");
    // Residual velocity: −0.01 m/s² over the 1 s of phase 1 (the longest interval).
    let r = rep.tasks[0].max_residual_velocity.unwrap();
    assert!((r - 0.0101).abs() < 2e-4, "{r}");
}

#[test]
fn a_task_with_a_gap_is_skipped_with_its_reason() {
    let input = oriented(9.81, true);
    let mut lines: Vec<String> = input.lines().map(str::to_owned).collect();
    lines[150] = lines[150].replace("\"t\":", "\"gap\":true,\"t\":");
    // orient nulls acc_free from the gap on; zupt must refuse the task for the gap itself.
    let (recs, rep) = run_zupt(&lines.join("\n"), &Options::default()).unwrap();
    assert_eq!(rep.skipped_tasks, vec![Some(1)]);
    assert_eq!(
        rep.tasks[0].skipped.as_deref(),
        Some("gap in the IMU clock at t = 1.5 s (line 151): not integrated across it")
    );
    assert!((100..=300).all(|i| recs[i]["pos_zupt"].is_null() && recs[i]["vel_ddi"].is_null()));
    assert_eq!(recs.len(), N);
    // A null acc_free alone is also refused.
    lines[150] = input.lines().nth(150).unwrap().replace("\"acc_free\":[", "\"acc_free\":null,\"x\":[");
    let (_, rep) = run_zupt(&lines.join("\n"), &Options::default()).unwrap();
    assert!(rep.tasks[0].skipped.as_deref().unwrap().starts_with("acc_free is null at t = 1.5 s (line 151)"));
}

#[test]
fn a_task_with_a_saturated_sample_is_skipped_with_its_line() {
    let input = oriented(9.81, true);
    let mut lines: Vec<String> = input.lines().map(str::to_owned).collect();
    lines[150] = lines[150].replace("\"t\":", "\"sat\":true,\"t\":");
    let (recs, rep) = run_zupt(&lines.join("\n"), &Options::default()).unwrap();
    assert_eq!(rep.skipped_tasks, vec![Some(1)]);
    let why = rep.tasks[0].skipped.as_deref().unwrap();
    assert!(why.starts_with("saturated sample at t = 1.5 s (line 151)"), "{why}");
    assert_eq!(rep.tasks[0].saturated_samples, 1);
    assert!((100..=300).all(|i| recs[i]["pos_zupt"].is_null() && recs[i]["vel_ddi"].is_null()));
    assert_eq!(recs.len(), N);
    // What orient writes for that task (acc_free null from the task's start): the
    // saturation is still the reason given, not the null it caused.
    let nulled: Vec<String> = lines
        .iter()
        .enumerate()
        .map(|(i, l)| {
            if (100..=300).contains(&i) {
                let v: Value = serde_json::from_str(l).unwrap();
                l.replace(&format!("\"acc_free\":{}", v["acc_free"]), "\"acc_free\":null")
            } else {
                l.clone()
            }
        })
        .collect();
    let (_, rep) = run_zupt(&nulled.join("\n"), &Options::default()).unwrap();
    let why = rep.tasks[0].skipped.as_deref().unwrap();
    assert!(why.starts_with("saturated sample at t = 1.5 s (line 151)"), "{why}");
    // --allow-saturated integrates through it: the same numbers as the clean input.
    let opt = Options { allow_saturated: true, ..Options::default() };
    let (recs, rep) = run_zupt(&lines.join("\n"), &opt).unwrap();
    let (clean, _) = run_zupt(&input, &opt).unwrap();
    assert!(rep.skipped_tasks.is_empty() && rep.tasks[0].saturated_samples == 1);
    assert!(recs.iter().zip(&clean).all(|(a, b)| a["pos_zupt"] == b["pos_zupt"]));
}

#[test]
fn detector_finds_the_rest_when_there_is_no_segmentation() {
    // No task/phase labels: one task; MAG detector with a tight threshold on exact data.
    let input = oriented(9.81, false);
    let det =
        Params { kind: Detector::Mag, window: 3, threshold: 1.0, sigma_a: 0.01, sigma_g: 0.01, g: 9.81 };
    let (recs, rep) = run_zupt(&input, &Options { detector: det, ..Options::default() }).unwrap();
    assert_eq!(rep.zero_velocity, "mag");
    assert_eq!(rep.tasks.len(), 1);
    let zero = |i: usize| v3(&recs[i]["vel_zupt"]) == Vector3::zeros();
    assert!((0..99).all(zero) && (203..228).all(zero) && (303..N).all(zero));
    // Mid-phase-1 the hand moves: not zero velocity.
    assert!(!zero(120) && !zero(180));
    let e = run_zupt(&input, &Options { zv: ZvSource::Phase, ..Options::default() }).unwrap_err();
    assert_eq!(e.to_string(), "in:1: --zero-velocity phase needs a `phase` field (from dynamos-segment)");
}

#[test]
fn a_six_step_gap_and_a_task_too_long_to_hold_are_skipped_and_named() {
    let text = oriented(9.81, true);
    let six: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            let mut v: Value = serde_json::from_str(l).unwrap();
            let t = v["t"].as_f64().unwrap();
            v["t"] = (if i >= 150 { t + 0.05 } else { t }).into();
            v.to_string() + "\n"
        })
        .collect();
    let (_, rep) = run_zupt(&six, &Options::default()).unwrap();
    assert_eq!(rep.skipped_tasks, vec![Some(1)]);
    let why = rep.tasks[0].skipped.as_deref().unwrap();
    assert!(why.starts_with("time step of 0.0600 s > 3 × the nominal step 0.0100 s"), "{why}");
    let opt = Options { max_task_samples: 50, ..Options::default() };
    let mut said = Vec::new();
    let (recs, rep) =
        synth::filter(&text, |r, w| process(r, w, &opt, &mut |m| said.push(m.to_owned()))).unwrap();
    assert_eq!(recs.len(), N);
    assert!(recs.windows(2).all(|w| w[1]["t"].as_f64() > w[0]["t"].as_f64()));
    assert_eq!(rep.skipped_tasks, vec![Some(1)]);
    assert_eq!((said.len(), rep.tasks[0].samples), (1, 201), "{said:?}");
    assert!(said[0].starts_with("in:151: task 1 skipped: more than 50 samples"), "{}", said[0]);
    assert!(recs.iter().all(|r| r["pos_zupt"].is_null()));
}

/// Issue 18 item 5: with the true phases the task is not doubtful; with the first 0.15 s of
/// the first phase relabelled static (zero velocity imposed while the hand accelerates), the
/// velocity change beside that bound names it, at the bound's line.
#[test]
fn a_phase_cut_while_moving_is_named_doubtful() {
    let input = oriented(9.81, true);
    let (_, rep) = run_zupt(&input, &Options::default()).unwrap();
    let t = &rep.tasks[0];
    assert!(!t.doubtful && rep.doubtful_tasks.is_empty(), "{t:?}");
    assert!(t.rest_motion.unwrap() < 1e-3, "{t:?}");
    let mut lines: Vec<String> = input.lines().map(str::to_owned).collect();
    let first = lines.iter().position(|l| l.contains("\"phase\":1")).unwrap();
    for l in &mut lines[first..first + 15] {
        *l = l.replace("\"phase\":1", "\"phase\":0");
    }
    let mut said = Vec::new();
    let (_, rep) = synth::filter(&lines.join("\n"), |r, w| {
        process(r, w, &Options::default(), &mut |m| said.push(m.to_owned()))
    })
    .unwrap();
    let t = &rep.tasks[0];
    // The speed reached in those 0.15 s, from the known motion (orient/synth.rs).
    let m = synth::motion();
    let v_true = (m.pos[first + 15] - m.pos[first + 13]).norm() * synth::RATE / 2.0;
    assert!(t.doubtful && rep.doubtful_tasks == vec![Some(1)], "{t:?}");
    assert!((t.rest_motion.unwrap() - v_true).abs() < 0.1 * v_true, "{t:?} vs {v_true}");
    assert!(
        said.iter().any(|m| m.contains("task 1: doubtful") && m.contains("--max-rest-motion")),
        "{said:?}"
    );
    let off = Options { max_rest_motion: f64::INFINITY, max_residual: f64::INFINITY, ..Options::default() };
    let (_, rep) = run_zupt(&lines.join("\n"), &off).unwrap();
    assert!(!rep.tasks[0].doubtful && rep.rest_motion_limit.is_none());
}
