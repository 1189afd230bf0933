use super::*;

/// Minimum-jerk angle θ(τ) = Θ (10τ³ − 15τ⁴ + 6τ⁵), τ = (t − t0)/T: angular velocity
/// ω(t) = Θ/T · 30 τ² (1 − τ)², exactly 0 outside [t0, t0 + T] (the true onset and offset).
fn min_jerk_rate(t: f64, t0: f64, dur: f64, theta: f64) -> f64 {
    let u = (t - t0) / dur;
    if (0.0..=1.0).contains(&u) { theta / dur * 30.0 * u * u * (1.0 - u) * (1.0 - u) } else { 0.0 }
}

/// The first τ in (0, ½) where Θ/T · 30 τ² (1 − τ)² reaches `w` (bisection on the closed
/// form: increasing on [0, ½]), in s after the onset.
fn reach(w: f64, dur: f64, theta: f64) -> f64 {
    let (mut a, mut b) = (0.0, 0.5);
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        if theta / dur * 30.0 * m * m * (1.0 - m) * (1.0 - m) < w { a = m } else { b = m }
    }
    0.5 * (a + b) * dur
}

#[test]
fn rest_bias_finds_the_minimum_jerk_onset_that_the_biased_norm_finds_late() {
    // 100 Hz, 40 s: three minimum-jerk rotations (Θ = 0.5 rad, T = 2 s, about z) at 10, 18
    // and 26 s on a residual gyroscope bias b = (0.014, −0.001, 0) rad/s ⟂ z (the
    // bluebuddy preset's order of turn-on bias) plus a deterministic uniform noise of
    // ±5e-4 rad/s per axis (≈ the LSM9DS1's at 100 Hz).
    let fs = 100.0;
    let (dur, theta) = (2.0, 0.5);
    let starts = [10.0, 18.0, 26.0];
    let b = [0.014, -0.001, 0.0];
    let mut seed = 12345u64;
    let mut noise = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1e-3
    };
    let t: Vec<f64> = (0..4000).map(|i| i as f64 / fs).collect();
    let g: Vec<[f64; 3]> = t
        .iter()
        .map(|&ti| {
            let w: f64 = starts.iter().map(|&s| min_jerk_rate(ti, s, dur, theta)).sum();
            [b[0] + noise(), b[1] + noise(), b[2] + w + noise()]
        })
        .collect();
    let base = Params {
        threshold: Threshold::Fixed { factor: 0.06 },
        postprocess: false,
        edges: Some(edges::Edges { factor: 1.3, cutoff_hz: 6.0, bias: None }),
        ..Params::default()
    };
    let old = segment(&t, &g, &base).unwrap();
    let new = segment(
        &t,
        &g,
        &Params {
            edges: Some(edges::Edges { factor: 2.0, cutoff_hz: 6.0, bias: Some(edges::RestBias::default()) }),
            ..base.clone()
        },
    )
    .unwrap();
    assert_eq!(old.post.intervals.len(), 3);
    assert_eq!(new.post.intervals.len(), 3);
    // The old rule: at rest ‖ω_f‖ = ‖b‖ (its floor), and with ω ⟂ b the level 1.3 ‖b‖ is
    // reached when ω = ‖b‖ √(1.3² − 1): `late` after the onset (≈ 79 ms), likewise
    // before the offset (the profile is symmetric).
    let nb = (b[0] * b[0] + b[1] * b[1]).sqrt();
    let late = reach(nb * (1.3f64 * 1.3 - 1.0).sqrt(), dur, theta);
    assert!(late > 0.07, "{late}");
    for ((o, n), &s) in old.post.intervals.iter().zip(&new.post.intervals).zip(&starts) {
        let (o_on, o_off) = (t[o.on] - s, t[o.off] - (s + dur));
        let (n_on, n_off) = (t[n.on] - s, t[n.off] - (s + dur));
        // Old: late by the closed form within 25 ms (the 6 Hz filter and a sample).
        assert!((o_on - late).abs() < 0.025, "old onset {o_on} s after the true, predicted {late}");
        assert!((o_off + late).abs() < 0.025, "old offset {o_off} s, predicted {}", -late);
        // New: the floor is the noise (≈ 4e-4 rad/s), the level 2× it: within 35 ms.
        assert!(n_on.abs() < 0.035 && n_off.abs() < 0.035, "new onset {n_on} s, offset {n_off} s");
        assert!(n_on < o_on - 0.03 && n_off > o_off + 0.03);
    }
    // The same numbers through the tool's spilled path: see `tool::spill_tests`.
}

#[test]
fn a_slow_stretch_inside_a_movement_is_not_taken_for_a_rest() {
    // One phase made of two minimum-jerk strokes (1 s, Θ = 0.5 rad) joined by 1.6 s of
    // slow rotation at 0.02 rad/s (below the threshold: a gap between two detected runs
    // long enough for a bias window), then a 4 s hold and a second phase. The window in the
    // slow stretch measures b + 0.02 ẑ, against which the slow stretch looks static: without
    // the check against the recording's bias the phase was cut in two there (three
    // movements; on a real session such a window faced a true rest and the walk ran to the
    // end of the recording). With it: two movements, each within 0.1 s of its true bounds
    // (the 6 Hz filter spreads these steep 1 s strokes by ≈ 70 ms; noise ±5e-4 rad/s).
    let fs = 100.0;
    let b = [0.014, -0.001, 0.0];
    let mut seed = 777u64;
    let mut noise = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1e-3
    };
    let t: Vec<f64> = (0..2600).map(|i| i as f64 / fs).collect();
    let g: Vec<[f64; 3]> = t
        .iter()
        .map(|&ti| {
            let slow = if (6.0..7.6).contains(&ti) { 0.02 } else { 0.0 };
            let w = min_jerk_rate(ti, 5.0, 1.0, 0.5)
                + slow
                + min_jerk_rate(ti, 7.6, 1.0, 0.5)
                + min_jerk_rate(ti, 12.6, 1.0, 0.5);
            [b[0] + noise(), b[1] + noise(), b[2] + w + noise()]
        })
        .collect();
    let p = Params {
        threshold: Threshold::Fixed { factor: 0.06 },
        postprocess: false,
        edges: Some(edges::Edges { factor: 2.0, cutoff_hz: 6.0, bias: Some(edges::RestBias::default()) }),
        ..Params::default()
    };
    let seg = segment(&t, &g, &p).unwrap();
    let got: Vec<(f64, f64)> = seg.post.intervals.iter().map(|m| (t[m.on], t[m.off])).collect();
    assert_eq!(got.len(), 2, "{got:?}");
    for (&(on, off), (a, z)) in got.iter().zip([(5.0, 8.6), (12.6, 13.6)]) {
        assert!((on - a).abs() < 0.1 && (off - z).abs() < 0.1, "{got:?}");
    }
}
