//! `imu-import` of binary device files (APDM `.h5`, Axivity `.cwa`): read by their modules,
//! written here as the IMU stream `{"t", "acc", "gyr", "mag"?}`.

use std::io::Write;

use imutraj_core::error::{Error, Result};
use imutraj_core::stream::{Record, Writer};

use crate::ImuOptions;
use crate::imu_csv::Unit;

/// Refuse the CSV-only flags for a binary format.
fn csv_flags_refused(o: &ImuOptions, what: &str) -> Result<()> {
    if o.columns.is_some()
        || o.time.is_some()
        || o.time_unit.is_some()
        || o.rate.is_some()
        || o.regions.is_some()
    {
        return Err(Error::usage(format!(
            "--columns, --time, --time-unit, --rate and --regions do not apply to {what} files"
        )));
    }
    Ok(())
}

/// Factor of a unit override (`--acc-unit g` on a file that stores g, …), 1 without one.
fn factor(u: &Option<String>, f: fn(&str) -> std::result::Result<Unit, String>) -> Result<f64> {
    Ok(u.as_deref().map(f).transpose().map_err(Error::usage)?.map(Unit::factor).unwrap_or(1.0))
}

/// Write samples: `t` s, `acc` and `gyr` (and `mag`) already in SI as the format stores
/// them, times the override factors; a non-finite value is refused with its sample number.
pub fn write<W: Write>(
    o: &ImuOptions,
    name: &str,
    t: &[f64],
    acc: &[[f64; 3]],
    gyr: Option<&[[f64; 3]]>,
    mag: Option<&[[f64; 3]]>,
    out: &mut Writer<W>,
) -> Result<()> {
    let (ka, kg, km) =
        (factor(&o.acc_unit, Unit::acc)?, factor(&o.gyr_unit, Unit::gyr)?, factor(&o.mag_unit, Unit::mag)?);
    for i in 0..t.len() {
        let v3 = |v: &[f64; 3], k: f64, what: &str| -> Result<[f64; 3]> {
            let s = [v[0] * k, v[1] * k, v[2] * k];
            if s.iter().all(|x| x.is_finite()) {
                Ok(s)
            } else {
                Err(Error::data_in(name, format!("sample {}: {what} {v:?} is not finite", i + 1)))
            }
        };
        let mut r = Record::new();
        r.set("t", &t[i]);
        r.set("acc", &v3(&acc[i], ka, "acc")?);
        if let Some(g) = gyr {
            r.set("gyr", &v3(&g[i], kg, "gyr")?);
        }
        if let Some(m) = mag {
            r.set("mag", &v3(&m[i], km, "mag")?);
        }
        out.write(&r)?;
    }
    out.flush()
}

/// APDM Opal `.h5` (see `apdm.rs`).
pub fn apdm<W: Write>(o: &ImuOptions, name: &str, out: &mut Writer<W>) -> Result<()> {
    csv_flags_refused(o, "APDM .h5")?;
    if o.record.is_some() {
        return Err(Error::usage("--record applies to .mat files only"));
    }
    let bytes = std::fs::read(&o.file).map_err(|e| Error::io(name, &e))?;
    let s = crate::apdm::read(name, &bytes, o.sensor.as_deref())?;
    write(o, name, &s.t, &s.acc, Some(&s.gyr), s.mag.as_deref(), out)
}

/// Axivity `.cwa` (see `cwa.rs`); AX3 files have no gyroscope and give records without `gyr`.
pub fn cwa<W: Write>(o: &ImuOptions, name: &str, out: &mut Writer<W>) -> Result<()> {
    csv_flags_refused(o, "Axivity .cwa")?;
    if o.record.is_some() || o.sensor.is_some() {
        return Err(Error::usage("--record and --sensor do not apply to .cwa files"));
    }
    let bytes = std::fs::read(&o.file).map_err(|e| Error::io(name, &e))?;
    let c = crate::cwa::parse(name, &bytes)?;
    write(o, name, &c.t, &c.acc, c.gyr.as_deref(), None, out)
}

/// Roles an IMU channel of a C3D analog block can take.
const ROLES: [&str; 9] = ["acc_x", "acc_y", "acc_z", "gyr_x", "gyr_y", "gyr_z", "mag_x", "mag_y", "mag_z"];

/// The role of an analog label by its name: `ACC_X`, `Accel X`, `IMU1_GYRO_Z`, `GyrZ`, … —
/// letters and digits only, lower case, containing `acc` / `gyr` / `mag` and ending in x/y/z.
fn role_of(label: &str) -> Option<usize> {
    let k: String =
        label.chars().filter(|c| c.is_ascii_alphanumeric()).collect::<String>().to_ascii_lowercase();
    let axis = match k.chars().last()? {
        'x' => 0,
        'y' => 1,
        'z' => 2,
        _ => return None,
    };
    let kind = if k.contains("acc") {
        0
    } else if k.contains("gyr") {
        1
    } else if k.contains("mag") {
        2
    } else {
        return None;
    };
    Some(kind * 3 + axis)
}

/// The IMU channels of a C3D analog block (`imu-import FILE.c3d`): roles found by label
/// (see [`role_of`]) or given by `--columns acc_x=LABEL,…`; values as `mocap-import
/// --analog` computes them (SI for known ANALOG:UNITS, see `c3d::streams::si_unit`; a
/// channel without a known unit is taken as SI, or scaled by `--acc-unit` etc.), `t` =
/// sample index / ANALOG:RATE.
pub fn c3d_analog<W: Write>(o: &ImuOptions, name: &str, out: &mut Writer<W>) -> Result<()> {
    if o.time.is_some() || o.time_unit.is_some() || o.rate.is_some() || o.regions.is_some() {
        return Err(Error::usage("--time, --time-unit, --rate and --regions do not apply to C3D files"));
    }
    if o.record.is_some() || o.sensor.is_some() {
        return Err(Error::usage("--record and --sensor do not apply to C3D files"));
    }
    let f = std::fs::File::open(&o.file).map_err(|e| Error::io(name, &e))?;
    let mut r = crate::c3d::Reader::new(std::io::BufReader::with_capacity(1 << 16, f))
        .map_err(|m| Error::data_in(name, m))?;
    let a = match r.info().analog.clone() {
        Ok(Some(a)) => a,
        Ok(None) => {
            return Err(Error::data_in(name, "the C3D file holds no analog channels (header word 3 is 0)"));
        }
        Err(m) => return Err(Error::data_in(name, m)),
    };
    let mut chan: [Option<usize>; 9] = [None; 9];
    match &o.columns {
        Some(spec) => {
            for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
                let (role, label) = item.split_once('=').ok_or_else(|| {
                    Error::usage(format!("--columns: `{item}` is not ROLE=LABEL (C3D channels are named)"))
                })?;
                let ri = ROLES.iter().position(|x| *x == role.trim()).ok_or_else(|| {
                    Error::usage(format!("--columns: unknown role `{role}` ({})", ROLES.join(", ")))
                })?;
                let ci =
                    a.labels.iter().position(|l| l.eq_ignore_ascii_case(label.trim())).ok_or_else(|| {
                        Error::usage(format!(
                            "--columns: no analog channel `{label}` (the file has: {})",
                            a.labels.join(", ")
                        ))
                    })?;
                chan[ri] = Some(ci);
            }
        }
        None => {
            for (ci, l) in a.labels.iter().enumerate() {
                if let Some(ri) = role_of(l)
                    && chan[ri].is_none()
                {
                    chan[ri] = Some(ci);
                }
            }
        }
    }
    let triple = |k: usize| -> Result<Option<[usize; 3]>> {
        match (chan[3 * k], chan[3 * k + 1], chan[3 * k + 2]) {
            (Some(x), Some(y), Some(z)) => Ok(Some([x, y, z])),
            (None, None, None) => Ok(None),
            _ => Err(Error::data_in(
                name,
                format!(
                    "only some of {}_x/y/z are mapped to analog channels (pass --columns)",
                    ["acc", "gyr", "mag"][k]
                ),
            )),
        }
    };
    let (acc, gyr, mag) = (triple(0)?, triple(1)?, triple(2)?);
    if acc.is_none() && gyr.is_none() {
        return Err(Error::data_in(
            name,
            format!(
                "no accelerometer or gyroscope analog channels found by name (for the markers use mocap-import; or map channels with --columns acc_x=LABEL,…; the file has: {})",
                a.labels.join(", ")
            ),
        ));
    }
    let over =
        [factor(&o.acc_unit, Unit::acc)?, factor(&o.gyr_unit, Unit::gyr)?, factor(&o.mag_unit, Unit::mag)?];
    let scale = |c: usize, k: usize| -> f64 {
        let given = [&o.acc_unit, &o.gyr_unit, &o.mag_unit][k].is_some();
        match crate::c3d::streams::si_unit(&a.units[c]) {
            Some((f, _)) if !given => f,
            _ => over[k],
        }
    };
    let (mut pts, mut v) = (Vec::new(), Vec::new());
    let mut n = 0u64;
    while r.next_frame(&mut pts).map_err(|m| Error::data_in(name, m))? {
        r.analog(&a, &mut v);
        for s in 0..a.samples_per_frame {
            let get = |ix: [usize; 3], k: usize| -> Result<[f64; 3]> {
                let w = ix.map(|c| v[s * a.channels + c] * scale(c, k));
                if w.iter().all(|x| x.is_finite()) {
                    Ok(w)
                } else {
                    Err(Error::data_in(
                        name,
                        format!("analog sample {}: {} {w:?} is not finite", n + 1, ["acc", "gyr", "mag"][k]),
                    ))
                }
            };
            let mut rec = Record::new();
            rec.set("t", &(n as f64 / a.rate));
            if let Some(ix) = acc {
                rec.set("acc", &get(ix, 0)?);
            }
            if let Some(ix) = gyr {
                rec.set("gyr", &get(ix, 1)?);
            }
            if let Some(ix) = mag {
                rec.set("mag", &get(ix, 2)?);
            }
            out.write(&rec)?;
            n += 1;
        }
    }
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::role_of;

    #[test]
    fn roles_by_label() {
        assert_eq!(role_of("IMU_ACC_X"), Some(0));
        assert_eq!(role_of("Accel Z"), Some(2));
        assert_eq!(role_of("GyroY"), Some(4));
        assert_eq!(role_of("imu1.mag.z"), Some(8));
        assert_eq!(role_of("FX1"), None);
        assert_eq!(role_of("EMG1"), None);
    }
}
