//! Outcomes against values derived independently of this code: the analytic minimum-jerk
//! reach, SPARC computed by a separate NumPy implementation of the paper's definition, and
//! hand-built speed profiles.

use super::kinematics::kinematics;
use super::*;

/// Minimum-jerk reach of amplitude `a` (m, along x) and duration `d` (s) at `fs` Hz, with
/// `rest` s of rest before and after.
fn min_jerk(a: f64, d: f64, rest: f64, fs: f64) -> (Vec<f64>, Vec<[f64; 3]>) {
    let n = ((d + 2.0 * rest) * fs).round() as usize;
    let t: Vec<f64> = (0..=n).map(|i| i as f64 / fs).collect();
    let p = t
        .iter()
        .map(|&ti| {
            let tau = ((ti - rest) / d).clamp(0.0, 1.0);
            [a * (10.0 * tau.powi(3) - 15.0 * tau.powi(4) + 6.0 * tau.powi(5)), 0.0, 0.0]
        })
        .collect();
    (t, p)
}

#[test]
fn minimum_jerk_reach_has_its_analytic_outcomes() {
    let (a, d) = (0.3, 1.0);
    // 1 kHz, 0.1 s of rest each side, unfiltered: the differences see the analytic curve.
    let (t, p) = min_jerk(a, d, 0.1, 1000.0);
    let k = kinematics(&t, &p, false);
    let o = segment_outcomes(&k, 100..1101);
    assert!((o.movement_time_s - d).abs() < 1e-12);
    // Peak speed 1.875 A/T at T/2 (central differences of a quintic: error O(h²) ≈ 1e-4).
    assert!((o.peak_speed_m_s - 1.875 * a / d).abs() < 1e-3, "{}", o.peak_speed_m_s);
    assert!((o.time_to_peak_pct - 50.0).abs() < 1e-9, "{}", o.time_to_peak_pct);
    // Mean speed A/T, path length A, ROM (A, 0, 0).
    assert!((o.mean_speed_m_s - a / d).abs() < 1e-3, "{}", o.mean_speed_m_s);
    assert!((o.path_length_m - a).abs() < 1e-9);
    assert_eq!(o.rom_m[1], 0.0);
    assert!((o.rom_m[0] - a).abs() < 1e-12);
    assert_eq!(o.movement_units, 1.0);
    // LDLJ = −ln(720 / 1.875²) = −ln 204.8 (ldlj.rs); the jerk jumps at both ends, which
    // the sampled differences smear over a few ms.
    let want = -(204.8f64).ln();
    assert!((o.ldlj - want).abs() < 0.01, "{} vs {want}", o.ldlj);
    // Independent of amplitude and duration.
    let (t2, p2) = min_jerk(0.1, 2.0, 0.1, 1000.0);
    let o2 = segment_outcomes(&kinematics(&t2, &p2, false), 100..2101);
    assert!((o2.ldlj - want).abs() < 0.01, "{}", o2.ldlj);
}

#[test]
fn the_low_pass_keeps_a_reach_within_a_percent() {
    // A 1 s reach has no energy near 6 Hz: filtered and cut from a padded task, the outcomes
    // stay those of the analytic profile.
    let (t, p) = min_jerk(0.3, 1.0, 0.5, 100.0);
    let k = kinematics(&t, &p, true);
    assert!(k.filtered);
    let o = segment_outcomes(&k, 50..151);
    assert!((o.peak_speed_m_s / 0.5625 - 1.0).abs() < 0.01, "{}", o.peak_speed_m_s);
    assert!((o.path_length_m / 0.3 - 1.0).abs() < 0.01, "{}", o.path_length_m);
    // The 6 Hz filter rounds off the jerk's jumps at both ends: LDLJ rises by ≈ 0.17 (3 %).
    assert!((o.ldlj + (204.8f64).ln()).abs() < 0.25, "{}", o.ldlj);
    assert!(o.ldlj > -(204.8f64).ln(), "the filter can only remove jerk: {}", o.ldlj);
}

// SPARC values of NumPy 2.4.6 following Balasubramanian et al. 2015 eqs. (5)–(6) (fft
// length 2^(ceil(log2 N) + 4), |FFT| normalised by its maximum, bins f ≤ 10 Hz, first to
// last bin ≥ 0.05, arc length with the frequency axis normalised by the selected span),
// written from the paper for this test and run once (2026-12-22); its output:
//   minimum jerk, A = 0.3 m, T = 1 s, 101 samples at 100 Hz:  -1.4058293244214655
//   Gaussian, σ = 0.2 s, centre 1 s, 201 samples at 100 Hz:     -1.4133304874716963
//   two Gaussians σ = 0.12 s at 0.6 s and 0.8× at 1.3 s, 201 samples: -2.495724982154635
#[test]
fn sparc_matches_an_independent_implementation() {
    let fs = 100.0;
    let v: Vec<f64> = (0..=100)
        .map(|i| {
            let tau = i as f64 / 100.0;
            0.3 * (30.0 * tau.powi(2) - 60.0 * tau.powi(3) + 30.0 * tau.powi(4))
        })
        .collect();
    assert!((sparc::sparc(&v, fs) - -1.4058293244214655).abs() < 1e-9);
    let g = |c: f64, s: f64, t: f64| (-(t - c).powi(2) / (2.0 * s * s)).exp();
    let tg: Vec<f64> = (0..=200).map(|i| i as f64 / 100.0).collect();
    let one: Vec<f64> = tg.iter().map(|&t| g(1.0, 0.2, t)).collect();
    assert!((sparc::sparc(&one, fs) - -1.4133304874716963).abs() < 1e-9);
    let two: Vec<f64> = tg.iter().map(|&t| g(0.6, 0.12, t) + 0.8 * g(1.3, 0.12, t)).collect();
    assert!((sparc::sparc(&two, fs) - -2.495724982154635).abs() < 1e-9);
    assert!(sparc::sparc(&[], fs).is_nan());
}

#[test]
fn movement_units_count_sub_movements() {
    let t: Vec<f64> = (0..=200).map(|i| i as f64 / 100.0).collect();
    let g = |c: f64, s: f64, t: f64| (-(t - c).powi(2) / (2.0 * s * s)).exp();
    // Two superposed sub-movements, peaks 0.7 s apart, dip far deeper than 20 mm/s: 2 units.
    let two: Vec<f64> = t.iter().map(|&x| 0.5 * g(0.6, 0.12, x) + 0.4 * g(1.3, 0.12, x)).collect();
    assert_eq!(movement_units::movement_units(&t, &two), 2);
    // A 10 mm/s ripple on one bell: 1 unit (below the amplitude limit).
    let ripple: Vec<f64> = t
        .iter()
        .map(|&x| 0.5 * g(1.0, 0.3, x) + 0.005 * (2.0 * std::f64::consts::PI * 3.0 * x).sin())
        .collect();
    assert_eq!(movement_units::movement_units(&t, &ripple), 1);
    // Two peaks 100 ms apart with a deep dip: the second is within 150 ms, not counted.
    let close: Vec<f64> = t.iter().map(|&x| 0.5 * g(1.0, 0.02, x) + 0.5 * g(1.1, 0.02, x)).collect();
    assert_eq!(movement_units::movement_units(&t, &close), 1);
    // The same 200 ms apart: 2.
    let apart: Vec<f64> = t.iter().map(|&x| 0.5 * g(1.0, 0.02, x) + 0.5 * g(1.2, 0.02, x)).collect();
    assert_eq!(movement_units::movement_units(&t, &apart), 2);
}

#[test]
fn segments_span_the_dynamic_phases() {
    let ph = [None, Some(0), Some(1), Some(1), Some(0), Some(2), Some(3), Some(4), Some(4), Some(0)];
    let s = segments(&ph);
    assert_eq!(s[0], (None, 2..9));
    assert_eq!(s[1], (Some(1), 2..4));
    assert_eq!(s[2], (Some(2), 5..6));
    assert_eq!(s[4], (Some(4), 7..9));
    assert_eq!(segments(&[None, None])[0], (None, 0..2));
    assert_eq!(segments(&[Some(0), Some(1)])[3], (Some(3), 0..0));
}

#[test]
fn bland_altman_of_known_differences() {
    // Differences 1, 2, 3: bias 2, SD 1, limits 2 ± 1.96.
    let (b, sd, lo, hi) = agreement::bland_altman(&[(0.0, 1.0), (1.0, 3.0), (2.0, 5.0)]);
    assert_eq!((b, sd), (Some(2.0), Some(1.0)));
    assert!((lo.unwrap() - 0.04).abs() < 1e-12 && (hi.unwrap() - 3.96).abs() < 1e-12);
    assert_eq!(agreement::bland_altman(&[(0.0, 1.0)]).1, None);
}

#[test]
fn rows_serialise_non_finite_as_null_and_flatten_in_csv() {
    let mut o = Outcomes::NAN;
    o.movement_time_s = 1.5;
    o.rom_m = [0.1, f64::NAN, 0.2];
    let r = o.row("R", 2, Some(3), "ZUPT", "pos_zupt");
    let j = serde_json::to_string(&r).unwrap();
    assert_eq!(
        j,
        r#"{"recording":"R","task":2,"phase":3,"source":"ZUPT","field":"pos_zupt","movement_time_s":1.5,"peak_speed_m_s":null,"mean_speed_m_s":null,"time_to_peak_pct":null,"movement_units":null,"sparc":null,"ldlj":null,"path_length_m":null,"rom_m":[0.1,null,0.2]}"#
    );
    assert_eq!(r.csv(), "R,2,3,ZUPT,pos_zupt,1.5,,,,,,,,0.1,,0.2");
    assert_eq!(OutcomeRow::CSV_HEADER.split(',').count(), r.csv().split(',').count());
}

#[test]
fn static_gaps_are_filled_linearly_and_moving_ones_are_not() {
    let t = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5];
    let ph = [Some(1), Some(0), Some(0), Some(0), Some(2), Some(2)];
    let mut p = [Some([0.0; 3]), Some([1.0, 0.0, 0.0]), None, None, Some([4.0, 0.0, 0.0]), None];
    assert_eq!(stream::fill_static_gaps(&t, &ph, &mut p), 2);
    // On the line from 1 m at 0.1 s to 4 m at 0.4 s.
    assert!((p[2].unwrap()[0] - 2.0).abs() < 1e-12 && (p[3].unwrap()[0] - 3.0).abs() < 1e-12);
    assert_eq!(p[5], None, "a trailing gap stays null");
    let mut q = [Some([0.0; 3]), None, Some([1.0, 0.0, 0.0])];
    assert_eq!(stream::fill_static_gaps(&t[..3], &[Some(1), Some(1), Some(1)], &mut q), 0);
    assert_eq!(q[1], None, "a gap inside a phase stays null");
}
