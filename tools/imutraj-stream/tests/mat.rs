//! `to-mat` of testdata/export/small.ndjson read back: by the project's reader (lib/import,
//! crate `matfile`) and, through its committed output, by SciPy's `loadmat`; both against
//! values written by hand (testdata/export/PROVENANCE.md).

use std::path::Path;

use imutraj_core::stream::Reader;
use serde_json::Value;

const DIR: &str = "../../testdata/export";

fn expected() -> serde_json::Map<String, Value> {
    let text = std::fs::read_to_string(Path::new(DIR).join("expected.json")).expect("expected.json");
    serde_json::from_str(&text).expect("expected.json is JSON")
}

fn written() -> Vec<u8> {
    let text = std::fs::read(Path::new(DIR).join("small.ndjson")).expect("small.ndjson");
    let mut r = Reader::new(&text[..], "small.ndjson");
    imutraj_stream::mat(&mut r, None, None).expect("to-mat of small.ndjson")
}

/// Same f64, NaN for `null` (bit-exact, so `-0.0` must stay negative).
fn same(got: f64, want: &Value) -> bool {
    match want.as_f64() {
        Some(w) => got.to_bits() == w.to_bits(),
        None => want.is_null() && got.is_nan(),
    }
}

#[test]
fn the_writer_still_writes_the_file_scipy_read() {
    let committed = std::fs::read(Path::new(DIR).join("small.mat")).unwrap();
    assert!(
        written() == committed,
        "to-mat output changed: regenerate small.mat and scipy_loadmat.json (PROVENANCE.md)"
    );
}

#[test]
fn the_project_reader_reads_every_numeric_variable() {
    let bytes = written();
    imutraj_import::mat::check_structure(&bytes).unwrap();
    let m = imutraj_import::mat::Mat::parse("small.mat", &bytes).unwrap();
    let want = expected();
    let mut numeric = 0;
    for (name, vals) in &want {
        let vals = vals.as_array().unwrap();
        if vals.iter().any(Value::is_string) {
            // A cell array of strings: listed by the reader (lib/import/src/mat/v5.rs reads
            // cells), but not a numeric variable.
            // A cell array of strings: listed by the reader (lib/import/src/mat/v5.rs reads
            // cells), but not a numeric variable.
            assert!(m.names().iter().any(|n| n == name), "{name} is listed");
            assert!(!m.has(name), "{name} is a cell array, not numeric");
            continue;
        }
        let rows = m.rows(name, 1, Some(vals.len())).unwrap();
        for (r, w) in rows.iter().zip(vals) {
            assert!(same(r[0], w), "{name}: {} vs {w}", r[0]);
        }
        numeric += 1;
    }
    assert_eq!(numeric, 15);
    assert_eq!(m.names().len(), want.len());
}

#[test]
fn scipy_read_the_expected_values() {
    let text = std::fs::read_to_string(Path::new(DIR).join("scipy_loadmat.json")).unwrap();
    let mut got = serde_json::Map::new();
    for line in text.lines() {
        let v: serde_json::Map<String, Value> = serde_json::from_str(line).unwrap();
        got.extend(v);
    }
    assert!(got["_header"].as_str().unwrap().starts_with("MATLAB 5.0 MAT-file"));
    let want = expected();
    assert_eq!(got.len() - 2, want.len(), "variables");
    for (name, vals) in &want {
        let g = &got[name];
        let vals = vals.as_array().unwrap();
        assert_eq!(g["shape"], serde_json::json!([vals.len(), 1]), "{name}");
        if vals.iter().any(Value::is_string) {
            assert_eq!(g["cell"].as_array().unwrap(), vals, "{name}");
        } else {
            assert_eq!(g["class"], "float64", "{name}");
            for (x, w) in g["double"].as_array().unwrap().iter().zip(vals) {
                let x = x.as_f64().unwrap_or(f64::NAN);
                assert!(same(x, w), "{name}: {x} vs {w}");
            }
        }
    }
}
