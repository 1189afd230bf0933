//! Hand velocity, acceleration and jerk of one task from its position trajectory.
//!
//! Why this differentiation: positions are low-passed once over the whole task with the
//! thesis's mocap filter, a zero-phase 2nd-order Butterworth at 6 Hz (thesis §3.2, the same
//! filter `vicon-align` applies to the markers, `lib/align/src/options.rs`), then
//! differentiated by central differences (`(p[i+1] − p[i−1]) / (t[i+1] − t[i−1])`,
//! one-sided at the ends). The mocap reference is already filtered so for it the second
//! pass changes little; the IMU estimates are double integrals of 100 Hz accelerations and
//! pass the same filter so that both sources are differentiated identically (a jerk-based
//! outcome is sensitive to the differentiator, and an agreement study must not compare two
//! differentiators). Differentiating the whole task before cutting it into phases keeps the
//! filter's and the differences' edge effects at the task's ends, in its static holds, and
//! out of the phases.

use imutraj_math::filter::Lowpass;

/// Cut-off of the position low-pass (Hz), thesis §3.2.
pub const CUTOFF_HZ: f64 = 6.0;
/// Butterworth order before the forward-backward pass.
pub const ORDER: usize = 2;

/// Sample-wise kinematics of one task.
#[derive(Debug, Clone)]
pub struct Kinematics {
    /// Time (s).
    pub t: Vec<f64>,
    /// Positions as given (m), for the ranges of motion.
    pub pos: Vec<[f64; 3]>,
    /// Low-passed positions (m), for the path length.
    pub pos_f: Vec<[f64; 3]>,
    /// Velocity (m/s), acceleration (m/s²), jerk (m/s³).
    pub vel: Vec<[f64; 3]>,
    pub acc: Vec<[f64; 3]>,
    pub jerk: Vec<[f64; 3]>,
    /// ‖vel‖ (m/s).
    pub speed: Vec<f64>,
    /// Whether the low-pass ran (a task shorter than the filter's minimum is differentiated
    /// unfiltered).
    pub filtered: bool,
}

/// Central differences of `x` against `t` (one-sided at the ends); `t` strictly increasing.
pub fn gradient(t: &[f64], x: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let n = x.len();
    let mut d = vec![[0.0; 3]; n];
    if n < 2 {
        return d;
    }
    for (i, di) in d.iter_mut().enumerate() {
        let (a, b) = if i == 0 {
            (0, 1)
        } else if i == n - 1 {
            (n - 2, n - 1)
        } else {
            (i - 1, i + 1)
        };
        let dt = t[b] - t[a];
        *di = [0, 1, 2].map(|k| (x[b][k] - x[a][k]) / dt);
    }
    d
}

/// Median sampling interval (s) of `t`.
pub fn median_dt(t: &[f64]) -> f64 {
    let mut dts: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if dts.is_empty() {
        return f64::NAN;
    }
    dts.sort_by(f64::total_cmp);
    dts[dts.len() / 2]
}

pub fn norm(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Kinematics of positions `pos` at times `t`; `lowpass` false skips the filter (tests of
/// analytic profiles).
pub fn kinematics(t: &[f64], pos: &[[f64; 3]], lowpass: bool) -> Kinematics {
    let fs = 1.0 / median_dt(t);
    let lp = if lowpass { Lowpass::butter(ORDER, CUTOFF_HZ, fs).ok() } else { None };
    let (pos_f, filtered) = match lp.and_then(|lp| lp.filtfilt3(pos).ok()) {
        Some(p) => (p, true),
        None => (pos.to_vec(), false),
    };
    let vel = gradient(t, &pos_f);
    let acc = gradient(t, &vel);
    let jerk = gradient(t, &acc);
    let speed = vel.iter().map(norm).collect();
    Kinematics { t: t.to_vec(), pos: pos.to_vec(), pos_f, vel, acc, jerk, speed, filtered }
}
