//! Event correction (thesis §3.3.1): a drinking task has four dynamic phases; a task in
//! which more than four movements were found keeps the subset of four that is closest to
//! the subject's typical task, taken from the tasks in which exactly four were found.
//!
//! Features of a phase j: duration d_j = t_off − t_on (s), height h_j = peak Ω over the
//! movement (rad/s; the thesis says "height" without defining it: we take the peak of the
//! same signal DynAMoS thresholds), and the gaps g_j = t_on(j+1) − t_off(j) between
//! consecutive phases (s). With r the means over the reference tasks, a candidate subset
//! costs
//!   C = Σ_{f ∈ {d, h, g}} RMS_j(f_j − r_{f,j}) / mean_j(r_{f,j})
//! (the summed RMS distance of the thesis, each term divided by the mean of its
//! reference so that seconds and rad/s add up without one unit outweighing the other).
//! All C(n, 4) subsets in time order are tried; the smallest cost wins (the earlier
//! subset in lexicographic order on a tie). Tasks with fewer than four phases are left as
//! they are (reported, never padded).

use serde::Serialize;

/// Features of one candidate phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PhaseFeat {
    pub on_s: f64,
    pub off_s: f64,
    pub height: f64,
}

impl PhaseFeat {
    pub fn dur(&self) -> f64 {
        self.off_s - self.on_s
    }
}

/// Mean features of the tasks that had exactly four phases.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reference {
    pub tasks: usize,
    pub duration_s: [f64; 4],
    pub height: [f64; 4],
    pub gap_s: [f64; 3],
}

/// Largest number of candidates searched exhaustively; above it only the `MAX_CANDIDATES`
/// highest movements (kept in time order) are candidates (C(30, 4) = 27 405 subsets).
pub const MAX_CANDIDATES: usize = 30;

/// The reference from every task with exactly four phases; `None` when there is none.
pub fn reference<'a>(tasks: impl IntoIterator<Item = &'a [PhaseFeat]>) -> Option<Reference> {
    let mut r = Reference { tasks: 0, duration_s: [0.0; 4], height: [0.0; 4], gap_s: [0.0; 3] };
    for t in tasks.into_iter().filter(|t| t.len() == 4) {
        r.tasks += 1;
        for j in 0..4 {
            r.duration_s[j] += t[j].dur();
            r.height[j] += t[j].height;
            if j < 3 {
                r.gap_s[j] += t[j + 1].on_s - t[j].off_s;
            }
        }
    }
    if r.tasks == 0 {
        return None;
    }
    let n = r.tasks as f64;
    r.duration_s.iter_mut().chain(r.height.iter_mut()).chain(r.gap_s.iter_mut()).for_each(|v| *v /= n);
    Some(r)
}

fn rel_rms(x: &[f64], r: &[f64]) -> f64 {
    let n = x.len() as f64;
    let rms = (x.iter().zip(r).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / n).sqrt();
    let scale = r.iter().map(|v| v.abs()).sum::<f64>() / n;
    if scale > 0.0 { rms / scale } else { rms }
}

/// Which phase (1–4) three phases found in time order most likely miss: the one whose
/// removal from the reference leaves durations and heights closest to the three's (the
/// d and h terms of [`cost`]; the gaps are left out, a missed phase changes them). Used by
/// the hold search (`--phase4-search`), which only looks after a third phase when the
/// missing one is the fourth.
pub fn missing_phase(p: [&PhaseFeat; 3], r: &Reference) -> usize {
    let d = p.map(|f| f.dur());
    let h = p.map(|f| f.height);
    let mut best = (f64::INFINITY, 4);
    for miss in 0..4 {
        let keep: Vec<usize> = (0..4).filter(|&j| j != miss).collect();
        let rd: Vec<f64> = keep.iter().map(|&j| r.duration_s[j]).collect();
        let rh: Vec<f64> = keep.iter().map(|&j| r.height[j]).collect();
        let c = rel_rms(&d, &rd) + rel_rms(&h, &rh);
        // Ties keep the later (phase 4, the one measured to go missing).
        if c <= best.0 {
            best = (c, miss + 1);
        }
    }
    best.1
}

/// Cost of four phases (in time order) against the reference.
pub fn cost(p: [&PhaseFeat; 4], r: &Reference) -> f64 {
    let d = p.map(|f| f.dur());
    let h = p.map(|f| f.height);
    let g = [p[1].on_s - p[0].off_s, p[2].on_s - p[1].off_s, p[3].on_s - p[2].off_s];
    rel_rms(&d, &r.duration_s) + rel_rms(&h, &r.height) + rel_rms(&g, &r.gap_s)
}

/// The four candidates to keep (indices into `c`, increasing) and their cost. Without a
/// reference the four longest movements are kept (cost `None`). `c` must have > 4 entries.
pub fn choose_four(c: &[PhaseFeat], r: Option<&Reference>) -> ([usize; 4], Option<f64>) {
    let Some(r) = r else {
        let mut idx: Vec<usize> = (0..c.len()).collect();
        idx.sort_by(|&a, &b| c[b].dur().total_cmp(&c[a].dur()).then(a.cmp(&b)));
        let mut k = [idx[0], idx[1], idx[2], idx[3]];
        k.sort_unstable();
        return (k, None);
    };
    let mut pool: Vec<usize> = (0..c.len()).collect();
    if pool.len() > MAX_CANDIDATES {
        pool.sort_by(|&a, &b| c[b].height.total_cmp(&c[a].height).then(a.cmp(&b)));
        pool.truncate(MAX_CANDIDATES);
        pool.sort_unstable();
    }
    let n = pool.len();
    let mut best = ([pool[0], pool[1], pool[2], pool[3]], f64::INFINITY);
    for a in 0..n {
        for b in a + 1..n {
            for cc in b + 1..n {
                for d in cc + 1..n {
                    let k = [pool[a], pool[b], pool[cc], pool[d]];
                    let v = cost(k.map(|i| &c[i]), r);
                    if v < best.1 {
                        best = (k, v);
                    }
                }
            }
        }
    }
    (best.0, Some(best.1))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f(on_s: f64, off_s: f64, height: f64) -> PhaseFeat {
        PhaseFeat { on_s, off_s, height }
    }

    fn unit_reference() -> Reference {
        Reference { tasks: 1, duration_s: [1.0; 4], height: [2.0; 4], gap_s: [1.0; 3] }
    }

    #[test]
    fn reference_is_the_mean_of_four_phase_tasks() {
        // Two tasks with four phases (durations 1 and 2 s, heights 2 and 4, gaps 1 and 3 s),
        // one with three that is ignored → means 1.5 s, 3 rad/s, 2 s.
        let a = [f(0.0, 1.0, 2.0), f(2.0, 3.0, 2.0), f(4.0, 5.0, 2.0), f(6.0, 7.0, 2.0)];
        let b = [f(0.0, 2.0, 4.0), f(5.0, 7.0, 4.0), f(10.0, 12.0, 4.0), f(15.0, 17.0, 4.0)];
        let c = [f(0.0, 9.0, 9.0), f(10.0, 19.0, 9.0), f(20.0, 29.0, 9.0)];
        let r = reference([&a[..], &b[..], &c[..]]).unwrap();
        assert_eq!(r, Reference { tasks: 2, duration_s: [1.5; 4], height: [3.0; 4], gap_s: [2.0; 3] });
        assert_eq!(reference([&c[..]]), None);
    }

    #[test]
    fn cost_by_hand() {
        // A B X C against durations 1, heights 2, gaps 1:
        // d = 1, 1, 0.2, 1 → diffs 0, 0, −0.8, 0 → RMS = √(0.64/4) = 0.4, / 1 = 0.4
        // h = 2, 2, 0.5, 2 → diffs 0, 0, −1.5, 0 → RMS = √(2.25/4) = 0.75, / 2 = 0.375
        // g = 1, 0.2, 0.6 → diffs 0, −0.8, −0.4 → RMS = √(0.8/3) = 0.516398, / 1
        // total 1.291398.
        let (a, b, x, c) = (f(0.0, 1.0, 2.0), f(2.0, 3.0, 2.0), f(3.2, 3.4, 0.5), f(4.0, 5.0, 2.0));
        let v = cost([&a, &b, &x, &c], &unit_reference());
        assert!((v - (0.4 + 0.375 + (0.8f64 / 3.0).sqrt())).abs() < 1e-12, "{v}");
    }

    #[test]
    fn drops_the_spurious_movement() {
        // A B X C D: A B C D matches the reference exactly (cost 0), so X is dropped.
        let c = [f(0.0, 1.0, 2.0), f(2.0, 3.0, 2.0), f(3.2, 3.4, 0.5), f(4.0, 5.0, 2.0), f(6.0, 7.0, 2.0)];
        let (k, v) = choose_four(&c, Some(&unit_reference()));
        assert_eq!(k, [0, 1, 3, 4]);
        assert!(v.unwrap().abs() < 1e-12);
    }

    #[test]
    fn keeps_a_short_true_phase_over_a_long_spurious_one() {
        // Reference: durations 1, 0.5, 1, 1; heights 2, 1, 2, 2; gaps 1, 1, 1.
        // Candidates: A 0–1 (h 2), B 2–2.5 (h 1), C 3.5–4.5 (h 2), D 5.5–6.5 (h 2),
        // Y 7.5–8.5 (h 0.3). Dropping the shortest (B) gives A C D Y; the cost of A B C D
        // is 0, so B is kept and Y dropped. Without a reference, the longest four (A C D Y)
        // are kept.
        let r = Reference {
            tasks: 3,
            duration_s: [1.0, 0.5, 1.0, 1.0],
            height: [2.0, 1.0, 2.0, 2.0],
            gap_s: [1.0; 3],
        };
        let c = [f(0.0, 1.0, 2.0), f(2.0, 2.5, 1.0), f(3.5, 4.5, 2.0), f(5.5, 6.5, 2.0), f(7.5, 8.5, 0.3)];
        assert_eq!(choose_four(&c, Some(&r)).0, [0, 1, 2, 3]);
        assert_eq!(choose_four(&c, None), ([0, 2, 3, 4], None));
    }
}
