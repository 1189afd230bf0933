//! Quaternion convention shared by every tool (see `docs/schema.md`):
//! `[w, x, y, z]`, unit norm, and `q` named after a frame F rotates sensor-frame vectors
//! into F: `v_F = q ⊗ v_S ⊗ q*`. nalgebra's `UnitQuaternion` uses the same active
//! convention (`q * v`), so the helpers here only convert the array layout.

use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

/// `[w,x,y,z]` → unit quaternion (normalised; a zero quaternion gives identity).
pub fn quat(q: [f64; 4]) -> UnitQuaternion<f64> {
    let raw = Quaternion::new(q[0], q[1], q[2], q[3]);
    if raw.norm() > 0.0 && raw.norm().is_finite() {
        UnitQuaternion::from_quaternion(raw)
    } else {
        UnitQuaternion::identity()
    }
}

/// Unit quaternion → `[w,x,y,z]` with `w >= 0` (one of the two equal representations,
/// chosen so outputs are reproducible).
pub fn arr(q: &UnitQuaternion<f64>) -> [f64; 4] {
    let c = q.quaternion().coords; // nalgebra stores [x, y, z, w]
    let s = if c[3] < 0.0 { -1.0 } else { 1.0 };
    [s * c[3], s * c[0], s * c[1], s * c[2]]
}

pub fn v3(v: [f64; 3]) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

pub fn a3(v: &Vector3<f64>) -> [f64; 3] {
    [v[0], v[1], v[2]]
}

/// Rotate a sensor-frame vector into the frame of `q`.
pub fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    a3(&(quat(q) * v3(v)))
}

/// Quaternion of a rotation matrix whose columns are the sensor axes in the target frame.
pub fn from_matrix(m: &Matrix3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*m))
}

/// Angle between two orientations in radians (0..=π).
pub fn angle_between(a: [f64; 4], b: [f64; 4]) -> f64 {
    quat(a).angle_to(&quat(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn convention_is_active_sensor_to_frame() {
        // 90° about z: sensor x axis points along frame y.
        let h = std::f64::consts::FRAC_PI_4;
        let q = [h.cos(), 0.0, 0.0, h.sin()];
        let v = rotate(q, [1.0, 0.0, 0.0]);
        assert!((v[0]).abs() < 1e-15 && (v[1] - 1.0).abs() < 1e-15 && v[2].abs() < 1e-15);
        assert_eq!(arr(&quat(q)), q);
        let neg = [-q[0], -q[1], -q[2], -q[3]];
        assert!((arr(&quat(neg))[0] - q[0]).abs() < 1e-15);
    }

    #[test]
    fn matrix_columns_are_sensor_axes() {
        let m = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let q = from_matrix(&m);
        let x = q * Vector3::x();
        assert!((x - Vector3::y()).norm() < 1e-12);
    }
}
