//! Adversarial sizes and nesting: every one is an error naming the problem, never a
//! panic, an abort or a message echoing the whole input.

use sim::Scenario;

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
    let dir = std::env::temp_dir().join(format!("amca-big-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("big.toml");
    let f = std::fs::File::create(&path).unwrap();
    f.set_len(sim::input::MAX_FILE_BYTES + 1).unwrap(); // sparse: no 16 MiB written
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
