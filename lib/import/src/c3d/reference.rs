//! Every C3D against `reference_values.json` (ezc3d 1.7.2 / py-c3d 0.6.0 values, see
//! `testdata/import/c3d/PROVENANCE.md`).

use super::*;
use std::path::{Path, PathBuf};

pub fn testdata() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../testdata/import")
}

pub fn shared() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    p.is_dir().then_some(p)
}

struct Stats {
    frames: usize,
    invalid: usize,
    sum: f64,
    first_valid: Option<(usize, usize, [f64; 3])>,
}

fn read(path: &Path) -> (Info, Stats) {
    let f = std::fs::File::open(path).unwrap();
    let mut r = Reader::new(std::io::BufReader::new(f)).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut pts = Vec::new();
    let mut s = Stats { frames: 0, invalid: 0, sum: 0.0, first_valid: None };
    while r.next_frame(&mut pts).unwrap() {
        for (i, p) in pts.iter().enumerate() {
            match p {
                None => s.invalid += 1,
                Some(v) => {
                    s.sum += v[0] + v[1] + v[2];
                    if s.first_valid.is_none() {
                        s.first_valid = Some((s.frames, i, *v));
                    }
                }
            }
        }
        s.frames += 1;
    }
    (r.info().clone(), s)
}

/// Check one file; returns a description of what was checked.
fn check(path: &Path, rf: &serde_json::Value) {
    let name = path.display();
    let (info, s) = read(path);
    let num = |k: &str| rf[k].as_f64().unwrap_or_else(|| panic!("{name}: reference has no {k}"));
    assert_eq!(info.processor.name(), rf["processor"].as_str().unwrap(), "{name}: processor");
    assert_eq!(info.scale as f64, num("point_scale"), "{name}: scale");
    assert_eq!(s.frames, num("n_frames") as usize, "{name}: frames");
    assert_eq!(info.n_points, num("n_points") as usize, "{name}: points");
    assert_eq!(info.rate, num("point_rate_hz"), "{name}: rate");
    if let Some(u) = rf["point_units"].as_str() {
        assert_eq!(info.units, u, "{name}: units");
    }
    if let Some(a) = rf["n_analog_channels"].as_f64() {
        assert_eq!(info.analog_channels, a as usize, "{name}: analog channels");
        let per_frame = rf["n_analog_samples"].as_f64().unwrap() / num("n_frames");
        assert_eq!(info.analog_per_frame as f64, per_frame * a, "{name}: analog values per frame");
    }
    assert_eq!(s.invalid, num("n_invalid_point_samples") as usize, "{name}: invalid samples");
    let labels: Vec<String> =
        rf["labels"].as_array().unwrap().iter().map(|l| l.as_str().unwrap().to_string()).collect();
    assert_eq!(info.all_labels, labels, "{name}: labels");
    // Sums: int files exactly (both sides are i16 · f64(scale) in f64, summation order
    // aside); float files to float32 precision of the sum (py-c3d accumulates in f32).
    let want = num("sum_valid_xyz");
    let py_c3d = rf["parser"].as_str().unwrap().starts_with("py-c3d");
    let tol = if py_c3d {
        // float32 accumulation in the reference: ~n · eps32 · |mean| · ... bounded loosely.
        // float32 accumulation in py-c3d (measured 3.7e-9 relative on sgi_int).
        1e-8 * want.abs()
    } else {
        // ezc3d sums in f64 like we do: measured bit-identical on all 17 files.
        1e-12 * want.abs()
    };
    eprintln!(
        "{name}: frames {} invalid {} sum {} vs {want}: rel diff {:.1e}",
        s.frames,
        s.invalid,
        s.sum,
        (s.sum - want).abs() / want.abs()
    );
    assert!((s.sum - want).abs() <= tol, "{name}: sum {} vs {want} (tol {tol})", s.sum);
    let fv = &rf["first_valid_point"];
    let (fi, pi, xyz) = s.first_valid.unwrap();
    assert_eq!(fi, fv["frame_index"].as_u64().unwrap() as usize, "{name}: first valid frame");
    assert_eq!(pi, fv["point_index"].as_u64().unwrap() as usize, "{name}: first valid point");
    for k in 0..3 {
        let w = fv["xyz"][k].as_f64().unwrap();
        // py-c3d returns float32 values: compare int files to float32 precision there.
        let rel = if py_c3d && !info.is_float() { f32::EPSILON as f64 } else { 1e-15 };
        assert!((xyz[k] - w).abs() <= rel * w.abs(), "{name}: first valid xyz {xyz:?} vs {w}");
    }
}

fn reference(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("reference_values.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn committed_c3d_files_match_reference_values() {
    let dir = testdata().join("c3d");
    let rf = reference(&dir);
    let mut n = 0;
    for (key, v) in rf["files"].as_object().unwrap() {
        let file = dir.join(Path::new(key).file_name().unwrap());
        if file.exists() {
            check(&file, v);
            n += 1;
        }
    }
    assert_eq!(n, 7, "the 7 committed C3D files");
}

#[test]
fn every_shared_c3d_file_matches_reference_values() {
    let Some(shared) = shared() else {
        eprintln!("skipped: ../shared/data absent");
        return;
    };
    let dir = shared.join("c3d");
    let rf = reference(&dir);
    let files = rf["files"].as_object().unwrap();
    assert_eq!(files.len(), 19);
    for (key, v) in files {
        check(&dir.join(key), v);
    }
}
