//! Path length and range of motion of one segment.
//!
//! Path length (m) = Σ ‖p(i+1) − p(i)‖ over the low-passed positions (the same 6 Hz filter
//! as the speed, [`super::kinematics`], so that sensor noise does not lengthen the path).
//! Range of motion per axis (m) = max − min of the positions as given, the task-frame ROM
//! that `score` divides its errors by (thesis §3.4).

use super::kinematics::norm;

pub fn path_length_m(pos: &[[f64; 3]]) -> f64 {
    pos.windows(2).map(|w| norm(&[w[1][0] - w[0][0], w[1][1] - w[0][1], w[1][2] - w[0][2]])).sum()
}

pub fn rom_m(pos: &[[f64; 3]]) -> [f64; 3] {
    let mut r = [f64::NAN; 3];
    for (k, out) in r.iter_mut().enumerate() {
        let (lo, hi) =
            pos.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p[k]), hi.max(p[k])));
        if lo.is_finite() {
            *out = hi - lo;
        }
    }
    r
}
