//! DynAMoS statistics-based post-processing (Dotti et al., Sensors 2024, 24(18):6119, §2.3;
//! README and `ints_correction` of github Biolab-PoliTO/DynAMoS).
//!
//! Durations are counted in samples as in the reference code (`offset − onset`). With M the
//! median duration, a movement shorter than αM is merged with a neighbour, one longer than
//! βM is split at an interior local minimum of Ω; M, αM and βM are recomputed after every
//! change. The flagged movements are handled in time order, the first one not yet tried
//! under the current thresholds first; a failed attempt is not repeated until something
//! changes. A pass ends when every flagged movement has failed; passes repeat (at most
//! `passes`, 5 in the reference code) until one changes nothing.
//!
//! Merge rules (the README and the code disagree):
//! - [`MergeRule::Readme`] (default): try the neighbour closest in time (gap between the
//!   offset of one and the onset of the other; a tie goes to the preceding one, as in the
//!   code), then the other one; a merge is accepted when αM ≤ merged duration ≤ βM.
//! - [`MergeRule::Code`]: try only the closest neighbour, accept when the merged duration
//!   is strictly below βM (the code's `< th_high`, no lower bound).
//!
//! Split (both rules): the interior local minima of Ω inside the movement (plateaus count
//! once, at their centre, like MATLAB `islocalmin`), lowest first; the split at sample m
//! makes `[on, m]` and `[m, off]` (the README: "the new ending and new starting at the
//! identified minimum"), accepted when both durations `m − on` and `off − m` lie in
//! [αM, βM]. The code's split cuts `[on, m]` and `[m + 2, off]` (a one-sample slip) and
//! compares 1-based positions; we do not copy that.

use serde::Serialize;

use super::series::Series;
use imutraj_core::error::Result;

/// A movement: inclusive sample indices. A split leaves two movements sharing one sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Interval {
    pub on: usize,
    pub off: usize,
}

impl Interval {
    pub fn new(on: usize, off: usize) -> Self {
        Interval { on, off }
    }
    /// Duration in samples (`offset − onset`, as in the reference code).
    pub fn dur(&self) -> usize {
        self.off - self.on
    }
}

/// Which merge rule (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MergeRule {
    Readme,
    Code,
}

impl std::str::FromStr for MergeRule {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "readme" => Ok(MergeRule::Readme),
            "code" => Ok(MergeRule::Code),
            _ => Err(format!("unknown merge rule `{s}` (readme or code)")),
        }
    }
}

/// Parameters of the post-processing.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PostParams {
    /// Lower bound factor α (0 < α < 1), 0.8 in the paper.
    pub alpha: f64,
    /// Upper bound factor β (1 < β < 2), 1.4 in the paper.
    pub beta: f64,
    pub rule: MergeRule,
    /// Most passes (5 in the code); passes stop earlier when one changes nothing.
    pub passes: usize,
}

impl Default for PostParams {
    fn default() -> Self {
        PostParams { alpha: 0.8, beta: 1.4, rule: MergeRule::Readme, passes: 5 }
    }
}

/// One correction, for the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Change {
    Merge { parts: [Interval; 2], into: Interval, median: f64 },
    Split { from: Interval, at: usize, into: [Interval; 2], median: f64 },
}

/// Median of the durations (mean of the two middle values for an even count, as MATLAB).
pub fn median_duration(ints: &[Interval]) -> f64 {
    let mut d: Vec<usize> = ints.iter().map(Interval::dur).collect();
    imutraj_math::median::matlab_counts(&mut d).unwrap_or(0.0)
}

/// Interior local minima of `x` in `on..=off` (a plateau counts once, at its centre).
pub fn local_minima<S: Series + ?Sized>(x: &S, on: usize, off: usize) -> Result<Vec<usize>> {
    let mut out = Vec::new();
    for_each_local_minimum(x, on, off, &mut |i| out.push(i))?;
    Ok(out)
}

/// Call `f` on each interior local minimum of `x` in `on..=off`, in time order, reading `x`
/// one sample at a time (`x` may be on disk; nothing is kept).
fn for_each_local_minimum<S: Series + ?Sized>(
    x: &S,
    on: usize,
    off: usize,
    f: &mut dyn FnMut(usize),
) -> Result<()> {
    if off >= x.len() || off < on + 2 {
        return Ok(());
    }
    let mut i = on + 1;
    let mut before = x.get(on)?;
    while i < off {
        let xi = x.get(i)?;
        if xi < before {
            // Walk over a plateau.
            let mut j = i;
            let mut next = x.get(j + 1)?;
            while j + 1 < off && next == xi {
                j += 1;
                next = x.get(j + 1)?;
            }
            if j < off && next > xi {
                f((i + j) / 2);
            }
            // x[j] == x[i] (the plateau) is the sample before j + 1.
            before = xi;
            i = j + 1;
        } else {
            before = xi;
            i += 1;
        }
    }
    Ok(())
}

/// Result of the post-processing.
#[derive(Debug, Clone)]
pub struct Post {
    pub intervals: Vec<Interval>,
    pub changes: Vec<Change>,
    /// Passes run (the last one changed nothing unless the limit was reached).
    pub passes_run: usize,
}

/// Durations kept sorted so that the median after each change costs O(n) memmove, not a sort.
struct Sorted(Vec<usize>);

impl Sorted {
    fn new(ints: &[Interval]) -> Self {
        let mut d: Vec<usize> = ints.iter().map(Interval::dur).collect();
        d.sort_unstable();
        Sorted(d)
    }
    fn median(&self) -> f64 {
        imutraj_math::median::matlab_sorted_counts(&self.0).unwrap_or(0.0)
    }
    fn remove(&mut self, v: usize) {
        if let Ok(i) = self.0.binary_search(&v) {
            self.0.remove(i);
        }
    }
    fn insert(&mut self, v: usize) {
        let i = self.0.partition_point(|&x| x < v);
        self.0.insert(i, v);
    }
    fn apply(&mut self, c: &Change) {
        match c {
            Change::Merge { parts, into, .. } => {
                parts.iter().for_each(|p| self.remove(p.dur()));
                self.insert(into.dur());
            }
            Change::Split { from, into, .. } => {
                self.remove(from.dur());
                into.iter().for_each(|p| self.insert(p.dur()));
            }
        }
    }
}

/// Run the iterative post-processing on movements sorted in time. Ω is read only inside the
/// movements a split is tried on (`omega` may be on disk).
pub fn postprocess<S: Series + ?Sized>(mut ints: Vec<Interval>, omega: &S, p: &PostParams) -> Result<Post> {
    let mut changes = Vec::new();
    let mut passes_run = 0;
    let mut sorted = Sorted::new(&ints);
    for _ in 0..p.passes {
        passes_run += 1;
        let mut changed = false;
        // A guard against a merge/split cycle; each pass may make this many changes.
        let cap = 8 * ints.len() + 64;
        let mut steps = 0;
        // Every movement before `from` is in bounds or failed under the current thresholds
        // (a failure is retried only after a change).
        let mut from = 0;
        while ints.len() >= 2 && steps < cap {
            let m = sorted.median();
            let (lo, hi) = (p.alpha * m, p.beta * m);
            let flagged = (from..ints.len()).find(|&i| {
                let d = ints[i].dur() as f64;
                d < lo || d > hi
            });
            let Some(i) = flagged else { break };
            steps += 1;
            let change = if (ints[i].dur() as f64) < lo {
                try_merge(&mut ints, i, lo, hi, p.rule, m)
            } else {
                try_split(&mut ints, i, omega, lo, hi, m)?
            };
            match change {
                Some(c) => {
                    sorted.apply(&c);
                    changes.push(c);
                    changed = true;
                    from = 0;
                }
                None => from = i + 1,
            }
        }
        if !changed {
            break;
        }
    }
    Ok(Post { intervals: ints, changes, passes_run })
}

fn try_merge(
    ints: &mut Vec<Interval>,
    i: usize,
    lo: f64,
    hi: f64,
    rule: MergeRule,
    m: f64,
) -> Option<Change> {
    let cur = ints[i];
    let prev = i.checked_sub(1).map(|j| (j, cur.on - ints[j].off));
    let next = (i + 1 < ints.len()).then(|| (i + 1, ints[i + 1].on - cur.off));
    // Closest first; a tie goes to the preceding movement (the code's strict `<`).
    let order: Vec<usize> = match (prev, next) {
        (Some((p, gp)), Some((n, gn))) => {
            if gn < gp {
                vec![n, p]
            } else {
                vec![p, n]
            }
        }
        (Some((p, _)), None) => vec![p],
        (None, Some((n, _))) => vec![n],
        (None, None) => vec![],
    };
    let tries = if rule == MergeRule::Code { 1 } else { 2 };
    for &j in order.iter().take(tries) {
        let (a, b) = if j < i { (j, i) } else { (i, j) };
        let merged = Interval::new(ints[a].on, ints[b].off);
        let d = merged.dur() as f64;
        let ok = match rule {
            MergeRule::Readme => d >= lo && d <= hi,
            MergeRule::Code => d < hi,
        };
        if ok {
            let parts = [ints[a], ints[b]];
            ints[a] = merged;
            ints.remove(b);
            return Some(Change::Merge { parts, into: merged, median: m });
        }
    }
    None
}

fn try_split<S: Series + ?Sized>(
    ints: &mut Vec<Interval>,
    i: usize,
    omega: &S,
    lo: f64,
    hi: f64,
    m: f64,
) -> Result<Option<Change>> {
    let cur = ints[i];
    // Both parts at most βM long: impossible when the movement is longer than 2βM (Ω of such
    // a movement is not read at all; this bounds what one try reads by 2βM + 1 samples).
    if cur.dur() as f64 > 2.0 * hi {
        return Ok(None);
    }
    let within = |d: usize| (d as f64) >= lo && (d as f64) <= hi;
    // The admissible minimum with the lowest Ω, the earliest among equal values (the
    // reference sorts the minima by Ω, stable, and takes the first admissible one).
    let mut best: Option<(usize, f64)> = None;
    let mut err = None;
    for_each_local_minimum(omega, cur.on, cur.off, &mut |at| {
        if !(within(at - cur.on) && within(cur.off - at)) || err.is_some() {
            return;
        }
        match omega.get(at) {
            Ok(v) => {
                if best.is_none_or(|(_, b)| v.total_cmp(&b) == std::cmp::Ordering::Less) {
                    best = Some((at, v));
                }
            }
            Err(e) => err = Some(e),
        }
    })?;
    if let Some(e) = err {
        return Err(e);
    }
    let Some((at, _)) = best else { return Ok(None) };
    let into = [Interval::new(cur.on, at), Interval::new(at, cur.off)];
    ints[i] = into[0];
    ints.insert(i + 1, into[1]);
    Ok(Some(Change::Split { from: cur, at, into, median: m }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn iv(v: &[(usize, usize)]) -> Vec<Interval> {
        v.iter().map(|&(a, b)| Interval::new(a, b)).collect()
    }

    fn readme() -> PostParams {
        PostParams::default()
    }

    #[test]
    fn median_is_matlabs() {
        assert_eq!(median_duration(&iv(&[(0, 10), (20, 24), (30, 36)])), 6.0);
        assert_eq!(median_duration(&iv(&[(0, 10), (20, 24), (30, 36), (40, 60)])), 8.0);
    }

    #[test]
    fn local_minima_interior_and_plateau() {
        //           0    1    2    3    4    5    6    7    8
        let x = [0.0, 3.0, 1.0, 2.0, 0.5, 0.5, 0.5, 4.0, 0.0];
        // 2 is a strict minimum; 4..=6 a plateau → its centre 5; 0 and 8 are the ends.
        assert_eq!(local_minima(&x[..], 0, 8).unwrap(), vec![2, 5]);
        // Restricted to 3..=7 the plateau is still interior.
        assert_eq!(local_minima(&x[..], 3, 7).unwrap(), vec![5]);
        // A plateau that reaches the end of the range is not a minimum.
        assert_eq!(local_minima(&x[..], 2, 5).unwrap(), Vec::<usize>::new());
    }

    #[test]
    fn merge_with_the_closest_neighbour() {
        // Durations 10, 10, 3, 10, 10 → M = 10, αM = 8, βM = 14. The short one (40..43)
        // is 2 samples after its predecessor (ends 38) and 7 before its successor
        // (starts 50): merged with the predecessor → 28..43, duration 15 > 14: fails.
        // README rule: try the successor: 40..60 = 20 > 14: fails too → no change.
        let omega = vec![0.0; 100];
        let ints = iv(&[(0, 10), (28, 38), (40, 43), (50, 60), (70, 80)]);
        let out = postprocess(ints.clone(), &omega[..], &readme()).unwrap();
        assert_eq!(out.intervals, ints);
        let ints = iv(&[(0, 10), (14, 24), (27, 37), (38, 41), (50, 60), (70, 80)]);
        // M = 10 (durations 10,10,10,3,10,10), αM 8, βM 14; 38..41 is 1 after 27..37 and
        // 9 before 50..60 → 27..41 (14 ≤ 14) accepted.
        let out = postprocess(ints, &omega[..], &readme()).unwrap();
        assert_eq!(out.intervals, iv(&[(0, 10), (14, 24), (27, 41), (50, 60), (70, 80)]));
        assert_eq!(out.changes.len(), 1);
    }

    #[test]
    fn readme_tries_the_other_neighbour_code_does_not() {
        // Durations 10, 8, 3, 12, 10 → sorted 3 8 10 10 12, M = 10, bounds [8, 14].
        // The short 32..35 is 2 after 22..30 and 1 before 36..48 → successor first:
        // 32..48 = 16 > 14 fails; the README then tries the predecessor: 22..35 = 13 fits.
        // Afterwards durations 10, 13, 12, 10 → M = 11, bounds [8.8, 15.4]: all fit.
        let omega = vec![0.0; 100];
        let ints = iv(&[(0, 10), (22, 30), (32, 35), (36, 48), (60, 70)]);
        let out = postprocess(ints.clone(), &omega[..], &readme()).unwrap();
        // README: successor (gap 1) gives 32..48 = 16 > 14, then the predecessor (gap 2)
        // gives 22..35 = 13 ∈ [8, 14] → merged.
        assert_eq!(out.intervals, iv(&[(0, 10), (22, 35), (36, 48), (60, 70)]));
        // Code rule: only the successor, 16 < 14 is false → no merge.
        let code = PostParams { rule: MergeRule::Code, ..readme() };
        let out = postprocess(ints, &omega[..], &code).unwrap();
        assert_eq!(out.intervals.len(), 5);
    }

    #[test]
    fn code_rule_has_no_lower_bound() {
        // Durations 10, 10, 1, 2, 10 → M = 10, bounds [8, 14]. The short 40..41 is 10 after
        // 20..30 and 2 before 43..45 → closest is 43..45: 40..45 = 5. The code accepts
        // (5 < 14); then 40..45 (5 < 8) is tried with its closest, 20..30 (gap 10 vs 15):
        // 20..45 = 25 fails.
        let omega = vec![0.0; 100];
        let ints = iv(&[(0, 10), (20, 30), (40, 41), (43, 45), (60, 70)]);
        let code = PostParams { rule: MergeRule::Code, ..readme() };
        let out = postprocess(ints.clone(), &omega[..], &code).unwrap();
        assert_eq!(out.intervals, iv(&[(0, 10), (20, 30), (40, 45), (60, 70)]));
        // README: 40..41 with 43..45 → 5 < 8 fails; with 20..30 → 20..41 = 21 fails.
        // 43..45 with 40..41 (gap 2) → 5 fails; with 60..70 → 43..70 = 27 fails. No change.
        let out = postprocess(ints.clone(), &omega[..], &readme()).unwrap();
        assert_eq!(out.intervals, ints);
    }

    #[test]
    fn split_at_the_lowest_admissible_minimum() {
        // Durations 10, 10, 22, 10, 10: M = 10, bounds [8, 14]; 40..62 is too long.
        // Ω inside it has minima at 43 (value 0.1, parts 3 and 19: refused), 50 (0.3,
        // parts 10 and 12: accepted) and 52 (0.2, parts 12 and 10: accepted, and lower):
        // lowest first → 43 refused, 52 accepted.
        let mut omega = vec![1.0; 100];
        omega[43] = 0.1;
        omega[50] = 0.3;
        omega[52] = 0.2;
        let ints = iv(&[(0, 10), (20, 30), (40, 62), (70, 80), (90, 99)]);
        // (90..99 has duration 9: within [8, 14].)
        let out = postprocess(ints, &omega[..], &readme()).unwrap();
        assert_eq!(out.intervals, iv(&[(0, 10), (20, 30), (40, 52), (52, 62), (70, 80), (90, 99)]));
        assert_eq!(
            out.changes,
            vec![Change::Split {
                from: Interval::new(40, 62),
                at: 52,
                into: [Interval::new(40, 52), Interval::new(52, 62)],
                median: 10.0
            }]
        );
    }

    #[test]
    fn split_refused_without_admissible_minimum() {
        // The only minimum (at 42) leaves parts 2 and 20 → no split, nothing changes.
        let mut omega = vec![1.0; 100];
        omega[42] = 0.0;
        let ints = iv(&[(0, 10), (20, 30), (40, 62), (70, 80), (90, 99)]);
        let out = postprocess(ints.clone(), &omega[..], &readme()).unwrap();
        assert_eq!(out.intervals, ints);
        assert_eq!(out.passes_run, 1);
    }

    #[test]
    fn iteration_recomputes_the_median_after_each_change() {
        // Durations 2, 2, 8, 10, 10, 10, 10 → M = 10, bounds [8, 14].
        // 0..2 → with 3..5: 5 fails. 3..5 → predecessor gap 1, successor gap 1 (tie →
        // predecessor): 0..5 fails; successor: 3..14 = 11 ∈ [8, 14] → merged.
        // Now durations 2, 11, 10, 10, 10, 10 → M = 10; the failure of 0..2 is forgotten
        // after the change and it is tried again: 0..14 = 14 ≤ 14 → merged.
        // Final: 0..14, 30..40, 50..60, 70..80, 90..100 (two changes in the first pass, a
        // second pass that changes nothing).
        let omega = vec![0.0; 101];
        let ints = iv(&[(0, 2), (3, 5), (6, 14), (30, 40), (50, 60), (70, 80), (90, 100)]);
        let out = postprocess(ints, &omega[..], &readme()).unwrap();
        assert_eq!(out.intervals, iv(&[(0, 14), (30, 40), (50, 60), (70, 80), (90, 100)]));
        assert_eq!(out.changes.len(), 2);
        assert_eq!(out.passes_run, 2);
    }

    #[test]
    fn tiny_inputs() {
        let omega = [0.0; 10];
        assert!(postprocess(vec![], &omega[..], &readme()).unwrap().intervals.is_empty());
        let one = iv(&[(2, 5)]);
        assert_eq!(postprocess(one.clone(), &omega[..], &readme()).unwrap().intervals, one);
    }

    proptest::proptest! {
        #[test]
        fn any_signal_gives_ordered_movements(x in proptest::collection::vec(0.0f64..1.0, 0..400), th in 0.0f64..1.0) {
            let ints = crate::dynamos::runs_above(&x[..], th).unwrap();
            let n = ints.len();
            for rule in [MergeRule::Readme, MergeRule::Code] {
                let out = postprocess(ints.clone(), &x[..], &PostParams { rule, ..PostParams::default() }).unwrap();
                for w in out.intervals.windows(2) {
                    proptest::prop_assert!(w[0].on <= w[0].off && w[0].off <= w[1].on);
                }
                if let (Some(a), Some(b)) = (out.intervals.first(), out.intervals.last()) {
                    proptest::prop_assert!(a.on >= ints[0].on && b.off == ints[n - 1].off);
                }
                let merges = out.changes.iter().filter(|c| matches!(c, Change::Merge { .. })).count();
                proptest::prop_assert_eq!(out.intervals.len() + merges, n + out.changes.len() - merges);
            }
        }
    }
}
