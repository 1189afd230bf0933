//! Bodies of `imu-calibrate fit` and `imu-calibrate apply`. The fit's warnings go to the
//! caller's `diag` sink, also when the fit is then refused (so they explain the refusal).

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::Serialize;

use super::fit::{
    AccBias, FitOptions, Integration, Pose, Regions, Session, fit_ferraris, fit_stancin, rate_from_t,
};
use super::model::{Calibration, Unit};
use imutraj_core::cli;
use imutraj_core::error::{Error, Result};
use imutraj_core::schema::{ACC, G, GYR, MAG, POSE, SAT, T};

/// Calibration method of `fit`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Method {
    /// Stančin & Tomažič 2014 (thesis eqs. 2.1–2.5); writes an imutraj calibration
    Stancin,
    /// Ferraris et al. 1995 as the imucal library computes it; writes an imucal 2.0 file
    Ferraris,
}

/// Flags of `imu-calibrate fit`.
#[derive(Debug, Clone)]
pub struct FitArgs {
    pub method: Method,
    pub regions: Option<PathBuf>,
    pub angle_deg: f64,
    pub rate_hz: Option<f64>,
    pub acc_bias: AccBias,
    /// The session is in raw counts (issue 20 item 4): the file says so and `apply` takes counts.
    pub raw: bool,
    pub out: PathBuf,
}

/// `fit`: read a calibration session (`input`, `None` = stdin), write the calibration file;
/// warnings about the fit to `diag`.
pub fn fit(input: Option<&Path>, a: &FitArgs, diag: &mut dyn FnMut(&str)) -> Result<()> {
    if !a.angle_deg.is_finite() || a.angle_deg == 0.0 {
        return Err(Error::usage("--angle must be a non-zero number of degrees"));
    }
    if let Some(r) = a.rate_hz
        && !(r.is_finite() && r > 0.0)
    {
        return Err(Error::usage("--rate must be a positive number of Hz"));
    }
    let mut reader = cli::reader(input)?;
    let name = cli::input_name(input);
    let mut s = Session::default();
    let mut labels = Vec::new();
    while let Some(rec) = reader.next_record()? {
        let at = |m: String| Error::data_at(name.clone(), rec.line_no, m);
        s.t.push(rec.f64(T).map_err(at)?);
        s.acc.push(Vector3::from(rec.vec3(ACC).map_err(at)?));
        s.gyr.push(Vector3::from(rec.vec3(GYR).map_err(at)?));
        s.mag.push(rec.vec3_opt(MAG).map_err(at)?.map(Vector3::from));
        if a.regions.is_none() {
            let pose = match rec.get::<String>(POSE).map_err(at)? {
                None => None,
                Some(p) => Some(Pose::parse(&p).ok_or_else(|| {
                    at(format!("unknown pose {p:?} (expected x+ x- y+ y- z+ z- rot_x rot_y rot_z)"))
                })?),
            };
            labels.push(pose);
        }
    }
    if s.is_empty() {
        return Err(Error::data_in(name, "no samples"));
    }
    let regions = match &a.regions {
        Some(p) => Regions::from_json(&cli::read_json(p)?, s.len(), &p.display().to_string())?,
        None => Regions::from_labels(&labels),
    };
    let integration = a.rate_hz.map_or(Integration::Timestamps, Integration::Rate);
    let opt = FitOptions { angle_deg: a.angle_deg, integration, gravity: G, acc_bias: a.acc_bias };
    let warnings = match a.method {
        Method::Stancin => {
            let (mut file, w) = fit_stancin(&s, &regions, &opt).map_err(|e| e.in_input(name.clone()))?;
            file.from_unit = a.raw.then_some("counts");
            write_fit(&a.out, &file, &w, &name, diag)?;
            w
        }
        Method::Ferraris => {
            let rate = a.rate_hz.or_else(|| rate_from_t(&s.t));
            let comment = format!(
                "imu-calibrate fit --method ferraris on {name}: {} samples, rate {} Hz, angle {} deg, gravity {G} m/s^2, regions {}",
                s.len(),
                rate.map_or("?".to_owned(), |r| format!("{r}")),
                a.angle_deg,
                a.regions.as_ref().map_or("from `pose`".to_owned(), |p| p.display().to_string()),
            );
            let (acc_in, gyr_in) = if a.raw { (Unit::Au, Unit::Au) } else { (Unit::MPerS2, Unit::RadPerS) };
            let (file, w) = fit_ferraris(&s, &regions, &opt, acc_in, gyr_in, Some(comment))
                .map_err(|e| e.in_input(name.clone()))?;
            write_fit(&a.out, &file, &w, &name, diag)?;
            w
        }
    };
    for w in &warnings {
        diag(w);
    }
    Ok(())
}

/// Write a fitted calibration, unless `apply` would refuse to load it (singular, or outside
/// the plausibility bounds of `Calibration::plausibility`): then the fit's warnings and the
/// reason are printed and nothing is written (exit 1). A fit that bad comes from wrong pose
/// labels or regions, a sensor that moved during a static pose, or a wrong --angle.
fn write_fit<T: Serialize>(
    out: &Path,
    file: &T,
    warnings: &[String],
    input: &str,
    diag: &mut dyn FnMut(&str),
) -> Result<()> {
    let v = serde_json::to_value(file).map_err(|e| Error::data_in(input, e.to_string()))?;
    if let Err(e) = Calibration::from_value(&v, &out.display().to_string()) {
        for w in warnings {
            diag(w);
        }
        return Err(Error::data_in(
            input,
            format!(
                "the fitted calibration would be refused by apply, so {} is not written: {} \
                 (check the pose labels or --regions, that the sensor was still in each pose, and --angle)",
                out.display(),
                e.msg
            ),
        ));
    }
    cli::write_json(out, file)
}

/// Flags of `imu-calibrate apply`.
#[derive(Debug, Clone)]
pub struct ApplyArgs {
    pub cal: PathBuf,
    pub full_scale_acc_g: Option<f64>,
    pub full_scale_gyr_dps: Option<f64>,
    pub report: Option<PathBuf>,
}

/// A raw axis at or beyond this fraction of the full-scale range counts as saturated: a 16-bit
/// converter tops out at 32767/32768 of the range and a 12-bit one at 2047/2048, both above.
pub const SAT_FRACTION: f64 = 0.999;

/// The report of `apply` (`--report`).
#[derive(Debug, Serialize)]
pub struct ApplyReport {
    pub records: usize,
    pub calibration: String,
    pub calibration_format: &'static str,
    pub mag_hard_iron_applied: bool,
    pub full_scale_acc_g: Option<f64>,
    pub full_scale_gyr_dps: Option<f64>,
    pub saturation_threshold_fraction: f64,
    /// Samples with an axis at full scale (`null` without a full-scale flag).
    pub saturated: Option<usize>,
    pub saturated_acc_axis: Option<[usize; 3]>,
    pub saturated_gyr_axis: Option<[usize; 3]>,
    /// Times of the first and last saturated sample, s.
    pub first_saturated_t: Option<f64>,
    pub last_saturated_t: Option<f64>,
}

/// `[x, y, z]` of a required field. The record's line already parsed as JSON, so a raw value
/// of the shape `[n,n,n]` holds three JSON numbers, which `str::parse` rounds exactly as
/// serde_json does; anything else (null, wrong length, out of range) takes the general path
/// and its error message.
fn vec3_fast(rec: &imutraj_core::stream::Record, key: &str) -> std::result::Result<[f64; 3], String> {
    if let Some(raw) = rec.raw(key)
        && let Some(inner) = raw.trim().strip_prefix('[').and_then(|r| r.strip_suffix(']'))
    {
        let mut it = inner.split(',');
        let mut v = [0.0; 3];
        let mut ok = true;
        for x in v.iter_mut() {
            match it.next().map(|t| t.trim().parse::<f64>()) {
                Some(Ok(n)) if n.is_finite() => *x = n,
                _ => {
                    ok = false;
                    break;
                }
            }
        }
        if ok && it.next().is_none() {
            return Ok(v);
        }
    }
    rec.vec3(key)
}

fn positive(v: Option<f64>, flag: &str) -> Result<Option<f64>> {
    match v {
        Some(x) if !(x.is_finite() && x > 0.0) => {
            Err(Error::usage(format!("{flag} must be a positive number")))
        }
        _ => Ok(v),
    }
}

/// `apply`: calibrate `acc`, `gyr` (and `mag`) of a stream (`input`, `None` = stdin) to
/// stdout, flag saturated samples; the report also to `--report`.
pub fn apply(input: Option<&Path>, a: &ApplyArgs) -> Result<ApplyReport> {
    let fs_acc = positive(a.full_scale_acc_g, "--full-scale-acc")?;
    let fs_gyr = positive(a.full_scale_gyr_dps, "--full-scale-gyr")?;
    let cal = Calibration::load(&a.cal)?;
    let ap = cal.applier();
    let acc_lim = fs_acc.map(|g| g * G * SAT_FRACTION);
    let gyr_lim = fs_gyr.map(|d| d.to_radians() * SAT_FRACTION);
    let flag = acc_lim.is_some() || gyr_lim.is_some();

    let mut reader = cli::reader(input)?;
    let name = cli::input_name(input);
    let mut w = cli::stdout_writer();
    let (mut n, mut n_sat) = (0usize, 0usize);
    let (mut acc_axis, mut gyr_axis) = ([0usize; 3], [0usize; 3]);
    let (mut first_t, mut last_t) = (None, None);
    while let Some(mut rec) = reader.next_record()? {
        let line = rec.line_no;
        let at = |m: String| Error::data_at(name.clone(), line, m);
        let acc = vec3_fast(&rec, ACC).map_err(at)?;
        let gyr = vec3_fast(&rec, GYR).map_err(at)?;
        if flag {
            let mut sat = false;
            if let Some(lim) = acc_lim {
                for i in 0..3 {
                    if acc[i].abs() >= lim {
                        acc_axis[i] += 1;
                        sat = true;
                    }
                }
            }
            if let Some(lim) = gyr_lim {
                for i in 0..3 {
                    if gyr[i].abs() >= lim {
                        gyr_axis[i] += 1;
                        sat = true;
                    }
                }
            }
            if sat {
                n_sat += 1;
                let t = rec.f64(T).ok();
                first_t = first_t.or(t);
                last_t = t;
            }
            // A sample flagged upstream stays flagged.
            let before = rec.raw(SAT) == Some("true");
            rec.set(SAT, &(sat || before));
        }
        let (ca, cg) = ap.apply_si(acc, gyr);
        rec.set_f64s(ACC, &ca);
        rec.set_f64s(GYR, &cg);
        if ap.mag_hard_iron.is_some()
            && let Some(m) = rec.vec3_opt(MAG).map_err(at)?
            && let Some(cm) = ap.apply_mag(m)
        {
            rec.set_f64s(MAG, &cm);
        }
        w.write(&rec)?;
        reader.recycle(rec);
        n += 1;
    }
    w.flush()?;
    let report = ApplyReport {
        records: n,
        calibration: a.cal.display().to_string(),
        calibration_format: cal.format.name(),
        mag_hard_iron_applied: ap.mag_hard_iron.is_some(),
        full_scale_acc_g: fs_acc,
        full_scale_gyr_dps: fs_gyr,
        saturation_threshold_fraction: SAT_FRACTION,
        saturated: flag.then_some(n_sat),
        saturated_acc_axis: acc_lim.map(|_| acc_axis),
        saturated_gyr_axis: gyr_lim.map(|_| gyr_axis),
        first_saturated_t: first_t,
        last_saturated_t: last_t,
    };
    if let Some(path) = &a.report {
        cli::write_json(path, &report)?;
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use imutraj_core::stream::Record;
    use proptest::prelude::*;

    fn rec(acc_text: &str) -> Option<Record> {
        Record::parse(format!("{{\"t\":0,\"acc\":{acc_text}}}")).ok()
    }

    #[test]
    fn fast_vec3_agrees_on_edge_cases() {
        for text in [
            "[1,2,3]",
            "[ 1 , -2.5e-3 ,3E2 ]",
            "[1,2]",
            "[1,2,3,4]",
            "null",
            "[1e999,0,0]",
            "[\"1\",2,3]",
            "[[1],2,3]",
            "[-0,0.1,5e-324]",
            "{}",
            "[1,2,3 ]",
            "[]",
        ] {
            let r = rec(text).unwrap();
            assert_eq!(
                vec3_fast(&r, "acc").map(|v| v.map(f64::to_bits)),
                r.vec3("acc").map(|v| v.map(f64::to_bits)),
                "{text}"
            );
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        #[test]
        fn fast_vec3_equals_serde(v in prop::array::uniform3(any::<f64>()), sp in "[ ]{0,2}") {
            let text = format!(
                "[{sp}{}{sp},{}{sp},{sp}{}]",
                serde_json::to_string(&v[0]).unwrap(),
                serde_json::to_string(&v[1]).unwrap(),
                serde_json::to_string(&v[2]).unwrap()
            );
            if let Some(r) = rec(&text) {
                prop_assert_eq!(
                    vec3_fast(&r, "acc").map(|v| v.map(f64::to_bits)),
                    r.vec3("acc").map(|v| v.map(f64::to_bits))
                );
            }
        }

        #[test]
        fn fast_vec3_equals_serde_on_any_text(s in "[\\[\\]0-9eE.,+\\- ]{0,16}") {
            if let Some(r) = rec(&s) {
                prop_assert_eq!(
                    vec3_fast(&r, "acc").map(|v| v.map(f64::to_bits)),
                    r.vec3("acc").map(|v| v.map(f64::to_bits))
                );
            }
        }
    }
}
