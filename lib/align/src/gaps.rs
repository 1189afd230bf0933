//! Gaps: marker occlusions (filled when short, left null when long) and gaps in the IMU
//! clock (dropped packets).

use std::collections::VecDeque;

/// What [`fill_marker_gaps`] did to one marker trajectory.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct FillStats {
    /// Interior gaps no longer than the limit that were filled.
    pub gaps_filled: usize,
    /// Frames filled inside them.
    pub frames_filled: usize,
    /// Gaps left null: longer than the limit, or at the start or end of the recording.
    pub gaps_left: usize,
    /// Frames left null inside them.
    pub frames_left: usize,
}

/// Fill occlusion gaps of at most `max_gap` frames that have a valid frame on both sides,
/// with a cubic Hermite curve: values of the two frames that bound the gap, and tangents
/// from the one-sided differences just outside it (`x[a] - x[a-1]`, `x[b+1] - x[b]`);
/// where that neighbour is missing too, the tangent is the chord slope, so a gap with a
/// lone valid sample on each side is filled linearly. Longer gaps and gaps touching either
/// end of the recording stay `None`: nothing is invented. (The whole series through
/// [`GapFiller`].)
pub fn fill_marker_gaps(x: &mut [Option<[f64; 3]>], max_gap: usize) -> FillStats {
    let mut f = GapFiller::new(max_gap);
    let mut k = 0;
    for i in 0..x.len() {
        f.push(x[i]);
        while let Some(v) = f.pop() {
            x[k] = v;
            k += 1;
        }
    }
    f.finish();
    while let Some(v) = f.pop() {
        x[k] = v;
        k += 1;
    }
    f.stats
}

/// A gap waiting for the frame after its closing frame `b` (the tangent there).
struct Pending {
    len: usize,
    pa_prev: Option<[f64; 3]>,
    pa: [f64; 3],
    pb: [f64; 3],
}

/// [`fill_marker_gaps`] over a stream of frames in bounded memory: frames go in with
/// [`GapFiller::push`] and come out, in order, filled, from [`GapFiller::pop`] (at most
/// `max_gap + 2` frames later); [`GapFiller::finish`] after the last frame. Gaps are
/// processed from the first to the last, as the in-place loop did: the tangent before a gap
/// uses the frame before `a` as already filled, the one after it the frame after `b` as read.
pub struct GapFiller {
    max_gap: usize,
    pub stats: FillStats,
    /// The last two frames given out (`x[k−2]`, `x[k−1]`).
    last: [Option<[f64; 3]>; 2],
    /// Missing frames since the last valid one (held while they may still be filled).
    gap: usize,
    seen_valid: bool,
    pending: Option<Pending>,
    out: VecDeque<Option<[f64; 3]>>,
}

impl GapFiller {
    pub fn new(max_gap: usize) -> GapFiller {
        GapFiller {
            max_gap,
            stats: FillStats::default(),
            last: [None, None],
            gap: 0,
            seen_valid: false,
            pending: None,
            out: VecDeque::with_capacity(max_gap.min(1 << 16) + 4),
        }
    }

    fn emit(&mut self, v: Option<[f64; 3]>) {
        self.out.push_back(v);
        self.last = [self.last[1], v];
    }

    /// Hold back: frames of the current gap are not given out while it may be filled.
    fn holding(&self) -> bool {
        self.seen_valid && self.gap <= self.max_gap
    }

    /// Fill the pending gap now that the frame after `b` is known.
    fn resolve(&mut self, next: Option<[f64; 3]>) {
        let Some(p) = self.pending.take() else { return };
        let (pa, pb) = (p.pa, p.pb);
        let span = (p.len + 1) as f64;
        let chord = [(pb[0] - pa[0]) / span, (pb[1] - pa[1]) / span, (pb[2] - pa[2]) / span];
        let ma = match p.pa_prev {
            Some(q) => [pa[0] - q[0], pa[1] - q[1], pa[2] - q[2]],
            None => chord,
        };
        let mb = match next {
            Some(q) => [q[0] - pb[0], q[1] - pb[1], q[2] - pb[2]],
            None => chord,
        };
        for k in 1..=p.len {
            let u = k as f64 / span;
            let (u2, u3) = (u * u, u * u * u);
            let h00 = 2.0 * u3 - 3.0 * u2 + 1.0;
            let h10 = u3 - 2.0 * u2 + u;
            let h01 = -2.0 * u3 + 3.0 * u2;
            let h11 = u3 - u2;
            let mut v = [0.0; 3];
            for c in 0..3 {
                v[c] = h00 * pa[c] + h10 * span * ma[c] + h01 * pb[c] + h11 * span * mb[c];
            }
            self.emit(Some(v));
        }
        self.emit(Some(pb));
        self.stats.gaps_filled += 1;
        self.stats.frames_filled += p.len;
    }

    pub fn push(&mut self, v: Option<[f64; 3]>) {
        self.resolve(v);
        match v {
            None => {
                let held = self.holding();
                self.gap += 1;
                if !self.holding() {
                    // Cannot be filled (too long, or before the first valid frame).
                    let n = if held { self.gap } else { 1 };
                    (0..n).for_each(|_| self.emit(None));
                }
            }
            Some(x) => {
                if self.gap > 0 {
                    if self.holding() {
                        let pa = self.last[1].unwrap_or(x);
                        self.pending = Some(Pending { len: self.gap, pa_prev: self.last[0], pa, pb: x });
                        self.gap = 0;
                        return;
                    }
                    self.stats.gaps_left += 1;
                    self.stats.frames_left += self.gap;
                    self.gap = 0;
                }
                self.seen_valid = true;
                self.emit(Some(x));
            }
        }
    }

    /// After the last frame: the pending gap filled, a trailing gap left null.
    pub fn finish(&mut self) {
        self.resolve(None);
        if self.gap > 0 {
            if self.holding() {
                (0..self.gap).for_each(|_| self.emit(None));
            }
            self.stats.gaps_left += 1;
            self.stats.frames_left += self.gap;
            self.gap = 0;
        }
    }

    /// The next frame given out, in order.
    pub fn pop(&mut self) -> Option<Option<[f64; 3]>> {
        self.out.pop_front()
    }
}

/// Median of the sample intervals (`None` with fewer than two samples): the upper median,
/// [`imutraj_math::median::step`].
pub use imutraj_math::median::step as median_dt;

/// Indices `j` whose following interval `t[j+1] - t[j]` exceeds `factor` times the median
/// interval: the IMU dropped packets between sample `j` and `j+1`
/// ([`imutraj_math::gap::GapRule`]).
pub fn clock_gaps(t: &[f64], median: f64, factor: f64) -> Vec<usize> {
    imutraj_math::gap::GapRule::new(factor, median).gaps(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(f: impl Fn(f64) -> f64, n: usize) -> Vec<Option<[f64; 3]>> {
        (0..n).map(|i| Some([f(i as f64), 2.0 * f(i as f64), -f(i as f64)])).collect()
    }

    #[test]
    fn linear_paths_are_filled_exactly() {
        // Linear trajectories are reproduced exactly (all tangents equal the chord).
        let mut x = series(|t| 0.5 + 0.1 * t, 20);
        let want = x.clone();
        for s in x.iter_mut().take(9).skip(5) {
            *s = None;
        }
        let st = fill_marker_gaps(&mut x, 4);
        assert_eq!(st, FillStats { gaps_filled: 1, frames_filled: 4, gaps_left: 0, frames_left: 0 });
        for (a, b) in x.iter().zip(&want) {
            let (a, b) = (a.unwrap(), b.unwrap());
            for c in 0..3 {
                assert!((a[c] - b[c]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn cubic_fill_of_a_parabola() {
        // x = t²; gap frames 5..=8 bounded by a = 4, b = 9 (span 5). One-sided tangents:
        // 16 − 9 = 7 at a, 100 − 81 = 19 at b (true slopes 8 and 18), so the fill is smooth
        // but not exact for curved paths.
        let mut x: Vec<Option<[f64; 3]>> = (0..15).map(|i| Some([(i * i) as f64, 0.0, 0.0])).collect();
        for s in x.iter_mut().take(9).skip(5) {
            *s = None;
        }
        fill_marker_gaps(&mut x, 10);
        // frames are at u = 0.2, 0.4, 0.6, 0.8; check u = 0.4 (t = 6) by hand:
        // h00 = 0.648, h10 = 0.144, h01 = 0.352, h11 = −0.096
        // 0.648·16 + 0.144·5·7 + 0.352·81 − 0.096·5·19 = 10.368 + 5.04 + 28.512 − 9.12 = 34.8
        assert!((x[6].unwrap()[0] - 34.8).abs() < 1e-12, "{:?}", x[6]);
    }

    #[test]
    fn long_and_edge_gaps_stay_null() {
        let mut x = series(|t| t, 30);
        for i in [0, 1, 10, 11, 12, 13, 14, 15, 29] {
            x[i] = None;
        }
        let st = fill_marker_gaps(&mut x, 5);
        assert_eq!(st, FillStats { gaps_filled: 0, frames_filled: 0, gaps_left: 3, frames_left: 9 });
        assert!(x[0].is_none() && x[12].is_none() && x[29].is_none());
        assert!(x[2].is_some());
    }

    #[test]
    fn dropped_packets_are_found() {
        let mut t: Vec<f64> = (0..100).map(|i| i as f64 * 0.01).collect();
        t.drain(40..43); // three packets lost: interval 0.04 s between samples 39 and 43
        let m = median_dt(&t).unwrap();
        assert!((m - 0.01).abs() < 1e-12);
        assert_eq!(clock_gaps(&t, m, 1.5), vec![39]);
    }
}
