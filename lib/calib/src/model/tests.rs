//! Loading, checking and applying the three calibration formats.

use super::*;
use serde_json::{Value, json};

fn ident() -> Value {
    json!([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
}

#[test]
fn imutraj_file_round_trip_and_apply() {
    let m = Matrix3::new(1.01, 0.002, -0.003, 0.001, 0.99, 0.004, -0.002, 0.003, 1.02);
    let b = Vector3::new(0.1, -0.2, 0.3);
    let f = ImutrajFile {
        format: "imutraj-calibration",
        format_version: 1,
        method: "stancin",
        gravity: G,
        angle_deg: 360.0,
        acc_bias: "six-mean",
        from_unit: None,
        acc: SensorCal::new(&b, &m),
        gyr: SensorCal::new(&(b * 0.01), &(m * 1.1)),
        mag: Some(MagCal { hard_iron: [1.0, 2.0, 3.0], field_ut: 50.0, rms_residual_ut: 0.0, samples: 9 }),
        samples: Default::default(),
        quality: Quality {
            acc_static_norm_error_max: 0.0,
            acc_static_noise_rms: 0.0,
            gyr_static_noise_rms: 0.0,
        },
    };
    let v = serde_json::to_value(&f).unwrap();
    let c = Calibration::from_value(&v, "f.json").unwrap();
    assert_eq!(c.format, Format::Imutraj);
    assert!((c.acc_matrix - m).abs().max() < 1e-15);
    // K·V reassembles the matrix.
    let (k, vv) = split_kv(&m);
    assert!((Matrix3::from_diagonal(&k) * vv - m).abs().max() < 1e-15);
    // raw = M·true + b  →  apply gives true back.
    let truth = Vector3::new(0.3, -9.0, 2.0);
    let raw = m * truth + b;
    let ap = c.applier();
    let (a, _) = ap.apply_si([raw[0], raw[1], raw[2]], [0.0; 3]);
    for i in 0..3 {
        assert!((a[i] - truth[i]).abs() < 1e-12);
    }
    assert_eq!(ap.apply_mag([1.0, 2.0, 4.0]), Some([0.0, 0.0, 1.0]));
}

#[test]
fn imucal_units_convert_to_si() {
    // Identity calibration from deg/s raw to deg/s calibrated: an SI stream in rad/s
    // must come out unchanged (converted in and out).
    let v = json!({"K_a": ident(), "R_a": ident(), "b_a": [0,0,0], "K_g": ident(), "R_g": ident(),
        "K_ga": [[0,0,0],[0,0,0],[0,0,0]], "b_g": [1.0, 0, 0], "acc_unit": "m/s^2", "gyr_unit": "deg/s",
        "from_acc_unit": "m/s^2", "from_gyr_unit": "deg/s", "cal_type": "Ferraris", "_format_version": "2.0.0"});
    let c = Calibration::from_value(&v, "c.json").unwrap();
    assert_eq!(c.format, Format::Imucal2);
    let (_, g) = c.applier().apply_si([0.0; 3], [1.0, 0.0, 0.0]);
    // 1 rad/s = 57.2958 deg/s, minus a 1 deg/s bias.
    assert!((g[0] - (1.0 - 1f64.to_radians())).abs() < 1e-12, "{g:?}");
}

#[test]
fn legacy_file_loads() {
    let text = include_str!("../../../../testdata/calib/legacy_calibration_pre_2.0.json");
    let v: Value = serde_json::from_str(text).unwrap();
    let c = Calibration::from_value(&v, "legacy.json").unwrap();
    assert_eq!(c.format, Format::Imucal1);
    assert_eq!((c.acc_in, c.gyr_in, c.acc_out, c.gyr_out), (Unit::Au, Unit::Au, Unit::MPerS2, Unit::DegPerS));
    // K_a[0][0]·R_a[0][0] from the file.
    assert!((c.acc_matrix[(0, 0)] - 208.0872101632679 * 0.9998620291746435).abs() < 1e-9);
    assert_eq!(c.gyr_bias[2], 0.9629521586931156);
}

#[test]
fn singular_and_malformed_files_are_refused() {
    let v = json!({"acc": {"bias": [0,0,0], "matrix": [[1,0,0],[0,1,0],[1,0,0]]},
                   "gyr": {"bias": [0,0,0], "matrix": ident()}});
    let e = Calibration::from_value(&v, "s.json").unwrap_err();
    assert!(e.to_string().starts_with("s.json: `acc.matrix` is singular"), "{e}");
    assert_eq!(e.exit_code(), 1);
    let v = json!({"acc": {"bias": [0,0], "matrix": ident()}, "gyr": {"bias": [0,0,0], "matrix": ident()}});
    assert_eq!(
        Calibration::from_value(&v, "s.json").unwrap_err().to_string(),
        "s.json: `acc.bias` must be an array of 3 numbers"
    );
    let e = Calibration::from_value(&json!({"x": 1}), "s.json").unwrap_err();
    assert!(e.to_string().starts_with("s.json: not a calibration file"), "{e}");
    let v = json!({"K_a": ident(), "R_a": ident(), "b_a": [0,0,0], "K_g": [[0,0,0],[0,1,0],[0,0,1]],
        "R_g": ident(), "K_ga": ident(), "b_g": [0,0,0], "cal_type": "Ferraris", "_format_version": "2.0.0"});
    let e = Calibration::from_value(&v, "s.json").unwrap_err();
    assert!(e.to_string().starts_with("s.json: `K_g·R_g` is singular"), "{e}");
    let v = json!({"K_a": ident(), "cal_type": "Ferraris", "_format_version": "3.0"});
    assert!(Calibration::from_value(&v, "s.json").unwrap_err().to_string().contains("not supported"));
}

#[test]
fn implausible_coefficients_are_refused_with_their_key() {
    let file = |acc_m: Value, acc_b: Value, gyr_m: Value, gyr_b: Value, gs: Value| {
        json!({"acc": {"bias": acc_b, "matrix": acc_m}, "gyr": {"bias": gyr_b, "matrix": gyr_m, "g_sensitivity": gs},
               "mag": {"hard_iron": [30.0, -20.0, 10.0]}})
    };
    let z = json!([[0, 0, 0], [0, 0, 0], [0, 0, 0]]);
    let ok = file(ident(), json!([0.3, -0.2, 0.1]), ident(), json!([0.01, 0, 0]), z.clone());
    assert!(Calibration::from_value(&ok, "c.json").is_ok());
    let refused = |v: Value, starts: &str| {
        let e = Calibration::from_value(&v, "c.json").unwrap_err();
        assert_eq!(e.exit_code(), 1);
        assert!(e.to_string().starts_with(&format!("c.json: implausible calibration: {starts}")), "{e}");
    };
    // The case found by the property tests: a finite but absurd g-sensitivity.
    let big = json!([[1e308, 0, 0], [0, 0, 0], [0, 0, 0]]);
    refused(file(ident(), json!([0, 0, 0]), ident(), json!([0, 0, 0]), big), "`gyr.g_sensitivity`");
    // Scale factor: 5 raw per true m/s² on y (bounds 1/4..4); 0.2 on z.
    let m5 = json!([[1, 0, 0], [0, 5, 0], [0, 0, 1]]);
    refused(
        file(m5, json!([0, 0, 0]), ident(), json!([0, 0, 0]), z.clone()),
        "`acc.matrix`: the accelerometer scale factor of axis y is 5.0000e0",
    );
    let m02 = json!([[1, 0, 0], [0, 1, 0], [0, 0, 0.2]]);
    refused(
        file(ident(), json!([0, 0, 0]), m02, json!([0, 0, 0]), z.clone()),
        "`gyr.matrix`: the gyroscope scale factor of axis z",
    );
    // Swapped x and y axes: 90° from nominal.
    let sw = json!([[0, 1, 0], [1, 0, 0], [0, 0, 1]]);
    refused(
        file(sw, json!([0, 0, 0]), ident(), json!([0, 0, 0]), z.clone()),
        "`acc.matrix`: the accelerometer axis x is 90.0°",
    );
    // A flipped axis is a sign convention, accepted (see MISALIGNMENT_MAX_DEG).
    let fl = json!([[-1, 0, 0], [0, 1, 0], [0, 0, -1]]);
    assert!(
        Calibration::from_value(&file(ident(), json!([0, 0, 0]), fl, json!([0, 0, 0]), z.clone()), "c.json")
            .is_ok()
    );
    // Biases: 1.5 g; 2 rad/s.
    refused(
        file(ident(), json!([0, 14.7, 0]), ident(), json!([0, 0, 0]), z.clone()),
        "`acc.bias`: the accelerometer bias of axis y",
    );
    refused(
        file(ident(), json!([0, 0, 0]), ident(), json!([0, 0, -2.0]), z.clone()),
        "`gyr.bias`: the gyroscope bias of axis z",
    );
    let mut v = ok.clone();
    v["mag"]["hard_iron"] = json!([0, 0, 1e6]);
    refused(v, "`mag.hard_iron`");
    // Raw counts (a.u.): no absolute scale, but the axes within a factor 4 of each other;
    // biases bounded through the scale (M⁻¹·b): 2000 counts at 200 counts per m/s² = 10 m/s².
    let k = |a: f64, b: f64, c: f64| json!([[a, 0, 0], [0, b, 0], [0, 0, c]]);
    let imucal = |ka: Value, ba: Value| {
        json!({"K_a": ka, "R_a": ident(), "b_a": ba, "K_g": k(16.0, 16.0, 16.0), "R_g": ident(),
               "K_ga": z.clone(), "b_g": [1.0, -2.0, 3.0], "acc_unit": "m/s^2", "gyr_unit": "deg/s",
               "from_acc_unit": "a.u.", "from_gyr_unit": "a.u.", "cal_type": "Ferraris", "_format_version": "2.0.0"})
    };
    assert!(Calibration::from_value(&imucal(k(200.0, 210.0, 205.0), json!([50, -40, 30])), "c.json").is_ok());
    refused(
        imucal(k(200.0, 1000.0, 205.0), json!([0, 0, 0])),
        "`K_a·R_a`: the accelerometer axes' scale factors range from 2.0000e2 to 1.0000e3",
    );
    refused(
        imucal(k(200.0, 200.0, 200.0), json!([0, 2000, 0])),
        "`b_a`: the accelerometer bias of axis y amounts to 1.0000e1 m/s²",
    );
    // The shipped imucal files are plausible.
    for text in [
        include_str!("../../../../testdata/calib/legacy_calibration_pre_2.0.json"),
        include_str!("../../../../testdata/calib/expected_cal_of_annotated_session.json"),
        include_str!("../../../../testdata/calib/derived_cal_of_example_ferraris_session_imucal.json"),
    ] {
        let v: Value = serde_json::from_str(text).unwrap();
        Calibration::from_value(&v, "f.json").unwrap();
    }
}

/// The files `fit` wrote in the CLI goldens (both methods) load as they are: the header
/// and duplicate-key checks refuse nothing `fit` writes.
#[test]
fn files_fit_writes_still_load() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../testdata/cli/imu-calibrate");
    for (f, format) in
        [("fit-stancin.out/cal.json", Format::Imutraj), ("fit-ferraris.out/cal.json", Format::Imucal2)]
    {
        let c = Calibration::load(&dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!(c.format, format, "{f}");
    }
}

/// Issue 19, item 5: a duplicate key (at any depth) is refused at its line, naming it.
#[test]
fn duplicate_keys_are_refused() {
    let dir = std::env::temp_dir().join(format!("imutraj-cal-dup-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("cal.json");
    let text = |acc2: &str| {
        format!(
            "{{\"format\": \"imutraj-calibration\", \"format_version\": 1,\n\"acc\": {{\"bias\": [0,0,0], \"matrix\": {}}},\n\"gyr\": {{\"bias\": [0,0,0], \"matrix\": {}}},\n{acc2}}}",
            ident(),
            ident()
        )
    };
    std::fs::write(&p, text("\"method\": \"stancin\"")).unwrap();
    Calibration::load(&p).unwrap();
    std::fs::write(
        &p,
        text(&format!(
            "\"acc\": {{\"bias\": [0,0,0], \"matrix\": {}}}",
            json!([[2.0, 0, 0], [0, 2.0, 0], [0, 0, 2.0]])
        )),
    )
    .unwrap();
    let e = Calibration::load(&p).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{}:4: duplicate key `acc`", p.display())), "{e}");
    std::fs::write(&p, "{\"acc\": {\"bias\": [0,0,0], \"bias\": [1,1,1]}}").unwrap();
    let e = Calibration::load(&p).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{}:1: duplicate key `acc.bias`", p.display())), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue 19, item 5: `format`, `format_version` and `method` are checked against what
/// `fit` writes; the simulator's meta.json (no header) still loads.
#[test]
fn the_header_is_checked() {
    let base = json!({"format": "imutraj-calibration", "format_version": 1, "method": "stancin",
        "acc": {"bias": [0, 0, 0], "matrix": ident()}, "gyr": {"bias": [0, 0, 0], "matrix": ident()}});
    Calibration::from_value(&base, "c.json").unwrap();
    let with = |k: &str, v: Value| {
        let mut x = base.clone();
        x[k] = v;
        Calibration::from_value(&x, "c.json").map(|_| ()).map_err(|e| e.to_string())
    };
    let e = with("format", json!("imutraj-calibration-2")).unwrap_err();
    assert_eq!(e, "c.json: `format` \"imutraj-calibration-2\" is not \"imutraj-calibration\"");
    let e = with("format_version", json!(2)).unwrap_err();
    assert_eq!(e, "c.json: `format_version` 2 is not supported (version 1)");
    assert!(with("format_version", json!("1")).unwrap_err().contains("`format_version` \"1\""));
    assert!(with("format_version", Value::Null).unwrap_err().contains("missing `format_version`"));
    let e = with("method", json!("ferraris")).unwrap_err();
    assert!(e.starts_with("c.json: `method` \"ferraris\" is not"), "{e}");
    // meta.json: the same keys without a header.
    let mut meta = base.clone();
    for k in ["format", "format_version", "method"] {
        meta.as_object_mut().unwrap().remove(k);
    }
    Calibration::from_value(&meta, "meta.json").unwrap();
}

/// `fit --raw` (issue 20 item 4): `"from_unit": "counts"` makes the matrices take counts in;
/// any other value is refused, naming the key.
#[test]
fn from_unit_counts_takes_raw_input() {
    let file = |u: &str| {
        format!(
            r#"{{"format":"imutraj-calibration","format_version":1,"method":"stancin",{u}
            "acc":{{"matrix":[[200,0,0],[0,210,0],[0,0,205]],"bias":[10,-5,3]}},
            "gyr":{{"matrix":[[16,0,0],[0,16.5,0],[0,0,16.2]],"bias":[1,0,-1]}}}}"#
        )
    };
    let v: serde_json::Value = serde_json::from_str(&file(r#""from_unit":"counts","#)).unwrap();
    let c = Calibration::from_value(&v, "raw.json").unwrap();
    assert_eq!((c.acc_in, c.gyr_in), (Unit::Au, Unit::Au));
    assert!(c.plausibility().is_ok(), "{:?}", c.plausibility());
    // The same matrices read as SI are implausible (200 counts per m/s² is no SI scale).
    let v: serde_json::Value = serde_json::from_str(&file("")).unwrap();
    assert!(Calibration::from_value(&v, "si.json").is_err());
    let v: serde_json::Value = serde_json::from_str(&file(r#""from_unit":"volts","#)).unwrap();
    let e = Calibration::from_value(&v, "bad.json").unwrap_err().to_string();
    assert!(e.contains("from_unit"), "{e}");
}
