//! trajopt's solver on tasks from the validation harness: the exact optimum against the
//! truth and L-BFGS, and the stationarity of the model-weighted optimum. They live here, not
//! in imutraj-trajopt, because the harness that builds the tasks is part of the simulator.
use imutraj_trajopt::reference::{Phases, Subject};
use imutraj_trajopt::{Config, Solver, TaskData, exact, problems, solve_task};
use rand::SeedableRng;

use super::trajopt_harness as harness;

/// A synthetic task (harness) with a ZUPT that is NOT de-drifted, as `zupt` writes it.
fn task() -> (TaskData, Subject, Vec<[f64; 3]>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let s = harness::synth_subject(&mut rng, 1);
    let (t, pos, lab) = harness::synth_task(&mut rng, &s, harness::Shape::Curved, 50.0, 0.5);
    let noise = harness::Noise { dedrift: false, ..harness::Noise::typical() };
    let z = harness::synth_zupt(&mut rng, &pos, &lab, 0.02, &noise);
    let phases = Phases::find(&lab).unwrap();
    let n = t.len();
    let h = (t[n - 1] - t[0]) / (n - 1) as f64;
    let est = std::array::from_fn(|a| z.iter().map(|p| p[a]).collect());
    (TaskData { t, phases, h, est }, s, pos)
}

#[test]
fn default_optimum_is_pinned_and_lbfgs_reaches_its_cost() {
    let (d, s, truth) = task();
    let cfg = Config::default();
    let ex = solve_task(&d, &s, &cfg).unwrap();
    let n = d.t.len();
    for a in 0..3 {
        assert!(ex.opt[a][0].abs() < 1e-12 && ex.opt[a][n - 1].abs() < 1e-12);
    }
    // The optimum has a lower cost than the ZUPT and is closer to the truth than the ZUPT.
    assert!(ex.cost_opt < ex.cost_zupt);
    let mae =
        |p: &[Vec<f64>; 3], a: usize| p[a].iter().zip(&truth).map(|(x, q)| (x - q[a]).abs()).sum::<f64>();
    for a in 0..2 {
        assert!(mae(&ex.opt, a) < mae(&d.est, a), "axis {a}");
    }
    // L-BFGS on the same (error-model weighted) cost: never below the exact optimum, and
    // within the stated tolerance of it.
    let lb = solve_task(&d, &s, &Config { solver: Solver::Lbfgs, ..Config::default() }).unwrap();
    let rel = (lb.cost_opt - ex.cost_opt) / ex.cost_opt;
    assert!(rel > -1e-9 && rel < 1e-6, "relative cost excess {rel:e}, iterations {:?}", lb.iters);
}

#[test]
fn model_weighted_optimum_is_stationary() {
    // The per-row factors enter H and b consistently: at the exact solver's optimum the
    // cost (evaluated independently, row by row) is stationary in every free sample —
    // the coordinate step to its minimum, −∂f/∂p_i ÷ ∂²f/∂p_i², is below 1 nm.
    let (d, _, _) = task();
    let cfg = Config::default();
    let (pbs, z) = problems(&d, &cfg);
    let r = vec![0.0; d.t.len()];
    let p = exact::solve_axes([&pbs[0], &pbs[1], &pbs[2]], [(&r, &z[0]), (&r, &z[1]), (&r, &z[2])]).unwrap();
    let n = d.t.len();
    for a in 0..3 {
        let f0 = pbs[a].cost(&p[a], &r, &z[a]);
        // Any interior perturbation raises the cost (pinned ends stay 0).
        for &i in &[1, n / 3, n / 2, n - 2] {
            let mut q = p[a].clone();
            let e = 1e-4;
            q[i] += e;
            let up = pbs[a].cost(&q, &r, &z[a]);
            q[i] -= 2.0 * e;
            let down = pbs[a].cost(&q, &r, &z[a]);
            let grad = (up - down) / (2.0 * e);
            let curv = (up + down - 2.0 * f0) / (e * e);
            assert!(curv > 0.0 && (grad / curv).abs() < 1e-9, "axis {a} i {i}: {grad} {curv}");
        }
    }
}
