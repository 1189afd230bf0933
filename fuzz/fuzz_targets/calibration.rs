//! The calibration loader (`imu-calibrate apply --cal`): any JSON value; an accepted
//! calibration must calibrate an ordinary sample to finite values (plausibility bounds).
#![no_main]

use imutraj::calib::Calibration;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(v) = serde_json::from_slice::<serde_json::Value>(data) else { return };
    match Calibration::from_value(&v, "cal.json") {
        Ok(c) => {
            let (a, g) = c.applier().apply_si([0.3, -9.7, 1.2], [0.5, -0.2, 0.1]);
            assert!(a.iter().chain(g.iter()).all(|x| x.is_finite()), "{a:?} {g:?} from {v}");
        }
        Err(e) => assert!(e.to_string().starts_with("cal.json: "), "{e}"),
    }
});
