//! Madgwick's gradient-descent orientation filter.
//!
//! S. O. H. Madgwick, A. J. L. Harrison, R. Vaidyanathan, "Estimation of IMU and MARG
//! orientation using a gradient descent algorithm", IEEE ICORR 2011, and the longer 2010
//! report by Madgwick, "An efficient orientation filter for inertial and inertial/magnetic
//! sensor arrays". The equation numbers below are the ones the Python `ahrs` package
//! quotes for the same steps (from the report); they were not re-checked against the
//! ICORR paper. The papers' `^S_E q` with `f = q* ⊗ d ⊗ q − s` is, numerically, the
//! imutraj quaternion sensor → earth (`v_E = q ⊗ v_S ⊗ q*`): the gravity the filter
//! predicts in the sensor frame is `R(q)ᵀ ẑ`, and `q̇ = ½ q ⊗ ω` multiplies body rates on
//! the right.
//!
//! Degenerate inputs (documented in `docs/orient.md`):
//! - an accelerometer reading of zero norm (free fall, a dead axis) or not finite: no
//!   correction step, the gyroscope alone propagates `q` for that sample;
//! - a zero objective `f` or a zero gradient `Jᵀf` (the estimate agrees exactly with the
//!   measurement, or sits exactly on the objective's stationary point 180° away): no
//!   correction step, because the normalised gradient `∇f/‖∇f‖` is undefined there;
//! - a magnetometer reading of zero norm or not finite in the MARG form: the IMU form
//!   is used for that sample (as Madgwick's own code does).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// One filter; `q` is the current estimate sensor → earth.
#[derive(Debug, Clone)]
pub struct Madgwick {
    pub q: Quaternion<f64>,
    /// β of eq. 33 (rad/s): the gyroscope measurement error the correction step absorbs.
    pub beta: f64,
}

/// What one update did (counted for the report).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// Gyroscope plus a correction step.
    Corrected,
    /// Accelerometer norm was zero or not finite: gyroscope only.
    NoAcc,
    /// The objective or its gradient was zero: gyroscope only.
    ZeroGradient,
}

impl Madgwick {
    pub fn new(q0: UnitQuaternion<f64>, beta: f64) -> Self {
        Madgwick { q: *q0.quaternion(), beta }
    }

    /// The current estimate (sensor → earth).
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_quaternion(self.q)
    }

    /// IMU form: gyroscope `w` (rad/s) and accelerometer `a` (any unit), step `dt` s.
    pub fn update_imu(&mut self, w: &Vector3<f64>, a: &Vector3<f64>, dt: f64) -> Step {
        let q = self.q;
        // eq. 12: rate of change from the gyroscope, ½ q ⊗ [0, ω].
        let mut qdot = q * Quaternion::new(0.0, w[0], w[1], w[2]) * 0.5;
        let n = a.norm();
        let step = if n > 0.0 && n.is_finite() {
            let a = a / n;
            let (qw, qx, qy, qz) = (q.w, q.i, q.j, q.k);
            // eq. 25 with d = [0,0,1]: predicted minus measured gravity direction.
            let f = [
                2.0 * (qx * qz - qw * qy) - a[0],
                2.0 * (qw * qx + qy * qz) - a[1],
                2.0 * (0.5 - qx * qx - qy * qy) - a[2],
            ];
            // eq. 26: Jacobian rows; gradient Jᵀ f (eq. 34).
            let g = [
                -2.0 * qy * f[0] + 2.0 * qx * f[1],
                2.0 * qz * f[0] + 2.0 * qw * f[1] - 4.0 * qx * f[2],
                -2.0 * qw * f[0] + 2.0 * qz * f[1] - 4.0 * qy * f[2],
                2.0 * qx * f[0] + 2.0 * qy * f[1],
            ];
            self.apply_gradient(&mut qdot, g)
        } else {
            Step::NoAcc
        };
        self.integrate(qdot, dt);
        step
    }

    /// MARG form (eqs. 31–32, reference direction of the field from eqs. 45–46): `m`
    /// in any unit. Falls back to the IMU form when `m` is zero or not finite.
    pub fn update_marg(&mut self, w: &Vector3<f64>, a: &Vector3<f64>, m: &Vector3<f64>, dt: f64) -> Step {
        let mn = m.norm();
        if !(mn > 0.0 && mn.is_finite()) {
            return self.update_imu(w, a, dt);
        }
        let q = self.q;
        let mut qdot = q * Quaternion::new(0.0, w[0], w[1], w[2]) * 0.5;
        let n = a.norm();
        let step = if n > 0.0 && n.is_finite() {
            let a = a / n;
            let m = m / mn;
            // eq. 45: field in the earth frame h = q ⊗ m ⊗ q*; eq. 46: b = [√(hx²+hy²), 0, hz].
            let h = q * Quaternion::new(0.0, m[0], m[1], m[2]) * q.conjugate();
            let bx = (h.i * h.i + h.j * h.j).sqrt();
            let bz = h.k;
            let (qw, qx, qy, qz) = (q.w, q.i, q.j, q.k);
            let f = [
                2.0 * (qx * qz - qw * qy) - a[0],
                2.0 * (qw * qx + qy * qz) - a[1],
                2.0 * (0.5 - qx * qx - qy * qy) - a[2],
                2.0 * bx * (0.5 - qy * qy - qz * qz) + 2.0 * bz * (qx * qz - qw * qy) - m[0],
                2.0 * bx * (qx * qy - qw * qz) + 2.0 * bz * (qw * qx + qy * qz) - m[1],
                2.0 * bx * (qw * qy + qx * qz) + 2.0 * bz * (0.5 - qx * qx - qy * qy) - m[2],
            ];
            let j: [[f64; 4]; 6] = [
                [-2.0 * qy, 2.0 * qz, -2.0 * qw, 2.0 * qx],
                [2.0 * qx, 2.0 * qw, 2.0 * qz, 2.0 * qy],
                [0.0, -4.0 * qx, -4.0 * qy, 0.0],
                [
                    -2.0 * bz * qy,
                    2.0 * bz * qz,
                    -4.0 * bx * qy - 2.0 * bz * qw,
                    -4.0 * bx * qz + 2.0 * bz * qx,
                ],
                [
                    -2.0 * bx * qz + 2.0 * bz * qx,
                    2.0 * bx * qy + 2.0 * bz * qw,
                    2.0 * bx * qx + 2.0 * bz * qz,
                    -2.0 * bx * qw + 2.0 * bz * qy,
                ],
                [2.0 * bx * qy, 2.0 * bx * qz - 4.0 * bz * qx, 2.0 * bx * qw - 4.0 * bz * qy, 2.0 * bx * qx],
            ];
            let mut g = [0.0; 4];
            for (row, fi) in j.iter().zip(f) {
                for (gk, jk) in g.iter_mut().zip(row) {
                    *gk += jk * fi;
                }
            }
            self.apply_gradient(&mut qdot, g)
        } else {
            Step::NoAcc
        };
        self.integrate(qdot, dt);
        step
    }

    /// eq. 33: q̇ −= β ∇f/‖∇f‖, guarded against a zero (or non-finite) gradient.
    fn apply_gradient(&self, qdot: &mut Quaternion<f64>, g: [f64; 4]) -> Step {
        let gn = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2] + g[3] * g[3]).sqrt();
        if gn > 0.0 && gn.is_finite() {
            let s = self.beta / gn;
            *qdot -= Quaternion::new(g[0] * s, g[1] * s, g[2] * s, g[3] * s);
            Step::Corrected
        } else {
            Step::ZeroGradient
        }
    }

    /// eq. 13 (Euler step) and renormalisation.
    fn integrate(&mut self, qdot: Quaternion<f64>, dt: f64) {
        let q = self.q + qdot * dt;
        let n = q.norm();
        if n > 0.0 && n.is_finite() {
            self.q = q / n;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arr(q: &Quaternion<f64>) -> [f64; 4] {
        [q.w, q.i, q.j, q.k]
    }

    /// Values from the Python `ahrs` package 0.4.0, `Madgwick(gain=0.1).updateIMU` /
    /// `updateMARG` with `dt = 0.01`, computed once:
    /// ```python
    /// from ahrs.filters import Madgwick; import numpy as np
    /// m = Madgwick(gain=0.1, Dt=0.01); q0 = np.array([0.9, 0.1, -0.3, 0.2]); q0 /= np.linalg.norm(q0)
    /// m.updateIMU(q0, np.array([0.3, -0.2, 0.5]), np.array([1.0, 2.0, 9.0]))
    /// m.updateMARG(q0, np.array([0.3, -0.2, 0.5]), np.array([1.0, 2.0, 9.0]), np.array([20.0, -5.0, -40.0]))
    /// ```
    #[test]
    fn matches_ahrs_one_step() {
        let q0 = UnitQuaternion::from_quaternion(Quaternion::new(0.9, 0.1, -0.3, 0.2));
        let w = Vector3::new(0.3, -0.2, 0.5);
        let a = Vector3::new(1.0, 2.0, 9.0);
        let m = Vector3::new(20.0, -5.0, -40.0);
        let mut f = Madgwick::new(q0, 0.1);
        assert_eq!(f.update_imu(&w, &a, 0.01), Step::Corrected);
        let want_imu = AHRS_IMU;
        for (g, e) in arr(&f.q).iter().zip(want_imu) {
            assert!((g - e).abs() < 1e-14, "{:?} vs {want_imu:?}", arr(&f.q));
        }
        let mut f = Madgwick::new(q0, 0.1);
        f.update_marg(&w, &a, &m, 0.01);
        for (g, e) in arr(&f.q).iter().zip(AHRS_MARG) {
            assert!((g - e).abs() < 1e-14, "{:?} vs {AHRS_MARG:?}", arr(&f.q));
        }
    }

    const AHRS_IMU: [f64; 4] =
        [0.9226723494382693, 0.10347408492198368, -0.307865372521672, 0.207816654129823];
    const AHRS_MARG: [f64; 4] =
        [0.9227059545626798, 0.10317557533629633, -0.30805004898771776, 0.2075420183655903];

    #[test]
    fn converges_to_gravity_at_rate_beta() {
        // Start 40° off in tilt; at rest the correction must pull R(q)·a onto +z at the
        // rate β (rad/s), and the IMU form never touches the heading of an upright sensor.
        let truth = UnitQuaternion::from_euler_angles(0.2, -0.4, 1.0);
        let a = truth.inverse() * Vector3::new(0.0, 0.0, 9.81);
        let q0 = UnitQuaternion::from_euler_angles(0.2 + 0.7, -0.4, 1.0);
        let mut f = Madgwick::new(q0, 0.5);
        let err0 = (f.attitude() * a).angle(&Vector3::z());
        for _ in 0..100 {
            f.update_imu(&Vector3::zeros(), &a, 0.01);
        }
        let err1 = (f.attitude() * a).angle(&Vector3::z());
        // The normalised step moves q by β·dt per sample on the unit sphere, i.e. the
        // attitude by 2β·dt: 1 s at β = 0.5 rad/s corrects about 1 rad (err0 ≈ 0.7 rad).
        assert!(err0 > 0.6 && err1 < 0.011, "{err0} {err1}");
        // At the solution it chatters within one step, 2β·dt = 0.01 rad.
        for _ in 0..1000 {
            f.update_imu(&Vector3::zeros(), &a, 0.01);
            assert!((f.attitude() * a).angle(&Vector3::z()) < 0.0101);
        }
    }

    #[test]
    fn degenerate_inputs_are_guarded() {
        let mut f = Madgwick::new(UnitQuaternion::identity(), 0.1);
        assert_eq!(f.update_imu(&Vector3::new(0.0, 0.0, 1.0), &Vector3::zeros(), 0.01), Step::NoAcc);
        // Pure gyroscope step: rotation 0.01 rad about z (Euler step, renormalised).
        let want = UnitQuaternion::from_quaternion(Quaternion::new(1.0, 0.0, 0.0, 0.005));
        assert!(f.attitude().angle_to(&want) < 1e-15);
        let mut f = Madgwick::new(UnitQuaternion::identity(), 0.1);
        assert_eq!(f.update_imu(&Vector3::zeros(), &Vector3::new(0.0, 0.0, 9.81), 0.01), Step::ZeroGradient);
        assert_eq!(f.q, Quaternion::identity());
        // Exactly upside down: f ≠ 0 but Jᵀf = 0 at identity with a = −z.
        assert_eq!(f.update_imu(&Vector3::zeros(), &Vector3::new(0.0, 0.0, -9.81), 0.01), Step::ZeroGradient);
        let nan = Vector3::new(f64::NAN, 0.0, 1.0);
        assert_eq!(f.update_imu(&Vector3::zeros(), &nan, 0.01), Step::NoAcc);
        assert_eq!(
            f.update_marg(&Vector3::zeros(), &Vector3::z(), &Vector3::zeros(), 0.01),
            Step::ZeroGradient
        );
        assert!(f.q.norm().is_finite());
    }
}
