//! Every tool's stream reader: arbitrary bytes as NDJSON through `Reader::next_record` (line
//! limit, UTF-8, JSON objects, strictly increasing `t`) and the typed accessors every tool
//! uses on a record. Property: no panic; an error names the input and a line.
#![no_main]

use imutraj::stream::Reader;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut r = Reader::new(data, "fuzz").max_line(1 << 12);
    loop {
        match r.next_record() {
            Ok(Some(rec)) => {
                let _ = rec.f64("t");
                let _ = rec.vec3("acc");
                let _ = rec.vec3_opt("gyr");
                let _ = rec.quat_opt("q");
                let _ = rec.get::<i64>("task");
                let _ = rec.get::<bool>("sat");
                let _ = rec.to_json_line();
            }
            Ok(None) => break,
            Err(e) => {
                assert!(e.to_string().starts_with("fuzz:"), "{e}");
                break;
            }
        }
    }
});
