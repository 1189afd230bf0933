//! Split of a recording of K consecutive drinking tasks (thesis §3.3.2).
//!
//! Ω is normalised by its maximum; a sample is active when Ω/max Ω is strictly above
//! `frac` (0.10 in the thesis). The static gaps are the runs of inactive samples between
//! the first and the last active sample; the recording splits at the K − 1 longest of them
//! (equal lengths: the earlier gap first). A task runs from the first active sample after
//! the previous task's end (the end of the gap) to the last active sample before the next gap.

use super::postprocess::Interval;
use super::series::Series;
use imutraj_core::error::{Error, Result};

/// The lowest peak of Ω that can be a task, rad/s (11 °/s). A drinking movement peaks at
/// 2–3 rad/s (a slow one near 1); a motionless sensor at its noise, ≈ 0.003 rad/s, whose
/// 10 % threshold would cut noise into "tasks".
pub const MIN_PEAK_RAD_S: f64 = 0.2;

/// The result of the split.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TaskSplit {
    /// The K task spans (inclusive sample indices).
    pub tasks: Vec<Interval>,
    /// A burst of movement before the first or after the last task that is not a task
    /// (e.g. the clock-alignment wave of the r2g protocol), when one was found.
    pub excluded: Option<Interval>,
    /// With K = 1: the groups of movement that look like several tasks ([`several_tasks`]),
    /// empty otherwise.
    pub several: Vec<Interval>,
}

/// The jump between the gaps cut as rests between tasks and the longest gap left:
/// [`several_tasks`] needs the shortest cut at least this many times the longest uncut.
/// The protocol's rests, 8–12 s, are twice its holds, ≈ 4 s (thesis §3.2.1), but measured
/// between runs above 10 % of max Ω both grow by the phases' slow ends: on the chapter-3
/// tuning split (24 ten-task sessions) the shortest rest is 1.38–1.57 × the longest hold.
pub const REST_JUMP: f64 = 1.25;
/// A gap inside a group counts as a hold between phases when it is at least this fraction
/// of the shortest cut rest (not the dip inside one phase).
pub const HOLD_OF_REST: f64 = 0.25;

/// Does a recording asked to hold one task hold several? Its active runs (10 % of max Ω)
/// are grouped by cutting the c longest gaps, for each c whose shortest cut is at least
/// [`REST_JUMP`] × the longest gap not cut; when at least two of the groups each contain two
/// or more holds (gaps of at least [`HOLD_OF_REST`] × the shortest cut), the groups of the c
/// with the most such groups are returned (the fewest cuts among equals). One task has three holds (§3.2.1), so however it is cut two groups of two
/// holds need four; a short burst such as the alignment wave contains no hold. Empty when the
/// recording looks like one task.
pub fn several_tasks(active: &[Interval]) -> Vec<Interval> {
    let gaps: Vec<(usize, usize)> = active.windows(2).map(|w| (w[0].off + 1, w[1].on - 1)).collect();
    let len = |g: &(usize, usize)| (g.1 + 1 - g.0) as f64;
    let mut sorted: Vec<f64> = gaps.iter().map(len).collect();
    sorted.sort_by(|a, b| b.total_cmp(a));
    // The cut with the most groups that hold two holds (the fewest cuts among equals).
    let mut best: (usize, Vec<Interval>) = (1, Vec::new());
    for c in 1..sorted.len() {
        if sorted[c - 1] < REST_JUMP * sorted[c] {
            continue;
        }
        let (g, _) = groups(active, &gaps, c);
        let min_cut = sorted[c - 1];
        // Holds inside each group: one pass over the gaps (both in time order).
        let mut holds = vec![0usize; g.len()];
        let mut k = 0;
        for q in &gaps {
            while k < g.len() && g[k].off < q.0 {
                k += 1;
            }
            if k < g.len() && q.0 > g[k].on && q.1 < g[k].off && len(q) >= HOLD_OF_REST * min_cut {
                holds[k] += 1;
            }
        }
        let tasks = holds.iter().filter(|&&h| h >= 2).count();
        if tasks > best.0 {
            best = (tasks, g);
        }
    }
    best.1
}

/// Groups of active runs when cutting at the `c` longest gaps: (first, last) sample of
/// each group, and the cut gaps in time order.
fn groups(active: &[Interval], gaps: &[(usize, usize)], c: usize) -> (Vec<Interval>, Vec<(usize, usize)>) {
    let mut order: Vec<usize> = (0..gaps.len()).collect();
    // Longest first, earlier first among equals.
    order.sort_by(|&a, &b| (gaps[b].1 - gaps[b].0).cmp(&(gaps[a].1 - gaps[a].0)).then(a.cmp(&b)));
    order.truncate(c);
    order.sort_unstable();
    let cut: Vec<(usize, usize)> = order.iter().map(|&i| gaps[i]).collect();
    let mut out = Vec::with_capacity(c + 1);
    let (Some(first), Some(last)) = (active.first(), active.last()) else { return (out, cut) };
    let mut start = first.on;
    for g in &cut {
        out.push(Interval::new(start, g.0 - 1));
        start = g.1 + 1;
    }
    out.push(Interval::new(start, last.off));
    (out, cut)
}

/// MATLAB's median of counts of samples (0 when none).
fn median(mut v: Vec<usize>) -> f64 {
    imutraj_math::median::matlab_counts(&mut v).unwrap_or(0.0)
}

/// Split into K tasks. When more than K bursts exist, the K-th longest gap is also cut if
/// that isolates a group at either end of the recording that is short (span < half the
/// median group span) behind a task-sized gap (≥ half the median of the K − 1 longest
/// gaps): that group is not a task and is excluded (the r2g alignment wave). Otherwise the
/// K − 1 longest gaps are cut. With K = 1 there is no gap to measure a task-sized gap
/// against (the median of no gaps would be 0 and every short end group would qualify:
/// phase 1 or 4 of a one-task recording with long holds was dropped), so nothing is
/// excluded. Two passes over Ω (its max, the active runs).
pub fn split_tasks<S: Series + ?Sized>(omega: &S, k: usize, frac: f64) -> Result<TaskSplit> {
    if k == 0 {
        return Err(Error::data("--tasks must be at least 1"));
    }
    let max = super::dynamos::max_of(omega, 0, omega.len())?;
    if max.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Err(Error::data("the angular velocity is zero throughout: no task to find"));
    }
    if max < MIN_PEAK_RAD_S {
        return Err(Error::data(format!(
            "the angular velocity peaks at {max:.4} rad/s: nothing moves like a task (a drinking movement \
             peaks above {MIN_PEAK_RAD_S} rad/s), so 0 tasks where --tasks asks for {k}"
        )));
    }
    let active = super::dynamos::runs_above(omega, frac * max)?;
    if active.is_empty() {
        return Err(Error::data("no sample moves: no task to find"));
    }
    // Gaps between consecutive active runs: (start, end) of the inactive samples.
    let gaps: Vec<(usize, usize)> = active.windows(2).map(|w| (w[0].off + 1, w[1].on - 1)).collect();
    if gaps.len() + 1 < k {
        return Err(Error::data(format!(
            "only {} bursts of movement above {:.0} % of the peak angular velocity: cannot split into {k} tasks",
            gaps.len() + 1,
            frac * 100.0
        )));
    }
    let (base, base_cut) = groups(&active, &gaps, k - 1);
    if k >= 2 && gaps.len() >= k {
        let (g, cut) = groups(&active, &gaps, k);
        let med_gap = median(base_cut.iter().map(|c| c.1 - c.0 + 1).collect());
        let med_span = median(g.iter().map(|x| x.off - x.on + 1).collect());
        let len = |x: &Interval| (x.off - x.on + 1) as f64;
        let glen = |c: &(usize, usize)| (c.1 - c.0 + 1) as f64;
        let short = |x: &Interval, c: &(usize, usize)| len(x) < 0.5 * med_span && glen(c) >= 0.5 * med_gap;
        let (Some(&f), Some(&l), Some(cf), Some(cl)) = (g.first(), g.last(), cut.first(), cut.last()) else {
            return Ok(TaskSplit { tasks: base, excluded: None, several: vec![] });
        };
        let first_ok = short(&f, cf);
        let last_ok = short(&l, cl);
        let drop_first = match (first_ok, last_ok) {
            (true, true) => Some(len(&f) <= len(&l)),
            (true, false) => Some(true),
            (false, true) => Some(false),
            (false, false) => None,
        };
        if let Some(df) = drop_first {
            let mut tasks = g;
            let excluded = if df { tasks.remove(0) } else { tasks.pop().unwrap_or(l) };
            return Ok(TaskSplit { tasks, excluded: Some(excluded), several: vec![] });
        }
    }
    let several = if k == 1 { several_tasks(&active) } else { vec![] };
    Ok(TaskSplit { tasks: base, excluded: None, several })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_at_the_longest_gaps() {
        // max = 1, threshold 0.1. Active runs: 2..3, 6..6, 12..13, 15..16 → gaps 4..5 (2
        // samples), 7..11 (5), 14..14 (1). K = 2 → split at 7..11: tasks 2..6 and 12..16.
        // K = 3 → also at 4..5: 2..3, 6..6, 12..16.
        let mut x = [0.0; 20];
        for i in [2, 3, 6, 12, 13, 15, 16] {
            x[i] = 1.0;
        }
        x[18] = 0.1; // exactly at the threshold: not active
        let tasks = |k| split_tasks(&x[..], k, 0.1).unwrap().tasks;
        // K = 2: a third cut would be 4..5 (2 samples ≥ half of the 5-sample gap? no: 2 < 2.5)
        // → no exclusion.
        assert_eq!(tasks(2), vec![Interval::new(2, 6), Interval::new(12, 16)]);
        // K = 3: cuts 7..11 and 4..5; with a third cut (14..14) the end groups 2..3 and
        // 15..16 (2 samples) are not shorter than half the median group span (2) → none
        // excluded.
        assert_eq!(tasks(3), vec![Interval::new(2, 3), Interval::new(6, 6), Interval::new(12, 16)]);
        assert_eq!(tasks(1), vec![Interval::new(2, 16)]);
        assert!(split_tasks(&x[..], 5, 0.1).unwrap_err().to_string().contains("only 4 bursts"));
        assert!(split_tasks(&[0.0; 5][..], 1, 0.1).is_err());
        assert!(split_tasks(&x[..], 0, 0.1).is_err());
    }

    #[test]
    fn equal_gaps_split_the_earlier_first() {
        // Runs 0, 3, 6 → gaps 1..2 and 4..5 (both 2 samples); K = 2 takes 1..2.
        let mut x = [0.0; 7];
        x[0] = 1.0;
        x[3] = 1.0;
        x[6] = 1.0;
        assert_eq!(
            split_tasks(&x[..], 2, 0.1).unwrap().tasks,
            vec![Interval::new(0, 0), Interval::new(3, 6)]
        );
    }

    #[test]
    fn a_short_burst_before_the_first_task_is_not_a_task() {
        // A 3-sample burst (0..2), a 10-sample gap, then two tasks of two 5-sample phases
        // with 4-sample rests, 10 samples apart:
        //   burst 0..2 | gap 3..12 | task A 13..17, 22..26 | gap 27..36 | task B 37..41, 46..50
        // K = 2 → K − 1 = 1 cut alone would take the earlier 10-sample gap (3..12) and leave
        // A and B together. With K = 2 cuts (3..12 and 27..36) the groups are 0..2 (span 3),
        // 13..26 (14), 37..50 (14): median span 14, the first group (3 < 7) sits behind a
        // 10-sample gap (≥ half the median of the one longest gap, 5) → excluded.
        let mut x = vec![0.0; 52];
        for r in [(0, 2), (13, 17), (22, 26), (37, 41), (46, 50)] {
            for v in &mut x[r.0..=r.1] {
                *v = 1.0;
            }
        }
        let s = split_tasks(&x[..], 2, 0.1).unwrap();
        assert_eq!(s.tasks, vec![Interval::new(13, 26), Interval::new(37, 50)]);
        assert_eq!(s.excluded, Some(Interval::new(0, 2)));
        // Without the burst the two tasks split at their 10-sample gap and nothing is excluded
        // (the next cut, a 4-sample rest, is below half of 10).
        for v in &mut x[0..=2] {
            *v = 0.0;
        }
        let s = split_tasks(&x[..], 2, 0.1).unwrap();
        assert_eq!(s.tasks, vec![Interval::new(13, 26), Interval::new(37, 50)]);
        assert_eq!(s.excluded, None);
    }

    /// Active runs (inclusive sample spans) of `tasks` tasks at 10 Hz: each task four 15-
    /// sample phases with `hold` samples between them (the second phase with a 2-sample dip
    /// in its middle), `rest` samples between tasks; a 30-sample wave of 8 bursts 1 sample
    /// apart first when `wave`.
    fn runs(tasks: usize, hold: usize, rest: usize, wave: bool) -> Vec<Interval> {
        let mut out = Vec::new();
        let mut at = 10;
        if wave {
            for _ in 0..8 {
                out.push(Interval::new(at, at + 2));
                at += 4;
            }
            at += 80;
        }
        for _ in 0..tasks {
            for ph in 0..4 {
                if ph == 1 {
                    out.push(Interval::new(at, at + 6));
                    out.push(Interval::new(at + 9, at + 14));
                } else {
                    out.push(Interval::new(at, at + 14));
                }
                at += 15 + hold;
            }
            at = at + rest - hold;
        }
        out
    }

    #[test]
    fn several_tasks_in_a_recording_asked_for_one() {
        // One task with 4 s holds, or 1 s holds, or 1 s holds after the wave (8 s away):
        // one task (the wave has no hold inside).
        assert!(several_tasks(&runs(1, 40, 0, false)).is_empty());
        assert!(several_tasks(&runs(1, 10, 0, false)).is_empty());
        assert!(several_tasks(&runs(1, 40, 0, true)).is_empty());
        // One task whose holds differ (3.5 and 5.3 s: the longest 1.5 × the next, above the
        // jump): cut there,
        // the groups hold 1 and 1 holds, or 2 and 0: still one task.
        let mut r = runs(1, 35, 0, false);
        for m in &mut r[4..] {
            *m = Interval::new(m.on + 18, m.off + 18);
        }
        assert!(several_tasks(&r).is_empty());
        // Two and three tasks, 4 s holds, 8 s rests (8 / 4 = 2 ≥ 1.5): the tasks.
        let g = several_tasks(&runs(2, 40, 80, false));
        assert_eq!(g.len(), 2, "{g:?}");
        assert_eq!(several_tasks(&runs(3, 40, 80, true)).len(), 4, "the wave, then three tasks");
        // Rests only 1.125 × the holds: not clearly several.
        assert!(several_tasks(&runs(2, 40, 45, false)).is_empty());
        // Two tasks whose phase 4 is not active (three phases, two holds each): still two.
        let r: Vec<Interval> =
            runs(2, 40, 80, false).into_iter().enumerate().filter(|(i, _)| i % 5 != 4).map(|x| x.1).collect();
        assert_eq!(several_tasks(&r).len(), 2);
    }
}
