//! The C3D reader (mocap-import): header, parameter section, every frame.
#![no_main]

use std::io::Cursor;

use imutraj::import::c3d;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(mut r) = c3d::Reader::new(Cursor::new(data)) {
        let mut pts = Vec::new();
        while let Ok(true) = r.next_frame(&mut pts) {}
    }
});
