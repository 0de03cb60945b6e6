//! The scenario loader on arbitrary input: the text up to the first NUL byte is the
//! scenario file, every further NUL-separated piece a `--set` override. Loading, validating
//! and writing the resolved scenario must return (Ok or an error), never panic, abort or
//! hang; an error's message stays short whatever the input's size.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut parts = text.split('\0');
    let file = parts.next().unwrap_or("");
    let overrides: Vec<String> = parts.map(str::to_string).collect();
    match scenario::ScenarioFile::from_toml_with(file, &overrides) {
        Ok(f) => {
            let _ = scenario::resolved::to_commented_toml(&f);
            if let Ok(sc) = scenario::Scenario::build(&f) {
                let _ = study::estimate_csv(&sc);
            }
        }
        Err(e) => assert!(e.to_string().len() < 64 * 1024, "message of {} bytes", e.to_string().len()),
    }
});
