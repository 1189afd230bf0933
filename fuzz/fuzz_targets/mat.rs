//! The MATLAB .mat (v5) reader (imu-import, BROAD excerpts): parse, then the variables the
//! importer reads.
#![no_main]

use imutraj::import::mat::Mat;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(m) = Mat::parse("x.mat", data) {
        let _ = m.rows("opt_quat", 4, None);
        let _ = m.rows("imu_acc", 3, None);
        let _ = m.scalar("sampling_rate");
    }
});
