//! Zero-velocity update: velocity integrated only inside dynamic intervals and forced to
//! zero where the sensor is known (labels) or detected (Skog detectors) to be at rest.
//!
//! A dynamic interval is a maximal run of samples that are not zero-velocity. Its
//! velocity starts from zero at the zero-velocity sample just before it (or at the
//! task's first sample, where the hand is at rest) and is the cumulative trapezoid of the
//! acceleration from there. With linear drift removal, the velocity the integration would
//! reach at the next zero-velocity sample (the residual, which should be zero) is removed
//! linearly in time over the interval (Foxlin 2005 and most ZUPT pedestrian navigation
//! uses this; the thesis does not).

/// Result of [`velocity`].
#[derive(Debug, Clone, Default)]
pub struct Zupt {
    pub vel: Vec<[f64; 3]>,
    /// Number of dynamic intervals.
    pub intervals: usize,
    /// Largest norm of the residual velocity at an interval's end, m/s (before removal).
    pub max_residual: f64,
    /// Sample index of the interval end where [`Zupt::max_residual`] was reached.
    pub max_residual_at: usize,
    /// Intervals that reach the end without a zero-velocity sample after them.
    pub open_intervals: usize,
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// The dynamic intervals of `zero` (`zero[i]`: sample i is at rest): each maximal run of
/// moving samples as its first and last index, in order.
pub fn dynamic_intervals(zero: &[bool]) -> impl Iterator<Item = (usize, usize)> + '_ {
    let n = zero.len();
    let mut i = 0;
    std::iter::from_fn(move || {
        while i < n && zero[i] {
            i += 1;
        }
        if i == n {
            return None;
        }
        let s = i;
        while i + 1 < n && !zero[i + 1] {
            i += 1;
        }
        i += 1;
        Some((s, i - 1))
    })
}

/// Velocity with zero-velocity updates. `zero[i]`: sample i is at rest. `end_at_rest`:
/// the last sample is known to be at rest (a task ends at the offset of its phase 4), so
/// an interval that reaches it has its residual there. `linear`: remove the residual
/// linearly over each interval.
pub fn velocity(t: &[f64], a: &[[f64; 3]], zero: &[bool], linear: bool, end_at_rest: bool) -> Zupt {
    let n = t.len().min(a.len()).min(zero.len());
    let mut out = Zupt { vel: vec![[0.0; 3]; n], ..Zupt::default() };
    // Interval [s, e]; anchor (v = 0) at s-1, or at s for the first sample.
    for (s, e) in dynamic_intervals(&zero[..n]) {
        let anchor = s.saturating_sub(1);
        let mut v = [0.0; 3];
        for j in s.max(1)..=e {
            let h = 0.5 * (t[j] - t[j - 1]);
            for k in 0..3 {
                v[k] += h * (a[j][k] + a[j - 1][k]);
            }
            out.vel[j] = v;
        }
        if s == 0 {
            out.vel[0] = [0.0; 3];
        }
        out.intervals += 1;
        // Residual at the next zero-velocity sample, or at the end if it is at rest.
        let end = if e + 1 < n {
            let h = 0.5 * (t[e + 1] - t[e]);
            Some((
                e + 1,
                [
                    v[0] + h * (a[e + 1][0] + a[e][0]),
                    v[1] + h * (a[e + 1][1] + a[e][1]),
                    v[2] + h * (a[e + 1][2] + a[e][2]),
                ],
            ))
        } else if end_at_rest {
            Some((e, v))
        } else {
            out.open_intervals += 1;
            None
        };
        if let Some((k, r)) = end {
            if norm(r) > out.max_residual {
                (out.max_residual, out.max_residual_at) = (norm(r), k);
            }
            let span = t[k] - t[anchor];
            if linear && span > 0.0 {
                for j in s..=e {
                    let f = (t[j] - t[anchor]) / span;
                    for (v, rc) in out.vel[j].iter_mut().zip(r) {
                        *v -= rc * f;
                    }
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocity_is_zero_at_rest_and_integrated_between() {
        // Constant acceleration 1 on x while moving, samples every 0.1 s.
        let t: Vec<f64> = (0..10).map(|i| i as f64 * 0.1).collect();
        let zero = [true, true, false, false, false, true, true, false, false, true];
        let a = vec![[1.0, 0.0, -2.0]; 10];
        let z = velocity(&t, &a, &zero, false, false);
        let vx: Vec<f64> = z.vel.iter().map(|v| v[0]).collect();
        let want = [0.0, 0.0, 0.1, 0.2, 0.3, 0.0, 0.0, 0.1, 0.2, 0.0];
        for (g, w) in vx.iter().zip(want) {
            assert!((g - w).abs() < 1e-12, "{vx:?}");
        }
        assert_eq!(z.intervals, 2);
        assert!((z.max_residual - 0.4 * 5f64.sqrt()).abs() < 1e-12, "{}", z.max_residual);
        assert!((z.vel[3][2] + 0.4).abs() < 1e-12);
    }

    #[test]
    fn linear_removal_zeroes_the_residual() {
        // Acceleration with a constant bias b over a true motion that starts and ends at
        // rest: a = a_true + b. The residual is b·T and linear removal gives back exactly
        // the true velocity (the bias' velocity error b·(t − t0) is linear in time).
        let n = 101;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
        let bias = 0.3;
        let a: Vec<[f64; 3]> = t
            .iter()
            .map(|&s| {
                let w = 2.0 * std::f64::consts::PI;
                [w * (w * s).cos() + bias, 0.0, 0.0] // true v = sin(2πs): zero at 0 and 1 s
            })
            .collect();
        let mut zero = vec![false; n];
        zero[0] = true;
        let z = velocity(&t, &a, &zero, true, true);
        for (s, v) in t.iter().zip(&z.vel) {
            let truth = (2.0 * std::f64::consts::PI * s).sin();
            assert!((v[0] - truth).abs() < 2e-3, "{s}: {} {truth}", v[0]);
        }
        assert!(z.vel[n - 1][0].abs() < 1e-12);
        assert!((z.max_residual - bias).abs() < 2e-3);
        let open = velocity(&t, &a, &zero, true, false);
        assert_eq!(open.open_intervals, 1);
        assert!((open.vel[n - 1][0] - bias).abs() < 2e-3);
    }
}
