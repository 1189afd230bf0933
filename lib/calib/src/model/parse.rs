//! Reading a calibration file: the imutraj, imucal 2.x and imucal 1.x JSON formats into one
//! [`Calibration`] (the formats are described in the parent module).

use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use serde_json::Value;

use imutraj_core::error::Result;

use super::{Calibration, Format, Unit, bad};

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

/// The header `fit --method stancin` writes (`fit.rs`, `ImutrajFile`): `format`
/// "imutraj-calibration", `format_version` 1, `method` "stancin". A file without `format`
/// is the simulator's `meta.json` (the same keys, no header) and loads as it is; a file
/// that names a format must name this one and version 1, so a future or foreign file is
/// not read by the wrong rules. `method`, when present, must be one `fit` writes.
fn check_imutraj_header(v: &Value, path: &str) -> Result<()> {
    let format = match v.get("format") {
        None | Some(Value::Null) => None,
        Some(Value::String(s)) if s == IMUTRAJ_FORMAT => Some(s),
        Some(other) => {
            return Err(bad(path, format!("`format` {other} is not \"{IMUTRAJ_FORMAT}\"")));
        }
    };
    match v.get("format_version") {
        None | Some(Value::Null) if format.is_some() => {
            return Err(bad(
                path,
                format!("missing `format_version` (\"{IMUTRAJ_FORMAT}\" files are version 1)"),
            ));
        }
        None | Some(Value::Null) => {}
        Some(x) if x.as_u64() == Some(1) => {}
        Some(other) => {
            return Err(bad(path, format!("`format_version` {other} is not supported (version 1)")));
        }
    }
    match v.get("method") {
        None | Some(Value::Null) => {}
        Some(Value::String(s)) if s == "stancin" => {}
        Some(other) => {
            return Err(bad(
                path,
                format!("`method` {other} is not one of an imutraj calibration file (\"stancin\")"),
            ));
        }
    }
    Ok(())
}

/// `format` of an imutraj calibration file.
pub const IMUTRAJ_FORMAT: &str = "imutraj-calibration";

impl Calibration {
    /// Load a calibration file (any of the three formats, detected from its keys). A key
    /// given twice in any object is refused at its line: serde_json alone would keep the
    /// last `acc` and silently replace the matrix.
    pub fn load(path: &Path) -> Result<Calibration> {
        let v: Value = imutraj_core::strict_json::read(path)?;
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
        check_imutraj_header(v, path)?;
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
        // `fit --raw`: the matrices take raw counts (a.u.) in.
        let raw = match v.get("from_unit") {
            None | Some(Value::Null) => false,
            Some(Value::String(s)) if s == "counts" => true,
            Some(x) => {
                return Err(bad(path, format!("`from_unit` must be \"counts\" or absent (SI), got {x}")));
            }
        };
        Ok(Calibration {
            format: Format::Imutraj,
            acc_matrix: mat3(field(acc, "matrix", path)?, "acc.matrix", path)?,
            acc_bias: vec3(field(acc, "bias", path)?, "acc.bias", path)?,
            gyr_matrix: mat3(field(gyr, "matrix", path)?, "gyr.matrix", path)?,
            gyr_bias: vec3(field(gyr, "bias", path)?, "gyr.bias", path)?,
            k_ga,
            mag_hard_iron,
            acc_in: if raw { Unit::Au } else { Unit::MPerS2 },
            gyr_in: if raw { Unit::Au } else { Unit::RadPerS },
            acc_out: Unit::MPerS2,
            gyr_out: Unit::RadPerS,
        })
    }
}
