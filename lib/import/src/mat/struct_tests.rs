//! Structs of recordings (`testdata/import/dynamos`, written by `scipy.io.savemat`, see
//! `PROVENANCE.md` there): values against the generator's formulas, selection, messages,
//! and byte mutations that never panic.

use proptest::prelude::*;
use proptest::sample::Index;

use super::Mat;

fn file(name: &str) -> Vec<u8> {
    let p = format!("{}/../../testdata/import/dynamos/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read(p).unwrap()
}

#[test]
fn struct_array_elements_hold_the_generated_values() {
    // Generator: record k (1-based) of n rows, acc = [0.1k + 0.01i, -0.02i, 9.81],
    // gyr = [0.001·k·i, 0.5, -0.25i], sampling_rate 100.
    for (k, n) in [(1usize, 4usize), (2, 3), (3, 5)] {
        let mut m = Mat::parse("x.mat", &file("dynamos_struct_array.mat")).unwrap();
        m.select(Some(&k.to_string())).unwrap();
        assert_eq!(m.record(), format!("data({k})"));
        assert_eq!(m.scalar("sampling_rate").unwrap(), 100.0);
        let acc = m.rows("imu_acc", 3, None).unwrap();
        let gyr = m.rows("imu_gyr", 3, Some(n)).unwrap();
        assert_eq!(acc.len(), n);
        for i in 0..n {
            let fi = i as f64;
            let want_a = [0.1 * k as f64 + 0.01 * fi, -0.02 * fi, 9.81];
            let want_g = [0.001 * k as f64 * fi, 0.5, -0.25 * fi];
            for j in 0..3 {
                assert!((acc[i][j] - want_a[j]).abs() < 1e-15, "acc {k} {i} {j}");
                assert!((gyr[i][j] - want_g[j]).abs() < 1e-15, "gyr {k} {i} {j}");
            }
        }
    }
}

#[test]
fn records_are_found_by_name_path_and_index() {
    let b = file("dynamos_struct_array.mat");
    for r in ["R2G_03", "data(3)", "3"] {
        let mut m = Mat::parse("x.mat", &b).unwrap();
        m.select(Some(r)).unwrap();
        assert_eq!(m.record(), "data(3)", "{r}");
    }
    let mut m = Mat::parse("x.mat", &b).unwrap();
    let e = m.select(None).unwrap_err().to_string();
    assert!(e.contains("3 recordings") && e.contains("2 data(2) (name `R2G_02`)"), "{e}");
    let e = m.select(Some("4")).unwrap_err().to_string();
    assert!(e.contains("--record 4: no such recording"), "{e}");
}

#[test]
fn nested_structs_inherit_the_enclosing_rate() {
    let mut m = Mat::parse("x.mat", &file("dynamos_nested.mat")).unwrap();
    m.select(Some("S.R2G_01")).unwrap();
    assert_eq!(m.scalar("sampling_rate").unwrap(), 50.0);
    // Acc = [[1,2,3],[4,5,6]] row-wise in the generator.
    assert_eq!(m.rows("imu_acc", 3, None).unwrap(), vec![vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.0]]);
    let e = m.rows("opt_quat", 4, None).unwrap_err().to_string();
    assert!(e.contains("no numeric variable `opt_quat` in `S.R2G_01` (it has: Acc (2×3 double)"), "{e}");
}

#[test]
fn top_level_files_keep_the_top_level() {
    let p = concat!(env!("CARGO_MANIFEST_DIR"), "/../../testdata/import/broad/broad14_excerpt.mat");
    let mut m = Mat::parse("x.mat", &std::fs::read(p).unwrap()).unwrap();
    m.select(None).unwrap();
    assert_eq!(m.record(), "");
    assert!(m.has("imu_acc"));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn struct_mutations_never_panic(
        edits in prop::collection::vec((any::<Index>(), any::<u8>()), 0..8),
        cut in prop::option::of(any::<Index>()),
        nested in any::<bool>(),
    ) {
        let mut b = file(if nested { "dynamos_nested.mat" } else { "dynamos_struct_array.mat" });
        let n = b.len();
        for (i, v) in &edits {
            b[i.index(n)] = *v;
        }
        if let Some(c) = cut {
            b.truncate(c.index(n));
        }
        if let Ok(mut m) = Mat::parse("x.mat", &b) {
            let _ = m.select(Some("1"));
            let _ = m.rows("imu_acc", 3, None);
            let _ = m.scalar("sampling_rate");
        }
    }
}
