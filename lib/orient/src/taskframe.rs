//! The task frame (`docs/schema.md`): origin at the position at the task's start, z up,
//! x the horizontal direction of the sensor's x axis at the task's start, y = z × x.
//!
//! Both the IMU orientation and the mocap reference are re-expressed in it with a
//! rotation about the vertical: for an earth-fixed frame E with z up and a sensor
//! attitude `q0` (sensor → E) at the task's start, the heading of the sensor x axis is
//! `ψ = atan2(x_E,y, x_E,x)` with `x_E = q0 ⊗ x̂ ⊗ q0*`, and `r = Rz(−ψ)` maps E onto the
//! task frame: `q_T = r ⊗ q_E`, `p_T = r (p_E − p_E(t0))`.

use nalgebra::{UnitQuaternion, Vector3};

/// Below this horizontal length of the sensor x axis (unit vector), its heading is
/// undefined (x points straight up or down) and no rotation is applied.
pub const VERTICAL_X: f64 = 1e-6;

/// `Rz(−ψ)` for the attitude `q0` (sensor → a z-up frame), or `None` when the sensor x
/// axis is vertical.
pub fn heading_rotation(q0: &UnitQuaternion<f64>) -> Option<UnitQuaternion<f64>> {
    let x = q0 * Vector3::x();
    let h = x[0].hypot(x[1]);
    if h.partial_cmp(&VERTICAL_X) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let psi = x[1].atan2(x[0]);
    Some(UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -psi))
}

/// Heading `ψ` in degrees (for reports), `None` when undefined.
pub fn heading_deg(q0: &UnitQuaternion<f64>) -> Option<f64> {
    let x = q0 * Vector3::x();
    (x[0].hypot(x[1]) > VERTICAL_X).then(|| x[1].atan2(x[0]).to_degrees())
}

/// Task frame of the mocap reference: origin `p0` and rotation from its pose `q0`
/// (sensor → lab, lab z up) at the task's first sample.
#[derive(Debug, Clone, Copy)]
pub struct RefFrame {
    pub p0: Vector3<f64>,
    pub r: UnitQuaternion<f64>,
}

impl RefFrame {
    pub fn new(p0: Vector3<f64>, q0: &UnitQuaternion<f64>) -> Self {
        RefFrame { p0, r: heading_rotation(q0).unwrap_or_else(UnitQuaternion::identity) }
    }

    /// A lab position in the task frame.
    pub fn to_task(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.r * (p - self.p0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sensor_x_becomes_horizontal_plus_x() {
        for (roll, pitch, yaw) in [(0.3, -0.5, 2.0), (-2.5, 1.2, -3.0), (0.0, 0.0, 0.0), (1.0, 1.5, 0.7)] {
            let q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
            let r = heading_rotation(&q).unwrap();
            let x = (r * q) * Vector3::x();
            assert!(x[1].abs() < 1e-12 && x[0] > 0.0, "{x:?}");
            // z stays up: r is a rotation about z only.
            assert!((r * Vector3::z() - Vector3::z()).norm() < 1e-15);
            assert!((heading_deg(&q).unwrap() - yaw.to_degrees()).abs() < 1e-9);
        }
        let up = UnitQuaternion::from_euler_angles(0.0, -std::f64::consts::FRAC_PI_2, 0.0);
        assert!(heading_rotation(&up).is_none());
    }

    #[test]
    fn reference_positions_in_task_frame() {
        // Sensor x points along lab +y: a displacement along lab +y is task +x.
        let q0 = UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let f = RefFrame::new(Vector3::new(1.0, 2.0, 3.0), &q0);
        let p = f.to_task(&Vector3::new(1.0, 2.5, 3.2));
        assert!((p - Vector3::new(0.5, 0.0, 0.2)).norm() < 1e-12, "{p:?}");
        assert_eq!(f.to_task(&Vector3::new(1.0, 2.0, 3.0)), Vector3::zeros());
    }
}
