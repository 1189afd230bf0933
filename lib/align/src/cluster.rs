//! The marker-cluster frame (thesis ch. 2): from markers O, X, Y,
//! `x = (X − O)/|X − O|`, `z = x × (Y − O)/|x × (Y − O)|`, `y = z × x`.
//! The cluster is mounted with its axes parallel to the sensor's, so the matrix whose
//! columns are x, y, z (in the lab frame) rotates sensor-frame vectors into the lab frame:
//! it is `ref_q` (sensor → lab).

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// Shortest marker distance and smallest sine of the X–O–Y angle accepted; below them the
/// frame is degenerate (markers merged or collinear) and the frame is `None`.
pub const MIN_DIST_M: f64 = 1e-4;
pub const MIN_SIN: f64 = 1e-3;

/// Rotation matrix (columns: cluster axes in the lab frame) from three marker positions.
pub fn frame(o: [f64; 3], x: [f64; 3], y: [f64; 3]) -> Option<Matrix3<f64>> {
    let o = Vector3::from(o);
    let ox = Vector3::from(x) - o;
    let oy = Vector3::from(y) - o;
    let (nx, ny) = (ox.norm(), oy.norm());
    if !(nx > MIN_DIST_M && ny > MIN_DIST_M) {
        return None;
    }
    let ex = ox / nx;
    let zc = ex.cross(&oy);
    if !(zc.norm() > MIN_SIN * ny) {
        return None;
    }
    let ez = zc.normalize();
    let ey = ez.cross(&ex);
    Some(Matrix3::from_columns(&[ex, ey, ez]))
}

/// `ref_q` from three markers.
pub fn quat(o: [f64; 3], x: [f64; 3], y: [f64; 3]) -> Option<UnitQuaternion<f64>> {
    frame(o, x, y).map(|m| imutraj_math::rot::from_matrix(&m))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_of_a_rotated_cluster_is_the_rotation() {
        // Cluster in its own frame: O at origin, X on the x axis, Y in the x-y plane (not
        // on y: the construction must orthogonalise).
        let q0 = UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -1.1, 0.7));
        let p = Vector3::new(0.2, 1.5, 0.9);
        let place = |v: Vector3<f64>| imutraj_math::rot::a3(&(q0 * v + p));
        let q = quat(
            place(Vector3::zeros()),
            place(Vector3::new(0.08, 0.0, 0.0)),
            place(Vector3::new(0.02, 0.05, 0.0)),
        )
        .unwrap();
        assert!(q.angle_to(&q0) < 1e-12);
    }

    #[test]
    fn axes_follow_the_definition() {
        let m = frame([0.0; 3], [0.0, 2.0, 0.0], [-1.0, 1.0, 0.0]).unwrap();
        // x = +y_lab; z = x × (Y − O) = y × (−x + y) = +z_lab; y = z × x = −x_lab.
        let want = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        assert!((m - want).norm() < 1e-15, "{m}");
    }

    #[test]
    fn degenerate_clusters_have_no_frame() {
        assert!(frame([0.0; 3], [0.0; 3], [0.0, 1.0, 0.0]).is_none());
        assert!(frame([0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]).is_none());
    }
}
