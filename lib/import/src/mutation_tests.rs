//! Property tests: real files with random byte mutations and truncations never panic, never
//! hang and never allocate without bound; they import or fail with an error message.
//! Case counts are set per test (`ProptestConfig::with_cases`) and reported in
//! `docs/mocap-import.md`.

use std::io::Cursor;
use std::path::Path;

use proptest::prelude::*;
use proptest::sample::Index;

use super::c3d;
use super::csv::Lines;
use super::imu_csv::{CsvOptions, ImuCsv, Layout, Unit};
use super::mat::Mat;
use super::nexus_csv::MarkerCsv;

fn file(p: &str) -> Vec<u8> {
    std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../testdata/import").join(p)).unwrap()
}

/// Apply byte replacements (positions taken within `limit` bytes when `head_only`) and an
/// optional truncation.
fn mutate(mut b: Vec<u8>, edits: &[(Index, u8)], head_only: bool, cut: Option<Index>) -> Vec<u8> {
    let n = b.len();
    for (i, v) in edits {
        let span = if head_only { n.min(2048) } else { n };
        let k = i.index(span);
        b[k] = *v;
    }
    if let Some(c) = cut {
        b.truncate(c.index(n));
    }
    b
}

fn edits() -> impl Strategy<Value = (Vec<(Index, u8)>, bool, Option<Index>)> {
    (
        prop::collection::vec((any::<Index>(), any::<u8>()), 0..8),
        any::<bool>(),
        prop::option::of(any::<Index>()),
    )
}

fn read_c3d(b: Vec<u8>) -> Result<usize, String> {
    let mut r = c3d::Reader::new(Cursor::new(b))?;
    let mut pts = Vec::new();
    let mut n = 0;
    while r.next_frame(&mut pts)? {
        n += 1;
    }
    Ok(n)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    #[test]
    fn c3d_int_mutations_never_panic((e, head, cut) in edits()) {
        match read_c3d(mutate(file("c3d/pc_int.c3d"), &e, head, cut)) {
            Ok(n) => prop_assert!(n <= 89 * 1000),
            Err(m) => prop_assert!(!m.is_empty()),
        }
    }

    #[test]
    fn c3d_dec_real_mutations_never_panic((e, head, cut) in edits()) {
        if let Err(m) = read_c3d(mutate(file("c3d/dec_real.c3d"), &e, head, cut)) {
            prop_assert!(!m.is_empty());
        }
    }

    #[test]
    fn mat_mutations_never_panic((e, head, cut) in edits()) {
        let b = mutate(file("broad/broad14_excerpt.mat"), &e, head, cut);
        if let Ok(m) = Mat::parse("x.mat", &b) {
            let _ = m.rows("opt_quat", 4, None);
            let _ = m.rows("imu_acc", 3, None);
            let _ = m.scalar("sampling_rate");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn nexus_csv_mutations_never_panic((e, head, cut) in edits()) {
        let b = mutate(file("ue_adl/ADL001DR1_head.csv"), &e, head, cut);
        if let Ok(mut r) = MarkerCsv::nexus(Lines::new(&b[..], "x.csv"), None) {
            let mut pts = Vec::new();
            while let Ok(Some(_)) = r.next_frame(&mut pts) {}
        }
    }

    #[test]
    fn imu_csv_mutations_never_panic((e, head, cut) in edits()) {
        let b = mutate(file("imucal/annotated_session_excerpt.csv"), &e, head, cut);
        let o = CsvOptions { rate: Some(204.8), acc: Some(Unit::Counts), gyr: Some(Unit::Counts), ..Default::default() };
        if let Ok(mut r) = ImuCsv::new(Lines::new(&b[..], "x.csv"), Layout::Imucal, &o) {
            let _ = r.read_sorted();
        }
        let o = CsvOptions { rate: Some(204.8), sensor: Some("left_sensor".into()), ..Default::default() };
        let g = mutate(file("gaitmap/imu_sample_head.csv"), &e, head, cut);
        if let Ok(mut r) = ImuCsv::new(Lines::new(&g[..], "g.csv"), Layout::Gaitmap, &o) {
            while let Ok(Some(_)) = r.next_sample() {}
        }
    }

    #[test]
    fn arbitrary_bytes_as_c3d(b in prop::collection::vec(any::<u8>(), 0..3000)) {
        let _ = read_c3d(b);
    }
}
