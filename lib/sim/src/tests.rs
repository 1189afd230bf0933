//! Physics consistency, determinism and protocol checks of the simulator. Over 600 lines
//! because every check uses the helpers at the top (temporary directories, line readers, the
//! numerical integration of a timeline); a split would only move them to a third file.

use std::path::{Path, PathBuf};

use nalgebra::{UnitQuaternion, Vector3};
use serde_json::Value;

use super::motion::{Fun, Timeline};
use super::protocols::{bench, calib, r2g};
use super::sensor::{Clock, Noise, Sensor};
use super::write::{Trajectory, interval_mean, specific_force};
use super::*;
use imutraj_core::schema::G;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("imutraj-sim-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn lines(p: &Path) -> Vec<Value> {
    std::fs::read_to_string(p).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

fn v3(v: &Value) -> Vector3<f64> {
    Vector3::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap(), v[2].as_f64().unwrap())
}

fn small_r2g() -> Timeline {
    let subj = r2g::Subject::draw(3, 6, &[6]);
    r2g::build(3, &subj, 1, 3).0
}

fn timelines() -> Vec<(&'static str, Timeline)> {
    vec![
        ("r2g", small_r2g()),
        ("r2g-other", r2g::build(5, &r2g::Subject::draw(5, 2, &[]), 2, 3).0),
        ("calib", calib::build(1, Noise::Typical, 360.0).0),
        ("bench", bench::build(1, Noise::Typical, 2, 3).0),
    ]
}

/// Break points of a timeline: segment boundaries and slide impacts (where the true
/// acceleration jumps).
fn breaks(tl: &Timeline) -> Vec<f64> {
    let mut b = vec![0.0];
    for s in &tl.segs {
        for (_, f) in &s.terms {
            if let Fun::Slide { t_acc, .. } = f {
                b.push(s.t0 + t_acc);
            }
        }
        b.push(s.t1());
    }
    b
}

/// Integrate the noiseless accelerometer, rotated by the true orientation with gravity
/// removed, from the true initial state; return the largest position and velocity errors
/// against the truth at the break points. Each interval between break points is stepped at
/// ≤ 0.5 ms with the exact update for a quadratic acceleration (Simpson's rule on `v` and
/// on `∫(h−s)a`), local error O(h⁵).
fn integrate(tl: &dyn Trajectory, b: &[f64]) -> (f64, f64) {
    let k0 = tl.kin(0.0);
    let (mut p, mut v) = (k0.pos, k0.vel);
    let a_of = |t: f64| {
        let k = tl.kin(t);
        k.q * specific_force(&k) - Vector3::new(0.0, 0.0, G)
    };
    let (mut max_p, mut max_v) = (0.0f64, 0.0f64);
    for w in b.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        if t1 <= t0 {
            continue;
        }
        let n = ((t1 - t0) / 5e-4).ceil().max(1.0) as usize;
        let h = (t1 - t0) / n as f64;
        // Evaluate just inside the interval at its ends so a jump belongs to the right side.
        let eps = 1e-12;
        for i in 0..n {
            let ta = t0 + i as f64 * h;
            let a0 = a_of(if i == 0 { ta + eps } else { ta });
            let am = a_of(ta + 0.5 * h);
            let a1 = a_of(if i + 1 == n { ta + h - eps } else { ta + h });
            p += v * h + (a0 + am * 2.0) * (h * h / 6.0);
            v += (a0 + am * 4.0 + a1) * (h / 6.0);
        }
        let k = tl.kin(t1 - eps);
        max_p = max_p.max((p - k.pos).norm());
        max_v = max_v.max((v - k.vel).norm());
    }
    (max_p, max_v)
}

/// Differentiate the true orientation (central difference of the body-frame rotation
/// `log(q(t−δ)⁻¹ q(t+δ)) / 2δ`, δ = 1e-5 s) away from break points; return the largest
/// error against the noiseless gyroscope and the largest angular rate seen.
fn gyro_check(tl: &dyn Trajectory, b: &[f64]) -> (f64, f64) {
    let d = 1e-5;
    let mut max_err = 0.0f64;
    let mut max_w = 0.0f64;
    let mut t = 0.0;
    while t < tl.end() {
        if b.iter().all(|x| (x - t).abs() > 2.0 * d) {
            let k = tl.kin(t);
            let rel: UnitQuaternion<f64> = tl.kin(t - d).q.inverse() * tl.kin(t + d).q;
            let w_fd = rel.scaled_axis() / (2.0 * d);
            max_err = max_err.max((w_fd - k.omega).norm());
            max_w = max_w.max(k.omega.norm());
        }
        t += 0.00731;
    }
    (max_err, max_w)
}

fn debug(msg: String) {
    if std::env::var("SIM_DEBUG").is_ok() {
        eprintln!("{msg}");
    }
}

#[test]
fn accelerometer_integrates_to_true_positions() {
    for (name, tl) in timelines() {
        let (max_p, max_v) = integrate(&tl, &breaks(&tl));
        debug(format!("{name}: max position error {max_p:.3e} m, velocity {max_v:.3e} m/s"));
        // Stated tolerance: 1 µm and 1 µm/s over the whole recording (observed ≤ 2e-7 m).
        assert!(max_p < 1e-6, "{name}: position error {max_p} m");
        assert!(max_v < 1e-6, "{name}: velocity error {max_v} m/s");
        assert!(tl.end() > 60.0, "{name}: too short to be a meaningful check");
    }
}

#[test]
fn orientation_differentiates_to_gyroscope() {
    for (name, tl) in timelines() {
        let (max_err, max_w) = gyro_check(&tl, &breaks(&tl));
        debug(format!("{name}: max gyro error {max_err:.3e} rad/s (max |w| {max_w:.2})"));
        // Stated tolerance 1e-6 rad/s (truncation δ²·|ω''|/6 ≲ 1e-8, rounding ~1e-11/δ).
        assert!(max_err < 1e-6, "{name}: gyro error {max_err} rad/s");
        assert!(max_w > 1.0, "{name}: no rotation to check ({max_w} rad/s)");
    }
}

fn fixture_opts(hold: Option<f64>) -> from_mocap::Opts {
    from_mocap::Opts {
        mocap: PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../testdata/sim/ADL001DR1_RLAR.ndjson"
        )),
        markers: from_mocap::parse_markers("O=RLAR1,X=RLAR2,Y=RLAR3").unwrap(),
        hold,
        phases: 4,
        rest: 3.0,
        cutoff: 6.0,
        subject: Value::from("ADL001"),
        trial: Value::from(1),
    }
}

/// from-mocap: the same two physics checks on the re-timed real movement (UE-ADL DR1),
/// the holds are exactly static and labelled, the pose follows the cluster.
#[test]
fn from_mocap_is_physically_consistent() {
    let o = fixture_opts(Some(4.0));
    let frames = from_mocap::read_frames(&o.mocap, &o.markers).unwrap();
    let (cl, meta) = from_mocap::build(&frames, &o, "fixture").unwrap();
    // Break points: 1 ms grid is enough (the acceleration is continuous); use the pieces.
    let mut b: Vec<f64> = vec![0.0];
    for ph in meta["tasks"][0]["phases"].as_array().unwrap() {
        b.push(ph[0].as_f64().unwrap());
        b.push(ph[1].as_f64().unwrap());
    }
    b.push(cl.end());
    let (ep, ev) = integrate(&cl, &b);
    let (eg, wmax) = gyro_check(&cl, &b);
    debug(format!(
        "from-mocap: position {ep:.3e} m, velocity {ev:.3e} m/s, gyro {eg:.3e} rad/s (max |w| {wmax:.2})"
    ));
    // Stated tolerances: 1 µm, 1 µm/s, 1e-6 rad/s.
    assert!(ep < 1e-6 && ev < 1e-6, "{ep} {ev}");
    assert!(eg < 1e-6 && wmax > 0.5, "{eg} {wmax}");
    let holds = meta["from_mocap"]["holds"].as_array().unwrap();
    assert_eq!(holds.len(), 3);
    // The speed minima of DR1 (a 6 Hz-smoothed RLAR1): ≈1.6 s (grasp), 3.1 s, 5.15 s.
    let src: Vec<f64> = holds.iter().map(|h| h["source_t"].as_f64().unwrap()).collect();
    for (s, want) in src.iter().zip([1.6, 3.1, 5.15]) {
        assert!((s - want).abs() < 0.1, "{src:?}");
    }
    for h in holds {
        let (a, e) = (h["start"].as_f64().unwrap(), h["end"].as_f64().unwrap());
        assert!((e - a - 4.0).abs() < 1e-9);
        for i in 0..=10 {
            let t = a + (e - a) * i as f64 / 10.0;
            let k = cl.kin(t);
            assert!(k.vel.norm() == 0.0 && k.acc.norm() == 0.0 && k.omega.norm() == 0.0);
            let l = cl.labels(t);
            if i > 0 && i < 10 {
                assert_eq!((l.task, l.phase, l.moving), (Some(1), Some(0), false));
            }
        }
    }
    // Pose: sensor x along the raw X − O within 2° (smoothing), z ⟂ to X−O and Y−O.
    for (i, t_src) in [(100usize, 1.0), (250, 2.5), (450, 4.5)] {
        let o_ = frames.pts[0][i].unwrap();
        let x_ = frames.pts[1][i].unwrap();
        let dx = Vector3::from(x_) - Vector3::from(o_);
        // Source time → new time: away from the ramps the warp is a shift by the rest, half
        // the first ramp, and each earlier hold with its two half ramps.
        let ramp = from_mocap::RAMP_S;
        let mut t_new = t_src + 3.0 + 0.5 * ramp;
        for h in holds {
            if h["source_t"].as_f64().unwrap() < t_src {
                t_new += 4.0 + ramp;
            }
        }
        let k = cl.kin(t_new);
        let ang = (k.q * Vector3::x()).angle(&dx);
        assert!(ang < 2f64.to_radians(), "t={t_src}: {}°", ang.to_degrees());
        assert!((k.pos - Vector3::from(o_)).norm() < 0.005, "t={t_src}");
    }
}

/// The written files equal the model at the mapped times: `acc`/`gyr` of a noiseless sensor
/// within their output rounding, truth within its rounding; the clock relation holds.
#[test]
fn files_match_the_model_on_both_clocks() {
    let dir = tmp("files");
    let c = Common { out: dir.clone(), seed: 4, noise: Noise::None };
    let o = R2g { subjects: 1, trials: 1, tasks: 2, only: None, creepers: vec![] };
    r2g(&c, &o).unwrap();
    let rec = r2g_dir(&dir, 1, 1);
    let meta: Value = serde_json::from_str(&std::fs::read_to_string(rec.join("meta.json")).unwrap()).unwrap();
    let clock = Clock {
        delay_s: meta["clock"]["delay_s"].as_f64().unwrap(),
        drift_ppm: meta["clock"]["drift_ppm"].as_f64().unwrap(),
    };
    assert!((0.5..=4.0).contains(&clock.delay_s.abs()));
    assert!((10.0..=60.0).contains(&clock.drift_ppm.abs()));
    let subj = r2g::Subject::draw(4, 1, &[]);
    let (tl, _) = r2g::build(4, &subj, 1, 2);
    let imu = lines(&rec.join("imu.ndjson"));
    let sensor = Sensor::new(4, Noise::None);
    for (k, r) in imu.iter().enumerate() {
        let t = r["t"].as_f64().unwrap();
        assert!((t - k as f64 / 115.0).abs() < 1e-9);
        let h = 0.5 * (clock.to_mocap(1.0 / 115.0) - clock.to_mocap(0.0));
        let (kin, f, w) = interval_mean(&tl, clock.to_mocap(k as f64 / 115.0), h);
        assert!((v3(&r["acc"]) - f).amax() < 1e-7);
        assert!((v3(&r["gyr"]) - w).amax() < 1e-8);
        assert!((v3(&r["mag"]) - kin.q.inverse() * sensor.field_lab).amax() < 1e-4);
        assert_eq!(r["subject"], 1);
    }
    let truth = lines(&rec.join("truth.ndjson"));
    let mocap = lines(&rec.join("mocap.ndjson"));
    assert_eq!(truth.len(), mocap.len());
    for (k, (tr, mo)) in truth.iter().zip(&mocap).enumerate() {
        let t = tr["t"].as_f64().unwrap();
        assert!((t - k as f64 / 100.0).abs() < 1e-9 && mo["t"] == tr["t"]);
        let kin = tl.kin(t);
        assert!((v3(&tr["true_pos"]) - kin.pos).amax() < 1e-9);
        assert!((v3(&tr["true_vel"]) - kin.vel).amax() < 1e-9);
        let q = imutraj_math::rot::quat([0, 1, 2, 3].map(|i| tr["true_q"][i].as_f64().unwrap()));
        assert!(q.angle_to(&kin.q) < 1e-9);
        // Cluster axes parallel to the sensor axes: X − O along x (5 cm), Y − O along y (4 cm).
        let o = v3(&mo["markers"]["O"]);
        let x = q.inverse() * (v3(&mo["markers"]["X"]) - o);
        let y = q.inverse() * (v3(&mo["markers"]["Y"]) - o);
        assert!((x - Vector3::new(0.05, 0.0, 0.0)).amax() < 1e-6, "{x}");
        assert!((y - Vector3::new(0.0, 0.04, 0.0)).amax() < 1e-6, "{y}");
        assert!((o - kin.pos).amax() < 1e-6);
    }
    // IMU covers the mocap recording (plus a margin) through the clock relation.
    let t_last = imu.last().unwrap()["t"].as_f64().unwrap();
    assert!(clock.to_mocap(t_last) >= tl.end());
    let _ = std::fs::remove_dir_all(&dir);
}

/// End to end from the files alone: the noiseless accelerometer of `imu.ndjson`, rotated
/// by `true_q` of `truth.ndjson` (slerped to the IMU sample times through the clock) with
/// gravity removed, integrated at 115 Hz (trapezoid) over each dynamic phase from rest,
/// lands on the phase's true displacement. Stated tolerance 3 mm (interpolating 100 Hz
/// orientations and a 115 Hz trapezoid limit it; observed ≈ 1 mm).
#[test]
fn files_alone_integrate_to_the_true_displacement() {
    let dir = tmp("e2e");
    let c = Common { out: dir.clone(), seed: 9, noise: Noise::None };
    r2g(&c, &R2g { subjects: 1, trials: 1, tasks: 3, only: None, creepers: vec![] }).unwrap();
    let rec = r2g_dir(&dir, 1, 1);
    let meta: Value = serde_json::from_str(&std::fs::read_to_string(rec.join("meta.json")).unwrap()).unwrap();
    let clock = Clock {
        delay_s: meta["clock"]["delay_s"].as_f64().unwrap(),
        drift_ppm: meta["clock"]["drift_ppm"].as_f64().unwrap(),
    };
    let truth = lines(&rec.join("truth.ndjson"));
    let q_at = |t: f64| {
        let i = ((t * 100.0).floor() as usize).min(truth.len() - 2);
        let qa = imutraj_math::rot::quat([0, 1, 2, 3].map(|j| truth[i]["true_q"][j].as_f64().unwrap()));
        let qb = imutraj_math::rot::quat([0, 1, 2, 3].map(|j| truth[i + 1]["true_q"][j].as_f64().unwrap()));
        qa.slerp(&qb, t * 100.0 - i as f64)
    };
    let pos_at = |t: f64| {
        let i = ((t * 100.0).floor() as usize).min(truth.len() - 2);
        let f = t * 100.0 - i as f64;
        v3(&truth[i]["true_pos"]) * (1.0 - f) + v3(&truth[i + 1]["true_pos"]) * f
    };
    let imu = lines(&rec.join("imu.ndjson"));
    let mut worst = 0.0f64;
    let mut checked = 0;
    for task in meta["tasks"].as_array().unwrap() {
        for ph in task["phases"].as_array().unwrap() {
            // From 0.3 s before onset to 0.3 s after offset: at rest at both ends.
            let (a, b) = (ph[0].as_f64().unwrap() - 0.3, ph[1].as_f64().unwrap() + 0.3);
            let samples: Vec<(f64, Vector3<f64>)> = imu
                .iter()
                .map(|r| (clock.to_mocap(r["t"].as_f64().unwrap()), v3(&r["acc"])))
                .filter(|(tm, _)| *tm >= a && *tm <= b)
                .collect();
            let (mut v, mut p) = (Vector3::zeros(), Vector3::zeros());
            let free = |(tm, f): &(f64, Vector3<f64>)| q_at(*tm) * f - Vector3::new(0.0, 0.0, G);
            for w in samples.windows(2) {
                let h = w[1].0 - w[0].0;
                let (a0, a1) = (free(&w[0]), free(&w[1]));
                let v1 = v + (a0 + a1) * (h / 2.0);
                p += (v + v1) * (h / 2.0);
                v = v1;
            }
            let t0 = samples[0].0;
            let t1 = samples[samples.len() - 1].0;
            let truth_d = pos_at(t1) - pos_at(t0);
            assert!(truth_d.norm() > 0.1, "a phase moves more than 10 cm");
            worst = worst.max((p - truth_d).norm());
            checked += 1;
        }
    }
    assert_eq!(checked, 12);
    assert!(worst < 3e-3, "displacement error {worst} m");
    let _ = std::fs::remove_dir_all(&dir);
}

fn dir_bytes(d: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![d.to_path_buf()];
    while let Some(p) = stack.pop() {
        for e in std::fs::read_dir(&p).unwrap() {
            let e = e.unwrap().path();
            if e.is_dir() {
                stack.push(e);
            } else {
                out.push((e.strip_prefix(d).unwrap().display().to_string(), std::fs::read(&e).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let run = |name: &str, seed: u64| {
        let d = tmp(name);
        let c = Common { out: d.clone(), seed, noise: Noise::Harsh };
        r2g(&c, &R2g { subjects: 2, trials: 1, tasks: 1, only: None, creepers: vec![2] }).unwrap();
        calib(&Common { out: d.join("calib"), ..c.clone() }, 360.0).unwrap();
        bench(&Common { out: d.join("bench"), ..c.clone() }, &["y_neg".into()], 2).unwrap();
        let b = dir_bytes(&d);
        let _ = std::fs::remove_dir_all(&d);
        b
    };
    let a = run("det-a", 11);
    let b = run("det-b", 11);
    let c = run("det-c", 12);
    assert_eq!(a.len(), 5 * 2 + 4 + 4);
    assert!(a == b, "same seed, different bytes");
    for ((na, ba), (nc, bc)) in a.iter().zip(&c) {
        assert_eq!(na, nc);
        assert!(ba != bc, "{na} does not depend on the seed");
    }
    // One recording alone equals the same recording inside the cohort.
    let d = tmp("det-one");
    let c1 = Common { out: d.clone(), seed: 11, noise: Noise::Harsh };
    r2g(&c1, &R2g { subjects: 2, trials: 1, tasks: 1, only: Some((2, 1)), creepers: vec![2] }).unwrap();
    let one = dir_bytes(&d);
    let _ = std::fs::remove_dir_all(&d);
    let cohort: Vec<_> = a.iter().filter(|(n, _)| n.starts_with("s02_t1")).cloned().collect();
    assert!(one == cohort, "--subject/--trial differs from the cohort's recording");
}

/// The same seed gives the same sensor in every protocol (meta.json acc/gyr/mag/drift).
#[test]
fn same_sensor_in_every_protocol() {
    let d = tmp("sensor");
    let c = Common { out: d.join("r2g"), seed: 21, noise: Noise::Typical };
    r2g(&c, &R2g { subjects: 1, trials: 1, tasks: 1, only: None, creepers: vec![] }).unwrap();
    calib(&Common { out: d.join("calib"), ..c.clone() }, 360.0).unwrap();
    bench(&Common { out: d.join("bench"), ..c.clone() }, &["x_pos".into()], 1).unwrap();
    let read = |p: PathBuf| -> Value { serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap() };
    let m1 = read(d.join("r2g/s01_t1/meta.json"));
    let m2 = read(d.join("calib/meta.json"));
    let m3 = read(d.join("bench/x_pos/meta.json"));
    for key in ["acc", "gyr", "mag"] {
        let strip = |m: &Value| {
            let mut v = m[key].clone();
            v.as_object_mut().unwrap().remove("bias_end");
            v
        };
        assert_eq!(strip(&m1), strip(&m2));
        assert_eq!(strip(&m1), strip(&m3));
    }
    // The gyroscope bias random-walks during a recording: it ends elsewhere, by about
    // σ_rw·√T per axis (all three axes within 5 σ).
    let b0 = v3(&m1["gyr"]["bias"]);
    let b1 = v3(&m1["gyr"]["bias_end"]);
    let spread = m1["gyr"]["bias_random_walk"].as_f64().unwrap() * m1["duration_s"].as_f64().unwrap().sqrt();
    assert!((b1 - b0).norm() > 0.0 && (b1 - b0).amax() < 5.0 * spread, "{b0} {b1} {spread}");
    assert_eq!(m1["clock"]["drift_ppm"], m2["clock"]["drift_ppm"]);
    assert!(m1["clock"]["delay_s"] != m2["clock"]["delay_s"]);
    let _ = std::fs::remove_dir_all(&d);
}

/// Typical preset: raw values sit on the 16-bit grid; the static noise has the documented σ.
#[test]
fn quantisation_and_noise_level() {
    let d = tmp("quant");
    calib(&Common { out: d.clone(), seed: 2, noise: Noise::Typical }, 360.0).unwrap();
    let s = Sensor::new(2, Noise::Typical);
    let imu = lines(&d.join("imu.ndjson"));
    let mut zplus = Vec::new();
    for r in &imu {
        let a = v3(&r["acc"]);
        let g = v3(&r["gyr"]);
        for k in 0..3 {
            let ca = a[k] / s.acc.lsb;
            let cg = g[k] / s.gyr.lsb;
            assert!((ca - ca.round()).abs() < 1e-3 && (cg - cg.round()).abs() < 1e-3);
        }
        if r["pose"] == "z+" {
            zplus.push(a);
        }
    }
    let n = zplus.len() as f64;
    let mean = zplus.iter().sum::<Vector3<f64>>() / n;
    let var = zplus.iter().map(|a| (a - mean).component_mul(&(a - mean))).sum::<Vector3<f64>>() / (n - 1.0);
    // σ² + lsb²/12 (quantisation), 1150 samples: the estimate is within ±10 % (4.9 σ of its spread).
    let expect = (s.acc.sigma.powi(2) + s.acc.lsb.powi(2) / 12.0).sqrt();
    for k in 0..3 {
        assert!((var[k].sqrt() / expect - 1.0).abs() < 0.1, "axis {k}: {} vs {expect}", var[k].sqrt());
    }
    // The z+ pose reads M_a·[0,0,G]·(tilt ≤ 1°) + b_a.
    let model = s.acc.matrix * Vector3::new(0.0, 0.0, G) + s.acc.bias;
    assert!((mean - model).amax() < G * (1.0f64.to_radians()) * 1.05 + 0.01, "{mean} vs {model}");
    let _ = std::fs::remove_dir_all(&d);
}

/// calib: each pose reads ±G on its axis (ideal sensor); the gyroscope integrated over a
/// rotation interval gives the known angle divided by the clock rate `1 + drift`.
#[test]
fn calib_poses_and_rotation_angles() {
    let d = tmp("calib");
    calib(&Common { out: d.clone(), seed: 5, noise: Noise::None }, -270.0).unwrap();
    let meta: Value = serde_json::from_str(&std::fs::read_to_string(d.join("meta.json")).unwrap()).unwrap();
    let drift = meta["clock"]["drift_ppm"].as_f64().unwrap() * 1e-6;
    let imu = lines(&d.join("imu.ndjson"));
    for (i, pose) in calib::POSES.iter().enumerate() {
        let sel: Vec<_> = imu.iter().filter(|r| r["pose"] == *pose).collect();
        assert!(sel.len() > 1000, "{pose}: {} samples", sel.len());
        let mut want = Vector3::zeros();
        want[i / 2] = if i % 2 == 0 { G } else { -G };
        let z_first = [2usize, 0, 1];
        let _ = z_first;
        let axis = match *pose {
            "x+" | "x-" => 0,
            "y+" | "y-" => 1,
            _ => 2,
        };
        let mut want2 = Vector3::zeros();
        want2[axis] = if pose.ends_with('+') { G } else { -G };
        let _ = want;
        // The first and last labelled samples average over an interval that reaches into
        // the moves before and after the pose (the sensor integrates over its sample period).
        for r in &sel[1..sel.len() - 1] {
            assert!((v3(&r["acc"]) - want2).amax() < 1e-6, "{pose}");
            assert!(v3(&r["gyr"]).amax() < 1e-9);
        }
    }
    for (label, _, axis) in calib::ROTS {
        let sel: Vec<_> = imu.iter().filter(|r| r["pose"] == label).collect();
        let mut ang = Vector3::zeros();
        for w in sel.windows(2) {
            let h = w[1]["t"].as_f64().unwrap() - w[0]["t"].as_f64().unwrap();
            ang += (v3(&w[0]["gyr"]) + v3(&w[1]["gyr"])) * (h / 2.0);
        }
        let want = (-270.0f64).to_radians() / (1.0 + drift);
        assert!((ang[axis] - want).abs() < 1e-5, "{label}: {} vs {want}", ang[axis]);
        // Off-axis: only where a sample interval straddles two segments (the integrating
        // sensor composes their rotations), far below a calibration's resolution.
        assert!(ang.iter().enumerate().all(|(k, a)| k == axis || a.abs() < 1e-6), "{label}: {ang}");
    }
    assert_eq!(meta["calib"]["rotations"][0]["sign"], -1);
    let _ = std::fs::remove_dir_all(&d);
}

/// bench: each run's named sensor axis points along the rail (specific force +a on it
/// while the cart accelerates), slides are ≈15 cm, the collision rings down to rest.
#[test]
fn bench_axes_slides_and_collisions() {
    for (run, (name, along)) in bench::RUNS.iter().enumerate() {
        let (tl, meta) = bench::build(8, Noise::Typical, run, 30);
        let slides = meta["bench"]["slides"].as_array().unwrap();
        assert_eq!(slides.len(), 30, "{name}");
        for s in slides {
            let d = s["displacement_m"].as_f64().unwrap();
            assert!((d - 0.15).abs() < 0.015, "{name}: {d}");
            let t0 = s["start"].as_f64().unwrap();
            let ti = s["impact"].as_f64().unwrap();
            let k = tl.kin(0.5 * (t0 + ti));
            let f = specific_force(&k) - k.q.inverse() * Vector3::new(0.0, 0.0, G);
            let a = s["accel_m_s2"].as_f64().unwrap();
            // Gravity removed, the named axis reads +a within the mounting error (0.5° typical).
            assert!((f.dot(along) - a).abs() < 0.01 * a, "{name}: {f}");
            assert!((f - along * a).norm() < 0.05 * a, "{name}: {f}");
            // Ring-down: at rest by its recorded end; the labelled slide ends when the
            // envelope v·e^{−ζω_n s} is 1 % of the impact speed v (|vel| ≤ that bound there,
            // and the last labelled instant is the slide's, the next one static).
            let ke = tl.kin(s["ring_down_end"].as_f64().unwrap() - 1e-9);
            assert!(ke.vel.norm() < 1e-6);
            let te = s["end"].as_f64().unwrap();
            let v_imp = s["impact_speed_m_s"].as_f64().unwrap();
            let zw = 2.0
                * std::f64::consts::PI
                * s["collision"]["freq_hz"].as_f64().unwrap()
                * s["collision"]["zeta"].as_f64().unwrap();
            assert!(((te - ti) * zw - 100f64.ln()).abs() < 1e-9 * zw.max(1.0));
            assert!(tl.kin(te).vel.norm() <= 0.0103 * v_imp, "{name}: {}", tl.kin(te).vel.norm());
            assert!(tl.labels(te - 1e-6).moving);
            assert_eq!(tl.labels(te + 1e-6), super::motion::Labels::default());
            let peak = (0..200)
                .map(|i| specific_force(&tl.kin(ti + i as f64 * 1e-3)).dot(along))
                .fold(0.0f64, |m, x| m.max(x.abs()));
            assert!(peak > 2.0 * G && peak < 16.0 * G, "{name}: collision peak {peak}");
            // Task frame x: along the sensor's x (x runs) or ⟂ to it (y runs).
            let lab = tl.labels(0.5 * (t0 + ti));
            assert_eq!(
                (lab.task, lab.phase, lab.moving),
                (Some(s["slide"].as_u64().unwrap() as u32), Some(1), true)
            );
        }
        let wave = &meta["bench"]["alignment_wave"];
        assert!(wave[0].as_f64().unwrap() >= 60.0 - 1e-9);
    }
}

/// r2g: four ordered phases with ≈4 s static between them, rest pose pointing at the
/// bottle, targets at the subject's h1/h2/h3, extras labelled, creep only where asked.
#[test]
fn r2g_protocol_structure() {
    let mut extras = 0;
    for id in 1..=11u32 {
        let subj = r2g::Subject::draw(1, id, &[6]);
        let (tl, meta) = r2g::build(1, &subj, 1, 25);
        let tasks = meta["tasks"].as_array().unwrap();
        assert_eq!(tasks.len(), 25);
        let mut last_end = 0.0;
        for task in tasks {
            let k = task["task"].as_u64().unwrap() as u32;
            let ph: Vec<[f64; 2]> = task["phases"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
                .collect();
            assert_eq!(ph.len(), 4);
            assert!(ph[0][0] > last_end + 7.9 || k == 1);
            last_end = ph[3][1];
            for (i, p) in ph.iter().enumerate() {
                assert!(p[1] - p[0] > 0.6 && p[1] - p[0] < 2.2, "phase duration {}", p[1] - p[0]);
                let mid = tl.labels(0.5 * (p[0] + p[1]));
                assert_eq!((mid.task, mid.phase, mid.moving), (Some(k), Some(i as u8 + 1), true));
                if i < 3 {
                    let gap = ph[i + 1][0] - p[1];
                    assert!((3.4..=4.6).contains(&gap), "static {gap}");
                    let l = tl.labels(p[1] + 0.2);
                    assert_eq!((l.task, l.phase), (Some(k), Some(0)));
                }
            }
            let f = tl.frame(k).unwrap();
            // Rest pose: the sensor's x axis points horizontally at the bottle within 5°.
            let k0 = tl.kin(ph[0][0]);
            let bottle = f.to_task(&tl.kin(ph[0][1]).pos);
            let x = f.rot().inverse() * (k0.q * Vector3::x());
            assert!(x[2].abs() < 5f64.to_radians().sin(), "x tilted {}", x[2]);
            assert!(bottle[1].atan2(bottle[0]).abs() < 8f64.to_radians(), "bottle off x: {bottle}");
            assert!((bottle - Vector3::new(subj.h1, 0.0, 0.0)).norm() < 0.05, "{bottle}");
            let mouth = f.to_task(&tl.kin(ph[1][1]).pos);
            assert!((mouth - Vector3::new(0.0, subj.h2, subj.h3)).norm() < 0.05, "{mouth}");
            // Supination while drinking: rotation about the forearm away from the rest pose.
            let roll = (k0.q.inverse() * tl.kin(ph[1][1]).q).scaled_axis();
            assert!(roll.norm() > 60f64.to_radians());
            for e in task["extra"].as_array().unwrap() {
                extras += 1;
                let (a, b) = (e[0].as_f64().unwrap(), e[1].as_f64().unwrap());
                let l = tl.labels(0.5 * (a + b));
                assert_eq!((l.task, l.phase, l.moving), (Some(k), Some(0), true));
                assert!(l.movement.is_some());
            }
            // Creep: slow motion in the static parts for subject 6 only.
            let t_static = 0.5 * (ph[1][1] + ph[2][0]);
            let in_extra = task["extra"].as_array().unwrap().iter().any(|e| {
                t_static >= e[0].as_f64().unwrap() - 1.0 && t_static <= e[1].as_f64().unwrap() + 4.0
            });
            if !in_extra {
                let v = tl.kin(t_static).vel.norm();
                if id == 6 {
                    assert!(v > 1e-3 && v < 0.02, "creep speed {v}");
                } else {
                    assert_eq!(v, 0.0);
                }
            }
        }
    }
    assert!(extras >= 10, "{extras} extra sub-movements in 275 tasks");
}

/// from-mocap never panics on damaged input: 300 mutations of the UE-ADL fixture
/// (markers dropped, nulled over runs, coordinates made huge or collinear, frames removed,
/// times jittered) each end in `Ok` or a located `Err`.
#[test]
fn from_mocap_survives_mutated_input() {
    use rand::RngExt;
    let o = fixture_opts(Some(2.0));
    let base = from_mocap::read_frames(&o.mocap, &o.markers).unwrap();
    let mut r = super::sensor::rng(99, "fuzz", 0, 0);
    let (mut ok, mut err) = (0, 0);
    for _ in 0..300 {
        let mut f = from_mocap::Frames { t: base.t.clone(), pts: base.pts.clone() };
        for _ in 0..r.random_range(1..6usize) {
            let n = f.t.len();
            if n < 2 {
                break;
            }
            let i = r.random_range(0..n);
            let m = r.random_range(0..3usize);
            match r.random_range(0..6u32) {
                0 => {
                    let len = r.random_range(1..120usize).min(n - i);
                    for k in i..i + len {
                        f.pts[m][k] = None;
                    }
                }
                1 => f.pts[m][i] = Some([1e300, -1e300, 0.0]),
                2 => {
                    let o_ = f.pts[0][i];
                    f.pts[m][i] = o_;
                }
                3 => {
                    let len = r.random_range(1..400usize).min(n - i);
                    f.t.drain(i..i + len);
                    for p in f.pts.iter_mut() {
                        p.drain(i..i + len);
                    }
                }
                4 => f.t[i] += 0.003,
                _ => {
                    for p in f.pts[m].iter_mut() {
                        *p = None;
                    }
                }
            }
        }
        match from_mocap::build(&f, &o, "fuzz") {
            Ok((cl, _)) => {
                let k = cl.kin(0.5 * cl.end());
                assert!(k.pos.iter().chain(k.acc.iter()).chain(k.omega.iter()).all(|x| x.is_finite()));
                ok += 1;
            }
            Err(e) => {
                assert!(!e.msg.is_empty());
                err += 1;
            }
        }
    }
    debug(format!("from-mocap fuzz: {ok} ok, {err} errors"));
    assert!(ok > 0 && err > 0, "ok {ok}, err {err}");
}

/// The integrating sensor (`interval_mean`) against an independent quadrature: the mean of
/// the point specific force and angular velocity over the sample interval by a 2000-point
/// midpoint rule, at instants of every kind (holds, reaches with turns, the cart's
/// acceleration, its impact and ring-down). Tolerances: 2e-3 m/s² and 1e-3 rad/s (the
/// rotation of the sensor inside 8.7 ms is a second-order term, ≈ ω²h²g/6).
#[test]
fn integrating_sensor_is_the_interval_mean() {
    let h = 0.5 / 115.0;
    let subj = r2g::Subject::draw(2, 1, &[]);
    let (r2, _) = r2g::build(2, &subj, 1, 2);
    let (be, meta) = bench::build(2, Noise::Typical, 0, 2);
    let impact = meta["bench"]["slides"][0]["impact"].as_f64().unwrap();
    let mut times: Vec<(&Timeline, f64)> = (0..400).map(|i| (&r2, 20.0 + i as f64 * 0.11)).collect();
    times.extend((0..200).map(|i| (&be, impact - 0.3 + i as f64 * 0.0031)));
    let mut worst = (0.0f64, 0.0f64);
    for (tl, tm) in times {
        let (_, f, w) = interval_mean(tl, tm, h);
        let n = 2000;
        let (mut fq, mut wq) = (Vector3::zeros(), Vector3::zeros());
        for j in 0..n {
            let k = tl.kin(tm - h + (j as f64 + 0.5) * 2.0 * h / n as f64);
            fq += specific_force(&k) / n as f64;
            wq += k.omega / n as f64;
        }
        worst = (worst.0.max((f - fq).amax()), worst.1.max((w - wq).amax()));
    }
    assert!(worst.0 < 2e-3 && worst.1 < 1e-3, "{worst:?}");
}
