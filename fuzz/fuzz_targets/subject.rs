//! The subject file loader (`trajopt --subject`), through a file as the tool reads it.
#![no_main]

use imutraj::trajopt::reference::Subject;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = std::env::temp_dir().join(format!("imutraj-fuzz-subject-{}.json", std::process::id()));
    if std::fs::write(&path, data).is_err() {
        return;
    }
    match Subject::load(&path) {
        Ok(s) => assert!(s.h1.is_finite() && s.h2.is_finite() && s.h3.is_finite() && s.x_drink().is_finite()),
        Err(e) => assert!(e.to_string().starts_with(&path.display().to_string()), "{e}"),
    }
});
