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
