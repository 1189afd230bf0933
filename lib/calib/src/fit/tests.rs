//! Unit tests of the fit: pose names, regions, integration of the rotations, the sphere fit.

use super::*;

#[test]
fn pose_names_both_spellings() {
    for p in Pose::ALL {
        assert_eq!(Pose::parse(p.name()), Some(p));
        assert_eq!(Pose::parse(p.imucal_name()), Some(p));
    }
    assert_eq!(Pose::parse("x"), None);
}

#[test]
fn regions_from_labels_and_json() {
    let l = [None, Some(Pose::XP), Some(Pose::XP), None, Some(Pose::XP), Some(Pose::RotZ)];
    let r = Regions::from_labels(&l);
    assert_eq!(r.0[Pose::XP as usize], vec![1..3, 4..5]);
    assert_eq!(r.0[Pose::RotZ as usize], vec![5..6]);
    let v = serde_json::json!({"x_p": {"start": 1, "end": 3}, "rot_z": [5, 6]});
    let r = Regions::from_json(&v, 6, "r.json").unwrap();
    assert_eq!(r.0[Pose::XP as usize], vec![1..3]);
    assert_eq!(r.0[Pose::RotZ as usize], vec![5..6]);
    let e = Regions::from_json(&serde_json::json!({"x_p": [1, 7]}), 6, "r.json").unwrap_err();
    assert_eq!(e.to_string(), "r.json: region `x_p` [1, 7) ends after the 6 samples of the session");
    let e = Regions::from_json(&serde_json::json!({"x_p": [3, 3]}), 6, "r.json").unwrap_err();
    assert!(e.to_string().contains("is empty"));
    let e = Regions::from_json(&serde_json::json!({"up": [0, 1]}), 6, "r.json").unwrap_err();
    assert!(e.to_string().starts_with("r.json: unknown region `up`"));
    assert_eq!(
        r.require_all().unwrap_err().to_string(),
        "no samples for pose x- y+ y- z+ z- rot_x rot_y (label samples with `pose` or give --regions FILE)"
    );
}

#[test]
fn trapezoid_and_rate_integration() {
    let s = Session {
        t: (0..11).map(|i| i as f64 * 0.1).collect(),
        acc: vec![Vector3::zeros(); 11],
        gyr: (0..11).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect(),
        mag: vec![None; 11],
    };
    // ∫₀¹ 10t dt = 5 exactly with the trapezoid; Σ/rate = 55/10.
    let f = |k: usize| s.gyr[k];
    let all = [Range { start: 0, end: 11 }];
    assert!((integrate(&s, &all, &f, Integration::Timestamps)[0] - 5.0).abs() < 1e-12);
    assert!((integrate(&s, &all, &f, Integration::Rate(10.0))[0] - 5.5).abs() < 1e-12);
    assert!((rate_from_t(&s.t).unwrap() - 10.0).abs() < 1e-9);
    assert_eq!(rate_from_t(&[1.0]), None);
}

#[test]
fn sphere_fit_recovers_the_centre() {
    let c = Vector3::new(12.0, -7.0, 30.0);
    let mut s = Session::default();
    for i in 0..200 {
        let (a, b) = (i as f64 * 0.37, i as f64 * 0.11);
        let dir = Vector3::new(a.cos() * b.sin(), a.sin() * b.sin(), b.cos());
        s.mag.push(Some(c + dir * 48.0));
    }
    let m = fit_hard_iron(&s).unwrap().unwrap();
    for i in 0..3 {
        assert!((m.hard_iron[i] - c[i]).abs() < 1e-9);
    }
    assert!((m.field_ut - 48.0).abs() < 1e-9);
    // All samples on one line: refused with a warning.
    let s = Session {
        mag: (0..20).map(|i| Some(Vector3::new(i as f64, 0.0, 0.0))).collect(),
        ..Default::default()
    };
    assert!(fit_hard_iron(&s).is_err());
}
