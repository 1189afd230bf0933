//! Angular velocity from consecutive rotation matrices (Chardonnens et al. 2012, used by
//! the thesis as eqs. 2.6–2.10): the relative rotation between two frames, expressed in the
//! body (cluster = sensor) frame, is `ΔR = R_aᵀ R_b`; its angle `θ = acos((tr ΔR − 1)/2)` and
//! unit axis `u = (ΔR₃₂ − ΔR₂₃, ΔR₁₃ − ΔR₃₁, ΔR₂₁ − ΔR₁₂)/(2 sin θ)` give
//! `ω = θ·u/(t_b − t_a)` in the sensor frame, like a gyroscope.
//!
//! Decision: we use the central pair `a = k − 1`, `b = k + 1` so `ω_k` belongs to frame k's
//! instant; the forward pair `(k, k+1)` would be half a frame late (5 ms at 100 Hz, more
//! than the 2 ms the alignment must reach). At the ends of a valid run the one-sided pair is
//! used. The angle-axis is computed from the quaternion of ΔR (nalgebra `scaled_axis`),
//! which equals the acos/skew formulas above but stays accurate for small θ.

use nalgebra::UnitQuaternion;

/// `ω_k` (rad/s, body frame) for every frame with a pose and a valid neighbour; `None` elsewhere.
pub fn angular_velocity(t: &[f64], q: &[Option<UnitQuaternion<f64>>]) -> Vec<Option<[f64; 3]>> {
    let n = q.len().min(t.len());
    let get = |i: usize| if i < n { q[i] } else { None };
    (0..n)
        .map(|k| {
            let prev = k.checked_sub(1).and_then(|i| get(i).map(|r| (i, r)));
            let next = get(k + 1).map(|r| (k + 1, r));
            // A frame without its own pose gets no rate (never bridged across a hole).
            let cur = (k, get(k)?);
            let (a, b) = match (prev, next) {
                (Some(a), Some(b)) => (a, b),
                (None, Some(b)) => (cur, b),
                (Some(a), None) => (a, cur),
                (None, None) => return None,
            };
            rate((t[a.0], a.1), (t[b.0], b.1))
        })
        .collect()
}

/// The body-frame rate between two timed poses `a` (earlier) and `b`.
pub fn rate(a: (f64, UnitQuaternion<f64>), b: (f64, UnitQuaternion<f64>)) -> Option<[f64; 3]> {
    let dt = b.0 - a.0;
    if !(dt > 0.0) {
        return None;
    }
    let w = (a.1.inverse() * b.1).scaled_axis() / dt;
    Some([w[0], w[1], w[2]])
}

/// [`angular_velocity`] over frames given from the last to the first (`push(t, q)` for
/// frame k, then k − 1, …): each frame's rate comes out one frame later, when its earlier
/// neighbour is known, with the same pairs and the same arithmetic.
#[derive(Default)]
pub struct Reverse {
    /// Frames k + 1 and k (k waiting for k − 1).
    next: Option<(f64, Option<UnitQuaternion<f64>>)>,
    cur: Option<(f64, Option<UnitQuaternion<f64>>)>,
}

impl Reverse {
    /// Frame k − 1 arrives: returns frame k's rate (`None` outside: no frame waiting yet).
    pub fn push(&mut self, t: f64, q: Option<UnitQuaternion<f64>>) -> Option<Option<[f64; 3]>> {
        let out = self.cur.map(|cur| Self::of(Some((t, q)), cur, self.next));
        self.next = self.cur;
        self.cur = Some((t, q));
        out
    }

    /// After frame 0: its rate.
    pub fn finish(&mut self) -> Option<Option<[f64; 3]>> {
        let out = self.cur.map(|cur| Self::of(None, cur, self.next));
        self.cur = None;
        out
    }

    fn of(
        prev: Option<(f64, Option<UnitQuaternion<f64>>)>,
        cur: (f64, Option<UnitQuaternion<f64>>),
        next: Option<(f64, Option<UnitQuaternion<f64>>)>,
    ) -> Option<[f64; 3]> {
        let c = (cur.0, cur.1?);
        let p = prev.and_then(|(t, q)| q.map(|q| (t, q)));
        let n = next.and_then(|(t, q)| q.map(|q| (t, q)));
        let (a, b) = match (p, n) {
            (Some(a), Some(b)) => (a, b),
            (None, Some(b)) => (c, b),
            (Some(a), None) => (a, c),
            (None, None) => return None,
        };
        rate(a, b)
    }
}

/// Euclidean norm of a 3-vector.
pub fn norm3(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Vector3};

    #[test]
    fn constant_rate_is_recovered_in_the_body_frame() {
        // q(t) = q0 · exp(ω_b t): body-frame rate ω_b constant.
        let wb = Vector3::new(1.2, -0.4, 2.5);
        let q0 = UnitQuaternion::from_scaled_axis(Vector3::new(0.5, 0.1, -0.3));
        let t: Vec<f64> = (0..50).map(|i| i as f64 * 0.01).collect();
        let q: Vec<_> = t.iter().map(|&s| Some(q0 * UnitQuaternion::from_scaled_axis(wb * s))).collect();
        for w in angular_velocity(&t, &q) {
            let w = w.unwrap();
            assert!((Vector3::from(w) - wb).norm() < 1e-9, "{w:?}");
        }
    }

    #[test]
    fn matches_the_acos_and_skew_formulas() {
        // Independent check with the matrix formulas of the module doc on one pair.
        let ra = UnitQuaternion::from_scaled_axis(Vector3::new(0.2, 0.3, -0.1));
        let rb = ra * UnitQuaternion::from_scaled_axis(Vector3::new(0.05, -0.02, 0.08));
        let d: Matrix3<f64> = ra.to_rotation_matrix().matrix().transpose() * rb.to_rotation_matrix().matrix();
        let th = ((d.trace() - 1.0) / 2.0).acos();
        let u = Vector3::new(d[(2, 1)] - d[(1, 2)], d[(0, 2)] - d[(2, 0)], d[(1, 0)] - d[(0, 1)])
            / (2.0 * th.sin());
        let want = u * th / 0.02;
        let w = angular_velocity(&[0.0, 0.02], &[Some(ra), Some(rb)]);
        for v in w {
            assert!((Vector3::from(v.unwrap()) - want).norm() < 1e-9);
        }
    }

    #[test]
    fn central_difference_has_no_half_frame_lag() {
        // Rate ramps linearly about z: ω(t) = c t. Central difference at frame k gives the
        // mean rate over [t_{k−1}, t_{k+1}] = c t_k exactly; the forward pair would give
        // c (t_k + h/2).
        let c = 3.0;
        let t: Vec<f64> = (0..20).map(|i| i as f64 * 0.01).collect();
        let q: Vec<_> = t
            .iter()
            .map(|&s| Some(UnitQuaternion::from_scaled_axis(Vector3::z() * 0.5 * c * s * s)))
            .collect();
        let w = angular_velocity(&t, &q);
        for k in 1..19 {
            assert!((w[k].unwrap()[2] - c * t[k]).abs() < 1e-9);
        }
    }

    #[test]
    fn reverse_order_gives_the_same_bits() {
        let r = |a: f64| Some(UnitQuaternion::from_scaled_axis(Vector3::new(0.3 * a, -a * a, 0.1)));
        let t: Vec<f64> = (0..9).map(|i| i as f64 * 0.01).collect();
        let q = [r(0.0), None, r(0.2), r(0.3), r(0.35), None, None, r(0.7), r(0.8)];
        let want = angular_velocity(&t, &q);
        let mut rv = Reverse::default();
        let mut got = Vec::new();
        for k in (0..9).rev() {
            got.extend(rv.push(t[k], q[k]));
        }
        got.extend(rv.finish());
        got.reverse();
        assert_eq!(got.len(), 9);
        for (g, w) in got.iter().zip(&want) {
            assert_eq!(g.map(|v| v.map(f64::to_bits)), w.map(|v| v.map(f64::to_bits)));
        }
        assert!(want[0].is_none() && want[1].is_none() && want[2].is_some() && want[8].is_some());
    }

    #[test]
    fn lone_frames_and_holes_give_none() {
        let r = Some(UnitQuaternion::identity());
        let w = angular_velocity(&[0.0, 0.1, 0.2, 0.3, 0.4], &[r, None, r, r, None]);
        assert!(w[0].is_none() && w[1].is_none() && w[2].is_some() && w[3].is_some() && w[4].is_none());
    }
}
