//! Calibration files and how a calibration is applied.
//!
//! Three file formats load into one [`Calibration`]:
//!
//! * **imutraj** (`"format": "imutraj-calibration"`, written by `fit --method stancin`):
//!   the sensor model of Stančin & Tomažič (2014) as the thesis writes it (eqs. 2.1–2.5),
//!   `q_s = K·V·q + q_0`, stored as `acc {bias, matrix}`, `gyr {bias, matrix}` and an optional
//!   `mag {hard_iron}`, SI units (m/s², rad/s, µT), `matrix` = K·V row by row. The simulator's
//!   `meta.json` uses the same keys, so it loads as the true calibration.
//! * **imucal 2.x** (`"cal_type": "Ferraris"`, `"_format_version": "2.0.0"`, written by
//!   `fit --method ferraris` and by the imucal library): K_a, R_a, b_a, K_g, R_g, K_ga, b_g
//!   with the unit strings of the file.
//! * **imucal 1.x** (no `_format_version`, `gyro_unit` instead of `gyr_unit`; imucal's
//!   `legacy.load_v1_json`): same matrices, no input units (the stream's values are used as
//!   they are).
//!
//! Applying (imucal `FerrarisCalibrationInfo.calibrate`):
//! `acc_cal = R_a⁻¹ K_a⁻¹ (acc − b_a)`, `gyr_cal = R_g⁻¹ K_g⁻¹ (gyr − K_ga·acc_cal − b_g)`.
//! The imutraj model is the same with `K_a·R_a` = `acc.matrix`, `K_g·R_g` = `gyr.matrix` and
//! `K_ga` = `gyr.g_sensitivity` (zero when absent).

use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;
use serde_json::Value;

use imutraj_core::error::{Error, Result};
use imutraj_core::schema::G;

/// Unit of a quantity in a calibration file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Unit {
    /// m/s² (imucal `"m/s^2"`).
    MPerS2,
    /// Standard gravity, 9.81 m/s² (imucal's `grav`).
    G,
    /// deg/s.
    DegPerS,
    /// rad/s.
    RadPerS,
    /// Arbitrary units (raw counts): the stream's values are used as they are.
    Au,
}

impl Unit {
    /// Parse an imucal unit string; `None` for an unknown one.
    pub fn parse(s: &str) -> Option<Unit> {
        Some(match s.trim() {
            "m/s^2" | "m/s²" | "m/s2" | "m s^-2" => Unit::MPerS2,
            "g" => Unit::G,
            "deg/s" | "°/s" | "dps" => Unit::DegPerS,
            "rad/s" => Unit::RadPerS,
            "a.u." | "au" | "a.u" | "counts" => Unit::Au,
            _ => return None,
        })
    }

    /// Value of one of this unit in SI (m/s² or rad/s); 1 for arbitrary units.
    pub fn si(self) -> f64 {
        match self {
            Unit::MPerS2 | Unit::RadPerS | Unit::Au => 1.0,
            Unit::G => G,
            Unit::DegPerS => std::f64::consts::PI / 180.0,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Unit::MPerS2 => "m/s^2",
            Unit::G => "g",
            Unit::DegPerS => "deg/s",
            Unit::RadPerS => "rad/s",
            Unit::Au => "a.u.",
        }
    }

    fn is_acc(self) -> bool {
        matches!(self, Unit::MPerS2 | Unit::G | Unit::Au)
    }

    fn is_gyr(self) -> bool {
        matches!(self, Unit::DegPerS | Unit::RadPerS | Unit::Au)
    }
}

/// Which file a calibration came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Imutraj,
    Imucal2,
    Imucal1,
}

impl Format {
    pub fn name(self) -> &'static str {
        match self {
            Format::Imutraj => "imutraj-calibration 1",
            Format::Imucal2 => "imucal 2.0",
            Format::Imucal1 => "imucal 1.x (legacy)",
        }
    }
}

/// A loaded calibration, in the units of its file: `raw = acc_matrix·cal + acc_bias`,
/// `raw_gyr = gyr_matrix·cal_gyr + k_ga·cal_acc + gyr_bias`.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    pub format: Format,
    /// K_a·R_a (imucal) or K·V (Stančin), raw per calibrated unit.
    pub acc_matrix: Matrix3<f64>,
    pub acc_bias: Vector3<f64>,
    /// K_g·R_g or K·V of the gyroscope.
    pub gyr_matrix: Matrix3<f64>,
    pub gyr_bias: Vector3<f64>,
    /// Gyroscope sensitivity to the calibrated acceleration (imucal K_ga); zero if absent.
    pub k_ga: Matrix3<f64>,
    /// Magnetometer hard-iron offset, µT, subtracted from `mag`.
    pub mag_hard_iron: Option<Vector3<f64>>,
    /// Units of the raw values the file expects (`from_acc_unit`, `from_gyr_unit`).
    pub acc_in: Unit,
    pub gyr_in: Unit,
    /// Units of the calibrated values the file produces (`acc_unit`, `gyr_unit`).
    pub acc_out: Unit,
    pub gyr_out: Unit,
}

fn bad(path: &str, msg: impl Into<String>) -> Error {
    Error::data_in(path, msg)
}

fn mat3(v: &Value, key: &str, path: &str) -> Result<Matrix3<f64>> {
    let rows: [[f64; 3]; 3] = serde_json::from_value(v.clone())
        .map_err(|_| bad(path, format!("`{key}` must be a 3×3 matrix of numbers (3 rows of 3)")))?;
    Ok(Matrix3::from_fn(|i, j| rows[i][j]))
}

fn vec3(v: &Value, key: &str, path: &str) -> Result<Vector3<f64>> {
    let a: [f64; 3] = serde_json::from_value(v.clone())
        .map_err(|_| bad(path, format!("`{key}` must be an array of 3 numbers")))?;
    Ok(Vector3::new(a[0], a[1], a[2]))
}

fn field<'a>(obj: &'a Value, key: &str, path: &str) -> Result<&'a Value> {
    match obj.get(key) {
        None | Some(Value::Null) => Err(bad(path, format!("missing `{key}`"))),
        Some(v) => Ok(v),
    }
}

fn unit(obj: &Value, key: &str, path: &str, default: Unit, acc: bool) -> Result<Unit> {
    match obj.get(key) {
        None | Some(Value::Null) => Ok(default),
        Some(Value::String(s)) => {
            let u = Unit::parse(s).ok_or_else(|| {
                bad(
                    path,
                    format!(
                        "`{key}` = {s:?} is not a unit imu-calibrate knows (m/s^2, g, deg/s, rad/s, a.u.)"
                    ),
                )
            })?;
            if (acc && !u.is_acc()) || (!acc && !u.is_gyr()) {
                return Err(bad(
                    path,
                    format!(
                        "`{key}` = {s:?} is not a unit of {}",
                        if acc { "acceleration" } else { "angular velocity" }
                    ),
                ));
            }
            Ok(u)
        }
        Some(_) => Err(bad(path, format!("`{key}` must be a string"))),
    }
}

/// Smallest/largest singular value below which a matrix counts as singular.
pub const SINGULAR_RCOND: f64 = 1e-10;

// Plausibility bounds of a loaded calibration (issue 10; docs/robustness.md, "Calibration
// plausibility"). Coefficients are compared in SI after the file's unit conversion
// (raw m/s² or rad/s per calibrated m/s² or rad/s); biases and the g-sensitivity as the
// equivalent error of the calibrated output, `M⁻¹·b` and `M_g⁻¹·K_ga`, so that a file in raw
// counts (a.u.) is bounded too. Each bound is one to two orders of magnitude beyond what
// MEMS datasheets give (scale error ≤ 3 %, misalignment ≤ 2°, zero-g offset ≤ 150 mg,
// zero-rate offset ≤ 25 °/s, g-sensitivity ≤ 0.1 °/s/g): only a broken fit, a wrong unit or
// a corrupted file is refused.

/// Sensitivity of every axis (row norm of the matrix, SI) within [1/SCALE_MAX, SCALE_MAX];
/// with raw-count input (`a.u.`, no absolute scale) the axes of one sensor within a factor
/// SCALE_MAX of each other.
pub const SCALE_MAX: f64 = 4.0;
/// Angle between each axis's sensitivity direction (row of V) and the line of its nominal
/// axis. The sign is free: a flipped axis is a convention (imucal's calibration of its
/// annotated session has R_g ≈ −I: the rotations turned the other way), a swapped one is not.
pub const MISALIGNMENT_MAX_DEG: f64 = 30.0;
/// Equivalent accelerometer bias per axis, m/s² (1 g).
pub const ACC_BIAS_MAX: f64 = G;
/// Equivalent gyroscope bias per axis, rad/s (57 °/s).
pub const GYR_BIAS_MAX: f64 = 1.0;
/// Equivalent gyroscope g-sensitivity per entry, (rad/s)/(m/s²) (56 °/s per g).
pub const G_SENSITIVITY_MAX: f64 = 0.1;
/// Magnetometer hard-iron offset per axis, µT (the largest magnetometer ranges).
pub const HARD_IRON_MAX: f64 = 5000.0;

/// Reciprocal condition number (σ_min/σ_max) of a 3×3 matrix; 0 when not finite.
pub fn rcond(m: &Matrix3<f64>) -> f64 {
    if !m.iter().all(|x| x.is_finite()) {
        return 0.0;
    }
    let s = m.singular_values();
    let max = s.max();
    if max > 0.0 { s.min() / max } else { 0.0 }
}

impl Calibration {
    /// Load a calibration file (any of the three formats, detected from its keys).
    pub fn load(path: &Path) -> Result<Calibration> {
        let v: Value = imutraj_core::cli::read_json(path)?;
        Calibration::from_value(&v, &path.display().to_string())
    }

    /// Parse a calibration from JSON; `path` names it in errors.
    pub fn from_value(v: &Value, path: &str) -> Result<Calibration> {
        if !v.is_object() {
            return Err(bad(path, "a calibration file must be a JSON object"));
        }
        let cal = if v.get("cal_type").is_some() || v.get("K_a").is_some() {
            Calibration::from_imucal(v, path)?
        } else if v.get("acc").is_some() {
            Calibration::from_imutraj(v, path)?
        } else {
            return Err(bad(
                path,
                "not a calibration file: expected imucal keys (K_a, R_a, b_a, K_g, R_g, K_ga, b_g) or imutraj keys (acc.matrix, acc.bias, gyr.matrix, gyr.bias)",
            ));
        };
        cal.check(path)?;
        if let Err(why) = cal.plausibility() {
            return Err(bad(path, format!("implausible calibration: {why}")));
        }
        Ok(cal)
    }

    fn from_imucal(v: &Value, path: &str) -> Result<Calibration> {
        let format = match v.get("_format_version") {
            None | Some(Value::Null) => Format::Imucal1,
            Some(Value::String(s)) if s == "2" || s.starts_with("2.") => Format::Imucal2,
            Some(other) => {
                return Err(bad(
                    path,
                    format!(
                        "imucal `_format_version` {other} is not supported (2.x or a 1.x file without it)"
                    ),
                ));
            }
        };
        let m = |k: &str| field(v, k, path).and_then(|x| mat3(x, k, path));
        let b = |k: &str| field(v, k, path).and_then(|x| vec3(x, k, path));
        let (acc_out_key, gyr_out_key) = match format {
            Format::Imucal1 => ("acc_unit", "gyro_unit"),
            _ => ("acc_unit", "gyr_unit"),
        };
        Ok(Calibration {
            format,
            acc_matrix: m("K_a")? * m("R_a")?,
            acc_bias: b("b_a")?,
            gyr_matrix: m("K_g")? * m("R_g")?,
            gyr_bias: b("b_g")?,
            k_ga: m("K_ga")?,
            mag_hard_iron: None,
            acc_in: unit(v, "from_acc_unit", path, Unit::Au, true)?,
            gyr_in: unit(v, "from_gyr_unit", path, Unit::Au, false)?,
            acc_out: unit(v, acc_out_key, path, Unit::MPerS2, true)?,
            gyr_out: unit(v, gyr_out_key, path, Unit::DegPerS, false)?,
        })
    }

    fn from_imutraj(v: &Value, path: &str) -> Result<Calibration> {
        let acc = field(v, "acc", path)?;
        let gyr = field(v, "gyr", path)?;
        let k_ga = match gyr.get("g_sensitivity") {
            None | Some(Value::Null) => Matrix3::zeros(),
            Some(x) => mat3(x, "gyr.g_sensitivity", path)?,
        };
        let mag_hard_iron = match v.get("mag").and_then(|m| m.get("hard_iron")) {
            None | Some(Value::Null) => None,
            Some(x) => Some(vec3(x, "mag.hard_iron", path)?),
        };
        Ok(Calibration {
            format: Format::Imutraj,
            acc_matrix: mat3(field(acc, "matrix", path)?, "acc.matrix", path)?,
            acc_bias: vec3(field(acc, "bias", path)?, "acc.bias", path)?,
            gyr_matrix: mat3(field(gyr, "matrix", path)?, "gyr.matrix", path)?,
            gyr_bias: vec3(field(gyr, "bias", path)?, "gyr.bias", path)?,
            k_ga,
            mag_hard_iron,
            acc_in: Unit::MPerS2,
            gyr_in: Unit::RadPerS,
            acc_out: Unit::MPerS2,
            gyr_out: Unit::RadPerS,
        })
    }

    /// Refuse non-finite values and matrices that do not invert.
    pub fn check(&self, path: &str) -> Result<()> {
        let finite = self
            .acc_bias
            .iter()
            .chain(self.gyr_bias.iter())
            .chain(self.k_ga.iter())
            .chain(self.mag_hard_iron.iter().flat_map(|h| h.iter()))
            .all(|x| x.is_finite());
        if !finite {
            return Err(bad(path, "calibration values must be finite numbers"));
        }
        let names = match self.format {
            Format::Imutraj => ("acc.matrix", "gyr.matrix"),
            _ => ("K_a·R_a", "K_g·R_g"),
        };
        for (m, name) in [(&self.acc_matrix, names.0), (&self.gyr_matrix, names.1)] {
            let rc = rcond(m);
            let inverse_finite = m.try_inverse().is_some_and(|i| i.iter().all(|x| x.is_finite()));
            if rc < SINGULAR_RCOND || !inverse_finite {
                return Err(bad(
                    path,
                    format!(
                        "`{name}` is singular (reciprocal condition number {rc:.1e}, below {SINGULAR_RCOND:.0e}): it cannot be inverted to calibrate"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The first coefficient outside the plausibility bounds (the constants above), said
    /// with its value, its bound and the file's key; `Ok` when all are within.
    // `!(x <= bound)`: a NaN (from inf − inf in a product) must fail the bound, not pass it.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn plausibility(&self) -> std::result::Result<(), String> {
        const AXES: [&str; 3] = ["x", "y", "z"];
        let imutraj = self.format == Format::Imutraj;
        let sensors = [
            (
                "accelerometer",
                if imutraj { ("acc.matrix", "acc.bias") } else { ("K_a·R_a", "b_a") },
                &self.acc_matrix,
                &self.acc_bias,
                self.acc_in,
                self.acc_out,
                ACC_BIAS_MAX,
                "m/s²",
            ),
            (
                "gyroscope",
                if imutraj { ("gyr.matrix", "gyr.bias") } else { ("K_g·R_g", "b_g") },
                &self.gyr_matrix,
                &self.gyr_bias,
                self.gyr_in,
                self.gyr_out,
                GYR_BIAS_MAX,
                "rad/s",
            ),
        ];
        for (sensor, (mkey, bkey), m, b, u_in, u_out, bias_max, unit) in sensors {
            let (k, v) = split_kv(&(m * (u_in.si() / u_out.si())));
            if u_in == Unit::Au {
                let (lo, hi) = (k.min(), k.max());
                if !(hi <= SCALE_MAX * lo) {
                    return Err(format!(
                        "`{mkey}`: the {sensor} axes' scale factors range from {lo:.4e} to {hi:.4e} raw units per {unit}, \
                         more than a factor {SCALE_MAX} apart"
                    ));
                }
            } else {
                for (i, ki) in k.iter().enumerate() {
                    if !(*ki >= 1.0 / SCALE_MAX && *ki <= SCALE_MAX) {
                        return Err(format!(
                            "`{mkey}`: the {sensor} scale factor of axis {} is {ki:.4e} (raw per calibrated {unit}), \
                             outside 1/{SCALE_MAX}..{SCALE_MAX}",
                            AXES[i]
                        ));
                    }
                }
            }
            for i in 0..3 {
                let deg = v[(i, i)].abs().min(1.0).acos().to_degrees();
                if !(deg <= MISALIGNMENT_MAX_DEG) {
                    return Err(format!(
                        "`{mkey}`: the {sensor} axis {} is {deg:.1}° off the line of its nominal axis (more than \
                         {MISALIGNMENT_MAX_DEG}°: swapped axes?)",
                        AXES[i]
                    ));
                }
            }
            let inv = m.try_inverse().unwrap_or_else(Matrix3::zeros);
            let beta = inv * b * u_out.si();
            for (i, x) in beta.iter().enumerate() {
                if !(x.abs() <= bias_max) {
                    return Err(format!(
                        "`{bkey}`: the {sensor} bias of axis {} amounts to {x:.4e} {unit} (at most {bias_max:.3} {unit})",
                        AXES[i]
                    ));
                }
            }
        }
        let inv = self.gyr_matrix.try_inverse().unwrap_or_else(Matrix3::zeros);
        let sens = inv * self.k_ga * (self.gyr_out.si() / self.acc_out.si());
        if let Some(x) = sens.iter().find(|x| !(x.abs() <= G_SENSITIVITY_MAX)) {
            return Err(format!(
                "`{}`: a gyroscope g-sensitivity of {x:.4e} (rad/s)/(m/s²) (at most {G_SENSITIVITY_MAX})",
                if imutraj { "gyr.g_sensitivity" } else { "K_ga" }
            ));
        }
        if let Some(h) = self.mag_hard_iron
            && let Some(x) = h.iter().find(|x| !(x.abs() <= HARD_IRON_MAX))
        {
            return Err(format!("`mag.hard_iron`: an offset of {x:.4e} µT (at most {HARD_IRON_MAX} µT)"));
        }
        Ok(())
    }

    /// A ready-to-run corrector for SI streams (m/s², rad/s in and out).
    pub fn applier(&self) -> Applier {
        // check() proved both matrices invertible; fall back to identity only if a caller
        // skipped it (never on a loaded file).
        let acc_inv = self.acc_matrix.try_inverse().unwrap_or_else(Matrix3::identity);
        let gyr_inv = self.gyr_matrix.try_inverse().unwrap_or_else(Matrix3::identity);
        Applier {
            acc_inv,
            gyr_inv,
            acc_bias: self.acc_bias,
            gyr_bias: self.gyr_bias,
            k_ga: self.k_ga,
            // SI stream value → file input unit: divide by the unit's SI size.
            acc_in: 1.0 / self.acc_in.si(),
            gyr_in: 1.0 / self.gyr_in.si(),
            acc_out: self.acc_out.si(),
            gyr_out: self.gyr_out.si(),
            mag_hard_iron: self.mag_hard_iron,
        }
    }
}

/// The calibration prepared for streaming.
#[derive(Debug, Clone)]
pub struct Applier {
    acc_inv: Matrix3<f64>,
    gyr_inv: Matrix3<f64>,
    acc_bias: Vector3<f64>,
    gyr_bias: Vector3<f64>,
    k_ga: Matrix3<f64>,
    acc_in: f64,
    gyr_in: f64,
    acc_out: f64,
    gyr_out: f64,
    pub mag_hard_iron: Option<Vector3<f64>>,
}

impl Applier {
    /// Calibrate one sample in the file's own units (imucal's `calibrate`):
    /// returns (acc_cal, gyr_cal) in `acc_unit`, `gyr_unit`.
    pub fn apply_file_units(&self, acc: Vector3<f64>, gyr: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let a = self.acc_inv * (acc - self.acc_bias);
        let g = self.gyr_inv * (gyr - self.k_ga * a - self.gyr_bias);
        (a, g)
    }

    /// Calibrate one SI sample (m/s², rad/s), returning SI values.
    pub fn apply_si(&self, acc: [f64; 3], gyr: [f64; 3]) -> ([f64; 3], [f64; 3]) {
        let acc = Vector3::from(acc) * self.acc_in;
        let gyr = Vector3::from(gyr) * self.gyr_in;
        let (a, g) = self.apply_file_units(acc, gyr);
        let a = a * self.acc_out;
        let g = g * self.gyr_out;
        ([a[0], a[1], a[2]], [g[0], g[1], g[2]])
    }

    /// Hard-iron corrected magnetometer sample (µT).
    pub fn apply_mag(&self, mag: [f64; 3]) -> Option<[f64; 3]> {
        self.mag_hard_iron.map(|h| [mag[0] - h[0], mag[1] - h[1], mag[2] - h[2]])
    }
}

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
    pub acc: SensorCal,
    pub gyr: SensorCal,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mag: Option<MagCal>,
    /// Samples used per pose.
    pub samples: PoseCounts,
    pub quality: Quality,
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn ident() -> Value {
        json!([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    }

    #[test]
    fn imutraj_file_round_trip_and_apply() {
        let m = Matrix3::new(1.01, 0.002, -0.003, 0.001, 0.99, 0.004, -0.002, 0.003, 1.02);
        let b = Vector3::new(0.1, -0.2, 0.3);
        let f = ImutrajFile {
            format: "imutraj-calibration",
            format_version: 1,
            method: "stancin",
            gravity: G,
            angle_deg: 360.0,
            acc_bias: "six-mean",
            acc: SensorCal::new(&b, &m),
            gyr: SensorCal::new(&(b * 0.01), &(m * 1.1)),
            mag: Some(MagCal {
                hard_iron: [1.0, 2.0, 3.0],
                field_ut: 50.0,
                rms_residual_ut: 0.0,
                samples: 9,
            }),
            samples: Default::default(),
            quality: Quality {
                acc_static_norm_error_max: 0.0,
                acc_static_noise_rms: 0.0,
                gyr_static_noise_rms: 0.0,
            },
        };
        let v = serde_json::to_value(&f).unwrap();
        let c = Calibration::from_value(&v, "f.json").unwrap();
        assert_eq!(c.format, Format::Imutraj);
        assert!((c.acc_matrix - m).abs().max() < 1e-15);
        // K·V reassembles the matrix.
        let (k, vv) = split_kv(&m);
        assert!((Matrix3::from_diagonal(&k) * vv - m).abs().max() < 1e-15);
        // raw = M·true + b  →  apply gives true back.
        let truth = Vector3::new(0.3, -9.0, 2.0);
        let raw = m * truth + b;
        let ap = c.applier();
        let (a, _) = ap.apply_si([raw[0], raw[1], raw[2]], [0.0; 3]);
        for i in 0..3 {
            assert!((a[i] - truth[i]).abs() < 1e-12);
        }
        assert_eq!(ap.apply_mag([1.0, 2.0, 4.0]), Some([0.0, 0.0, 1.0]));
    }

    #[test]
    fn imucal_units_convert_to_si() {
        // Identity calibration from deg/s raw to deg/s calibrated: an SI stream in rad/s
        // must come out unchanged (converted in and out).
        let v = json!({"K_a": ident(), "R_a": ident(), "b_a": [0,0,0], "K_g": ident(), "R_g": ident(),
            "K_ga": [[0,0,0],[0,0,0],[0,0,0]], "b_g": [1.0, 0, 0], "acc_unit": "m/s^2", "gyr_unit": "deg/s",
            "from_acc_unit": "m/s^2", "from_gyr_unit": "deg/s", "cal_type": "Ferraris", "_format_version": "2.0.0"});
        let c = Calibration::from_value(&v, "c.json").unwrap();
        assert_eq!(c.format, Format::Imucal2);
        let (_, g) = c.applier().apply_si([0.0; 3], [1.0, 0.0, 0.0]);
        // 1 rad/s = 57.2958 deg/s, minus a 1 deg/s bias.
        assert!((g[0] - (1.0 - 1f64.to_radians())).abs() < 1e-12, "{g:?}");
    }

    #[test]
    fn legacy_file_loads() {
        let text = include_str!("../../../testdata/calib/legacy_calibration_pre_2.0.json");
        let v: Value = serde_json::from_str(text).unwrap();
        let c = Calibration::from_value(&v, "legacy.json").unwrap();
        assert_eq!(c.format, Format::Imucal1);
        assert_eq!(
            (c.acc_in, c.gyr_in, c.acc_out, c.gyr_out),
            (Unit::Au, Unit::Au, Unit::MPerS2, Unit::DegPerS)
        );
        // K_a[0][0]·R_a[0][0] from the file.
        assert!((c.acc_matrix[(0, 0)] - 208.0872101632679 * 0.9998620291746435).abs() < 1e-9);
        assert_eq!(c.gyr_bias[2], 0.9629521586931156);
    }

    #[test]
    fn singular_and_malformed_files_are_refused() {
        let v = json!({"acc": {"bias": [0,0,0], "matrix": [[1,0,0],[0,1,0],[1,0,0]]},
                       "gyr": {"bias": [0,0,0], "matrix": ident()}});
        let e = Calibration::from_value(&v, "s.json").unwrap_err();
        assert!(e.to_string().starts_with("s.json: `acc.matrix` is singular"), "{e}");
        assert_eq!(e.exit_code(), 1);
        let v =
            json!({"acc": {"bias": [0,0], "matrix": ident()}, "gyr": {"bias": [0,0,0], "matrix": ident()}});
        assert_eq!(
            Calibration::from_value(&v, "s.json").unwrap_err().to_string(),
            "s.json: `acc.bias` must be an array of 3 numbers"
        );
        let e = Calibration::from_value(&json!({"x": 1}), "s.json").unwrap_err();
        assert!(e.to_string().starts_with("s.json: not a calibration file"), "{e}");
        let v = json!({"K_a": ident(), "R_a": ident(), "b_a": [0,0,0], "K_g": [[0,0,0],[0,1,0],[0,0,1]],
            "R_g": ident(), "K_ga": ident(), "b_g": [0,0,0], "cal_type": "Ferraris", "_format_version": "2.0.0"});
        let e = Calibration::from_value(&v, "s.json").unwrap_err();
        assert!(e.to_string().starts_with("s.json: `K_g·R_g` is singular"), "{e}");
        let v = json!({"K_a": ident(), "cal_type": "Ferraris", "_format_version": "3.0"});
        assert!(Calibration::from_value(&v, "s.json").unwrap_err().to_string().contains("not supported"));
    }

    #[test]
    fn implausible_coefficients_are_refused_with_their_key() {
        let file = |acc_m: Value, acc_b: Value, gyr_m: Value, gyr_b: Value, gs: Value| {
            json!({"acc": {"bias": acc_b, "matrix": acc_m}, "gyr": {"bias": gyr_b, "matrix": gyr_m, "g_sensitivity": gs},
                   "mag": {"hard_iron": [30.0, -20.0, 10.0]}})
        };
        let z = json!([[0, 0, 0], [0, 0, 0], [0, 0, 0]]);
        let ok = file(ident(), json!([0.3, -0.2, 0.1]), ident(), json!([0.01, 0, 0]), z.clone());
        assert!(Calibration::from_value(&ok, "c.json").is_ok());
        let refused = |v: Value, starts: &str| {
            let e = Calibration::from_value(&v, "c.json").unwrap_err();
            assert_eq!(e.exit_code(), 1);
            assert!(e.to_string().starts_with(&format!("c.json: implausible calibration: {starts}")), "{e}");
        };
        // The case found by the property tests: a finite but absurd g-sensitivity.
        let big = json!([[1e308, 0, 0], [0, 0, 0], [0, 0, 0]]);
        refused(file(ident(), json!([0, 0, 0]), ident(), json!([0, 0, 0]), big), "`gyr.g_sensitivity`");
        // Scale factor: 5 raw per true m/s² on y (bounds 1/4..4); 0.2 on z.
        let m5 = json!([[1, 0, 0], [0, 5, 0], [0, 0, 1]]);
        refused(
            file(m5, json!([0, 0, 0]), ident(), json!([0, 0, 0]), z.clone()),
            "`acc.matrix`: the accelerometer scale factor of axis y is 5.0000e0",
        );
        let m02 = json!([[1, 0, 0], [0, 1, 0], [0, 0, 0.2]]);
        refused(
            file(ident(), json!([0, 0, 0]), m02, json!([0, 0, 0]), z.clone()),
            "`gyr.matrix`: the gyroscope scale factor of axis z",
        );
        // Swapped x and y axes: 90° from nominal.
        let sw = json!([[0, 1, 0], [1, 0, 0], [0, 0, 1]]);
        refused(
            file(sw, json!([0, 0, 0]), ident(), json!([0, 0, 0]), z.clone()),
            "`acc.matrix`: the accelerometer axis x is 90.0°",
        );
        // A flipped axis is a sign convention, accepted (see MISALIGNMENT_MAX_DEG).
        let fl = json!([[-1, 0, 0], [0, 1, 0], [0, 0, -1]]);
        assert!(
            Calibration::from_value(
                &file(ident(), json!([0, 0, 0]), fl, json!([0, 0, 0]), z.clone()),
                "c.json"
            )
            .is_ok()
        );
        // Biases: 1.5 g; 2 rad/s.
        refused(
            file(ident(), json!([0, 14.7, 0]), ident(), json!([0, 0, 0]), z.clone()),
            "`acc.bias`: the accelerometer bias of axis y",
        );
        refused(
            file(ident(), json!([0, 0, 0]), ident(), json!([0, 0, -2.0]), z.clone()),
            "`gyr.bias`: the gyroscope bias of axis z",
        );
        let mut v = ok.clone();
        v["mag"]["hard_iron"] = json!([0, 0, 1e6]);
        refused(v, "`mag.hard_iron`");
        // Raw counts (a.u.): no absolute scale, but the axes within a factor 4 of each other;
        // biases bounded through the scale (M⁻¹·b): 2000 counts at 200 counts per m/s² = 10 m/s².
        let k = |a: f64, b: f64, c: f64| json!([[a, 0, 0], [0, b, 0], [0, 0, c]]);
        let imucal = |ka: Value, ba: Value| {
            json!({"K_a": ka, "R_a": ident(), "b_a": ba, "K_g": k(16.0, 16.0, 16.0), "R_g": ident(),
                   "K_ga": z.clone(), "b_g": [1.0, -2.0, 3.0], "acc_unit": "m/s^2", "gyr_unit": "deg/s",
                   "from_acc_unit": "a.u.", "from_gyr_unit": "a.u.", "cal_type": "Ferraris", "_format_version": "2.0.0"})
        };
        assert!(
            Calibration::from_value(&imucal(k(200.0, 210.0, 205.0), json!([50, -40, 30])), "c.json").is_ok()
        );
        refused(
            imucal(k(200.0, 1000.0, 205.0), json!([0, 0, 0])),
            "`K_a·R_a`: the accelerometer axes' scale factors range from 2.0000e2 to 1.0000e3",
        );
        refused(
            imucal(k(200.0, 200.0, 200.0), json!([0, 2000, 0])),
            "`b_a`: the accelerometer bias of axis y amounts to 1.0000e1 m/s²",
        );
        // The shipped imucal files are plausible.
        for text in [
            include_str!("../../../testdata/calib/legacy_calibration_pre_2.0.json"),
            include_str!("../../../testdata/calib/expected_cal_of_annotated_session.json"),
            include_str!("../../../testdata/calib/derived_cal_of_example_ferraris_session_imucal.json"),
        ] {
            let v: Value = serde_json::from_str(text).unwrap();
            Calibration::from_value(&v, "f.json").unwrap();
        }
    }
}

#[cfg(test)]
mod fuzz {
    //! Property tests (issue 10): the calibration-file parser never panics, whatever JSON it
    //! is given, and anything it accepts can be applied without a panic.
    use super::*;
    use proptest::prelude::*;

    const KEYS: &[&str] = &[
        "K_a",
        "R_a",
        "b_a",
        "K_g",
        "R_g",
        "K_ga",
        "b_g",
        "cal_type",
        "_format_version",
        "acc_unit",
        "gyr_unit",
        "gyro_unit",
        "from_acc_unit",
        "from_gyr_unit",
        "acc",
        "gyr",
        "mag",
        "bias",
        "matrix",
        "hard_iron",
        "g_sensitivity",
    ];

    fn json() -> impl Strategy<Value = Value> {
        let leaf = prop_oneof![
            Just(Value::Null),
            any::<bool>().prop_map(Value::Bool),
            prop_oneof![any::<f64>(), -2.0..2.0f64, Just(0.0), Just(1.0)]
                .prop_map(|x| serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)),
            prop_oneof![
                Just("m/s^2".to_owned()),
                Just("deg/s".to_owned()),
                Just("a.u.".to_owned()),
                Just("2.0.0".to_owned()),
                Just("Ferraris".to_owned()),
                "\\PC{0,6}"
            ]
            .prop_map(Value::String),
        ];
        leaf.prop_recursive(4, 64, 6, |inner| {
            prop_oneof![
                prop::collection::vec(inner.clone(), 0..5).prop_map(Value::Array),
                prop::collection::vec((prop::sample::select(KEYS), inner), 0..8)
                    .prop_map(|kv| Value::Object(kv.into_iter().map(|(k, v)| (k.to_owned(), v)).collect())),
            ]
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]
        #[test]
        fn calibration_parser_never_panics(v in json()) {
            if let Ok(c) = Calibration::from_value(&v, "fuzz.json") {
                let ap = c.applier();
                let (a, g) = ap.apply_si([1.0, -2.0, 9.81], [0.1, 0.2, -0.3]);
                prop_assert!(a.iter().chain(g.iter()).all(|x| !x.is_nan()));
            }
        }

        #[test]
        fn well_formed_files_with_any_numbers_never_panic(
            m in prop::array::uniform9(prop_oneof![any::<f64>(), -2.0..2.0f64, Just(0.0)]),
            b in prop::array::uniform3(any::<f64>()),
            x in prop::array::uniform3(any::<f64>()),
        ) {
            let num = |x: f64| serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number);
            let mat = Value::Array((0..3).map(|i| Value::Array((0..3).map(|j| num(m[3 * i + j])).collect())).collect());
            let vec = Value::Array(b.iter().map(|x| num(*x)).collect());
            let v = serde_json::json!({"acc": {"bias": vec, "matrix": mat}, "gyr": {"bias": [0,0,0], "matrix": mat}});
            if let Ok(c) = Calibration::from_value(&v, "fuzz.json") {
                let _ = c.applier().apply_si(x, x);
            }
        }

        #[test]
        fn regions_parser_never_panics(v in json(), n in 0usize..100) {
            let _ = crate::fit::Regions::from_json(&v, n, "r.json");
        }
    }
}
