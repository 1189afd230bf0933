//! The static period before a task, from which [`crate::valenti`] takes the initial
//! attitude and the gyroscope bias.

use std::collections::VecDeque;

use nalgebra::Vector3;

use crate::Options;
use crate::tool::Sample;

/// One static sample: t, acc, gyr, mag.
type StaticSample = (f64, Vector3<f64>, Vector3<f64>, Option<Vector3<f64>>);

/// The static period before a task: the most recent run of consecutive static samples
/// (‖gyr‖ below the threshold, not saturated, no gap), at most its last `static_max` seconds, provided it
/// ended no more than `static_max` seconds before the task: DynAMoS places a task's onset
/// where Ω crosses its threshold, a little after the wrist starts moving, so the samples
/// just before the task are often already above `static_gyr`.
#[derive(Default)]
pub(crate) struct StaticRun {
    /// The run in progress.
    v: VecDeque<StaticSample>,
    /// The last completed run.
    last: VecDeque<StaticSample>,
}

pub(crate) struct StaticStats {
    pub n: usize,
    pub span: f64,
    pub acc: Option<Vector3<f64>>,
    pub gyr: Vector3<f64>,
    pub mag: Option<Vector3<f64>>,
}

impl StaticRun {
    fn clear(&mut self) {
        self.v.clear();
        self.last.clear();
    }
    /// Add a sample; a moving or saturated one, or a gap before it, ends the run. `slide` drops the
    /// oldest samples beyond `max` seconds (before a task); otherwise the run stops
    /// growing (the leading run of a stream without tasks) and `false` is returned.
    pub fn push(&mut self, s: &Sample, opt: &Options, slide: bool) -> bool {
        if s.gap {
            self.clear();
        }
        if (s.sat && !opt.allow_saturated) || s.gyr.norm() >= opt.static_gyr {
            if !self.v.is_empty() {
                std::mem::swap(&mut self.v, &mut self.last);
                self.v.clear();
            }
            return false;
        }
        if let Some(&(t0, ..)) = self.v.front()
            && s.t - t0 > opt.static_max
        {
            if !slide {
                return false;
            }
            while self.v.front().is_some_and(|f| s.t - f.0 > opt.static_max) {
                self.v.pop_front();
            }
        }
        self.v.push_back((s.t, s.acc, s.gyr, s.mag));
        true
    }
    /// Statistics of the static period before a task starting at `t`.
    pub fn stats(&self, t: f64, static_max: f64) -> StaticStats {
        let run = if !self.v.is_empty() {
            &self.v
        } else if self.last.back().is_some_and(|b| t - b.0 <= static_max) {
            &self.last
        } else {
            &self.v
        };
        let n = run.len();
        let (mut a, mut g, mut m, mut nm) = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros(), 0usize);
        for (_, acc, gyr, mag) in run {
            a += acc;
            g += gyr;
            if let Some(mag) = mag {
                m += mag;
                nm += 1;
            }
        }
        let span = match (run.front(), run.back()) {
            (Some(f), Some(b)) => b.0 - f.0,
            _ => 0.0,
        };
        StaticStats {
            n,
            span,
            acc: (n > 0).then(|| a / n as f64),
            gyr: if n > 0 { g / n as f64 } else { Vector3::zeros() },
            mag: (nm > 0).then(|| m / nm as f64),
        }
    }
}
