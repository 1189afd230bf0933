//! L-BFGS minimiser (argmin 0.11, `Vec<f64>` backend) of the same cost, for L1 terms and
//! as an independent check of the exact solver.
//!
//! - Constraints are eliminated by substitution, so the problem is unconstrained:
//!   `closed` optimises p[0..n−1] and sets p[n−1] = p[0]; `pinned` optimises p[1..n−1]
//!   with p[0] = p[n−1] = 0.
//! - L1 terms are smoothed with the pseudo-Huber function `ρ_ε(r) = √(r² + ε²) − ε`, which
//!   is within ε of |r| everywhere and differentiable; ε of a term is `eps_rel` (default
//!   10⁻³) times the RMS of that term's residual at the starting point (floor 10⁻¹² × its
//!   scale), so it is scaled to the problem's units.
//! - The gradient is analytic: `∂/∂p Σ w h ρ(a_k·p − c_k) = Σ w h ρ'(r_k) a_k`.
//! - Starting point: the ZUPT trajectory (as the thesis's fmincon). Stopping: gradient norm
//!   below `tol_grad_rel` × its starting value, or a cost change below 10⁻¹⁴ × the starting
//!   cost, or the hard cap `max_iters`.

use argmin::core::{CostFunction, Error as ArgminError, Executor, Gradient, State};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;

use super::costs::{Ends, Norm, Problem, Target};
use imutraj_core::error::{Error, Result};

/// L-BFGS settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Hard cap on iterations per axis.
    pub max_iters: u64,
    /// Number of correction pairs kept.
    pub memory: usize,
    /// Pseudo-Huber ε of an L1 term relative to the RMS of its starting residual.
    pub eps_rel: f64,
    /// Stop when ‖∇‖ falls below this fraction of its starting value.
    pub tol_grad_rel: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options { max_iters: 20_000, memory: 10, eps_rel: 1e-3, tol_grad_rel: 1e-9 }
    }
}

/// What one axis's run did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stats {
    pub iters: u64,
    pub converged: bool,
}

/// The smoothed cost of one axis as a function of the free variables.
pub struct AxisCost<'a> {
    pb: &'a Problem,
    ends: Ends,
    targets: Vec<Option<&'a [f64]>>,
    eps: Vec<f64>,
}

impl<'a> AxisCost<'a> {
    /// `eps` is computed from the residuals at `init` (full trajectory).
    pub fn new(
        pb: &'a Problem,
        ends: Ends,
        reference: &'a [f64],
        zupt: &'a [f64],
        init: &[f64],
        eps_rel: f64,
    ) -> Self {
        let targets: Vec<Option<&[f64]>> = pb
            .terms
            .iter()
            .map(|(t, _)| match t.kind.target() {
                Target::Reference => Some(reference),
                Target::Zupt => Some(zupt),
                Target::None => None,
            })
            .collect();
        let mut me = AxisCost { pb, ends, targets, eps: vec![0.0; pb.terms.len()] };
        let mut r = Vec::new();
        for (k, (t, rows)) in pb.terms.iter().enumerate() {
            if t.norm == Norm::L1 {
                me.residuals(k, init, &mut r);
                let rms = (r.iter().map(|x| x * x).sum::<f64>() / r.len().max(1) as f64).sqrt();
                let scale = rows.val.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                me.eps[k] = (eps_rel * rms).max(1e-12 * scale.max(1.0));
            }
        }
        me
    }

    fn residuals(&self, k: usize, p: &[f64], out: &mut Vec<f64>) {
        let rows = &self.pb.terms[k].1;
        match self.targets[k] {
            None => rows.apply(p, out),
            Some(t) => {
                let d: Vec<f64> = p.iter().zip(t).map(|(a, b)| a - b).collect();
                rows.apply(&d, out);
            }
        }
    }

    /// Full trajectory from the free variables.
    pub fn expand(&self, q: &[f64]) -> Vec<f64> {
        expand(self.ends, q)
    }
}

/// Full trajectory from the free variables of `ends`.
pub fn expand(ends: Ends, q: &[f64]) -> Vec<f64> {
    {
        match ends {
            Ends::Free => q.to_vec(),
            Ends::Closed => {
                let mut p = q.to_vec();
                p.push(q.first().copied().unwrap_or(0.0));
                p
            }
            Ends::Pinned => {
                let mut p = Vec::with_capacity(q.len() + 2);
                p.push(0.0);
                p.extend_from_slice(q);
                p.push(0.0);
                p
            }
        }
    }
}

impl AxisCost<'_> {
    /// Free variables from a full trajectory.
    pub fn reduce(&self, p: &[f64]) -> Vec<f64> {
        let n = p.len();
        match self.ends {
            Ends::Free => p.to_vec(),
            Ends::Closed => p[..n - 1].to_vec(),
            Ends::Pinned => p[1..n - 1].to_vec(),
        }
    }

    /// Chain rule of `expand`.
    fn reduce_grad(&self, g: &[f64]) -> Vec<f64> {
        let n = g.len();
        match self.ends {
            Ends::Free => g.to_vec(),
            Ends::Closed => {
                let mut q = g[..n - 1].to_vec();
                q[0] += g[n - 1];
                q
            }
            Ends::Pinned => g[1..n - 1].to_vec(),
        }
    }

    /// Smoothed cost and its gradient with respect to the full trajectory.
    pub fn eval_full(&self, p: &[f64], want_grad: bool) -> (f64, Vec<f64>) {
        let mut g = if want_grad { vec![0.0; p.len()] } else { Vec::new() };
        let mut f = 0.0;
        let mut r = Vec::new();
        for (k, (t, rows)) in self.pb.terms.iter().enumerate() {
            self.residuals(k, p, &mut r);
            for (row, &rk) in r.iter().enumerate() {
                let s = t.weight * rows.wt[row];
                let (val, d) = match t.norm {
                    Norm::L2 => (rk * rk, 2.0 * rk),
                    Norm::L1 => {
                        let e = self.eps[k];
                        let q = (rk * rk + e * e).sqrt();
                        (q - e, rk / q)
                    }
                };
                f += s * val;
                if want_grad {
                    let (ix, v) = rows.row(row);
                    for (&i, &c) in ix.iter().zip(v) {
                        g[i] += s * d * c;
                    }
                }
            }
        }
        (f, g)
    }
}

impl CostFunction for AxisCost<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, q: &Vec<f64>) -> std::result::Result<f64, ArgminError> {
        Ok(self.eval_full(&self.expand(q), false).0)
    }
}

impl Gradient for AxisCost<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, q: &Vec<f64>) -> std::result::Result<Vec<f64>, ArgminError> {
        Ok(self.reduce_grad(&self.eval_full(&self.expand(q), true).1))
    }
}

/// Minimise every axis (its own problem, e.g. with per-axis weights) from `init` (the ZUPT
/// trajectory). `ends` must be the constraint the problems were built with.
pub fn solve(
    pbs: [&Problem; 3],
    ends: Ends,
    targets: [(&[f64], &[f64]); 3],
    init: [&[f64]; 3],
    opt: &Options,
) -> Result<([Vec<f64>; 3], [Stats; 3])> {
    let mut out: [Vec<f64>; 3] = Default::default();
    let mut stats = [Stats::default(); 3];
    for a in 0..3 {
        let pb = pbs[a];
        if pb.n < 3 {
            return Err(Error::data("a task needs at least 3 samples"));
        }
        let (reference, zupt) = targets[a];
        let cost = AxisCost::new(pb, ends, reference, zupt, init[a], opt.eps_rel);
        let q0 = cost.reduce(init[a]);
        let (f0, g0) = cost.eval_full(&cost.expand(&q0), true);
        let gn = cost.reduce_grad(&g0).iter().map(|x| x * x).sum::<f64>().sqrt();
        if gn == 0.0 {
            out[a] = cost.expand(&q0);
            stats[a] = Stats { iters: 0, converged: true };
            continue;
        }
        let ls = MoreThuenteLineSearch::new();
        let solver = LBFGS::new(ls, opt.memory)
            .with_tolerance_grad(opt.tol_grad_rel * gn)
            .and_then(|s| s.with_tolerance_cost(1e-14 * f0.abs().max(f64::MIN_POSITIVE)))
            .map_err(|e| Error::data(format!("L-BFGS setup: {e}")))?;
        let res = Executor::new(cost, solver)
            .configure(|st| st.param(q0).max_iters(opt.max_iters))
            .run()
            .map_err(|e| Error::data(format!("L-BFGS failed: {e}")))?;
        let st = res.state();
        let iters = st.get_iter();
        let converged =
            matches!(st.get_termination_reason(), Some(argmin::core::TerminationReason::SolverConverged));
        let best = st.get_best_param().cloned().unwrap_or_default();
        out[a] = expand(ends, &best);
        stats[a] = Stats { iters, converged };
    }
    Ok((out, stats))
}

#[cfg(test)]
mod tests {
    use super::super::costs::{Kind, Term};
    use super::super::reference::Phases;
    use super::*;

    fn problem(norm: Norm, ends: Ends) -> (Problem, Vec<f64>, Vec<f64>) {
        let n = 60;
        let ph = Phases { on: [0, 12, 30, 44], off: [8, 24, 39, 59] };
        let terms: Vec<Term> = [
            (Kind::CoupledSymmetry, 2.0),
            (Kind::Symmetry, 0.3),
            (Kind::Smoothness, 1e-4),
            (Kind::Jerk, 1e-7),
            (Kind::Energy, 1e-2),
            (Kind::Reference, 1.0),
            (Kind::Zupt, 0.5),
            (Kind::ZuptVelocity, 0.05),
        ]
        .iter()
        .map(|&(kind, weight)| Term { kind, weight, norm })
        .collect();
        let reference: Vec<f64> = (0..n).map(|i| 0.3 * (i as f64 * 0.1).sin()).collect();
        let zupt: Vec<f64> = (0..n).map(|i| 0.3 * (i as f64 * 0.1).sin() + 0.002 * i as f64).collect();
        (Problem::new(n, 0.05, ph, &terms, ends.constraints(n)), reference, zupt)
    }

    #[test]
    fn analytic_gradient_matches_finite_differences() {
        for norm in [Norm::L2, Norm::L1] {
            for ends in [Ends::Free, Ends::Closed, Ends::Pinned] {
                let (pb, r, z) = problem(norm, ends);
                let c = AxisCost::new(&pb, ends, &r, &z, &z, 1e-3);
                let q: Vec<f64> =
                    c.reduce(&z).iter().enumerate().map(|(i, x)| x + 0.01 * (i as f64).cos()).collect();
                let g = c.gradient(&q).unwrap();
                let step = 1e-6;
                let mut worst = 0.0f64;
                for i in (0..q.len()).step_by(7) {
                    let (mut a, mut b) = (q.clone(), q.clone());
                    a[i] += step;
                    b[i] -= step;
                    let fd = (c.cost(&a).unwrap() - c.cost(&b).unwrap()) / (2.0 * step);
                    worst = worst.max((fd - g[i]).abs() / (g[i].abs().max(1e-3)));
                }
                assert!(worst < 1e-5, "{norm:?} {ends:?}: relative error {worst}");
            }
        }
    }

    #[test]
    fn lbfgs_agrees_with_the_exact_solver_on_the_quadratic_cost() {
        for ends in [Ends::Closed, Ends::Pinned, Ends::Free] {
            let (pb, r, z) = problem(Norm::L2, ends);
            let exact = super::super::exact::solve(&pb, [(&r, &z), (&r, &z), (&r, &z)]).unwrap();
            let (lb, st) = solve(
                [&pb, &pb, &pb],
                ends,
                [(&r, &z), (&r, &z), (&r, &z)],
                [&z, &z, &z],
                &Options::default(),
            )
            .unwrap();
            let fe = pb.cost(&exact[0], &r, &z);
            let fl = pb.cost(&lb[0], &r, &z);
            // Stated tolerance: relative cost difference ≤ 1e-6, and never below the exact
            // optimum by more than rounding.
            assert!(
                (fl - fe) / fe < 1e-6 && fl >= fe * (1.0 - 1e-12),
                "{ends:?}: exact {fe} lbfgs {fl} ({st:?})"
            );
            let dp = lb[0].iter().zip(&exact[0]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(dp < 1e-4, "{ends:?}: max position difference {dp} m");
        }
    }
}
