//! Velocity change inside the static samples that border each dynamic phase: the IMU's own
//! view of the thesis's "residual velocity before and after DynAMoS identified phases"
//! (§3.5, subject 6), the failure of the zero-velocity assumption.
//!
//! Why not the residual at an interval's end ([`crate::velocity::Zupt::max_residual`]): a
//! hand still moving at both bounds of a reach moves the same way at both, so the velocity
//! integrated over the phase is v(offset) − v(onset) ≈ 0 and the residual stays small while
//! the displacement of the missing tails is lost (measured: shrinking every true phase by
//! 0.2 s at both ends leaves the residual's maximum at 0.056 m/s on the tuning split,
//! scripts/zv_check.sh). A hand that moves at a bound must instead accelerate from rest
//! before the onset, or decelerate to rest after the offset, inside samples the phases call
//! static. So the change of velocity ∫ a dt over the static run next to each bound, up to
//! `window_s` long, measures the speed the hand had at that bound; at true rest it is the
//! integral of the orientation and bias error only.

/// Largest velocity change over the static samples next to a dynamic interval's bounds.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RestMotion {
    /// Norm of ∫ a dt over the static run next to a bound, m/s: the largest of the task.
    pub max_mps: f64,
    /// Sample index of that bound (the interval's first or last sample).
    pub at: usize,
    /// Bounds measured (a bound with no static sample beside it is not).
    pub bounds: usize,
}

/// `t` s, `a` m/s² (gravity removed, any fixed frame), `zero[i]`: sample i is static.
/// Each bound of a dynamic interval (a maximal run of `!zero`) is measured over the
/// consecutive static samples beside it, outward, spanning at most `window_s`.
pub fn rest_motion(t: &[f64], a: &[[f64; 3]], zero: &[bool], window_s: f64) -> RestMotion {
    let n = t.len().min(a.len()).min(zero.len());
    let mut out = RestMotion::default();
    let mut measure = |bound: usize, from: usize, step: isize| {
        // Trapezoid from the bound's neighbour `from` outward while static and within the window.
        let (mut v, mut j, mut spanned) = ([0.0; 3], from, false);
        loop {
            let k = j as isize + step;
            if k < 0 || k as usize >= n || !zero[k as usize] || (t[k as usize] - t[from]).abs() > window_s {
                break;
            }
            let k = k as usize;
            let h = 0.5 * (t[k] - t[j]).abs();
            for c in 0..3 {
                v[c] += h * (a[k][c] + a[j][c]);
            }
            (j, spanned) = (k, true);
        }
        if spanned {
            out.bounds += 1;
            let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if s > out.max_mps {
                (out.max_mps, out.at) = (s, bound);
            }
        }
    };
    for (s, e) in crate::velocity::dynamic_intervals(&zero[..n]) {
        if s > 0 {
            measure(s, s - 1, -1);
        }
        if e + 1 < n {
            measure(e, e + 1, 1);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hand that decelerates uniformly from v0 to rest over 0.3 s after the labelled offset
    /// gains exactly −v0 in the static window; at rest the window gains nothing.
    #[test]
    fn measures_the_speed_at_a_bound() {
        let dt = 0.01;
        let t: Vec<f64> = (0..300).map(|i| i as f64 * dt).collect();
        // static 0..100, dynamic 100..200, static 200..300
        let zero: Vec<bool> = (0..300).map(|i| !(100..200).contains(&i)).collect();
        let v0 = 0.12;
        let a: Vec<[f64; 3]> = t
            .iter()
            .map(|&s| if (2.0..2.3).contains(&s) { [0.0, -v0 / 0.3, 0.0] } else { [0.0; 3] })
            .collect();
        let r = rest_motion(&t, &a, &zero, 0.5);
        assert_eq!(r.bounds, 2);
        // Integrated from the first static sample, 200: 29 full trapezoid steps and a half.
        let want = v0 * (0.29 + 0.005) / 0.3;
        assert!((r.max_mps - want).abs() < 1e-9, "{} vs {want}", r.max_mps);
        assert_eq!(r.at, 199);
        let still = rest_motion(&t, &vec![[0.0; 3]; 300], &zero, 0.5);
        assert_eq!(still.max_mps, 0.0);
    }

    /// The window stops at another phase and at `window_s`; a constant bias b gives b·W.
    #[test]
    fn window_is_bounded() {
        let dt = 0.01;
        let t: Vec<f64> = (0..400).map(|i| i as f64 * dt).collect();
        let zero: Vec<bool> =
            (0..400).map(|i| !((100..150).contains(&i) || (170..300).contains(&i))).collect();
        let b = 0.02;
        let a = vec![[b, 0.0, 0.0]; 400];
        let r = rest_motion(&t, &a, &zero, 0.5);
        assert_eq!(r.bounds, 4);
        // Longest static run beside a bound spans 0.5 s (before 100, after 299).
        assert!((r.max_mps - b * 0.5).abs() < 1e-12, "{}", r.max_mps);
        // The 0.2 s gap between the two phases is shorter: it gives b·0.19.
        let short = rest_motion(&t[100..300], &a[100..300], &zero[100..300], 0.5);
        assert!((short.max_mps - b * 0.19).abs() < 1e-12, "{}", short.max_mps);
    }
}
