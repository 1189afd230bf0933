//! Closed-form attitude from one accelerometer (and magnetometer) reading.
//!
//! Valenti, Dryanovski, Xiao, "Keeping a Good Attitude: A Quaternion-Based Orientation
//! Filter for IMUs and MARGs", Sensors 15(8), 2015, doi:10.3390/s150819302, section 4.1.
//!
//! Valenti writes his quaternions as the orientation of the global frame relative to the
//! local (sensor) frame, `q = q_acc ⊗ q_mag` with `a = q ⊗ [0,0,1] ⊗ q*` (eqs. 18–25
//! for `q_acc`, 26–35 for `q_mag`). The imutraj convention (`docs/schema.md`) is the
//! other direction, sensor → earth, so [`attitude`] returns the conjugate
//! `(q_acc ⊗ q_mag)*`; its tests check numerically that it rotates the measured
//! acceleration onto +z and the horizontal part of the magnetic field onto +x.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// Valenti's accelerometer quaternion `q_acc` (global → local, eq. 25), both hemisphere
/// cases: `a_z ≥ 0` and `a_z < 0` (the second avoids the singularity at `a = [0,0,-1]`).
/// `a` must be non-zero; it is normalised here. Returns `None` for a zero or non-finite
/// vector.
pub fn q_acc(a: &Vector3<f64>) -> Option<UnitQuaternion<f64>> {
    let n = a.norm();
    if !(n > 0.0 && n.is_finite()) {
        return None;
    }
    let (ax, ay, az) = (a[0] / n, a[1] / n, a[2] / n);
    let q = if az >= 0.0 {
        // eq. 25, upper case: [√((az+1)/2), −ay/√(2(az+1)), ax/√(2(az+1)), 0]
        let s = (2.0 * (az + 1.0)).sqrt();
        Quaternion::new(((az + 1.0) / 2.0).sqrt(), -ay / s, ax / s, 0.0)
    } else {
        // eq. 25, lower case: [−ay/√(2(1−az)), √((1−az)/2), 0, ax/√(2(1−az))]
        let s = (2.0 * (1.0 - az)).sqrt();
        Quaternion::new(-ay / s, ((1.0 - az) / 2.0).sqrt(), 0.0, ax / s)
    };
    Some(UnitQuaternion::from_quaternion(q))
}

/// Valenti's magnetometer quaternion `q_mag` (a rotation about z, eq. 35) from the field
/// `l` already expressed in the tilt-compensated frame (`l = R(q_acc)ᵀ m`, eq. 26), both
/// cases `l_x ≥ 0` and `l_x < 0`. `None` when the field has no horizontal component.
pub fn q_mag(l: &Vector3<f64>) -> Option<UnitQuaternion<f64>> {
    let (lx, ly) = (l[0], l[1]);
    let gamma = lx * lx + ly * ly; // Γ, eq. 28
    if !(gamma > 0.0 && gamma.is_finite()) {
        return None;
    }
    let sg = gamma.sqrt();
    let q = if lx >= 0.0 {
        let s = (gamma + lx * sg).sqrt();
        Quaternion::new(s / (2.0 * gamma).sqrt(), 0.0, 0.0, ly / (std::f64::consts::SQRT_2 * s))
    } else {
        let s = (gamma - lx * sg).sqrt();
        Quaternion::new(ly / (std::f64::consts::SQRT_2 * s), 0.0, 0.0, s / (2.0 * gamma).sqrt())
    };
    Some(UnitQuaternion::from_quaternion(q))
}

/// How the heading of [`attitude`] was fixed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Heading {
    /// From the magnetometer: the horizontal field points along +x of the earth frame.
    Mag,
    /// No magnetometer (or a field with no horizontal part): Valenti's `q_acc` alone,
    /// i.e. zero heading in his sense (a rotation with no z component).
    Zero,
}

/// Initial attitude sensor → earth from a mean accelerometer reading `a` (specific force,
/// any unit) and optionally a magnetometer reading `m`. Earth frame: z up, x towards the
/// horizontal magnetic field when `m` is given. `None` when `a` is zero or not finite.
pub fn attitude(a: &Vector3<f64>, m: Option<&Vector3<f64>>) -> Option<(UnitQuaternion<f64>, Heading)> {
    let qa = q_acc(a)?;
    if let Some(m) = m {
        // l = R(q_acc)ᵀ m: the field in the frame that only differs from earth by heading.
        let l = qa.inverse() * m;
        if let Some(qm) = q_mag(&l) {
            return Some(((qa * qm).inverse(), Heading::Mag));
        }
    }
    Some((qa.inverse(), Heading::Zero))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn rand_unit(rng: &mut rand_chacha::ChaCha8Rng) -> Vector3<f64> {
        loop {
            let v = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if v.norm() > 0.1 && v.norm() < 1.0 {
                return v.normalize();
            }
        }
    }

    #[test]
    fn rotates_gravity_onto_up_in_both_hemispheres() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (mut up, mut down) = (0, 0);
        for _ in 0..2000 {
            let a = rand_unit(&mut rng) * 9.81;
            if a[2] >= 0.0 {
                up += 1
            } else {
                down += 1
            }
            let (q, h) = attitude(&a, None).unwrap();
            assert_eq!(h, Heading::Zero);
            let z = q * a;
            assert!((z - Vector3::new(0.0, 0.0, 9.81)).norm() < 1e-12, "{a:?} -> {z:?}");
        }
        assert!(up > 500 && down > 500);
        // The singular points of each case.
        for a in [Vector3::new(0.0, 0.0, -1.0), Vector3::new(0.0, 0.0, 1.0), Vector3::new(1.0, 0.0, 0.0)] {
            let (q, _) = attitude(&a, None).unwrap();
            assert!((q * a - Vector3::z()).norm() < 1e-15);
        }
        assert!(attitude(&Vector3::zeros(), None).is_none());
        assert!(attitude(&Vector3::new(f64::NAN, 0.0, 1.0), None).is_none());
    }

    #[test]
    fn known_values_of_equation_25() {
        // a tilted by θ about x: a = (0, sin θ, cos θ) gives q_acc = rotation of −θ about x
        // (Valenti's global → local); the sensor → earth attitude is +θ about x.
        let th: f64 = 0.3;
        let qa = q_acc(&Vector3::new(0.0, th.sin(), th.cos())).unwrap();
        let c = qa.quaternion();
        assert!((c.w - (th / 2.0).cos()).abs() < 1e-15 && (c.i + (th / 2.0).sin()).abs() < 1e-15);
        // a = −z: lower case gives [0, 1, 0, 0], 180° about x.
        let c = *q_acc(&Vector3::new(0.0, 0.0, -1.0)).unwrap().quaternion();
        assert_eq!([c.w, c.i, c.j, c.k], [0.0, 1.0, 0.0, 0.0]);
    }

    #[test]
    fn magnetometer_fixes_heading_in_both_cases() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let b_lab = Vector3::new(20.0, 0.0, -40.0); // north along x, dipping down
        let (mut neg, mut pos) = (0, 0);
        for _ in 0..2000 {
            let truth = UnitQuaternion::from_scaled_axis(rand_unit(&mut rng) * rng.random_range(0.0..3.1));
            // Sensor readings: earth vectors rotated into the sensor frame.
            let a = truth.inverse() * Vector3::new(0.0, 0.0, 9.81);
            let m = truth.inverse() * b_lab;
            let l = q_acc(&a).unwrap().inverse() * m;
            if l[0] < 0.0 {
                neg += 1
            } else {
                pos += 1
            }
            let (q, h) = attitude(&a, Some(&m)).unwrap();
            assert_eq!(h, Heading::Mag);
            assert!(q.angle_to(&truth) < 1e-9, "{}", q.angle_to(&truth));
        }
        assert!(neg > 300 && pos > 300, "{neg} {pos}");
        // Vertical field: no heading information, falls back to zero heading.
        let (_, h) = attitude(&Vector3::z(), Some(&Vector3::new(0.0, 0.0, 5.0))).unwrap();
        assert_eq!(h, Heading::Zero);
    }
}
