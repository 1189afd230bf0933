//! Tests of the whole tool on generated and recorded streams.

use super::testgen::Gen;
use super::*;
use imutraj_core::error::Result;
use imutraj_core::stream::{Reader, Record, Writer};

/// Run `align` on in-memory streams; the mocap goes through a temporary file.
pub(crate) fn run_on(opts: &Options, imu: &str, mocap: &str, tag: &str) -> Result<(Report, Vec<Record>)> {
    let path = std::env::temp_dir().join(format!("vicon-align-test-{}-{tag}.ndjson", std::process::id()));
    std::fs::write(&path, mocap).unwrap();
    let mut o = opts.clone();
    o.mocap = path.clone();
    let mut out = Vec::new();
    let res = {
        let mut w = Writer::new(&mut out, "<out>");
        let r = align(&o, Reader::new(imu.as_bytes(), "imu"), &mut w);
        w.flush().unwrap();
        r
    };
    let _ = std::fs::remove_file(&path);
    let rep = res?;
    let recs = Reader::new(out.as_slice(), "out").read_all().unwrap();
    Ok((rep, recs))
}

#[test]
fn recovers_delay_and_drift_of_a_long_recording() {
    // 300 s, IMU at 102.4 Hz on a clock 80 ppm fast with a 1.7034 s delay, occlusions and
    // a dropped-packet burst.
    let g = Gen {
        duration_s: 300.0,
        delay_s: 1.7034,
        drift_ppm: 80.0,
        drop_imu: vec![(5000, 5012)],
        occlude_x: vec![(1000, 1005), (2000, 2100)],
        ..Gen::default()
    };
    let rec = g.make();
    let (rep, out) = run_on(&Options::default(), &rec.imu, &rec.mocap, "long").unwrap();
    eprintln!("delay {} s, drift {} ppm, r {}", rep.delay_s, rep.drift_ppm, rep.peak_correlation);
    assert!(rep.drift_estimated);
    assert!((rep.delay_s - 1.7034).abs() <= 2e-3, "delay {}", rep.delay_s);
    assert!((rep.drift_ppm - 80.0).abs() <= 20.0, "drift {}", rep.drift_ppm);
    assert!(rep.peak_correlation > 0.9, "{rep:?}");
    // Records: exactly the mocap frames the IMU covers. The IMU spans mocap times
    // [1.7034, …]; the 171 frames 0.00–1.70 s before it are dropped.
    assert_eq!(rep.frames_out, out.len());
    assert_eq!(rep.frames_in, 30000);
    assert_eq!(rep.dropped_before.frames, 171);
    assert_eq!(rep.dropped_before.t_last, Some(1.7));
    assert_eq!(rep.frames_out + rep.dropped_before.frames + rep.dropped_after.frames, rep.frames_in);
    // The dropped packets: one gap of 13 intervals, flagged on the frames inside it.
    assert_eq!(rep.imu_gaps, 1);
    let gap_len = 13.0 / 102.4;
    assert!((rep.imu_gap_list[0].dt_s - gap_len).abs() < 1e-5);
    let flagged = out.iter().filter(|r| r.get::<bool>("gap").unwrap() == Some(true)).count();
    assert_eq!(flagged, rep.gap_frames);
    assert!((flagged as f64 - gap_len * 100.0).abs() <= 1.0, "{flagged}");
    // Occlusions: 5 frames filled, 100 left null (> 0.1 s).
    let m = rep.markers.as_ref().unwrap();
    assert_eq!(
        m.gaps["X"],
        gaps::FillStats { gaps_filled: 1, frames_filled: 5, gaps_left: 1, frames_left: 100 }
    );
    assert_eq!(rep.frames_without_ref, 100);
    // Reference pose and rate against the truth; interpolated gyr against the reference.
    let mut worst_q: f64 = 0.0;
    for r in &out {
        let t = r.f64("t").unwrap();
        let i = (t * 100.0).round() as usize;
        if let Some(q) = r.quat_opt("ref_q").unwrap() {
            worst_q = worst_q.max(imutraj_math::rot::quat(q).angle_to(&rec.q[i]));
        } else {
            assert!((2000..2100).contains(&i), "null ref_q at frame {i}");
            // O stays visible: its position is real data, only the frame is unknown.
            assert!(r.raw("ref_gyr") == Some("null") && r.raw("ref_pos") != Some("null"));
        }
        // Labels and unknown fields come from the nearest IMU sample.
        assert_eq!(r.raw("subject"), Some("3"));
        assert!(r.has("k") && r.has("acc"));
    }
    assert!(worst_q.to_degrees() < 1.0, "worst ref_q error {} deg", worst_q.to_degrees());
}

#[test]
fn short_recording_gives_delay_only() {
    let g = Gen { duration_s: 40.0, delay_s: -0.537, imu_hz: 128.0, ..Gen::default() };
    let rec = g.make();
    let (rep, out) = run_on(&Options::default(), &rec.imu, &rec.mocap, "short").unwrap();
    assert!(!rep.drift_estimated);
    assert_eq!(rep.drift_ppm, 0.0);
    assert!((rep.delay_s + 0.537).abs() <= 2e-3, "delay {}", rep.delay_s);
    // The IMU covers mocap [−0.537, 39.455]: the frames after it are dropped.
    assert_eq!(rep.dropped_before.frames, 0);
    assert_eq!(rep.dropped_after.frames, 54);
    assert_eq!(out.len(), 3946);
    // t on the mocap grid, strictly increasing.
    assert_eq!(out[0].f64("t").unwrap(), 0.0);
    assert_eq!(out[3945].f64("t").unwrap(), 39.45);
}

#[test]
fn unrelated_streams_are_an_error_not_a_guess() {
    let a = Gen { duration_s: 60.0, motion_seed: 1, ..Gen::default() }.make();
    let b = Gen { duration_s: 60.0, motion_seed: 2, ..Gen::default() }.make();
    let e = run_on(&Options::default(), &a.imu, &b.mocap, "unrelated").unwrap_err();
    assert!(e.to_string().contains("no clear delay") || e.to_string().contains("ambiguous"), "{e}");
    assert_eq!(e.exit_code(), 1);
}

#[test]
fn periodic_motion_is_ambiguous() {
    let g = Gen { duration_s: 60.0, periodic: true, delay_s: 0.3, ..Gen::default() };
    let rec = g.make();
    let e = run_on(&Options::default(), &rec.imu, &rec.mocap, "periodic").unwrap_err();
    assert!(e.to_string().contains("ambiguous delay"), "{e}");
}

#[test]
fn imu_fields_are_interpolated_and_labels_come_from_the_nearest_sample() {
    let g = Gen { duration_s: 30.0, delay_s: 0.25, imu_hz: 64.0, ..Gen::default() };
    let rec = g.make();
    // Mark sample 700 saturated; its neighbours carry `sat: false`.
    let imu: String = rec
        .imu
        .lines()
        .enumerate()
        .map(|(k, l)| match k {
            699..=701 => format!("{},\"sat\":{}}}\n", &l[..l.len() - 1], k == 700),
            _ => format!("{l}\n"),
        })
        .collect();
    let (rep, out) = run_on(&Options::default(), &imu, &rec.mocap, "interp").unwrap();
    let src = Reader::new(imu.as_bytes(), "imu").read_all().unwrap();
    let ti: Vec<f64> = src.iter().map(|r| r.f64("t").unwrap()).collect();
    let m = drift::Mapping { eps: rep.drift_ppm * 1e-6, delay: rep.delay_s };
    let mut sat = 0;
    for r in &out {
        let tau = m.to_imu(r.f64("t").unwrap());
        let j = ti.partition_point(|&x| x <= tau) - 1;
        let j = j.min(ti.len() - 2);
        let w = (tau - ti[j]) / (ti[j + 1] - ti[j]);
        for key in ["acc", "gyr"] {
            let (a, b) = (src[j].vec3(key).unwrap(), src[j + 1].vec3(key).unwrap());
            let got = r.vec3(key).unwrap();
            for c in 0..3 {
                assert!((got[c] - (a[c] + w * (b[c] - a[c]))).abs() < 1e-12, "{key} at {tau}");
            }
        }
        let near = if w < 0.5 { j } else { j + 1 };
        assert_eq!(r.raw("k"), src[near].raw("k"));
        assert_eq!(r.raw("trial"), Some("1"));
        // sat: the OR of the two samples, written only where either has the field.
        match r.get::<bool>("sat").unwrap() {
            Some(true) => {
                sat += 1;
                assert!(j == 699 || j == 700);
            }
            Some(false) => assert!(j == 698 || j == 701),
            None => assert!(!(698..=701).contains(&j)),
        }
        assert_eq!(r.raw("gap"), Some("false"));
    }
    assert_eq!(sat, rep.sat_frames);
    assert!(sat >= 2, "{sat}");
    // Field order: the IMU record's own fields first, in their order, then the new ones.
    let keys: Vec<String> = out[0].keys().collect();
    assert_eq!(keys, ["t", "acc", "gyr", "subject", "trial", "k", "gap", "ref_pos", "ref_q", "ref_gyr"]);
}

fn fixture(name: &str) -> String {
    let p = format!("{}/../../testdata/align/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{p}: {e}"))
}

/// The IMU stream with `shift` subtracted from every `t` (the IMU clock runs `shift`
/// behind, so the delay to find is `shift`).
fn shifted(imu: &str, shift: f64) -> String {
    let mut s = String::new();
    for mut r in Reader::new(imu.as_bytes(), "imu").read_all().unwrap() {
        let t = r.f64("t").unwrap();
        r.set("t", &(t - shift));
        s.push_str(&r.to_json_line());
        s.push('\n');
    }
    s
}

#[test]
fn broad_trial_shifted_by_known_amounts() {
    // BROAD trial 21 (already synchronised by its authors; testdata/align/PROVENANCE.md),
    // 100 Hz: the shift must come back within one sample (10 ms).
    let (imu, mocap) = (fixture("broad21_imu.ndjson"), fixture("broad21_mocap.ndjson"));
    let (base, _) = run_on(&Options::default(), &imu, &mocap, "broad0").unwrap();
    assert_eq!(base.mocap_source, "rigid_body");
    assert!(base.delay_s.abs() <= 0.01, "unshifted delay {}", base.delay_s);
    for shift in [0.5, 1.234, -2.0] {
        let (rep, out) = run_on(&Options::default(), &shifted(&imu, shift), &mocap, "broad").unwrap();
        eprintln!("shift {shift}: delay {} r {}", rep.delay_s, rep.peak_correlation);
        assert!((rep.delay_s - shift).abs() <= 0.01, "shift {shift}: delay {}", rep.delay_s);
        assert!(rep.peak_correlation > 0.95);
        assert_eq!(out.len(), rep.frames_out);
    }
}

#[test]
fn gaitmap_foot_markers_lag_zero() {
    // gaitmap sample, left foot: IMU 204.8 Hz, markers 100 Hz (heel, toe, 5th metatarsal
    // as O, X, Y); recorded in sync, so the lag is 0 ± 10 ms.
    let o = Options { cluster: ["L_FCC".into(), "L_TOE".into(), "L_FM5".into()], ..Options::default() };
    let (rep, out) =
        run_on(&o, &fixture("gaitmap_imu.ndjson"), &fixture("gaitmap_mocap.ndjson"), "gaitmap").unwrap();
    eprintln!(
        "gaitmap: delay {} r {} second {:?}",
        rep.delay_s, rep.peak_correlation, rep.wide_search.second_peak_correlation
    );
    assert!(rep.delay_s.abs() <= 0.01, "delay {}", rep.delay_s);
    assert!(rep.peak_correlation > 0.9);
    assert!((rep.imu_rate_hz - 204.8).abs() < 1e-6);
    assert_eq!(rep.frames_in, 2000);
    assert_eq!(out.len(), rep.frames_out);
    // Shifted by 0.3 s, the shift comes back too.
    let (rep, _) = run_on(
        &o,
        &shifted(&fixture("gaitmap_imu.ndjson"), 0.3),
        &fixture("gaitmap_mocap.ndjson"),
        "gaitmap2",
    )
    .unwrap();
    assert!((rep.delay_s - 0.3).abs() <= 0.01, "delay {}", rep.delay_s);
}

/// One imu-sim r2g recording (`tasks` drinking tasks) on the raw, uncalibrated IMU: the
/// delay within 2 ms and the drift within 20 ppm of meta.json's clock.
fn check_sim(noise: imutraj_sim::Noise, seed: u64, tasks: u32) {
    let dir = std::env::temp_dir().join(format!("vicon-align-sim-{}-{seed}-{noise:?}", std::process::id()));
    let c = imutraj_sim::Common { out: dir.clone(), seed, noise };
    let o = imutraj_sim::R2g { subjects: 2, trials: 1, tasks, only: Some((2, 1)), creepers: vec![] };
    imutraj_sim::r2g(&c, &o).unwrap();
    let rec = imutraj_sim::r2g_dir(&dir, 2, 1);
    let imu = std::fs::read_to_string(rec.join("imu.ndjson")).unwrap();
    let mocap = std::fs::read_to_string(rec.join("mocap.ndjson")).unwrap();
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(rec.join("meta.json")).unwrap()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let (d, ppm) = (meta["clock"]["delay_s"].as_f64().unwrap(), meta["clock"]["drift_ppm"].as_f64().unwrap());
    let (rep, out) = run_on(&Options::default(), &imu, &mocap, &format!("sim{seed}")).unwrap();
    eprintln!(
        "imu-sim {noise:?} seed {seed}: delay {:.5} (true {d:.5}) drift {:.2} (true {ppm:.2}) r {:.3} span {:.0} s",
        rep.delay_s,
        rep.drift_ppm,
        rep.peak_correlation,
        out.len() as f64 / 100.0
    );
    assert!(rep.drift_estimated);
    assert!((rep.delay_s - d).abs() <= 2e-3, "delay {} vs {d}", rep.delay_s);
    assert!((rep.drift_ppm - ppm).abs() <= 20.0, "drift {} vs {ppm}", rep.drift_ppm);
    assert_eq!(out.len(), rep.frames_out);
}

#[test]
fn imu_sim_typical() {
    check_sim(imutraj_sim::Noise::Typical, 11, 6);
}

#[test]
fn imu_sim_harsh() {
    check_sim(imutraj_sim::Noise::Harsh, 12, 6);
}

#[test]
fn a_jump_in_imu_time_is_an_error_not_an_allocation() {
    let g = Gen { duration_s: 20.0, ..Gen::default() };
    let rec = g.make();
    let mut imu = rec.imu.clone();
    imu.push_str("{\"t\":1e9,\"gyr\":[0,0,0]}\n");
    let o = Options { max_lag_s: 1e12, ..Options::default() };
    let e = run_on(&o, &imu, &rec.mocap, "jump").unwrap_err();
    assert!(e.to_string().contains("spans more than"), "{e}");
}

/// `--mount` (issue 20 item 5): on the pairing fixture (a 10° IMU-to-cluster rotation), the
/// reference rate turned into the sensor frame agrees with the gyroscope sample by sample,
/// and `ref_q` turns by the fitted rotation; without it the 10° shows.
#[test]
fn mount_expresses_the_reference_in_the_sensor_frame() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../testdata/cli/vicon-align/pairing.in");
    let imu = std::fs::read_to_string(format!("{dir}/right.imu.ndjson")).unwrap();
    let mocap = std::fs::read_to_string(format!("{dir}/mocap.ndjson")).unwrap();
    let angle = |recs: &[Record]| {
        // Mean angle between gyr and ref_gyr over the frames turning faster than 0.5 rad/s.
        let (mut sum, mut n) = (0.0, 0);
        for r in recs {
            if let (Ok(g), Ok(Some(m))) = (r.vec3("gyr"), r.vec3_opt("ref_gyr")) {
                let (g, m) = (nalgebra::Vector3::from(g), nalgebra::Vector3::from(m));
                if g.norm() > 0.5 && m.norm() > 0.5 {
                    sum += g.angle(&m).to_degrees();
                    n += 1;
                }
            }
        }
        assert!(n > 100, "{n} moving frames");
        sum / n as f64
    };
    let (rep, plain) = run_on(&Options::default(), &imu, &mocap, "mount-off").unwrap();
    assert!(rep.mount_q.is_none());
    let (rep, mounted) =
        run_on(&Options { mount: true, ..Options::default() }, &imu, &mocap, "mount-on").unwrap();
    let q = rep.mount_q.expect("applied");
    assert_eq!(q, rep.pairing.cluster_to_sensor_q);
    let (a0, a1) = (angle(&plain), angle(&mounted));
    assert!(a0 > 5.0 && a1 < 0.5, "rate direction error {a0:.2}° without, {a1:.2}° with --mount");
    // ref_q · R⁻¹: the two poses differ by the fitted rotation (9.999° in the golden).
    let q0 = plain.iter().find_map(|r| r.quat_opt("ref_q").ok().flatten()).unwrap();
    let q1 = mounted.iter().find_map(|r| r.quat_opt("ref_q").ok().flatten()).unwrap();
    let u = |q: [f64; 4]| {
        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]))
    };
    let d = u(q0).angle_to(&u(q1)).to_degrees();
    assert!((d - rep.pairing.rotation_deg).abs() < 1e-6, "{d} vs {}", rep.pairing.rotation_deg);
}
