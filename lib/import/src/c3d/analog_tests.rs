//! Analog channels against ezc3d 1.7.2 (`testdata/import/c3d/analog_reference.json`, see
//! `testdata/import/PROVENANCE.md`), and the frame-count rule of the header.

use super::reference::testdata;
use super::*;

fn analog_of(path: &std::path::Path) -> (AnalogInfo, Vec<Vec<f64>>) {
    let f = std::fs::File::open(path).unwrap();
    let mut r = Reader::new(std::io::BufReader::new(f)).unwrap();
    let a = r.info().analog.clone().unwrap().unwrap();
    let mut ch = vec![Vec::new(); a.channels];
    let (mut pts, mut v) = (Vec::new(), Vec::new());
    while r.next_frame(&mut pts).unwrap() {
        r.analog(&a, &mut v);
        for s in 0..a.samples_per_frame {
            for c in 0..a.channels {
                ch[c].push(v[s * a.channels + c]);
            }
        }
    }
    (a, ch)
}

#[test]
fn analog_channels_equal_ezc3d() {
    let refs: serde_json::Value =
        serde_json::from_slice(&std::fs::read(testdata().join("c3d/analog_reference.json")).unwrap())
            .unwrap();
    let files = refs["files"].as_object().unwrap();
    assert_eq!(files.len(), 5);
    for (name, want) in files {
        let (a, ch) = analog_of(&testdata().join("c3d").join(name));
        let sums = want["sums"].as_array().unwrap();
        assert_eq!(a.channels, sums.len(), "{name}");
        assert_eq!(a.rate, want["rate"].as_f64().unwrap(), "{name}");
        for (c, s) in sums.iter().enumerate() {
            assert_eq!(ch[c].len() as u64, want["samples"].as_u64().unwrap(), "{name}");
            assert_eq!(a.labels[c], want["labels"][c].as_str().unwrap(), "{name} {c}");
            let got: f64 = ch[c].iter().sum();
            let s = s.as_f64().unwrap();
            // ezc3d sums in float64 too: agreement to rounding (1e-9 relative).
            assert!((got - s).abs() <= 1e-9 * s.abs().max(1.0), "{name} channel {c}: {got} vs {s}");
            for (k, w) in want["first3"][c].as_array().unwrap().iter().enumerate() {
                assert_eq!(ch[c][k], w.as_f64().unwrap(), "{name} channel {c} sample {k}");
            }
        }
    }
}

/// `pc_real.c3d` with header word 4 (first frame) set to 0: ezc3d reads it as 0-based,
/// so last frame 89 is 89 frames (not 90, which the file does not hold).
#[test]
fn first_frame_zero_counts_as_ezc3d() {
    let mut b = std::fs::read(testdata().join("c3d/pc_real.c3d")).unwrap();
    let orig = Reader::new(std::io::Cursor::new(b.clone())).unwrap().info().n_frames;
    assert_eq!(orig, 89);
    b[6] = 0;
    b[7] = 0;
    let r = Reader::new(std::io::Cursor::new(b)).unwrap();
    assert_eq!(r.info().n_frames, 89);
    assert_eq!(r.info().header_frames, None);
}

/// The header counting more frames than the file holds while POINT:FRAMES fits: read the
/// POINT:FRAMES frames (what ezc3d, reading to the end of the file, gets), the header's
/// count reported; a file shorter than POINT:FRAMES stays truncated.
#[test]
fn header_longer_than_point_frames_reads_point_frames() {
    let mut b = std::fs::read(testdata().join("c3d/pc_real.c3d")).unwrap();
    // Header word 5 (last frame) at bytes 8..10: 89 -> 120.
    assert_eq!(u16::from_le_bytes([b[8], b[9]]), 89);
    b[8..10].copy_from_slice(&120u16.to_le_bytes());
    let mut r = Reader::new(std::io::Cursor::new(b.clone())).unwrap();
    assert_eq!((r.info().n_frames, r.info().header_frames), (89, Some(120)));
    let mut pts = Vec::new();
    let mut n = 0;
    while r.next_frame(&mut pts).unwrap() {
        n += 1;
    }
    assert_eq!(n, 89);
    let frame_bytes = r.info().frame_bytes;
    let data = r.info().data_offset as usize;
    b.truncate(data + 50 * frame_bytes);
    let e = Reader::new(std::io::Cursor::new(b)).err().unwrap();
    assert!(e.starts_with("truncated C3D: 120 frames"), "{e}");
}

/// Read every stream a (possibly corrupted) file offers: markers, analog, rotations.
fn read_all(b: Vec<u8>) -> Result<(), Error> {
    let mut r = Reader::new(std::io::Cursor::new(b))?;
    let info = r.info().clone();
    let (mut pts, mut v) = (Vec::new(), Vec::new());
    while r.next_frame(&mut pts)? {
        if let Ok(Some(a)) = &info.analog {
            r.analog(a, &mut v);
        }
    }
    if let Ok(Some(ri)) = &info.rotation {
        r.start_rotations(ri)?;
        let mut poses = Vec::new();
        while r.next_pose_subframe(ri, &mut poses)? {}
    }
    Ok(())
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(2000))]

    #[test]
    fn analog_and_rotation_mutations_never_panic(
        edits in proptest::collection::vec((proptest::prelude::any::<proptest::sample::Index>(), proptest::prelude::any::<u8>()), 0..8),
        cut in proptest::option::of(proptest::prelude::any::<proptest::sample::Index>()),
        which in 0usize..3,
    ) {
        let f = ["c3d/rotations.c3d", "c3d/analog_only.c3d", "c3d/pc_int.c3d"][which];
        let mut b = std::fs::read(testdata().join(f)).unwrap();
        let n = b.len();
        for (i, x) in &edits {
            b[i.index(n)] = *x;
        }
        if let Some(c) = cut {
            b.truncate(c.index(n));
        }
        let _ = read_all(b);
    }
}
