//! The calibration files `fit` writes: imucal 2.0 (`--method ferraris`) and imutraj
//! (`--method stancin`), with their key order.

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

use super::Unit;

fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [[m[(0, 0)], m[(0, 1)], m[(0, 2)]], [m[(1, 0)], m[(1, 1)], m[(1, 2)]], [m[(2, 0)], m[(2, 1)], m[(2, 2)]]]
}

fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v[0], v[1], v[2]]
}

/// An imucal 2.0 `FerrarisCalibrationInfo` file, keys in imucal's order, nothing else (imucal
/// refuses unknown keys), so `imucal.load_calibration_info` reads what `fit` writes.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ImucalFile {
    pub acc_unit: String,
    pub gyr_unit: String,
    pub from_acc_unit: String,
    pub from_gyr_unit: String,
    pub comment: Option<String>,
    #[serde(rename = "K_a")]
    pub k_a: [[f64; 3]; 3],
    #[serde(rename = "R_a")]
    pub r_a: [[f64; 3]; 3],
    pub b_a: [f64; 3],
    #[serde(rename = "K_g")]
    pub k_g: [[f64; 3]; 3],
    #[serde(rename = "R_g")]
    pub r_g: [[f64; 3]; 3],
    #[serde(rename = "K_ga")]
    pub k_ga: [[f64; 3]; 3],
    pub b_g: [f64; 3],
    pub cal_type: String,
    #[serde(rename = "_format_version")]
    pub format_version: String,
}

impl ImucalFile {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        k_a: &Matrix3<f64>,
        r_a: &Matrix3<f64>,
        b_a: &Vector3<f64>,
        k_g: &Matrix3<f64>,
        r_g: &Matrix3<f64>,
        k_ga: &Matrix3<f64>,
        b_g: &Vector3<f64>,
        from_acc: Unit,
        from_gyr: Unit,
        comment: Option<String>,
    ) -> ImucalFile {
        ImucalFile {
            acc_unit: Unit::MPerS2.name().into(),
            gyr_unit: Unit::DegPerS.name().into(),
            from_acc_unit: from_acc.name().into(),
            from_gyr_unit: from_gyr.name().into(),
            comment,
            k_a: rows(k_a),
            r_a: rows(r_a),
            b_a: arr(b_a),
            k_g: rows(k_g),
            r_g: rows(r_g),
            k_ga: rows(k_ga),
            b_g: arr(b_g),
            cal_type: "Ferraris".into(),
            format_version: "2.0.0".into(),
        }
    }
}

/// One sensor of an imutraj calibration file: `raw = matrix·true + bias`, `matrix = K·V`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SensorCal {
    /// q_0 of Stančin's model: m/s² (acc) or rad/s (gyr).
    pub bias: [f64; 3],
    /// K·V, row by row (dimensionless).
    pub matrix: [[f64; 3]; 3],
    /// Diagonal of K: the sensitivity of each axis (norm of each row of K·V).
    pub scale: [f64; 3],
    /// V: each row the unit sensitivity direction of one sensor axis.
    pub misalignment: [[f64; 3]; 3],
}

impl SensorCal {
    /// Split K·V into K (row norms) and V (unit rows).
    pub fn new(bias: &Vector3<f64>, kv: &Matrix3<f64>) -> SensorCal {
        let (k, v) = split_kv(kv);
        SensorCal { bias: arr(bias), matrix: rows(kv), scale: arr(&k), misalignment: rows(&v) }
    }
}

/// K = diag(row norms of M), V = K⁻¹·M (Stančin's decomposition; imucal's K_a, R_a).
pub fn split_kv(m: &Matrix3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    let k = Vector3::from_fn(|i, _| m.row(i).norm());
    let v = Matrix3::from_fn(|i, j| if k[i] > 0.0 { m[(i, j)] / k[i] } else { 0.0 });
    (k, v)
}

/// Magnetometer part of an imutraj calibration file.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct MagCal {
    /// Hard-iron offset, µT (centre of the sphere the raw samples lie on).
    pub hard_iron: [f64; 3],
    /// Radius of that sphere: the local field strength, µT.
    pub field_ut: f64,
    /// RMS distance of the samples from the sphere, µT.
    pub rms_residual_ut: f64,
    /// Samples used.
    pub samples: usize,
}

/// Fit diagnostics stored with an imutraj calibration.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Quality {
    /// max over the six poses of | ‖calibrated static mean‖ − g |, m/s².
    pub acc_static_norm_error_max: f64,
    /// RMS over the static samples of the calibrated accelerometer noise, m/s².
    pub acc_static_noise_rms: f64,
    /// RMS over the static samples of ‖ω − ω_0‖ (noise and bias drift), rad/s.
    pub gyr_static_noise_rms: f64,
}

/// Samples per pose, in the order of the session.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct PoseCounts {
    #[serde(rename = "x+")]
    pub xp: usize,
    #[serde(rename = "x-")]
    pub xn: usize,
    #[serde(rename = "y+")]
    pub yp: usize,
    #[serde(rename = "y-")]
    pub yn: usize,
    #[serde(rename = "z+")]
    pub zp: usize,
    #[serde(rename = "z-")]
    pub zn: usize,
    pub rot_x: usize,
    pub rot_y: usize,
    pub rot_z: usize,
}

/// The imutraj calibration file (`fit --method stancin`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ImutrajFile {
    pub format: &'static str,
    pub format_version: u32,
    pub method: &'static str,
    pub gravity: f64,
    pub angle_deg: f64,
    /// Accelerometer bias estimate: "six-mean" (thesis) or "norm" (`--acc-bias norm`).
    pub acc_bias: &'static str,
    /// `"counts"`: the session was in raw sensor counts (`fit --raw`), so the matrices map
    /// counts to m/s² and rad/s; absent: SI in (m/s², rad/s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub from_unit: Option<&'static str>,
    pub acc: SensorCal,
    pub gyr: SensorCal,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mag: Option<MagCal>,
    /// Samples used per pose.
    pub samples: PoseCounts,
    pub quality: Quality,
}
