//! APDM Opal / Mobility Lab `.h5` recordings (HDF5, APDM data file format version 5):
//!
//! ```text
//! /Sensors/<case id>/Accelerometer  N×3 float32, m/s²
//! /Sensors/<case id>/Gyroscope      N×3 float32, rad/s
//! /Sensors/<case id>/Magnetometer   N×3 float32, µT
//! /Sensors/<case id>/Time           N uint64, µs since 1970-01-01 (the sensor's clock)
//! /Sensors/<case id>/Configuration  attributes `Label 0` (e.g. "Right Wrist"), `Sample Rate` (Hz), …
//! ```
//!
//! (APDM "Data file format" documentation, HDF5 v5; the same paths are read by public
//! loaders such as `bensenderling/DAMVi_App` `load_h5_APDM1Raw.m`.) Parsed with crate
//! `hdf5-reader` 0.13 (pure Rust, read-only). Crate `hdf5-pure` 0.47 reads the same file but
//! aborted the process (an unbounded allocation in `FillPattern::buffer`) within the first
//! of 3000 random byte mutations of the fixture; `hdf5-reader` gave 0 panics and 0 aborts on
//! the same 3000 (745 errors, 2255 reads), so it is the one used.
//!
//! `t` = (Time − Time₀) / 10⁶ s. A file without `Time` uses `Sample Rate`.

use imutraj_core::error::{Error, Result};

use hdf5_reader::{Datatype, Hdf5File};

/// One sensor of the file.
pub struct Sensor {
    /// Case id (the group name under /Sensors).
    pub id: String,
    /// `Label 0` of its Configuration, when present.
    pub label: Option<String>,
    /// Seconds from the first sample.
    pub t: Vec<f64>,
    pub acc: Vec<[f64; 3]>,
    pub gyr: Vec<[f64; 3]>,
    pub mag: Option<Vec<[f64; 3]>>,
}

fn floats(ds: &hdf5_reader::Dataset) -> std::result::Result<Vec<f64>, String> {
    let e = |e: hdf5_reader::error::Error| e.to_string();
    match ds.dtype() {
        Datatype::FloatingPoint { size: 4, .. } => {
            Ok(ds.read_array::<f32>().map_err(e)?.iter().map(|&x| x as f64).collect())
        }
        Datatype::FloatingPoint { size: 8, .. } => {
            Ok(ds.read_array::<f64>().map_err(e)?.iter().copied().collect())
        }
        d => Err(format!("holds {d:?}, not floats")),
    }
}

fn rows3(ds: &hdf5_reader::Dataset) -> std::result::Result<Vec<[f64; 3]>, String> {
    let shape = ds.shape().to_vec();
    let d = floats(ds)?;
    match shape.as_slice() {
        // Row-major N×3 (h5py, APDM).
        [n, 3] if (*n as usize).checked_mul(3) == Some(d.len()) => {
            Ok(d.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
        }
        // 3×N (a transposed writer).
        [3, n] if (*n as usize).checked_mul(3) == Some(d.len()) => {
            let n = *n as usize;
            Ok((0..n).map(|i| [d[i], d[n + i], d[2 * n + i]]).collect())
        }
        s => Err(format!("has shape {s:?}, expected N×3")),
    }
}

/// Read the sensor `want` (case id or label, case-insensitive; the only one when `None`).
pub fn read(name: &str, bytes: &[u8], want: Option<&str>) -> Result<Sensor> {
    let bad = |m: String| Error::data_in(name, m);
    let f = Hdf5File::from_bytes(bytes).map_err(|e| bad(format!("cannot read the HDF5 file: {e}")))?;
    let root = f.root_group().map_err(|e| bad(format!("cannot read the HDF5 root group: {e}")))?;
    let sensors = root.group("Sensors").map_err(|e| {
        let (g, d) = root.member_names().unwrap_or_default();
        bad(format!(
            "no /Sensors group, not an APDM file ({e}; the root has: {})",
            g.iter().chain(&d).cloned().collect::<Vec<_>>().join(", ")
        ))
    })?;
    let (ids, _) = sensors.member_names().map_err(|e| bad(format!("cannot list /Sensors: {e}")))?;
    let label_of = |id: &str| -> Option<String> {
        let c = sensors.group(id).ok()?.group("Configuration").ok()?;
        let l = c.attribute("Label 0").ok()?.read_string().ok()?;
        Some(l.trim_end_matches('\0').trim().to_string())
    };
    let listing = || {
        ids.iter()
            .map(|i| match label_of(i) {
                Some(l) => format!("{i} ({l})"),
                None => i.clone(),
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let id = match want {
        Some(w) => ids
            .iter()
            .find(|i| i.eq_ignore_ascii_case(w) || label_of(i).is_some_and(|l| l.eq_ignore_ascii_case(w)))
            .cloned()
            .ok_or_else(|| {
                Error::usage(format!("--sensor {w}: no such sensor (the file has: {})", listing()))
            })?,
        None if ids.len() == 1 => ids[0].clone(),
        None if ids.is_empty() => return Err(bad("/Sensors holds no sensor".into())),
        None => {
            return Err(bad(format!(
                "{} sensors, pick one with --sensor ID|LABEL: {}",
                ids.len(),
                listing()
            )));
        }
    };
    let g = sensors.group(&id).map_err(|e| bad(format!("/Sensors/{id}: {e}")))?;
    let ds = |n: &str| g.dataset(n).map_err(|e| bad(format!("/Sensors/{id}/{n}: {e}")));
    let v3 = |n: &str| -> Result<Vec<[f64; 3]>> {
        rows3(&ds(n)?).map_err(|m| bad(format!("/Sensors/{id}/{n} {m}")))
    };
    let acc = v3("Accelerometer")?;
    let gyr = v3("Gyroscope")?;
    let mag = if g.dataset("Magnetometer").is_ok() { Some(v3("Magnetometer")?) } else { None };
    let n = acc.len();
    for (what, len) in [("Gyroscope", gyr.len()), ("Magnetometer", mag.as_ref().map_or(n, |m| m.len()))] {
        if len != n {
            return Err(bad(format!("/Sensors/{id}/{what} has {len} samples, Accelerometer {n}")));
        }
    }
    let t: Vec<f64> = match g.dataset("Time") {
        Ok(d) => {
            let us: Vec<u64> = match d.dtype() {
                Datatype::FixedPoint { size: 8, .. } => d
                    .read_array::<u64>()
                    .map_err(|e| bad(format!("/Sensors/{id}/Time: {e}")))?
                    .iter()
                    .copied()
                    .collect(),
                other => return Err(bad(format!("/Sensors/{id}/Time holds {other:?}, not 64-bit µs"))),
            };
            if us.len() != n {
                return Err(bad(format!("/Sensors/{id}/Time has {} samples, Accelerometer {n}", us.len())));
            }
            let t0 = us.first().copied().unwrap_or(0);
            let mut prev = None;
            let mut t = Vec::with_capacity(n);
            for (i, &u) in us.iter().enumerate() {
                if prev.is_some_and(|p| u <= p) {
                    return Err(bad(format!(
                        "/Sensors/{id}/Time is not increasing at sample {} ({u} µs after {} µs)",
                        i + 1,
                        prev.unwrap_or(0)
                    )));
                }
                prev = Some(u);
                t.push((u - t0) as f64 / 1e6);
            }
            t
        }
        Err(_) => {
            let rate = g
                .group("Configuration")
                .and_then(|c| c.attribute("Sample Rate"))
                .and_then(|a| a.read_as_f64())
                .map_err(|e| {
                    bad(format!("/Sensors/{id} has no Time and no Configuration `Sample Rate` ({e})"))
                })?;
            if !(rate.is_finite() && rate > 0.0) {
                return Err(bad(format!("/Sensors/{id}: Sample Rate is {rate}")));
            }
            (0..n).map(|i| i as f64 / rate).collect()
        }
    };
    let label = label_of(&id);
    Ok(Sensor { id, label, t, acc, gyr, mag })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture() -> Vec<u8> {
        std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../../testdata/import/apdm/opal_two_sensors.h5"))
            .unwrap()
    }

    #[test]
    fn values_equal_the_generator() {
        // testdata/import/apdm/PROVENANCE.md: sensor k, row i.
        for (k, want) in [(0.0f64, "XI-000123"), (1.0, "Lumbar")] {
            let s = read("x.h5", &fixture(), Some(want)).unwrap();
            assert_eq!(s.acc.len(), 6);
            for i in 0..6 {
                let fi = i as f64;
                let f = |x: f64| x as f32 as f64;
                assert_eq!(s.acc[i], [f(0.5 * fi + k), f(-0.25 * fi), f(9.81)]);
                assert_eq!(s.gyr[i], [f(0.01 * fi), f(0.02 * fi + k), f(-0.03 * fi)]);
                assert_eq!(s.mag.as_ref().unwrap()[i], [f(20.0 + fi), -5.0, f(40.0 - fi)]);
                // Time in whole µs from the first sample (NumPy rounds half to even).
                assert_eq!(s.t[i], (fi * 1e6 / 128.0).round_ties_even() / 1e6);
            }
        }
    }

    #[test]
    fn sensors_are_listed_and_picked() {
        let e = read("x.h5", &fixture(), None).err().unwrap().to_string();
        assert!(e.contains("2 sensors") && e.contains("XI-000456 (Lumbar)"), "{e}");
        assert_eq!(read("x.h5", &fixture(), Some("right wrist")).unwrap().id, "XI-000123");
        assert!(read("x.h5", &fixture(), Some("nope")).is_err());
    }

    #[test]
    fn mutations_never_panic() {
        // xorshift: 500 mutated copies (up to 8 bytes each, one in four truncated).
        let b = fixture();
        crate::for_each_mutation(&b, 0x9e37_79b9_7f4a_7c15u64, 500, |m| {
            let _ = read("x.h5", m, Some("XI-000123"));
        });
    }
}
