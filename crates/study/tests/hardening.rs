//! Adversarial sizes and nesting: every one is an error naming the problem, never a
//! panic, an abort or a message echoing the whole input.

use scenario::Scenario;

fn err_of(text: &str, set: &[String]) -> String {
    match Scenario::from_toml_with(text, set) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_set_path_of_52000_segments_is_an_error_not_a_stack_overflow() {
    let set = vec!["a.".repeat(52_000) + "a=1"];
    let msg = err_of("", &set);
    assert!(msg.contains("at most"), "{msg}");
    assert!(msg.len() < 600, "{} bytes", msg.len());
}

#[test]
fn long_and_deep_set_values_are_bounded() {
    let msg = err_of("", &[format!("seed={}", "1".repeat(10_000_000))]);
    assert!(msg.contains("bytes long") && msg.len() < 600, "{msg}");
    let msg = err_of("", &[format!("seed={}", "[".repeat(10_000))]);
    assert!(msg.contains("nested") && msg.len() < 600, "{msg}");
    let msg = err_of("", &[format!("{}=1", "a".repeat(5000))]);
    assert!(msg.contains("1024") && msg.len() < 600, "{msg}");
}

#[test]
fn deep_files_are_refused_before_parsing() {
    for text in [
        format!("x = {}{}", "[".repeat(100_000), "]".repeat(100_000)),
        format!("x = {}{}", "{a=".repeat(100_000), "}".repeat(100_000)),
        "a.".repeat(52_000) + "a = 1",
        format!("[{}a]", "a.".repeat(52_000)),
    ] {
        let msg = err_of(&text, &[]);
        assert!(msg.contains("line 1") && msg.len() < 600, "{msg}");
    }
}

#[test]
fn files_above_16_mib_are_refused_before_reading() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("amca-big");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("big.toml");
    let f = std::fs::File::create(&path).unwrap();
    f.set_len(scenario::input::MAX_FILE_BYTES + 1).unwrap(); // sparse: no 16 MiB written
    let msg = Scenario::load(&path, &[]).unwrap_err().to_string();
    assert!(msg.contains("16 MiB"), "{msg}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_10_mb_string_in_a_file_is_not_echoed_in_full() {
    let text = format!("[controller]\nkind = \"{}\"", "a".repeat(10_000_000));
    let msg = err_of(&text, &[]);
    assert!(
        msg.contains("bytes)") && msg.len() < 2000,
        "{} bytes",
        msg.len()
    );
}

mod never_panics {
    use proptest::prelude::*;
    use std::path::Path;
    use study::sweep::Sweep;

    /// A path segment: valid names, indices, empty, odd characters, long names.
    fn segment() -> impl Strategy<Value = String> {
        prop_oneof![
            prop::sample::select(vec![
                "gains",
                "k_p",
                "task",
                "target",
                "robot",
                "l1",
                "payload",
                "noise",
                "seed",
                "record",
                "decimation",
                "controller",
                "mode",
                "a",
                "",
            ])
            .prop_map(str::to_string),
            (
                prop::sample::select(vec!["k_p", "q0", "gains", "x"]),
                0usize..5
            )
                .prop_map(|(n, i)| format!("{n}[{i}]")),
            "[a-z\\[\\]=\\.\"']{0,8}",
            (1usize..3000).prop_map(|n| "x".repeat(n)),
        ]
    }

    /// A path of 1 to 200 segments (beyond the 64 accepted).
    fn path() -> impl Strategy<Value = String> {
        prop::collection::vec(segment(), 1..200).prop_map(|s| s.join("."))
    }

    /// A value: numbers, strings, nested arrays and inline tables up to 100 deep, long.
    fn value() -> impl Strategy<Value = String> {
        prop_oneof![
            prop::sample::select(vec![
                "1",
                "-0.5",
                "1e308",
                "inf",
                "nan",
                "true",
                "\"voltage\"",
                "[1, 2]",
                "[]",
                "{}",
                "voltage",
                "",
                "=",
                "[",
                "\"",
            ])
            .prop_map(str::to_string),
            (0usize..100, prop::bool::ANY).prop_map(|(d, table)| if table {
                format!("{}1{}", "{a = ".repeat(d), "}".repeat(d))
            } else {
                format!("{}1{}", "[".repeat(d), "]".repeat(d))
            }),
            (0usize..100_000).prop_map(|n| format!("\"{}\"", "y".repeat(n))),
            (0usize..100_000).prop_map(|n| "9".repeat(n)),
        ]
    }

    fn short(e: &scenario::ScenarioError) -> bool {
        e.to_string().len() < 4096
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn set_paths_of_any_size_and_nesting_never_panic(
            sets in prop::collection::vec((path(), value()), 1..4)
        ) {
            let sets: Vec<String> = sets.into_iter().map(|(p, v)| format!("{p}={v}")).collect();
            if let Err(e) = scenario::ScenarioFile::from_toml_with("", &sets) {
                prop_assert!(short(&e), "{} bytes", e.to_string().len());
            }
        }

        #[test]
        fn sweep_files_of_any_size_and_nesting_never_panic(
            samples in prop_oneof![Just("1".to_string()), Just("0".to_string()), Just("4294967296".to_string()), Just("\"x\"".to_string())],
            set in prop::collection::vec((path(), value()), 0..3),
            vary in prop::collection::vec((path(), prop::collection::vec(value(), 0..4)), 0..3),
            deep in 0usize..100,
        ) {
            let mut text = format!("samples = {samples}\n");
            let quote = |s: &str| toml::Value::String(s.to_string()).to_string();
            let set: Vec<String> = set.iter().map(|(p, v)| quote(&format!("{p}={v}"))).collect();
            text += &format!("set = [{}]\n", set.join(", "));
            for (p, values) in &vary {
                text += &format!("[[vary]]\npath = {}\nvalues = [{}]\n", quote(p), values.join(", "));
            }
            text += &format!("x = {}{}\n", "[".repeat(deep), "]".repeat(deep));
            match Sweep::from_toml(&text, Path::new("/nonexistent")) {
                Ok(sweep) => {
                    for i in 0..sweep.len().min(3) {
                        if let Err(e) = sweep.scenario(i) {
                            prop_assert!(short(&e), "{} bytes", e.to_string().len());
                        }
                    }
                }
                // The sweep loader quotes toml's whole line (crates/study/src/sweep.rs parses
                // without scenario::input::parse_error); the CLI clips every line it prints.
                Err(e) => prop_assert!(!e.to_string().is_empty()),
            }
        }
    }
}
