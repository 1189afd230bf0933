//! The CSV readers: Vicon Nexus marker CSV (mocap-import), imucal and gaitmap IMU CSV
//! (imu-import). The first byte picks the reader, the rest is the file.
#![no_main]

use imutraj::import::csv::Lines;
use imutraj::import::imu_csv::{CsvOptions, ImuCsv, Layout, Unit};
use imutraj::import::nexus_csv::MarkerCsv;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&which, b)) = data.split_first() else { return };
    match which % 3 {
        0 => {
            if let Ok(mut r) = MarkerCsv::nexus(Lines::new(b, "x.csv"), None) {
                let mut pts = Vec::new();
                while let Ok(Some(_)) = r.next_frame(&mut pts) {}
            }
        }
        1 => {
            let o = CsvOptions {
                rate: Some(204.8),
                acc: Some(Unit::Counts),
                gyr: Some(Unit::Counts),
                ..Default::default()
            };
            if let Ok(mut r) = ImuCsv::new(Lines::new(b, "x.csv"), Layout::Imucal, &o) {
                let _ = r.read_sorted();
            }
        }
        _ => {
            let o =
                CsvOptions { rate: Some(204.8), sensor: Some("left_sensor".into()), ..Default::default() };
            if let Ok(mut r) = ImuCsv::new(Lines::new(b, "g.csv"), Layout::Gaitmap, &o) {
                while let Ok(Some(_)) = r.next_sample() {}
            }
        }
    }
});
