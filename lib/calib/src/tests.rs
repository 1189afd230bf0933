//! Tests against independent values: imucal's own regression snapshots on its example
//! sessions (testdata/calib, MIT, see PROVENANCE.md), and a generator of the simulator's
//! sensor model `raw = M·true + b + noise` with known M and b.

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde_json::Value;

use super::fit::{AccBias, FitOptions, Integration, Pose, Regions, Session, fit_ferraris, fit_stancin};
use super::model::{Calibration, Unit};
use imutraj_core::schema::G;

fn testdata(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../testdata/calib").join(name)
}

/// The shared original of a copied file, when this machine has it.
fn shared(name: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/imucal").join(name);
    p.exists().then_some(p)
}

/// Test-only CSV reader: header names → columns of numbers, plus the first column as text.
struct Csv {
    header: Vec<String>,
    label: Vec<String>,
    cols: Vec<Vec<f64>>,
}

fn read_csv(path: &Path) -> Csv {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(str::to_owned).collect();
    let mut cols = vec![Vec::new(); header.len()];
    let mut label = Vec::new();
    for l in lines.filter(|l| !l.is_empty()) {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f.len(), header.len(), "{l}");
        label.push(f[0].to_owned());
        for (i, x) in f.iter().enumerate().skip(1) {
            cols[i].push(x.parse::<f64>().unwrap());
        }
    }
    Csv { header, label, cols }
}

impl Csv {
    fn col(&self, name: &str) -> &[f64] {
        &self.cols[self.header.iter().position(|h| h == name).unwrap()]
    }
    fn vecs(&self, prefix: &str, scale: &dyn Fn(f64) -> f64) -> Vec<Vector3<f64>> {
        let (x, y, z) = (
            self.col(&format!("{prefix}_x")),
            self.col(&format!("{prefix}_y")),
            self.col(&format!("{prefix}_z")),
        );
        (0..x.len()).map(|i| Vector3::new(scale(x[i]), scale(y[i]), scale(z[i]))).collect()
    }
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs() + 1e-12
}

/// Every number of `ours` equals `expected`'s within `rel`, and the strings agree.
fn assert_json_close(ours: &Value, expected: &Value, rel: f64, path: &str) {
    match (ours, expected) {
        (Value::Number(a), Value::Number(b)) => {
            let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            assert!(close(a, b, rel), "{path}: {a} vs expected {b}");
        }
        (Value::Array(a), Value::Array(b)) => {
            assert_eq!(a.len(), b.len(), "{path}");
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                assert_json_close(x, y, rel, &format!("{path}[{i}]"));
            }
        }
        (Value::Object(a), Value::Object(b)) => {
            for (k, v) in b {
                if k == "comment" || k == "_format_version" {
                    continue;
                }
                assert_json_close(a.get(k).unwrap_or(&Value::Null), v, rel, &format!("{path}.{k}"));
            }
        }
        (a, b) => assert_eq!(a, b, "{path}"),
    }
}

/// imucal's `annotated_session.csv` (raw counts, 204.8 Hz), from the compact copy (same
/// integers, see PROVENANCE.md) or the original.
fn annotated_session(path: &Path) -> (Session, Regions) {
    let csv = read_csv(path);
    let id = |x: f64| x;
    let acc = csv.vecs("acc", &id);
    let gyr = csv.vecs("gyr", &id);
    let n = acc.len();
    let labels: Vec<Option<Pose>> = csv.label.iter().map(|l| Some(Pose::parse(l).unwrap())).collect();
    let s = Session { t: (0..n).map(|i| i as f64 / 204.8).collect(), acc, gyr, mag: vec![None; n] };
    (s, Regions::from_labels(&labels))
}

fn check_annotated(path: &Path) {
    let (s, r) = annotated_session(path);
    assert_eq!(s.len(), 9414);
    // imucal's defaults: expected_angle −360, grav 9.81, sampling rate of the upstream test.
    let opt = FitOptions {
        angle_deg: -360.0,
        integration: Integration::Rate(204.8),
        gravity: 9.81,
        ..Default::default()
    };
    let (file, warnings) = fit_ferraris(&s, &r, &opt, Unit::Au, Unit::Au, None).unwrap();
    let ours = serde_json::to_value(&file).unwrap();
    let expected: Value = serde_json::from_str(
        &std::fs::read_to_string(testdata("expected_cal_of_annotated_session.json")).unwrap(),
    )
    .unwrap();
    assert_json_close(&ours, &expected, 1e-6, "cal");
    // In this session the rotations were made the positive way, so with imucal's −360 the
    // gyroscope matrix comes out ≈ −I; we say so.
    assert_eq!(warnings.len(), 3, "{warnings:?}");
    assert!(warnings[0].contains("x gyroscope turned against --angle -360"), "{warnings:?}");
}

#[test]
fn ferraris_reproduces_imucal_snapshot_of_annotated_session() {
    check_annotated(&testdata("annotated_session_compact.csv"));
    if let Some(p) = shared("annotated_session.csv") {
        // The original file has the extra `samples` column; the reader ignores it.
        check_annotated(&p);
    }
}

/// imucal's `example_ferraris_session.csv`: m/s² and deg/s, 102.4 Hz.
fn example_session() -> Session {
    type Scale = Box<dyn Fn(f64) -> f64>;
    let (csv, gyr_scale, acc_scale): (Csv, Scale, Scale) = match shared("example_ferraris_session.csv") {
        Some(p) => (read_csv(&p), Box::new(|x| x), Box::new(|x| x)),
        // Counts: exactly the original numbers as count·2000/32768 and count·9.81/2048.
        None => (
            read_csv(&testdata("example_ferraris_session_counts.csv")),
            Box::new(|k| k * (2000.0 / 32768.0)),
            Box::new(|k| k * 9.81 / 2048.0),
        ),
    };
    let acc = csv.vecs("acc", &*acc_scale);
    let gyr = csv.vecs("gyr", &*gyr_scale);
    let n = acc.len();
    Session { t: (0..n).map(|i| i as f64 / 102.4).collect(), acc, gyr, mag: vec![None; n] }
}

#[test]
fn counts_copy_equals_the_original_session_bit_for_bit() {
    let Some(p) = shared("example_ferraris_session.csv") else { return };
    let orig = read_csv(&p);
    let counts = read_csv(&testdata("example_ferraris_session_counts.csv"));
    for c in ["gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z"] {
        let k = counts.col(c);
        for (i, v) in orig.col(c).iter().enumerate() {
            let back = if c.starts_with("gyr") { k[i] * (2000.0 / 32768.0) } else { k[i] * 9.81 / 2048.0 };
            assert_eq!(back.to_bits(), v.to_bits(), "{c} row {i}");
        }
    }
}

#[test]
fn ferraris_calibration_of_example_session_reproduces_imucal_head50() {
    let s = example_session();
    assert_eq!(s.len(), 10376);
    let regions: Value = serde_json::from_str(
        &std::fs::read_to_string(testdata("example_ferraris_session_list.json")).unwrap(),
    )
    .unwrap();
    let r = Regions::from_json(&regions, s.len(), "list.json").unwrap();
    let opt = FitOptions {
        angle_deg: -360.0,
        integration: Integration::Rate(102.4),
        gravity: 9.81,
        ..Default::default()
    };
    let (file, warnings) = fit_ferraris(&s, &r, &opt, Unit::MPerS2, Unit::DegPerS, None).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    let ours = serde_json::to_value(&file).unwrap();
    let imucal: Value = serde_json::from_str(
        &std::fs::read_to_string(testdata("derived_cal_of_example_ferraris_session_imucal.json")).unwrap(),
    )
    .unwrap();
    assert_json_close(&ours, &imucal, 1e-9, "cal");

    // Load what we wrote, as `apply` does, and calibrate the first 50 samples.
    let cal = Calibration::from_value(&ours, "ours.json").unwrap();
    let ap = cal.applier();
    let exp = read_csv(&testdata("expected_calibrated_head50_of_example_ferraris_session.csv"));
    let (ea, eg) = (exp.vecs("acc", &|x| x), exp.vecs("gyr", &|x| x));
    assert_eq!(ea.len(), 50);
    let mut worst: f64 = 0.0;
    for i in 0..50 {
        let (a, g) = ap.apply_file_units(s.acc[i], s.gyr[i]);
        // Same through the SI path: rad/s in, rad/s out.
        let (a2, g2) = ap.apply_si(s.acc[i].into(), (s.gyr[i] * 1f64.to_radians()).into());
        for k in 0..3 {
            worst = worst.max((a[k] - ea[i][k]).abs()).max((g[k] - eg[i][k]).abs());
            assert!((a[k] - ea[i][k]).abs() <= 1e-6 * ea[i][k].abs().max(1.0), "acc row {i}");
            assert!((g[k] - eg[i][k]).abs() <= 1e-6 * eg[i][k].abs().max(1.0), "gyr row {i}");
            assert!((a2[k] - ea[i][k]).abs() <= 1e-6 * ea[i][k].abs().max(1.0));
            assert!((g2[k] - eg[i][k].to_radians()).abs() <= 1e-6 * eg[i][k].to_radians().abs().max(1.0));
        }
    }
    assert!(worst < 1e-9, "worst difference {worst}");
}

#[test]
fn stancin_and_ferraris_share_the_accelerometer_matrix_on_real_data() {
    // Both build K·V from the ± pose means (Stančin's (A_s+ − A_s−)/2g = Ferraris' K_a·R_a, imucal eqs. 21–23), so on the
    // same session the matrices agree; the biases differ only by the off-axis components
    // Stančin also averages.
    let (s, r) = annotated_session(&testdata("annotated_session_compact.csv"));
    let opt = FitOptions {
        angle_deg: 360.0,
        integration: Integration::Rate(204.8),
        gravity: G,
        ..Default::default()
    };
    let (st, _) = fit_stancin(&s, &r, &opt).unwrap();
    let (fe, w) = fit_ferraris(&s, &r, &opt, Unit::Au, Unit::Au, None).unwrap();
    assert!(w.is_empty(), "{w:?}");
    let fe_m = Matrix3::from_fn(|i, j| fe.k_a[i][i] * fe.r_a[i][j]);
    for i in 0..3 {
        for j in 0..3 {
            assert!(close(st.acc.matrix[i][j], fe_m[(i, j)], 1e-12));
        }
        // Bias: a few counts apart out of ~2000 counts per g.
        assert!((st.acc.bias[i] - fe.b_a[i]).abs() < 20.0, "{:?} vs {:?}", st.acc.bias, fe.b_a);
    }
    // Gyroscope: Stančin has no K_ga and uses the per-pose mean bias; columns agree to 1 %.
    let fe_g = Matrix3::from_fn(|i, j| fe.k_g[i][i] * fe.r_g[i][j]);
    for i in 0..3 {
        // Stančin's angle is in rad (rad/s output), imucal's in deg: K in counts per deg/s.
        let st_deg = st.gyr.matrix[i][i] * std::f64::consts::PI / 180.0;
        assert!(close(st_deg, fe_g[(i, i)], 0.01), "{st_deg} vs {}", fe_g[(i, i)]);
    }
}

// ---------------------------------------------------------------------------------------
// A generator of the simulator's model (docs BRIEF: acc_raw = M_a·f + b_a + noise,
// gyr_raw = M_g·ω + b_g(t) + noise, quantised), with poses held exactly.

struct Truth {
    m_a: Matrix3<f64>,
    b_a: Vector3<f64>,
    m_g: Matrix3<f64>,
    b_g: Vector3<f64>,
    hard_iron: Vector3<f64>,
}

fn truth() -> Truth {
    Truth {
        m_a: Matrix3::new(1.021, 0.004, -0.006, -0.003, 0.987, 0.008, 0.005, -0.002, 1.012),
        b_a: Vector3::new(0.18, -0.25, 0.31),
        m_g: Matrix3::new(0.982, 0.007, 0.003, -0.005, 1.018, -0.006, 0.004, 0.009, 1.005),
        b_g: Vector3::new(0.6, -1.1, 0.4).map(f64::to_radians),
        hard_iron: Vector3::new(12.0, -30.0, 7.5),
    }
}

/// Rotation about a sensor axis by `angle` (rad).
fn rot(axis: usize, angle: f64) -> Matrix3<f64> {
    let mut v = Vector3::zeros();
    v[axis] = 1.0;
    *nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(v), angle).matrix()
}

/// A labelled session at 100 Hz: 3 s per static pose, a 360° turn about each axis in 4 s
/// (raised-cosine rate), typical noise (acc 0.02 m/s², gyr 0.2 °/s per sample, quantised to
/// 16-bit LSBs of ±8 g and ±2000 °/s), gyroscope bias drifting 0.02 °/s over the session.
fn generate(seed: u64) -> (Session, Vec<Option<Pose>>, Truth) {
    let tr = truth();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let na = Normal::new(0.0, 0.02).unwrap();
    let ng = Normal::new(0.0, 0.2f64.to_radians()).unwrap();
    let nm = Normal::new(0.0, 0.3).unwrap();
    let (lsb_a, lsb_g) = (8.0 * G / 32768.0, 2000f64.to_radians() / 32768.0);
    let q = |x: f64, lsb: f64| (x / lsb).round() * lsb;
    let b_lab = Vector3::new(20.0, 0.0, -43.0); // µT, lab frame (z up)
    let mut s = Session::default();
    let mut labels = Vec::new();
    let dt = 0.01;
    let mut push =
        |s: &mut Session, f: Vector3<f64>, w: Vector3<f64>, r_ls: Matrix3<f64>, pose: Option<Pose>| {
            let t = s.len() as f64 * dt;
            let b_g = tr.b_g + Vector3::repeat(0.02f64.to_radians() * t / 60.0);
            let a = tr.m_a * f + tr.b_a + Vector3::from_fn(|_, _| na.sample(&mut rng));
            let g = tr.m_g * w + b_g + Vector3::from_fn(|_, _| ng.sample(&mut rng));
            let m = r_ls.transpose() * b_lab + tr.hard_iron + Vector3::from_fn(|_, _| nm.sample(&mut rng));
            s.t.push(t);
            s.acc.push(a.map(|x| q(x, lsb_a)));
            s.gyr.push(g.map(|x| q(x, lsb_g)));
            s.mag.push(Some(m));
            labels.push(pose);
        };
    // Sensor→lab rotation that puts sensor axis `i` (sign `sg`) up.
    let up = |i: usize, sg: f64| -> Matrix3<f64> {
        let z = Vector3::new(0.0, 0.0, 1.0);
        let mut e = Vector3::zeros();
        e[i] = sg;
        // rotation taking e to z
        nalgebra::Rotation3::rotation_between(&e, &z)
            .unwrap_or_else(|| {
                nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::x_axis(), std::f64::consts::PI)
            })
            .into_inner()
    };
    for (k, p) in Pose::STATIC.iter().enumerate() {
        let (i, sg) = (k / 2, if k % 2 == 0 { 1.0 } else { -1.0 });
        let r_ls = up(i, sg);
        let f = r_ls.transpose() * Vector3::new(0.0, 0.0, G);
        for _ in 0..50 {
            push(&mut s, f, Vector3::zeros(), r_ls, None);
        }
        for _ in 0..300 {
            push(&mut s, f, Vector3::zeros(), r_ls, Some(*p));
        }
    }
    for (i, p) in [Pose::RotX, Pose::RotY, Pose::RotZ].iter().enumerate() {
        let r0 = up(i, 1.0);
        let f = r0.transpose() * Vector3::new(0.0, 0.0, G);
        let (dur, n) = (4.0, 400);
        for _ in 0..30 {
            push(&mut s, f, Vector3::zeros(), r0, Some(*p));
        }
        for j in 0..=n {
            let tt = j as f64 * dt;
            // angle(t) = 2π (t/T − sin(2πt/T)/2π): rate 2π/T (1 − cos 2πt/T), zero at both ends.
            let ang = 2.0
                * std::f64::consts::PI
                * (tt / dur - (2.0 * std::f64::consts::PI * tt / dur).sin() / (2.0 * std::f64::consts::PI));
            let rate =
                2.0 * std::f64::consts::PI / dur * (1.0 - (2.0 * std::f64::consts::PI * tt / dur).cos());
            let mut w = Vector3::zeros();
            w[i] = rate;
            // Rotating about the vertical sensor axis keeps gravity on that axis.
            let r_ls = r0 * rot(i, ang);
            push(&mut s, f, w, r_ls, Some(*p));
        }
        for _ in 0..30 {
            push(&mut s, f, Vector3::zeros(), r0, Some(*p));
        }
    }
    (s, labels, tr)
}

#[test]
fn both_methods_recover_the_generated_sensor() {
    let (s, labels, tr) = generate(7);
    let r = Regions::from_labels(&labels);
    let opt = FitOptions::default();
    let (st, w) = fit_stancin(&s, &r, &opt).unwrap();
    assert!(w.is_empty(), "{w:?}");
    let (fe, w) = fit_ferraris(&s, &r, &opt, Unit::MPerS2, Unit::RadPerS, None).unwrap();
    assert!(w.is_empty(), "{w:?}");

    let st_cal = Calibration::from_value(&serde_json::to_value(&st).unwrap(), "st").unwrap();
    let fe_cal = Calibration::from_value(&serde_json::to_value(&fe).unwrap(), "fe").unwrap();
    // imucal's gyroscope matrix maps rad/s to deg/s here: ×180/π to compare with M_g.
    let fe_mg = fe_cal.gyr_matrix * (180.0 / std::f64::consts::PI);
    for (name, acc_m, acc_b, gyr_m, gyr_b) in [
        ("stancin", st_cal.acc_matrix, st_cal.acc_bias, st_cal.gyr_matrix, st_cal.gyr_bias),
        ("ferraris", fe_cal.acc_matrix, fe_cal.acc_bias, fe_mg, fe_cal.gyr_bias),
    ] {
        let db = (acc_b - tr.b_a).abs().max();
        let dm = (acc_m - tr.m_a).abs().max();
        let dgb = (gyr_b - tr.b_g).abs().max().to_degrees();
        let dgm = (gyr_m - tr.m_g).abs().max();
        eprintln!(
            "{name}: acc bias {db:.2e} m/s², acc matrix {dm:.2e}, gyr bias {dgb:.2e} °/s, gyr matrix {dgm:.2e}"
        );
        assert!(db < 0.02, "{name} acc bias error {db}");
        assert!(dm < 0.005, "{name} acc matrix error {dm}");
        assert!(dgb < 0.1, "{name} gyr bias error {dgb} deg/s");
        assert!(dgm < 0.005, "{name} gyr matrix error {dgm}");
    }
    // The hard-iron offset is the centre of the raw magnetometer sphere.
    let m = st.mag.as_ref().unwrap();
    assert!((Vector3::from(m.hard_iron) - tr.hard_iron).abs().max() < 0.2, "{:?}", m.hard_iron);
    assert!((m.field_ut - (20f64.powi(2) + 43f64.powi(2)).sqrt()).abs() < 0.2);
    // Calibrated static poses read ±g on their axis.
    assert!(st.quality.acc_static_norm_error_max < 0.01, "{:?}", st.quality);

    // A wrong angle sign is reported, not silently accepted.
    let flipped = FitOptions { angle_deg: -360.0, ..opt };
    let (_, w) = fit_stancin(&s, &r, &flipped).unwrap();
    assert_eq!(w.len(), 3, "{w:?}");
}

#[test]
fn degenerate_sessions_are_errors() {
    let (mut s, labels, _) = generate(3);
    // Every static pose reads the same: no axis is resolved.
    let same = s.acc[60];
    for (a, l) in s.acc.iter_mut().zip(&labels) {
        if matches!(l, Some(p) if (*p as usize) < 6) {
            *a = same;
        }
    }
    let r = Regions::from_labels(&labels);
    let e = fit_stancin(&s, &r, &FitOptions::default()).unwrap_err();
    assert!(e.to_string().contains("singular"), "{e}");
    let e = fit_ferraris(&s, &r, &FitOptions::default(), Unit::MPerS2, Unit::RadPerS, None).unwrap_err();
    assert!(e.to_string().contains("singular"), "{e}");
}

// ---------------------------------------------------------------------------------------
// The simulator (`imu-sim calib`, typical noise): poses tilted by up to 0.25°, 16-bit sensor.

fn read_session(path: &Path) -> (Session, Vec<Option<Pose>>) {
    let mut r =
        imutraj_core::stream::Reader::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()), "imu");
    let mut s = Session::default();
    let mut labels = Vec::new();
    while let Some(rec) = r.next_record().unwrap() {
        s.t.push(rec.f64("t").unwrap());
        s.acc.push(Vector3::from(rec.vec3("acc").unwrap()));
        s.gyr.push(Vector3::from(rec.vec3("gyr").unwrap()));
        s.mag.push(rec.vec3_opt("mag").unwrap().map(Vector3::from));
        labels.push(rec.get::<String>("pose").unwrap().map(|p| Pose::parse(&p).unwrap()));
    }
    (s, labels)
}

fn m3(v: &Value) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| v[i][j].as_f64().unwrap())
}

fn v3(v: &Value) -> Vector3<f64> {
    Vector3::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap(), v[2].as_f64().unwrap())
}

#[test]
fn both_methods_recover_the_simulated_sensor() {
    use imutraj_sim::{Common, Noise, calib};
    for seed in [1u64, 4, 14] {
        let dir = std::env::temp_dir().join(format!("imutraj-calib-test-{seed}-{}", std::process::id()));
        calib(&Common { out: dir.clone(), seed, noise: Noise::Typical }, 360.0).unwrap();
        let meta: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("meta.json")).unwrap()).unwrap();
        let (s, labels) = read_session(&dir.join("imu.ndjson"));
        let (m_a, b_a) = (m3(&meta["acc"]["matrix"]), v3(&meta["acc"]["bias"]));
        let (m_g, b_g) = (m3(&meta["gyr"]["matrix"]), v3(&meta["gyr"]["bias"]));
        // Gravity direction of each pose in the sensor frame, as the simulator held it.
        let up = |p: &str| {
            let e = meta["calib"]["poses"].as_array().unwrap().iter().find(|x| x["pose"] == p).unwrap();
            v3(&e["up_in_sensor_frame"])
        };
        let r = Regions::from_labels(&labels);
        let opt = FitOptions::default();
        let (six, w) = fit_stancin(&s, &r, &opt).unwrap();
        assert!(w.is_empty(), "{w:?}");
        let (norm, _) = fit_stancin(&s, &r, &FitOptions { acc_bias: AccBias::Norm, ..opt }).unwrap();
        let (fe, w) = fit_ferraris(&s, &r, &opt, Unit::MPerS2, Unit::RadPerS, None).unwrap();
        assert!(w.is_empty(), "{w:?}");
        let fe = Calibration::from_value(&serde_json::to_value(&fe).unwrap(), "fe").unwrap();
        let st = Calibration::from_value(&serde_json::to_value(&norm).unwrap(), "st").unwrap();
        let six_b = Vector3::from(six.acc.bias);

        // Accelerometer bias within 0.02 m/s²: imucal's on-axis b_a and the norm-refined a₀.
        let e_fe = (fe.acc_bias - b_a).amax();
        let e_norm = (st.acc_bias - b_a).amax();
        let e_six = (six_b - b_a).amax();
        eprintln!(
            "seed {seed}: acc bias error ferraris {e_fe:.4}, stancin norm {e_norm:.4}, stancin six-mean {e_six:.4} m/s²"
        );
        assert!(e_fe < 0.02 && e_norm < 0.02 && e_six < 0.02, "seed {seed}: {e_fe} {e_norm} {e_six}");
        // The thesis's six-mean a₀ is off by exactly what the tilted poses put on the other
        // axes: a₀ − b = M·g·Σ_p up_p / 6.
        let sum_up: Vector3<f64> = ["x+", "x-", "y+", "y-", "z+", "z-"].iter().map(|p| up(p)).sum();
        let predicted = m_a * sum_up * (G / 6.0);
        assert!(
            (six_b - b_a - predicted).amax() < 0.003,
            "seed {seed}: {:?} vs {:?}",
            six_b - b_a,
            predicted
        );

        // Scale within 0.5 %; the matrix itself is exactly M·[(u₊ − u₋)/2 per axis] — the pose
        // tilt enters as misalignment, which no six-pose method can tell apart.
        let ud = Matrix3::from_columns(&[
            (up("x+") - up("x-")) / 2.0,
            (up("y+") - up("y-")) / 2.0,
            (up("z+") - up("z-")) / 2.0,
        ]);
        for (name, m) in [("ferraris", fe.acc_matrix), ("stancin", st.acc_matrix)] {
            for i in 0..3 {
                let k = m.row(i).norm() / m_a.row(i).norm() - 1.0;
                assert!(k.abs() < 0.005, "{name} seed {seed} scale {i}: {k}");
            }
            assert!((m - m_a * ud).amax() < 0.001, "{name} seed {seed}: {}", (m - m_a * ud).amax());
            // Scale and misalignment within 0.5 % (issue 4) with poses held to 0.25°.
            assert!((m - m_a).amax() < 0.005, "{name} seed {seed}: {}", (m - m_a).amax());
        }
        // Gyroscope: bias within 0.1 °/s, matrix within 0.5 % (imucal's is per deg/s).
        let fe_mg = fe.gyr_matrix * (180.0 / std::f64::consts::PI);
        for (name, gb, gm) in [("ferraris", fe.gyr_bias, fe_mg), ("stancin", st.gyr_bias, st.gyr_matrix)] {
            let eb = (gb - b_g).amax().to_degrees();
            let em = (gm - m_g).amax();
            eprintln!("seed {seed} {name}: gyr bias {eb:.4} deg/s, gyr matrix {em:.5}");
            assert!(eb < 0.1, "{name} seed {seed}: {eb}");
            assert!(em < 0.005, "{name} seed {seed}: {em}");
        }
        // Hard iron.
        let hi = Vector3::from(norm.mag.as_ref().unwrap().hard_iron);
        assert!((hi - v3(&meta["mag"]["hard_iron"])).amax() < 0.05, "seed {seed}: {hi:?}");
        // meta.json itself is a calibration file (the true sensor).
        let truth = Calibration::load(&dir.join("meta.json")).unwrap();
        assert_eq!(truth.acc_matrix, m_a);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
