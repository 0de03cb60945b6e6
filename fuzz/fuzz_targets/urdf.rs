//! The URDF import on arbitrary text (`amca scenario --from-urdf`): it returns, never
//! panics, aborts (deep nesting, cycles of joints) or hangs; the scenario of an arm that
//! imports is built and its first step run as the CLI does (an error is an answer, a panic
//! is not). The joints are the example arm's (examples/urdf, the seeds), and the first two
//! joints the text names when it has them.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let base = scenario::ScenarioFile::default();
    let mut tries = vec![urdf_arm::Options::new("shoulder", "elbow")];
    let names: Vec<&str> = text
        .split("<joint name=\"")
        .skip(1)
        .filter_map(|s| s.split('"').next())
        .take(2)
        .collect();
    if let [a, b] = names[..] {
        tries.push(urdf_arm::Options::new(a, b));
    }
    for opts in tries {
        if let Ok(imported) = urdf_arm::import_scenario(text, &opts, &base, "fuzz") {
            let _ = scenario::Scenario::from_toml(&imported.text).map(|s| s.dry_run().is_ok());
        }
    }
});
