//! Movement, task and phase segmentation of a wrist IMU recording (`dynamos-segment`).
//!
//! - [`dynamos`]: Ω and its threshold (DynAMoS, Dotti et al. 2024), [`otsu`] for the
//!   thesis's Otsu variant;
//! - [`postprocess`]: the iterative merge/split on movement durations;
//! - [`tasks`]: the split of a recording into K drinking tasks (thesis §3.3.2);
//! - [`events`]: the event correction to four phases per task (thesis §3.3.1);
//! - [`tool`]: the stream filter and its report; [`slides`] and [`slides::tool`]: the
//!   workbench slides and their filter (`slide-segment`) (the comparison against the
//!   simulator's truth is `imutraj_sim::segment_validate`);
//! - [`series`]: the [`series::Series`] trait the segmentation reads Ω and `t` through, in
//!   memory or on disk ([`imutraj_core::spill`]; the tool's Ω comes from the streaming zero-phase
//!   filter [`imutraj_math::filter::zerophase`]: bounded memory, issue 10).

pub mod dynamos;
pub mod edges;
pub mod events;
pub mod hold_search;
pub mod otsu;
pub mod postprocess;
pub mod series;
pub mod slides;
pub mod tasks;
pub mod tool;

/// The old path of [`slides::tool`].
pub use slides::tool as slides_tool;

use serde::Serialize;

use dynamos::Threshold;
use events::{PhaseFeat, Reference};
use imutraj_core::error::{Error, Result};
use imutraj_math::filter::Lowpass;
use postprocess::{Interval, Post, PostParams};
use series::{Series, Window};

/// Every parameter of the segmentation.
#[derive(Debug, Clone, Serialize)]
pub struct Params {
    /// Low-pass cut-off on each gyroscope axis, Hz (1.5 in DynAMoS).
    pub cutoff_hz: f64,
    /// Butterworth order (4 in DynAMoS).
    pub order: usize,
    pub threshold: Threshold,
    pub post: PostParams,
    /// Number of drinking tasks in the recording (no task split when `None`).
    pub tasks: Option<usize>,
    /// Activity threshold of the task split, fraction of max Ω (0.10 in the thesis).
    pub task_frac: f64,
    /// Boundary refinement at this fraction of each movement's own peak (an addition to
    /// DynAMoS; `None` = off, the published method).
    pub refine: Option<f64>,
    /// Movement edges from the rest detector with hysteresis ([`edges`]; an addition,
    /// `None` = off, the published method; not in the report when off, so that the reports
    /// of the published settings are unchanged).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edges: Option<edges::Edges>,
    /// Run the duration-based merge/split of DynAMoS (`true` in the published method; in
    /// the report only when off).
    #[serde(skip_serializing_if = "is_true")]
    pub postprocess: bool,
    /// Search the hold after the third phase of a task that has only three for a fourth
    /// phase, detected at this multiple of the de-biased noise floor ([`hold_search`],
    /// `--phase4-search K`; an addition, needs `edges` with `bias`; `None` = off, and not in
    /// the report).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase4_search: Option<f64>,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            cutoff_hz: 1.5,
            order: 4,
            threshold: Threshold::default(),
            post: PostParams::default(),
            tasks: None,
            task_frac: 0.10,
            refine: None,
            edges: None,
            postprocess: true,
            phase4_search: None,
        }
    }
}

impl Params {
    /// Check the ranges the paper gives (0 < α < 1 < β < 2) and the others.
    pub fn validate(&self) -> Result<()> {
        let p = self;
        if !(p.post.alpha > 0.0 && p.post.alpha < 1.0) {
            return Err(Error::usage(format!("--alpha must be between 0 and 1, got {}", p.post.alpha)));
        }
        if !(p.post.beta > 1.0 && p.post.beta < 2.0) {
            return Err(Error::usage(format!("--beta must be between 1 and 2, got {}", p.post.beta)));
        }
        if !(p.task_frac > 0.0 && p.task_frac < 1.0) {
            return Err(Error::usage(format!(
                "--task-threshold must be between 0 and 1, got {}",
                p.task_frac
            )));
        }
        if let Some(f) = p.refine.filter(|f| !(*f > 0.0 && *f < 1.0)) {
            return Err(Error::usage(format!("--refine must be between 0 and 1, got {f}")));
        }
        if let Some(e) = &p.edges {
            if !(e.factor.is_finite() && e.factor > 0.0) {
                return Err(Error::usage(format!("--rest-edges must be positive, got {}", e.factor)));
            }
            if !(e.cutoff_hz.is_finite() && e.cutoff_hz > 0.0) {
                return Err(Error::usage(format!("--edge-cutoff must be positive, got {}", e.cutoff_hz)));
            }
        }
        if let Some(k) = p.phase4_search {
            if !(k.is_finite() && k > 0.0) {
                return Err(Error::usage(format!("--phase4-search must be positive, got {k}")));
            }
            if p.edges.as_ref().is_none_or(|e| e.bias.is_none()) {
                return Err(Error::usage(
                    "--phase4-search needs --rest-edges K --rest-bias (its noise floor)",
                ));
            }
        }
        if p.tasks == Some(0) {
            return Err(Error::usage("--tasks must be at least 1"));
        }
        if p.post.passes == 0 {
            return Err(Error::usage("--passes must be at least 1"));
        }
        if !(p.cutoff_hz.is_finite() && p.cutoff_hz > 0.0) {
            return Err(Error::usage(format!("--cutoff must be positive, got {}", p.cutoff_hz)));
        }
        Ok(())
    }
}

fn is_true(b: &bool) -> bool {
    *b
}

/// One task after event correction.
#[derive(Debug, Clone)]
pub struct TaskSeg {
    /// Span from the task split (10 % threshold), inclusive sample indices.
    pub span: Interval,
    /// Indices (0-based, into the post-processed movements) of the movements in the task.
    pub movements: Vec<usize>,
    /// The kept phases (at most four, in time order), indices into the movements.
    pub phases: Vec<usize>,
    /// Event-correction cost of the kept subset (only when more than four were found and a
    /// reference existed).
    pub cost: Option<f64>,
    /// The phase (1-based) that the hold search added (`--phase4-search`), if any.
    pub searched: Option<usize>,
}

/// The whole result for one recording.
#[derive(Debug, Clone)]
pub struct Segmentation {
    pub fs_hz: f64,
    /// Samples in the recording.
    pub n: usize,
    /// Peak Ω of each post-processed movement (`post.intervals`), rad/s.
    pub heights: Vec<f64>,
    /// max Ω over `region`.
    pub omega_max: f64,
    pub threshold: f64,
    /// Movements straight from the threshold.
    pub raw: Vec<Interval>,
    pub post: Post,
    pub tasks: Option<Vec<TaskSeg>>,
    pub reference: Option<Reference>,
    /// Samples the threshold and the post-processing look at (all without `--tasks`).
    pub region: Interval,
    /// A burst at either end that the task split found not to be a task.
    pub excluded: Option<Interval>,
    /// With `--tasks 1`: the groups of movement that look like several tasks
    /// ([`tasks::several_tasks`]); empty otherwise.
    pub several: Vec<Interval>,
}

/// Per-sample labels (see `docs/schema.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Label {
    pub movement: Option<u32>,
    pub task: Option<u32>,
    pub phase: Option<u8>,
}

impl Segmentation {
    /// Features of movement `i` (0-based) for the event correction.
    pub fn feat<T: Series + ?Sized>(&self, t: &T, i: usize) -> Result<PhaseFeat> {
        let m = self.post.intervals[i];
        let height = self.heights.get(i).copied().unwrap_or(0.0);
        Ok(PhaseFeat { on_s: t.get(m.on)?, off_s: t.get(m.off)?, height })
    }

    /// Label every sample. A sample shared by two movements after a split is static.
    pub fn labels(&self) -> Vec<Label> {
        self.labels_in(0, self.n)
    }

    /// Labels of samples `lo..hi` (the same as `labels()[lo..hi]`, without the labels of
    /// the whole recording in memory): the same assignments in the same order, clipped.
    pub fn labels_in(&self, lo: usize, hi: usize) -> Vec<Label> {
        let hi = hi.min(self.n).max(lo);
        let mut out = vec![Label::default(); hi - lo];
        // Samples a..=b of the recording that fall in lo..hi, as indices into `out`.
        let clip = |a: usize, b: usize| (a.max(lo), (b + 1).min(hi));
        let ints = &self.post.intervals;
        for (k, m) in ints.iter().enumerate() {
            let (a, b) = clip(m.on, m.off);
            for l in out.get_mut(a.saturating_sub(lo)..b.saturating_sub(lo)).into_iter().flatten() {
                l.movement = Some(k as u32 + 1);
            }
        }
        for w in ints.windows(2) {
            if w[0].off == w[1].on
                && (lo..hi).contains(&w[0].off)
                && let Some(l) = out.get_mut(w[0].off - lo)
            {
                l.movement = None;
            }
        }
        if let Some(tasks) = &self.tasks {
            for (ti, task) in tasks.iter().enumerate() {
                let (Some(&first), Some(&last)) = (task.phases.first(), task.phases.last()) else { continue };
                let (a, b) = clip(ints[first].on, ints[last].off);
                if a >= b {
                    continue;
                }
                for l in out.get_mut(a - lo..b - lo).into_iter().flatten() {
                    l.task = Some(ti as u32 + 1);
                    l.phase = Some(0);
                }
                for (j, &p) in task.phases.iter().enumerate() {
                    let m = ints[p];
                    let (a, b) = clip(m.on, m.off);
                    for l in out.get_mut(a.saturating_sub(lo)..b.saturating_sub(lo)).into_iter().flatten() {
                        if l.movement == Some(p as u32 + 1) {
                            l.phase = Some(j as u8 + 1);
                        }
                    }
                }
            }
        }
        out
    }
}

/// Segment one recording held in memory: timestamps `t` (s) and angular velocity `gyr`
/// (rad/s). The same result as the tool's bounded-memory path ([`tool`]): both run
/// [`segment_series`] on Ω computed with the same operations.
pub fn segment(t: &[f64], gyr: &[[f64; 3]], p: &Params) -> Result<Segmentation> {
    p.validate()?;
    let fs_hz = dynamos::sampling_rate(t)?;
    let lp = Lowpass::butter(p.order, p.cutoff_hz, fs_hz)?;
    let omega = dynamos::omega(gyr, &lp)?;
    let omega_e = match &p.edges {
        Some(e) if e.bias.is_some() => {
            Some(dynamos::axes(gyr, &Lowpass::butter(p.order, e.cutoff_hz, fs_hz)?)?)
        }
        Some(e) => Some(dynamos::omega(gyr, &Lowpass::butter(p.order, e.cutoff_hz, fs_hz)?)?),
        None => None,
    };
    segment_series_edges(&omega[..], omega_e.as_deref(), t, fs_hz, p)
}

/// The segmentation from Ω and `t` (any [`Series`]: in memory or spilled to disk). Ω is
/// read in whole passes (its max, the task split, the threshold, the movements) and inside
/// single movements (post-processing, refinement, peaks); `t` only at movement boundaries.
pub fn segment_series<O: Series + ?Sized, T: Series + ?Sized>(
    omega: &O,
    t: &T,
    fs_hz: f64,
    p: &Params,
) -> Result<Segmentation> {
    segment_series_edges(omega, None::<&[f64]>, t, fs_hz, p)
}

/// [`segment_series`] with Ω_e, the angular-velocity norm at the edge cut-off that
/// `p.edges` needs (an error when `p.edges` is set and `omega_e` is not given); with
/// `p.edges.bias` (`--rest-bias`), `omega_e` is instead the low-passed gyroscope itself,
/// x y z of each sample in turn (3 × the samples of Ω).
pub fn segment_series_edges<O: Series + ?Sized, E: Series + ?Sized, T: Series + ?Sized>(
    omega: &O,
    omega_e: Option<&E>,
    t: &T,
    fs_hz: f64,
    p: &Params,
) -> Result<Segmentation> {
    let n = omega.len();
    if n == 0 {
        return Err(Error::data("no samples to segment"));
    }
    // With --tasks, the task split first; a burst at either end that is not a task (the
    // r2g alignment wave) is left out of the region the threshold and the post-processing
    // look at: the README's Ω_max is "the maximum ... recorded during the task".
    let mut region = Interval::new(0, n - 1);
    let mut excluded = None;
    let mut spans = Vec::new();
    let mut several = Vec::new();
    if let Some(k) = p.tasks {
        let first = tasks::split_tasks(omega, k, p.task_frac)?;
        spans = first.tasks;
        several = first.several;
        if let (Some(ex), Some(a), Some(b)) = (first.excluded, spans.first(), spans.last()) {
            region = if ex.off < a.on {
                Interval::new(ex.off + (a.on - ex.off) / 2, n - 1)
            } else {
                Interval::new(0, b.off + (ex.on - b.off) / 2)
            };
            excluded = Some(ex);
            // The split again, normalised by the maximum inside the region.
            let inner = tasks::split_tasks(&window(omega, region), k, p.task_frac)?;
            spans = inner.tasks.iter().map(|s| Interval::new(s.on + region.on, s.off + region.on)).collect();
        }
    }
    let inside = |m: &Interval| {
        let mid = (m.on + m.off) / 2;
        mid >= region.on && mid <= region.off
    };
    let omega_max = dynamos::max_of(omega, region.on, region.off + 1)?;
    let threshold = p.threshold.value(&window(omega, region))?;
    let raw = dynamos::runs_above(omega, threshold)?;
    let (ins, outs): (Vec<Interval>, Vec<Interval>) = raw.iter().partition(|m| inside(m));
    let mut noise_floor = None;
    let ins = match (&p.edges, omega_e) {
        (Some(e @ edges::Edges { bias: Some(b), .. }), Some(axes)) => {
            if axes.len() != 3 * n {
                return Err(Error::data("--rest-bias needs the three gyroscope axes at the edge cut-off"));
            }
            // Rest edges on ‖ω_f − b‖, b the residual bias of the neighbouring rests.
            let (m, floor) =
                edges::widen_debiased(&ins, axes, fs_hz, region.on, region.off + 1, e.factor, omega_max, *b)?;
            noise_floor =
                Some(floor.ok_or_else(|| Error::data("no sample at rest: no rest floor for --rest-bias"))?);
            m
        }
        (Some(e), Some(oe)) => {
            // Hysteresis: detected above the threshold, edges where Ω_e is back at rest.
            let floor = edges::rest_floor(omega, oe, threshold, region.on, region.off + 1)?;
            let floor =
                floor.ok_or_else(|| Error::data("no sample at rest: no rest floor for --rest-edges"))?;
            edges::widen(&ins, oe, edges::level(e.factor, floor, omega_max))?
        }
        (Some(_), None) => return Err(Error::data("--rest-edges needs Ω at the edge cut-off")),
        _ => ins,
    };
    let mut post = if p.postprocess {
        postprocess::postprocess(ins, omega, &p.post)?
    } else {
        Post { intervals: ins, changes: vec![], passes_run: 0 }
    };
    if let Some(f) = p.refine {
        post.intervals = dynamos::refine(&post.intervals, omega, f)?;
    }
    // Movements outside the region stay as the threshold found them.
    post.intervals.extend(outs);
    post.intervals.sort_by_key(|m| (m.on, m.off));
    let heights = post
        .intervals
        .iter()
        .map(|m| dynamos::max_of(omega, m.on, m.off + 1))
        .collect::<Result<Vec<f64>>>()?;
    let mut seg = Segmentation {
        fs_hz,
        n,
        heights,
        omega_max,
        threshold,
        raw,
        post,
        tasks: None,
        reference: None,
        region,
        excluded,
        several,
    };
    if p.tasks.is_some() {
        let mut ts: Vec<TaskSeg> = spans
            .iter()
            .map(|&span| TaskSeg { span, movements: vec![], phases: vec![], cost: None, searched: None })
            .collect();
        for (i, m) in seg.post.intervals.iter().enumerate().filter(|(_, m)| inside(m)) {
            let mid = (m.on + m.off) / 2;
            // The task containing the midpoint, else the nearest one.
            let dist = |s: &Interval| s.on.saturating_sub(mid) + mid.saturating_sub(s.off);
            let best = (0..spans.len()).min_by_key(|&j| (dist(&spans[j]), j));
            if let Some(j) = best {
                ts[j].movements.push(i);
            }
        }
        let feats = ts
            .iter()
            .map(|task| task.movements.iter().map(|&i| seg.feat(t, i)).collect::<Result<Vec<PhaseFeat>>>())
            .collect::<Result<Vec<Vec<PhaseFeat>>>>()?;
        let reference = events::reference(feats.iter().map(|v| v.as_slice()));
        for (task, f) in ts.iter_mut().zip(&feats) {
            if task.movements.len() > 4 {
                let (k, c) = events::choose_four(f, reference.as_ref());
                task.phases = k.iter().map(|&j| task.movements[j]).collect();
                task.cost = c;
            } else {
                task.phases = task.movements.clone();
            }
        }
        if let (Some(k), Some(e), Some(f), Some(axes)) = (p.phase4_search, &p.edges, noise_floor, omega_e) {
            let s = hold_search::Search {
                detect: k * f,
                edge: edges::level(e.factor, f, omega_max),
                guard: e.bias.map_or(0, |b| (b.guard_s * fs_hz).round().max(0.0) as usize),
            };
            add_fourth_phases(&mut seg, &mut ts, omega, axes, t, reference.as_ref(), &s)?;
        }
        seg.tasks = Some(ts);
        seg.reference = reference;
    }
    Ok(seg)
}

/// `--phase4-search`: each task with exactly three movements (all kept) that miss their
/// fourth (by the reference, when there is one) gets the fourth
/// that [`hold_search::find_fourth`] finds in the hold after its third, inserted into the
/// movements (every later index moves up by one) with its peak of Ω as its height. The
/// event reference is the one of the tasks found with four before the search.
#[allow(clippy::too_many_arguments)]
fn add_fourth_phases<O: Series + ?Sized, A: Series + ?Sized, T: Series + ?Sized>(
    seg: &mut Segmentation,
    ts: &mut [TaskSeg],
    omega: &O,
    axes: &A,
    t: &T,
    reference: Option<&Reference>,
    s: &hold_search::Search,
) -> Result<()> {
    for ti in 0..ts.len() {
        if ts[ti].phases.len() != 3 || ts[ti].movements.len() != 3 {
            continue;
        }
        if let Some(r) = reference {
            let f = [
                seg.feat(t, ts[ti].phases[0])?,
                seg.feat(t, ts[ti].phases[1])?,
                seg.feat(t, ts[ti].phases[2])?,
            ];
            if events::missing_phase([&f[0], &f[1], &f[2]], r) != 4 {
                continue;
            }
        }
        let ints = &seg.post.intervals;
        let p = [ints[ts[ti].phases[0]], ints[ts[ti].phases[1]], ints[ts[ti].phases[2]]];
        // Activity of the task split (10 % of max Ω) more than half a hold before the first
        // phase found: the missed phase is the first, not the fourth.
        let hmin = (p[1].on.saturating_sub(p[0].off)).min(p[2].on.saturating_sub(p[1].off));
        if ts[ti].span.on + hmin / 2 < p[0].on {
            continue;
        }
        // Up to the next movement of any kind (the next task's, or one outside the region),
        // and never past the region.
        let next = ints.iter().filter(|m| m.on > p[2].off).map(|m| m.on).min().unwrap_or(seg.n);
        let limit = next.min(seg.region.off + 1);
        let Some(m) = hold_search::find_fourth(&p, limit, axes, s)? else { continue };
        let pos = ints.partition_point(|x| (x.on, x.off) < (m.on, m.off));
        seg.post.intervals.insert(pos, m);
        seg.heights.insert(pos, dynamos::max_of(omega, m.on, m.off + 1)?);
        for task in ts.iter_mut() {
            for i in task.movements.iter_mut().chain(task.phases.iter_mut()) {
                if *i >= pos {
                    *i += 1;
                }
            }
        }
        ts[ti].movements.push(pos);
        ts[ti].phases.push(pos);
        ts[ti].searched = Some(4);
    }
    Ok(())
}

/// Samples `r.on..=r.off` of `x`.
fn window<S: Series + ?Sized>(x: &S, r: Interval) -> Window<'_, S> {
    Window { inner: x, lo: r.on, len: r.off + 1 - r.on }
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod rest_bias_tests;

#[cfg(test)]
mod hold_search_tests {
    use super::*;

    /// Minimum-jerk angular velocity (as in `rest_bias_tests`): Θ/T · 30 τ² (1 − τ)², exactly
    /// 0 outside [t0, t0 + T].
    fn mj(t: f64, t0: f64, dur: f64, theta: f64) -> f64 {
        let u = (t - t0) / dur;
        if (0.0..=1.0).contains(&u) { theta / dur * 30.0 * u * u * (1.0 - u) * (1.0 - u) } else { 0.0 }
    }

    /// Two tasks at 100 Hz on a residual bias b = (0.014, −0.001, 0) rad/s with ±5e-4 rad/s
    /// uniform noise: three strong phases (Θ = 1.5 rad, T = 1.5 s, peak 1.875 rad/s) 4 s apart,
    /// then in task 1 a weak phase 4 (Θ = 0.05 rad, T = 1.5 s: peak 0.0625 rad/s, below the
    /// 0.11 rad/s of 0.06 × max Ω before the 1.5 Hz filter lowers both) after a 4.2 s
    /// hold; in task 2 none. In the 10 s rests a tilt-settling turn (Θ = 0.07 rad over 2 s,
    /// peak 0.066 rad/s: the simulator's `session.settle`) 4 s after the task's end, and a
    /// 0.1 s twitch (peak 0.02 rad/s) in task 2's hold after its third phase.
    fn recording() -> (Vec<f64>, Vec<[f64; 3]>, [f64; 2]) {
        let fs = 100.0;
        let b = [0.014, -0.001, 0.0];
        let mut seed = 4242u64;
        let mut noise = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1e-3
        };
        // Task 1: phases at 5, 10.5, 16 s (1.5 s each, 4 s holds); weak phase 4 at 21.7 s
        // (ends 23.2). Settle at 27.2 s. Task 2 from 33.2 s: 33.2, 38.7, 44.2 (ends 45.7);
        // twitch at 47.5 s; settle at 45.7 + 4 + 1.5 + 4 = 55.2 s; end at 65 s.
        let strong = [5.0, 10.5, 16.0, 33.2, 38.7, 44.2];
        let weak4 = [21.7, 23.2];
        let t: Vec<f64> = (0..6500).map(|i| i as f64 / fs).collect();
        let g = t
            .iter()
            .map(|&ti| {
                let w: f64 = strong.iter().map(|&s| mj(ti, s, 1.5, 1.5)).sum::<f64>()
                    + mj(ti, weak4[0], 1.5, 0.05)
                    + mj(ti, 47.5, 0.1, 0.02 * 0.1 / 1.875);
                // The settles turn about y (a tilt).
                let settle = mj(ti, 27.2, 2.0, 0.07) + mj(ti, 55.2, 2.0, 0.07);
                [b[0] + noise(), b[1] + settle + noise(), b[2] + w + noise()]
            })
            .collect();
        (t, g, weak4)
    }

    fn params(search: Option<f64>) -> Params {
        Params {
            tasks: Some(2),
            threshold: Threshold::Fixed { factor: 0.06 },
            postprocess: false,
            edges: Some(edges::Edges { factor: 2.0, cutoff_hz: 6.0, bias: Some(edges::RestBias::default()) }),
            phase4_search: search,
            ..Params::default()
        }
    }

    #[test]
    fn a_weak_fourth_phase_is_found_in_the_hold_and_none_where_there_is_none() {
        let (t, g, weak4) = recording();
        let without = segment(&t, &g, &params(None)).unwrap();
        let tw = without.tasks.as_ref().unwrap();
        // Without the search: the weak phase and the settles are not detected; 3 + 3 phases.
        let spans =
            |s: &Segmentation| s.post.intervals.iter().map(|m| (t[m.on], t[m.off])).collect::<Vec<_>>();
        assert_eq!(without.post.intervals.len(), 6, "{:?}", spans(&without));
        assert_eq!((tw[0].phases.len(), tw[1].phases.len()), (3, 3));
        let with = segment(&t, &g, &params(Some(10.0))).unwrap();
        let ts = with.tasks.as_ref().unwrap();
        assert_eq!(with.post.intervals.len(), 7);
        assert_eq!((ts[0].phases.len(), ts[1].phases.len()), (4, 3), "task 2 has no fourth movement");
        assert_eq!((ts[0].searched, ts[1].searched), (Some(4), None));
        let m = with.post.intervals[ts[0].phases[3]];
        let (on, off) = (t[m.on], t[m.off]);
        // The edge level 2 f (f ≈ 4e-4 rad/s, the noise of ‖ω_f − b‖ at 6 Hz) is reached
        // where Θ/T · 30 τ² (1 − τ)² = 8e-4: τ ≈ 0.029, 44 ms after the onset (and before the
        // offset); the 6 Hz filter spreads it by tens of ms: within 80 ms of the true bounds.
        assert!((on - weak4[0]).abs() < 0.08 && (off - weak4[1]).abs() < 0.08, "found [{on}, {off}]");
        // The other movements are unchanged, indices shifted past the insertion.
        let mut others = with.post.intervals.clone();
        others.remove(ts[0].phases[3]);
        assert_eq!(others, without.post.intervals);
        assert_eq!(ts[1].phases, vec![4, 5, 6]);
        assert_eq!(with.heights.len(), 7);
        assert!(with.heights[3] < with.threshold, "{}", with.heights[3]);
        // Labels: the found phase is phase 4 of task 1, moving.
        let l = with.labels()[((weak4[0] + 0.75) * 100.0) as usize];
        assert_eq!(l, Label { movement: Some(4), task: Some(1), phase: Some(4) });
        // A detection level at the weak phase's own size finds nothing.
        let high = segment(&t, &g, &params(Some(1000.0))).unwrap();
        assert_eq!(high.post.intervals, without.post.intervals);
        // Without --rest-bias the option is a usage error.
        let mut bad = params(Some(10.0));
        bad.edges.as_mut().unwrap().bias = None;
        assert!(segment(&t, &g, &bad).unwrap_err().to_string().contains("--rest-bias"));
    }
}
