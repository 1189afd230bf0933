//! A missed fourth phase, searched in the hold after a task's third (`--phase4-search K`,
//! an addition to DynAMoS, off by default; needs `--rest-edges … --rest-bias`).
//!
//! Why: the return of the hand (phase 4, thesis §3.2.1) can barely turn the forearm. On the
//! chapter-3 report split 120 of 310 tasks lost it: its peak Ω (0.036–0.10 rad/s) stays
//! below a detection threshold of 0.06 × max Ω (0.13–0.17 rad/s), though it is ≈ 60 × the
//! de-biased noise. A detection threshold near the noise over the whole recording would
//! also detect the ≈ 0.07 rad/s tilt-settling turns in the rests between tasks, so the
//! lower threshold is used only where the task structure says a movement must be: when a
//! task has exactly three phases, in the hold after its third.
//!
//! The geometry comes from the task's own measured holds h₁, h₂ (offset of phase j to
//! onset of phase j + 1) and phase durations d₁…d₃, never from the simulator's numbers:
//!
//! - the stretch searched starts at the third phase's offset and ends before the next
//!   detected movement (the next task), at most 1.5 · max(h) + 3 · max(d) later;
//! - b, the residual gyroscope bias there, is the per-axis median of ω_f (at the edge
//!   cut-off) over that stretch from `guard` after the offset on (most of it is rest);
//!   d(i) = ‖ω_f(i) − b‖ as in [`crate::edges::widen_debiased`];
//! - a movement is detected where d > K · f (f the de-biased noise floor that `--rest-bias`
//!   measured) and widened to the rest-edge level (the same `--rest-edges` level as every
//!   other edge); runs that touch are one;
//! - it is the fourth phase when its onset lies in [off₃ + 0.5 · min(h), off₃ + 1.5 · max(h)]
//!   (the protocol's holds are alike within a task: about four seconds, §3.2.1; the rest
//!   before the next task is twice that) and its duration is at least 0.4 · min(d) and at
//!   most 2.5 · max(d) (not a twitch of a few samples, not a drift over the whole rest);
//!   among several, the one with the highest peak of d.
//!
//! A task searched must miss its fourth phase, not another: its two holds must be alike
//! (max ≤ [`MAX_HOLD_RATIO`] × min; a missed middle phase leaves a "hold" of two holds and a
//! phase), and, when tasks with four phases give a reference (the event correction's,
//! thesis §3.3.1), its three phases' durations and heights must match the reference's
//! phases 1–3 better than any other three ([`crate::events::missing_phase`]): after a missed
//! phase 1 the "hold" searched would be the rest before the next task, whose settling turn
//! (simulator: 2 s, 3–5 s after the task) can fall in the window.

use super::edges;
use super::postprocess::Interval;
use super::series::Series;
use imutraj_core::error::Result;

/// The longest ratio of the task's two measured holds: a task whose holds differ more is
/// missing a middle phase, not the fourth, and is not searched.
pub const MAX_HOLD_RATIO: f64 = 1.5;

/// Where and what to search, in samples.
#[derive(Debug, Clone, Copy)]
pub struct Search {
    /// Detection level K · f, rad/s.
    pub detect: f64,
    /// Edge level (the `--rest-edges` level), rad/s.
    pub edge: f64,
    /// Samples after the third phase's offset before the bias window starts.
    pub guard: usize,
}

/// The fourth phase after the three phases `p` (sorted, disjoint), before sample `limit`
/// (exclusive: the next detected movement or the end of the region), or `None`. `axes` is ω_f
/// at the edge cut-off, x y z of each sample in turn.
pub fn find_fourth<A: Series + ?Sized>(
    p: &[Interval; 3],
    limit: usize,
    axes: &A,
    s: &Search,
) -> Result<Option<Interval>> {
    let n = axes.len() / 3;
    let limit = limit.min(n);
    let holds = [p[1].on.saturating_sub(p[0].off), p[2].on.saturating_sub(p[1].off)];
    let durs = p.map(|m| m.off - m.on);
    let (hmin, hmax) = (holds[0].min(holds[1]) as f64, holds[0].max(holds[1]) as f64);
    let (dmin, dmax) = (*durs.iter().min().unwrap_or(&0) as f64, *durs.iter().max().unwrap_or(&0) as f64);
    // Holds alike (a missed middle phase makes one "hold" two holds and a phase).
    if hmax > MAX_HOLD_RATIO * hmin {
        return Ok(None);
    }
    let start = p[2].off + 1;
    let end = limit.min(p[2].off + (1.5 * hmax + 3.0 * dmax).ceil() as usize + 1);
    let b0 = start + s.guard;
    if end <= b0 + edges::MIN_WINDOW || hmin <= 0.0 {
        return Ok(None);
    }
    // The bias: per-axis median over the stretch (mostly rest).
    let b = edges::axis_median(&edges::axis_samples(axes, b0, end)?);
    let d: Vec<f64> = (start..end)
        .map(|i| edges::axis_sample(axes, i).map(|x| edges::dev(&x, &b)))
        .collect::<Result<_>>()?;
    // Detected runs above the detection level, widened to the edge level, joined.
    let mut runs: Vec<(Interval, f64)> = Vec::new();
    let mut i = 0;
    while i < d.len() {
        if d[i] <= s.detect {
            i += 1;
            continue;
        }
        let mut j = i;
        while j + 1 < d.len() && d[j + 1] > s.detect {
            j += 1;
        }
        let (mut on, mut off) = (i, j);
        while on > 0 && d[on - 1] > s.edge {
            on -= 1;
        }
        while off + 1 < d.len() && d[off + 1] > s.edge {
            off += 1;
        }
        let peak = d[on..=off].iter().copied().fold(0.0, f64::max);
        match runs.last_mut() {
            Some((r, pk)) if on <= r.off + 1 => {
                r.off = r.off.max(off);
                *pk = pk.max(peak);
            }
            _ => runs.push((Interval::new(on, off), peak)),
        }
        i = off.max(j) + 1;
    }
    let (lo, hi) = (0.5 * hmin, 1.5 * hmax);
    let best = runs
        .into_iter()
        .filter(|(r, _)| {
            // Onset relative to the third phase's offset (index 0 of `d` is offset + 1).
            let on = (r.on + 1) as f64;
            let dur = (r.off - r.on) as f64;
            on >= lo && on <= hi && dur >= 0.4 * dmin && dur <= 2.5 * dmax && r.on > 0
        })
        .max_by(|a, b| a.1.total_cmp(&b.1));
    Ok(best.map(|(r, _)| Interval::new(start + r.on, start + r.off)))
}
