//! The sweep loader on arbitrary text (with `base` resolved against a folder that does not
//! exist, so no file is read): it returns, never panics, aborts or hangs; for a valid sweep,
//! building its first runs' scenarios returns too.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    // An absolute `base` would be read from the machine: not this target's subject.
    if text.contains("base") {
        return;
    }
    if let Ok(sweep) = study::sweep::Sweep::from_toml(text, Path::new("/nonexistent-amca-fuzz")) {
        for i in 0..sweep.len().min(4) {
            let _ = sweep.scenario(i);
        }
    }
});
