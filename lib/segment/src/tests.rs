use super::*;

/// A synthetic recording at 100 Hz: `bumps` of half-sine angular velocity about z
/// (start s, duration s, peak rad/s) on a static background.
pub(crate) fn bumps(n: usize, bumps: &[(f64, f64, f64)]) -> (Vec<f64>, Vec<[f64; 3]>) {
    let t: Vec<f64> = (0..n).map(|i| i as f64 / 100.0).collect();
    let g = t
        .iter()
        .map(|&ti| {
            let w: f64 = bumps
                .iter()
                .filter(|b| ti >= b.0 && ti <= b.0 + b.1)
                .map(|b| b.2 * (std::f64::consts::PI * (ti - b.0) / b.1).sin())
                .sum();
            [0.0, 0.0, w]
        })
        .collect();
    (t, g)
}

#[test]
fn two_tasks_of_four_phases_with_one_spurious_movement() {
    // Two tasks 20 s apart; each has four 1.5 s phases (peak 2 rad/s) every 3 s; the
    // second task has a small extra movement (1 rad/s, 0.5 s) in the middle of the rest
    // after its phase 2. The extra one is short (0.5 s against a median ≈ 1.5 s) but
    // merging it with either neighbour is too long, so it survives post-processing;
    // the event correction must drop it.
    let mut b = Vec::new();
    for task in 0..2 {
        let t0 = 1.0 + 20.0 * task as f64;
        for j in 0..4 {
            b.push((t0 + 3.0 * j as f64, 1.5, 2.0));
        }
    }
    b.push((26.0, 0.5, 1.0));
    let (t, g) = bumps(4000, &b);
    let p = Params { tasks: Some(2), ..Params::default() };
    let seg = segment(&t, &g, &p).unwrap();
    assert_eq!(seg.post.intervals.len(), 9);
    let tasks = seg.tasks.as_ref().unwrap();
    assert_eq!(tasks.len(), 2);
    assert_eq!(tasks[0].movements.len(), 4);
    assert_eq!(tasks[1].movements.len(), 5);
    // The extra movement is the 7th of the recording (index 6): dropped.
    assert_eq!(tasks[1].phases, vec![4, 5, 7, 8]);
    // Onsets of the kept phases of task 2 lie within 0.3 s of the true 21, 24, 27, 30 s.
    let ons: Vec<f64> = tasks[1].phases.iter().map(|&i| t[seg.post.intervals[i].on]).collect();
    for (o, want) in ons.iter().zip([21.0, 24.0, 27.0, 30.0]) {
        assert!((o - want).abs() < 0.3, "{ons:?}");
    }
    let labels = seg.labels();
    // Labels made block by block (as the tool writes them) are the same.
    for block in [1, 7, 325, 1000, 5000] {
        let mut joined = Vec::new();
        for lo in (0..labels.len()).step_by(block) {
            joined.extend(seg.labels_in(lo, lo + block));
        }
        assert_eq!(joined, labels, "block {block}");
    }
    // Between the tasks (16 s): no task.
    assert_eq!(labels[1600], Label::default());
    // Inside phase 2 of task 1 (4.75 s).
    assert_eq!(labels[475], Label { movement: Some(2), task: Some(1), phase: Some(2) });
    // In the rest between phases 1 and 2 of task 1 (3.25 s): static, phase 0.
    assert_eq!(labels[325], Label { movement: None, task: Some(1), phase: Some(0) });
    // The dropped movement keeps its movement index but is phase 0 of task 2.
    assert_eq!(labels[2625], Label { movement: Some(7), task: Some(2), phase: Some(0) });
}

#[test]
fn one_task_with_long_holds_keeps_its_short_first_phase_and_rest_edges_find_the_starts() {
    // One task (K = 1): a short low phase 1 (0.6 s, 0.5 rad/s) and three 1.5 s phases of
    // 2 rad/s, 4 s of rest between phases (thesis §3.2.1), 8 s before and after. The old
    // exclusion rule (median of no gaps = 0) dropped phase 1 as a "burst that is not a
    // task"; with K = 1 nothing is excluded.
    let starts = [8.0, 12.6, 18.1, 23.6];
    let b: Vec<(f64, f64, f64)> =
        starts.iter().enumerate().map(|(j, &s)| if j == 0 { (s, 0.6, 0.5) } else { (s, 1.5, 2.0) }).collect();
    let (t, mut g) = bumps(3300, &b);
    // A rest floor: a constant 1e-3 rad/s about x (a residual bias; Ω at rest = 1e-3).
    g.iter_mut().for_each(|v| v[0] = 1e-3);
    let p = Params { tasks: Some(1), ..Params::default() };
    let seg = segment(&t, &g, &p).unwrap();
    assert!(seg.excluded.is_none());
    assert_eq!(seg.tasks.as_ref().unwrap()[0].phases.len(), 4);
    // Rest edges at 1.3 × the floor (1.3e-3) on Ω at 6 Hz: each onset is where the
    // filtered bump exceeds 3e-4 rad/s over the floor, i.e. within the filter's spread
    // (a zero-phase 6 Hz Butterworth: ≈ ±0.1 s) of the true start, and before the
    // published onset (where the half sine reaches 11 % of 2 rad/s: t0 + T/π · asin(0.11 · 2 / A),
    // 0.14 s after t0 for phase 1 and 0.05 s for the others).
    let e = Params {
        edges: Some(edges::Edges { factor: 1.3, cutoff_hz: 6.0, bias: None }),
        postprocess: false,
        ..p.clone()
    };
    let se = segment(&t, &g, &e).unwrap();
    let ph = &se.tasks.as_ref().unwrap()[0].phases;
    assert_eq!(ph.len(), 4);
    for (j, (&k, &s0)) in ph.iter().zip(&starts).enumerate() {
        let m = se.post.intervals[k];
        let (on, off) = (t[m.on], t[m.off]);
        let dur = b[j].1;
        assert!((on - s0).abs() <= 0.1, "phase {} onset {on} vs {s0}", j + 1);
        assert!((off - (s0 + dur)).abs() <= 0.1, "phase {} offset {off} vs {}", j + 1, s0 + dur);
        let published = std::f64::consts::FRAC_1_PI * dur * (0.22 / b[j].2).asin();
        assert!(
            on < s0 + published,
            "phase {} onset {on} not before the published {}",
            j + 1,
            s0 + published
        );
    }
    // No movement in the rests: exactly the four.
    assert_eq!(se.post.intervals.len(), 4);
}
